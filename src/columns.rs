//! The columns of the output tables, named once for their writers, for the estimate of a
//! run's output bytes and for the readers: `timeseries.csv`'s (by tether count, with or
//! without the E-sail force) and `geometry.csv`'s.

/// The columns of each tether `j`, named `NAME_j`, after the hub's.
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

/// The column a run with `[[cut]]`s adds per tether at the very end: 1 once the tether is
/// cut (its other columns then describe its inner part), 0 before.
pub const CUT_PER_TETHER: &str = "cut";

/// The header of `timeseries.csv` for a run with `tethers` tethers, the E-sail columns if
/// `esail`, the cut columns if `cuts`.
pub fn timeseries(tethers: usize, esail: bool, cuts: bool) -> String {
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
    if cuts {
        cols.extend((1..=tethers).map(|j| format!("{CUT_PER_TETHER}_{j}")));
    }
    cols.join(",")
}

/// The header of `geometry.csv`: a row per node of a snapshot.
pub const GEOMETRY: &str = "t_s,tether,node,x_m,y_m,z_m,p_m,tension_n";
