//! The built-in cases: A-J of the paper's Table 3 (MODEL.md section 11), and two controlled
//! deployments beyond it, to 2 km and to 20 km (the length of a real E-sail's tethers).
//!
//! Case A is the base; B-J change only the deployment speed, the thrust, whether elements
//! split, and (J) a jam of tether 1 at 100 s. The deployments are case E's sail and reel speed
//! under the libration law, with a ramped start and stop, a bounded mesh and the adaptive step.
//! `sail-100x20km` is the whole sail of the E-sail's reference design: 100 tethers deployed
//! to 20 km as `deploy-20km` deploys its four.
//! `retrieve-160m` reels case E's sail back in from 160 m to 10 m under the libration law,
//! `retrieve-160m-constant` under the constant thrust.
//! `esail-160m` is the paper's deployed sail pushed by the solar wind (`[esail]`);
//! `esail-tilted` the same at a sail angle, `esail-deploy-2km` the 2 km deployment with the
//! wind on, `esail-sail-100x20km` the whole sail with the wind on once it is deployed.

use super::{Case, Deployment, Hub, Integrator, Jam, Orbit, Output, Spin, Tether, Thrust, schema};

/// The names of the paper's cases (its Table 3), in order.
pub(crate) const PAPER: &[&str] = &["A", "B", "C", "D", "E", "F", "G", "H", "I", "J"];

/// The names of every built-in case, in order: the paper's, then the deployments beyond it.
pub(crate) const NAMES: &[&str] = &[
    "A",
    "B",
    "C",
    "D",
    "E",
    "F",
    "G",
    "H",
    "I",
    "J",
    "deploy-2km",
    "deploy-20km",
    "sail-100x20km",
    "esail-160m",
    "esail-tilted",
    "esail-deploy-2km",
    "esail-sail-100x20km",
    "retrieve-160m",
    "retrieve-160m-constant",
];

/// The built-in case of this name (exactly as in [`NAMES`]), if there is one.
pub(crate) fn preset(name: &str) -> Option<Case> {
    let case = match name {
        "deploy-2km" => controlled_deployment(name, 2000.0, 8, 11_000.0, 10.0),
        "deploy-20km" => controlled_deployment(name, 20_000.0, 16, 101_000.0, 20.0),
        "sail-100x20km" => sail_100x20km(),
        "esail-160m" => esail_160m(),
        "esail-tilted" => {
            let mut case = esail_160m();
            case.name = "esail-tilted".into();
            case.description = "esail-160m with its spin axis at 35 deg from the Sun line, \
                                towards the orbital motion"
                .into();
            case.spin.sail_angle_deg = Some(35.0);
            case
        }
        "esail-deploy-2km" => {
            // The wind on from the start, ramped in over the reel's own 600 s ramp: the
            // tethers are pushed while they deploy, as a sail switched on at release would be.
            let mut case = controlled_deployment(name, 2000.0, 8, 11_000.0, 10.0);
            case.description = format!("{}, with the E-sail force on at 20 kV", case.description);
            case.esail = Some(schema::Esail {
                enabled: true,
                voltage_v: Some(schema::Voltage::All(schema::Esail::VOLTAGE_V)),
                ramp_s: Some(600.0),
                ..Default::default()
            });
            case
        }
        "esail-sail-100x20km" => esail_sail_100x20km(),
        "retrieve-160m" => retrieve_160m(name, true),
        "retrieve-160m-constant" => retrieve_160m(name, false),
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
                release_s: None,
            }];
            case
        }
        _ => return None,
    };
    Some(case)
}

/// The E-sail's reference design (100 tethers of 20 km, about 1 N at 1 AU): `deploy-20km`
/// with 100 tethers in place of four, all else the same.
///
/// - Anchors: evenly around case A's 2 m rim ([`super::rim_anchors`]), 12.6 cm apart on its
///   12.6 m circumference, the first on +x as case A's. That is room for a reel each; the
///   model has no contact between tethers, and tethers 3.6 deg apart at their anchors lag
///   alike, so they do not cross.
/// - Hub: case A's (400 kg, 2 m x 2 m: `I_z` = 800 kg m^2). A hub's inertia is already
///   negligible beside four remote units' (1.5 kg at 10 m: 600 kg m^2 at the start, 2.4e9 at
///   20 km), and the spin controller holds its rate; 100 units only widen that gap. The radial
///   pulls of evenly spread tethers cancel on the hub, as four's do.
/// - Control: `deploy-20km`'s, unchanged. Every setting of the libration law, the reel's ramp
///   and the mesh is chosen per tether (the remote unit's mass, its distance, its drum) and
///   none depends on how many tethers the hub carries, so what was shown for four holds for
///   each of the hundred; the hub couples them only through its motion, which its controller
///   holds.
/// - Mesh (at most 16 elements a tether), damping, step rule and rows every 20 s: as
///   `deploy-20km`, whose four split lengths the tethers take in turn (`setup`: every fourth
///   splits at the same instant, so the sail's mesh changes come as often as the four's), so
///   the two runs differ only in the count and their costs can be compared per tether.
fn sail_100x20km() -> Case {
    const COUNT: usize = 100;
    let mut case = controlled_deployment("sail-100x20km", 20_000.0, 16, 101_000.0, 20.0);
    case.description = format!(
        "{COUNT} tethers evenly around the rim, {}",
        case.description
    );
    case.tether.count = COUNT;
    case.tether.anchors_m = super::rim_anchors(COUNT, case.hub.radius_m);
    case.tether.initial_alpha_deg = Some(vec![0.0; COUNT]);
    case.tether.initial_beta_deg = Some(vec![0.0; COUNT]);
    case
}

