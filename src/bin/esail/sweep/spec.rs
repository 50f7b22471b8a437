//! The sweep file: a base case, overrides for every run, a grid and Latin-hypercube samples.
//!
//! ```toml
//! base = "E"                        # built-in case, or a case file relative to this file
//! [set]                             # dotted keys applied to every run, as --set
//! "integrator.t_end_s" = 300.0
//! [grid]                            # cartesian product of these lists
//! "thrust.force_n" = [0.004, 0.005]
//! [samples]                         # Latin hypercube, beside or in place of the grid
//! n = 16
//! seed = 1
//! "deployment.speed_mps" = [0.1, 0.3]
//! ```
//!
//! Keys of a table come out in alphabetical order (the TOML reader sorts them); that order
//! is the order of the columns and of the loops, the last grid key varying fastest.

use super::SweepError;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// Where the base case comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    Builtin(String),
    /// A case file, resolved against the sweep file's folder.
    File(PathBuf),
}

/// `[samples]`: `n` Latin-hypercube points over `[lo, hi]` per key, from `seed`.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    pub n: usize,
    pub seed: u64,
    pub ranges: Vec<(String, f64, f64)>,
}

/// A parsed sweep file; keys are not checked against the case schema here (see `plan`).
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub base: Base,
    pub sets: Vec<(String, Value)>,
    pub grid: Vec<(String, Vec<Value>)>,
    pub samples: Option<Samples>,
}

const TOP: [&str; 4] = ["base", "set", "grid", "samples"];

fn bad(origin: &str, message: String) -> SweepError {
    SweepError::Input(format!("{origin}: {message}"))
}

impl Spec {
    /// Reads a sweep file.
    pub fn load(path: &Path) -> Result<Spec, SweepError> {
        use esail::case::CaseError;
        let origin = path.display().to_string();
        let text = std::fs::File::open(path)
            .map_err(|source| CaseError::Io {
                path: path.to_path_buf(),
                source,
            })
            .and_then(|f| esail::case::read_input(f, &origin))
            .map_err(|e| match e {
                CaseError::Io { source, .. } => {
                    SweepError::Input(format!("cannot read sweep file {origin}: {source}"))
                }
                e => SweepError::Input(e.to_string()),
            })?;
        let folder = path.parent().unwrap_or(Path::new("."));
        Spec::parse(&text, &path.display().to_string(), folder)
    }

    /// Reads a sweep from TOML text; `origin` labels errors, `folder` resolves a base file.
    pub fn parse(text: &str, origin: &str, folder: &Path) -> Result<Spec, SweepError> {
        let table: Table = text
            .parse()
            .map_err(|e: toml::de::Error| bad(origin, format!("malformed TOML: {e}")))?;
        for key in table.keys() {
            if !TOP.contains(&key.as_str()) {
                return Err(bad(
                    origin,
                    format!(
                        "unknown key `{key}` at the top level (allowed there: {})",
                        TOP.join(", ")
                    ),
                ));
            }
        }
        let base = match table.get("base") {
            // A built-in name wins over a file of the same name.
            Some(Value::String(s)) if esail::case::builtin(s).is_ok() => Base::Builtin(s.clone()),
            Some(Value::String(s)) => Base::File(folder.join(s)),
            Some(other) => {
                return Err(bad(
                    origin,
                    format!(
                        "base: expected a built-in case name or a case file, found {} {other}",
                        other.type_str()
                    ),
                ));
            }
            None => {
                return Err(bad(
                    origin,
                    "base: missing; name a built-in case (base = \"E\") or a case file".into(),
                ));
            }
        };
        let section = |name: &str| -> Result<Option<&Table>, SweepError> {
            match table.get(name) {
                None => Ok(None),
                Some(Value::Table(t)) => Ok(Some(t)),
                Some(other) => Err(bad(
                    origin,
                    format!("[{name}]: expected a table, found {}", other.type_str()),
                )),
            }
        };
        let sets = section("set")?
            .map(|t| t.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let mut grid = Vec::new();
        for (key, value) in section("grid")?.into_iter().flatten() {
            match value {
                Value::Array(values) if values.is_empty() => {
                    return Err(bad(
                        origin,
                        format!("[grid] {key}: empty list; give at least one value"),
                    ));
                }
                Value::Array(values) => grid.push((key.clone(), values.clone())),
                other => {
                    return Err(bad(
                        origin,
                        format!(
                            "[grid] {key}: expected a list of values, found {} {other}",
                            other.type_str()
                        ),
                    ));
                }
            }
        }
        let samples = section("samples")?
            .map(|t| parse_samples(t, origin))
            .transpose()?;
        if grid.is_empty() && samples.is_none() {
            return Err(bad(
                origin,
                "nothing to sweep: give a [grid] of lists or [samples] ranges".into(),
            ));
        }
        let spec = Spec {
            base,
            sets,
            grid,
            samples,
        };
        let swept = spec.swept_keys();
        for (i, key) in swept.iter().enumerate() {
            if swept[..i].contains(key) {
                return Err(bad(
                    origin,
                    format!("{key}: swept both in [grid] and in [samples]"),
                ));
            }
            if spec.sets.iter().any(|(k, _)| k == key) {
                return Err(bad(
                    origin,
                    format!("{key}: both set in [set] and swept; keep one"),
                ));
            }
        }
        Ok(spec)
    }

    /// The swept keys: the grid's, then the samples'.
    pub fn swept_keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = self.grid.iter().map(|(k, _)| k.clone()).collect();
        if let Some(s) = &self.samples {
            keys.extend(s.ranges.iter().map(|(k, _, _)| k.clone()));
        }
        keys
    }
}

fn parse_samples(t: &Table, origin: &str) -> Result<Samples, SweepError> {
    let count = |name: &str| -> Result<Option<u64>, SweepError> {
        match t.get(name) {
            None => Ok(None),
            Some(Value::Integer(i)) if *i >= 0 => Ok(Some(*i as u64)),
            Some(other) => Err(bad(
                origin,
                format!("[samples] {name}: expected a non-negative integer, found {other}"),
            )),
        }
    };
    let n =
        count("n")?.ok_or_else(|| bad(origin, "[samples] n: missing; how many samples?".into()))?;
    if n == 0 {
        return Err(bad(
            origin,
            "[samples] n: must be at least 1, found 0".into(),
        ));
    }
    let seed = count("seed")?.unwrap_or(1);
    let mut ranges = Vec::new();
    for (key, value) in t {
        if key == "n" || key == "seed" {
            continue;
        }
        let pair: Option<(f64, f64)> = match value {
            Value::Array(v) if v.len() == 2 => match (number(&v[0]), number(&v[1])) {
                (Some(lo), Some(hi)) => Some((lo, hi)),
                _ => None,
            },
            _ => None,
        };
        let Some((lo, hi)) = pair else {
            return Err(bad(
                origin,
                format!("[samples] {key}: expected a range [lo, hi] of two numbers, found {value}"),
            ));
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(bad(
                origin,
                format!("[samples] {key}: the range must be finite, found [{lo}, {hi}]"),
            ));
        }
        if lo > hi {
            return Err(bad(
                origin,
                format!("[samples] {key}: lo > hi in [{lo}, {hi}]; give [lo, hi] with lo <= hi"),
            ));
        }
        ranges.push((key.clone(), lo, hi));
    }
    if ranges.is_empty() {
        return Err(bad(
            origin,
            "[samples]: no ranges; add `\"dotted.key\" = [lo, hi]`".into(),
        ));
    }
    Ok(Samples {
        n: n as usize,
        seed,
        ranges,
    })
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}
