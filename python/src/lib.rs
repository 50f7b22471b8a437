//! `esail._esail`: the native half of the Python package. It converts between Python objects
//! and the esail crate's cases and results and calls `esail::api`, the same run path as the
//! CLI; the public API (argument dispatch, `Result`, exceptions) is `esail/__init__.py`.

use esail::api::{self, Columns, RunError};
use esail::case::{self, Case, CaseError};
use esail::output::run_dir::{Resumed, RunDir, RunDirError};
use esail::output::summary::Summary;
use esail::sim::Status;
use pyo3::exceptions::{
    PyBlockingIOError, PyFileExistsError, PyFileNotFoundError, PyKeyboardInterrupt, PyOSError,
    PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyByteArray, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;
use toml::Value;

/// How often a run in progress looks for a pending Ctrl-C (it takes the GIL to do so).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// `esail.CaseError(message, field)`, defined in Python so that it can carry `.field`.
fn case_error(py: Python<'_>, e: &CaseError) -> PyErr {
    if let CaseError::Io { path, source } = e
        && source.kind() == std::io::ErrorKind::NotFound
    {
        return PyFileNotFoundError::new_err((2, e.to_string(), path.display().to_string()));
    }
    if let CaseError::Io { .. } = e {
        return PyOSError::new_err(e.to_string());
    }
    raise_case_error(py, e.to_string(), e.field())
}

fn raise_case_error(py: Python<'_>, message: String, field: Option<String>) -> PyErr {
    match py
        .import("esail")
        .and_then(|m| m.getattr("CaseError"))
        .and_then(|cls| cls.call1((message, field)))
    {
        Ok(err) => PyErr::from_value(err),
        Err(e) => e,
    }
}

/// A Python value as a TOML value; `None` for Python's `None` (a key left out).
fn to_toml(py: Python<'_>, v: &Bound<'_, PyAny>, field: &str) -> PyResult<Option<Value>> {
    if v.is_none() {
        return Ok(None);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Some(Value::Boolean(v.extract()?)));
    }
    if v.is_instance_of::<PyInt>() {
        return match v.extract::<i64>() {
            Ok(i) => Ok(Some(Value::Integer(i))),
            Err(_) => Err(raise_case_error(
                py,
                format!(
                    "{field}: integer {v} is too {}: a case integer is at most {} in size (a \
                     number key also takes a float, e.g. 1e20)",
                    if v.gt(0)? { "large" } else { "small" },
                    i64::MAX
                ),
                Some(field.to_string()),
            )),
        };
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Some(Value::Float(v.extract()?)));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Some(Value::String(v.extract()?)));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(Some(Value::Table(to_table(py, d, field)?)));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            let at = format!("{field}[{i}]");
            match to_toml(py, &item?, &at)? {
                Some(x) => items.push(x),
                None => {
                    return Err(raise_case_error(
                        py,
                        format!("{at}: None is not allowed in an array"),
                        Some(field.to_string()),
                    ));
                }
            }
        }
        return Ok(Some(Value::Array(items)));
    }
    // numpy scalars and arrays: their Python equivalents.
    if v.hasattr("tolist")? {
        return to_toml(py, &v.call_method0("tolist")?, field);
    }
    let kind = v.get_type().name()?.to_string();
    Err(raise_case_error(
        py,
        format!("{field}: expected a number, string, boolean, list or dict, found {kind}"),
        Some(field.to_string()),
    ))
}

fn to_table(py: Python<'_>, d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in d.iter() {
        let Ok(key) = k.extract::<String>() else {
            return Err(raise_case_error(
                py,
                format!("{prefix}: keys must be strings, found {k:?}"),
                Some(prefix.to_string()),
            ));
        };
        let field = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        if let Some(value) = to_toml(py, &v, &field)? {
            table.insert(key, value);
        }
    }
    Ok(table)
}

fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(x) => x.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Table(t) => table_to_py(py, t)?.into_any(),
    })
}

fn table_to_py<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, to_py(py, v)?)?;
    }
    Ok(d)
}

fn case_to_py<'py>(py: Python<'py>, c: &Case) -> PyResult<Bound<'py, PyDict>> {
    let t = case::to_table(c).map_err(|e| case_error(py, &e))?;
    table_to_py(py, &t)
}

fn case_from_py(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Case> {
    let t = to_table(py, d, "")?;
    case::from_table(t).map_err(|e| case_error(py, &e))
}

/// Built-in case names and descriptions.
#[pyfunction]
fn cases() -> Vec<(String, String)> {
    case::builtin_names()
        .iter()
        .map(|n| {
            let d = case::builtin(n).map(|c| c.description).unwrap_or_default();
            (n.to_string(), d)
        })
        .collect()
}

/// A built-in case as a nested dict.
#[pyfunction]
fn builtin<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let c = case::builtin(name).map_err(|e| case_error(py, &e))?;
    case_to_py(py, &c)
}

/// A case file as a nested dict (keys and types checked, ranges not).
#[pyfunction]
fn load<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let c = case::load(&path).map_err(|e| case_error(py, &e))?;
    case_to_py(py, &c)
}

