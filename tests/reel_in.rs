//! Reeling in (MODEL.md sections 5-7, docs/model.md "Deployment, splitting and jams"): the
//! ALE element with the drum node moving inwards (`dp_1/dt > 0`) is the reel-out run
//! backwards, the drum element merges into its neighbour keeping mass and momenta, the
//! energy changes by the drums' work alone, the libration law holds a retrieval that the
//! constant thrust does not, and a wrap while reeling in ends the run.

mod common;

use common::{case, closed, rel};
use esail::api::run_in_memory;
use esail::case::Case;
use esail::sim::{Simulation, Status};
use esail::tether::Reel;

/// Every velocity of the state negated: the hub's translation and body rate, each node's
/// position and material-coordinate rates.
fn reversed(sim: &Simulation) -> Vec<f64> {
    let mut z = sim.z.clone();
    for i in 0..3 {
        z[esail::hub::VEL + i] = -z[esail::hub::VEL + i];
        z[esail::hub::RATE + i] = -z[esail::hub::RATE + i];
    }
    for (j, t) in sim.model.tethers.iter().enumerate() {
        for i in 0..t.nodes() {
            let b = sim.model.node(j, i);
            for v in &mut z[b + 4..b + 8] {
                *v = -*v;
            }
        }
    }
    z
}

#[test]
fn reeling_in_is_reeling_out_run_backwards() {
    // Case B closed (one element a tether, no thrust, control or gravity): out at 0.2 m/s for
    // 40 s, 10 m to 18 m. Then every velocity reversed and the drums reeling in at 0.2 m/s:
    // the equations are reversible (no damping; the drum's prescribed p_1 runs back), so 40 s
    // later the state is the start's with its velocities reversed. Each term of the element
    // with dp_1/dt > 0 enters here with the sign the reel-out run gave it; one of the wrong
    // sign would not retrace. The 2-stage Gauss-Legendre step is symmetric, so only Newton's
    // tolerance and round-off separate the two.
    let mut c = closed(case("B"));
    c.integrator.t_end_s = 100.0;
    c.integrator.tolerance = 1e-12;
    let mut sim = Simulation::new(&c);
    let start = reversed(&sim);
    let steps = 80_000;
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let t1 = sim.t;
    sim.z = reversed(&sim);
    for t in &mut sim.model.tethers {
        let paid = t.drum.paid(t1);
        assert!((paid - 8.0).abs() < 1e-9 * 8.0, "{paid}");
        t.reel = Reel::trapezoid(-0.2, 0.0, None);
        t.drum = t.reel.restarted(t1, paid);
    }
    sim.integrator.reset_history();
    sim.integrator.invalidate();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    assert!((sim.t - 2.0 * t1).abs() < 1e-9);
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (j, t) in sim.model.tethers.iter().enumerate() {
        assert!(t.drum.paid(sim.t).abs() < 1e-9);
        for i in 0..t.nodes() {
            let b = sim.model.node(j, i);
            for k in 0..4 {
                dx = dx.max((sim.z[b + k] - start[b + k]).abs());
                dv = dv.max((sim.z[b + 4 + k] - start[b + 4 + k]).abs());
            }
        }
    }
    // Positions and velocities to 1e-10 (m, m/s; measured: 5e-13 m, 2e-12 m/s). Reversible
    // equations retrace whatever the sign of a term even in the rates (the ALE term F_p):
    // that sign the energy balance checks (the out-and-back test below).
    assert!(
        dx < 1e-10 && dv < 1e-10,
        "positions {dx:e} m, velocities {dv:e} m/s"
    );
    let hub = |z: &[f64], i: usize| z[esail::hub::RATE + i];
    for i in 0..3 {
        assert!((hub(&sim.z, i) - hub(&start, i)).abs() < 1e-12);
    }
}

/// Case E closed, on a wide, fast hub (anchors at 20 m, 5 deg/s: the Coriolis lag of 0.2 m/s
/// is 13 deg, which the thrustless tethers hold), reeled out and back by `schedule` with the
/// step `dt`.
fn out_and_back(schedule: Vec<[f64; 2]>, t_end: f64, dt: f64) -> Case {
    let mut c = closed(case("E"));
    c.hub.radius_m = 20.0;
    c.tether.anchors_m = vec![
        [20.0, 0.0, 0.0],
        [0.0, 20.0, 0.0],
        [-20.0, 0.0, 0.0],
        [0.0, -20.0, 0.0],
    ];
    c.spin.rate_degps = [0.0, 0.0, 5.0];
    c.deployment.schedule = Some(schedule);
    c.deployment.min_length_m = Some(5.0);
    c.integrator.t_end_s = t_end;
    c.integrator.dt_s = dt;
    c.output.interval_s = 10.0;
    c
}

