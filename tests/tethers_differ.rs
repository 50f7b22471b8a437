//! Tethers that differ (`[[tether.override]]`): a sail whose one tether has its own remote-unit
//! mass or length behaves as the physics of that asymmetric sail says, and an override equal
//! to the shared values changes nothing.

mod common;

use common::{case, closed};
use esail::case::{Case, TetherOverride};
use esail::hub::attitude;
use esail::sim::Simulation;
use nalgebra::Vector3;

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

/// The mass and the first mass moment about the hub's centre of everything in the sail, from
/// the state: the hub, each element (its mass `mu (p_b - p_a)` at its midpoint, a straight
/// uniformly stretched element's centre) and each remote unit.
fn mass_and_moment(sim: &Simulation) -> (f64, Vector3<f64>) {
    let (model, z) = (&sim.model, &sim.z);
    let hub = v3(&z[esail::hub::POS..]);
    let mut mass = model.hub_mass(sim.t);
    let mut moment = Vector3::zeros();
    for (j, t) in model.tethers.iter().enumerate() {
        for e in 0..t.elements() {
            let (a, b) = (model.node(j, e), model.node(j, e + 1));
            let m = t.section.mu * (z[b + 3] - z[a + 3]);
            mass += m;
            moment += (0.5 * (v3(&z[a..]) + v3(&z[b..])) - hub) * m;
        }
        let tip = model.node(j, t.elements());
        mass += t.tip_mass;
        moment += (v3(&z[tip..]) - hub) * t.tip_mass;
    }
    (mass, moment)
}

/// Case A's closed sail (no gravity, control or thrust), spun at 20 deg/s so that a turn takes
/// 18 s, with a step of 10 ms (0.2 deg of spin).
fn fast_closed_sail() -> Case {
    let mut c = closed(case("A"));
    c.spin.rate_degps = [0.0, 0.0, 20.0];
    c.integrator.dt_s = 0.01;
    c.integrator.tolerance = 1e-13;
    c.output.interval_s = 0.01;
    c
}

fn set(c: &mut Case, o: TetherOverride) {
    c.tether.overrides.push(o);
    esail::case::validate(c).expect("a valid case");
}

