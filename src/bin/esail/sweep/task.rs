//! `esail sweep task DIR INDEX`: one run of a sweep, as a Slurm array task or a child of the
//! local pool. It is idempotent: a finished run is left alone, an interrupted one resumes from
//! its checkpoint (or restarts), and how it ended is recorded in `task.json`.

use super::plan::Plan;
use super::{SweepError, run_dir};
use esail::api;
use esail::case;
use esail::output::atomic_write;
use esail::output::lock::{LockError, RunLock};
use esail::output::run_dir::Resumed;
use esail::output::run_dir::{CHECKPOINT, RunDir, RunDirError};
use esail::output::summary::Summary;
use esail::sim::Status;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const TASK_FILE: &str = "task.json";

/// `task.json`: who runs or ran a run, and how the task ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TaskRecord {
    /// `running`, `done` (summary.json holds the result), `interrupted` (stopped by a signal
    /// after writing a checkpoint: the next task resumes it) or `crashed` (no result: see
    /// `message`).
    pub state: String,
    pub pid: u32,
    pub host: String,
    /// The Slurm array job and task, when run under Slurm.
    pub slurm: Option<String>,
    pub exit_code: Option<i32>,
    pub message: String,
}

/// Where a run stands.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    Pending,
    /// A task is at it (or, on another host, may be).
    Running {
        pid: u32,
        host: String,
    },
    /// Started, not finished, and no task at it on this host: the next task resumes it.
    Interrupted,
    Finished(Finished),
}

/// How a finished run ended: a row of the results.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// The run's status (`completed`, `wrapped`, `failed`), or `crashed` when the task ended
    /// without a result.
    pub status: String,
    pub exit_code: i32,
    pub message: String,
}

/// The statuses of a run that has a result.
const FINAL: [&str; 3] = ["completed", "wrapped", "failed"];

pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// Whether `pid` is a live `esail sweep task` on this host (not a process that reused a dead
/// task's pid).
fn alive(pid: u32) -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    match std::fs::read(format!("/proc/{pid}/cmdline")) {
        Ok(cmdline) => {
            let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
            args.windows(2)
                .any(|w| w == [b"sweep".as_slice(), b"task".as_slice()])
        }
        Err(_) => false,
    }
}

