//! Physical and numerical sanity of a case, checked once before a run starts.
//!
//! Each rule fails with [`CaseError::Invalid`] naming the dotted field and what is allowed;
//! the first failure, in file order, is returned.

use super::{Case, CaseError};
use crate::integrate::lu::SolverKind;
use crate::integrate::structured::FactorPrecision;
use crate::tether::element::Section;
use crate::tether::equilibrium::relative_equilibrium;

/// Anchors closer than this (m) to each other or to the spin axis are refused.
const ANCHOR_TOL_M: f64 = 1e-9;

/// Largest hub rotation per fixed step (deg) before a warning: 0.48 deg/s at 0.5 ms turns
/// 2.4e-4 deg; at 5 deg the step spans a fraction of a turn that no longer resolves it.
const MAX_TURN_DEG: f64 = 5.0;

/// Longest case name: it becomes a directory name, and file systems allow 255 bytes.
const MAX_NAME: usize = 100;

/// Checks every rule on `case`; the first failure is returned. Per-key ranges come from the
/// key table (`keys.rs`, also what `esail keys` prints); the rules here relate keys.
pub fn validate(case: &Case) -> Result<(), CaseError> {
    check_name(&case.name)?;
    let dep = &case.deployment;
    check_voltage_polarity(case)?;
    check_overrides(case)?;
    super::keys::check_ranges(&super::tree(case)?)?;

    check_tether(case)?;
    check_esail(case)?;
    check_prestretch(case)?;
    if let Some(target) = dep.target_length_m {
        if target <= case.tether.initial_length_m {
            return invalid(
                "deployment.target_length_m",
                format!(
                    "must exceed tether.initial_length_m = {} m, found {target}",
                    case.tether.initial_length_m
                ),
            );
        }
        for (i, o) in case.tether.overrides.iter().enumerate() {
            if let Some(l) = o.initial_length_m.filter(|&l| target <= l) {
                return invalid(
                    "deployment.target_length_m",
                    format!(
                        "must exceed every tether's initial length: tether {} starts at \
                         tether.override[{i}].initial_length_m = {l} m, found {target}",
                        o.tether
                    ),
                );
            }
        }
    }
    check_reel(case)?;
    if let Some(max) = dep.max_elements
        && max < case.tether.initial_elements
    {
        return invalid(
            "deployment.max_elements",
            format!(
                "must be >= tether.initial_elements = {}, found {max}",
                case.tether.initial_elements
            ),
        );
    }

    let int = &case.integrator;
    if int.dt_s > int.t_end_s {
        return invalid(
            "integrator.dt_s",
            format!(
                "must be <= integrator.t_end_s = {}, found {}",
                int.t_end_s, int.dt_s
            ),
        );
    }
    if let Some(solver) = int.linear_solver.as_deref()
        && SolverKind::parse(solver).is_none()
    {
        return invalid(
            "integrator.linear_solver",
            format!("must be \"auto\", \"structured\" or \"sparse\", found {solver:?}"),
        );
    }

    if let Some(p) = int.factor_precision.as_deref()
        && FactorPrecision::parse(p).is_none()
    {
        return invalid(
            "integrator.factor_precision",
            format!("must be \"auto\", \"double\" or \"single\", found {p:?}"),
        );
    }

    if let Some(rule) = int.refresh.as_deref()
        && !super::schema::REFRESH_RULES.contains(&rule)
    {
        return invalid(
            "integrator.refresh",
            format!("must be \"cost\" or \"contraction\", found {rule:?}"),
        );
    }
    if int.dt_min_s > int.dt_max_s {
        return invalid(
            "integrator.dt_min_s",
            format!(
                "must be <= integrator.dt_max_s = {} s, found {}",
                int.dt_max_s, int.dt_min_s
            ),
        );
    }

    let out = &case.output;
    for (field, every) in [
        ("output.interval_s", Some(out.interval_s)),
        ("output.checkpoint_interval_s", out.checkpoint_interval_s),
        ("output.geometry_interval_s", out.geometry_interval_s),
        ("output.vtk_interval_s", out.vtk_interval_s),
    ] {
        if let Some(every) = every {
            multiple_of_dt(field, every, int.dt_s)?;
        }
    }

    check_size(case)?;

    for (i, jam) in case.jams.iter().enumerate() {
        if let Some(k) = case.jams[..i].iter().position(|j| j.tether == jam.tether) {
            return invalid(
                &format!("jam[{i}].tether"),
                format!(
                    "tether {} already jams in jam[{k}] (at {} s); a drum stops once, so give \
                     each tether at most one [[jam]]",
                    jam.tether, case.jams[k].time_s
                ),
            );
        }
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
        if jam.time_s >= int.t_end_s {
            return invalid(
                &field,
                format!(
                    "must lie strictly between 0 and integrator.t_end_s = {} s, found {}",
                    int.t_end_s, jam.time_s
                ),
            );
        }
        if let Some(r) = jam.release_s.filter(|&r| r <= jam.time_s) {
            return invalid(
                &format!("jam[{i}].release_s"),
                format!(
                    "the jam clears after it starts: must be after jam[{i}].time_s = {} s, \
                     found {r}",
                    jam.time_s
                ),
            );
        }
    }
    for (i, cut) in case.cuts.iter().enumerate() {
        if cut.tether < 1 || cut.tether > case.tether.count {
            return invalid(
                &format!("cut[{i}].tether"),
                format!(
                    "must be a tether number from 1 to tether.count = {}, found {}",
                    case.tether.count, cut.tether
                ),
            );
        }
        if let Some(k) = case.cuts[..i].iter().position(|c| c.tether == cut.tether) {
            return invalid(
                &format!("cut[{i}].tether"),
                format!(
                    "tether {} already breaks in cut[{k}] (at {} s); give each tether at most \
                     one [[cut]]",
                    cut.tether, case.cuts[k].time_s
                ),
            );
        }
        if cut.time_s >= int.t_end_s {
            return invalid(
                &format!("cut[{i}].time_s"),
                format!(
                    "must lie strictly between 0 and integrator.t_end_s = {} s, found {}",
                    int.t_end_s, cut.time_s
                ),
            );
        }
        match (cut.fraction, cut.p_m) {
            (Some(_), Some(_)) => {
                return invalid(
                    &format!("cut[{i}].p_m"),
                    "give fraction or p_m, not both".into(),
                );
            }
            (None, None) => {
                return invalid(
                    &format!("cut[{i}].fraction"),
                    "missing; give where the tether breaks: fraction (of the deployed length \
                     from the drum, in (0, 1)) or p_m (a material coordinate)"
                        .into(),
                );
            }
            (None, Some(p)) => {
                let j = cut.tether - 1;
                let tip = case.tether_values(j).initial_length_m;
                let drum = p_drum_at(case, j, cut.time_s);
                if !(p > drum && p < tip) {
                    return invalid(
                        &format!("cut[{i}].p_m"),
                        format!(
                            "must lie in tether {}'s deployed material at time_s = {} s, \
                             strictly between the drum's {} m and the remote unit's {tip} m, \
                             found {p}",
                            cut.tether,
                            cut.time_s,
                            super::keys::number(drum)
                        ),
                    );
                }
            }
            (Some(_), None) => {}
        }
    }
    Ok(())
}

