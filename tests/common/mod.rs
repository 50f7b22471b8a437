//! Shared helpers for the integration tests.
#![allow(dead_code)]

use esail::case::{self, Case};

/// A built-in case, unchanged.
pub fn case(name: &str) -> Case {
    case::builtin(name).expect("built-in case")
}

/// A closed system: no gravity, no control torque, no thrust.
pub fn closed(mut c: Case) -> Case {
    c.orbit.gravity = false;
    c.spin.control = false;
    c.thrust.force_n = 0.0;
    c
}

/// Deterministic pseudo-random numbers in [-1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// A directory for one test under the system's temporary directory (named by `name` and the
/// process), emptied when made and removed when dropped, so that a test run leaves nothing
/// behind. It reads as the [`std::path::Path`] it names.
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("esail-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        Scratch(d)
    }

    /// [`Scratch::new`], and the directory made.
    pub fn made(name: &str) -> Self {
        let d = Self::new(name);
        std::fs::create_dir_all(&d.0).expect("a directory in the temporary directory");
        d
    }
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
