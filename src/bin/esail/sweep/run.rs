//! `esail sweep run DIR --jobs N`: the runs of a sweep on this machine, N at a time, each in
//! its own child process `esail sweep task DIR INDEX` (the same entry point a Slurm array task
//! uses), so that a crash, a kill or an abort in one run is recorded and the others go on.

use super::plan::Plan;
use super::task::{self, RunState, TaskRecord};
use super::{SweepError, run_dir};
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

pub struct RunOptions {
    /// The esail executable that runs each task.
    pub exe: PathBuf,
    pub jobs: usize,
}

/// How many runs stand where.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counts {
    pub completed: usize,
    pub wrapped: usize,
    pub failed: usize,
    pub crashed: usize,
    pub running: usize,
    pub interrupted: usize,
    pub pending: usize,
}

impl Counts {
    pub fn of(plan: &Plan) -> Counts {
        let mut c = Counts::default();
        for i in 0..plan.len() {
            match task::state(&run_dir(&plan.dir, i)) {
                RunState::Pending => c.pending += 1,
                RunState::Running { .. } => c.running += 1,
                RunState::Interrupted => c.interrupted += 1,
                RunState::Finished(f) => match f.status.as_str() {
                    "completed" => c.completed += 1,
                    "wrapped" => c.wrapped += 1,
                    "failed" => c.failed += 1,
                    _ => c.crashed += 1,
                },
            }
        }
        c
    }

    pub fn finished(&self) -> usize {
        self.completed + self.wrapped + self.failed + self.crashed
    }

    pub fn total(&self) -> usize {
        self.finished() + self.running + self.interrupted + self.pending
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} runs: {} done ({} completed, {} wrapped), {} failed ({} numerically, {} crashed), \
             {} running, {} interrupted, {} pending",
            self.total(),
            self.completed + self.wrapped,
            self.completed,
            self.wrapped,
            self.failed + self.crashed,
            self.failed,
            self.crashed,
            self.running,
            self.interrupted,
            self.pending
        )
    }
}

/// The last non-empty line of a task's log, for the record of a task that died.
fn last_line(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map(|l| l.trim().to_string())
}

#[cfg(unix)]
fn signal(status: &ExitStatus) -> Option<i32> {
    std::os::unix::process::ExitStatusExt::signal(status)
}

#[cfg(not(unix))]
fn signal(_: &ExitStatus) -> Option<i32> {
    None
}

/// One task as a child process; a task that died without recording its end is recorded as
/// crashed here. Returns a line for the console.
fn run_child(exe: &Path, dir: &Path, index: usize) -> String {
    let run = run_dir(dir, index);
    let log = run.join("task.log");
    let label = format!("run {index:04}");
    let out = match OpenOptions::new().create(true).append(true).open(&log) {
        Ok(f) => f,
        Err(e) => return format!("{label}: cannot open {}: {e}", log.display()),
    };
    let err = match out.try_clone() {
        Ok(f) => f,
        Err(e) => return format!("{label}: cannot open {}: {e}", log.display()),
    };
    let child = Command::new(exe)
        .args(["sweep", "task"])
        .arg(dir)
        .arg(index.to_string())
        .arg("--quiet")
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn();
    let (pid, status) = match child {
        Ok(mut c) => (c.id(), c.wait()),
        Err(e) => return format!("{label}: cannot start {}: {e}", exe.display()),
    };
    let status = match status {
        Ok(s) => s,
        Err(e) => return format!("{label}: lost its task process: {e}"),
    };
    match task::state(&run) {
        RunState::Finished(f) => format!("{label}: {} (exit {})", f.status, f.exit_code),
        RunState::Interrupted
            if task::read_record(&run).is_some_and(|r| r.state == "interrupted") =>
        {
            format!("{label}: interrupted (exit {status}); the next `esail sweep run` resumes it")
        }
        // Someone else's task holds it: not ours to record.
        RunState::Running { pid: other, .. } if other != pid => {
            format!("{label}: being run by pid {other}; left alone")
        }
        _ => {
            let (code, why) = match (status.code(), signal(&status)) {
                (_, Some(sig)) => (128 + sig, format!("killed by signal {sig}")),
                (Some(code), None) => (
                    code,
                    last_line(&log).unwrap_or_else(|| format!("exited with {code}")),
                ),
                (None, None) => (1, "ended without an exit code".into()),
            };
            let record = TaskRecord {
                state: "crashed".into(),
                pid,
                host: task::host_name(),
                slurm: None,
                exit_code: Some(code),
                message: why.clone(),
            };
            match task::write_record(&run, &record) {
                Ok(()) => format!("{label}: crashed (exit {code}): {why}"),
                Err(e) => format!("{label}: crashed (exit {code}): {why}; not recorded: {e}"),
            }
        }
    }
}

/// Runs every run of the sweep that has not finished and is not being run elsewhere. After
/// Ctrl-C or SIGTERM no further run is started ([`esail::interrupt::requested`] says so).
pub fn run(dir: &Path, opts: &RunOptions) -> Result<Counts, SweepError> {
    if opts.jobs == 0 {
        return Err(SweepError::Input("--jobs: must be at least 1".into()));
    }
    let plan = Plan::load(dir)?;
    let todo: Vec<usize> = (0..plan.len())
        .filter(|&i| {
            matches!(
                task::state(&run_dir(dir, i)),
                RunState::Pending | RunState::Interrupted
            )
        })
        .collect();
    eprintln!(
        "sweep {}: {} of {} runs to do, {} at a time",
        dir.display(),
        todo.len(),
        plan.len(),
        opts.jobs
    );
    // Ctrl-C reaches the tasks too (they checkpoint and stop); here it stops new ones.
    esail::interrupt::watch().map_err(|e| SweepError::Io(format!("signal handlers: {e}")))?;
    let next = AtomicUsize::new(0);
    let done = Mutex::new(0usize);
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.min(todo.len()) {
            scope.spawn(|| {
                while let Some(&i) = todo.get(next.fetch_add(1, Ordering::SeqCst)) {
                    if esail::interrupt::requested() {
                        break;
                    }
                    let line = run_child(&opts.exe, dir, i);
                    if let Ok(mut n) = done.lock() {
                        *n += 1;
                        eprintln!("[{}/{}] {line}", *n, todo.len());
                    }
                }
            });
        }
    });
    Ok(Counts::of(&plan))
}
