//! The benchmark's report: the Markdown tables of its points, the targets' verdicts, and the
//! fits (the cost's growth with the element count) they rest on.

use super::{
    BUDGET_SCALING_S, BenchPoint, DEPLOY_PAIR, FLAT_MIN_ELEMENTS, TARGET_100X32_STEPS_PER_S,
    TARGET_CASE_E_WALL_S, TARGET_EXPONENT, TARGET_FLAT, TARGET_PEER_RATIO_PRESTRETCHED,
    TARGET_PEER_RATIO_UNSTRETCHED, TARGET_SAIL_OVER_DEPLOY,
};
use std::fmt::Write as _;

/// Least-squares slope of `log y` against `log x` over pairs with both positive and finite.
pub(super) fn loglog_slope(pairs: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let pts: Vec<(f64, f64)> = pairs
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 1e-12 {
        return None;
    }
    Some(sxy / sxx)
}

pub(super) fn total_elements(p: &BenchPoint) -> usize {
    p.tethers * p.elements_per_tether
}

/// A sail's nodes: each tether's elements and its drum node.
pub(super) fn total_nodes(p: &BenchPoint) -> usize {
    p.tethers * (p.elements_per_tether + 1)
}

/// Wall microseconds per step.
pub(super) fn us_per_step(p: &BenchPoint) -> f64 {
    p.wall_s / p.steps.max(1) as f64 * 1e6
}

/// The one-thread points of `scaling` and `large` of at least `min_elements` elements.
pub(super) fn flat_points(
    points: &[BenchPoint],
    min_elements: usize,
) -> impl Iterator<Item = &BenchPoint> {
    points.iter().filter(move |p| {
        let one_thread =
            p.group == "scaling" || (p.group == "large" && p.label.ends_with("threads=1"));
        one_thread && p.steps > 0 && total_elements(p) >= min_elements
    })
}

/// The least and largest `cost` over `points` and their half-spread `(max - min) / (max +
/// min)`: every cost lies within that fraction of the middle of the range. `None` of no
/// finite cost.
pub(super) fn spread<'a>(
    points: impl Iterator<Item = &'a BenchPoint>,
    cost: impl Fn(&BenchPoint) -> f64,
) -> Option<(f64, f64, f64)> {
    let (lo, hi) = points
        .map(cost)
        .filter(|c| c.is_finite() && *c > 0.0)
        .fold(None, |acc: Option<(f64, f64)>, c| {
            Some(acc.map_or((c, c), |(lo, hi)| (lo.min(c), hi.max(c))))
        })?;
    Some((lo, hi, (hi - lo) / (hi + lo)))
}

pub(super) fn scaling_points(
    points: &[BenchPoint],
    min_elements: usize,
) -> impl Iterator<Item = &BenchPoint> {
    points
        .iter()
        .filter(move |p| p.group == "scaling" && p.steps > 0 && total_elements(p) >= min_elements)
}

pub(super) fn fit_from(points: &[BenchPoint], min_elements: usize) -> Option<f64> {
    loglog_slope(
        scaling_points(points, min_elements)
            .map(|p| (total_elements(p) as f64, p.wall_s / p.steps as f64)),
    )
}

/// Exponent `k` of seconds per step ~ (tethers x elements per tether)^k over the `scaling`
/// points (least squares in log-log); `None` with fewer than two distinct sizes.
pub(super) fn fit_exponent(points: &[BenchPoint]) -> Option<f64> {
    fit_from(points, 0)
}

/// The same fit for the per-point memory, over points of at least `min_elements` elements.
pub(super) fn fit_memory_exponent(points: &[BenchPoint], min_elements: usize) -> Option<f64> {
    loglog_slope(
        scaling_points(points, min_elements)
            .filter_map(|p| Some((total_elements(p) as f64, p.mem_kib? as f64))),
    )
}

/// The median (the mean of the middle two of an even count); `None` of nothing.
pub(super) fn median(v: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some(0.5 * (v[n / 2 - 1] + v[n / 2])),
    }
}

