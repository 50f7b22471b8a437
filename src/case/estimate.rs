//! What a case will cost before it runs: steps, output rows and output bytes. Printed when a
//! run starts, and held against `output.max_bytes` and `integrator.max_steps` by
//! [`super::validate`], so that a mistyped step or interval (`dt_s = 1e-8` with a matching
//! row interval asks for 7.5e10 rows) is a message, not a full file system or a run that
//! would take years.

use super::Case;
use crate::columns;

/// The default of `output.max_bytes`: 10 GB.
pub const DEFAULT_MAX_BYTES: f64 = 1e10;

/// The default of `integrator.max_steps`. The longest built-in run, deploy-20km's 101,000 s,
/// would take 2e8 steps at the paper's fixed 0.5 ms; 1e10 steps of the smallest sail is
/// about four days of stepping.
pub const DEFAULT_MAX_STEPS: f64 = 1e10;

/// Bytes a CSV field takes (`-1.1409999999999997e-5,`, 18 measured on case A's rows).
const FIELD_BYTES: f64 = 20.0;

/// Bytes a VTK snapshot takes per node, and for the hub outline and the file's frame.
const VTK_NODE_BYTES: f64 = 150.0;
const VTK_FIXED_BYTES: f64 = 8192.0;

/// What a run of a case will take, from its keys alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Steps: exact for a fixed step; for an adaptive one the fewest it can take (steps end
    /// on every output row, and are at most `dt_max_s` long).
    pub steps: f64,
    /// Whether [`Self::steps`] is a lower bound (adaptive steps).
    pub adaptive: bool,
    /// Rows of `timeseries.csv`, the one at t = 0 included.
    pub rows: f64,
    /// Bytes of `timeseries.csv`, `geometry.csv` and the VTK snapshots together, the mesh
    /// taken at its largest (after the splits the deployment makes).
    pub bytes: f64,
}

/// Outputs every `interval` to `t_end`: the one at t = 0, and one at the end where it falls
/// between two.
fn outputs(t_end: f64, interval: f64) -> f64 {
    let n = t_end / interval;
    let whole = (n + 1e-9 * n.max(1.0)).floor();
    let last = if n - whole > 1e-9 * n.max(1.0) {
        1.0
    } else {
        0.0
    };
    whole + 1.0 + last
}

/// Nodes of the whole sail at the end of the run: each tether's deployed length in elements
/// of the split length, within `max_elements`.
fn final_nodes(case: &Case) -> f64 {
    let (t, d) = (&case.tether, &case.deployment);
    (0..t.count)
        .map(|j| {
            let mut elements = t.initial_elements.max(1) as f64;
            if d.split {
                let v = case.tether_values(j);
                let reeled = v.initial_length_m + v.speed_mps * case.integrator.t_end_s;
                let length = d
                    .target_length_m
                    .map_or(reeled, |target| target.min(reeled));
                elements = elements.max((length / d.element_length_m).ceil());
                if let Some(max) = d.max_elements {
                    elements = elements.min(max as f64);
                }
            }
            elements + 1.0
        })
        .sum()
}

/// The estimate for `case` (validated or not: a non-finite key gives non-finite numbers,
/// which the range checks refuse first).
pub fn estimate(case: &Case) -> Estimate {
    let (int, out) = (&case.integrator, &case.output);
    let t_end = int.t_end_s;
    let rows = outputs(t_end, out.interval_s);
    let adaptive = int.adaptive();
    let steps = if adaptive {
        (rows - 1.0).max((t_end / int.dt_max_s).ceil())
    } else {
        (t_end / int.dt_s).round().max(1.0)
    };
    let fields = |header: &str| header.split(',').count() as f64;
    let nodes = final_nodes(case);
    let mut bytes = (rows + 1.0)
        * fields(&columns::timeseries(
            case.tether.count,
            case.esail_enabled(),
            !case.cuts.is_empty(),
        ))
        * FIELD_BYTES;
    if let Some(every) = out.geometry_interval_s {
        bytes += outputs(t_end, every) * nodes * fields(columns::GEOMETRY) * FIELD_BYTES;
    }
    if let Some(every) = out.vtk_interval_s {
        bytes += outputs(t_end, every) * (nodes * VTK_NODE_BYTES + VTK_FIXED_BYTES);
    }
    Estimate {
        steps,
        adaptive,
        rows,
        bytes,
    }
}

/// `1,501` below ten million, `7.5e10` above.
pub fn count(x: f64) -> String {
    if !(x.is_finite() && x < 1e7) {
        return format!("{x:.2e}");
    }
    let digits = format!("{:.0}", x.max(0.0));
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `912 B`, `1.9 MB`, `271 MB`, `45 TB` (powers of 1000).
pub fn bytes(x: f64) -> String {
    const UNITS: [&str; 6] = ["kB", "MB", "GB", "TB", "PB", "EB"];
    if !x.is_finite() {
        return format!("{x} B");
    }
    if x < 1000.0 {
        return format!("{x:.0} B");
    }
    let mut v = x / 1000.0;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < UNITS.len() {
        v /= 1000.0;
        unit += 1;
    }
    let digits = if v < 10.0 { 1 } else { 0 };
    format!("{v:.digits$} {}", UNITS[unit])
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let at_least = if self.adaptive { "at least " } else { "" };
        write!(
            f,
            "{at_least}{} steps, {} rows, about {} of output",
            count(self.steps),
            count(self.rows),
            bytes(self.bytes)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_bytes_read_as_people_write_them() {
        assert_eq!(count(0.0), "0");
        assert_eq!(count(999.0), "999");
        assert_eq!(count(1501.0), "1,501");
        assert_eq!(count(1_500_000.0), "1,500,000");
        assert_eq!(count(7.5e10), "7.50e10");
        assert_eq!(bytes(912.0), "912 B");
        assert_eq!(bytes(1.94e6), "1.9 MB");
        assert_eq!(bytes(2.71e8), "271 MB");
        assert_eq!(bytes(4.5e13), "45 TB");
    }

    #[test]
    fn case_a_takes_its_steps_and_rows() {
        let a = super::super::builtin("A").unwrap();
        let e = estimate(&a);
        // 750 s at 0.5 ms, a row every 0.5 s and one at t = 0.
        assert_eq!((e.steps, e.rows, e.adaptive), (1.5e6, 1501.0, false));
        // 72 fields a row.
        assert!(e.bytes > 1501.0 * 72.0 * 10.0 && e.bytes < 1501.0 * 72.0 * 30.0);
    }
}