/// The material coordinate of tether `j`'s drum node at `t`: its drum's profile as the run
/// plays it (set-up, then the `[[jam]]`s of that tether: a stop, a restart at the release).
fn p_drum_at(case: &Case, j: usize, t: f64) -> f64 {
    let reel = case.reel(j);
    let mut drum = reel.drum();
    if let Some(jam) = case.jams.iter().find(|k| k.tether == j + 1 && k.time_s < t) {
        drum.stop(jam.time_s);
        if let Some(r) = jam.release_s.filter(|&r| r < t) {
            drum = reel.restarted(r, drum.paid(r));
        }
    }
    -drum.paid(t)
}

/// `[[tether.override]]`: each names a tether that exists, once, and gives each key a value
/// its shared key would take (the same range, from the key table).
fn check_overrides(case: &Case) -> Result<(), CaseError> {
    let overrides = &case.tether.overrides;
    for (i, o) in overrides.iter().enumerate() {
        let field = |key: &str| format!("tether.override[{i}].{key}");
        if o.tether < 1 || o.tether > case.tether.count {
            return invalid(
                &field("tether"),
                format!(
                    "must be a tether number from 1 to tether.count = {}, found {}",
                    case.tether.count, o.tether
                ),
            );
        }
        if let Some(k) = overrides[..i].iter().position(|p| p.tether == o.tether) {
            return invalid(
                &field("tether"),
                format!(
                    "tether {} already has tether.override[{k}]; give each tether at most one \
                     [[tether.override]], with all its keys",
                    o.tether
                ),
            );
        }
        for (key, value) in o.values() {
            if let Some(x) = value
                && let Err(why) = super::keys::override_range(key).check(x)
            {
                return invalid(&field(key), format!("tether {}: {why}", o.tether));
            }
        }
    }
    Ok(())
}

