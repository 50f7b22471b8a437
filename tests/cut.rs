//! A tether that breaks (`[[cut]]`): the outer part leaves as one free rigid body, the inner
//! part stays on the drum with a free end, and the system's mass, momentum and angular
//! momentum (and energy) are the same just after the cut as just before, to round-off.

mod common;

use common::{case, closed};
use esail::api;
use esail::case::{Case, Cut};
use esail::observe::observe;
use esail::output::run_dir::RunDir;
use esail::sim::Simulation;
use nalgebra::Vector3;

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

/// Case A's sail in four elements a tether, librating in and out of the plane.
fn librating() -> Case {
    let mut c = case("A");
    c.tether.initial_elements = 4;
    c.tether.initial_alpha_deg = Some(vec![8.0, -5.0, 3.0, 0.0]);
    c.tether.initial_beta_deg = Some(vec![2.0, 0.0, -4.0, 1.0]);
    c.integrator.dt_s = 2e-3;
    c
}

/// The sum of `|m v|` over the hub, the elements' nodes and the remote units: the scale of
/// the momentum's round-off.
fn momentum_scale(sim: &Simulation) -> f64 {
    let (m, z) = (&sim.model, &sim.z);
    let mut s = m.hub_mass(sim.t) * v3(&z[esail::hub::VEL..]).norm();
    for (j, t) in m.tethers.iter().enumerate() {
        for i in 0..t.nodes() {
            s += (t.tip_mass + t.section.mu * 10.0) * v3(&z[m.node(j, i) + 4..]).norm();
        }
    }
    s
}

/// Cut tether `j` of a copy of `sim` at `fraction` of its deployed length; the system's
/// mass, centre of mass, momentum, angular momentum and energy before and after must agree
/// to round-off.
fn check_cut(sim: &Simulation, j: usize, fraction: f64) -> (esail::system::Model, Vec<f64>) {
    let t = sim.t;
    let mut model = sim.model.clone();
    let tether = &model.tethers[j];
    let (b1, bn) = (model.node(j, 0), model.node(j, tether.elements()));
    let (p1, pn) = (sim.z[b1 + 3], sim.z[bn + 3]);
    let p_cut = p1 + fraction * (pn - p1);
    let mass = |m: &esail::system::Model, z: &[f64]| {
        m.hub_mass(t)
            + m.tethers
                .iter()
                .enumerate()
                .map(|(j, x)| {
                    x.tip_mass
                        + x.section.mu * (z[m.node(j, x.elements()) + 3] - z[m.node(j, 0) + 3])
                })
                .sum::<f64>()
            + m.departed.iter().map(|d| d.mass).sum::<f64>()
    };
    let before = observe(&model, t, &sim.z, &[]);
    let (m0, cm0) = (mass(&model, &sim.z), model.centre_of_mass(t, &sim.z));
    let departing = tether.tip_mass + tether.section.mu * (pn - p_cut);
    let z = model.cut(j, p_cut, t, &sim.z);
    let after = observe(&model, t, &z, &[]);
    let (m1, cm1) = (mass(&model, &z), model.centre_of_mass(t, &z));

    let scale = momentum_scale(sim);
    let lever = scale * (pn - p1 + 2.0);
    let dp = (after.momentum - before.momentum).norm() / scale;
    let dl = (after.angular_momentum - before.angular_momentum).norm() / lever;
    let de = (after.energy - before.energy).abs() / before.energy.abs();
    eprintln!(
        "tether {} at {fraction}: dm {:e} dcm {:e} dP {dp:e} dL {dl:e} dE {de:e}",
        j + 1,
        m1 - m0,
        (cm1 - cm0).norm()
    );
    assert!((m1 - m0).abs() <= 1e-14 * m0, "mass {m0} -> {m1}");
    assert!(
        (cm1 - cm0).norm() <= 1e-14 * (pn + 2.0),
        "centre of mass moved"
    );
    assert!(dp <= 1e-14, "momentum changed by {dp:e} of its scale");
    assert!(
        dl <= 1e-14,
        "angular momentum changed by {dl:e} of its scale"
    );
    assert!(de <= 1e-13, "energy changed by {de:e}");
    // The departed body: the remote unit and the material beyond the cut.
    let body = model.departed.last().expect("a departed body");
    assert!((body.mass - departing).abs() <= 1e-14 * departing);
    // The inner part: up to the cut, with a free end.
    let inner = &model.tethers[j];
    let end = z[model.node(j, inner.elements()) + 3];
    assert!(
        (end - p_cut).abs() <= 1e-12 * pn.abs().max(1.0),
        "end at {end}, cut at {p_cut}"
    );
    assert_eq!(inner.tip_mass, 0.0);
    assert!(!inner.thrust_law.on);
    (model, z)
}

