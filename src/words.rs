//! How messages name the options of the front end they reach: the CLI's flags (`--force`,
//! `--set k=v`), or the Python package's arguments (`force=True`, `set={"k": v}`), so that
//! an error tells each user what to type. The Python extension calls [`speak_python`] once
//! when it loads; every message the library builds asks here.

use std::sync::atomic::{AtomicBool, Ordering};

static PYTHON: AtomicBool = AtomicBool::new(false);

/// From now on, name the Python package's arguments (called by the extension module).
pub fn speak_python() {
    PYTHON.store(true, Ordering::Relaxed);
}

fn python() -> bool {
    PYTHON.load(Ordering::Relaxed)
}

/// The option that replaces a run already in the output directory.
pub fn force() -> &'static str {
    if python() { "force=True" } else { "--force" }
}

/// The option that names another output directory.
pub fn out_dir() -> &'static str {
    if python() { "out=DIR" } else { "--out DIR" }
}

/// How to start a case again in the same directory.
pub fn run_again() -> String {
    if python() {
        "esail.run(..., force=True)".into()
    } else {
        "esail run ... --force".into()
    }
}

/// How to resume the run directory `dir`.
pub fn resume(dir: &str) -> String {
    if python() {
        format!("esail.resume({dir:?})")
    } else {
        format!("`esail resume {dir}`")
    }
}

/// An override of `key` by `value` (TOML syntax), as the user writes it.
pub fn set(key: &str, value: &str) -> String {
    if python() {
        format!("set={{{key:?}: {value}}}")
    } else {
        format!("--set {key}={value}")
    }
}

/// An override argument `key=value` as the user wrote it (the `KEY=VALUE` of `--set`).
pub fn set_arg(arg: &str) -> String {
    match arg.split_once('=') {
        Some((key, value)) => set(key.trim(), value.trim()),
        None if python() => format!("set {arg:?}"),
        None => format!("--set {arg}"),
    }
}

/// Where overrides come from, in a list of places ("its case.toml or --set").
pub fn sets() -> &'static str {
    if python() { "set=" } else { "--set" }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cli_words_are_its_flags() {
        // The Python words are checked by python/tests, in a process of their own.
        assert_eq!(force(), "--force");
        assert_eq!(
            set_arg("integrator.t_end_s=10.0"),
            "--set integrator.t_end_s=10.0"
        );
        assert_eq!(resume("out/A"), "`esail resume out/A`");
    }
}
