//! `timeseries.csv`: one row per output interval, written and flushed row by row so that a
//! run killed at any moment leaves every complete line a complete row.

use crate::observe::Observation;
use crate::sim::Window;
use std::fmt::Write as _;
use std::io::Write;

pub const PER_TETHER: [&str; 12] = [
    "length_m",
    "elements",
    "alpha_deg",
    "beta_deg",
    "tension_hub_n",
    "tension_tip_n",
    "ru_spin_degps",
    "drum_force_n",
    "thrust_n",
    "ru_vx_mps",
    "ru_vy_mps",
    "ru_vz_mps",
];

/// The columns a run with the E-sail force on adds at the end of each row.
pub const ESAIL: [&str; 11] = [
    "esail_force_x_n",
    "esail_force_y_n",
    "esail_force_z_n",
    "esail_torque_x_nm",
    "esail_torque_y_nm",
    "esail_torque_z_nm",
    "sun_angle_deg",
    "thrust_angle_deg",
    "work_esail_j",
    "work_thrust_j",
    "work_control_j",
];

/// ... and per tether after them.
pub const ESAIL_PER_TETHER: [&str; 2] = ["voltage_v", "esail_force_n"];

/// The header of a run with `tethers` tethers, the E-sail columns if `esail`.
pub fn header(tethers: usize, esail: bool) -> String {
    let mut cols: Vec<String> = [
        "t_s",
        "omega_x_degps",
        "omega_y_degps",
        "omega_z_degps",
        "roll_deg",
        "pitch_deg",
        "yaw_deg",
        "hub_x_m",
        "hub_y_m",
        "hub_z_m",
        "hub_vx_mps",
        "hub_vy_mps",
        "hub_vz_mps",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for j in 1..=tethers {
        for name in &PER_TETHER {
            cols.push(format!("{name}_{j}"));
        }
    }
    for name in [
        "newton_iters_max",
        "newton_residual_max",
        "constraint_residual_m",
        "anchor_residual_m",
        "material_residual_m",
        "energy_j",
        "angular_momentum_x_kgm2ps",
        "angular_momentum_y_kgm2ps",
        "angular_momentum_z_kgm2ps",
        "dt_s",
        "jacobi_j",
    ] {
        cols.push(name.to_string());
    }
    if esail {
        cols.extend(ESAIL.iter().map(|s| s.to_string()));
        for j in 1..=tethers {
            for name in &ESAIL_PER_TETHER {
                cols.push(format!("{name}_{j}"));
            }
        }
    }
    cols.join(",")
}

/// One CSV line (no newline) for an observation.
pub fn line(obs: &Observation, win: &Window) -> String {
    let mut s = String::with_capacity(512);
    let deg = f64::to_degrees;
    let _ = write!(s, "{:?}", obs.t);
    for v in obs.omega.iter().chain(obs.euler.iter()) {
        let _ = write!(s, ",{:e}", deg(*v));
    }
    for v in obs.hub_position.iter().chain(obs.hub_velocity.iter()) {
        let _ = write!(s, ",{v:e}");
    }
    for t in &obs.tethers {
        let _ = write!(
            s,
            ",{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            t.length,
            t.elements,
            deg(t.alpha),
            deg(t.beta),
            t.tension_hub,
            t.tension_tip,
            deg(t.ru_spin),
            t.drum_force,
            t.thrust,
            t.ru_velocity.x,
            t.ru_velocity.y,
            t.ru_velocity.z
        );
    }
    let l = obs.angular_momentum;
    let _ = write!(
        s,
        ",{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
        win.newton_iters_max,
        win.residual_max,
        obs.constraint_residual(),
        obs.anchor_residual,
        obs.material_residual,
        obs.energy,
        l.x,
        l.y,
        l.z,
        win.dt,
        obs.jacobi
    );
    if let Some(e) = &obs.esail {
        let (f, m, w) = (e.force, e.torque, e.work);
        let _ = write!(
            s,
            ",{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            f.x,
            f.y,
            f.z,
            m.x,
            m.y,
            m.z,
            deg(e.sun_angle),
            deg(e.thrust_angle),
            w.esail,
            w.thrust,
            w.control
        );
        for (v, f) in e.voltage.iter().zip(&e.tether_force) {
            let _ = write!(s, ",{v:e},{f:e}");
        }
    }
    s
}

pub struct Writer<W: Write> {
    out: W,
}

impl<W: Write> Writer<W> {
    pub fn new(mut out: W, tethers: usize, esail: bool) -> std::io::Result<Self> {
        writeln!(out, "{}", header(tethers, esail))?;
        out.flush()?;
        Ok(Self { out })
    }

    pub fn row(&mut self, obs: &Observation, win: &Window) -> std::io::Result<()> {
        writeln!(self.out, "{}", line(obs, win))?;
        self.out.flush()
    }
}