#[test]
fn a_cut_keeps_mass_momentum_angular_momentum_and_energy_to_round_off() {
    let c = closed(librating());
    let mut sim = Simulation::new(&c);
    for _ in 0..500 {
        sim.step().expect("step converges");
    }
    // Inside an element (1.7 of 4 elements), on a node (exactly 2 of 4), inside the last.
    for (j, fraction) in [(0, 0.425), (1, 0.5), (2, 0.9), (3, 0.999)] {
        let (model, z) = check_cut(&sim, j, fraction);
        let elements = model.tethers[j].elements();
        assert_eq!(
            elements,
            (fraction * 4.0f64).ceil() as usize,
            "tether {}",
            j + 1
        );
        // The others are untouched.
        let k = (j + 1) % 4;
        assert_eq!(model.tethers[k].elements(), 4);
        let (a, b) = (model.node(k, 0), sim.model.node(k, 0));
        assert_eq!(z[a..a + 32], sim.z[b..b + 32]);
    }
    // With gravity and a cut tether already gone: a second body.
    let mut c = librating();
    c.cuts = vec![Cut {
        tether: 3,
        time_s: 0.5,
        fraction: Some(0.3),
        p_m: None,
    }];
    let mut sim = Simulation::new(&c);
    for _ in 0..500 {
        sim.step().expect("step converges");
    }
    assert_eq!(sim.model.departed.len(), 1);
    check_cut(&sim, 0, 0.6);
}

/// In the drum element of a deploying tether (case E: 10 m out at 0.2 m/s, 20 m elements),
/// whose drum node streams material out.
#[test]
fn a_cut_in_the_drum_element_of_a_deploying_tether_keeps_the_momenta() {
    let mut c = case("E");
    c.integrator.t_end_s = 30.0;
    let mut sim = Simulation::new(&c);
    while sim.t < 20.0 - 1e-9 {
        sim.step().expect("step converges");
        sim.apply_splits();
    }
    let (model, _) = check_cut(&sim, 1, 0.2);
    assert_eq!(
        model.tethers[1].elements(),
        1,
        "cut inside the drum element"
    );
}

/// A closed sail whose tether 2 breaks at 1 s, run through the event: the momentum and the
/// angular momentum about the centre of mass stay what they were (the integrator's
/// conservation, the event's to round-off), the energy too (a symplectic integrator's bounded
/// error), and the departed body moves on a straight line.
#[test]
fn a_closed_sail_keeps_its_momenta_through_a_cut() {
    let mut c = closed(librating());
    c.integrator.tolerance = 1e-13;
    c.integrator.t_end_s = 3.0;
    c.output.interval_s = 0.1;
    c.cuts = vec![Cut {
        tether: 2,
        time_s: 1.0,
        fraction: Some(0.5),
        p_m: None,
    }];
    esail::case::validate(&c).unwrap();
    let mut sim = Simulation::new(&c);
    let o0 = sim.observe();
    let scale = momentum_scale(&sim);
    let (mut dp, mut dl, mut de) = (0.0f64, 0.0f64, 0.0f64);
    let mut start = None;
    while !sim.done() {
        sim.step().expect("step converges");
        let o = sim.observe();
        dp = dp.max((o.momentum - o0.momentum).norm() / scale);
        dl = dl.max((o.angular_momentum - o0.angular_momentum).norm() / o0.angular_momentum.norm());
        de = de.max((o.energy - o0.energy).abs() / o0.energy);
        if let Some(d) = sim.model.departed.first() {
            let (t0, x0) = *start.get_or_insert((sim.t, d.position));
            let line = x0 + d.velocity * (sim.t - t0);
            assert!((d.position - line).norm() <= 1e-12 * (1.0 + line.norm()));
        }
    }
    eprintln!("dP {dp:e} dL {dl:e} dE {de:e}");
    assert_eq!(sim.model.departed.len(), 1);
    assert_eq!(sim.model.tethers[1].elements(), 2);
    assert!(dp <= 1e-10, "momentum drift {dp:e}");
    assert!(dl <= 1e-10, "angular momentum drift {dl:e}");
    assert!(de <= 1e-8, "energy drift {de:e}");
}