pub(super) fn verdict(ok: bool) -> &'static str {
    if ok { "PASS" } else { "FAIL" }
}

pub(super) fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        "-".into()
    }
}

pub(super) fn mem(p: &BenchPoint) -> String {
    p.mem_kib
        .map(|k| format!("{:.1}", k as f64 / 1024.0))
        .unwrap_or_else(|| "-".into())
}

/// The flat-cost target's lines: the spread of the cost per element and step, and for
/// comparison per node (a one-element tether has two nodes to its element, a long one about
/// one: per element it costs up to twice as much for the same work a node).
pub(super) fn flatness(s: &mut String, points: &[BenchPoint]) {
    let n = flat_points(points, FLAT_MIN_ELEMENTS).count();
    let per_element = |p: &BenchPoint| us_per_step(p) / total_elements(p) as f64;
    let per_node = |p: &BenchPoint| us_per_step(p) / total_nodes(p) as f64;
    let Some((lo, hi, half)) = spread(flat_points(points, FLAT_MIN_ELEMENTS), per_element) else {
        let _ = writeln!(
            s,
            "- Flat cost: no point of >= {FLAT_MIN_ELEMENTS} elements measured"
        );
        return;
    };
    let _ = writeln!(
        s,
        "- Cost per element and step over the {n} one-thread points of >= {FLAT_MIN_ELEMENTS} \
         elements (`scaling`, and `large` if run): {lo:.2}-{hi:.2} us, +-{:.0} % of the middle; \
         target +-{:.0} %: **{}**",
        100.0 * half,
        100.0 * TARGET_FLAT,
        verdict(half <= TARGET_FLAT)
    );
    if let Some((lo, hi, half)) = spread(flat_points(points, FLAT_MIN_ELEMENTS), per_node) {
        let _ = writeln!(
            s,
            "- The same per node (tethers x (elements + 1)): {lo:.2}-{hi:.2} us, +-{:.0} %",
            100.0 * half
        );
    }
    let long = flat_points(points, FLAT_MIN_ELEMENTS).filter(|p| p.elements_per_tether >= 4);
    if let Some((lo, hi, half)) = spread(long, per_element) {
        let _ = writeln!(
            s,
            "- Per element over the sails of >= 4 elements a tether only: {lo:.2}-{hi:.2} us, \
             +-{:.0} %",
            100.0 * half
        );
    }
}

/// The sail's wall over deploy-20km's for the same simulated seconds, where both ran to the
/// end of the window; the target (`TARGET_SAIL_OVER_DEPLOY`) is of their whole runs.
fn deploy_ratio<'a>(s: &mut String, points: impl Iterator<Item = &'a BenchPoint>) {
    let points: Vec<&BenchPoint> = points.collect();
    let find = |name: &str| {
        points
            .iter()
            .find(|p| p.label.starts_with(name) && p.note.is_empty())
    };
    let [(four, _), (sail, _)] = DEPLOY_PAIR;
    let _ = match (find(four), find(sail)) {
        (Some(a), Some(b)) if a.simulated_s == b.simulated_s && a.wall_s > 0.0 => writeln!(
            s,
            "\n- {sail} over {four}, wall: {}x, cpu: {}x (the target, of their whole runs: \
             at most {TARGET_SAIL_OVER_DEPLOY}x the wall)",
            num(b.wall_s / a.wall_s, 2),
            num(b.cpu_s / a.cpu_s, 2)
        ),
        _ => writeln!(
            s,
            "\n- {sail} over {four}: not both run to the same time in this run"
        ),
    };
}

