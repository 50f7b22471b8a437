//! Report section "Beyond the paper: retrieval, and losing a tether": case E's sail reeled
//! back in from 160 m to 10 m with and without control (the built-in `retrieve-160m` and
//! `retrieve-160m-constant`), and the same 160 m sail, held at constant length, losing
//! tether 2 (`[[cut]]`): the hub's recoil, the other tethers' libration and the momentum
//! bookkeeping across the cut. `esail paper --beyond` runs it.

use super::Section;
use super::run::Run;
use crate::figures::{Curve, Panel, T_AXIS, render_panels};
use crate::report::{RunRecord, f, figure_item, sci};
use esail::case::{self, Case, Cut};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const SECTION: Section = Section {
    beyond: true,
    runs,
    write,
};

/// The two retrievals: the built-in case and what steers its remote units.
const RETRIEVE: [(&str, &str); 2] = [
    ("retrieve-160m", "libration law"),
    ("retrieve-160m-constant", "constant thrust -0.005 N"),
];

/// Lengths (m) on the way in at which the retrieval table gives alpha_1.
const REEL_LENGTHS: [f64; 6] = [160.0, 80.0, 40.0, 20.0, 15.0, 10.0];

/// The intact 160 m sail at constant length, and the same sail losing tether 2.
const UNCUT: &str = "sail160";
/// The cut runs: name, the fraction of the deployed length from the drum, where in words.
const CUTS: [(&str, f64, &str); 2] = [
    ("sail160_cut_drum", 0.05, "near the drum"),
    ("sail160_cut_tip", 0.95, "near the remote unit"),
];
const CUT_TETHER: usize = 2;
/// The cut comes after 100 rows of the intact sail (its steady state: it starts at its
/// spinning relative equilibrium), so the tables have a before.
const CUT_TIME_S: f64 = 50.0;
/// The cut run ends one spin period (750 s at 0.48 deg/s) after the cut.
const T_END_S: f64 = 800.0;

/// Case E's sail at its full 160 m, held there: `retrieve-160m`'s pre-stretched eight-element
/// tethers with the drums at rest (no reel, so no Coriolis force to balance, and the thrust
/// off: nothing steers the libration the cut starts). Everything else is case E's.
fn sail160() -> Option<Case> {
    let mut c = case::builtin("retrieve-160m-constant").ok()?;
    c.deployment.speed_mps = 0.0;
    c.deployment.min_length_m = None;
    c.thrust.force_n = 0.0;
    c.integrator.t_end_s = T_END_S;
    c.name = UNCUT.into();
    c.description = "case E's sail at a constant 160 m (8 elements per tether), no thrust".into();
    Some(c)
}

fn runs() -> Vec<(String, Case)> {
    let mut out: Vec<(String, Case)> = RETRIEVE
        .iter()
        .filter_map(|(name, _)| Some((name.to_string(), case::builtin(name).ok()?)))
        .collect();
    let Some(base) = sail160() else {
        return out;
    };
    out.push((UNCUT.into(), base.clone()));
    for (name, fraction, where_) in CUTS {
        let mut c = base.clone();
        c.name = name.into();
        c.description = format!(
            "{}, tether {CUT_TETHER} cut {where_} ({fraction} of its length) at {CUT_TIME_S} s",
            base.description
        );
        c.cuts = vec![Cut {
            tether: CUT_TETHER,
            time_s: CUT_TIME_S,
            fraction: Some(fraction),
            p_m: None,
        }];
        out.push((name.into(), c));
    }
    out
}

/// The largest `|col_j|` over the tethers `js` from `from` on: (value, time, tether).
fn largest(run: &Run, prefix: &str, js: &[usize], from: f64) -> Option<(f64, f64, usize)> {
    largest_in(run, prefix, js, from, run.end())
}