/// `summary.json` lists the cut, the cut tether's columns go on for its inner part, and a run
/// stopped after the cut resumes to the same files as one that was not.
#[test]
fn a_cut_is_reported_and_survives_a_resume() {
    let mut c = case("C");
    c.deployment.element_length_m = 2.0;
    c.integrator.dt_s = 1e-3;
    c.integrator.t_end_s = 3.0;
    c.output.interval_s = 0.1;
    c.output.checkpoint_interval_s = Some(1.0);
    c.cuts = vec![Cut {
        tether: 4,
        time_s: 1.2345,
        fraction: Some(0.75),
        p_m: None,
    }];
    esail::case::validate(&c).unwrap();
    let temp = |name: &str| {
        let d = std::env::temp_dir().join(format!("esail-cut-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    };
    let whole = temp("whole");
    let (mut sink, mut sim) = api::start_dir(&c, &whole, true, false).unwrap();
    let summary = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    drop(sink);
    assert_eq!(summary.status, "completed");
    assert_eq!(summary.cuts.len(), 1);
    let cut = &summary.cuts[0];
    assert_eq!((cut.tether, cut.time_s), (4, 1.2345));
    // 10 m + 0.2 m/s x 1.2345 s deployed, the inner 75 % kept.
    let deployed = 10.0 + 0.2 * 1.2345;
    assert!(
        (cut.length_m - 0.75 * deployed).abs() < 1e-9,
        "{}",
        cut.length_m
    );
    let json = std::fs::read_to_string(whole.join("summary.json")).unwrap();
    assert!(json.contains("\"cuts\""), "{json}");
    let ts = api::Columns::read_csv(&whole.join("timeseries.csv")).unwrap();
    let (t, len) = (ts.column("t_s").unwrap(), ts.column("length_m_4").unwrap());
    for (t, l) in t.iter().zip(len) {
        let expect = if *t < 1.2345 {
            10.0 + 0.2 * t
        } else {
            0.75 * deployed + 0.2 * (t - 1.2345)
        };
        assert!(
            (l - expect).abs() < 1e-9,
            "length_m_4 {l} at {t} s, not {expect}"
        );
    }
    // The cut tether is marked from its cut on, the others never.
    let (cut4, cut1) = (ts.column("cut_4").unwrap(), ts.column("cut_1").unwrap());
    for ((t, c4), c1) in t.iter().zip(cut4).zip(cut1) {
        assert_eq!(*c4, f64::from(u8::from(*t >= 1.2345)), "cut_4 at {t} s");
        assert_eq!(*c1, 0.0);
    }

    let part = temp("part");
    let (mut sink, mut sim) = api::start_dir(&c, &part, true, false).unwrap();
    let mut polls = 0;
    let mut stop = || {
        polls += 1;
        polls == 2000
    };
    let partial = api::execute(&mut sim, &mut sink, &mut stop).unwrap();
    assert_eq!(partial.status, "interrupted");
    drop(sink);
    let (mut sink, mut sim) = RunDir::resume(&part, true).unwrap();
    assert_eq!(sim.model.departed.len(), 1, "the cut came before the stop");
    let end = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(end.status, "completed");
    assert_eq!(end.cuts.len(), 1);
    let a = std::fs::read(whole.join("timeseries.csv")).unwrap();
    let b = std::fs::read(part.join("timeseries.csv")).unwrap();
    assert!(a == b, "timeseries.csv differs after resuming");
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&part);
}

/// Each bad cut exits 2 naming the key.
#[test]
fn bad_cuts_exit_2_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("esail-cut-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (cut, field) in [
        ("[{tether=5,time_s=0.5,fraction=0.5}]", "cut[0].tether"),
        ("[{tether=0,time_s=0.5,fraction=0.5}]", "cut[0].tether"),
        (
            "[{tether=1,time_s=0.5,fraction=0.5},{tether=1,time_s=0.6,fraction=0.2}]",
            "cut[1].tether",
        ),
        ("[{tether=1,time_s=0.0,fraction=0.5}]", "cut[0].time_s"),
        ("[{tether=1,time_s=-1.0,fraction=0.5}]", "cut[0].time_s"),
        ("[{tether=1,time_s=1.0,fraction=0.5}]", "cut[0].time_s"),
        ("[{tether=1,time_s=2.0,fraction=0.5}]", "cut[0].time_s"),
        ("[{tether=1,time_s=0.5,fraction=0.0}]", "cut[0].fraction"),
        ("[{tether=1,time_s=0.5,fraction=1.0}]", "cut[0].fraction"),
        ("[{tether=1,time_s=0.5,fraction=1.5}]", "cut[0].fraction"),
        ("[{tether=1,time_s=0.5,fraction=nan}]", "cut[0].fraction"),
        ("[{tether=1,time_s=0.5}]", "cut[0].fraction"),
        ("[{tether=1,time_s=0.5,fraction=0.5,p_m=2.0}]", "cut[0].p_m"),
        ("[{tether=1,time_s=0.5,p_m=10.0}]", "cut[0].p_m"),
        ("[{tether=1,time_s=0.5,p_m=0.0}]", "cut[0].p_m"),
        ("[{tether=1,time_s=0.5,p_m=inf}]", "cut[0].p_m"),
        ("[{tether=1,time_s=0.5,fraction=0.5,where=1}]", "where"),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
            .args([
                "run",
                "--case",
                "A",
                "--set",
                "integrator.t_end_s=1.0",
                "--set",
            ])
            .arg(format!("cut={cut}"))
            .args(["--out", "o"])
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cut}: {err}");
        assert!(err.contains(field), "{cut}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A cut at a material coordinate is the cut at the fraction that names the same point, and
/// one at a coordinate not yet out of the drum at its time is refused (the drum replayed with
/// its jam).
#[test]
fn a_cut_at_a_material_coordinate() {
    let mut c = closed(librating());
    c.integrator.t_end_s = 0.6;
    let with = |point: Cut| {
        let mut c = c.clone();
        c.cuts = vec![point];
        esail::case::validate(&c).unwrap();
        api::run_in_memory(&c, false, &mut || false).unwrap()
    };
    let cut = |fraction, p_m| Cut {
        tether: 3,
        time_s: 0.25,
        fraction,
        p_m,
    };
    // Case A's tethers do not deploy: 0 to 10 m, half way at 5 m.
    let (a, b) = (with(cut(Some(0.5), None)), with(cut(None, Some(5.0))));
    assert_eq!(a.summary.cuts[0].p_m, 5.0);
    let bits = |c: &api::Columns| -> Vec<Vec<u64>> {
        c.values
            .iter()
            .map(|v| v.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert!(a.timeseries.rows() > 2);
    assert!(bits(&a.timeseries) == bits(&b.timeseries));

    // Case E pays out 0.2 m/s: at 0.5 s the drum node is at -0.1 m, or at -0.02 m when a jam
    // stopped it at 0.1 s.
    let mut e = case("E");
    e.cuts = vec![Cut {
        tether: 2,
        time_s: 0.5,
        fraction: None,
        p_m: Some(-0.05),
    }];
    esail::case::validate(&e).expect("-0.05 m is out at 0.5 s");
    e.jams = vec![esail::case::Jam {
        tether: 2,
        time_s: 0.1,
        thrust_off: None,
        release_s: None,
    }];
    let err = esail::case::validate(&e).unwrap_err().to_string();
    assert!(
        err.contains("cut[0].p_m") && err.contains("tether 2"),
        "{err}"
    );
    // Released at 0.3 s, it has paid out 0.02 + 0.04 m by 0.5 s.
    e.jams[0].release_s = Some(0.3);
    esail::case::validate(&e).expect("-0.05 m is out again");
}