#[test]
fn out_and_back_keeps_its_angular_momentum_and_changes_its_energy_by_the_drum_work() {
    // 10 m -> 40 m -> 10 m at 0.2 m/s with 50 s ramps (the same speed out and in), one split
    // and one drum merge a tether. Nothing outside acts: the angular momentum is kept (the
    // model leaves out only the recoil of the material the drum launches along the tether,
    // mu v^2 per tether, against hundreds of kg m^2/s), and the energy changes by the drums'
    // work (and the merges', reported apart). The full 10 m -> 160 m -> 10 m of the same
    // sail: docs/guide/running.md.
    let c = out_and_back(
        vec![
            [0.0, 0.0],
            [50.0, 0.2],
            [150.0, 0.2],
            [200.0, 0.0],
            [250.0, -0.2],
            [350.0, -0.2],
            [400.0, 0.0],
        ],
        400.0,
        1e-3,
    );
    let run = run_in_memory(&c, false, &mut || false).unwrap();
    let s = &run.summary;
    assert_eq!(s.status, "completed", "{}", s.message);
    assert_eq!((s.splits, s.merges), (4, 4));
    let col = |name: &str| run.timeseries.column(name).unwrap().to_vec();
    let length = col("length_m_1");
    assert!((length[length.len() - 1] - 10.0).abs() < 1e-6);
    let max = length.iter().copied().fold(0.0, f64::max);
    assert!((max - 40.0).abs() < 1e-6, "{max}");
    let l = col("angular_momentum_x_kgm2ps");
    let (l0, l1) = (l[0], l[l.len() - 1]);
    assert!(rel(l1, l0) < 1e-6, "angular momentum {l0} -> {l1}");
    let e = col("energy_j");
    let de = e[e.len() - 1] - e[0];
    let work = s.drum_work_j + s.merge_energy_change_j;
    // Out and back again, the drums' work is small (7 mJ of 325 J), but not nothing.
    assert!(s.drum_work_j.abs() > 1e-3, "{}", s.drum_work_j);
    assert!(
        (de - work).abs() <= 1e-4 * s.drum_work_j.abs(),
        "energy change {de} J, drum work {} J, merges {} J",
        s.drum_work_j,
        s.merge_energy_change_j
    );
}

#[test]
fn reeling_in_changes_the_energy_by_the_drum_work_alone() {
    // retrieve-160m closed, 60 s in (160 m -> 148 m, one drum merge a tether): the energy
    // changes by the drums' work, each of its terms included. The kinetic energy the material
    // takes out of the drum element as it crosses the drum node is 6e-6 of the work here (and
    // cancels out and back), so the tolerance is set below it.
    let mut c = closed(case("retrieve-160m"));
    c.thrust.law = None;
    c.integrator.t_end_s = 60.0;
    c.output.interval_s = 10.0;
    let run = run_in_memory(&c, false, &mut || false).unwrap();
    let s = &run.summary;
    assert_eq!((s.status.as_str(), s.merges), ("completed", 4));
    let e = run.timeseries.column("energy_j").unwrap();
    let de = e[e.len() - 1] - e[0];
    let work = s.drum_work_j + s.merge_energy_change_j;
    // Reeling in against the tension puts energy in.
    assert!(s.drum_work_j > 0.5, "{}", s.drum_work_j);
    assert!(
        (de - work).abs() <= 1e-8 * s.drum_work_j,
        "energy change {de} J, drum work {} J, merges {} J",
        s.drum_work_j,
        s.merge_energy_change_j
    );
}