/// One remote unit of twice the mass, everything else symmetric: the system's centre of mass
/// lies off the hub's centre by `sum m_k (x_k - x_hub) / M`, towards that tether; the sail
/// starts turning rigidly about the hub's centre, so its momentum is `M omega x d`, which it
/// keeps (a closed system), its centre of mass moving uniformly; and it turns about its centre
/// of mass: the hub's centre circles it once a turn at `-d` in body axes, but for the
/// libration that the shifted spin axis excites. Tethers 2 and 4, across the offset, find
/// their relative equilibrium turned by `atan(d / r_a)` (a tether in a centrifugal field lines
/// up with the spin axis and its anchor) and swing through twice that, moving their remote
/// units by up to `2 L atan(d / r_a)` each, the hub by `m / M` of that.
#[test]
fn a_heavier_remote_unit_moves_the_centre_of_mass_and_the_hub_circles_it() {
    let mut c = fast_closed_sail();
    set(
        &mut c,
        TetherOverride {
            tether: 1,
            remote_unit_mass_kg: Some(3.0),
            ..Default::default()
        },
    );
    let mut sim = Simulation::new(&c);
    let tips: Vec<f64> = sim.model.tethers.iter().map(|t| t.tip_mass).collect();
    assert_eq!(tips, [3.0, 1.5, 1.5, 1.5]);

    let (m, moment) = mass_and_moment(&sim);
    let d0 = moment / m;
    let o0 = sim.observe();
    let tb2g = attitude(&o0.euler);
    // Tether 1's anchor direction in G axes: the offset lies along it (the other three
    // remote units' moments cancel but for the heavier one's longer pre-stretch).
    let radial = tb2g * sim.model.tethers[0].radial;
    let tip_radius = (v3(&sim.z[sim.model.node(0, 1)..]) - o0.hub_position).norm();
    let leading = 1.5 * tip_radius / m;
    eprintln!("|d| {} m, leading order {leading} m", d0.norm());
    assert!((d0.norm() / leading - 1.0).abs() < 0.02);
    assert!(
        d0.normalize().dot(&radial) > 1.0 - 1e-9,
        "off tether 1's line"
    );
    // Momentum of the rigid turn about the hub's centre (the hub itself at rest).
    let omega = tb2g * o0.omega;
    let p0 = omega.cross(&(d0 * m));
    assert!(
        (o0.momentum - p0).norm() <= 1e-12 * p0.norm(),
        "momentum {} against M omega x d = {p0}",
        o0.momentum
    );
    // Each tether starts pre-stretched to its own relative equilibrium: its tension holds its
    // own remote unit on its circle, `T = m w^2 r` (the element's own mass, 4e-5 of the
    // unit's, left out).
    for (j, t) in sim.model.tethers.iter().enumerate() {
        let r = (v3(&sim.z[sim.model.node(j, 1)..]) - o0.hub_position).norm();
        let load = t.tip_mass * omega.norm_squared() * r;
        let tension = o0.tethers[j].tension_tip;
        assert!(
            (tension / load - 1.0).abs() < 1e-4,
            "tether {}: tension {tension} N against m w^2 r = {load} N",
            j + 1
        );
    }
    let d_body = tb2g.transpose() * d0;
    let cm0 = o0.hub_position + d0;

    let mut worst_p = 0.0f64;
    let mut worst_d = 0.0f64;
    let mut turned = 0.0f64;
    for _ in 0..2000 {
        sim.step().expect("step converges");
        let o = sim.observe();
        worst_p = worst_p.max((o.momentum - p0).norm() / p0.norm());
        let (m, moment) = mass_and_moment(&sim);
        let cm = o.hub_position + moment / m;
        // The centre of mass moves uniformly, at P / M.
        let drift = cm - (cm0 + p0 / m * sim.t);
        assert!(
            drift.norm() <= 1e-6 * d0.norm(),
            "centre of mass off its line by {drift} at {}",
            sim.t
        );
        // The hub's centre keeps its place in body axes from the centre of mass.
        let tb2g = attitude(&o.euler);
        let off = tb2g.transpose() * (cm - o.hub_position) - d_body;
        worst_d = worst_d.max(off.norm() / d0.norm());
        turned = turned.max((tb2g * d_body - d0).norm() / d0.norm());
    }
    let r_a = sim.model.tethers[1].anchor.xy().norm();
    let swing = 2.0 * 1.5 * 2.0 * (tip_radius - r_a) * (d0.norm() / r_a).atan() / m;
    eprintln!(
        "momentum {worst_p:e}, hub offset {} m, libration bound {swing} m, turned {turned}",
        worst_d * d0.norm()
    );
    assert!(worst_p <= 1e-10, "momentum drift {worst_p:e}");
    let excursion = worst_d * d0.norm();
    assert!(
        excursion <= 1.05 * swing && excursion >= 0.5 * swing,
        "the hub's offset changed by {excursion} m, the libration moves it by up to {swing} m"
    );
    // More than a turn: the offset pointed every way.
    assert!(turned > 1.99, "the offset turned only {turned}");
}

/// Zero crossings' times of a sampled signal (linear between samples).
fn crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    (1..x.len())
        .filter(|&i| (x[i - 1] < 0.0) != (x[i] < 0.0))
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * x[i - 1] / (x[i - 1] - x[i]))
        .collect()
}

