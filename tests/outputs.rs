//! Run directories: rows flushed as they come, checkpoints that resume bit for bit, and
//! VTK snapshots that ParaView can read (checked here by reading them back).

mod common;

use common::case;
use esail::observe::Observation;
use esail::output::run_dir::RunDir;
use esail::sim::{Simulation, Sink, Window};
use esail::system::Model;
use std::path::PathBuf;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("esail-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Delegates to a run directory and "dies" (returns an error) once `t` passes `kill_at`.
struct Dies {
    inner: RunDir,
    kill_at: f64,
}

impl Sink for Dies {
    fn row(&mut self, m: &Model, o: &Observation, w: &Window) -> anyhow::Result<()> {
        self.inner.row(m, o, w)
    }
    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.inner.after_step(sim)?;
        anyhow::ensure!(sim.t < self.kill_at, "killed");
        Ok(())
    }
}

#[test]
fn a_resumed_run_is_bit_identical_to_an_uninterrupted_one() {
    resumed_run_is_bit_identical(false, false);
}

#[test]
fn a_resumed_adaptive_run_is_bit_identical_to_an_uninterrupted_one() {
    resumed_run_is_bit_identical(true, false);
}

#[test]
fn a_run_resumed_after_merges_is_bit_identical_to_an_uninterrupted_one() {
    resumed_run_is_bit_identical(true, true);
}