/// `sail-100x20km` with the solar wind on once it is deployed: the drums stop at 100,550 s
/// (19,990 m at 0.2 m/s after the 600 s ramp, and the ramp down), and from then the voltage
/// (20 kV, Janhunen's law: about 9 mN a tether, 0.9 N in all) ramps in over 600 s, as the
/// reel's ramp does, so that the step the deployment ended on meets no jump. The run goes on
/// for 9,450 s with the force, twelve spin periods of 750 s: time for the coning to settle
/// (its statics: docs/paper-report.md, "The E-sail under the solar wind"). Everything else is
/// `sail-100x20km`'s, so the two runs are the same up to 100,550 s.
fn esail_sail_100x20km() -> Case {
    let mut case = sail_100x20km();
    case.name = "esail-sail-100x20km".into();
    case.description = format!(
        "{}, with the E-sail force on at 20 kV once deployed",
        case.description
    );
    case.esail = Some(schema::Esail {
        enabled: true,
        voltage_v: Some(schema::Voltage::All(schema::Esail::VOLTAGE_V)),
        on_s: Some(100_550.0),
        ramp_s: Some(600.0),
        ..Default::default()
    });
    case.integrator.t_end_s = 110_000.0;
    case
}

/// The paper's sail at the length it deploys to, pushed by the solar wind instead of its
/// thrusters: four 160 m tethers at constant length (case E's final length), eight 20 m
/// elements each (case E's mesh there), pre-stretched, tip thrusters off, 20 kV on every
/// tether (Janhunen's law, `K = 0.18`: about 450 nN/m at 1 AU, 73 uN a tether), Sun-facing
/// (the paper's attitude, held by its controller), the paper's fixed step and 750 s.
fn esail_160m() -> Case {
    let mut case = case_a();
    case.name = "esail-160m".into();
    case.description =
        "the paper's four 160 m tethers at constant length, thrusters off, 20 kV E-sail force"
            .into();
    case.tether.initial_length_m = 160.0;
    case.tether.initial_elements = 8;
    case.thrust.force_n = 0.0;
    case.esail = Some(schema::Esail {
        enabled: true,
        voltage_v: Some(schema::Voltage::All(schema::Esail::VOLTAGE_V)),
        ..Default::default()
    });
    case
}