/// A case dict as TOML text, every key written in schema order.
#[pyfunction]
fn dumps(py: Python<'_>, case: &Bound<'_, PyDict>) -> PyResult<String> {
    Ok(case::to_toml(&case_from_py(py, case)?))
}

/// The case to run: `(kind, value)` with kind "dict", "name" or "file", then `sets` applied as
/// `--set` does, then validated.
fn resolve(
    py: Python<'_>,
    kind: &str,
    value: &Bound<'_, PyAny>,
    sets: &Bound<'_, PyDict>,
) -> PyResult<Case> {
    let base = match kind {
        "dict" => case_from_py(py, value.cast::<PyDict>()?)?,
        "name" => case::builtin(&value.extract::<String>()?).map_err(|e| case_error(py, &e))?,
        "file" => case::load(&value.extract::<PathBuf>()?).map_err(|e| case_error(py, &e))?,
        other => return Err(PyTypeError::new_err(format!("unknown case source {other}"))),
    };
    let mut values = Vec::new();
    for (k, v) in sets.iter() {
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!("set: keys must be dotted-key strings, found {k:?}"))
        })?;
        match to_toml(py, &v, &key)? {
            Some(v) => values.push((key, v)),
            None => {
                return Err(raise_case_error(
                    py,
                    format!("set {key}: None cannot be set; leave the key out instead"),
                    Some(key),
                ));
            }
        }
    }
    let c = case::apply_values(base, &values).map_err(|e| case_error(py, &e))?;
    case::validate(&c).map_err(|e| case_error(py, &e))?;
    Ok(c)
}

/// Columns as a dict of column name to `bytearray` of native-endian float64 values.
fn columns_to_py<'py>(py: Python<'py>, c: &Columns) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, values) in c.names.iter().zip(&c.values) {
        let raw = PyByteArray::new_with(py, values.len() * 8, |buf| {
            for (chunk, x) in buf.chunks_exact_mut(8).zip(values) {
                chunk.copy_from_slice(&x.to_ne_bytes());
            }
            Ok(())
        })?;
        d.set_item(name, raw)?;
    }
    Ok(d)
}

type Raw<'py> = (String, Bound<'py, PyDict>, Option<Bound<'py, PyDict>>);

fn finished_to_py<'py>(py: Python<'py>, f: &api::Finished) -> PyResult<Raw<'py>> {
    let summary = summary_json(&f.summary)?;
    let ts = columns_to_py(py, &f.timeseries)?;
    let geo = f
        .geometry
        .as_ref()
        .map(|g| columns_to_py(py, g))
        .transpose()?;
    Ok((summary, ts, geo))
}

fn summary_json(s: &Summary) -> PyResult<String> {
    serde_json::to_string(s).map_err(|e| PyOSError::new_err(e.to_string()))
}

/// The worker threads `threads=` asks for (None: the machine's cores, as the CLI without
/// `--threads`), capped at the machine's cores with a `RuntimeWarning` as `--threads` is.
fn worker_threads(py: Python<'_>, threads: Option<usize>) -> PyResult<Option<usize>> {
    let Some(n) = threads else { return Ok(None) };
    let (capped_n, capped) = api::worker_threads(n);
    if let Some(why) = capped {
        let message = std::ffi::CString::new(format!("threads={n} {why}"))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyRuntimeWarning>(),
            &message,
            2,
        )?;
    }
    Ok(Some(capped_n))
}

/// Runs `f` without the GIL on `threads` workers (see [`api::with_threads`]); `f` gets a stop
/// check that is true once Ctrl-C is pending (the signal is then re-raised as the Python
/// exception its handler makes, KeyboardInterrupt). Python runs signal handlers on its main
/// thread only, and the run steps on a pool worker: so the calling thread waits for the run
/// and looks for signals meanwhile, every [`SIGNAL_POLL`], and the run's check reads the flag
/// it sets.
fn detached<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    f: impl FnOnce(&mut dyn FnMut() -> bool) -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let stop = AtomicBool::new(false);
    let (done, result) = mpsc::channel();
    // Shared with the detached closure below (a receiver alone is not `Sync`).
    let result = std::sync::Mutex::new(result);
    let mut pending: Option<PyErr> = None;
    let out = std::thread::scope(|scope| {
        let stop = &stop;
        scope.spawn(move || {
            let out = api::with_threads(threads, || f(&mut || stop.load(Ordering::Relaxed)));
            // The receiver waits for this unless it has panicked.
            let _ = done.send(out);
        });
        loop {
            let next = py.detach(|| match result.lock() {
                Ok(r) => r.recv_timeout(SIGNAL_POLL),
                Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
            });
            match next {
                Ok(out) => return out,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if pending.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        pending = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
                // The run panicked: the scope re-raises its panic.
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err("the run's thread stopped without a result".to_string());
                }
            }
        }
    });
    out.map(|out| (out, pending))
        .map_err(pyo3::exceptions::PyRuntimeError::new_err)
}