/// Whether Slurm no longer knows array task `id` (`123_4`) as pending or running: the task
/// that recorded it died with its node, or was killed past its time limit.
fn slurm_task_gone(id: &str) -> bool {
    let Ok(out) = std::process::Command::new("squeue")
        .args(["-h", "-o", "%T", "-j", id])
        .output()
    else {
        return false;
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    (out.status.success() && String::from_utf8_lossy(&out.stdout).trim().is_empty())
        || stderr.contains("Invalid job id")
}

pub fn read_record(run: &Path) -> Option<TaskRecord> {
    let text = std::fs::read_to_string(run.join(TASK_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

pub fn write_record(run: &Path, r: &TaskRecord) -> Result<(), SweepError> {
    let p = run.join(TASK_FILE);
    let text = serde_json::to_string_pretty(r).map_err(|e| SweepError::io(&p, e))?;
    atomic_write(&p, text.as_bytes()).map_err(|e| SweepError::io(&p, e))
}

/// The run's `summary.json`, if it has a final status.
pub fn read_summary(run: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let status = v.get("status")?.as_str()?;
    FINAL.contains(&status).then_some(v)
}

/// Where the run in directory `run` stands.
pub fn state(run: &Path) -> RunState {
    let record = read_record(run);
    if let Some(summary) = read_summary(run) {
        let status = summary["status"].as_str().unwrap_or_default().to_string();
        let exit_code = match &record {
            Some(r) if r.state == "done" => r.exit_code,
            _ => None,
        }
        .unwrap_or(if status == "failed" { 1 } else { 0 });
        return RunState::Finished(Finished {
            status,
            exit_code,
            message: summary["message"].as_str().unwrap_or_default().to_string(),
        });
    }
    match record {
        Some(r) if r.state == "crashed" => RunState::Finished(Finished {
            status: "crashed".into(),
            exit_code: r.exit_code.unwrap_or(1),
            message: r.message,
        }),
        Some(r) if r.state == "running" && (r.host != host_name() || alive(r.pid)) => {
            RunState::Running {
                pid: r.pid,
                host: r.host,
            }
        }
        Some(_) => RunState::Interrupted,
        None if run.join("timeseries.csv").exists() => RunState::Interrupted,
        None => RunState::Pending,
    }
}

/// Runs the run in `run` to its end, continuing from its checkpoint where it has one.
fn execute(run: &Path, quiet: bool) -> anyhow::Result<Summary> {
    let resumed = if run.join(CHECKPOINT).is_file() {
        match RunDir::reopen(run, &[], quiet) {
            Ok(Resumed::Continue(sink, sim)) => {
                eprintln!("{}: resuming at t = {} s", run.display(), sim.t);
                Some((*sink, *sim))
            }
            Ok(Resumed::Nothing(why)) => {
                eprintln!("{}: {why}; restarting", run.display());
                None
            }
            Err(e) if matches!(e, RunDirError::Busy(_)) => return Err(e.into()),
            Err(e) => {
                eprintln!("{}: cannot resume ({e}); restarting", run.display());
                None
            }
        }
    } else {
        None
    };
    let (mut sink, mut sim) = match resumed {
        Some(pair) => pair,
        None => {
            let c = case::load(&run.join("case.toml"))?;
            case::validate(&c)?;
            // Replaces whatever an earlier attempt left (esail's files only).
            api::start_dir(&c, run, quiet, true)?
        }
    };
    Ok(api::execute(&mut sim, &mut sink, &mut || false)?)
}

/// A message with the sweep directory's paths made relative to it, so that the same failure
/// reads the same in any copy of the sweep.
fn relative(message: &str, dir: &Path) -> String {
    let mut m = message.to_string();
    let mut prefixes = vec![dir.to_path_buf()];
    if let Ok(abs) = std::path::absolute(dir) {
        prefixes.push(abs);
    }
    if let Ok(canonical) = dir.canonicalize() {
        prefixes.push(canonical);
    }
    // Longest first, so that a relative prefix does not cut into an absolute one.
    prefixes.sort_by_key(|p| std::cmp::Reverse(p.as_os_str().len()));
    for p in prefixes {
        let p = format!("{}/", p.display().to_string().trim_end_matches('/'));
        if p != "/" && p != "./" {
            m = m.replace(&p, "");
        }
    }
    m
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs run `index` of the sweep in `dir`; returns the exit code the task should end with:
/// 0 completed, wrapped or already finished, 1 failed numerically or crashed, 128 + the
/// signal when interrupted.
pub fn run_task(dir: &Path, index: usize, quiet: bool) -> Result<i32, SweepError> {
    let plan = Plan::load(dir)?;
    if index >= plan.len() {
        return Err(SweepError::Input(format!(
            "INDEX {index}: the sweep in {} has runs 0 to {}",
            dir.display(),
            plan.len().saturating_sub(1)
        )));
    }
    let run = run_dir(dir, index);
    let label = format!("run {index:04} ({})", plan.describe(index));
    let slurm = std::env::var("SLURM_ARRAY_JOB_ID").ok().map(|job| {
        match std::env::var("SLURM_ARRAY_TASK_ID") {
            Ok(task) => format!("{job}_{task}"),
            Err(_) => job,
        }
    });
    match state(&run) {
        RunState::Finished(f) => {
            eprintln!("{label}: already finished ({}), nothing to do", f.status);
            return Ok(0);
        }
        RunState::Running { pid, host } if pid != std::process::id() => {
            // On another host only Slurm can say whether the recorded task still lives.
            let earlier = read_record(&run).and_then(|r| r.slurm);
            let gone = earlier
                .as_deref()
                .is_some_and(|id| Some(id) == slurm.as_deref() || slurm_task_gone(id));
            if !gone {
                return Err(SweepError::Input(format!(
                    "{label}: already being run by pid {pid} on {host}"
                )));
            }
            eprintln!(
                "{label}: Slurm task {} that ran it on {host} is gone; taking over",
                earlier.unwrap_or_default()
            );
        }
        _ => {}
    }
    // Held through the record's writes, so that two tasks on one run cannot both start it
    // (the run directory takes the same lock again for this process).
    let _lock = RunLock::acquire(&run).map_err(|e| match e {
        LockError::Busy { .. } => SweepError::Input(format!("{label}: {e}")),
        e => SweepError::Io(e.to_string()),
    })?;
    let mut record = TaskRecord {
        state: "running".into(),
        pid: std::process::id(),
        host: host_name(),
        slurm,
        exit_code: None,
        message: String::new(),
    };
    write_record(&run, &record)?;
    // Ctrl-C, or SIGTERM from Slurm at the time limit or from scancel: finish the step,
    // checkpoint, and leave the run to be resumed.
    esail::interrupt::watch().map_err(|e| SweepError::Io(format!("signal handlers: {e}")))?;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(&run, quiet)));
    let code = match result {
        Ok(Ok(summary)) if summary.status == Status::Interrupted.as_str() => {
            eprintln!(
                "{label}: interrupted at t = {} s; checkpoint written",
                summary.t_final_s
            );
            record.state = "interrupted".into();
            record.message = summary.message;
            i32::from(esail::interrupt::exit_code())
        }
        Ok(Ok(summary)) => {
            let code = i32::from(summary.failed());
            let wrap = summary
                .wrap
                .as_ref()
                .map(|w| format!(", tether {} wrapped at {} s", w.tether, w.time_s))
                .unwrap_or_default();
            eprintln!(
                "{label}: {} at t = {} s{wrap}; {} steps, {:.1} s wall",
                summary.status, summary.t_final_s, summary.steps, summary.wall_s
            );
            record.state = "done".into();
            record.message = summary.message;
            code
        }
        Ok(Err(e)) => {
            eprintln!("{label}: crashed: {e:#}");
            record.state = "crashed".into();
            record.message = relative(&format!("{e:#}"), dir);
            1
        }
        Err(payload) => {
            let text = panic_text(payload.as_ref());
            eprintln!("{label}: crashed: panicked: {text}");
            record.state = "crashed".into();
            record.message = format!("panicked: {text}");
            101
        }
    };
    record.exit_code = Some(code);
    write_record(&run, &record)?;
    Ok(code)
}
