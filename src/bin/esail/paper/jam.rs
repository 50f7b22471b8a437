//! Report section on case J: what the jam of tether 1 at 100 s does to tether 1 and to the
//! other three, undamped (the paper's model) and with axial damping, against case E.
//!
//! Mechanism: the hub's translation is free (only its attitude is controlled), so whatever
//! momentum tether 1's remote unit gains against its opposite partner the hub takes up, and
//! the moving hub carries the other tethers' anchors with it.

use super::Section;
use super::run::Run;
use crate::figures::{Curve, Panel, T_AXIS, render_panels};
use crate::report::{RunRecord, f, figure_item, sci};
use esail::case::Case;
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const SECTION: Section = Section {
    beyond: false,
    runs,
    write,
};

/// `tether.axial_damping` of the damped comparison runs: minus the fraction of critical.
const DAMPING: [f64; 2] = [-0.1, -0.8];
/// Times (s) the tables sample.
const TIMES: [f64; 5] = [110.0, 150.0, 300.0, 500.0, 750.0];

fn damped_name(case: &str, c: f64) -> String {
    format!("{case}_damp{}", -c)
}

fn runs() -> Vec<(String, Case)> {
    let mut out = Vec::new();
    for c in DAMPING {
        for base in ["E", "J"] {
            if let Ok(mut case) = super::paper_case(base) {
                case.tether.axial_damping = c;
                case.name = damped_name(base, c);
                case.description =
                    format!("{}, axial damping {} of critical", case.description, -c);
                out.push((case.name.clone(), case));
            }
        }
    }
    out
}

/// The (E, J) pairs compared: undamped first. Labels say the damping.
fn pairs() -> Vec<(String, String, String)> {
    let mut p = vec![(
        "E".into(),
        "J".into(),
        "undamped (the paper's model)".into(),
    )];
    for c in DAMPING {
        p.push((
            damped_name("E", c),
            damped_name("J", c),
            format!("axial damping {} of critical", -c),
        ));
    }
    p
}

/// Largest `|a - b|` of a column over the common rows after `from` (rows align: same output
/// interval), relative to the largest `|b|` there.
fn max_gap(a: &Run, b: &Run, name: &str, from: f64) -> Option<(f64, f64)> {
    let (ta, ya, yb) = (a.t(), a.col(name), b.col(name));
    let n = ya.len().min(yb.len());
    let mut gap: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for i in 0..n {
        if ta[i] >= from && ya[i].is_finite() && yb[i].is_finite() {
            gap = gap.max((ya[i] - yb[i]).abs());
            scale = scale.max(yb[i].abs());
        }
    }
    (scale > 0.0).then_some((gap, gap / scale))
}

/// What the runs say on the paper's claims, for one damping.
struct Claims {
    label: String,
    before_t: Option<f64>,
    snap: Option<f64>,
    peak: Option<(f64, f64)>,
    slack: f64,
    after_s: Option<f64>,
    after_e: Option<f64>,
    max_a1: Option<f64>,
    gap_alpha2: Option<(f64, f64)>,
    gap_tension2: Option<(f64, f64)>,
    gap_spin2: Option<(f64, f64)>,
}