fn run_error(e: RunError) -> PyErr {
    match e {
        RunError::Dir(RunDirError::Busy(e)) => PyBlockingIOError::new_err(e.to_string()),
        RunError::Dir(e @ RunDirError::Input(_)) => PyFileExistsError::new_err(e.to_string()),
        RunError::Dir(e) => PyOSError::new_err(e.to_string()),
        RunError::Output(m) => PyOSError::new_err(m),
    }
}

/// The columns of a run directory's CSV files, with its summary.
fn read_dir<'py>(
    py: Python<'py>,
    dir: &Path,
    summary: String,
    geometry: bool,
) -> PyResult<Raw<'py>> {
    let read = |name: &str| {
        Columns::read_csv(&dir.join(name)).map_err(|e| PyOSError::new_err(format!("{e:#}")))
    };
    let ts = columns_to_py(py, &read("timeseries.csv")?)?;
    let geo = if geometry {
        Some(columns_to_py(py, &read("geometry.csv")?)?)
    } else {
        None
    };
    Ok((summary, ts, geo))
}

/// A run that stopped on Ctrl-C: the Python exception its handler raised. A Ctrl-C that came
/// too late to stop the run (after its last step) is raised all the same, as Python raises a
/// signal that arrives during any call: dropping it would lose the user's interrupt.
fn interrupted(status: &str, pending: Option<PyErr>) -> PyResult<()> {
    if let Some(e) = pending {
        return Err(e);
    }
    if status == Status::Interrupted.as_str() {
        return Err(PyKeyboardInterrupt::new_err("run interrupted"));
    }
    Ok(())
}

/// Run a case; returns (summary JSON, timeseries columns, geometry columns or None).
#[pyfunction]
#[pyo3(signature = (kind, value, sets, out, force, progress, threads))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    kind: &str,
    value: &Bound<'py, PyAny>,
    sets: &Bound<'py, PyDict>,
    out: Option<PathBuf>,
    force: bool,
    progress: bool,
    threads: Option<usize>,
) -> PyResult<Raw<'py>> {
    let c = resolve(py, kind, value, sets)?;
    let threads = worker_threads(py, threads)?;
    match out {
        None => {
            let (result, pending) =
                detached(py, threads, |poll| api::run_in_memory(&c, progress, poll))?;
            let f = result.map_err(run_error)?;
            interrupted(&f.summary.status, pending)?;
            finished_to_py(py, &f)
        }
        Some(dir) => {
            let (mut sink, mut sim) =
                api::start_dir(&c, &dir, !progress, force).map_err(run_error)?;
            let (result, pending) =
                detached(py, threads, |poll| api::execute(&mut sim, &mut sink, poll))?;
            let summary = result.map_err(run_error)?;
            drop(sink);
            interrupted(&summary.status, pending)?;
            read_dir(
                py,
                &dir,
                summary_json(&summary)?,
                c.output.geometry_interval_s.is_some(),
            )
        }
    }
}

/// Continue a run directory from its checkpoint (`sets`: the keys a resumed run may change);
/// returns as `run`.
#[pyfunction]
#[pyo3(signature = (dir, sets, progress, threads))]
fn resume<'py>(
    py: Python<'py>,
    dir: PathBuf,
    sets: &Bound<'py, PyDict>,
    progress: bool,
    threads: Option<usize>,
) -> PyResult<Raw<'py>> {
    let threads = worker_threads(py, threads)?;
    let mut args = Vec::new();
    for (k, v) in sets.iter() {
        let key: String = k.extract()?;
        if let Some(v) = to_toml(py, &v, &key)? {
            args.push(format!("{key}={v}"));
        }
    }
    let reopened = RunDir::reopen(&dir, &args, !progress).map_err(|e| match e {
        RunDirError::Input(m) => PyValueError::new_err(m),
        e => run_error(RunError::Dir(e)),
    })?;
    match reopened {
        Resumed::Nothing(_) => {
            let path = dir.join("summary.json");
            let summary = std::fs::read_to_string(&path)
                .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
            let geometry = dir.join("geometry.csv").is_file();
            read_dir(py, &dir, summary, geometry)
        }
        Resumed::Continue(mut sink, mut sim) => {
            let geometry = sink.case().output.geometry_interval_s.is_some();
            let (result, pending) =
                detached(py, threads, |poll| api::execute(&mut sim, &mut sink, poll))?;
            let summary = result.map_err(run_error)?;
            drop(sink);
            interrupted(&summary.status, pending)?;
            read_dir(py, &dir, summary_json(&summary)?, geometry)
        }
    }
}

#[pymodule]
fn _esail(m: &Bound<'_, PyModule>) -> PyResult<()> {
    esail::cpu::check().map_err(pyo3::exceptions::PyImportError::new_err)?;
    esail::words::speak_python();
    m.add_function(wrap_pyfunction!(cases, m)?)?;
    m.add_function(wrap_pyfunction!(builtin, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(dumps, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    Ok(())
}
