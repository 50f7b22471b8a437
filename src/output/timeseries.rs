//! `timeseries.csv`: one row per output interval, written and flushed row by row so that a
//! run killed at any moment leaves every complete line a complete row.

use crate::columns;
use crate::observe::Observation;
use crate::sim::Window;
use std::fmt::Write as _;
use std::io::Write;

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
    for cut in obs.cut.iter().flatten() {
        let _ = write!(s, ",{}", u8::from(*cut));
    }
    s
}

pub struct Writer<W: Write> {
    out: W,
}

impl<W: Write> Writer<W> {
    pub fn new(mut out: W, tethers: usize, esail: bool, cuts: bool) -> std::io::Result<Self> {
        writeln!(out, "{}", columns::timeseries(tethers, esail, cuts))?;
        out.flush()?;
        Ok(Self { out })
    }

    pub fn row(&mut self, obs: &Observation, win: &Window) -> std::io::Result<()> {
        writeln!(self.out, "{}", line(obs, win))?;
        self.out.flush()
    }
}