/// The speed tables (times increasing from >= 0), the bounds of a reel-in, and the gap
/// between the split and merge lengths.
fn check_reel(case: &Case) -> Result<(), CaseError> {
    let dep = &case.deployment;
    let count = case.tether.count;
    let rows = |field: &str, rows: &[[f64; 2]]| {
        if rows.is_empty() {
            return invalid(field, "needs at least one [t_s, speed_mps] row".into());
        }
        if rows[0][0] < 0.0 {
            return invalid(
                field,
                format!("times must be >= 0, found {} in row 1", rows[0][0]),
            );
        }
        for (i, w) in rows.windows(2).enumerate() {
            if w[1][0] <= w[0][0] {
                return invalid(
                    field,
                    format!(
                        "times must increase, found {} after {} in row {}",
                        w[1][0],
                        w[0][0],
                        i + 2
                    ),
                );
            }
        }
        Ok(())
    };
    if let Some(s) = &dep.schedule {
        rows("deployment.schedule", s)?;
    }
    for (i, s) in dep.tether_schedule.iter().enumerate() {
        let field = format!("deployment.tether_schedule[{i}]");
        if s.tether > count {
            return invalid(
                &format!("{field}.tether"),
                format!("must be 1 to tether.count = {count}, found {}", s.tether),
            );
        }
        rows(&format!("{field}.schedule"), &s.schedule)?;
    }
    let reeling_in: Vec<usize> = (0..count).filter(|&j| case.reels_in(j)).collect();
    if let Some(&first) = reeling_in.first() {
        let Some(min) = dep.min_length_m else {
            return invalid(
                "deployment.min_length_m",
                format!(
                    "tether {} reels in: give the deployed length at which it stops",
                    first + 1
                ),
            );
        };
        for &j in &reeling_in {
            let initial = case.tether_values(j).initial_length_m;
            if min >= initial {
                return invalid(
                    "deployment.min_length_m",
                    format!(
                        "must be below tether {}'s initial length, {initial} m, while it reels \
                         in, found {min}",
                        j + 1
                    ),
                );
            }
        }
    }
    let ratio = dep
        .min_element_ratio
        .unwrap_or(super::Deployment::MIN_ELEMENT_RATIO);
    if dep.split && !reeling_in.is_empty() && ratio >= dep.max_element_ratio - 1.0 {
        return invalid(
            "deployment.min_element_ratio",
            format!(
                "must be below deployment.max_element_ratio - 1 = {}, found {ratio}: a split \
                 would leave a drum element short enough to merge",
                dep.max_element_ratio - 1.0
            ),
        );
    }
    Ok(())
}

