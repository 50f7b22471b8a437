//! Run directories through the CLI: a directory holding a run is never silently mixed with
//! another, a lock keeps two processes apart, Ctrl-C/SIGTERM leave a resumable run, and
//! `resume` extends a run but refuses to change its physics.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("esail-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn esail(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Case A for `t_end` seconds, a row every 0.01 s.
fn short_a(t_end: f64) -> Vec<String> {
    [
        "run",
        "--case",
        "A",
        "-q",
        "--set",
        &format!("integrator.t_end_s={t_end:?}"),
        "--set",
        "output.interval_s=0.01",
    ]
    .map(String::from)
    .to_vec()
}

fn run_a(t_end: f64, extra: &[&str], cwd: &Path) -> Output {
    let mut args = short_a(t_end);
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    esail(&args, cwd)
}

fn last_time(csv: &Path) -> f64 {
    let text = std::fs::read_to_string(csv).unwrap();
    let last = text.lines().last().unwrap();
    last.split(',').next().unwrap().parse().unwrap()
}

#[test]
fn the_peak_memory_in_summary_json_is_the_run_s_own_not_its_parent_s() {
    // This process (the parent) has held 512 MB; the run needs a few. `getrusage`'s
    // `ru_maxrss` would report the parent's image that the run was exec'd from.
    let big = std::hint::black_box(vec![1u8; 512 << 20]);
    assert_eq!(
        big.iter().step_by(4096).map(|&b| b as usize).sum::<usize>(),
        512 << 8
    );
    drop(big);
    let root = temp("peak-rss");
    let o = run_a(0.05, &["--out", "a"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("a/summary.json")).unwrap()).unwrap();
    let peak = summary["peak_rss_bytes"].as_u64().expect("peak_rss_bytes");
    assert!(peak > 1 << 20 && peak < 256 << 20, "{peak} bytes");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_directory_holding_a_run_is_refused_and_force_removes_only_esails_files() {
    let root = temp("force");
    let o = run_a(
        0.02,
        &[
            "--out",
            "o",
            "--set",
            "output.vtk_interval_s=0.01",
            "--set",
            "output.geometry_interval_s=0.01",
        ],
        &root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = root.join("o");
    assert!(dir.join("vtk/geometry_000002.vtp").is_file());
    let before = std::fs::read(dir.join("timeseries.csv")).unwrap();

    let o = run_a(0.01, &["--out", "o"], &root);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let msg = stderr(&o);
    for needle in ["already holds a run", "esail resume o", "--force"] {
        assert!(msg.contains(needle), "{msg}");
    }
    assert_eq!(std::fs::read(dir.join("timeseries.csv")).unwrap(), before);

    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(dir.join("vtk/mine.vtp"), "mine").unwrap();
    let o = esail(&["plot", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("plot.png").is_file());
    let o = run_a(0.01, &["--out", "o", "--force"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    // Nothing of the first run is left, its plot included; the user's files are.
    assert!(!dir.join("plot.png").exists());
    assert!(!dir.join("geometry.csv").exists());
    assert!(!dir.join("geometry.pvd").exists());
    assert!(!dir.join("vtk/geometry_000000.vtp").exists());
    assert!(dir.join("notes.txt").is_file() && dir.join("vtk/mine.vtp").is_file());
    assert!((last_time(&dir.join("timeseries.csv")) - 0.01).abs() < 1e-12);
    assert!(!dir.join("esail.lock").exists(), "the lock is released");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_case_file_runs_into_out_slash_its_stem_and_stdin_is_read_with_a_dash() {
    let root = temp("stem");
    let text = esail(&["case", "A"], &root).stdout;
    std::fs::write(root.join("my.toml"), &text).unwrap();
    let o = esail(
        &["run", "my.toml", "-q", "--set", "integrator.t_end_s=0.005"],
        &root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(root.join("out/my/timeseries.csv").is_file());
    assert!(!root.join("out/A").exists());

    let mut child = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args([
            "run",
            "-",
            "-q",
            "--out",
            "s",
            "--set",
            "integrator.t_end_s=0.005",
        ])
        .current_dir(&root)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), &text).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(root.join("s/timeseries.csv").is_file());
    let _ = std::fs::remove_dir_all(&root);
}

/// `esail args` with this stdin, killed (and the test failed) if it runs past 30 s.
fn esail_within_30_s(args: &[&str], stdin: Stdio, cwd: &Path) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(args)
        .current_dir(cwd)
        .stdin(stdin)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            panic!("esail {args:?} still running after 30 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// An endless input, as a file or on stdin, is refused after a few MB (exit 2, naming it)
/// instead of being read into memory without end.
#[test]
fn endless_case_input_is_refused_naming_it() {
    let root = temp("endless");
    let zero = || Stdio::from(std::fs::File::open("/dev/zero").unwrap());
    for (args, origin) in [
        (["run", "/dev/zero", "-q"], "/dev/zero"),
        (["run", "-", "-q"], "<stdin>"),
    ] {
        let o = esail_within_30_s(&args, zero(), &root);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("{origin}: more than")),
            "{}",
            stderr(&o)
        );
    }
    assert!(!root.join("out").exists());
    let _ = std::fs::remove_dir_all(&root);
}

/// `--threads` above the machine's cores is capped with a warning, and the run goes ahead at
/// once (100,000 threads took minutes to start).
#[test]
fn threads_beyond_the_cores_are_capped_with_a_warning() {
    let root = temp("threads");
    let mut args = vec!["--threads".to_string(), "100000".to_string()];
    args.extend(short_a(0.01));
    args.extend(["--out", "o"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = esail_within_30_s(&args, Stdio::null(), &root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: --threads 100000 is more than the"),
        "{}",
        stderr(&o)
    );
    let o = esail(&["--threads", "1", "cases"], &root);
    assert!(o.status.success() && !stderr(&o).contains("warning"));
    let _ = std::fs::remove_dir_all(&root);
}

/// A run is estimated before it starts: the steps, rows and bytes are printed, and a run
/// over `output.max_bytes` or `integrator.max_steps` is refused (exit 2, with the estimate)
/// before anything is written.
#[test]
fn a_run_far_too_large_is_refused_before_it_starts() {
    let root = temp("large");
    let o = run_a(0.01, &["--out", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    // 20 steps of 0.5 ms, rows at 0, 0.01 s.
    assert!(
        stderr(&o).contains("case A: 20 steps, 2 rows, about"),
        "{}",
        stderr(&o)
    );
    let refused = [
        // 7.5e10 rows: tens of TB.
        (
            &[
                "--set",
                "integrator.dt_s=1e-8",
                "--set",
                "output.interval_s=1e-8",
            ][..],
            &[
                "output.max_bytes",
                "TB of output",
                "7.50e10 rows",
                "interval_s = 1e-8 s",
            ][..],
        ),
        (
            &["--set", "output.max_bytes=1000"][..],
            &["output.max_bytes = 1.0 kB"][..],
        ),
        (
            &[
                "--set",
                "integrator.dt_s=1e-9",
                "--set",
                "output.interval_s=0.5",
            ][..],
            &["integrator.max_steps", "7.50e11 steps"][..],
        ),
    ];
    for (sets, needles) in refused {
        let mut args = vec!["run", "--case", "A", "--out", "big"];
        args.extend(sets);
        let o = esail_within_30_s(&args, Stdio::null(), &root);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {}", stderr(&o));
        for needle in needles {
            assert!(stderr(&o).contains(needle), "{sets:?}: {}", stderr(&o));
        }
        assert!(
            !root.join("big").exists(),
            "{sets:?}: something was written"
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// Input that cannot start: a sail with no pre-stretched equilibrium (it would start past
/// the wrap) exits 2 naming the keys and writes nothing; a first step that fails exits 2
/// with Newton's reason and the keys that set it, instead of "wrapped at t = 0" or a
/// numerical failure of a run that never ran.
#[test]
fn an_initial_state_past_the_wrap_or_a_failing_first_step_exits_2() {
    let root = temp("start");
    let o = run_a(
        0.01,
        &["--out", "o", "--set", "tether.youngs_modulus_pa=1e-300"],
        &root,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    for needle in [
        "tether.prestretch",
        "past the wrap",
        "tether.youngs_modulus_pa",
    ] {
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    assert!(!root.join("o").exists());
    let o = run_a(
        0.01,
        &[
            "--out",
            "o",
            "--set",
            "integrator.max_iterations=1",
            "--set",
            "integrator.tolerance=1e-12",
        ],
        &root,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    for needle in [
        "the first step failed",
        "Newton did not converge",
        "integrator.max_iterations",
    ] {
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_live_lock_is_refused_naming_its_pid_and_a_stale_one_is_taken_over() {
    let root = temp("lock");
    let dir = root.join("o");
    std::fs::create_dir_all(&dir).unwrap();
    // A live process that is not esail's: its pid in the lock.
    let mut other = Command::new("sleep").arg("30").spawn().unwrap();
    std::fs::write(dir.join("esail.lock"), format!("{}\n", other.id())).unwrap();
    let o = run_a(0.005, &["--out", "o"], &root);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&other.id().to_string()),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("timeseries.csv").exists(), "nothing written");
    let o = esail(&["resume", "o"], &root);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&other.id().to_string()),
        "{}",
        stderr(&o)
    );
    other.kill().unwrap();
    other.wait().unwrap();
    // The process is gone: its lock is stale.
    let o = run_a(0.005, &["--out", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dir.join("esail.lock").exists());
    let _ = std::fs::remove_dir_all(&root);
}

/// Start `esail args` (writing to `cut/`) in `root`, and return once it has written a few
/// rows, so that a signal lands mid-run.
fn spawn_until_rows(args: &[String], root: &Path) -> (std::process::Child, libc::pid_t) {
    let child = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(args)
        .current_dir(root)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let csv = root.join("cut/timeseries.csv");
    let start = Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 5 {
        assert!(start.elapsed() < Duration::from_secs(60), "no rows");
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    (child, pid)
}

/// SIGINT or SIGTERM: the step finishes, a checkpoint and an `interrupted` summary are
/// written, the exit code is 128 + the signal, and resume reproduces the uninterrupted run.
fn interrupted_run_resumes_bit_identically(signal: i32, code: i32) {
    let root = temp(&format!("signal{signal}"));
    // Long enough that the signal lands mid-run even on a loaded machine.
    let t_end = 8.0;
    let mut args = short_a(t_end);
    args.extend(["--out", "cut"].map(String::from));
    let (child, pid) = spawn_until_rows(&args, &root);
    let csv = root.join("cut/timeseries.csv");
    // SAFETY: sends a signal to our own child.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
    let summary = std::fs::read_to_string(root.join("cut/summary.json")).unwrap();
    assert!(summary.contains("\"interrupted\""), "{summary}");
    assert!(root.join("cut/checkpoint").is_file());
    let t_cut = last_time(&csv);
    assert!(t_cut < t_end, "the run ended before the signal ({t_cut} s)");

    let o = esail(&["resume", "cut", "-q"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run_a(t_end, &["--out", "whole"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read(&csv).unwrap() == std::fs::read(root.join("whole/timeseries.csv")).unwrap(),
        "timeseries.csv differs after resuming from {t_cut} s"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// A signal repeated at once (GNU `timeout` signals its child, then its process group) is
/// one request: the run still stops after its step with a checkpoint, instead of the repeat
/// ending it as a second Ctrl-C would.
#[test]
fn a_signal_repeated_at_once_still_leaves_a_checkpoint() {
    let root = temp("repeat");
    // Steps of a few milliseconds (4 x 2,000 elements), so that the repeat lands while the
    // step that the first signal waits for is still running.
    let mut args = short_a(1.0);
    args.extend(
        [
            "--out",
            "cut",
            "--set",
            "tether.initial_elements=2000",
            "--set",
            "output.interval_s=0.001",
        ]
        .map(String::from),
    );
    let (child, pid) = spawn_until_rows(&args, &root);
    for _ in 0..2 {
        // SAFETY: sends a signal to our own child.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
        std::thread::sleep(Duration::from_micros(300));
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(root.join("cut/checkpoint").is_file());
    let summary = std::fs::read_to_string(root.join("cut/summary.json")).unwrap();
    assert!(summary.contains("\"interrupted\""), "{summary}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn sigint_leaves_a_resumable_run_and_exits_130() {
    interrupted_run_resumes_bit_identically(libc::SIGINT, 130);
}

#[test]
fn sigterm_leaves_a_resumable_run_and_exits_143() {
    interrupted_run_resumes_bit_identically(libc::SIGTERM, 143);
}

#[test]
fn resume_extends_a_run_and_refuses_to_change_its_physics() {
    let root = temp("extend");
    let dir = root.join("o");
    let o = run_a(0.02, &["--out", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = dir.join("timeseries.csv");

    // Completed, nothing new: says so, exits 0, changes nothing.
    let before = std::fs::read(&csv).unwrap();
    let summary = std::fs::read(dir.join("summary.json")).unwrap();
    let o = esail(&["resume", "o", "-q"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("nothing to do"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&csv).unwrap(), before);
    assert_eq!(std::fs::read(dir.join("summary.json")).unwrap(), summary);

    // The physics cannot change, by --set or by editing case.toml.
    let o = esail(&["resume", "o", "--set", "tether.count=3"], &root);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("tether.count"), "{}", stderr(&o));
    let toml = std::fs::read_to_string(dir.join("case.toml")).unwrap();
    let edited: Vec<String> = toml
        .lines()
        .map(|l| match l.starts_with("force_n = ") {
            true => "force_n = 1.0".to_string(),
            false => l.to_string(),
        })
        .collect();
    assert_ne!(edited.join("\n") + "\n", toml);
    std::fs::write(dir.join("case.toml"), edited.join("\n")).unwrap();
    let o = esail(&["resume", "o"], &root);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("thrust.force_n"), "{}", stderr(&o));

    // A deleted case.toml is rewritten; the end time and row interval may change.
    std::fs::remove_file(dir.join("case.toml")).unwrap();
    let o = esail(
        &[
            "resume",
            "o",
            "-q",
            "--set",
            "integrator.t_end_s=0.04",
            "--set",
            "output.interval_s=0.005",
        ],
        &root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let toml = std::fs::read_to_string(dir.join("case.toml")).unwrap();
    assert!(toml.contains("t_end_s = 0.04"), "{toml}");
    assert!(toml.contains("interval_s = 0.005"), "{toml}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let times: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    // 0, 0.01, 0.02 from the first run, then every 0.005 s to 0.04.
    assert_eq!(times.len(), 3 + 4);
    assert!((times[3] - 0.025).abs() < 1e-12 && (times[6] - 0.04).abs() < 1e-12);
    assert!(text.starts_with(std::str::from_utf8(&before).unwrap()));
    let _ = std::fs::remove_dir_all(&root);
}

/// A `timeseries.csv` cut shorter than its checkpoint counted, at a row boundary or mid-row
/// (as a crash or a full disk leaves it), has lost rows that resuming cannot give back: resume
/// exits 2 naming the file and leaves it byte for byte as it was. Rows written after the
/// checkpoint, a torn last one included, are cut back and written again.
#[test]
fn resume_refuses_a_timeseries_cut_before_its_checkpoint_and_redoes_rows_after_it() {
    let root = temp("cut");
    let o = run_a(0.02, &["--out", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = root.join("o/timeseries.csv");
    let full = std::fs::read(&csv).unwrap();
    // The same run, resumed without harm, to compare with.
    std::fs::create_dir(root.join("clean")).unwrap();
    for f in ["case.toml", "timeseries.csv", "summary.json", "checkpoint"] {
        std::fs::copy(root.join("o").join(f), root.join("clean").join(f)).unwrap();
    }
    let last_row = full[..full.len() - 1]
        .iter()
        .rposition(|&b| b == b'\n')
        .unwrap()
        + 1;
    for (how, cut) in [
        ("at a row boundary", &full[..last_row]),
        ("mid-row", &full[..full.len() - 10]),
    ] {
        std::fs::write(&csv, cut).unwrap();
        for extra in [&["--set", "integrator.t_end_s=0.04"][..], &[]] {
            let mut args = vec!["resume", "o", "-q"];
            args.extend(extra);
            let o = esail(&args, &root);
            let msg = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "cut {how}, {args:?}: {msg}");
            assert!(
                msg.contains("timeseries.csv") && msg.contains("lost"),
                "cut {how}: {msg}"
            );
            assert_eq!(
                std::fs::read(&csv).unwrap(),
                cut,
                "cut {how}: the file changed"
            );
        }
    }

    // After the checkpoint: a whole row and a torn one, as a run killed mid-write leaves them.
    let mut longer = full.clone();
    longer.extend_from_slice(&full[last_row..]);
    longer.extend_from_slice(b"0.03,1.2");
    std::fs::write(&csv, &longer).unwrap();
    for dir in ["o", "clean"] {
        let o = esail(
            &["resume", dir, "-q", "--set", "integrator.t_end_s=0.04"],
            &root,
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(
        std::fs::read(&csv).unwrap() == std::fs::read(root.join("clean/timeseries.csv")).unwrap(),
        "the rows after the checkpoint were not written again"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn resume_of_a_file_or_a_corrupt_checkpoint_says_so() {
    let root = temp("corrupt");
    let o = run_a(0.005, &["--out", "o"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = esail(&["resume", "o/case.toml"], &root);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is a file"), "{}", stderr(&o));
    std::fs::write(root.join("o/checkpoint"), [0xff, 0xfe, 0x00]).unwrap();
    let o = esail(&["resume", "o"], &root);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("checkpoint corrupt"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&root);
}

/// A run directory written before Newton's cost rule existed (no rent in its checkpoint, no
/// `integrator.refresh` in its cases) refreshed by contraction, and resumes doing so.
#[test]
fn a_run_from_before_the_refresh_rules_resumes_refreshing_by_contraction() {
    let root = temp("legacy");
    // Such a run refreshed by contraction: the rule is named here so that its lines can be
    // taken out below as the older esail never wrote them.
    let o = run_a(
        0.02,
        &["--out", "o", "--set", "integrator.refresh=\"contraction\""],
        &root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Make it as the older esail wrote it.
    let cp_path = root.join("o/checkpoint");
    let mut cp: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&cp_path).unwrap()).unwrap();
    let integrator = cp["sim"]["integrator"].as_object_mut().unwrap();
    assert!(integrator.remove("refresh_rent").is_some());
    integrator.remove("spare_refresh_rent");
    let case = cp["case"]["integrator"].as_object_mut().unwrap();
    assert_eq!(case.remove("refresh"), Some("contraction".into()));
    std::fs::write(&cp_path, serde_json::to_vec(&cp).unwrap()).unwrap();
    let toml_path = root.join("o/case.toml");
    let toml = std::fs::read_to_string(&toml_path).unwrap();
    let old: String = toml
        .lines()
        .filter(|l| !l.starts_with("refresh = "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, toml);
    std::fs::write(&toml_path, old).unwrap();

    let o = esail(
        &["resume", "o", "-q", "--set", "integrator.t_end_s=0.04"],
        &root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let toml = std::fs::read_to_string(&toml_path).unwrap();
    assert!(toml.contains("refresh = \"contraction\""), "{toml}");
    let _ = std::fs::remove_dir_all(&root);
}
