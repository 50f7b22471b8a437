//! Deployment control: drums that stop at a target length, the thrust laws and their output
//! column, the warnings for keys a law does not use, and the CLI refusing bad control keys.

mod common;

use common::case;
use esail::sim::Simulation;

fn short(mut c: esail::case::Case, t_end: f64) -> esail::case::Case {
    c.integrator.dt_s = 5e-3;
    c.integrator.t_end_s = t_end;
    c
}

#[test]
fn drums_stop_at_the_target_length() {
    // Case D (one element): 0.2 m/s from 10 m to 12 m: the drum stops at 10 s.
    let mut c = short(case("D"), 14.0);
    c.deployment.target_length_m = Some(12.0);
    let mut sim = Simulation::new(&c);
    while !sim.done() {
        sim.step().expect("step converges");
    }
    let o = sim.observe();
    for t in &o.tethers {
        assert!((t.length - 12.0).abs() <= 1e-9, "length {}", t.length);
    }
    assert!(o.material_residual <= 1e-9, "{}", o.material_residual);
    // The drum node is at rest in the material after the stop.
    let b = sim.model.node(0, 0);
    assert_eq!(sim.z[b + 7], 0.0);
}

#[test]
fn the_coriolis_law_holds_the_tether_where_no_thrust_lets_it_lag() {
    // Case B deploys without thrust: the Coriolis force of deployment makes the tethers lag.
    // The Coriolis law cancels its moment about the anchor, so alpha stays near zero.
    let t_end = 40.0;
    let run = |c: esail::case::Case| {
        let mut sim = Simulation::new(&c);
        while !sim.done() {
            sim.step().expect("step converges");
        }
        let o = sim.observe();
        (o.tethers[1].alpha.to_degrees(), o.tethers[1].thrust)
    };
    let (free, _) = run(short(case("B"), t_end));
    let mut c = short(case("B"), t_end);
    c.thrust.law = Some("coriolis".into());
    let (held, thrust) = run(c);
    eprintln!("alpha at {t_end} s: no thrust {free} deg, Coriolis law {held} deg, {thrust} N");
    assert!(free < -1.0, "no lag without thrust: {free}");
    assert!(held.abs() < 0.05 * free.abs(), "{held} vs {free}");
    // 2 Omega v (m + mu L / 2) with L = 18 m.
    let omega = 0.48f64.to_radians();
    let mu = 1440.0 * std::f64::consts::PI * 7.38e-5f64.powi(2) / 4.0;
    let expect = 2.0 * omega * 0.2 * (1.5 + 0.5 * mu * 18.0);
    assert!(
        (thrust - expect).abs() <= 0.02 * expect,
        "{thrust} vs {expect}"
    );
}

/// The libration law's rate feedback checked by what it does, not by its formula: case A's
/// constant 10 m tethers (no deployment: the law's Coriolis term is zero), started 2 deg ahead
/// of radial, under `F = -k_alpha alpha - k_rate alpha_dot` with deploy-2km's `k_alpha` =
/// 0.01 N/rad. The remote unit (`m L` = 15 kg m) librates about its anchor as
/// `m L alpha'' + k_rate alpha' + k alpha = 0`, `k = k_alpha + m Omega^2 R` = 0.0102 N/rad
/// (the centrifugal stiffness 2.1e-4 N/rad, presets.rs). `k_rate` = +2 N s/rad damps it, past
/// critical: the roots are -0.128 and -0.0053 /s, so from rest alpha creeps back,
/// `1.042 alpha_0 e^(-0.0053 t)`, 1.52 deg at 60 s (+-5 %: the hub's motion and the
/// tether's mass are left out). `k_rate` = -2 N s/rad mirrors the roots to +0.128 and
/// +0.0053 /s: the angle runs away, past 90 deg (where a run would end wrapped) within 60 s.
/// A sign error anywhere from the measured angle to the applied force swaps the two.
#[test]
fn positive_rate_feedback_holds_alpha_and_negative_rate_feedback_diverges() {
    let run = |k_rate: f64| {
        let mut c = short(case("A"), 60.0);
        c.tether.initial_alpha_deg = Some(vec![2.0; 4]);
        c.thrust.law = Some("libration".into());
        c.thrust.k_alpha_n_per_rad = Some(0.01);
        c.thrust.k_rate_ns_per_rad = Some(k_rate);
        let mut sim = Simulation::new(&c);
        let mut largest = 0.0f64;
        while !sim.done() {
            sim.step().expect("step converges");
            largest = largest.max(sim.observe().tethers[0].alpha.to_degrees().abs());
        }
        let o = sim.observe();
        (largest, o.tethers[0].alpha.to_degrees(), sim.t)
    };
    let (largest, last, t) = run(2.0);
    eprintln!("k_rate = +2: |alpha| at most {largest} deg, {last} deg at {t} s");
    assert_eq!(t, 60.0);
    assert!(largest <= 2.0 + 1e-6, "alpha grew to {largest} deg");
    let expect = 1.042 * 2.0 * (-0.0053f64 * 60.0).exp();
    assert!(
        (last - expect).abs() <= 0.05 * expect,
        "{last} deg vs {expect}"
    );
    let (largest, last, _) = run(-2.0);
    eprintln!("k_rate = -2: |alpha| at most {largest} deg, {last} deg at 60 s");
    assert!(largest > 90.0, "alpha stayed within {largest} deg");
}

