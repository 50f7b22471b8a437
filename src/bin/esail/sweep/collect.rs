//! `esail sweep collect DIR`: one row per finished run in `DIR/results.csv`, and the outcome
//! map `DIR/map.png`.
//!
//! Every column but `wall_s` is a function of the runs' own files (summary, timeseries,
//! task record), so the table is the same, bit for bit, however the runs were executed.

use super::map::{self, Row};
use super::plan::Plan;
use super::run::Counts;
use super::task::{self, RunState};
use super::{SweepError, run_dir};
use esail::output::atomic_write;
use std::path::{Path, PathBuf};

/// The result columns after the swept keys.
pub const COLUMNS: [&str; 17] = [
    "status",
    "exit_code",
    "message",
    "wrap_tether",
    "wrap_angle",
    "wrap_time_s",
    "wrap_length_m",
    "t_final_s",
    "max_abs_alpha_deg",
    "max_abs_beta_deg",
    "final_length_min_m",
    "final_length_max_m",
    "newton_iters_max",
    "newton_iters_mean",
    "steps",
    "unresolved_slack_steps",
    "wall_s",
];

/// What `collect` wrote.
#[derive(Debug, Clone)]
pub struct Collected {
    pub results: PathBuf,
    pub rows: usize,
    pub counts: Counts,
    /// The map, or why there is none.
    pub map: Result<PathBuf, String>,
}

impl Collected {
    /// Runs without a row (pending, running or interrupted).
    pub fn missing(&self) -> usize {
        self.counts.total() - self.rows
    }
}

/// Extremes of a run's timeseries, read by column name: `alpha_deg_<j>`, `beta_deg_<j>`,
/// `length_m_<j>` of every tether `j`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SeriesStats {
    pub max_abs_alpha_deg: Option<f64>,
    pub max_abs_beta_deg: Option<f64>,
    pub final_length_min_m: Option<f64>,
    pub final_length_max_m: Option<f64>,
}

fn per_tether(header: &csv::StringRecord, prefix: &str) -> Vec<usize> {
    header
        .iter()
        .enumerate()
        .filter(|(_, name)| {
            name.strip_prefix(prefix)
                .is_some_and(|j| !j.is_empty() && j.chars().all(|c| c.is_ascii_digit()))
        })
        .map(|(i, _)| i)
        .collect()
}

fn fold(acc: Option<f64>, x: f64, pick: fn(f64, f64) -> f64) -> Option<f64> {
    Some(acc.map_or(x, |a| pick(a, x)))
}

/// Reads `timeseries.csv`; a torn last line (a killed run) is skipped.
pub fn series_stats(path: &Path) -> Option<SeriesStats> {
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .ok()?;
    let header = reader.headers().ok()?.clone();
    let alpha = per_tether(&header, "alpha_deg_");
    let beta = per_tether(&header, "beta_deg_");
    let length = per_tether(&header, "length_m_");
    let mut s = SeriesStats::default();
    for record in reader.records() {
        let Ok(record) = record else { continue };
        if record.len() != header.len() {
            continue;
        }
        let get = |cols: &[usize]| -> Option<Vec<f64>> {
            cols.iter()
                .map(|&c| record.get(c)?.trim().parse::<f64>().ok())
                .collect()
        };
        let (Some(a), Some(b), Some(l)) = (get(&alpha), get(&beta), get(&length)) else {
            continue;
        };
        for x in a {
            s.max_abs_alpha_deg = fold(s.max_abs_alpha_deg, x.abs(), f64::max);
        }
        for x in b {
            s.max_abs_beta_deg = fold(s.max_abs_beta_deg, x.abs(), f64::max);
        }
        s.final_length_min_m = l.iter().copied().reduce(f64::min);
        s.final_length_max_m = l.iter().copied().reduce(f64::max);
    }
    Some(s)
}

fn num(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// Writes `results.csv` and `map.png` from the runs that have finished.
pub fn collect(dir: &Path) -> Result<Collected, SweepError> {
    let plan = Plan::load(dir)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| SweepError::Io(format!("results.csv: {e}"));
    let header: Vec<&str> = std::iter::once("index")
        .chain(plan.keys.iter().map(String::as_str))
        .chain(COLUMNS)
        .collect();
    csv.write_record(&header).map_err(csv_err)?;
    let mut rows = Vec::new();
    for index in 0..plan.len() {
        let run = run_dir(dir, index);
        let RunState::Finished(f) = task::state(&run) else {
            continue;
        };
        let summary = task::read_summary(&run).unwrap_or(serde_json::Value::Null);
        let stats = series_stats(&run.join("timeseries.csv")).unwrap_or_default();
        let float = |key: &str| summary.get(key).and_then(serde_json::Value::as_f64);
        let wrap = summary.get("wrap").filter(|w| w.is_object());
        let wrap_f = |key: &str| wrap.and_then(|w| w.get(key)).and_then(|v| v.as_f64());
        let mut record = vec![index.to_string()];
        record.extend(plan.values[index].iter().cloned());
        record.extend([
            f.status.clone(),
            f.exit_code.to_string(),
            f.message.clone(),
            wrap.and_then(|w| w.get("tether"))
                .and_then(|v| v.as_u64())
                .map(|t| t.to_string())
                .unwrap_or_default(),
            wrap.and_then(|w| w.get("angle"))
                .and_then(|v| v.as_str())
                .unwrap_or_default()
                .to_string(),
            num(wrap_f("time_s")),
            num(wrap_f("length_m")),
            num(float("t_final_s")),
            num(stats.max_abs_alpha_deg),
            num(stats.max_abs_beta_deg),
            num(stats.final_length_min_m),
            num(stats.final_length_max_m),
            summary
                .get("newton_iters_max")
                .and_then(|v| v.as_u64())
                .map(|n| n.to_string())
                .unwrap_or_default(),
            num(float("newton_iters_mean")),
            summary
                .get("steps")
                .and_then(|v| v.as_u64())
                .map(|n| n.to_string())
                .unwrap_or_default(),
            summary
                .get("unresolved_slack_steps")
                .and_then(|v| v.as_u64())
                .map(|n| n.to_string())
                .unwrap_or_default(),
            num(float("wall_s")),
        ]);
        csv.write_record(&record).map_err(csv_err)?;
        rows.push(Row {
            values: plan.values[index].clone(),
            status: f.status,
            max_alpha_deg: stats.max_abs_alpha_deg,
        });
    }
    let bytes = csv
        .into_inner()
        .map_err(|e| SweepError::Io(format!("results.csv: {e}")))?;
    let results = dir.join("results.csv");
    atomic_write(&results, &bytes).map_err(|e| SweepError::io(&results, e))?;
    let map_path = dir.join("map.png");
    let map = map::draw(&plan.keys, &rows, &map_path).map(|()| map_path);
    Ok(Collected {
        results,
        rows: rows.len(),
        counts: Counts::of(&plan),
        map,
    })
}
