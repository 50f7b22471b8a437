//! The built-in cases A-J of the paper's Table 3 (MODEL.md section 11).
//!
//! Case A is the base; B-J change only the deployment speed, the thrust, whether elements
//! split, and (J) a jam of tether 1 at 100 s.

use super::{Case, Deployment, Hub, Integrator, Jam, Orbit, Output, Spin, Tether, Thrust, schema};

/// The names of the built-in cases, in order.
pub(crate) const NAMES: &[&str] = &["A", "B", "C", "D", "E", "F", "G", "H", "I", "J"];

/// The built-in case of this name (exact, upper-case), if there is one.
pub(crate) fn preset(name: &str) -> Option<Case> {
    let case = match name {
        "A" => case_a(),
        "B" => deploying("B", 0.2, 0.0, false),
        "C" => deploying("C", 0.2, 0.0, true),
        "D" => deploying("D", 0.2, 0.005, false),
        "E" => deploying("E", 0.2, 0.005, true),
        "F" => deploying("F", 0.1, 0.005, true),
        "G" => deploying("G", 0.4, 0.005, true),
        "H" => deploying("H", 0.2, 0.010, true),
        "I" => deploying("I", 0.2, 0.002, true),
        "J" => {
            let mut case = deploying("J", 0.2, 0.005, true);
            case.description = "as E, with tether 1 jammed (and its thrust off) at 100 s".into();
            case.jams = vec![Jam {
                tether: 1,
                time_s: 100.0,
                thrust_off: Some(true),
            }];
            case
        }
        _ => return None,
    };
    Some(case)
}

/// Case A: four constant-length 10 m tethers, one element each, spinning at 0.48 deg/s.
fn case_a() -> Case {
    Case {
        name: "A".into(),
        description: "constant-length tethers, validation".into(),
        hub: Hub {
            mass_kg: 400.0,
            radius_m: 2.0,
            height_m: 2.0,
        },
        orbit: Orbit {
            radius_au: 1.0,
            mu_sun_m3ps2: 1.3271244e20,
            gravity: true,
        },
        spin: Spin {
            rate_degps: [1.141e-5, 0.0, 0.48],
            kp: 1.0e6,
            kd: 1.0e6,
            control: true,
        },
        tether: Tether {
            count: 4,
            anchors_m: vec![
                [2.0, 0.0, 0.0],
                [0.0, 2.0, 0.0],
                [-2.0, 0.0, 0.0],
                [0.0, -2.0, 0.0],
            ],
            density_kgpm3: 1440.0,
            diameter_m: 7.38e-5,
            youngs_modulus_pa: 7.0e10,
            initial_length_m: 10.0,
            remote_unit_mass_kg: 1.5,
            initial_alpha_deg: Some(vec![0.0; 4]),
            initial_beta_deg: Some(vec![0.0; 4]),
            initial_elements: 1,
            prestretch: true,
            axial_damping: 0.0,
        },
        deployment: Deployment {
            speed_mps: 0.0,
            split: false,
            element_length_m: 20.0,
            max_element_ratio: 1.65,
            split_velocity: None,
            target_length_m: None,
            ramp_s: None,
            max_elements: None,
        },
        thrust: Thrust {
            force_n: 0.0,
            ..Thrust::default()
        },
        integrator: Integrator {
            dt_s: 5.0e-4,
            t_end_s: 750.0,
            tolerance: 1.0e-10,
            max_iterations: 100,
            linear_solver: None,
            step: schema::fixed(),
            rtol: schema::default_rtol(),
            atol: schema::default_atol(),
            dt_min_s: schema::default_dt_min(),
            dt_max_s: schema::default_dt_max(),
        },
        output: Output {
            interval_s: 0.5,
            checkpoint_interval_s: None,
            vtk_interval_s: None,
            vtk_frame: None,
            vtk_binary: false,
            geometry_interval_s: None,
        },
        jams: Vec::new(),
    }
}

/// Case A with deployment at `speed_mps`, tangential thrust `force_n` on each remote unit, and
/// one element per tether (`split = false`) or several.
fn deploying(name: &str, speed_mps: f64, force_n: f64, split: bool) -> Case {
    let mut case = case_a();
    case.name = name.into();
    let thrust = if force_n == 0.0 {
        "no thrust".to_string()
    } else {
        format!("thrust {force_n:.3} N")
    };
    let elements = if split {
        "multiple elements per tether"
    } else {
        "one element per tether"
    };
    case.description = format!("deployment {speed_mps:.1} m/s, {thrust}, {elements}");
    case.deployment.speed_mps = speed_mps;
    case.deployment.split = split;
    case.thrust.force_n = force_n;
    case
}