/// A negative voltage is not this law: say what it would be.
fn check_voltage_polarity(case: &Case) -> Result<(), CaseError> {
    let Some(e) = case.esail.as_ref() else {
        return Ok(());
    };
    let v = e.voltages(case.tether.count);
    let one = matches!(e.voltage_v, Some(super::schema::Voltage::All(_)));
    if let Some((j, v)) = v.iter().enumerate().find(|(_, v)| **v < 0.0) {
        let field = if one {
            "esail.voltage_v".to_string()
        } else {
            format!("esail.voltage_v[{j}]")
        };
        return invalid(
            &field,
            format!(
                "must be >= 0, found {v}: a negatively charged tether is the plasma brake, \
                 whose force is another law (the electrons, not the protons, are deflected)"
            ),
        );
    }
    Ok(())
}

/// The `[esail]` table's rules that relate keys: one voltage per tether, a sigma law's
/// reference voltage above the deflection voltage.
fn check_esail(case: &Case) -> Result<(), CaseError> {
    let Some(e) = case.esail.as_ref().filter(|e| e.enabled) else {
        return Ok(());
    };
    if let Some(super::schema::Voltage::PerTether(v)) = &e.voltage_v
        && v.len() != case.tether.count
    {
        return invalid(
            "esail.voltage_v",
            format!(
                "expected one voltage or one per tether (tether.count = {}), found {}",
                case.tether.count,
                v.len()
            ),
        );
    }
    let wind = e.solar_wind(case.tether.count)?.expect("enabled");
    if let crate::force::esail::Law::Sigma { v_ref, .. } = wind.law
        && v_ref <= wind.deflection_voltage()
    {
        return invalid(
            "esail.v_ref_v",
            format!(
                "must exceed the deflection voltage V_w = m_p u^2 / 2e = {:.1} V of \
                 esail.wind_speed_mps, found {v_ref}",
                wind.deflection_voltage()
            ),
        );
    }
    Ok(())
}