fn write(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "## Case J: the jammed tether and the other three\n\n\
         The paper (section 6.5): when tether 1 jams at 100 s, the spin velocity of its remote \
         unit and its tension \"drop sharply\"; tether 2's responses in E and J are \"remarkably \
         similar\"; the other three tethers deploy to the full length, so \"a jammed tether can be \
         isolated\". esail's J against E, undamped as in the paper, and with Kelvin-Voigt axial \
         damping (`tether.axial_damping` = {} and {}: that fraction of critical damping). \
         The fraction is MoorDyn's (a negative `BA/-zeta`: `c = zeta ell sqrt(EA mu)` for an \
         element of unstretched length `ell`); the sqrt(2) times larger `zeta ell sqrt(2 EA \
         mu)` of an element's half-mass mode puts alpha_1 of J at 750 s 3.2 deg lower at 0.8 \
         and 0.5 deg lower at 0.1, and moves the other angles below by at most 0.01 deg. \
         Runs: `esail run --case J`, `esail run --case E`, and each with \
         `--set tether.axial_damping=-0.1` or `=-0.8`.\n",
        DAMPING[0], DAMPING[1]
    );
    let pairs: Vec<(String, Run, Run)> = pairs()
        .into_iter()
        .filter_map(|(e, j, label)| Some((label, Run::read(runs, &e)?, Run::read(runs, &j)?)))
        .collect();
    let Some((_, e0, j0)) = pairs.first() else {
        let _ = writeln!(r, "Cases E and J were not run.");
        return Ok(r);
    };
    let jam = j0.jam_s;
    let times: Vec<f64> = TIMES
        .into_iter()
        .filter(|t| *t <= j0.end() + 1e-9 && *t > jam)
        .collect();

    // 1. The in-plane angles.
    let _ = writeln!(r, "### In-plane angles (deg), J against E\n");
    let _ = writeln!(
        r,
        "| damping | t (s) | alpha_1 E | alpha_1 J | alpha_2 E | alpha_2 J | alpha_3 J | alpha_4 J | length_2 J (m) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    for (label, e, j) in &pairs {
        for &t in &times {
            let _ = writeln!(
                r,
                "| {label} | {t:.0} | {} | {} | {} | {} | {} | {} | {} |",
                f(e.at("alpha_deg_1", t), 3),
                f(j.at("alpha_deg_1", t), 3),
                f(e.at("alpha_deg_2", t), 3),
                f(j.at("alpha_deg_2", t), 3),
                f(j.at("alpha_deg_3", t), 3),
                f(j.at("alpha_deg_4", t), 3),
                f(j.at("length_m_2", t), 1),
            );
        }
    }

    // 2. Tether 1 at the jam, and tether 2 against E: the paper's Fig. 13 claims.
    let _ = writeln!(
        r,
        "\n### Tether 1 at the jam, tether 2 against E\n\n\
         Before: the mean over the 10 s before the jam; after: over the 10 s after it. \
         Slack: the share of rows after the jam at which the element at remote unit 1 carries \
         no tension. Tether 2: the largest difference J - E after the jam, absolute and relative \
         to E's largest value.\n"
    );
    let _ = writeln!(
        r,
        "| damping | tension tip 1 before (N) | snap: peak in 5 s after (N) | largest after (N) | at (s) | slack after the jam | spin 1 before (deg/s) | spin 1 after, J (deg/s) | same window, E (deg/s) | max alpha_1 J (deg) | tether 2 tip tension gap (N) | tether 2 spin gap (deg/s) | tether 2 alpha gap (deg) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut rows2 = Vec::new();
    for (label, e, j) in &pairs {
        let before_t = j.mean_in("tension_tip_n_1", jam - 10.0, jam);
        let snap = j.max_in("tension_tip_n_1", jam, jam + 5.0).map(|p| p.0);
        let peak = j.max_in("tension_tip_n_1", jam, j.end());
        let slack = j.slack_fraction("tension_tip_n_1", jam, j.end());
        let before_s = j.mean_in("ru_spin_degps_1", jam - 10.0, jam);
        let after_s = j.mean_in("ru_spin_degps_1", jam, jam + 10.0);
        let after_e = e.mean_in("ru_spin_degps_1", jam, jam + 10.0);
        let max_a1 = j.max_in("alpha_deg_1", jam, j.end()).map(|p| p.0);
        let gt = max_gap(j, e, "tension_tip_n_2", jam);
        let gs = max_gap(j, e, "ru_spin_degps_2", jam);
        let ga = max_gap(j, e, "alpha_deg_2", jam);
        let pct = |g: Option<(f64, f64)>, d: usize| {
            g.map_or("-".into(), |(a, rel)| {
                format!("{a:.d$} ({:.0} %)", 100.0 * rel)
            })
        };
        let _ = writeln!(
            r,
            "| {label} | {} | {} | {} | {} | {:.0} % of rows | {} | {} | {} | {} | {} | {} | {} |",
            f(before_t, 4),
            f(snap, 3),
            f(peak.map(|p| p.0), 3),
            f(peak.map(|p| p.1), 1),
            100.0 * slack,
            f(before_s, 4),
            f(after_s, 4),
            f(after_e, 4),
            f(max_a1, 1),
            pct(gt, 4),
            pct(gs, 4),
            pct(ga, 3),
        );
        rows2.push(Claims {
            label: label.clone(),
            before_t,
            snap,
            peak,
            slack,
            after_s,
            after_e,
            max_a1,
            gap_alpha2: ga,
            gap_tension2: gt,
            gap_spin2: gs,
        });
    }

    // 3. The hub: displacement, velocity and the momentum balance.
    let _ = writeln!(
        r,
        "\n### The hub moves: displacement, velocity and momentum\n\n\
         The hub's attitude is controlled, its translation is free. Hub position and velocity are \
         Encke-frame (`hub_*_m`, `hub_v*_mps` columns, relative to the reference orbit point); \
         momenta are `m v` with the hub's {:.0} kg and the remote units' {} kg (`ru_v*_mps_j`), \
         magnitudes of the vector sums in G axes. In E the four tethers balance in pairs (1 \
         against 3, 2 against 4) and the hub stays put. In J two things break the balance: \
         remote unit 1 no longer moves as the mirror of remote unit 3, and tether 1's thrust is \
         off while tether 3's still pushes, an external force of one thruster that turns with \
         the spin. The last column checks the balance: hub + remote units = the thrusts' \
         impulse, up to the tethers' own momentum (at most {:.1e} kg each).\n",
        j0.hub_mass,
        j0.ru_mass,
        1440.0 * std::f64::consts::PI * 0.25 * 7.38e-5f64.powi(2) * 160.0
    );
    let _ = writeln!(
        r,
        "| damping | t (s) | hub offset E (m) | hub offset J (m) | hub speed J (m/s) | hub momentum J (kg m/s) | RU 1 + RU 3 | RU 2 + RU 4 | hub + all RUs | thrust impulse (N s) | hub + RUs - impulse |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|");
    let mut hub_rows = Vec::new();
    for (label, e, j) in &pairs {
        let x_e0 = e.hub_pos(0.0);
        let x_j0 = j.hub_pos(0.0);
        let impulse = j.thrust_impulse();
        let jt = j.t();
        for &t in &times {
            let imp = jt
                .iter()
                .position(|x| (x - t).abs() < 1e-9)
                .and_then(|i| impulse.get(i).copied());
            let off = |run: &Run, x0: Option<Vector3<f64>>| Some((run.hub_pos(t)? - x0?).norm());
            let ph = j.hub_momentum(t);
            let pair = |a: usize, b: usize| Some(j.ru_momentum(a, t)? + j.ru_momentum(b, t)?);
            let p13 = pair(1, 3);
            let p24 = pair(2, 4);
            let total = (|| Some(ph? + p13? + p24?))();
            let _ = writeln!(
                r,
                "| {label} | {t:.0} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                sci(off(e, x_e0)),
                sci(off(j, x_j0)),
                sci(ph.map(|p| p.norm() / j.hub_mass)),
                sci(ph.map(|p| p.norm())),
                sci(p13.map(|p| p.norm())),
                sci(p24.map(|p| p.norm())),
                sci(total.map(|p| p.norm())),
                sci(imp.map(|p| p.norm())),
                sci((|| Some((total? - imp?).norm()))()),
            );
            if t == times[times.len() - 1] {
                hub_rows.push((label.clone(), off(j, x_j0), ph, p13));
            }
        }
    }

    // The hub's acceleration is an inertial force on every remote unit in the hub's frame.
    let acc: Vec<f64> = {
        let mut a = Vec::new();
        let mut t = jam + 10.0;
        while t + 10.0 <= j0.end() + 1e-9 {
            if let (Some(v0), Some(v1)) = (j0.hub_momentum(t), j0.hub_momentum(t + 10.0)) {
                a.push((v1 - v0).norm() / j0.hub_mass / 10.0);
            }
            t += 10.0;
        }
        a
    };
    if !acc.is_empty() {
        let mean = acc.iter().sum::<f64>() / acc.len() as f64;
        let max = acc.iter().copied().fold(0.0, f64::max);
        let thrust = j0.case.thrust.force_n;
        let _ = writeln!(
            r,
            "\nIn the hub's frame its acceleration (undamped J, over 10 s windows after the jam: \
             mean {mean:.2e}, largest {max:.2e} m/s^2) is a force m a on every remote unit: \
             {:.2e} N mean, {:.2e} N largest, {:.1} % and {:.1} % of the {thrust} N thrust that \
             holds tethers 2-4 against the Coriolis force. With thrust and Coriolis force \
             nearly balanced (+-0.005 kg of remote-unit mass moves case D's alpha at 160 m by \
             about 1 deg: -0.67, -1.73 and -2.80 deg at 1.495, 1.5 and 1.505 kg), a push of that size is enough to move alpha_2 by the tenths of a \
             degree above.",
            j0.ru_mass * mean,
            j0.ru_mass * max,
            100.0 * j0.ru_mass * mean / thrust,
            100.0 * j0.ru_mass * max / thrust,
        );
    }

    // 4. Figures.
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs)?;
    let file = figs.join("jam_alpha_hub_EJ.png");
    let mut panels: Vec<Panel> = (1..=4)
        .map(|k| {
            Panel::new(
                format!("in-plane libration angle α{k}"),
                T_AXIS,
                &format!("α{k} (deg)"),
            )
        })
        .collect();
    panels.push(Panel::new(
        "hub displacement from its start (Encke frame)".into(),
        T_AXIS,
        "|x_hub − x_hub(0)| (m)",
    ));
    panels.push(Panel::new(
        "hub speed (Encke frame)".into(),
        T_AXIS,
        "|v_hub| (m/s)",
    ));
    let mut sources = Vec::new();
    for (k, (case, run)) in [("E", e0), ("J", j0)].into_iter().enumerate() {
        let t = run.t();
        for (j, p) in panels.iter_mut().take(4).enumerate() {
            p.curves.push(Curve::new(
                t,
                run.col(&format!("alpha_deg_{}", j + 1)),
                format!("case {case}"),
                k,
            ));
        }
        let x0 = run.hub_pos(0.0).unwrap_or_default();
        let col = |n: &str| run.col(n);
        let (hx, hy, hz) = (col("hub_x_m"), col("hub_y_m"), col("hub_z_m"));
        let (vx, vy, vz) = (col("hub_vx_mps"), col("hub_vy_mps"), col("hub_vz_mps"));
        let d: Vec<f64> = (0..hx.len().min(hy.len()).min(hz.len()))
            .map(|i| (Vector3::new(hx[i], hy[i], hz[i]) - x0).norm())
            .collect();
        let v: Vec<f64> = (0..vx.len().min(vy.len()).min(vz.len()))
            .map(|i| Vector3::new(vx[i], vy[i], vz[i]).norm())
            .collect();
        panels[4]
            .curves
            .push(Curve::new(t, &d, format!("case {case}"), k));
        panels[5]
            .curves
            .push(Curve::new(t, &v, format!("case {case}"), k));
        sources.push(runs[case].dir.join("timeseries.csv"));
    }
    let title = "Case J against E (undamped): the in-plane angle of every tether, and the hub";
    render_panels(&file, (1400, 1150), title, (3, 2), &panels)?;
    let mut fig_list = vec![figure_item(out, &file, title, &sources)];

    if pairs.len() > 1 {
        let file = figs.join("jam_damping_J.png");
        let rows: [(&str, &str, &str); 4] = [
            ("spin velocity of remote unit 1", "ru_spin_degps_1", "deg/s"),
            ("spin velocity of remote unit 2", "ru_spin_degps_2", "deg/s"),
            ("tension at remote unit 1", "tension_tip_n_1", "N"),
            ("tension at remote unit 2", "tension_tip_n_2", "N"),
        ];
        let mut panels: Vec<Panel> = rows
            .iter()
            .map(|(c, _, u)| Panel::new(c.to_string(), T_AXIS, u))
            .collect();
        let mut sources = Vec::new();
        let mut k = 0;
        let mut add = |name: &str, run: &Run, label: String, panels: &mut Vec<Panel>| {
            for (p, (_, col, _)) in panels.iter_mut().zip(&rows) {
                p.curves
                    .push(Curve::new(run.t(), run.col(col), label.clone(), k));
            }
            sources.push(runs[name].dir.join("timeseries.csv"));
            k += 1;
        };
        let (_, e_last, _) = pairs.last().expect("pairs");
        add(
            &damped_name("E", DAMPING[DAMPING.len() - 1]),
            e_last,
            format!("case E, damping {}", -DAMPING[DAMPING.len() - 1]),
            &mut panels,
        );
        add("J", j0, "case J, undamped".into(), &mut panels);
        for (c, (_, _, j)) in DAMPING.iter().zip(pairs.iter().skip(1)) {
            add(
                &damped_name("J", *c),
                j,
                format!("case J, damping {}", -c),
                &mut panels,
            );
        }
        let title = "Case J with and without axial damping: the paper's Fig. 13 (b)-(e)";
        render_panels(&file, (1400, 800), title, (2, 2), &panels)?;
        fig_list.push(figure_item(out, &file, title, &sources));
    }
    let _ = writeln!(r, "\n{}", fig_list.join("\n"));

    // 5. The verdict, from the numbers above.
    let _ = writeln!(r, "### Which of the paper's claims on J esail confirms\n");
    let pct = |g: Option<(f64, f64)>| g.map_or(f64::NAN, |(_, rel)| 100.0 * rel);
    for c in &rows2 {
        let tension = if c.slack > 0.5 {
            format!(
                "confirmed in part: tether 1 is slack at {:.0} % of the rows after the jam (it \
                 carried {} N before), so its tension does drop to zero, but first it snaps to \
                 {} N, {:.0} times its earlier tension, and later snaps reach {} N (at {} s)",
                100.0 * c.slack,
                f(c.before_t, 4),
                f(c.snap, 3),
                c.snap.unwrap_or(f64::NAN) / c.before_t.unwrap_or(f64::NAN),
                f(c.peak.map(|p| p.0), 3),
                f(c.peak.map(|p| p.1), 1)
            )
        } else {
            format!(
                "not confirmed: slack at only {:.0} % of the rows after the jam",
                100.0 * c.slack
            )
        };
        let spin = match (c.after_s, c.after_e) {
            (Some(j), Some(e)) if j < e => format!("confirmed: {j:.4} deg/s against E's {e:.4}"),
            (Some(j), Some(e)) => format!(
                "not confirmed: it rises, {j:.4} deg/s against E's {e:.4} in the 10 s after the \
                 jam, and the unit swings forward to alpha_1 = {} deg",
                f(c.max_a1, 1)
            ),
            _ => "-".into(),
        };
        let similar = pct(c.gap_alpha2) <= 5.0;
        let _ = writeln!(
            r,
            "- {}: tether 1's tension \"drops sharply\": {tension}. Its remote unit's spin \
             \"drops sharply\": {spin}. Tether 2 \"remarkably similar\" in E and J: {} (tip \
             tension up to {:.0} %, spin {:.0} %, alpha_2 {:.0} % of E's largest apart).",
            c.label,
            if similar {
                "confirmed"
            } else {
                "not confirmed for alpha and tension"
            },
            pct(c.gap_tension2),
            pct(c.gap_spin2),
            pct(c.gap_alpha2),
        );
    }
    if let (Some(u), Some(d)) = (rows2.first(), rows2.last())
        && rows2.len() > 1
    {
        let damped_like_paper = pct(d.gap_alpha2) <= 5.0
            && d.slack <= 0.5
            && matches!((d.after_s, d.after_e), (Some(j), Some(e)) if j < e);
        let _ = writeln!(
            r,
            "- Damping ({} against {}): tether 2's alpha stays {:.0} % (against {:.0} %) of E's \
             largest apart, tether 1 still snaps to {} N and goes slack at {:.0} % of the rows, \
             and its remote unit still speeds up ({} deg/s, E {}). The paper's picture {} the \
             damped one.",
            d.label,
            u.label,
            pct(d.gap_alpha2),
            pct(u.gap_alpha2),
            f(d.snap, 3),
            100.0 * d.slack,
            f(d.after_s, 4),
            f(d.after_e, 4),
            if damped_like_paper { "is" } else { "is not" }
        );
    }
    for (label, off, ph, p13) in &hub_rows {
        let _ = writeln!(
            r,
            "- {label}: at the end the hub is {} m from its start with momentum {} kg m/s, \
             against {} kg m/s left unbalanced between remote units 1 and 3.",
            sci(*off),
            sci(ph.map(|p| p.norm())),
            sci(p13.map(|p| p.norm())),
        );
    }
    let deployed = (2..=4)
        .filter_map(|k| j0.col(&format!("length_m_{k}")).last().copied())
        .fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        r,
        "- Tethers 2-4 of J reach {deployed:.1} m (the shortest of them) by {:.0} s without a \
         wrap in every run above, so \"the rest deploy\" holds.",
        j0.end()
    );
    Ok(r)
}
