//! Tangential thrust and jams (MODEL.md section 8).

mod common;

use common::{Scratch, case, closed};
use esail::observe::Observation;
use esail::sim::{Simulation, Sink, Window};
use esail::system::Model;
use nalgebra::Vector3;

/// Torque of the thrusts about the system's centre of mass, in G axes.
fn thrust_torque(sim: &Simulation, cm: &Vector3<f64>) -> Vector3<f64> {
    let m = &sim.model;
    let att = Vector3::new(sim.z[6], sim.z[7], sim.z[8]);
    let tb2g = esail::hub::attitude(&att);
    let mut tau = Vector3::zeros();
    for (j, t) in m.tethers.iter().enumerate() {
        let b = m.node(j, t.elements());
        let x = Vector3::new(sim.z[b], sim.z[b + 1], sim.z[b + 2]);
        tau += (x - cm).cross(&(tb2g * t.spin_direction() * t.thrust));
    }
    tau
}

fn centre_of_mass(sim: &Simulation) -> Vector3<f64> {
    // Symmetric sail, net thrust force zero: the centre of mass does not move from the hub
    // centre by more than round-off, and the torque is the same about any point.
    Vector3::new(sim.z[0], sim.z[1], sim.z[2])
}

#[test]
fn thrust_adds_the_angular_momentum_of_its_torque() {
    // A closed sail (no gravity, no control torque, drums at rest) plus the thrusts: the
    // only external torque is the thrusts', so dL/dt = tau exactly.
    let mut c = closed(case("A"));
    c.thrust.force_n = 0.005;
    c.integrator.tolerance = 1e-13;
    let mut sim = Simulation::new(&c);
    let l0 = sim.observe().angular_momentum;
    let mut integral = Vector3::zeros();
    let mut tau_prev = thrust_torque(&sim, &centre_of_mass(&sim));
    let dt = c.integrator.dt_s;
    for _ in 0..10_000 {
        sim.step().unwrap();
        let tau = thrust_torque(&sim, &centre_of_mass(&sim));
        integral += (tau + tau_prev) * (0.5 * dt);
        tau_prev = tau;
    }
    let dl = sim.observe().angular_momentum - l0;
    // 4 x 0.005 N x 12 m x 5 s = 1.2 kg m^2/s about the spin axis.
    assert!(dl.norm() > 1.0);
    assert!(
        (dl - integral).norm() <= 1e-6 * integral.norm(),
        "dL {dl} vs integral {integral}"
    );
}

#[derive(Default)]
struct StepTimes {
    times: Vec<f64>,
    rows: Vec<Observation>,
}

impl Sink for StepTimes {
    fn row(&mut self, _m: &Model, o: &Observation, _w: &Window) -> anyhow::Result<()> {
        self.rows.push(o.clone());
        Ok(())
    }
    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.times.push(sim.t);
        Ok(())
    }
}

#[test]
fn a_jam_stops_one_drum_and_its_thrust_on_a_step_boundary() {
    let mut c = case("J");
    let t_jam = 1.2345;
    c.jams[0].time_s = t_jam;
    c.integrator.dt_s = 1e-3;
    c.integrator.t_end_s = 4.0;
    c.output.interval_s = 0.1;
    let mut sim = Simulation::new(&c);
    let mut sink = StepTimes::default();
    sim.run(&mut sink).unwrap();
    assert!(sink.times.contains(&t_jam), "no step ends at the jam time");
    let length_at_jam = 10.0 + 0.2 * t_jam;
    for o in sink.rows.iter().filter(|o| o.t >= t_jam) {
        assert!(
            (o.tethers[0].length - length_at_jam).abs() < 1e-12,
            "t {}: {}",
            o.t,
            o.tethers[0].length
        );
        for t in &o.tethers[1..] {
            assert!((t.length - (10.0 + 0.2 * o.t)).abs() < 1e-9);
        }
    }
    assert_eq!(sim.model.tethers[0].thrust, 0.0);
    assert!(sim.model.tethers[0].drum.jammed());
    assert!(
        sim.model.tethers[1..]
            .iter()
            .all(|t| t.thrust == 0.005 && t.drum.speed_at(sim.t) == 0.2)
    );
    // The hub keeps the mass it had at the jam for tether 1's part.
    let mu = sim.model.tethers[0].section.mu;
    let expect = c.hub.mass_kg - mu * (0.2 * t_jam) - 3.0 * mu * 0.2 * 4.0;
    assert!((sim.model.hub_mass(4.0) - expect).abs() < 1e-12 * expect);
}

