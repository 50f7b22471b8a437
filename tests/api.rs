//! The library API: a run in memory gives the columns of the run directory's CSV files to the
//! bit, and a run stopped on request resumes to the same files as one that was not.

mod common;

use common::{Scratch, case};
use esail::api::{self, Columns};
use esail::case::Case;
use esail::output::run_dir::RunDir;

fn temp(name: &str) -> Scratch {
    Scratch::new(&format!("api-{name}"))
}

/// A short deployment with splits, geometry output and checkpoints.
fn splitting() -> Case {
    let mut c = case("C");
    c.deployment.element_length_m = 2.0;
    c.integrator.dt_s = 1e-3;
    c.integrator.t_end_s = 3.0;
    c.output.interval_s = 0.1;
    c.output.geometry_interval_s = Some(1.0);
    c.output.checkpoint_interval_s = Some(1.0);
    c
}

fn bits(c: &Columns) -> Vec<Vec<u64>> {
    c.values
        .iter()
        .map(|v| v.iter().map(|x| x.to_bits()).collect())
        .collect()
}

fn run_dir(c: &Case, dir: &std::path::Path) -> esail::output::summary::Summary {
    let (mut sink, mut sim) = api::start_dir(c, dir, true, false).unwrap();
    api::execute(&mut sim, &mut sink, &mut || false).unwrap()
}

#[test]
fn a_run_in_memory_holds_the_run_directory_csv_to_the_bit() {
    let c = splitting();
    let mem = api::run_in_memory(&c, false, &mut || false).unwrap();
    let dir = temp("mem");
    let summary = run_dir(&c, &dir);
    assert!(summary.splits > 0, "the case must split");
    assert_eq!(mem.summary.splits, summary.splits);
    assert_eq!(mem.summary.status, "completed");

    let ts = Columns::read_csv(&dir.join("timeseries.csv")).unwrap();
    assert_eq!(mem.timeseries.names, ts.names);
    assert_eq!(ts.rows(), 31, "rows at t = 0, 0.1, ..., 3");
    assert_eq!(bits(&mem.timeseries), bits(&ts));
    let geo = Columns::read_csv(&dir.join("geometry.csv")).unwrap();
    let mem_geo = mem.geometry.expect("geometry output is on");
    assert_eq!(mem_geo.names, geo.names);
    assert!(geo.rows() > 0);
    assert_eq!(bits(&mem_geo), bits(&geo));
}

#[test]
fn a_run_stopped_on_request_resumes_to_the_same_files() {
    let c = splitting();
    let whole = temp("whole");
    run_dir(&c, &whole);

    let part = temp("part");
    let (mut sink, mut sim) = api::start_dir(&c, &part, true, false).unwrap();
    let mut polls = 0;
    let mut stop = || {
        polls += 1;
        polls == 1700
    };
    let partial = api::execute(&mut sim, &mut sink, &mut stop).unwrap();
    assert_eq!(partial.status, "interrupted");
    assert_eq!(partial.steps, 1700);
    drop(sink); // the lock
    let summary = std::fs::read_to_string(part.join("summary.json")).unwrap();
    assert!(summary.contains("\"interrupted\""), "{summary}");

    let (mut sink, mut sim) = RunDir::resume(&part, true).unwrap();
    assert_eq!(
        sim.steps, 1700,
        "resumed from the interruption, not the last checkpoint"
    );
    let end = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(end.status, "completed");
    for f in ["timeseries.csv", "geometry.csv"] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(part.join(f)).unwrap();
        assert!(a == b, "{f} differs");
    }
}

#[test]
fn a_run_in_memory_stopped_on_request_keeps_its_rows() {
    let mut c = splitting();
    c.output.geometry_interval_s = None;
    let mut polls = 0;
    let mut stop = || {
        polls += 1;
        polls == 550
    };
    let partial = api::run_in_memory(&c, false, &mut stop).unwrap();
    assert_eq!(partial.summary.status, "interrupted");
    assert!(partial.geometry.is_none());
    let t = partial.timeseries.column("t_s").unwrap();
    assert_eq!(t.len(), 6, "rows at t = 0, 0.1, ..., 0.5");
}