/// A tether of half the length librates at its own frequencies. A straight tether of mass
/// `mu L` with a remote unit `m`, hinged at radius `r_a` on a hub spinning at `w`, has first
/// and second mass moments `S = m L + mu L^2 / 2` and `I = m L^2 + mu L^3 / 3` about its
/// anchor; the centrifugal field gives it the in-plane frequency `w sqrt(r_a S / I)` and the
/// out-of-plane one `w sqrt(1 + r_a S / I)`. The hub is made heavy (it does not answer the
/// tethers' pulls) and the tether stiff (its axial vibration, 100 times faster than the spin,
/// does not shift them), so that each tether is that pendulum. Tethers 1 and 2 (10 m and 5 m)
/// librate in the plane, 3 and 4 (10 m and 5 m) out of it: each alone, since an in-plane
/// libration's Coriolis force modulates the tension, and with it the out-of-plane frequency,
/// by about 1 % at 2 deg.
#[test]
fn a_shorter_tether_librates_at_its_own_frequencies() {
    let mut c = fast_closed_sail();
    c.hub.mass_kg = 1e7;
    c.tether.youngs_modulus_pa = 7e12;
    c.tether.initial_alpha_deg = Some(vec![2.0, 2.0, 0.0, 0.0]);
    c.tether.initial_beta_deg = Some(vec![0.0, 0.0, 2.0, 2.0]);
    c.integrator.t_end_s = 60.0;
    for tether in [2, 4] {
        set(
            &mut c,
            TetherOverride {
                tether,
                initial_length_m: Some(5.0),
                ..Default::default()
            },
        );
    }
    let mut sim = Simulation::new(&c);
    let w = 20f64.to_radians();
    // Tether j's in-plane and out-of-plane periods.
    let expect: Vec<(f64, f64)> = (0..4)
        .map(|j| {
            let t = &sim.model.tethers[j];
            let (a, n) = (sim.model.node(j, 0), sim.model.node(j, 1));
            // The pre-stretched length: what librates.
            let l = (v3(&sim.z[n..]) - v3(&sim.z[a..])).norm();
            let mu = t.section.mu * (sim.z[n + 3] - sim.z[a + 3]) / l;
            let (m, r_a) = (t.tip_mass, t.anchor.xy().norm());
            let s = m * l + mu * l * l / 2.0;
            let i = m * l * l + mu * l * l * l / 3.0;
            let period = |f2: f64| std::f64::consts::TAU / (w * f2.sqrt());
            (period(r_a * s / i), period(1.0 + r_a * s / i))
        })
        .collect();
    let (mut t, mut angle) = (vec![], vec![vec![]; 4]);
    while sim.t < 60.0 - 1e-9 {
        sim.step().expect("step converges");
        let o = sim.observe();
        t.push(sim.t);
        for (j, a) in angle.iter_mut().enumerate() {
            a.push(if j < 2 {
                o.tethers[j].alpha
            } else {
                o.tethers[j].beta
            });
        }
    }
    // From the first zero crossing to the third (the tether starts at its largest angle).
    let mut got = Vec::new();
    for (j, x) in angle.iter().enumerate() {
        let c = crossings(&t, x);
        assert!(c.len() >= 3, "tether {}: too few crossings {c:?}", j + 1);
        let (period, want) = (c[2] - c[0], if j < 2 { expect[j].0 } else { expect[j].1 });
        eprintln!("tether {}: {period} s, expected {want} s", j + 1);
        assert!((period / want - 1.0).abs() < 1e-3, "tether {}", j + 1);
        got.push(period);
    }
    // Half the length: visibly its own (1.41 and 1.08 times faster).
    assert!(got[0] / got[1] > 1.3 && got[2] / got[3] > 1.05);
}

