//! `esail sweep`: parameter studies over a built-in case or a case file, run on this machine
//! (`run`, N at a time) or as a Slurm job array (`slurm`), then collected into one table.
//!
//! A sweep directory is the whole contract between the steps, so that any mix of local runs,
//! array tasks and resubmissions ends in the same `results.csv`:
//!
//! ```text
//! DIR/sweep.toml          the sweep as planned (written last: its presence means "planned")
//! DIR/runs.csv            index, then one column per swept key (values as TOML)
//! DIR/runs/NNNN/case.toml the fully resolved case of run NNNN, then its run directory
//! DIR/runs/NNNN/task.json who ran it, and how the task ended (exit code, message)
//! DIR/sweep.sbatch        the job array (`esail sweep slurm`)
//! DIR/results.csv, map.png (`esail sweep collect`)
//! ```
//!
//! Every run, local or on Slurm, is executed by [`task::run_task`] (`esail sweep task DIR
//! INDEX`); the local pool starts it as a child process, so a crash in one run is one row.

pub mod collect;
pub mod map;
pub mod plan;
pub mod run;
pub mod sample;
pub mod slurm;
pub mod spec;
pub mod task;

use std::path::{Path, PathBuf};

/// Why a sweep command failed: bad input (exit 2) or something that could not be written or
/// run (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Bad input: the message names the file, run or key.
    #[error("{0}")]
    Input(String),
    /// A file that could not be written, or a program that could not be started.
    #[error("{0}")]
    Io(String),
}

impl SweepError {
    pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        SweepError::Io(format!("{}: {e}", path.display()))
    }
}

/// The run directory of run `index`: `DIR/runs/NNNN`.
pub fn run_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join("runs").join(format!("{index:04}"))
}
