//! `esail sweep slurm DIR`: the sweep as a Slurm job array, `DIR/sweep.sbatch`, whose task
//! `i` runs `esail sweep task DIR i`; `--submit` hands it to `sbatch`.

use super::SweepError;
use super::plan::Plan;
use esail::output::atomic_write;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SCRIPT: &str = "sweep.sbatch";

#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// The esail executable the tasks run (a path the compute nodes can see).
    pub exe: PathBuf,
    pub partition: Option<String>,
    /// Wall-time limit per task, as Slurm takes it (`HH:MM:SS`, `D-HH:MM:SS`).
    pub time: Option<String>,
    pub cpus_per_task: Option<usize>,
    /// At most this many tasks at once (`%K` of `--array`).
    pub max_parallel: Option<usize>,
    /// Further `#SBATCH` lines, each one option (`--mem=2G`, `--account=abc`).
    pub sbatch_args: Vec<String>,
}

/// A path for a shell script, single-quoted.
fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

fn check(opts: &SlurmOptions) -> Result<(), SweepError> {
    let bad = |m: String| Err(SweepError::Input(m));
    if let Some(p) = &opts.partition
        && (p.is_empty() || p.chars().any(|c| c.is_whitespace()))
    {
        return bad(format!(
            "--partition: expected a partition name, found {p:?}"
        ));
    }
    if let Some(t) = &opts.time
        && (t.is_empty()
            || !t
                .chars()
                .all(|c| c.is_ascii_digit() || c == ':' || c == '-')
            || !t.starts_with(|c: char| c.is_ascii_digit()))
    {
        return bad(format!(
            "--time: expected a Slurm time limit like 01:30:00 or 1-00:00:00, found {t:?}"
        ));
    }
    if opts.cpus_per_task == Some(0) {
        return bad("--cpus-per-task: must be at least 1".into());
    }
    if opts.max_parallel == Some(0) {
        return bad("--max-parallel: must be at least 1".into());
    }
    for a in &opts.sbatch_args {
        if !a.starts_with('-') || a.contains('\n') {
            return bad(format!(
                "--sbatch-arg: expected one sbatch option like --mem=2G, found {a:?}"
            ));
        }
    }
    Ok(())
}

/// The job-array script of a planned sweep.
pub fn script(plan: &Plan, opts: &SlurmOptions) -> Result<String, SweepError> {
    check(opts)?;
    if plan.is_empty() {
        return Err(SweepError::Input("the sweep has no runs".into()));
    }
    let dir = std::path::absolute(&plan.dir).map_err(|e| SweepError::io(&plan.dir, e))?;
    let exe = std::path::absolute(&opts.exe).map_err(|e| SweepError::io(&opts.exe, e))?;
    let last = plan.len() - 1;
    let array = match opts.max_parallel {
        Some(k) => format!("0-{last}%{k}"),
        None => format!("0-{last}"),
    };
    let mut s = String::from("#!/bin/bash\n");
    s += "#SBATCH --job-name=esail-sweep\n";
    s += &format!("#SBATCH --array={array}\n");
    s += &format!("#SBATCH --output={}/logs/%A_%a.out\n", dir.display());
    s += "#SBATCH --ntasks=1\n";
    s += &format!(
        "#SBATCH --cpus-per-task={}\n",
        opts.cpus_per_task.unwrap_or(1)
    );
    if let Some(p) = &opts.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &opts.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    for a in &opts.sbatch_args {
        s += &format!("#SBATCH {a}\n");
    }
    s += &format!(
        "# Written by `esail sweep slurm`: {} runs; task i runs run i of the sweep, skipping a\n\
         # finished run and resuming an interrupted one, so the array may be resubmitted.\n\
         # ESAIL overrides the executable.\n",
        plan.len()
    );
    s += "set -euo pipefail\n";
    s += &format!(
        "exec \"${{ESAIL:-{}}}\" sweep task {} \"$SLURM_ARRAY_TASK_ID\" --quiet\n",
        exe.display(),
        quote(&dir)
    );
    Ok(s)
}

/// Writes `DIR/sweep.sbatch` (and the `logs/` folder Slurm writes into).
pub fn write_script(plan: &Plan, opts: &SlurmOptions) -> Result<PathBuf, SweepError> {
    let text = script(plan, opts)?;
    let logs = plan.dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| SweepError::io(&logs, e))?;
    let path = plan.dir.join(SCRIPT);
    atomic_write(&path, text.as_bytes()).map_err(|e| SweepError::io(&path, e))?;
    Ok(path)
}

/// What `sbatch` said.
#[derive(Debug, Clone)]
pub struct Submitted {
    pub job_id: String,
    /// With `wait`: false when some array task exited non-zero (a failed run, see status).
    pub all_succeeded: bool,
}

/// Submits the script with `sbatch --parsable` (and `--wait`: return when the array ends).
pub fn submit(script: &Path, wait: bool) -> Result<Submitted, SweepError> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if wait {
        cmd.arg("--wait");
    }
    let out = cmd.arg(script).output().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            SweepError::Input(format!(
                "--submit: sbatch is not on the PATH; the job array is written to {}: submit it \
                 with `sbatch {}` where Slurm is installed",
                script.display(),
                script.display()
            ))
        } else {
            SweepError::Io(format!("sbatch: {e}"))
        }
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let job_id = stdout
        .lines()
        .find(|l| l.starts_with(|c: char| c.is_ascii_digit()))
        .map(|l| l.split(';').next().unwrap_or(l).trim().to_string());
    match job_id {
        Some(job_id) => Ok(Submitted {
            job_id,
            all_succeeded: out.status.success(),
        }),
        None => Err(SweepError::Io(format!(
            "sbatch {} failed ({}): {}{}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim(),
            stdout.trim()
        ))),
    }
}