/// Keys a case gives that its choices leave unused (feedback gains with a law that has no
/// feedback, a force the law ignores): one line each, for stderr. Not an error.
pub fn warnings(case: &Case) -> Vec<String> {
    let thrust = &case.thrust;
    let law = thrust.law.as_deref().unwrap_or("constant");
    let mut out = Vec::new();
    let dep = &case.deployment;
    if dep.ramp_s.is_some() && (0..case.tether.count).all(|j| dep.schedule_of(j).is_some()) {
        out.push(
            "deployment.ramp_s is not used: every tether runs a schedule, whose rows make \
             its ramps"
                .into(),
        );
    }
    for (i, o) in case.tether.overrides.iter().enumerate() {
        if o.speed_mps.is_some() && dep.schedule_of(o.tether.wrapping_sub(1)).is_some() {
            out.push(format!(
                "tether.override[{i}].speed_mps is not used: tether {} runs a schedule",
                o.tether
            ));
        }
    }
    if law != "libration" {
        for (key, given) in [
            ("thrust.k_alpha_n_per_rad", thrust.k_alpha_n_per_rad),
            ("thrust.k_rate_ns_per_rad", thrust.k_rate_ns_per_rad),
        ] {
            if given.is_some() {
                out.push(format!(
                    "{key} is not used by thrust.law = \"{law}\" (only \"libration\" has feedback)"
                ));
            }
        }
    }
    if law == "constant" && thrust.sample_s.is_some() {
        out.push(
            "thrust.sample_s is not used by thrust.law = \"constant\" (it reads nothing to sample)"
                .to_string(),
        );
    }
    let wind = case
        .esail
        .as_ref()
        .and_then(|e| e.solar_wind(case.tether.count).ok().flatten());
    if let Some(wind) = &wind
        && !matches!(wind.law, crate::force::esail::Law::Trapped { .. })
    {
        for (j, v) in wind.voltage.iter().enumerate() {
            if *v <= wind.deflection_voltage() {
                out.push(format!(
                    "esail.voltage_v: tether {} at {v} V is at or below the deflection voltage \
                     V_w = {:.1} V: the wind does not push it",
                    j + 1,
                    wind.deflection_voltage()
                ));
            }
        }
    }
    match wind.as_ref().and_then(|w| w.modulation.as_ref()) {
        Some(crate::force::esail::Modulation::Harmonic { g0, amplitude, .. })
            if g0 + amplitude.abs() > 1.0 || g0 - amplitude.abs() < 0.0 =>
        {
            out.push(format!(
                "esail.modulation: g0 +- amplitude = {} .. {} leaves [0, 1]: every tether's \
                 voltage is clamped over part of each turn",
                g0 - amplitude.abs(),
                g0 + amplitude.abs()
            ))
        }
        Some(crate::force::esail::Modulation::Table(series)) => {
            for (j, g) in series.columns.iter().enumerate() {
                if let Some(i) = g.iter().position(|g| !(0.0..=1.0).contains(g)) {
                    out.push(format!(
                        "esail.modulation.file: tether {} leaves [0, 1] at t = {} s (g = {}): \
                         clamped",
                        j + 1,
                        series.t[i],
                        g[i]
                    ));
                }
            }
        }
        _ => {}
    }
    if law != "constant" && thrust.force_n != 0.0 {
        out.push(format!(
            "thrust.force_n = {} is not used by thrust.law = \"{law}\" (only \"constant\" uses it)",
            thrust.force_n
        ));
    }
    // Each refresh rule's parameter only with its rule.
    let int = &case.integrator;
    let (rule, unused) = if int.refresh_by_cost() {
        (
            "cost",
            int.refresh_contraction
                .map(|_| "integrator.refresh_contraction"),
        )
    } else {
        (
            "contraction",
            int.refresh_cost.map(|_| "integrator.refresh_cost"),
        )
    };
    if let Some(key) = unused {
        out.push(format!(
            "{key} is not used by integrator.refresh = \"{rule}\" (set integrator.refresh to \
             the rule it belongs to)"
        ));
    }
    if !int.adaptive() {
        let defaults = [
            ("integrator.rtol", int.rtol, super::schema::default_rtol()),
            ("integrator.atol", int.atol, super::schema::default_atol()),
            (
                "integrator.dt_min_s",
                int.dt_min_s,
                super::schema::default_dt_min(),
            ),
            (
                "integrator.dt_max_s",
                int.dt_max_s,
                super::schema::default_dt_max(),
            ),
        ];
        // Written out by `esail case` at their defaults: only a changed one was meant.
        for (key, value, default) in defaults {
            if value != default {
                out.push(format!(
                    "{key} = {} is not used by integrator.step = \"{}\" (only \"adaptive\" \
                     steps use it)",
                    super::keys::number(value),
                    int.step
                ));
            }
        }
        if let Some(norm) = &int.error_norm {
            out.push(format!(
                "integrator.error_norm = {norm:?} is not used by integrator.step = \"{}\" \
                 (only \"adaptive\" steps estimate an error)",
                int.step
            ));
        }
        let turn = case.spin.rate_degps[2].abs() * int.dt_s;
        if turn > MAX_TURN_DEG {
            out.push(format!(
                "the hub turns {} deg per step (spin.rate_degps[2] x integrator.dt_s): the fixed \
                 step does not resolve the spin, and its results are not to be trusted; take a \
                 smaller integrator.dt_s",
                super::keys::number(turn)
            ));
        }
    }
    let hub = case.hub.radius_m;
    for (i, a) in case.tether.anchors_m.iter().enumerate() {
        let r = a[0].hypot(a[1]);
        if r < hub * (1.0 - 1e-9) {
            out.push(format!(
                "tether.anchors_m[{i}] = {a:?} lies {} m from the spin axis, inside the hub \
                 (hub.radius_m = {hub} m): the tether starts inside the cylinder (nothing \
                 keeps it out; the paper's anchors are on the rim)",
                super::keys::number(r)
            ));
        }
    }
    if let Some(w_dt) = contraction_on_unresolved_slack(case) {
        out.push(format!(
            "integrator.refresh = \"contraction\" refactorises at the \
             slack/taut switches of these unstretched, undamped elements, whose axial vibration \
             the step does not resolve (omega dt = {w_dt:.1}); integrator.refresh = \"cost\" \
             rides through them (4 x 100 such elements, 3 s: over 200 s by contraction, 4.4 s \
             by cost, BENCHMARKS.md)"
        ));
    }
    out
}