#[test]
fn a_jam_that_clears_deploys_the_rest_of_its_target() {
    // Case E's drums (0.2 m/s) with 5 s ramps and 10 m to pay out (stopping at 55 s);
    // tether 2 jams at 20 s, 3.5 m out, its thrust off, and clears at 30 s: its drum ramps
    // up again and pays out the other 6.5 m by 30 + 6.5 / 0.2 + 5 = 67.5 s, 16 m deployed at
    // 45 s (3.5 + 0.2 (15 - 2.5) m out). Stopped after the release and resumed from its
    // checkpoint, the run is the uninterrupted one, bit for bit.
    let mut c = case("E");
    c.deployment.target_length_m = Some(20.0);
    c.deployment.ramp_s = Some(5.0);
    c.integrator.step = "adaptive".into();
    c.integrator.t_end_s = 80.0;
    c.output.interval_s = 5.0;
    c.output.checkpoint_interval_s = Some(5.0);
    c.jams = vec![esail::case::Jam {
        tether: 2,
        time_s: 20.0,
        thrust_off: Some(true),
        release_s: Some(30.0),
    }];
    let dir = |name: &str| Scratch::new(&format!("jam-{name}"));
    let whole = dir("whole");
    let (mut sink, mut sim) = esail::api::start_dir(&c, &whole, true, false).unwrap();
    let all = esail::api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(all.status, "completed");
    drop(sink);
    let rows = esail::api::Columns::read_csv(&whole.join("timeseries.csv")).unwrap();
    let col = |name: &str| rows.column(name).unwrap_or_else(|| panic!("no {name}"));
    let (t, length, thrust) = (col("t_s"), col("length_m_2"), col("thrust_n_2"));
    let row = |at: f64| t.iter().position(|&x| (x - at).abs() < 1e-9).unwrap();
    let (jammed, cleared) = (row(25.0), row(45.0));
    assert!(
        (length[jammed] - 13.5).abs() < 1e-9,
        "jammed at {} m",
        length[jammed]
    );
    assert_eq!(thrust[jammed], 0.0, "the jam switched the thrust off");
    assert!(
        (length[cleared] - 16.0).abs() < 1e-9,
        "{} m at 45 s",
        length[cleared]
    );
    assert!(thrust[cleared] > 0.0, "the thrust is back on");
    for j in 1..=4 {
        let l = *col(&format!("length_m_{j}")).last().unwrap();
        assert!((l - 20.0).abs() < 1e-9, "tether {j}: {l} m at the end");
    }

    // The steps to 40 s, after the release: those of the same run ending there (40 s is a
    // row, landed on either way).
    let mut short = c.clone();
    short.integrator.t_end_s = 40.0;
    let k = esail::api::run_in_memory(&short, false, &mut || false)
        .unwrap()
        .summary
        .steps;
    let part = dir("part");
    let (mut sink, mut sim) = esail::api::start_dir(&c, &part, true, false).unwrap();
    let mut calls = 0;
    let mut stop = || {
        calls += 1;
        calls >= k
    };
    let partial = esail::api::execute(&mut sim, &mut sink, &mut stop).unwrap();
    assert_eq!(partial.status, "interrupted");
    assert!(
        sim.t > 30.0 && sim.t < 55.0,
        "stopped at {} s, not between the release and the stop",
        sim.t
    );
    drop(sink);
    let (mut sink, mut sim) = esail::output::run_dir::RunDir::resume(&part, true).unwrap();
    esail::api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    drop(sink);
    let (a, b) = (
        std::fs::read(whole.join("timeseries.csv")).unwrap(),
        std::fs::read(part.join("timeseries.csv")).unwrap(),
    );
    assert!(a == b, "the resumed run's rows differ");
}
