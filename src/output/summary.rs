//! `summary.json`: how the run ended and what it cost.

use crate::sim::{CutRecord, Outcome, Status};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WrapJson {
    pub tether: usize,
    pub time_s: f64,
    pub length_m: f64,
    pub angle: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub case: String,
    pub status: String,
    pub t_final_s: f64,
    pub steps: u64,
    pub newton_iters_max: usize,
    pub newton_iters_mean: f64,
    pub residual_max: f64,
    pub constraint_residual_max: f64,
    pub factorizations: u64,
    /// Tether factorisations whose single-precision check failed, so that they kept double
    /// precision (`integrator.factor_precision`; 0 where all passed or none was asked for).
    #[serde(default)]
    pub single_precision_rejected: u64,
    /// Tether-solver factorisations refused by their pivot or growth check and done by the
    /// general sparse LU instead (`integrator.linear_solver`; 0 where none was, or where the
    /// sparse LU was chosen).
    #[serde(default)]
    pub structured_fallbacks: u64,
    pub splits: u64,
    /// Element merges (`deployment.max_elements`) and the total energy change they made (J).
    pub merges: u64,
    pub merge_energy_change_j: f64,
    /// The work the drums did on the system (J): reeling out against the tension takes
    /// energy out, reeling in puts it in.
    #[serde(default)]
    pub drum_work_j: f64,
    pub substeps: u64,
    /// Steps at the deepest halving that still crossed a slack/taut kink unresolved in time.
    #[serde(default)]
    pub unresolved_slack_steps: u64,
    /// Adaptive steps rejected and redone.
    pub rejected_steps: u64,
    /// Times the Encke reference was re-based on the centre of mass's orbit
    /// (`orbit.rectify_m`).
    #[serde(default)]
    pub rectifications: u64,
    /// Smallest and largest accepted step (s).
    pub dt_min_s: f64,
    pub dt_max_s: f64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    /// The peak resident memory of the process that wrote this summary, from its start
    /// ([`peak_rss_bytes`]; 0 where the system does not say).
    #[serde(default)]
    pub peak_rss_bytes: u64,
    pub wrap: Option<WrapJson>,
    /// The tethers that broke (`[[cut]]`), in time order; absent without cuts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cuts: Vec<CutRecord>,
    pub message: String,
    /// Newton's residuals in the step that failed, all of them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub residual_history: Vec<f64>,
}

impl Summary {
    pub fn new(case: &str, o: &Outcome, wall_s: f64) -> Self {
        Self {
            case: case.to_string(),
            status: o.status.as_str().to_string(),
            t_final_s: o.t_final,
            steps: o.steps,
            newton_iters_max: o.newton_iters_max,
            newton_iters_mean: if o.steps > 0 {
                o.newton_iters_total as f64 / o.steps as f64
            } else {
                0.0
            },
            residual_max: o.residual_max,
            constraint_residual_max: o.constraint_residual_max,
            factorizations: o.factorizations,
            single_precision_rejected: o.single_rejected,
            structured_fallbacks: o.fallbacks,
            splits: o.splits,
            merges: o.merges,
            merge_energy_change_j: o.merge_energy,
            drum_work_j: o.drum_work,
            substeps: o.substeps,
            unresolved_slack_steps: o.unresolved_switches,
            rejected_steps: o.rejected,
            rectifications: o.rectifications,
            dt_min_s: o.dt_min,
            dt_max_s: o.dt_max,
            wall_s,
            steps_per_s: if wall_s > 0.0 {
                o.steps as f64 / wall_s
            } else {
                0.0
            },
            peak_rss_bytes: peak_rss_bytes().unwrap_or(0),
            wrap: o.wrap.as_ref().map(|w| WrapJson {
                tether: w.tether,
                time_s: w.time_s,
                length_m: w.length_m,
                angle: w.angle.to_string(),
            }),
            cuts: o.cuts.clone(),
            message: o.message.clone(),
            residual_history: o.residual_history.clone(),
        }
    }

    pub fn failed(&self) -> bool {
        self.status == Status::Failed.as_str()
    }
}

/// The peak resident set size of this process so far, in bytes.
///
/// On Linux, `VmHWM` of `/proc/self/status`: the high-water mark of this process's own
/// address space. Not `getrusage`'s `ru_maxrss` there, which also keeps the peak of the image
/// this process was exec'd from: an esail started by a 600 MB Python reported 643 MB for a
/// 6 MB run. Elsewhere on Unix (and where `/proc` is not mounted) `ru_maxrss` (bytes on
/// macOS, kilobytes on the others). `None` where neither says.
pub fn peak_rss_bytes() -> Option<u64> {
    vm_hwm_bytes().or_else(ru_maxrss_bytes)
}

/// `VmHWM` (kB) of `/proc/self/status`, in bytes.
fn vm_hwm_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kib.saturating_mul(1024))
}

/// `getrusage(RUSAGE_SELF)`'s `ru_maxrss`, in bytes.
fn ru_maxrss_bytes() -> Option<u64> {
    #[cfg(unix)]
    {
        // SAFETY: `getrusage` writes one `rusage` into memory we own; zeroed is a valid one.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: as above; RUSAGE_SELF needs nothing else.
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
            return None;
        }
        let maxrss = u64::try_from(usage.ru_maxrss).ok()?;
        let unit = if cfg!(target_os = "macos") { 1 } else { 1024 };
        Some(maxrss.saturating_mul(unit))
    }
    #[cfg(not(unix))]
    {
        None
    }
}