/// `omega dt` of the initial elements' axial vibration (as the slack watch reckons it) when
/// a fixed-step case refreshes by contraction and [`unresolved_slack`] holds.
fn contraction_on_unresolved_slack(case: &Case) -> Option<f64> {
    if case.integrator.refresh_by_cost() {
        return None;
    }
    unresolved_slack(case)
}

/// `omega dt` of the initial elements' axial vibration (as the slack watch reckons it) when
/// a fixed-step case starts unstretched and undamped as the watch counts damping (below
/// [`crate::system::DAMPED_ENOUGH`] of critical), and the step does not resolve that
/// vibration: its elements switch between slack and taut within a step, and the Newton
/// matrix is refactorised at the switches.
pub fn unresolved_slack(case: &Case) -> Option<f64> {
    let (int, t) = (&case.integrator, &case.tether);
    if int.adaptive() || t.prestretch {
        return None;
    }
    // The stiffest undamped tether's.
    (0..t.count)
        .filter_map(|j| {
            let v = case.tether_values(j);
            let s = section(t, &v);
            let ell = v.initial_length_m / t.initial_elements.max(1) as f64;
            (s.damping_ratio(ell) < crate::system::DAMPED_ENOUGH)
                .then(|| s.axial_frequency(ell) * int.dt_s)
        })
        .filter(|w_dt| w_dt.is_finite() && *w_dt > 1.0)
        .max_by(f64::total_cmp)
}

/// The run's steps and output against `integrator.max_steps` and `output.max_bytes`, before
/// anything is written.
fn check_size(case: &Case) -> Result<(), CaseError> {
    use super::estimate::{self, DEFAULT_MAX_BYTES, DEFAULT_MAX_STEPS};
    use super::keys::number;
    let e = estimate::estimate(case);
    let (int, out) = (&case.integrator, &case.output);
    let max_bytes = out.max_bytes.unwrap_or(DEFAULT_MAX_BYTES);
    if e.bytes > max_bytes {
        let mut every = format!("output.interval_s = {} s", number(out.interval_s));
        for (key, interval) in [
            ("output.geometry_interval_s", out.geometry_interval_s),
            ("output.vtk_interval_s", out.vtk_interval_s),
        ] {
            if let Some(s) = interval {
                every.push_str(&format!(", {key} = {} s", number(s)));
            }
        }
        return invalid(
            "output.max_bytes",
            format!(
                "this run would write about {} of output ({e}; {every} to \
                 integrator.t_end_s = {} s), more than output.max_bytes = {}; write less \
                 often, or raise output.max_bytes",
                estimate::bytes(e.bytes),
                number(int.t_end_s),
                estimate::bytes(max_bytes)
            ),
        );
    }
    let max_steps = int.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
    if !e.adaptive && e.steps > max_steps {
        return invalid(
            "integrator.max_steps",
            format!(
                "this run would take {} steps (integrator.t_end_s = {} s / integrator.dt_s = {} \
                 s), more than integrator.max_steps = {}; take a larger integrator.dt_s, or \
                 raise integrator.max_steps",
                estimate::count(e.steps),
                number(int.t_end_s),
                number(int.dt_s),
                estimate::count(max_steps)
            ),
        );
    }
    Ok(())
}