#[test]
fn saturation_caps_the_applied_thrust_and_the_column_shows_it() {
    let mut c = short(case("E"), 0.5);
    c.thrust.max_force_n = Some(0.002);
    let mut sim = Simulation::new(&c);
    sim.step().expect("step converges");
    for t in sim.observe().tethers {
        assert_eq!(t.thrust, 0.002);
    }
    let header = esail::columns::timeseries(4, false, false);
    assert!(header.contains("thrust_n_1") && header.contains("thrust_n_4"));
    assert!(header.ends_with(",dt_s,jacobi_j"));
}

#[test]
fn a_jam_keeps_the_thrust_law_unless_the_case_switches_it_off() {
    for (off, expect) in [(None, 0.005), (Some(true), 0.0)] {
        let mut c = short(case("J"), 2.0);
        c.jams[0].time_s = 1.0;
        c.jams[0].thrust_off = off;
        let mut sim = Simulation::new(&c);
        while !sim.done() {
            sim.step().expect("step converges");
        }
        assert_eq!(sim.observe().tethers[0].thrust, expect, "{off:?}");
        assert_eq!(sim.observe().tethers[1].thrust, 0.005);
    }
}

#[test]
fn gains_a_law_does_not_use_are_warned_about_by_name() {
    let mut c = case("E");
    c.thrust.k_alpha_n_per_rad = Some(0.1);
    c.thrust.k_rate_ns_per_rad = Some(1.0);
    let w = esail::case::warnings(&c);
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].contains("thrust.k_alpha_n_per_rad") && w[1].contains("thrust.k_rate_ns_per_rad"));
    c.thrust.law = Some("libration".into());
    c.thrust.force_n = 0.0;
    assert!(esail::case::warnings(&c).is_empty());
    c.thrust.force_n = 0.005;
    let w = esail::case::warnings(&c);
    assert!(w.len() == 1 && w[0].contains("thrust.force_n"), "{w:?}");
}

fn esail(args: &[&str], cwd: &std::path::Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

#[test]
fn the_cli_refuses_bad_control_keys_with_exit_2_and_warns_about_unused_gains() {
    let root = std::env::temp_dir().join(format!("esail-control-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    for (set, field) in [
        (
            "deployment.target_length_m=10.0",
            "deployment.target_length_m",
        ),
        (
            "deployment.target_length_m=3.0",
            "deployment.target_length_m",
        ),
        ("deployment.ramp_s=-1.0", "deployment.ramp_s"),
    ] {
        let o = esail(&["run", "--case", "E", "-q", "--set", set], &root);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(field), "{set}: {err}");
    }
    // Nothing was written for the refused runs.
    assert!(!root.join("out").exists());

    let o = esail(
        &[
            "run",
            "--case",
            "D",
            "-q",
            "--out",
            "gains",
            "--set",
            "thrust.k_alpha_n_per_rad=0.01",
            "--set",
            "thrust.k_rate_ns_per_rad=2.0",
            "--set",
            "integrator.t_end_s=0.001",
            "--set",
            "output.interval_s=0.0005",
        ],
        &root,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    for key in ["thrust.k_alpha_n_per_rad", "thrust.k_rate_ns_per_rad"] {
        assert!(
            err.lines()
                .any(|l| l.starts_with("warning: ") && l.contains(key)),
            "{key}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}