/// An override that repeats every shared value builds the same sail: the same timeseries, to
/// the byte, on a deploying, splitting, jammed case.
#[test]
fn an_override_equal_to_the_shared_values_changes_nothing() {
    let mut c = case("J");
    c.integrator.t_end_s = 110.0;
    c.output.interval_s = 1.0;
    let t = &c.tether;
    let same = TetherOverride {
        tether: 1,
        initial_length_m: Some(t.initial_length_m),
        remote_unit_mass_kg: Some(t.remote_unit_mass_kg),
        youngs_modulus_pa: Some(t.youngs_modulus_pa),
        density_kgpm3: Some(t.density_kgpm3),
        diameter_m: Some(t.diameter_m),
        speed_mps: Some(c.deployment.speed_mps),
    };
    let mut with = c.clone();
    set(&mut with, same.clone());
    set(&mut with, TetherOverride { tether: 3, ..same });
    let run = |c: &Case| esail::api::run_in_memory(c, false, &mut || false).unwrap();
    let (a, b) = (run(&c), run(&with));
    assert_eq!(a.summary.status, "completed");
    assert!(a.timeseries.rows() > 100);
    assert_eq!(a.timeseries.names, b.timeseries.names);
    let bits = |c: &esail::api::Columns| -> Vec<Vec<u64>> {
        c.values
            .iter()
            .map(|v| v.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert!(
        bits(&a.timeseries) == bits(&b.timeseries),
        "timeseries differ"
    );
}

/// A reel of its own: tether 2 pays out at 0.1 m/s while the others run at case E's 0.2 m/s,
/// and when its jam (from 20 s to 30 s) clears it runs at its own speed again.
#[test]
fn a_slower_reel_pays_out_at_its_own_speed_also_after_a_jam() {
    let mut c = case("E");
    c.integrator.t_end_s = 40.0;
    c.jams = vec![esail::case::Jam {
        tether: 2,
        time_s: 20.0,
        thrust_off: None,
        release_s: Some(30.0),
    }];
    set(
        &mut c,
        TetherOverride {
            tether: 2,
            speed_mps: Some(0.1),
            ..Default::default()
        },
    );
    let mut sim = Simulation::new(&c);
    let l0 = c.tether.initial_length_m;
    while sim.t < 40.0 - 1e-9 {
        sim.step().expect("step converges");
        let o = sim.observe();
        let t = sim.t;
        let paid2 = 0.1 * (t.min(20.0) + (t - 30.0).max(0.0));
        for (j, paid) in [(0, 0.2 * t), (1, paid2), (2, 0.2 * t)] {
            let got = o.tethers[j].length - l0;
            assert!(
                (got - paid).abs() <= 1e-9 * (1.0 + paid),
                "tether {} paid out {got} m at {t} s, not {paid} m",
                j + 1
            );
        }
    }
}

/// A case with overrides (and a cut) writes out and reads back the same, commented or not.
#[test]
fn overrides_round_trip_through_case_files() {
    let mut c = case("E");
    c.tether.overrides = vec![
        TetherOverride {
            tether: 3,
            initial_length_m: Some(12.5),
            diameter_m: Some(5e-5),
            ..Default::default()
        },
        TetherOverride {
            tether: 1,
            remote_unit_mass_kg: Some(2.0),
            speed_mps: Some(0.15),
            ..Default::default()
        },
    ];
    // With a [[cut]] too, the other array of tables.
    c.cuts = vec![esail::case::Cut {
        tether: 2,
        time_s: 100.0,
        fraction: None,
        p_m: Some(-3.0),
    }];
    for text in [esail::case::to_toml(&c), esail::case::to_toml_commented(&c)] {
        assert!(text.contains("[[tether.override]]"), "{text}");
        assert!(text.contains("[[cut]]"), "{text}");
        let back = esail::case::from_toml_str(&text, "t").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, c);
    }
    // And the values reach the tethers they name.
    let v = |j| c.tether_values(j);
    assert_eq!((v(2).initial_length_m, v(2).diameter_m), (12.5, 5e-5));
    assert_eq!((v(0).remote_unit_mass_kg, v(0).speed_mps), (2.0, 0.15));
    assert_eq!(v(1), {
        let mut shared = c.clone();
        shared.tether.overrides.clear();
        shared.tether_values(1)
    });
}

/// Each bad override exits 2, naming the tether and the key.
#[test]
fn bad_overrides_exit_2_naming_the_tether_and_the_key() {
    let dir = std::env::temp_dir().join(format!("esail-differ-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (case, sets, field, tether) in [
        (
            "A",
            "[{tether=5,remote_unit_mass_kg=3.0}]",
            "tether.override[0].tether",
            "5",
        ),
        (
            "A",
            "[{tether=0,remote_unit_mass_kg=3.0}]",
            "tether.override[0].tether",
            "0",
        ),
        (
            "A",
            "[{tether=2,speed_mps=0.1},{tether=2,diameter_m=1e-4}]",
            "tether.override[1].tether",
            "tether 2",
        ),
        (
            "A",
            "[{tether=3,remote_unit_mass=3.0}]",
            "tether.override[0].remote_unit_mass",
            "tether 3",
        ),
        (
            "A",
            "[{tether=2,remote_unit_mass_kg=-3.0}]",
            "tether.override[0].remote_unit_mass_kg",
            "tether 2",
        ),
        (
            "A",
            "[{tether=4,diameter_m=0.0}]",
            "tether.override[0].diameter_m",
            "tether 4",
        ),
        (
            "A",
            "[{tether=1,youngs_modulus_pa=nan}]",
            "tether.override[0].youngs_modulus_pa",
            "tether 1",
        ),
        (
            "A",
            "[{tether=1,density_kgpm3=-1}]",
            "tether.override[0].density_kgpm3",
            "tether 1",
        ),
        (
            "A",
            "[{tether=2,initial_length_m=0}]",
            "tether.override[0].initial_length_m",
            "tether 2",
        ),
        // A tether of its own that reels in needs the length where it stops.
        (
            "E",
            "[{tether=2,speed_mps=-0.1}]",
            "deployment.min_length_m",
            "tether 2",
        ),
        (
            "E",
            "[{tether=2,speed_mps=nan}]",
            "tether.override[0].speed_mps",
            "tether 2",
        ),
        (
            "A",
            "[{tether=2,remote_unit_mass_kg=\"heavy\"}]",
            "tether.override[0].remote_unit_mass_kg",
            "",
        ),
        // Relations the shared keys have: a target beyond each start, a pre-stretch that
        // exists.
        (
            "A",
            "[{tether=2,initial_length_m=1e9}]",
            "tether.prestretch",
            "tether 2",
        ),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
            .args(["run", "--case", case, "--set"])
            .arg(format!("tether.override={sets}"))
            .args(["--set", "integrator.t_end_s=0.01", "--out", "o"])
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{sets}: {err}");
        assert!(err.contains(field), "{sets}: {err}");
        assert!(err.contains(tether), "{sets}: {err}");
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
        .args([
            "run",
            "--case",
            "E",
            "--set",
            "deployment.target_length_m=100",
            "--set",
        ])
        .arg("tether.override=[{tether=3,initial_length_m=200}]")
        .args(["--out", "o"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("deployment.target_length_m") && err.contains("tether 3"),
        "{err}"
    );
    assert!(err.contains("tether.override[0].initial_length_m"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
