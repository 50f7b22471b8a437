//! A finished run of the study, read back for a report section: its timeseries columns by
//! name with lookups by time, and the case it ran.

use crate::report::{RunRecord, Series};
use esail::case::{self, Case};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// A run's timeseries with lookups by time.
pub struct Run {
    pub s: Series,
    pub case: Case,
    pub record: RunRecord,
    pub hub_mass: f64,
    pub ru_mass: f64,
    /// The first jam's time (NaN without one).
    pub jam_s: f64,
}

impl Run {
    /// The run `name`, if it finished and its files read back.
    pub fn read(runs: &BTreeMap<String, RunRecord>, name: &str) -> Option<Self> {
        let rec = runs.get(name)?;
        let s = Series::read(&rec.dir).ok()?;
        let c = std::fs::read_to_string(rec.dir.join("case.toml"))
            .ok()
            .and_then(|t| case::from_toml_str(&t, "case.toml").ok())?;
        Some(Self {
            s,
            record: rec.clone(),
            hub_mass: c.hub.mass_kg,
            ru_mass: c.tether.remote_unit_mass_kg,
            jam_s: c.jams.first().map_or(f64::NAN, |j| j.time_s),
            case: c,
        })
    }

    pub fn t(&self) -> &[f64] {
        self.s.col("t_s").unwrap_or(&[])
    }

    pub fn col(&self, name: &str) -> &[f64] {
        self.s.col(name).unwrap_or(&[])
    }

    /// Column `name` at time `t` (linear between rows); None past the run's end.
    pub fn at(&self, name: &str, t: f64) -> Option<f64> {
        let (ts, y) = (self.t(), self.col(name));
        let i = ts.iter().position(|&x| x >= t - 1e-9)?;
        if i == 0 || (ts[i] - t).abs() <= 1e-9 {
            return y.get(i).copied();
        }
        let f = (t - ts[i - 1]) / (ts[i] - ts[i - 1]);
        Some(y[i - 1] + f * (y[i] - y[i - 1]))
    }

    pub fn vec_at(&self, prefix: &str, suffix: &str, t: f64) -> Option<Vector3<f64>> {
        let c = |a: &str| self.at(&format!("{prefix}{a}{suffix}"), t);
        Some(Vector3::new(c("x")?, c("y")?, c("z")?))
    }

    pub fn hub_pos(&self, t: f64) -> Option<Vector3<f64>> {
        self.vec_at("hub_", "_m", t)
    }

    pub fn hub_momentum(&self, t: f64) -> Option<Vector3<f64>> {
        Some(self.vec_at("hub_v", "_mps", t)? * self.hub_mass)
    }

    pub fn ru_momentum(&self, j: usize, t: f64) -> Option<Vector3<f64>> {
        Some(self.vec_at("ru_v", &format!("_mps_{j}"), t)? * self.ru_mass)
    }

    /// Largest `|col|` over rows with `from <= t <= to`, and its time.
    pub fn max_in(&self, name: &str, from: f64, to: f64) -> Option<(f64, f64)> {
        self.t()
            .iter()
            .zip(self.col(name))
            .filter(|(t, v)| **t >= from && **t <= to && v.is_finite())
            .map(|(t, v)| (v.abs(), *t))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Mean of a column over rows with `from <= t < to`.
    pub fn mean_in(&self, name: &str, from: f64, to: f64) -> Option<f64> {
        let v: Vec<f64> = self
            .t()
            .iter()
            .zip(self.col(name))
            .filter(|(t, v)| **t >= from && **t < to && v.is_finite())
            .map(|(_, v)| *v)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Fraction of rows with `from <= t <= to` at which `col` is zero (a slack element).
    pub fn slack_fraction(&self, name: &str, from: f64, to: f64) -> f64 {
        let v: Vec<f64> = self
            .t()
            .iter()
            .zip(self.col(name))
            .filter(|(t, _)| **t >= from && **t <= to)
            .map(|(_, v)| *v)
            .collect();
        v.iter().filter(|x| **x <= 0.0).count() as f64 / v.len().max(1) as f64
    }

    pub fn end(&self) -> f64 {
        self.t().last().copied().unwrap_or(0.0)
    }
}

impl Run {
    /// The impulse of the remote units' thrusts from 0 to each row (G axes, N s): `thrust_n_j`
    /// along tether j's `+y'` (`z x radial` in the body frame, turned by the hub's attitude).
    /// A row's thrust is taken to hold until the next row: a jam on a row time already shows
    /// in that row.
    pub fn thrust_impulse(&self) -> Vec<Vector3<f64>> {
        let t = self.t();
        let euler: Vec<&[f64]> = ["roll_deg", "pitch_deg", "yaw_deg"]
            .iter()
            .map(|c| self.col(c))
            .collect();
        let dirs: Vec<Vector3<f64>> = self
            .case
            .tether
            .anchors_m
            .iter()
            .map(|a| Vector3::z().cross(&Vector3::new(a[0], a[1], 0.0).normalize()))
            .collect();
        let thrust: Vec<&[f64]> = (1..=dirs.len())
            .map(|j| self.col(&format!("thrust_n_{j}")))
            .collect();
        let n = t.len().min(
            euler
                .iter()
                .chain(&thrust)
                .map(|c| c.len())
                .min()
                .unwrap_or(0),
        );
        let mut acc = Vector3::zeros();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            if i > 0 {
                // The direction turns with the hub: take it mid-interval.
                let mid = |k: usize| 0.5 * (euler[k][i - 1] + euler[k][i]).to_radians();
                let rot = esail::hub::attitude(&Vector3::new(mid(0), mid(1), mid(2)));
                let f: Vector3<f64> = dirs
                    .iter()
                    .zip(&thrust)
                    .map(|(d, th)| rot * d * th[i - 1])
                    .sum();
                acc += f * (t[i] - t[i - 1]);
            }
            out.push(acc);
        }
        out
    }
}
