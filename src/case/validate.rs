//! Physical and numerical sanity of a case, checked once before a run starts.
//!
//! Each rule fails with [`CaseError::Invalid`] naming the dotted field and what is allowed;
//! the first failure, in file order, is returned.

use super::{Case, CaseError};
use crate::integrate::linear::SolverKind;

/// Anchors closer than this (m) to each other or to the spin axis are refused.
const ANCHOR_TOL_M: f64 = 1e-9;

/// Most elements a tether may start with.
const MAX_INITIAL_ELEMENTS: usize = 10_000;

/// Checks every rule on `case`; the first failure is returned.
pub fn validate(case: &Case) -> Result<(), CaseError> {
    check_name(&case.name)?;

    let hub = &case.hub;
    positive("hub.mass_kg", hub.mass_kg)?;
    positive("hub.radius_m", hub.radius_m)?;
    positive("hub.height_m", hub.height_m)?;

    positive("orbit.radius_au", case.orbit.radius_au)?;
    positive("orbit.mu_sun_m3ps2", case.orbit.mu_sun_m3ps2)?;

    let spin = &case.spin;
    for (i, w) in spin.rate_degps.iter().enumerate() {
        finite(&format!("spin.rate_degps[{i}]"), *w)?;
    }
    non_negative("spin.kp", spin.kp)?;
    non_negative("spin.kd", spin.kd)?;

    check_tether(case)?;

    let dep = &case.deployment;
    finite("deployment.speed_mps", dep.speed_mps)?;
    if dep.speed_mps < 0.0 {
        return invalid(
            "deployment.speed_mps",
            "retrieval (negative speed) is not supported".into(),
        );
    }
    positive("deployment.element_length_m", dep.element_length_m)?;
    finite("deployment.max_element_ratio", dep.max_element_ratio)?;
    if dep.max_element_ratio <= 1.0 {
        return invalid(
            "deployment.max_element_ratio",
            format!(
                "must be > 1 (L_max = ratio * L_s must exceed L_s), found {}",
                dep.max_element_ratio
            ),
        );
    }

    finite("thrust.force_n", case.thrust.force_n)?;

    let int = &case.integrator;
    positive("integrator.dt_s", int.dt_s)?;
    positive("integrator.t_end_s", int.t_end_s)?;
    if int.dt_s > int.t_end_s {
        return invalid(
            "integrator.dt_s",
            format!(
                "must be <= integrator.t_end_s = {}, found {}",
                int.t_end_s, int.dt_s
            ),
        );
    }
    positive("integrator.tolerance", int.tolerance)?;
    if int.max_iterations < 1 {
        return invalid(
            "integrator.max_iterations",
            "must be at least 1, found 0".into(),
        );
    }
    if let Some(solver) = int.linear_solver.as_deref()
        && SolverKind::parse(solver).is_none()
    {
        return invalid(
            "integrator.linear_solver",
            format!("must be \"structured\" or \"sparse\", found {solver:?}"),
        );
    }

    let out = &case.output;
    at_least_dt("output.interval_s", out.interval_s, int.dt_s)?;
    if let Some(every) = out.checkpoint_interval_s {
        at_least_dt("output.checkpoint_interval_s", every, int.dt_s)?;
    }
    if let Some(every) = out.geometry_interval_s {
        at_least_dt("output.geometry_interval_s", every, int.dt_s)?;
    }
    if let Some(frame) = out.vtk_frame.as_deref()
        && frame != "hub"
        && frame != "encke"
    {
        return Err(CaseError::Invalid {
            field: "output.vtk_frame".into(),
            message: format!("must be \"hub\" or \"encke\", found {frame:?}"),
        });
    }
    if let Some(every) = out.vtk_interval_s {
        at_least_dt("output.vtk_interval_s", every, int.dt_s)?;
    }

    for (i, jam) in case.jams.iter().enumerate() {
        if jam.tether < 1 || jam.tether > case.tether.count {
            return invalid(
                &format!("jam[{i}].tether"),
                format!(
                    "must be a tether number from 1 to tether.count = {}, found {}",
                    case.tether.count, jam.tether
                ),
            );
        }
        let field = format!("jam[{i}].time_s");
        finite(&field, jam.time_s)?;
        if jam.time_s <= 0.0 || jam.time_s >= int.t_end_s {
            return invalid(
                &field,
                format!(
                    "must lie strictly between 0 and integrator.t_end_s = {} s, found {}",
                    int.t_end_s, jam.time_s
                ),
            );
        }
    }
    Ok(())
}