#[test]
fn a_drum_merge_keeps_mass_momentum_and_angular_momentum() {
    // retrieve-160m closed, reeled in until its drum elements are shorter than L_min (10 m of
    // a 20 m element: 50 s at 0.2 m/s), then each drum element merged into its neighbour.
    let mut c = closed(case("retrieve-160m"));
    c.thrust.law = None;
    let mut sim = Simulation::new(&c);
    // Tether 1 has the shortest elements (the stagger), so the others are due first.
    while !sim.model.due_drum_merges(sim.t, &sim.z).contains(&0) {
        sim.step().unwrap();
    }
    assert!((sim.t - 50.0).abs() < 0.01, "{}", sim.t);
    let before = sim.observe();
    let (mass, elements) = (sim.model.hub_mass(sim.t), sim.model.tethers[0].elements());
    let de = sim.apply_merge(0, 1);
    assert_eq!(sim.model.tethers[0].elements(), elements - 1);
    assert_eq!(sim.model.hub_mass(sim.t), mass);
    let after = sim.observe();
    // The drum element now spans node 0 to the old node 2: its material, and the tether's.
    let drum_element = sim.z[sim.model.node(0, 1) + 3] - sim.z[sim.model.node(0, 0) + 3];
    assert!(drum_element > 29.0 && drum_element < 30.0, "{drum_element}");
    let dp = (after.momentum - before.momentum).norm();
    let dl = (after.angular_momentum - before.angular_momentum).norm();
    assert!(dp <= 1e-13, "momentum changed by {dp:e}");
    assert!(
        dl <= 1e-12 * before.angular_momentum.norm(),
        "angular momentum changed by {dl:e}"
    );
    // The energy change is small and reported.
    assert!(de.abs() < 1e-6 * before.energy.abs(), "{de}");
    assert_eq!(sim.run.outcome.merges, 1);
    // The run goes on from the merged mesh, merging the other tethers at the next step's end.
    sim.step().unwrap();
    sim.apply_splits();
    assert!(
        sim.model
            .tethers
            .iter()
            .all(|t| t.elements() == elements - 1)
    );
}

/// The largest |alpha| (deg) of any tether, and how the run ended.
fn max_alpha(c: &Case) -> (f64, String) {
    let run = run_in_memory(c, false, &mut || false).unwrap();
    let max = (1..=c.tether.count)
        .flat_map(|j| {
            run.timeseries
                .column(&format!("alpha_deg_{j}"))
                .unwrap()
                .to_vec()
        })
        .fold(0.0f64, |m, a| m.max(a.abs()));
    (max, run.summary.status)
}

#[test]
fn the_libration_law_holds_a_retrieval_that_the_constant_thrust_lets_grow() {
    // The first 50 s (160 m -> 150 m) of both retrieve-160m runs; the whole 800 s of each is
    // measured in docs/guide/running.md (libration law: 0.009 deg; constant thrust: 30 deg at
    // 10 m, then the wrap).
    let window = |name: &str| {
        let mut c = case(name);
        c.integrator.t_end_s = 50.0;
        c.output.interval_s = 1.0;
        max_alpha(&c)
    };
    let (held, status) = window("retrieve-160m");
    assert_eq!(status, "completed");
    let (grown, _) = window("retrieve-160m-constant");
    // The whole run's reel-in stays under 2e-5 deg (docs/paper-report.md): 1e-3 is a margin
    // of fifty.
    assert!(held <= 1e-3, "{held} deg under the libration law");
    assert!(
        grown > 10.0 * held,
        "constant {grown} deg, libration {held} deg"
    );
}

#[test]
fn a_wrap_while_reeling_in_ends_the_run_wrapped() {
    // Two 20 m elements reeled in at 0.2 m/s with the thrust pushing the way the Coriolis
    // force does: the tethers lead further and further, and wrap before the drums stop.
    let mut c = case("retrieve-160m-constant");
    c.tether.initial_length_m = 40.0;
    c.tether.initial_elements = 2;
    c.thrust.force_n = 0.005;
    c.integrator.t_end_s = 160.0;
    let mut sim = Simulation::new(&c);
    let out = sim.run(&mut Nothing).unwrap();
    assert_eq!(out.status, Status::Wrapped, "{}", out.message);
    let wrap = out.wrap.unwrap();
    // Reeling in: the length at the wrap is what the drum has left, 40 m - 0.2 m/s t.
    assert!(wrap.time_s < 150.0, "{}", wrap.time_s);
    assert!(
        (wrap.length_m - (40.0 - 0.2 * wrap.time_s)).abs() < 1e-3,
        "{} m at {} s",
        wrap.length_m,
        wrap.time_s
    );
    assert_eq!(wrap.angle, "alpha");
}

struct Nothing;

impl esail::sim::Sink for Nothing {
    fn row(
        &mut self,
        _m: &esail::system::Model,
        _o: &esail::observe::Observation,
        _w: &esail::sim::Window,
    ) -> anyhow::Result<()> {
        Ok(())
    }
}

#[test]
fn a_bad_schedule_exits_2_naming_the_key() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
        .args([
            "run",
            "--case",
            "B",
            "-q",
            "--out",
            std::env::temp_dir()
                .join(format!("esail-reel-in-{}", std::process::id()))
                .to_str()
                .unwrap(),
            "--set",
            "deployment.schedule=[[0.0, 0.2], [5.0, 0.1], [5.0, -0.1]]",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("deployment.schedule"), "{err}");
}