/// The unstretched 4 x 8 mesh of case A with 1 kg tips, no controller and no gravity: its
/// tethers ring between slack and taut.
fn ringing_mesh() -> Case {
    let mut c = case("A");
    c.tether.initial_elements = 8;
    c.tether.prestretch = false;
    c.tether.remote_unit_mass_kg = 1.0;
    c.spin.control = false;
    c.orbit.gravity = false;
    c
}

/// Run `c` into `dir`, stopped on request after `cut` steps.
fn interrupt_after(c: &Case, dir: &std::path::Path, cut: usize) {
    let (mut sink, mut sim) = api::start_dir(c, dir, true, false).unwrap();
    let mut polls = 0;
    let mut stop = || {
        polls += 1;
        polls == cut
    };
    let partial = api::execute(&mut sim, &mut sink, &mut stop).unwrap();
    assert_eq!(partial.status, "interrupted");
}

fn assert_same_timeseries(whole: &std::path::Path, part: &std::path::Path) {
    let a = std::fs::read(whole.join("timeseries.csv")).unwrap();
    let b = std::fs::read(part.join("timeseries.csv")).unwrap();
    assert!(a == b, "timeseries.csv differs after resuming");
}

/// The cost rule's rent on the reused factors is part of a checkpoint: a run of the ringing
/// unstretched mesh stopped mid-way and resumed refreshes where the whole run does.
#[test]
fn a_run_refreshing_by_cost_stopped_and_resumed_is_the_whole_run() {
    let mut c = ringing_mesh();
    c.integrator.refresh = Some("cost".into());
    c.integrator.t_end_s = 6.0;
    c.output.interval_s = 0.05;
    let whole = temp("rent-whole");
    run_dir(&c, &whole);

    // Cut at the first step from 2.5 s on that leaves a rent of a third of the price.
    let mut probe = esail::sim::Simulation::new(&c);
    let mut cut = 0;
    while cut < 5000 || probe.integrator.state().refresh_rent < Some(10.0) {
        probe.step().unwrap();
        cut += 1;
    }
    let part = temp("rent-part");
    interrupt_after(&c, &part, cut);
    let checkpoint = std::fs::read_to_string(part.join("checkpoint")).unwrap();
    let rent: f64 = checkpoint
        .split("\"refresh_rent\":")
        .nth(1)
        .and_then(|s| s.split([',', '}']).next())
        .and_then(|s| s.parse().ok())
        .expect("the checkpoint holds the rent");
    assert!(rent > 0.0, "a test of the rent needs some at the cut");

    let (mut sink, mut sim) = RunDir::resume(&part, true).unwrap();
    // The rent decides a refresh only when it is near the price, so check it directly too.
    assert_eq!(sim.integrator.state().refresh_rent, Some(rent));
    let end = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(end.status, "completed");
    assert_same_timeseries(&whole, &part);
}

/// The level a burst of slack/taut switches is being stepped at is part of a checkpoint: a
/// run of the ringing unstretched mesh stopped inside a burst and resumed is the whole run.
#[test]
fn a_run_stopped_inside_a_burst_of_switches_and_resumed_is_the_whole_run() {
    let mut c = ringing_mesh();
    c.integrator.t_end_s = 3.0;
    c.output.interval_s = 0.05;
    let whole = temp("burst-whole");
    run_dir(&c, &whole);

    // Cut at the first step from 1 s on after which the next step starts in parts.
    let mut probe = esail::sim::Simulation::new(&c);
    let mut cut = 0;
    while cut < 2000 || probe.state().burst == 0 {
        probe.step().unwrap();
        cut += 1;
        assert!(probe.t < 2.5, "no burst to cut in");
    }
    let part = temp("burst-part");
    interrupt_after(&c, &part, cut);
    let (mut sink, mut sim) = RunDir::resume(&part, true).unwrap();
    assert!(
        sim.state().burst > 0,
        "the checkpoint keeps the burst's level"
    );
    let end = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(end.status, "completed");
    assert_same_timeseries(&whole, &part);
}
