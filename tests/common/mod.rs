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