/// Case E's sail reeled back in from the length it deploys to: four 160 m tethers of eight
/// 20 m elements (case E's mesh there), pre-stretched and straight, reeled in at case E's
/// 0.2 m/s from the start (the material already streaming in, as case E's streams out) to
/// 10 m, where the drums stop at 750 s; the run goes on to 800 s to show the tethers held
/// there. The drum element merges into its neighbour below 10 m (`min_element_ratio` 0.5), so
/// the mesh comes back down to case E's one element. Everything else is case E's: the spin
/// controller, gravity, the paper's fixed step and rows.
///
/// - `retrieve-160m`: the libration law with `deploy-2km`'s gains. Reeling in, the Coriolis
///   force pushes the remote unit ahead (along `+y'`) and the law's feed-forward, read from
///   the chord's rate (negative), pulls it back: `F = 2 Omega [m r_dot + mu L (v/6 + r_dot/3)]`
///   is -5.03e-3 N at 160 m. The feedback holds what is left.
/// - `retrieve-160m-constant`: the constant thrust, case E's 0.005 N turned to the reel-in's
///   side (-0.005 N): it cancels the remote unit's Coriolis force but not the tether's, and
///   `alpha` grows as the tether shortens (the libration of a shrinking pendulum), to about
///   30 deg at 10 m, and wraps once the drums have stopped and the thrust pushes on alone.
fn retrieve_160m(name: &str, libration: bool) -> Case {
    let mut case = deploying(name, -0.2, -0.005, true);
    case.tether.initial_length_m = 160.0;
    case.tether.initial_elements = 8;
    case.deployment.min_length_m = Some(10.0);
    case.integrator.t_end_s = 800.0;
    let law = if libration {
        case.thrust.force_n = 0.0;
        case.thrust.law = Some("libration".into());
        case.thrust.k_alpha_n_per_rad = Some(0.01);
        case.thrust.k_rate_ns_per_rad = Some(2.0);
        case.thrust.max_force_n = Some(0.02);
        "libration law"
    } else {
        "constant thrust -0.005 N"
    };
    case.description =
        format!("retrieval 160 m -> 10 m at 0.2 m/s, {law}, multiple elements per tether");
    case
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
            eccentricity: None,
            true_anomaly_deg: None,
            rectify_m: None,
        },
        spin: Spin {
            rate_degps: [1.141e-5, 0.0, 0.48],
            kp: 1.0e6,
            kd: 1.0e6,
            control: true,
            sail_angle_deg: None,
            hold: None,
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
            overrides: Vec::new(),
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
            min_length_m: None,
            min_element_ratio: None,
            schedule: None,
            tether_schedule: Vec::new(),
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
            max_steps: None,
            linear_solver: None,
            factor_precision: None,
            step: schema::fixed(),
            rtol: schema::default_rtol(),
            atol: schema::default_atol(),
            dt_min_s: schema::default_dt_min(),
            dt_max_s: schema::default_dt_max(),
            error_norm: None,
            refresh: None,
            refresh_contraction: None,
            refresh_cost: None,
            unchecked_corrections: None,
        },
        output: Output {
            interval_s: 0.5,
            checkpoint_interval_s: None,
            vtk_interval_s: None,
            vtk_frame: None,
            vtk_binary: false,
            geometry_interval_s: None,
            max_bytes: None,
        },
        jams: Vec::new(),
        cuts: Vec::new(),
        esail: None,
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

/// Four tethers deployed from 10 m to `target_m` at case E's 0.2 m/s under the libration law,
/// on a mesh of at most `max_elements` per tether, with the adaptive step; rows every
/// `row_s` (a row caps the adaptive step, so this is also its largest step).
///
/// - Thrust: the Coriolis feed-forward cancels the lag that deployment causes (5.03e-3 N at
///   0.2 m/s for the 1.5 kg remote unit); the feedback corrects what it misses. The
///   centrifugal restoring stiffness of the remote unit about its anchor, `m Omega^2 R`, is
///   only 2.1e-4 N/rad; `k_alpha` = 0.01 N/rad is 50 times that, and `k_rate` = 2 N s/rad
///   damps the libration (damping ratio `k_rate / (2 sqrt(k_alpha m L))`: 2.6 at 10 m, 0.18
///   at 2 km). Saturation at 0.02 N, four times the feed-forward.
/// - Ramp: 600 s. The drum must not accelerate faster than the centrifugal acceleration of the
///   remote unit at 10 m (`Omega^2 r` = 7.0e-4 m/s^2), or the tether goes slack and the unit
///   bounces on it: 0.2 m/s over 600 s is 3.3e-4 m/s^2. A 100 s ramp leaves it slack.
/// - Mesh: 100 m elements split at 165 m; past `max_elements` the shortest pair away from the
///   drum merges, so the outer elements grow with the tether.
/// - Damping: 50 % of each element's critical axial damping (Kelvin-Voigt). The axial modes of
///   the inner nodes (tens to hundreds of rad/s) lie far above the libration (1e-3 to 1e-2
///   rad/s) and are what splits and merges excite; undamped, their ringing holds the adaptive
///   step near 0.05 s (2 km, measured before the error norm left out the axial node motion:
///   105,728 steps against 11,149 damped). Real tethers dissipate.
/// - Controller: sampled at 1 Hz (`thrust.sample_s`'s default, what a remote unit would fly)
///   and held in between; the steps end on the samples, so the step size the error estimate
///   chooses does not change what the controller reads.
fn controlled_deployment(
    name: &str,
    target_m: f64,
    max_elements: usize,
    t_end_s: f64,
    row_s: f64,
) -> Case {
    let mut case = deploying(name, 0.2, 0.0, true);
    case.description = format!(
        "controlled deployment 10 m -> {} km at 0.2 m/s, libration law, <= {max_elements} \
         elements, adaptive step",
        target_m / 1000.0
    );
    case.thrust.law = Some("libration".into());
    case.thrust.k_alpha_n_per_rad = Some(0.01);
    case.thrust.k_rate_ns_per_rad = Some(2.0);
    case.thrust.max_force_n = Some(0.02);
    case.deployment.element_length_m = 100.0;
    case.deployment.target_length_m = Some(target_m);
    case.deployment.ramp_s = Some(600.0);
    case.deployment.max_elements = Some(max_elements);
    case.tether.axial_damping = -0.5;
    case.integrator.step = "adaptive".into();
    case.integrator.t_end_s = t_end_s;
    case.output.interval_s = row_s;
    case
}
