//! `esail sweep`: plans (grid, Latin hypercube), bad input, and that the results table is the
//! same whichever way the runs were executed (one at a time, in parallel, task by task as a
//! Slurm array would), through failures, crashes and interrupted runs. The real Slurm path is
//! tests/slurm_sweep.sh (run by .ci/run).

mod common;

use common::Scratch;
use esail::case;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp(name: &str) -> Scratch {
    Scratch::made(&format!("sweep-{name}"))
}

fn esail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(args)
        .output()
        .expect("esail runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Plans `text` into `dir/name`; panics unless the plan succeeds.
fn plan(dir: &Path, name: &str, text: &str) -> PathBuf {
    let file = write(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = esail(&["sweep", "plan", s(&file), "--out", s(&out)]);
    assert!(o.status.success(), "plan failed: {}", stderr(&o));
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// results.csv without its last column, wall_s (the one column that cannot repeat).
fn results_without_wall(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(",wall_s"), "{header}");
    text.lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Short case-A runs (0.1 s, 200 steps) of which the one with max_iterations = 1 fails.
const SHORT: &str = r#"
base = "A"
[set]
"integrator.t_end_s" = 0.1
"output.interval_s" = 0.01
"output.checkpoint_interval_s" = 0.05
[grid]
"integrator.max_iterations" = [20, 1]
"thrust.force_n" = [0.0, 0.01]
"#;

#[test]
fn plan_expands_the_grid_and_validates_every_case() {
    let dir = temp("plan");
    let out = plan(&dir, "g", SHORT);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    // Keys in alphabetical order, the last fastest.
    assert_eq!(
        runs,
        "index,integrator.max_iterations,thrust.force_n\n0,20,0.0\n1,20,0.01\n2,1,0.0\n3,1,0.01\n"
    );
    let c = case::load(&out.join("runs/0003/case.toml")).unwrap();
    assert_eq!(c.name, "A_0003");
    assert_eq!(c.integrator.max_iterations, 1);
    assert_eq!(c.thrust.force_n, 0.01);
    assert_eq!(c.integrator.t_end_s, 0.1);
    // Everything else is case A.
    let mut a = case::builtin("A").unwrap();
    a.name = c.name.clone();
    a.integrator.max_iterations = 1;
    a.integrator.t_end_s = 0.1;
    a.thrust.force_n = 0.01;
    a.output.interval_s = 0.01;
    a.output.checkpoint_interval_s = Some(0.05);
    assert_eq!(case::to_toml(&c), case::to_toml(&a));
    // The planned sweep is self-contained: its sweep.toml plans the same runs again.
    let again = dir.join("again");
    let o = esail(&[
        "sweep",
        "plan",
        s(&out.join("sweep.toml")),
        "--out",
        s(&again),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(again.join("runs.csv")).unwrap(),
        runs
    );
}

#[test]
fn samples_beside_a_grid_multiply_and_repeat_from_the_seed() {
    let dir = temp("samples");
    let text = r#"
base = "A"
[grid]
"thrust.force_n" = [0.0, 0.01]
[samples]
n = 5
seed = 3
"deployment.speed_mps" = [0.1, 0.3]
"#;
    let a = plan(&dir, "a", text);
    let b = plan(&dir, "b", text);
    let runs = std::fs::read_to_string(a.join("runs.csv")).unwrap();
    assert_eq!(runs, std::fs::read_to_string(b.join("runs.csv")).unwrap());
    let lines: Vec<&str> = runs.lines().collect();
    assert_eq!(lines[0], "index,thrust.force_n,deployment.speed_mps");
    assert_eq!(lines.len(), 1 + 2 * 5);
    // The value written is the value run, to the last bit.
    for (i, line) in lines[1..].iter().enumerate() {
        let v: f64 = line.rsplit(',').next().unwrap().parse().unwrap();
        assert!((0.1..=0.3).contains(&v));
        let c = case::load(&a.join(format!("runs/{i:04}/case.toml"))).unwrap();
        assert_eq!(c.deployment.speed_mps.to_bits(), v.to_bits());
    }
}

#[test]
fn bad_sweeps_exit_2_naming_the_key_and_write_nothing() {
    let dir = temp("bad");
    let cases: [(&str, &str); 7] = [
        (
            "base = \"A\"\n[grid]\n\"thrust.forc_n\" = [0.1]\n",
            "did you mean `thrust.force_n`?",
        ),
        (
            "base = \"A\"\n[grid]\n\"thrust.force_n\" = []\n",
            "empty list",
        ),
        ("base = \"A\"\n[grid]\n", "nothing to sweep"),
        (
            "base = \"A\"\n[samples]\nn = 4\n\"thrust.force_n\" = [0.2, 0.1]\n",
            "lo > hi",
        ),
        (
            "base = \"A\"\n[grid]\n\"integrator.dt_s\" = [0.001, -1.0]\n",
            "run 1 (integrator.dt_s=-1.0): integrator.dt_s",
        ),
        (
            "base = \"Q\"\n[grid]\n\"thrust.force_n\" = [0.1]\n",
            "cannot read case file",
        ),
        (
            "base = \"A\"\n[grid]\n\"tether.count\" = [2.5]\n",
            "[grid] tether.count: expected a non-negative integer",
        ),
    ];
    for (i, (text, expected)) in cases.iter().enumerate() {
        let file = write(&dir, &format!("bad{i}.toml"), text);
        let out = dir.join(format!("out{i}"));
        let o = esail(&["sweep", "plan", s(&file), "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{text}: {}", stderr(&o));
        assert!(!out.exists(), "{text}: wrote {}", out.display());
    }
}

#[test]
fn submit_without_sbatch_exits_2_and_keeps_the_script() {
    let dir = temp("nosbatch");
    let out = plan(&dir, "g", SHORT);
    let o = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(["sweep", "slurm", s(&out), "--submit", "--max-parallel", "3"])
        .args(["--time", "00:10:00", "--sbatch-arg=--mem=1G"])
        .env("PATH", s(&dir))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("sbatch is not on the PATH"),
        "{}",
        stderr(&o)
    );
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3%3",
        "#SBATCH --time=00:10:00",
        "#SBATCH --mem=1G",
    ] {
        assert!(script.lines().any(|l| l == line), "{line} in\n{script}");
    }
    assert!(script.contains("sweep task"), "{script}");
    let o = esail(&["sweep", "slurm", s(&out), "--time", "ten minutes"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `--submit` says what it submitted: the job array's id and its tasks, not a bare number.
#[test]
fn submit_names_the_job_array_and_its_tasks() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp("fakesbatch");
    let out = plan(&dir, "g", SHORT);
    let sbatch = dir.join("sbatch");
    std::fs::write(&sbatch, "#!/bin/sh\necho 1\n").unwrap();
    std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(["sweep", "slurm", s(&out), "--submit"])
        .env("PATH", s(&dir))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout), "job array 1, 4 tasks\n");
}

/// Makes a finished run look like one whose task died without a word (kill -9): no summary,
/// a record naming a process that no longer exists.
fn interrupt(run: &Path) {
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    std::fs::remove_file(run.join("summary.json")).unwrap();
    // This host, as the task that finished the run recorded it.
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("task.json")).unwrap()).unwrap();
    let record = format!(
        "{{\"state\":\"running\",\"pid\":{dead},\"host\":{},\"slurm\":null,\"exit_code\":null,\"message\":\"\"}}",
        done["host"]
    );
    std::fs::write(run.join("task.json"), record).unwrap();
}

#[test]
fn results_are_the_same_however_the_runs_were_executed() {
    let dir = temp("same");
    // In parallel, with a crash: run 1's case is made unreadable after planning.
    let par = plan(&dir, "par", SHORT);
    std::fs::write(par.join("runs/0001/case.toml"), "not = [toml").unwrap();
    let o = esail(&["sweep", "run", s(&par), "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = esail(&["sweep", "collect", s(&par)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = std::fs::read_to_string(par.join("results.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = csv::Reader::from_path(par.join("results.csv"))
        .unwrap()
        .records()
        .map(Result::unwrap)
        .collect();
    assert_eq!(rows.len(), 4, "{table}");
    fn head(r: &csv::StringRecord) -> Vec<&str> {
        r.iter().take(5).collect()
    }
    // index, max_iterations, force, status, exit_code, then the message.
    assert_eq!(head(&rows[0]), ["0", "20", "0.0", "completed", "0"]);
    assert_eq!(head(&rows[1]), ["1", "20", "0.01", "crashed", "1"]);
    assert!(
        rows[1][5].starts_with("runs/0001/case.toml: malformed TOML"),
        "{table}"
    );
    assert_eq!(head(&rows[2]), ["2", "1", "0.0", "failed", "1"]);
    assert!(rows[2][5].contains("Newton did not converge"), "{table}");
    assert_eq!(head(&rows[3]), ["3", "1", "0.01", "failed", "1"]);
    assert!(
        std::fs::read(par.join("map.png"))
            .unwrap()
            .starts_with(b"\x89PNG"),
        "map.png is a PNG"
    );

    // One at a time, task by task, as a Slurm array runs them; the same crash.
    let seq = plan(&dir, "seq", SHORT);
    std::fs::write(seq.join("runs/0001/case.toml"), "not = [toml").unwrap();
    for i in 0..4 {
        let o = esail(&["sweep", "task", s(&seq), &i.to_string(), "-q"]);
        let expected = if i == 0 { 0 } else { 1 };
        assert_eq!(o.status.code(), Some(expected), "task {i}: {}", stderr(&o));
    }
    // Run 0's task died: `run` does it again, and only it.
    interrupt(&seq.join("runs/0000"));
    let o = esail(&["sweep", "status", s(&seq)]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("1 interrupted"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let o = esail(&["sweep", "run", s(&seq), "--jobs", "1"]);
    assert!(stderr(&o).contains("1 of 4 runs to do"), "{}", stderr(&o));
    let o = esail(&["sweep", "collect", s(&seq)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(results_without_wall(&seq), results_without_wall(&par));
    // Nothing is left to do.
    let o = esail(&["sweep", "run", s(&seq)]);
    assert!(stderr(&o).contains("0 of 4 runs to do"), "{}", stderr(&o));
}

#[test]
fn collect_on_a_partial_sweep_writes_what_exists() {
    let dir = temp("partial");
    let out = plan(
        &dir,
        "one",
        "base = \"A\"\n[set]\n\"integrator.t_end_s\" = 0.05\n[grid]\n\"thrust.force_n\" = [0.0, 0.01, 0.02]\n",
    );
    let o = esail(&["sweep", "task", s(&out), "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = esail(&["sweep", "collect", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 of 3 runs missing"), "{}", stderr(&o));
    let table = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(table.lines().count(), 2, "{table}");
    assert!(
        table
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("1,0.01,completed,0,")
    );
    // One swept key: a line plot.
    assert!(out.join("map.png").is_file());
    let o = esail(&["sweep", "task", s(&out), "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = esail(&["sweep", "status", s(&dir)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_run_stopped_by_sigterm_is_resumed_to_the_same_result() {
    let dir = temp("sigterm");
    // 3 s of case A: 6000 steps, long enough to be stopped part-way.
    let text = "base = \"A\"\n[set]\n\"integrator.t_end_s\" = 3.0\n\"output.interval_s\" = 0.01\n\
                [grid]\n\"thrust.force_n\" = [0.01]\n";
    let whole = plan(&dir, "whole", text);
    let cut = plan(&dir, "cut", text);
    let o = esail(&["sweep", "run", s(&whole)]);
    assert!(o.status.success(), "{}", stderr(&o));

    let mut task = Command::new(env!("CARGO_BIN_EXE_esail"))
        .args(["sweep", "task", s(&cut), "0", "-q"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let series = cut.join("runs/0000/timeseries.csv");
    // Stop it once it has written 20 rows (0.2 s of 3 s).
    while std::fs::read_to_string(&series).map_or(0, |t| t.lines().count()) < 21 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &task.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = task.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(143),
        "the task ended before SIGTERM reached it"
    );
    let o = esail(&["sweep", "status", s(&cut)]);
    let counts = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(counts.contains("1 interrupted"), "{counts}");
    let o = esail(&["sweep", "run", s(&cut)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = std::fs::read_to_string(cut.join("runs/0000/task.log")).unwrap();
    assert!(log.contains("resuming at t = "), "{log}");
    for d in [&whole, &cut] {
        let o = esail(&["sweep", "collect", s(d)]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(results_without_wall(&cut), results_without_wall(&whole));
    assert!(results_without_wall(&cut).contains(",completed,0,"));
}