fn check_name(name: &str) -> Result<(), CaseError> {
    if name.is_empty() {
        return invalid(
            "name",
            "must not be empty (it can name the output directory, out/<name>)".into(),
        );
    }
    if name.len() > MAX_NAME {
        return invalid(
            "name",
            format!(
                "is {} characters long; at most {MAX_NAME} are allowed (it can name the output \
                 directory, out/<name>)",
                name.len()
            ),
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
                 allowed (it can name the output directory, out/<name>)"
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
    }
    Ok(())
}

/// A pre-stretched start needs the relative equilibrium of the spinning sail to exist: each
/// element stretched, the tip beyond the anchor. Where the spin's centrifugal stiffness beats
/// the tether's axial stiffness (a tether far too soft, too long or spun far too fast) the
/// linear springs' "equilibrium" has the tip on the far side of the hub, which the first step
/// reports as a wrap at t = 0. That is bad input, not a result.
fn check_prestretch(case: &Case) -> Result<(), CaseError> {
    let t = &case.tether;
    if !t.prestretch {
        return Ok(());
    }
    let n = t.initial_elements.max(1);
    let w = case.spin.rate_degps[2].to_radians();
    // The equilibrium depends on the anchor's radius and the tether's own values alone.
    let mut checked: Vec<(f64, super::TetherValues)> = Vec::new();
    for (j, a) in t.anchors_m.iter().enumerate() {
        let r_a = a[0].hypot(a[1]);
        let v = case.tether_values(j);
        if checked.contains(&(r_a, v)) {
            continue;
        }
        checked.push((r_a, v));
        let section = section(t, &v);
        let ell = vec![v.initial_length_m / n as f64; n];
        let s = relative_equilibrium(&ell, &section, v.remote_unit_mass_kg, r_a, w);
        if s.iter().all(|x| x.is_finite()) && s.windows(2).all(|p| p[1] > p[0]) {
            continue;
        }
        let l = v.initial_length_m;
        let spin = w * w * (v.remote_unit_mass_kg + section.mu * l / 3.0);
        let short = |x: f64| format!("{x:.3e}").replace("e0", "");
        let own = if t.overrides.iter().any(|o| o.tether == j + 1) {
            ", with its [[tether.override]]"
        } else {
            ""
        };
        return invalid(
            "tether.prestretch",
            format!(
                "the spinning sail has no relative equilibrium to start from: tether {}'s \
                 pre-stretched tip would lie on the far side of its anchor, past the wrap at \
                 t = 0. The spin's centrifugal stiffness w^2 (m + mu L / 3) = {} N/m \
                 (spin.rate_degps[2], tether.initial_length_m, tether.remote_unit_mass_kg, \
                 tether.density_kgpm3{own}) against the axial stiffness E A / L = {} N/m \
                 (tether.youngs_modulus_pa, tether.diameter_m): spin slower, or take a stiffer \
                 or shorter tether",
                j + 1,
                short(spin),
                short(section.ea / l)
            ),
        );
    }
    Ok(())
}

/// A tether's cross-section as the elements see it (a solid round wire), from its own values.
fn section(t: &super::Tether, v: &super::TetherValues) -> Section {
    Section::round_wire(
        v.diameter_m,
        v.density_kgpm3,
        v.youngs_modulus_pa,
        t.axial_damping,
    )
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

/// A periodic output must fall on steps: with a fixed step, an interval that is not a whole
/// number of steps would give unevenly spaced rows (0.0007 s at dt 0.0005 s: rows at 0, 0.001,
/// 0.0015, 0.0025).
fn multiple_of_dt(field: &str, x: f64, dt_s: f64) -> Result<(), CaseError> {
    let steps = x / dt_s;
    if steps >= 1.0 - 1e-9 && (steps - steps.round()).abs() <= 1e-6 * steps.max(1.0) {
        Ok(())
    } else {
        invalid(
            field,
            format!(
                "must be a whole multiple of integrator.dt_s = {dt_s} s (outputs fall on \
                 steps), found {x} = {steps:.4} steps; e.g. {} or {}",
                steps.floor().max(1.0) * dt_s,
                (steps.floor().max(1.0) + 1.0) * dt_s
            ),
        )
    }
}