/// The largest `|col_j|` over the tethers `js` with `from <= t <= to`.
fn largest_in(
    run: &Run,
    prefix: &str,
    js: &[usize],
    from: f64,
    to: f64,
) -> Option<(f64, f64, usize)> {
    js.iter()
        .filter_map(|&j| {
            let (v, t) = run.max_in(&format!("{prefix}{j}"), from, to)?;
            Some((v, t, j))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// When tether 1 first reaches the retrieval's shortest length (`deployment.min_length_m`),
/// where its drum stops.
fn drums_stop(run: &Run) -> Option<f64> {
    let min = run.case.deployment.min_length_m?;
    run.t()
        .iter()
        .zip(run.col("length_m_1"))
        .find(|(_, l)| **l <= min + 1e-9)
        .map(|(t, _)| *t)
}

/// `alpha_deg_1` at the first row where tether 1 is at most `length` m long (reeling in).
fn alpha_at_length(run: &Run, length: f64) -> Option<f64> {
    let i = run
        .col("length_m_1")
        .iter()
        .position(|&l| l <= length + 1e-9)?;
    run.col("alpha_deg_1").get(i).copied()
}

fn ang_mom(run: &Run, i: usize) -> Option<Vector3<f64>> {
    let c = |a: &str| {
        run.col(&format!("angular_momentum_{a}_kgm2ps"))
            .get(i)
            .copied()
    };
    Some(Vector3::new(c("x")?, c("y")?, c("z")?))
}

/// Momentum of the hub and the remote units `js` at row `i` (G axes, kg m/s).
fn momentum(run: &Run, i: usize, js: &[usize]) -> Option<Vector3<f64>> {
    let t = *run.t().get(i)?;
    js.iter().try_fold(run.hub_momentum(t)?, |p, &j| {
        Some(p + run.ru_momentum(j, t)?)
    })
}

/// The hub's distance from where it was at `t0`, at every row (m), and its speed (m/s).
fn hub_track(run: &Run, t0: f64) -> (Vec<f64>, Vec<f64>) {
    let x0 = run.hub_pos(t0).unwrap_or_default();
    let t = run.t();
    let d = t
        .iter()
        .map(|&s| run.hub_pos(s).map_or(f64::NAN, |x| (x - x0).norm()))
        .collect();
    let v = t
        .iter()
        .map(|&s| {
            run.hub_momentum(s)
                .map_or(f64::NAN, |p| p.norm() / run.hub_mass)
        })
        .collect();
    (d, v)
}

fn write(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::new();
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs)?;
    write_retrieve(&mut r, runs, out)?;
    write_cut(&mut r, runs, out)?;
    Ok(r)
}

fn write_retrieve(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "## Beyond the paper: retrieval with and without control\n\n\
         Case E's sail reeled back in: four 160 m tethers of eight 20 m elements, pre-stretched \
         and straight, reeled in at the paper's 0.2 m/s (`deployment.speed_mps = -0.2`) to 10 m \
         (`deployment.min_length_m`), where the drums stop; the runs go on to 800 s. A drum \
         element shorter than 10 m merges into its neighbour (`deployment.min_element_ratio` \
         0.5), so the mesh comes back down to one element a tether; the table gives the merges \
         and the energy they change. `esail run --case retrieve-160m` steers the remote units by \
         the libration law (deploy-2km's gains), `--case retrieve-160m-constant` by case E's \
         constant thrust turned to the reel-in's side, -0.005 N; src/case/presets.rs says why. \
         Largest angles over all four tethers, while the drums turn and over the whole run; \
         drum work: the work the drums do on the tethers (`summary.json`'s `drum_work_j`).\n"
    );
    let _ = writeln!(
        r,
        "| run | thrust | drums stop (s) | largest \\|alpha\\| reeling in (deg) | at (s) | length then (m) | largest \\|alpha\\| in the run (deg) | at (s) | largest \\|beta\\| (deg) | at (s) | wrap | merges | merge energy change (J) | drum work (J) | Newton mean | wall (s) |"
    );
    let _ = writeln!(
        r,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut read = Vec::new();
    for (name, what) in RETRIEVE {
        let Some(run) = Run::read(runs, name) else {
            let _ = writeln!(
                r,
                "| {name} | {what} | not run | - | - | - | - | - | - | - | - | - | - | - | - | - |"
            );
            continue;
        };
        let js = [1, 2, 3, 4];
        let stop = drums_stop(&run);
        let a_in = largest_in(&run, "alpha_deg_", &js, 0.0, stop.unwrap_or(run.end()));
        let a = largest(&run, "alpha_deg_", &js, 0.0);
        let b = largest(&run, "beta_deg_", &js, 0.0);
        let s = &run.record.summary;
        let wrap = crate::report::wrap_text(s);
        let _ = writeln!(
            r,
            "| {name} | {what} | {} | {} | {} | {} | {} | {} | {} | {} | {wrap} | {} | {:.2e} | {:.4e} | {:.3} | {:.0} |",
            f(stop, 1),
            sci(a_in.map(|a| a.0)),
            f(a_in.map(|a| a.1), 1),
            f(
                a_in.and_then(|a| run.at(&format!("length_m_{}", a.2), a.1)),
                2
            ),
            sci(a.map(|a| a.0)),
            f(a.map(|a| a.1), 1),
            sci(b.map(|b| b.0)),
            f(b.map(|b| b.1), 1),
            s.merges,
            s.merge_energy_change_j,
            s.drum_work_j,
            s.newton_iters_mean,
            s.wall_s
        );
        read.push((name, what, run, a_in));
    }
    if !read.is_empty() {
        let _ = writeln!(
            r,
            "\nalpha_1 (deg) at lengths on the way in (the first row at or below each):\n"
        );
        let _ = writeln!(
            r,
            "| run | {} |",
            REEL_LENGTHS.map(|l| format!("{l:.0} m")).join(" | ")
        );
        let _ = writeln!(r, "|---|{}", "---|".repeat(REEL_LENGTHS.len()));
        for (name, _, run, _) in &read {
            let row = REEL_LENGTHS.map(|l| sci(alpha_at_length(run, l)));
            let _ = writeln!(r, "| {name} | {} |", row.join(" | "));
        }
    }
    if let [(_, _, law, Some(a_law)), (_, _, constant, Some(a_const))] = &read[..] {
        let wrap = constant.record.summary.wrap.as_ref();
        let beta = |run: &Run| largest(run, "beta_deg_", &[1, 2, 3, 4], 0.0).map(|b| b.0);
        let _ = writeln!(
            r,
            "\nUnder the libration law the tethers stay within {:.2e} deg of radial in the plane \
             all the way in; under the constant thrust alpha grows as the tether shortens, to \
             {:.1} deg (at {:.1} s, {:.2} m out) while the drums turn{}. After the drums stop \
             the law's tethers librate a little more, to {} deg by {:.0} s. A constant thrust that matches the remote unit's Coriolis force leaves \
             the tether's own Coriolis force and the shrinking pendulum's libration unchecked; \
             the law's feed-forward and feedback hold both. Out of the plane, which neither \
             thrust steers, beta stays below {} deg (law) and {} deg (constant thrust).",
            a_law.0,
            a_const.0,
            a_const.1,
            constant
                .at(&format!("length_m_{}", a_const.2), a_const.1)
                .unwrap_or(f64::NAN),
            wrap.map_or(String::new(), |w| format!(
                ", and tether {} wraps ({}) at {:.2} s, after the drums have stopped at {:.2} m",
                w.tether, w.angle, w.time_s, w.length_m
            )),
            sci(largest(law, "alpha_deg_", &[1, 2, 3, 4], 0.0).map(|a| a.0)),
            law.end(),
            sci(beta(law)),
            sci(beta(constant)),
        );
    }
    if !read.is_empty() {
        let file = out.join("figures").join("retrieve_alpha.png");
        let mut panels = vec![
            Panel::new(
                "in-plane angle α1 against deployed length".into(),
                "deployed length p_N − p_1, tether 1 (m)",
                "α1 (deg)",
            ),
            Panel::new(
                "in-plane angle α1, libration law only".into(),
                "deployed length p_N − p_1, tether 1 (m)",
                "α1 (deg)",
            ),
            Panel::new("in-plane angle α1".into(), T_AXIS, "α1 (deg)"),
            Panel::new("thrust on remote unit 1".into(), T_AXIS, "thrust (N)"),
        ];
        let mut sources = Vec::new();
        for (k, (name, what, run, _)) in read.iter().enumerate() {
            let (l, a, t) = (run.col("length_m_1"), run.col("alpha_deg_1"), run.t());
            let label = format!("{name} ({what})");
            panels[0].curves.push(Curve::new(l, a, label.clone(), k));
            if *name == RETRIEVE[0].0 {
                panels[1].curves.push(Curve::new(l, a, label.clone(), k));
            }
            panels[2].curves.push(Curve::new(t, a, label.clone(), k));
            panels[3]
                .curves
                .push(Curve::new(t, run.col("thrust_n_1"), label, k));
            sources.push(run.record.dir.join("timeseries.csv"));
        }
        let title = "Retrieval from 160 m to 10 m: libration law against constant thrust";
        render_panels(&file, (1400, 900), title, (2, 2), &panels)?;
        let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    }
    Ok(())
}

fn write_cut(r: &mut String, runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "## Beyond the paper: losing one of four tethers\n\n\
         Case E's sail at its full 160 m held at constant length (`retrieve-160m-constant` \
         with `deployment.speed_mps = 0` and the thrust off: at rest the drums need no Coriolis \
         balance, and nothing steers the libration the cut starts), intact (`{UNCUT}`) and with \
         tether {CUT_TETHER} cut at {CUT_TIME_S} s (`[[cut]]`, `fraction` of the deployed \
         length from the drum): once at {} of it, near the drum, and once at {}, near the \
         remote unit. \
         The cut comes after 100 rows of the intact sail, which starts at its spinning relative \
         equilibrium, so that the tables have a before; the runs end at {T_END_S} s, one spin \
         period ({:.0} s) after it. The outer part leaves with remote unit {CUT_TETHER} as one free \
         rigid body; the inner part stays on the hub with a free end. The drums are at rest, so \
         no `[[jam]]` is needed to keep the cut tether from paying out slack line. Angles are \
         those of the chord from drum to remote unit (for tether {CUT_TETHER} after the cut: to \
         its free end).\n",
        CUTS[0].1,
        CUTS[1].1,
        sail160().map_or(f64::NAN, |c| 360.0 / c.spin.rate_degps[2]),
    );
    let Some(uncut) = Run::read(runs, UNCUT) else {
        let _ = writeln!(r, "The intact run `{UNCUT}` did not run.");
        return Ok(());
    };
    let cut_runs: Vec<(&str, f64, &str, Run)> = CUTS
        .iter()
        .filter_map(|&(n, fr, w)| Some((n, fr, w, Run::read(runs, n)?)))
        .collect();
    // The cut's time as run (a shortened study moves it).
    let tc = cut_runs
        .iter()
        .find_map(|(_, _, _, run)| run.record.summary.cuts.first().map(|c| c.time_s))
        .unwrap_or(CUT_TIME_S);
    let others = [1, 3, 4];
    let _ = writeln!(
        r,
        "| run | cut | inner part kept (m) | departed mass (kg) | end | hub from its place at the cut, at the end (m) | largest (m) | largest hub speed (m/s) | largest \\|alpha_1\\| (deg) | \\|alpha_3\\| | \\|alpha_4\\| | largest \\|alpha_{CUT_TETHER}\\| (deg) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let all: Vec<(&str, String, &Run)> = std::iter::once((UNCUT, "none".to_string(), &uncut))
        .chain(
            cut_runs
                .iter()
                .map(|(n, fr, w, run)| (*n, format!("{w}, {fr} of the length"), run)),
        )
        .collect();
    let mut hub_rows = Vec::new();
    for (name, what, run) in &all {
        let s = &run.record.summary;
        let cut = s.cuts.first();
        let (d, v) = hub_track(run, tc);
        let after = |y: &[f64]| {
            run.t()
                .iter()
                .zip(y)
                .filter(|(t, y)| **t >= tc && y.is_finite())
                .map(|(_, y)| *y)
                .fold(None, |m: Option<f64>, y| Some(m.map_or(y, |m| m.max(y))))
        };
        let end = match &s.wrap {
            Some(w) => format!(
                "tether {} {} passes 90 deg at {:.2} s",
                w.tether, w.angle, w.time_s
            ),
            None => format!("{} at {:.1} s", s.status, s.t_final_s),
        };
        let alpha = |j: usize| {
            run.max_in(&format!("alpha_deg_{j}"), tc, run.end())
                .map(|a| a.0)
        };
        let _ = writeln!(
            r,
            "| {name} | {what} | {} | {} | {end} | {} | {} | {} | {} | {} | {} | {} |",
            f(cut.map(|c| c.length_m), 2),
            f(cut.map(|c| c.departed_mass_kg), 6),
            sci(d.last().copied()),
            sci(after(&d)),
            sci(after(&v)),
            sci(alpha(1)),
            sci(alpha(3)),
            sci(alpha(4)),
            sci(alpha(CUT_TETHER)),
        );
        hub_rows.push((name.to_string(), d, v));
    }

    // The other tethers against the intact run, at a few times after the cut.
    let times: Vec<f64> = [tc + 50.0, tc + 250.0, tc + 500.0, T_END_S]
        .into_iter()
        .filter(|&t| cut_runs.iter().any(|(_, _, _, run)| run.end() >= t - 1e-9))
        .collect();
    if !times.is_empty() {
        let _ = writeln!(
            r,
            "\nThe in-plane angles (deg) of the tethers left, against the intact sail's, and the \
             hub's distance from its place at the cut (m), at times after the cut (a run that \
             ended earlier has no row):\n"
        );
        let _ = writeln!(
            r,
            "| run | t (s) | alpha_1 | alpha_3 | alpha_4 | intact alpha_1 | hub offset |"
        );
        let _ = writeln!(r, "|---|---|---|---|---|---|---|");
        for (name, _, _, run) in &cut_runs {
            for &t in &times {
                if run.end() < t - 1e-9 {
                    continue;
                }
                let a = |j: usize| run.at(&format!("alpha_deg_{j}"), t);
                let off = (|| Some((run.hub_pos(t)? - run.hub_pos(tc)?).norm()))();
                let _ = writeln!(
                    r,
                    "| {name} | {t:.0} | {} | {} | {} | {} | {} |",
                    f(a(1), 4),
                    f(a(3), 4),
                    f(a(4), 4),
                    sci(uncut.at("alpha_deg_1", t)),
                    sci(off),
                );
            }
        }
    }

    // The bookkeeping: momentum and angular momentum across the cut.
    let _ = writeln!(
        r,
        "\n### Momentum and angular momentum across the cut\n\n\
         `timeseries.csv` carries the hub's and the remote units' velocities (their momenta \
         hold all but the tethers' own, {:.1e} kg a tether) and the whole system's angular \
         momentum about its centre of mass, the departed body included. Row before: the last \
         row with `cut_{CUT_TETHER} = 0`; row of the cut: the first with 1 (written just after \
         it). P_before: hub and all four remote units at the row before; P_left: hub and remote \
         units 1, 3, 4 from the row of the cut on, which must stay what the departed part took \
         away, reversed (the departed part's is remote unit {CUT_TETHER}'s momentum at the row \
         before, to the tether's mass and the 0.5 s between the rows). L: the \
         angular_momentum columns' magnitude.\n",
        uncut.case.tether.density_kgpm3
            * std::f64::consts::FRAC_PI_4
            * uncut.case.tether.diameter_m.powi(2)
            * uncut.case.tether.initial_length_m
    );
    let _ = writeln!(
        r,
        "| run | \\|P_before\\| (kg m/s) | m_RU \\|v_RU{CUT_TETHER}\\| before (kg m/s) | \\|P_left\\| at the cut | largest change of P_left after it | \\|L\\| (kg m^2/s) | \\|L\\| change across the cut (relative) | intact run, same rows | largest \\|L\\| change between rows after the cut (relative) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    let mut checks = Vec::new();
    for (name, _, _, run) in &cut_runs {
        let flag = run.col(&format!("cut_{CUT_TETHER}"));
        let Some(ic) = flag.iter().position(|&c| c > 0.5) else {
            let _ = writeln!(
                r,
                "| {name} | the cut is not in its rows | - | - | - | - | - | - | - |"
            );
            continue;
        };
        let ib = ic.saturating_sub(1);
        let all4 = momentum(run, ib, &[1, 2, 3, 4]);
        let ru = run
            .t()
            .get(ib)
            .and_then(|&t| run.ru_momentum(CUT_TETHER, t));
        let left0 = momentum(run, ic, &others);
        let drift = (ic..run.t().len())
            .filter_map(|i| Some((momentum(run, i, &others)? - left0?).norm()))
            .fold(0.0, f64::max);
        let (lb, lc) = (ang_mom(run, ib), ang_mom(run, ic));
        let l_jump = (|| Some((lc? - lb?).norm() / lb?.norm()))();
        let l_intact =
            (|| Some((ang_mom(&uncut, ic)? - ang_mom(&uncut, ib)?).norm() / lb?.norm()))();
        let l_steps = (ic + 1..run.t().len())
            .filter_map(|i| Some((ang_mom(run, i)? - ang_mom(run, i - 1)?).norm() / lb?.norm()))
            .fold(0.0, f64::max);
        let _ = writeln!(
            r,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            sci(all4.map(|p| p.norm())),
            sci(ru.map(|p| p.norm())),
            sci(left0.map(|p| p.norm())),
            sci(Some(drift)),
            f(lb.map(|l| l.norm()), 3),
            sci(l_jump),
            sci(l_intact),
            sci(Some(l_steps)),
        );
        let share = (|| {
            let t = *run.t().get(ib)?;
            let arm = run.case.tether.anchors_m.get(CUT_TETHER - 1)?;
            let arm = Vector3::new(arm[0], arm[1], 0.0).norm()
                + run.at(&format!("length_m_{CUT_TETHER}"), t)?;
            Some(ru?.norm() * arm / lb?.norm())
        })();
        checks.push((name, all4, ru, left0, drift, l_jump, l_intact, share));
    }
    let tether_p = {
        let t = &uncut.case.tether;
        let v = uncut
            .ru_momentum(CUT_TETHER, tc)
            .map_or(f64::NAN, |p| p.norm() / uncut.ru_mass);
        t.density_kgpm3
            * std::f64::consts::FRAC_PI_4
            * t.diameter_m.powi(2)
            * t.initial_length_m
            * v
    };
    for (name, all4, ru, left0, drift, l_jump, l_intact, share) in &checks {
        let _ = writeln!(
            r,
            "\n{name}: before the cut the hub and the four remote units carry {} kg m/s, the \
             balanced sail's zero to round-off; from the cut on the hub and the three units left \
             carry {} kg m/s, the size of remote unit {CUT_TETHER}'s {} just before, and it stays \
             so to {} kg m/s to the end, within the tethers' own momentum that the columns leave \
             out (a whole tether moving at the remote unit's speed: {} kg m/s): the departed \
             body took away the momentum that the rest now carries the other way. The angular \
             momentum, the departed body's included, moves by {} of itself across the cut, as \
             the intact run's does over the same rows ({}: the external torques, the hub's \
             control and gravity), where leaving the departed body out would move it by about \
             {} of it (remote unit {CUT_TETHER}'s momentum times its distance from the spin \
             axis, over L).",
            sci(all4.map(|p| p.norm())),
            sci(left0.map(|p| p.norm())),
            sci(ru.map(|p| p.norm())),
            sci(Some(*drift)),
            sci(Some(tether_p)),
            sci(*l_jump),
            sci(*l_intact),
            f(*share, 3),
        );
    }
    let _ = writeln!(
        r,
        "\ntests/cut.rs checks the bookkeeping at the cut itself, inside one step: the model's \
         mass, centre of mass, momentum, angular momentum and energy before and after \
         `Model::cut` agree to 1e-14 of their scales (inside an element, on a node, in a \
         deploying drum element), and a closed sail run through a cut keeps its momenta to \
         1e-10."
    );

    // What the runs show, from the numbers above.
    let _ = writeln!(r);
    for (name, _, w, run) in &cut_runs {
        let s = &run.record.summary;
        let a = largest(run, "alpha_deg_", &others, tc);
        let a_uncut = largest(&uncut, "alpha_deg_", &others, tc);
        let off = (|| Some((run.hub_pos(run.end())? - run.hub_pos(tc)?).norm()))();
        let t_after = run
            .t()
            .iter()
            .copied()
            .find(|&t| t > tc + 1e-9)
            .unwrap_or(tc);
        let speeds: Vec<f64> = run
            .t()
            .iter()
            .filter(|&&t| t >= t_after)
            .filter_map(|&t| Some(run.hub_momentum(t)?.norm() / run.hub_mass))
            .collect();
        let v_lo = speeds.iter().copied().reduce(f64::min);
        let v_hi = speeds.iter().copied().reduce(f64::max);
        let left_mass = run.hub_mass + 3.0 * run.ru_mass;
        let drift = (|| {
            let i = run
                .col(&format!("cut_{CUT_TETHER}"))
                .iter()
                .position(|&c| c > 0.5)?;
            Some(momentum(run, i, &others)?.norm() / left_mass)
        })();
        let stub = match &s.wrap {
            Some(wr) => {
                let v = |t: f64| {
                    run.ru_momentum(CUT_TETHER, t)
                        .map(|p| p.norm() / run.ru_mass)
                };
                format!(
                    "The free end of tether {} passes 90 deg at {:.2} s, {:.2} s after the cut, and \
                     the run ends there (a wrap ends a run). Its one element, {} m long, carries no \
                     tension at {:.0} % of the rows after the cut: the free end flies on at a \
                     steady speed ({} m/s at the first row after the cut, {} m/s at the last) \
                     while the anchor turns with the hub, and the chord swings round. ",
                    wr.tether,
                    wr.time_s,
                    wr.time_s - tc,
                    f(s.cuts.first().map(|c| c.length_m), 2),
                    100.0
                        * run.slack_fraction(
                            &format!("tension_hub_n_{CUT_TETHER}"),
                            t_after,
                            run.end()
                        ),
                    f(v(t_after), 4),
                    f(v(run.end()), 4),
                )
            }
            None => String::new(),
        };
        let omega = run.at("omega_z_degps", tc).unwrap_or(f64::NAN).to_radians();
        let arm = run.case.tether.initial_length_m
            + run
                .case
                .tether
                .anchors_m
                .first()
                .map_or(0.0, |a| Vector3::new(a[0], a[1], 0.0).norm());
        let period = std::f64::consts::TAU / omega;
        let motion = if s.wrap.is_some() || run.end() - tc < 0.99 * period {
            format!(
                "in the {:.2} s it runs after the cut, less than a spin period, the hub's speed \
                 grows to {} m/s",
                run.end() - tc,
                sci(v_hi)
            )
        } else {
            format!(
                "its speed runs between {} and {} m/s, the drift plus a circle at the spin rate of \
                 radius {} m ((largest - smallest) / 2 Omega), the distance {} m of the remaining \
                 sail's centre of mass from the hub (m_RU (R + L) / {left_mass:.1} kg): the hub \
                 circles that centre as it drifts",
                sci(v_lo),
                sci(v_hi),
                f((|| Some((v_hi? - v_lo?) / 2.0 / omega))(), 3),
                f(Some(run.ru_mass * arm / left_mass), 3),
            )
        };
        let _ = writeln!(
            r,
            "- {name} (cut {w}): {stub}By {:.1} s the hub is {} m from its place at the cut, {} \
             m/s on average, against the drift {} m/s of the remaining sail's centre of mass \
             (the momentum left over the hub and three remote units, {left_mass:.1} kg); \
             {motion}. Tethers 1, 3, 4 librate up to {} deg (tether {}, at {} s), against {} deg \
             in the intact sail.",
            run.end(),
            sci(off),
            sci(off.map(|o| o / (run.end() - tc))),
            sci(drift),
            sci(a.map(|a| a.0)),
            a.map_or("-".into(), |a| a.2.to_string()),
            f(a.map(|a| a.1), 1),
            sci(a_uncut.map(|a| a.0)),
        );
    }
    if let Some((_, _, _, run)) = cut_runs
        .iter()
        .max_by(|a, b| a.3.end().total_cmp(&b.3.end()))
    {
        let t = run.end();
        let a = |j: usize| run.at(&format!("alpha_deg_{j}"), t);
        let (a1, a3, a4) = (
            a(1).unwrap_or(f64::NAN),
            a(3).unwrap_or(f64::NAN),
            a(4).unwrap_or(f64::NAN),
        );
        // The reading below holds only where the angles show it.
        let pattern = a1 * a3 < 0.0 && a4.abs() < 0.1 * a1.abs().min(a3.abs());
        let name = &run.record.name;
        let (a1s, a3s, a4s) = (f(a(1), 3), f(a(3), 3), f(a(4), 3));
        let _ = if pattern {
            writeln!(
                r,
                "\nThe figure shows the hub leaving its place at the cut while the intact sail's \
                 hub stays put, and tethers 1 and 3, at right angles to the lost tether, swinging \
                 opposite ways ({a1s} and {a3s} deg at {t:.0} s in {name}) while tether 4, \
                 opposite it, barely moves ({a4s} deg): seen from the hub, its acceleration as it \
                 circles the new centre of mass (towards tether 4's side) is one inertial force on \
                 every remote unit, towards tether 2's side: ahead of tether 1, behind tether 3, \
                 and along tether 4."
            )
        } else {
            writeln!(
                r,
                "\nAt {t:.1} s in {name}: alpha_1 {a1s}, alpha_3 {a3s}, alpha_4 {a4s} deg."
            )
        };
    }

    // The figure.
    let file = out.join("figures").join("cut_hub_alpha.png");
    let mut panels = vec![
        Panel::new(
            "hub displacement from its place at the cut (Encke frame)".into(),
            T_AXIS,
            "|x_hub − x_hub(t_cut)| (m)",
        ),
        Panel::new("hub speed (Encke frame)".into(), T_AXIS, "|v_hub| (m/s)"),
    ];
    for j in [1, 3, 4, CUT_TETHER] {
        let what = if j == CUT_TETHER {
            format!("in-plane angle α{j} (after the cut: to its free end)")
        } else {
            format!("in-plane angle α{j}")
        };
        panels.push(Panel::new(what, T_AXIS, &format!("α{j} (deg)")));
    }
    let mut sources = Vec::new();
    for (k, ((name, d, v), (_, _, run))) in hub_rows.iter().zip(&all).enumerate() {
        let t = run.t();
        panels[0].curves.push(Curve::new(t, d, name.clone(), k));
        panels[1].curves.push(Curve::new(t, v, name.clone(), k));
        for (p, j) in panels.iter_mut().skip(2).zip([1, 3, 4, CUT_TETHER]) {
            p.curves.push(Curve::new(
                t,
                run.col(&format!("alpha_deg_{j}")),
                name.clone(),
                k,
            ));
        }
        sources.push(run.record.dir.join("timeseries.csv"));
    }
    let title = "Case E's 160 m sail losing tether 2: the hub's recoil and the other tethers";
    render_panels(&file, (1400, 1150), title, (3, 2), &panels)?;
    let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_of_the_section_is_a_valid_case() {
        let runs = runs();
        assert_eq!(runs.len(), 2 + 1 + CUTS.len());
        for (name, c) in &runs {
            case::validate(c).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn the_cut_runs_differ_from_the_intact_sail_only_by_their_cut() {
        let runs = runs();
        let intact = &runs.iter().find(|(n, _)| n == UNCUT).expect("intact").1;
        assert!(intact.cuts.is_empty());
        assert_eq!(intact.deployment.speed_mps, 0.0);
        for (name, _, _) in CUTS {
            let mut c = runs.iter().find(|(n, _)| n == name).expect(name).1.clone();
            assert_eq!(c.cuts.len(), 1, "{name}");
            c.cuts.clear();
            c.name = intact.name.clone();
            c.description = intact.description.clone();
            assert_eq!(case::to_toml(&c), case::to_toml(intact), "{name}");
        }
    }
}