fn resumed_run_is_bit_identical(adaptive: bool, merge: bool) {
    // Deploying with splits (the mesh changes between checkpoint and end) and a jam; or
    // (`merge`) without the jam, the initial 10 m split into 2.5 m elements beyond the bound
    // of 3, so that merges come first and the checkpoint holds a merged mesh.
    let mut c = case(if merge { "E" } else { "J" });
    if adaptive {
        c.integrator.step = "adaptive".into();
    }
    c.deployment.element_length_m = 5.0;
    if merge {
        c.deployment.element_length_m = 2.5;
        c.deployment.max_elements = Some(3);
    } else {
        c.jams[0].time_s = 3.3;
    }
    c.integrator.dt_s = 1e-3;
    c.integrator.t_end_s = 8.0;
    c.output.interval_s = 0.1;
    c.output.checkpoint_interval_s = Some(1.0);
    c.output.geometry_interval_s = Some(1.0);
    c.output.vtk_interval_s = Some(2.0);

    let tag = match (adaptive, merge) {
        (_, true) => "-merge",
        (true, _) => "-adaptive",
        _ => "",
    };
    let whole = temp(&format!("whole{tag}"));
    let mut sink = RunDir::create(&whole, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    sink.start(&sim).unwrap();
    let o1 = sim.run(&mut sink).unwrap();
    sink.finish(&o1).unwrap();

    let part = temp(&format!("part{tag}"));
    let mut sink = Dies {
        inner: RunDir::create(&part, &c, true).unwrap(),
        kill_at: 5.5,
    };
    let mut sim2 = Simulation::new(&c);
    sink.inner.start(&sim2).unwrap();
    assert!(sim2.run(&mut sink).is_err());
    // The checkpoint is at t = 5 s; the files hold rows past it, which resume cuts away.
    let (mut sink, mut sim3) = RunDir::resume(&part, true).unwrap();
    assert!((sim3.t - 5.0).abs() < 1e-9, "resumed at {}", sim3.t);
    let o3 = sim3.run(&mut sink).unwrap();
    sink.finish(&o3).unwrap();

    assert!(o1.splits > 0);
    if merge {
        assert!(o1.merges > 0);
        assert_eq!(o1.merges, o3.merges);
        assert_eq!(o1.merge_energy, o3.merge_energy);
    }
    if adaptive {
        // The steps really were adaptive: longer than dt_s somewhere.
        assert!(o1.dt_max > c.integrator.dt_s, "dt_max {}", o1.dt_max);
        assert_eq!(o1.rejected, o3.rejected);
    }
    assert_eq!(sim.z, sim3.z, "final states differ");
    assert_eq!(o1.steps, o3.steps);
    assert_eq!(o1.newton_iters_total, o3.newton_iters_total);
    for f in ["timeseries.csv", "geometry.csv", "geometry.pvd"] {
        let (a, b) = (
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs");
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&part);
}

fn numbers(xml: &str, name: &str) -> Vec<f64> {
    let start = xml.find(&format!("Name=\"{name}\"")).expect(name);
    let open = start + xml[start..].find('>').unwrap() + 1;
    let close = open + xml[open..].find('<').unwrap();
    xml[open..close]
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect()
}

/// The point coordinates of a `.vtp` file.
fn points(xml: &str) -> Vec<f64> {
    let open = xml.find("<Points><DataArray").unwrap();
    let open = open + xml[open..].find('>').unwrap() + 1;
    let open = open + xml[open..].find('>').unwrap() + 1;
    let close = open + xml[open..].find('<').unwrap();
    xml[open..close]
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect()
}

#[test]
fn vtk_snapshots_read_back_to_the_hub_frame_geometry() {
    let mut c = case("C");
    c.deployment.element_length_m = 4.0;
    c.integrator.dt_s = 5e-3;
    c.integrator.t_end_s = 2.0;
    c.output.vtk_interval_s = Some(1.0);
    let dir = temp("vtk");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    sink.start(&sim).unwrap();
    let out = sim.run(&mut sink).unwrap();
    sink.finish(&out).unwrap();
    let pvd = std::fs::read_to_string(dir.join("geometry.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "snapshots at 0, 1, 2 s");
    let last = std::fs::read_to_string(dir.join("vtk/geometry_000002.vtp")).unwrap();
    let nodes = esail::output::geometry::nodes(&sim.model, &sim.z, true);
    let n_nodes: usize = sim.model.tethers.iter().map(|t| t.nodes()).sum();
    assert_eq!(nodes.len(), n_nodes);
    assert!(last.contains(&format!("NumberOfPoints=\"{n_nodes}\"")));
    let xyz = points(&last);
    assert_eq!(xyz.len(), 3 * n_nodes);
    for (i, n) in nodes.iter().enumerate() {
        for k in 0..3 {
            assert!((xyz[3 * i + k] - n.x[k]).abs() <= 1e-12 * n.x.norm());
        }
    }
    // Hub frame: tether 1's drum node sits at its anchor (2, 0, 0).
    assert!((nodes[0].x - nalgebra::Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-9);
    let time = numbers(&last, "TIME");
    assert_eq!(time, vec![2.0]);
    let p = numbers(&last, "material_coordinate_m");
    assert_eq!(p.len(), n_nodes);
    // The remote units are vertices: the last node of each tether.
    let tethers = sim.model.tethers.len();
    assert!(last.contains(&format!("NumberOfVerts=\"{tethers}\"")));
    let verts = &last[last.find("<Verts>").unwrap()..];
    let tips: Vec<f64> = numbers(verts, "connectivity");
    let mut end = 0;
    for (j, t) in sim.model.tethers.iter().enumerate() {
        end += t.nodes();
        assert_eq!(tips[j], (end - 1) as f64);
    }
    // The hub is a second piece: two rim circles at the hub radius and three axes.
    let hub = &last[last.rfind("<Piece").unwrap()..];
    assert!(hub.contains("NumberOfLines=\"5\""), "{hub}");
    let xyz = points(hub);
    let (r, h) = (c.hub.radius_m, c.hub.height_m);
    let rim = 3 * 2 * 33;
    for q in xyz[..rim].chunks(3) {
        assert!((q[0].hypot(q[1]) - r).abs() < 1e-12 && (q[2].abs() - 0.5 * h).abs() < 1e-12);
    }
    assert_eq!(xyz.len(), rim + 3 * 6);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_numerical_failure_is_reported_and_leaves_valid_outputs() {
    // An unreachable tolerance: Newton cannot converge, the step is halved to its limit, and
    // the run fails on its first step.
    let mut c = case("A");
    c.integrator.tolerance = 1e-300;
    c.integrator.max_iterations = 2;
    c.integrator.t_end_s = 1.0;
    let dir = temp("fail");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    let out = sim.run(&mut sink).unwrap();
    let summary = sink.finish(&out).unwrap();
    assert!(summary.failed());
    for needle in ["t = 0", "dt = 0.0005", "halved", "residual history"] {
        assert!(
            summary.message.contains(needle),
            "message lacks {needle:?}: {}",
            summary.message
        );
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "failed");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 2, "header and the t = 0 row");
    assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_that_dies_partway_leaves_whole_snapshots_listed_up_to_its_checkpoint() {
    // Snapshots every 0.25 s, a checkpoint every second, and the sink dies at 2.6 s, well
    // within a second of wall time: the collection is rewritten at most once a wall second,
    // so only the checkpoint at 2 s can have listed the snapshots up to it.
    let mut c = case("C");
    c.integrator.dt_s = 5e-3;
    c.integrator.t_end_s = 4.0;
    c.output.interval_s = 0.25;
    c.output.vtk_interval_s = Some(0.25);
    c.output.checkpoint_interval_s = Some(1.0);
    let dir = temp("vtk-dies");
    let mut sink = Dies {
        inner: RunDir::create(&dir, &c, true).unwrap(),
        kill_at: 2.6,
    };
    let mut sim = Simulation::new(&c);
    sink.inner.start(&sim).unwrap();
    assert!(sim.run(&mut sink).is_err());
    let pvd = std::fs::read_to_string(dir.join("geometry.pvd")).unwrap();
    assert!(pvd.ends_with("</Collection>\n</VTKFile>\n"), "{pvd}");
    let listed: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|r| r.split('"').next().unwrap())
        .collect();
    // At least the snapshots at 0, 0.25, ..., 2 s; each listed one whole.
    assert!(listed.len() >= 9, "{pvd}");
    for f in &listed {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(text.ends_with("</VTKFile>\n"), "{f} is not whole");
    }
    // Every snapshot written, listed or not yet, is whole, and none is left half-made.
    for e in std::fs::read_dir(dir.join("vtk")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        assert!(!name.starts_with('.'), "a temporary file is left: {name}");
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.ends_with("</VTKFile>\n"), "{name} is not whole");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `kB` field of `/proc/self/status`, in bytes (`None` off Linux).
fn proc_status_bytes(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kib * 1024)
}

#[test]
fn summary_json_gives_the_peak_memory_of_the_run() {
    let mut c = case("A");
    c.integrator.t_end_s = 0.1;
    let dir = temp("peak-rss");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    let out = sim.run(&mut sink).unwrap();
    let resident = proc_status_bytes("VmRSS");
    sink.finish(&out).unwrap();
    let high_water = proc_status_bytes("VmHWM");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let peak = json["peak_rss_bytes"]
        .as_u64()
        .unwrap_or_else(|| panic!("no peak_rss_bytes in {json}"));
    // More than a process's code and data, less than this machine could hold.
    assert!(peak > 1 << 20 && peak < 1 << 36, "{peak}");
    // Bytes, not kilobytes: about what was resident before it was read, or more, and at most
    // about the kernel's high-water mark after (both of this process, which the other tests
    // share; a factor 2 either way spares the kernel's approximate per-CPU counters and misses
    // no unit error, which is a factor 1024).
    if let (Some(resident), Some(high_water)) = (resident, high_water) {
        assert!(
            resident / 2 <= peak && peak <= high_water * 2,
            "{resident} / 2 <= {peak} <= 2 x {high_water}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_adaptive_step_below_dt_min_fails_and_leaves_valid_outputs() {
    // Newton cannot converge: each rejection shrinks the step by 4, below dt_min_s at once.
    let mut c = case("A");
    c.integrator.step = "adaptive".into();
    c.integrator.tolerance = 1e-300;
    c.integrator.max_iterations = 2;
    c.integrator.dt_min_s = 1e-4;
    c.integrator.t_end_s = 1.0;
    let dir = temp("fail-adaptive");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    let out = sim.run(&mut sink).unwrap();
    let summary = sink.finish(&out).unwrap();
    assert!(summary.failed());
    for needle in ["t = 0", "dt_min_s", "Newton failed"] {
        assert!(
            summary.message.contains(needle),
            "message lacks {needle:?}: {}",
            summary.message
        );
    }
    assert!(summary.rejected_steps >= 1);
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 2, "header and the t = 0 row");
    assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_adaptive_keys_exit_2_naming_the_field() {
    let dir = temp("bad-adaptive-keys");
    std::fs::create_dir_all(&dir).unwrap();
    for (sets, field) in [
        (&["integrator.rtol=0"][..], "integrator.rtol"),
        (&["integrator.rtol=nan"], "integrator.rtol"),
        (&["integrator.atol=-1e-9"], "integrator.atol"),
        (&["integrator.atol=inf"], "integrator.atol"),
        (
            &["integrator.dt_min_s=0.1", "integrator.dt_max_s=0.01"],
            "integrator.dt_min_s",
        ),
        (&["integrator.step=\"rk4\""], "integrator.step"),
        (&["deployment.max_elements=0"], "deployment.max_elements"),
    ] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_esail"));
        cmd.args([
            "run",
            "--case",
            "A",
            "--set",
            "integrator.step=\"adaptive\"",
        ]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let o = cmd.args(["--out", "o"]).current_dir(&dir).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {err}");
        assert!(err.contains(field), "{sets:?}: {err}");
        assert!(!dir.join("o").exists(), "{sets:?} started a run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vtk_snapshots_can_be_written_in_the_encke_frame() {
    let mut c = case("A");
    c.integrator.dt_s = 5e-3;
    c.integrator.t_end_s = 1.0;
    c.output.vtk_interval_s = Some(1.0);
    c.output.vtk_frame = Some("encke".into());
    esail::case::validate(&c).unwrap();
    let dir = temp("vtk-encke");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    sink.start(&sim).unwrap();
    let out = sim.run(&mut sink).unwrap();
    sink.finish(&out).unwrap();
    let last = std::fs::read_to_string(dir.join("vtk/geometry_000001.vtp")).unwrap();
    let xyz = points(&last);
    // Node 1 of tether 1, as integrated (relative to the reference orbit, G axes).
    let b = sim.model.node(0, 0);
    for (k, x) in xyz.iter().take(3).enumerate() {
        assert!((x - sim.z[b + k]).abs() <= 1e-12 * 10.0);
    }
    let _ = std::fs::remove_dir_all(&dir);

    c.output.vtk_frame = Some("body".into());
    let err = esail::case::validate(&c).unwrap_err().to_string();
    assert!(err.contains("output.vtk_frame"), "{err}");
}

#[test]
fn binary_vtk_holds_the_same_arrays_as_ascii() {
    let mut c = case("C");
    c.integrator.dt_s = 5e-3;
    c.integrator.t_end_s = 0.01;
    c.output.vtk_interval_s = Some(0.005);
    c.output.vtk_binary = true;
    esail::case::validate(&c).unwrap();
    let dir = temp("vtkbin");
    let mut sink = RunDir::create(&dir, &c, true).unwrap();
    let mut sim = Simulation::new(&c);
    sink.start(&sim).unwrap();
    let out = sim.run(&mut sink).unwrap();
    sink.finish(&out).unwrap();
    let written = std::fs::read(dir.join("vtk/geometry_000002.vtp")).unwrap();
    use esail::output::geometry;
    let nodes = geometry::nodes(&sim.model, &sim.z, true);
    let hub = geometry::hub_outline(&sim.model, &sim.z, true);
    let xml = geometry::vtp(sim.t, &nodes, &hub);
    assert_eq!(written, geometry::appended(&xml));
    // Decode every appended array and compare it with the ASCII values, in order.
    let marker = b"<AppendedData encoding=\"raw\">_";
    let start = written
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap();
    let head = std::str::from_utf8(&written[..start]).unwrap();
    let blob = &written[start + marker.len()..];
    let ascii: Vec<&str> = xml.split("<DataArray ").skip(1).collect();
    let binary: Vec<&str> = head.split("<DataArray ").skip(1).collect();
    assert_eq!(ascii.len(), binary.len());
    for (a, b) in ascii.iter().zip(&binary) {
        let values: Vec<f64> = a[a.find('>').unwrap() + 1..a.find('<').unwrap()]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        let off: usize = b
            .split("offset=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let len = u32::from_le_bytes(blob[off..off + 4].try_into().unwrap()) as usize;
        let data = &blob[off + 4..off + 4 + len];
        let decoded: Vec<f64> = if b.contains("Int32") {
            data.chunks(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as f64)
                .collect()
        } else {
            data.chunks(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        assert_eq!(decoded, values, "{}", &b[..b.find('>').unwrap()]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