/// Tables for BENCHMARKS.md, one per group present, with the targets and PASS/FAIL.
pub fn markdown(points: &[BenchPoint]) -> String {
    let mut s = String::new();
    let group = |g: &'static str| points.iter().filter(move |p| p.group == g);

    if group("exudyn").next().is_some() {
        let _ = writeln!(
            s,
            "### exudyn: the matched model beside the Exudyn peer, one thread, same run\n\n\
             Case A with n elements a tether, 1 kg tips, free hub (spin.control = false), no \
             gravity, dt = 5e-4 s; the peer `spin_tethers.py -n N -T T --linear-solver sparse \
             [--prestretch]`, its printed steps per wall second of the solve (set-up and Python \
             start-up excluded on both sides). esail's solver: `auto` (the default) or \
             `structured`, Newton refreshing by cost (the fixed step's default); \
             `refresh=1e-4`: by contraction, `integrator.refresh_contraction = 1e-4`; \
             `damping=-0.001`: 0.1 % of critical axial damping, about the peer's own numerical \
             dissipation of these axial modes (the peer's tethers never go slack). With `--repeat N`, \
             steps/s are the fastest of N runs, and the ratio of a point the peer ran beside is \
             the median of the N back-to-back pairs' ratios (each pair's listed), which a \
             machine whose speed changes between minutes disturbs less than the fastest of \
             each side. Targets: >= {TARGET_PEER_RATIO_PRESTRETCHED}x pre-stretched, >= \
             {TARGET_PEER_RATIO_UNSTRETCHED}x unstretched.\n\n\
             | point | simulated s | steps | wall s | cpu s | steps/s | Newton it/step | \
             factorisations/step | Exudyn steps/s | ratio | target | note |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for p in group("exudyn") {
            let goal = if p.label.starts_with("pre") {
                TARGET_PEER_RATIO_PRESTRETCHED
            } else {
                TARGET_PEER_RATIO_UNSTRETCHED
            };
            let (ex, ratio, pass) = match p.reference_steps_per_s {
                Some(r) => {
                    let (ratio, shown) = match median(&p.pair_ratios) {
                        Some(m) if p.pair_ratios.len() > 1 => (
                            m,
                            format!(
                                "{} (pairs {}; fastest {})",
                                num(m, 2),
                                p.pair_ratios
                                    .iter()
                                    .map(|x| num(*x, 2))
                                    .collect::<Vec<_>>()
                                    .join(" "),
                                num(p.steps_per_s / r, 2)
                            ),
                        ),
                        _ => (p.steps_per_s / r, num(p.steps_per_s / r, 2)),
                    };
                    (
                        format!("{r:.0}"),
                        shown,
                        format!("{} ({goal}x)", verdict(ratio >= goal)),
                    )
                }
                None => ("not run".into(), "-".into(), "-".into()),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {ex} | {ratio} | {pass} | {} |",
                p.label,
                num(p.simulated_s, 3),
                p.steps,
                num(p.wall_s, 3),
                num(p.cpu_s, 3),
                num(p.steps_per_s, 0),
                num(p.newton_iters_per_step, 2),
                num(p.factorizations_per_step, 4),
                p.note
            );
        }
        if group("exudyn").all(|p| p.reference_steps_per_s.is_none()) {
            let _ = writeln!(
                s,
                "\nThe peer was not run: give `--exudyn-python PATH` (or ESAIL_EXUDYN_PYTHON) \
                 for a Python with exudyn 1.13.6."
            );
        }
        s.push('\n');
    }

    if group("caseA").next().is_some() {
        let _ = writeln!(
            s,
            "### caseA: case A, constant length, 1 kg tips, no pre-stretch, dt = 5e-4 s\n\n\
             esail alone: the peer has no model of case A (its hub is free and it has no \
             gravity), so no Exudyn figure is set beside these; the `exudyn` group runs the \
             peer in the same run beside the matched model.\n\n\
             | n el/tether | simulated s | steps | wall s | cpu s | steps/s | Newton it/step | \
             factorisations/step | Exudyn steps/s | note |\n\
             |---|---|---|---|---|---|---|---|---|---|"
        );
        for p in group("caseA") {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | not run | {} |",
                p.elements_per_tether,
                num(p.simulated_s, 3),
                p.steps,
                num(p.wall_s, 3),
                num(p.cpu_s, 3),
                num(p.steps_per_s, 0),
                num(p.newton_iters_per_step, 2),
                num(p.factorizations_per_step, 4),
                p.note
            );
        }
        s.push('\n');
    }

    for (g, title) in [
        (
            "solver",
            "### solver: the linear solvers side by side, and two threads on the largest sail\n\n\
             Sampled as the scaling points (a warm-up step, then >= 200 steps and >= 1 s).",
        ),
        (
            "setup",
            "### setup: build and first step of long tethers (4 tethers, pre-stretched)\n\n\
             wall s = model build, initial equilibrium, symbolic analysis, first \
             factorisation and the first step (cold predictor), on the threads named.",
        ),
        (
            "refresh",
            "### refresh: steps that assemble and factorise the Newton matrix anew\n\n\
             After the first step and one refresh (the analysis, then the record of the \
             places), ten steps each with the factors dropped first; steps/s counts them.",
        ),
        (
            "large",
            "### large: the largest sails (`--large`), default solver\n\n\
             As the scaling points, with at least 10 timed steps and 1 s.",
        ),
        (
            "deploy",
            "### deploy: the whole sail and deploy-20km over the same first seconds\n\n\
             `Simulation::run` without output, splits and controller included; the sail on \
             two threads, deploy-20km on one, in the same run.",
        ),
    ] {
        if group(g).next().is_none() {
            continue;
        }
        let _ = writeln!(
            s,
            "{title}\n\n| point | steps | wall s | cpu s | steps/s | Newton it/step | \
             factorisations/step | mem MiB | note |\n|---|---|---|---|---|---|---|---|---|"
        );
        for p in group(g) {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                p.label,
                p.steps,
                num(p.wall_s, 3),
                num(p.cpu_s, 3),
                num(p.steps_per_s, 0),
                num(p.newton_iters_per_step, 2),
                num(p.factorizations_per_step, 4),
                mem(p),
                p.note
            );
        }
        if g == "deploy" {
            deploy_ratio(&mut s, group("deploy"));
        }
        s.push('\n');
    }

    if group("caseE").next().is_some() {
        let _ = writeln!(
            s,
            "### caseE: case E (deployment 0.2 m/s, thrust, splitting), `Simulation::run` without output\n\n\
             Target: the full 750 s in <= {TARGET_CASE_E_WALL_S} s wall.\n\n\
             | window | simulated s | steps | wall s | cpu s | steps/s | Newton it/step | \
             factorisations/step | target | note |\n\
             |---|---|---|---|---|---|---|---|---|---|"
        );
        for p in group("caseE") {
            let full = p.simulated_s >= 750.0 - 1e-6;
            let target = if full {
                verdict(p.wall_s <= TARGET_CASE_E_WALL_S && p.note.is_empty()).to_string()
            } else if p.label.starts_with("750s") {
                "FAIL (did not finish)".to_string()
            } else {
                "n/a (not the full run)".to_string()
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {target} | {} |",
                p.label,
                num(p.simulated_s, 2),
                p.steps,
                num(p.wall_s, 2),
                num(p.cpu_s, 2),
                num(p.steps_per_s, 0),
                num(p.newton_iters_per_step, 2),
                num(p.factorizations_per_step, 4),
                p.note
            );
        }
        if !group("caseE").any(|p| p.label.starts_with("750s")) {
            let _ = writeln!(
                s,
                "\nThe full 750 s was not run here. Case E's tethers gain elements as they \
                 deploy, so its cost per step grows with time: the window above does not \
                 predict the full run."
            );
        }
        s.push('\n');
    }

    if group("scaling").next().is_some() {
        let _ = writeln!(
            s,
            "### scaling: constant-length sails, anchors on a 2 m circle, case A otherwise\n\n\
             Each point: one untimed warm-up step, then timed steps (at least 200 and 1 s wall \
             in the full suite, 100 and 0.1 s in quick mode), stopped at a {BUDGET_SCALING_S} s wall \
             budget. mem: peak RSS during the point (VmHWM after a reset) minus the RSS \
             before its model was built, freed heap trimmed first (MiB; allocator slack and \
             page granularity make small points noise).\n\n\
             | tethers | el/tether | total el | timed steps | simulated s | wall s | cpu s | steps/s | \
             us/step | us/step/element | us/step/node | cpu us/step/element | Newton it/step | \
             factorisations/step | mem MiB | note |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for p in group("scaling") {
            let per_step = p.wall_s / p.steps.max(1) as f64;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                p.tethers,
                p.elements_per_tether,
                total_elements(p),
                p.steps,
                num(p.simulated_s, 4),
                num(p.wall_s, 3),
                num(p.cpu_s, 3),
                num(p.steps_per_s, 0),
                num(per_step * 1e6, 1),
                num(per_step * 1e6 / total_elements(p) as f64, 2),
                num(per_step * 1e6 / total_nodes(p) as f64, 2),
                num(
                    p.cpu_s / p.steps.max(1) as f64 * 1e6 / total_elements(p) as f64,
                    2
                ),
                num(p.newton_iters_per_step, 2),
                num(p.factorizations_per_step, 4),
                mem(p),
                p.note
            );
        }
        s.push('\n');
        match group("scaling").find(|p| p.tethers == 100 && p.elements_per_tether == 32) {
            Some(p) => {
                let _ = writeln!(
                    s,
                    "- Target 100 tethers x 32 elements >= {TARGET_100X32_STEPS_PER_S} steps/s: \
                     {} steps/s, **{}**",
                    num(p.steps_per_s, 0),
                    verdict(p.steps_per_s >= TARGET_100X32_STEPS_PER_S)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "- Target 100 tethers x 32 elements >= {TARGET_100X32_STEPS_PER_S} steps/s: \
                     not measured in this run"
                );
            }
        }
        let n = scaling_points(points, 0).count();
        match fit_exponent(points) {
            Some(k) => {
                let _ = writeln!(
                    s,
                    "- Fitted exponent of s/step vs total elements (least squares, log-log, \
                     {n} points): {k:.3}; target <= {TARGET_EXPONENT}: **{}**",
                    verdict(k <= TARGET_EXPONENT)
                );
            }
            None => {
                let _ = writeln!(s, "- Fitted exponent: fewer than two sizes measured");
            }
        }
        if let Some(k) = fit_from(points, 256) {
            let _ = writeln!(
                s,
                "- The same fit over the points of >= 256 elements only (fixed per-step costs \
                 matter less there): {k:.3} ({} points)",
                scaling_points(points, 256).count()
            );
        }
        match fit_memory_exponent(points, 64) {
            Some(k) => {
                let _ = writeln!(
                    s,
                    "- Memory exponent (per-point memory vs total elements, points of >= 64 \
                     elements): {k:.3} (proportional: 1)"
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "- Memory exponent: too few points of >= 64 elements with a memory figure"
                );
            }
        }
        flatness(&mut s, points);
        if !points.iter().all(|p| p.hwm_reset) {
            let _ = writeln!(
                s,
                "- The peak-RSS counter could not be reset: mem is the RSS growth while each \
                 point's model was alive, which allocator reuse can understate"
            );
        }
    }
    if let Some(peak) = points.iter().filter_map(|p| p.peak_rss_bytes).max() {
        let reset = points.iter().all(|p| p.hwm_reset);
        let _ = writeln!(
            s,
            "\nPeak memory of the whole run: `peak_rss_bytes` = {peak} ({:.1} MiB; VmHWM, as \
             summary.json reports it{})",
            peak as f64 / (1024.0 * 1024.0),
            if reset {
                ", the largest of the per-point peaks"
            } else {
                ", cumulative"
            }
        );
    }
    s
}