fn check_name(name: &str) -> Result<(), CaseError> {
    if name.is_empty() {
        return invalid(
            "name",
            "must not be empty (it names the output directory)".into(),
        );
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-')))
    {
        return invalid(
            "name",
            format!(
                "{name:?} contains {c:?}; only letters A-Z a-z, digits, '_', '.' and '-' are \
                 allowed (it names the output directory)"
            ),
        );
    }
    if name.chars().all(|c| c == '.') {
        return invalid("name", format!("{name:?} is not a usable directory name"));
    }
    Ok(())
}

fn check_tether(case: &Case) -> Result<(), CaseError> {
    let t = &case.tether;
    if t.count < 1 {
        return invalid("tether.count", "must be at least 1, found 0".into());
    }
    if t.anchors_m.len() != t.count {
        return invalid(
            "tether.anchors_m",
            format!(
                "has {} anchor(s) but tether.count = {}; give one [x, y, z] per tether",
                t.anchors_m.len(),
                t.count
            ),
        );
    }
    for (i, a) in t.anchors_m.iter().enumerate() {
        let field = format!("tether.anchors_m[{i}]");
        for (j, x) in a.iter().enumerate() {
            finite(&format!("{field}[{j}]"), *x)?;
        }
        if a[0].hypot(a[1]) <= ANCHOR_TOL_M {
            return invalid(
                &field,
                format!(
                    "anchor {a:?} lies on the spin axis (body z); it needs a distance > \
                     {ANCHOR_TOL_M} m from it"
                ),
            );
        }
        if let Some(k) = t.anchors_m[..i]
            .iter()
            .position(|b| distance(a, b) <= ANCHOR_TOL_M)
        {
            return invalid(
                &field,
                format!(
                    "anchor {a:?} coincides with tether.anchors_m[{k}]; anchors must be distinct"
                ),
            );
        }
    }
    positive("tether.density_kgpm3", t.density_kgpm3)?;
    positive("tether.diameter_m", t.diameter_m)?;
    positive("tether.youngs_modulus_pa", t.youngs_modulus_pa)?;
    positive("tether.initial_length_m", t.initial_length_m)?;
    positive("tether.remote_unit_mass_kg", t.remote_unit_mass_kg)?;
    for (key, angles) in [
        ("tether.initial_alpha_deg", &t.initial_alpha_deg),
        ("tether.initial_beta_deg", &t.initial_beta_deg),
    ] {
        let Some(angles) = angles else { continue };
        if angles.len() != t.count {
            return invalid(
                key,
                format!(
                    "has {} angle(s) but tether.count = {}; give one per tether",
                    angles.len(),
                    t.count
                ),
            );
        }
        for (i, angle) in angles.iter().enumerate() {
            let field = format!("{key}[{i}]");
            finite(&field, *angle)?;
            if angle.abs() >= 90.0 {
                return invalid(
                    &field,
                    format!("must lie strictly between -90 and 90 deg, found {angle}"),
                );
            }
        }
    }
    finite("tether.axial_damping", t.axial_damping)?;
    if !(1..=MAX_INITIAL_ELEMENTS).contains(&t.initial_elements) {
        return invalid(
            "tether.initial_elements",
            format!(
                "must be from 1 to {MAX_INITIAL_ELEMENTS}, found {}",
                t.initial_elements
            ),
        );
    }
    Ok(())
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn invalid(field: &str, message: String) -> Result<(), CaseError> {
    Err(CaseError::Invalid {
        field: field.to_string(),
        message,
    })
}

fn finite(field: &str, x: f64) -> Result<(), CaseError> {
    if x.is_finite() {
        Ok(())
    } else {
        invalid(field, format!("must be a finite number, found {x}"))
    }
}

fn positive(field: &str, x: f64) -> Result<(), CaseError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must be > 0, found {x}"))
    }
}

fn non_negative(field: &str, x: f64) -> Result<(), CaseError> {
    finite(field, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must be >= 0, found {x}"))
    }
}

fn at_least_dt(field: &str, x: f64, dt_s: f64) -> Result<(), CaseError> {
    finite(field, x)?;
    if x >= dt_s {
        Ok(())
    } else {
        invalid(
            field,
            format!("must be >= integrator.dt_s = {dt_s} s, found {x}"),
        )
    }
}
