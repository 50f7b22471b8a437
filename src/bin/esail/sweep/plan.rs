//! `esail sweep plan`: expand a sweep file into runs, validate every one, then write the
//! sweep directory. Nothing is written unless every run is a valid case.

use super::sample::latin_hypercube;
use super::spec::{Base, Spec};
use super::{SweepError, run_dir};
use esail::case::{self, Case, CaseError};
use esail::output::atomic_write;
use std::path::{Path, PathBuf};

/// A planned sweep, as read back from its directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub dir: PathBuf,
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// Per run, its value of each key as TOML text (`0.004`, `true`, `"x"`).
    pub values: Vec<Vec<String>>,
}

impl Plan {
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Reads the plan of a sweep directory (`runs.csv`; `sweep.toml` must exist).
    pub fn load(dir: &Path) -> Result<Plan, SweepError> {
        if !dir.join("sweep.toml").is_file() {
            return Err(SweepError::Input(format!(
                "{}: not a planned sweep (no sweep.toml); run `esail sweep plan FILE --out {}` first",
                dir.display(),
                dir.display()
            )));
        }
        let path = dir.join("runs.csv");
        let corrupt = |e: &dyn std::fmt::Display| {
            SweepError::Input(format!("{}: cannot read the plan: {e}", path.display()))
        };
        let mut reader = csv::Reader::from_path(&path).map_err(|e| corrupt(&e))?;
        let header = reader.headers().map_err(|e| corrupt(&e))?.clone();
        if header.get(0) != Some("index") {
            return Err(corrupt(&"the first column is not `index`"));
        }
        let keys: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
        let mut values = Vec::new();
        for (i, record) in reader.records().enumerate() {
            let record = record.map_err(|e| corrupt(&e))?;
            if record.get(0) != Some(i.to_string().as_str()) || record.len() != keys.len() + 1 {
                return Err(corrupt(&format!("row {} is not run {i}", i + 1)));
            }
            values.push(record.iter().skip(1).map(str::to_string).collect());
        }
        Ok(Plan {
            dir: dir.to_path_buf(),
            keys,
            values,
        })
    }

    /// `key=value, ...` of run `index`, for messages.
    pub fn describe(&self, index: usize) -> String {
        self.keys
            .iter()
            .zip(&self.values[index])
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The text of a case error without the `--set` framing (the sweep file is not a --set).
fn message(e: CaseError) -> String {
    match e {
        CaseError::BadSet { message, .. } => message,
        other => other.to_string(),
    }
}

/// The base case of a sweep.
fn base_case(spec: &Spec, origin: &str) -> Result<Case, SweepError> {
    match &spec.base {
        Base::Builtin(name) => case::builtin(name),
        Base::File(path) => case::load(path),
    }
    .map_err(|e| SweepError::Input(format!("{origin}: base: {e}")))
}

/// The swept values of every run, as TOML text: the grid's cartesian product (last key
/// fastest), each point combined with every sample.
pub fn expand(spec: &Spec) -> Vec<Vec<String>> {
    let mut rows: Vec<Vec<String>> = vec![Vec::new()];
    for (_, values) in &spec.grid {
        rows = rows
            .iter()
            .flat_map(|row| {
                values.iter().map(move |v| {
                    let mut r = row.clone();
                    r.push(v.to_string());
                    r
                })
            })
            .collect();
    }
    if let Some(s) = &spec.samples {
        let ranges: Vec<(f64, f64)> = s.ranges.iter().map(|(_, lo, hi)| (*lo, *hi)).collect();
        let points = latin_hypercube(s.n, &ranges, s.seed);
        rows = rows
            .iter()
            .flat_map(|row| {
                points.iter().map(move |p| {
                    let mut r = row.clone();
                    r.extend(p.iter().map(|x| toml::Value::Float(*x).to_string()));
                    r
                })
            })
            .collect();
    }
    rows
}

/// The case of one run: the base, the `[set]` overrides, the run's values, named
/// `<base>_NNNN`, validated.
fn run_case(
    base: &Case,
    sets: &[String],
    keys: &[String],
    values: &[String],
    index: usize,
) -> Result<Case, CaseError> {
    let mut all = sets.to_vec();
    all.extend(keys.iter().zip(values).map(|(k, v)| format!("{k}={v}")));
    let mut c = case::apply_sets(base.clone(), &all)?;
    c.name = format!("{}_{index:04}", base.name);
    case::validate(&c)?;
    Ok(c)
}

/// Plans the sweep of `file` into `out` (which must not exist or be empty).
pub fn plan(file: &Path, out: &Path) -> Result<Plan, SweepError> {
    let spec = Spec::load(file)?;
    let origin = file.display().to_string();
    let base = base_case(&spec, &origin)?;
    let input = |m: String| SweepError::Input(format!("{origin}: {m}"));

    let sets: Vec<String> = spec.sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
    for ((key, _), set) in spec.sets.iter().zip(&sets) {
        case::apply_sets(base.clone(), std::slice::from_ref(set))
            .map_err(|e| input(format!("[set] {key}: {}", message(e))))?;
    }
    let keys = spec.swept_keys();
    let values = expand(&spec);
    // Each key on its own first, so that a misspelt key is reported as such.
    for (k, key) in keys.iter().enumerate() {
        let section = if k < spec.grid.len() {
            "grid"
        } else {
            "samples"
        };
        let one = format!("{key}={}", values[0][k]);
        case::apply_sets(base.clone(), &[one]).map_err(|e| {
            let m = message(e);
            // Say the key once: most case messages start with it already.
            if m.starts_with(key.as_str()) {
                input(format!("[{section}] {m}"))
            } else {
                input(format!("[{section}] {key}: {m}"))
            }
        })?;
    }
    let mut cases = Vec::with_capacity(values.len());
    for (i, row) in values.iter().enumerate() {
        let c = run_case(&base, &sets, &keys, row, i).map_err(|e| {
            let plan = Plan {
                dir: out.to_path_buf(),
                keys: keys.clone(),
                values: vec![row.clone()],
            };
            input(format!("run {i} ({}): {}", plan.describe(0), message(e)))
        })?;
        cases.push(c);
    }

    if out.exists() {
        let empty = std::fs::read_dir(out)
            .map_err(|e| SweepError::Input(format!("--out {}: {e}", out.display())))?
            .next()
            .is_none();
        if !empty {
            return Err(SweepError::Input(format!(
                "--out {}: not empty; plan into a new directory (a sweep's runs are numbered)",
                out.display()
            )));
        }
    }
    let io = |p: &Path, e: std::io::Error| SweepError::io(p, e);
    for (i, c) in cases.iter().enumerate() {
        let d = run_dir(out, i);
        std::fs::create_dir_all(&d).map_err(|e| io(&d, e))?;
        let p = d.join("case.toml");
        atomic_write(&p, case::to_toml(c).as_bytes()).map_err(|e| io(&p, e))?;
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    let header: Vec<&str> = std::iter::once("index")
        .chain(keys.iter().map(String::as_str))
        .collect();
    let csv_err = |e: csv::Error| SweepError::Io(format!("runs.csv: {e}"));
    csv.write_record(&header).map_err(csv_err)?;
    for (i, row) in values.iter().enumerate() {
        let mut record = vec![i.to_string()];
        record.extend(row.iter().cloned());
        csv.write_record(&record).map_err(csv_err)?;
    }
    let bytes = csv
        .into_inner()
        .map_err(|e| SweepError::Io(format!("runs.csv: {e}")))?;
    let p = out.join("runs.csv");
    atomic_write(&p, &bytes).map_err(|e| io(&p, e))?;

    // The sweep as planned, self-contained: a base file is copied in beside it.
    let mut doc = toml::Table::new();
    let base_ref = match &spec.base {
        Base::Builtin(name) => name.clone(),
        Base::File(_) => {
            let p = out.join("base.toml");
            atomic_write(&p, case::to_toml(&base).as_bytes()).map_err(|e| io(&p, e))?;
            "base.toml".into()
        }
    };
    doc.insert("base".into(), toml::Value::String(base_ref));
    let table = |pairs: Vec<(String, toml::Value)>| toml::Value::Table(pairs.into_iter().collect());
    doc.insert("set".into(), table(spec.sets.clone()));
    doc.insert(
        "grid".into(),
        table(
            spec.grid
                .iter()
                .map(|(k, v)| (k.clone(), toml::Value::Array(v.clone())))
                .collect(),
        ),
    );
    if let Some(s) = &spec.samples {
        let mut t: Vec<(String, toml::Value)> = vec![
            ("n".into(), toml::Value::Integer(s.n as i64)),
            ("seed".into(), toml::Value::Integer(s.seed as i64)),
        ];
        for (k, lo, hi) in &s.ranges {
            t.push((
                k.clone(),
                toml::Value::Array(vec![toml::Value::Float(*lo), toml::Value::Float(*hi)]),
            ));
        }
        doc.insert("samples".into(), table(t));
    }
    let text = format!(
        "# Planned by `esail sweep plan {}`: {} runs, listed in runs.csv.\n{}",
        file.display(),
        values.len(),
        toml::to_string(&doc).map_err(|e| SweepError::Io(format!("sweep.toml: {e}")))?
    );
    let p = out.join("sweep.toml");
    atomic_write(&p, text.as_bytes()).map_err(|e| io(&p, e))?;
    Ok(Plan {
        dir: out.to_path_buf(),
        keys,
        values,
    })
}
