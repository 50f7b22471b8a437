//! Report section "The E-sail under the solar wind" (`esail paper --beyond`): the sail pushed
//! along its tethers by the solar wind instead of its thrusters (ESAIL.md), each result beside
//! a formula derived here.
//!
//! - **Thrust against the sail angle.** A rigid flat sail of `N` straight tethers of length
//!   `L` in a plane of normal `n`, at one voltage, feels `F = (sigma N L / 2)(u_hat + (u_hat.n)
//!   n)` (the sum of `sigma L (u_hat - (u_hat.e_j) e_j)` with `sum_j e_j e_j^T = (N / 2)(I - n
//!   n^T)`): `|F| = (sigma N L / 2) sqrt(1 + 3 cos^2 delta)` at `theta = acos((1 + cos^2 delta) /
//!   sqrt(1 + 3 cos^2 delta))` from the Sun line, `delta` the sail angle.
//! - **Coning.** [`equilibrium::coning`]: the statics of a spinning tether in the frame that
//!   spins and accelerates with the sail.
//! - **Deployment with the wind on.** `esail-deploy-2km` beside `deploy-2km`.
//! - **Modulation.** A harmonic modulation `g_j = g0 + a cos(zeta_j - phi)` of a straight
//!   Sun-facing sail gives the torque `M = C' u V a (N / 2)(R L + L^2 / 2) s_hat(phi) x u_hat`
//!   about the hub (`C' = k sqrt(eps0 m_p n)`, `s_hat(phi)` the spin-plane direction at phase
//!   `phi`, `R` the anchor radius): the cosines of evenly spread phases sum `(V g_j - V_w) e_j`
//!   to `V a (N / 2) s_hat(phi)`, so the torque is the same at every spin phase.

use super::Section;
use super::run::Run;
use crate::figures::{Curve, Panel, T_AXIS, render_panels};
use crate::report::{RunRecord, figure_item};
use esail::case::{self, Case, Modulation};
use esail::force::esail::{EPS0, PROTON_MASS};
use esail::force::gravity::AU_M;
use esail::tether::equilibrium::{self, SpinningTether};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const SECTION: Section = Section {
    beyond: true,
    runs,
    write,
};

/// Sail angles (deg) of the thrust study: up to 89 (edge-on, 90, is refused: the hub's Euler
/// angles reach their singularity there).
const ANGLES: [f64; 7] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 89.0];
/// Spin rates (deg/s) and voltages (kV) of the coning study.
const SPINS: [f64; 3] = [1.0, 2.0, 4.0];
const KILOVOLTS: [f64; 3] = [10.0, 20.0, 40.0];
/// The coning runs ramp the force in over this time, then average over as long again.
const CONE_RAMP_S: f64 = 1000.0;
/// The modulation run: `g0`, `a`, `phi` (deg).
const MODULATION: (f64, f64, f64) = (0.5, 0.4, 0.0);

fn angle_name(deg: f64) -> String {
    format!("esail_angle_{deg:.0}")
}

fn cone_name(spin: f64, kv: f64) -> String {
    format!("esail_cone_{spin:.0}dps_{kv:.0}kV")
}

const DEPLOY: &str = "esail-deploy-2km";
const DEPLOY_DRY: &str = "deploy-2km";
const MODULATED: &str = "esail_modulated";

fn runs() -> Vec<(String, Case)> {
    let Ok(base) = case::builtin("esail-160m") else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for deg in ANGLES {
        // One spin period (750 s at 0.48 deg/s), adaptive: the mean over a turn.
        let mut c = base.clone();
        c.spin.sail_angle_deg = Some(deg);
        c.integrator.step = "adaptive".into();
        c.integrator.dt_max_s = 1.0;
        c.output.interval_s = 5.0;
        out.push((angle_name(deg), c));
    }
    for spin in SPINS {
        for kv in KILOVOLTS {
            out.push((cone_name(spin, kv), cone_case(&base, spin, kv * 1e3)));
        }
    }
    if let Ok(mut c) = case::builtin(DEPLOY) {
        c.output.geometry_interval_s = Some(100.0);
        out.push((DEPLOY.to_string(), c));
    }
    let mut c = base;
    c.spin.control = false;
    let (g0, a, phi) = MODULATION;
    c.esail.as_mut().expect("esail-160m has [esail]").modulation = Some(Modulation {
        law: Some("harmonic".into()),
        g0: Some(g0),
        amplitude: Some(a),
        phase_deg: Some(phi),
        ..Default::default()
    });
    c.output.interval_s = 5.0;
    out.push((MODULATED.to_string(), c));
    // Each run under its own name (the study files its records by the case's name).
    for (name, c) in &mut out {
        c.name = name.clone();
    }
    out
}

/// `esail-160m` spinning at `spin` deg/s, at `volts`, with the Sun line held still (a
/// vanishing solar gravitational parameter: the reference orbit does not turn, so a
/// Sun-facing sail stays Sun-facing), the force ramped in over [`CONE_RAMP_S`] (several
/// out-of-plane periods, which leaves a swing of a few per cent) and run as long again.
fn cone_case(base: &Case, spin: f64, volts: f64) -> Case {
    let mut c = base.clone();
    c.spin.rate_degps = [0.0, 0.0, spin];
    c.orbit.gravity = false;
    c.orbit.mu_sun_m3ps2 = 1.0;
    let e = c.esail.as_mut().expect("esail-160m has [esail]");
    e.voltage_v = Some(case::Voltage::All(volts));
    e.ramp_s = Some(CONE_RAMP_S);
    c.integrator.step = "adaptive".into();
    c.integrator.refresh = Some("cost".into());
    c.integrator.t_end_s = 2.0 * CONE_RAMP_S;
    c.integrator.dt_max_s = 1.0;
    c.output.interval_s = 1.0;
    c
}

/// The coning (rad) of the sail of `c` spinning at `omega` (rad/s) under a total E-sail force
/// `force` (N) across its spin plane: [`coning`](esail::tether::equilibrium::coning) at
/// `sigma = F / (N L)` and the whole sail's acceleration `a = F / M`.
fn coning(c: &Case, omega: f64, force: f64) -> f64 {
    let t = &c.tether;
    let mu = t.density_kgpm3 * std::f64::consts::PI / 4.0 * t.diameter_m.powi(2);
    let n = t.count as f64;
    let tether = SpinningTether {
        omega,
        mu,
        tip_mass: t.remote_unit_mass_kg,
        anchor_radius: t.anchors_m[0][0].hypot(t.anchors_m[0][1]),
        length: t.initial_length_m,
    };
    let mass = c.hub.mass_kg + n * (t.remote_unit_mass_kg + mu * t.initial_length_m);
    equilibrium::coning(&tether, force / (n * t.initial_length_m), force / mass)
}

/// The rigid flat sail's thrust against the sail angle `delta` (rad): `|F|` over `sigma N L`
/// and its angle from the Sun line (rad).
fn rigid(delta: f64) -> (f64, f64) {
    let c2 = delta.cos().powi(2);
    let root = (1.0 + 3.0 * c2).sqrt();
    (root / 2.0, ((1.0 + c2) / root).min(1.0).acos())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

fn write(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::from(
        "## The E-sail under the solar wind\n\n\
         A real E-sail is pushed along every metre of every tether: its positive voltage \
         deflects the solar wind's protons, and the force per length is perpendicular to the \
         tether, `C (w - (w.e) e)` with `C = K max(0, V - V_w) sqrt(eps0 m_p n)` (Janhunen's \
         law, `K = 0.18`; docs/model.md, \"The E-sail force\"). These runs push the paper's \
         sail with it, thrusters off: `esail-160m` (four 160 m tethers, 20 kV, 73 uN a tether \
         at 1 AU) and the 2 km deployment. Each result stands beside a formula derived here, \
         stated in words.\n",
    );
    std::fs::create_dir_all(out.join("figures"))?;
    thrust_study(&mut r, runs, out)?;
    cone_study(&mut r, runs, out)?;
    deploy_study(&mut r, runs, out)?;
    modulation_study(&mut r, runs, out)?;
    Ok(r)
}

fn missing(r: &mut String, name: &str) {
    let _ = writeln!(
        r,
        "\nThe run `{name}` is not in this study (it runs with `esail paper --beyond`).\n"
    );
}

/// The mean over a run's rows from `from` on of a vector column triple.
fn mean_vec(run: &Run, prefix: &str, unit: &str, from: f64) -> Option<Vector3<f64>> {
    let c = |a: &str| run.mean_in(&format!("{prefix}_{a}_{unit}"), from, f64::INFINITY);
    Some(Vector3::new(c("x")?, c("y")?, c("z")?))
}

fn thrust_study(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "\n### Thrust against the sail angle\n\n\
         The spin axis is inclined from the Sun line by the sail angle `delta` \
         (`spin.sail_angle_deg`, towards the orbital motion) and held there by the hub's \
         controller. **Formula.** A rigid flat sail of `N` straight tethers of length `L` at one \
         voltage feels, summed over its tethers, `F = (sigma N L / 2)(u_hat + (u_hat.n) n)`, \
         `n` the spin axis and `sigma` the force per length on a tether across the wind: in \
         words, the along-wind part of the wind pushes the whole sail, and the part across the \
         spin axis only the tethers it crosses, half of them on average. So `|F| / (sigma N L) = \
         sqrt(1 + 3 cos^2 delta) / 2`, and the thrust leans `theta = acos((1 + cos^2 delta) / \
         sqrt(1 + 3 cos^2 delta))` off the Sun line, about half the sail angle (Janhunen's \
         rule). `sigma L` is taken from the Sun-facing run's first row, where the sail is \
         straight. Each run lasts one spin (750 s, adaptive); the table gives the mean force \
         over its rows. Reproduce one: `esail run --case esail-tilted --set \
         spin.sail_angle_deg=60`.\n"
    );
    let Some(flat) = Run::read(runs, &angle_name(0.0)) else {
        missing(r, &angle_name(0.0));
        return Ok(());
    };
    // sigma L of one tether: tether 1's force on the straight Sun-facing sail at t = 0.
    let sigma_l = flat
        .col("esail_force_n_1")
        .first()
        .copied()
        .unwrap_or(f64::NAN);
    let n = flat.case.tether.count as f64;
    let _ = writeln!(
        r,
        "| sail angle (deg) | \\|F\\| (uN) | rigid \\|F\\| (uN) | difference | thrust angle (deg) \
         | rigid (deg) | sun angle, mean (deg) |\n|---|---|---|---|---|---|---|"
    );
    let (mut xs, mut mag, mut mag_rigid, mut ang, mut ang_rigid) =
        (vec![], vec![], vec![], vec![], vec![]);
    for deg in ANGLES {
        let Some(run) = Run::read(runs, &angle_name(deg)) else {
            let _ = writeln!(r, "| {deg:.0} | (not run) | | | | | |");
            continue;
        };
        let (m_rigid, a_rigid) = rigid(deg.to_radians());
        let m_rigid = m_rigid * sigma_l * n;
        let (Some(f), Some(theta), Some(sun)) = (
            mean_vec(&run, "esail_force", "n", 0.0),
            run.mean_in("thrust_angle_deg", 0.0, f64::INFINITY),
            run.mean_in("sun_angle_deg", 0.0, f64::INFINITY),
        ) else {
            continue;
        };
        let _ = writeln!(
            r,
            "| {deg:.0} | {:.4} | {:.4} | {:+.2e} | {theta:.3} | {:.3} | {sun:.4} |",
            f.norm() * 1e6,
            m_rigid * 1e6,
            rel(f.norm(), m_rigid),
            a_rigid.to_degrees()
        );
        xs.push(deg);
        mag.push(f.norm() * 1e6);
        mag_rigid.push(m_rigid * 1e6);
        ang.push(theta);
        ang_rigid.push(a_rigid.to_degrees());
    }
    let _ = writeln!(
        r,
        "\nThe flexible sail keeps the rigid sail's thrust to the differences shown: its \
         tethers cone downwind (next section) and, inclined, swing in their plane, which \
         the rigid formula leaves out. At t = 0 the formula holds to round-off \
         (`tests/esail.rs`).\n"
    );
    let file = out.join("figures/esail_thrust_angle.png");
    let title = "E-sail thrust against the sail angle";
    let axis = "sail angle δ (deg)";
    let panels = [
        Panel::new("(a) thrust magnitude".into(), axis, "|F| (µN)")
            .with(Curve::new(&xs, &mag, "esail, mean over a spin".into(), 0))
            .with(Curve::new(&xs, &mag_rigid, "rigid flat sail".into(), 1)),
        Panel::new("(b) thrust angle from the Sun line".into(), axis, "θ (deg)")
            .with(Curve::new(&xs, &ang, "esail, mean over a spin".into(), 0))
            .with(Curve::new(&xs, &ang_rigid, "rigid flat sail".into(), 1))
            .with(Curve::new(
                &xs,
                &xs.iter().map(|d| d / 2.0).collect::<Vec<_>>(),
                "δ / 2".into(),
                2,
            )),
    ];
    render_panels(&file, (1400, 600), title, (1, 2), &panels)?;
    let sources: Vec<_> = ANGLES
        .iter()
        .filter_map(|d| runs.get(&angle_name(*d)))
        .map(|rec| rec.dir.join("timeseries.csv"))
        .collect();
    let _ = writeln!(r, "{}", figure_item(out, &file, title, &sources));
    Ok(())
}

fn cone_study(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "\n### Coning of a Sun-facing sail\n\n\
         The wind pushes every tether downwind and the spin holds it out: the sail cones. \
         **Statics.** In the frame that spins with the sail at `Omega` and accelerates with it \
         at `a = F / M` (the whole sail's force over its mass: the hub is pushed too, through \
         the anchors), a tether of line density `mu` anchored at radius `R` with its remote \
         unit `m` at `R + L` carries the centrifugal tension `T(s) = Omega^2 [m (R + L) + mu \
         ((R + L)^2 - s^2) / 2]` at radius `s`. Across the spin plane it feels the wind's \
         `sigma` less the inertial `mu a` per length, and `-m a` at its tip. Balancing the part \
         of the tether outboard of `s`: `T z' = (sigma - mu a)(R + L - s) - m a`; integrated \
         from the anchor, the remote unit lies `z` downwind and the chord cones by `beta = \
         atan(z / L)`. In words: the coning grows with the voltage and falls as the square of \
         the spin rate; the remote unit, pulled along by the tether, bends it back a little. \
         The runs hold the Sun line still, ramp the force in over {CONE_RAMP_S} s and average \
         `beta` of the four tethers over the next {CONE_RAMP_S} s. Reproduce one: \
         `esail run --case esail-160m --set spin.rate_degps=[0,0,2] --set orbit.gravity=false \
         --set orbit.mu_sun_m3ps2=1 --set esail.ramp_s=1000 --set integrator.t_end_s=2000 \
         --set integrator.step=\\\"adaptive\\\"`.\n"
    );
    let _ = writeln!(
        r,
        "| spin (deg/s) | voltage (kV) | beta, mean (deg) | swing (+- deg) | statics (deg) | \
         difference |\n|---|---|---|---|---|---|"
    );
    let mut panels = Vec::new();
    let mut sources = Vec::new();
    let mut by_voltage: Vec<(Vec<f64>, Vec<f64>)> = vec![(vec![], vec![]); KILOVOLTS.len()];
    for spin in SPINS {
        for (k, kv) in KILOVOLTS.iter().enumerate() {
            let name = cone_name(spin, *kv);
            let Some(run) = Run::read(runs, &name) else {
                let _ = writeln!(r, "| {spin} | {kv} | (not run) | | | |");
                continue;
            };
            sources.push(run.record.dir.join("timeseries.csv"));
            let (from, to) = (CONE_RAMP_S, f64::INFINITY);
            let n = run.case.tether.count;
            let means: Vec<f64> = (1..=n)
                .filter_map(|j| run.mean_in(&format!("beta_deg_{j}"), from, to))
                .collect();
            let beta = means.iter().sum::<f64>() / means.len().max(1) as f64;
            let swing = (1..=n)
                .filter_map(|j| run.max_in(&format!("beta_deg_{j}"), from, to))
                .map(|(m, _)| m - beta)
                .fold(0.0, f64::max);
            // The force over the same rows as beta: the ramp's end on.
            let force = mean_vec(&run, "esail_force", "n", from).map_or(f64::NAN, |f| f.norm());
            let expect = coning(&run.case, spin.to_radians(), force).to_degrees();
            let _ = writeln!(
                r,
                "| {spin} | {kv} | {beta:.5} | {swing:.5} | {expect:.5} | {:+.2e} |",
                rel(beta, expect)
            );
            by_voltage[k].0.push(spin);
            by_voltage[k].1.push(beta);
        }
    }
    let mut p = Panel::new(
        "(a) coning β against the spin rate".into(),
        "spin rate Ω (deg/s)",
        "β (deg)",
    )
    .log_y();
    for (k, kv) in KILOVOLTS.iter().enumerate() {
        p = p.with(Curve::new(
            &by_voltage[k].0,
            &by_voltage[k].1,
            format!("esail, {kv} kV"),
            k,
        ));
        // The statics on a fine grid, at the force the runs measured (it does not depend
        // on the spin): from the 2 deg/s run at this voltage.
        if let Some(run) = Run::read(runs, &cone_name(2.0, *kv)) {
            let force =
                mean_vec(&run, "esail_force", "n", CONE_RAMP_S).map_or(f64::NAN, |f| f.norm());
            let w: Vec<f64> = (0..=40).map(|i| 0.8 + 0.1 * i as f64).collect();
            let b: Vec<f64> = w
                .iter()
                .map(|s| coning(&run.case, s.to_radians(), force).to_degrees())
                .collect();
            p = p.with(Curve::new(&w, &b, format!("statics, {kv} kV"), k + 3));
        }
    }
    panels.push(p);
    if let Some(run) = Run::read(runs, &cone_name(2.0, 20.0)) {
        let t = run.t();
        let mut q = Panel::new(
            "(b) β of each tether, 2 deg/s, 20 kV".into(),
            T_AXIS,
            "β (deg)",
        );
        for j in 1..=run.case.tether.count {
            q = q.with(Curve::styled(
                t,
                run.col(&format!("beta_deg_{j}")),
                format!("tether {j}"),
                j - 1,
            ));
        }
        panels.push(q);
    }
    let file = out.join("figures/esail_coning.png");
    let title = "Coning of a Sun-facing E-sail";
    render_panels(&file, (1400, 600), title, (1, 2), &panels)?;
    let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    Ok(())
}

fn deploy_study(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "\n### The 2 km deployment with the wind on\n\n\
         `esail-deploy-2km` is `deploy-2km` (10 m to 2 km at 0.2 m/s under the libration law) \
         with the force on at 20 kV from the start, ramped in over the reel's own 600 s ramp. \
         The wind pushes across the spin plane, the libration law steers in it: does the law \
         still hold the tethers, and what shape does the sail take? The coning at the end is \
         set beside the statics above at the final length and force (the out-of-plane swing \
         is undamped and of the spin's period, 750 s, so the end value is a snapshot of it, \
         not its mean). Reproduce: `esail run --case esail-deploy-2km`.\n"
    );
    let Some(wet) = Run::read(runs, DEPLOY) else {
        missing(r, DEPLOY);
        return Ok(());
    };
    let dry = Run::read(runs, DEPLOY_DRY);
    let n = wet.case.tether.count;
    let max_of = |run: &Run, col: &str| {
        (1..=n)
            .filter_map(|j| run.max_in(&format!("{col}_{j}"), 0.0, f64::INFINITY))
            .map(|(m, _)| m)
            .fold(0.0, f64::max)
    };
    let _ = writeln!(r, "| | wind on | wind off (`deploy-2km`) |\n|---|---|---|");
    let dry_or = |f: &dyn Fn(&Run) -> String| dry.as_ref().map_or("(not run)".into(), f);
    let _ = writeln!(
        r,
        "| status | {} at {:.0} s | {} |",
        wet.record.summary.status,
        wet.record.summary.t_final_s,
        dry_or(&|d| format!(
            "{} at {:.0} s",
            d.record.summary.status, d.record.summary.t_final_s
        ))
    );
    let _ = writeln!(
        r,
        "| max \\|alpha\\| (deg), all tethers and rows | {:.4} | {} |",
        max_of(&wet, "alpha_deg"),
        dry_or(&|d| format!("{:.4}", max_of(d, "alpha_deg")))
    );
    let _ = writeln!(
        r,
        "| max \\|beta\\| (deg) | {:.4} | {} |",
        max_of(&wet, "beta_deg"),
        dry_or(&|d| format!("{:.4}", max_of(d, "beta_deg")))
    );
    let end = wet.end();
    let beta_end: f64 = (1..=n)
        .filter_map(|j| wet.at(&format!("beta_deg_{j}"), end))
        .sum::<f64>()
        / n as f64;
    let force_end = wet
        .vec_at("esail_force_", "_n", end)
        .map_or(f64::NAN, |f| f.norm());
    let mut c = wet.case.clone();
    c.tether.initial_length_m = wet.at("length_m_1", end).unwrap_or(f64::NAN);
    let statics = coning(&c, c.spin.rate_degps[2].to_radians(), force_end).to_degrees();
    let _ = writeln!(
        r,
        "| beta at the end, mean of the tethers (deg) | {beta_end:.4} | statics at {:.0} m and \
         {:.3} mN: {statics:.4} |",
        c.tether.initial_length_m,
        force_end * 1e3
    );
    let _ = writeln!(
        r,
        "| E-sail force at the end (mN) | {:.4} | |",
        force_end * 1e3
    );
    let t = wet.t();
    let per_tether = |run: &Run, col: &str, caption: &str, y: &str| {
        let mut p = Panel::new(caption.into(), T_AXIS, y);
        for j in 1..=n {
            p = p.with(Curve::styled(
                run.t(),
                run.col(&format!("{col}_{j}")),
                format!("tether {j}"),
                j - 1,
            ));
        }
        p
    };
    let mut panels = vec![
        per_tether(&wet, "alpha_deg", "(a) α, wind on", "α (deg)"),
        per_tether(&wet, "beta_deg", "(b) β, wind on", "β (deg)"),
    ];
    if let Some(d) = &dry {
        panels.push(per_tether(d, "alpha_deg", "(c) α, wind off", "α (deg)"));
    }
    let force: Vec<f64> = wet
        .col("esail_force_x_n")
        .iter()
        .zip(wet.col("esail_force_y_n"))
        .zip(wet.col("esail_force_z_n"))
        .map(|((x, y), z)| Vector3::new(*x, *y, *z).norm() * 1e3)
        .collect();
    panels.push(
        Panel::new("(d) E-sail force".into(), T_AXIS, "|F| (mN)").with(Curve::new(
            t,
            &force,
            "total".into(),
            0,
        )),
    );
    let file = out.join("figures/esail_deploy_2km.png");
    let title = "The 2 km deployment with the solar wind on";
    render_panels(&file, (1400, 1000), title, (2, 2), &panels)?;
    let mut sources = vec![wet.record.dir.join("timeseries.csv")];
    if let Some(d) = &dry {
        sources.push(d.record.dir.join("timeseries.csv"));
    }
    let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    Ok(())
}

fn modulation_study(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let (g0, a, phi) = MODULATION;
    let _ = writeln!(
        r,
        "\n### A harmonic modulation that tilts the spin plane\n\n\
         Each tether's voltage follows its spin phase, `V_j = V (g0 + a cos(zeta_j - phi))` \
         (`[esail.modulation]`, g0 = {g0}, a = {a}, phi = {phi} deg), with the hub's \
         controller off (`spin.control = false`), so that nothing but the wind turns the sail. \
         **Formula.** On a straight Sun-facing sail tether `j` feels `C' (V g_j - V_w) u` per \
         length along the Sun line (`C' = K sqrt(eps0 m_p n)`), at arm `R + s` along `e_j`; \
         the cosines of `N` evenly spread phases sum `(V g_j - V_w) e_j` to `V a (N / 2) \
         s_hat(phi)`, so the torque about the hub is `M = C' u V a (N / 2)(R L + L^2 / 2) \
         s_hat(phi) x u_hat`, the same at every spin phase: in words, the tethers on the \
         high-voltage side are pushed harder, and the sail turns about the spin-plane axis \
         at right angles to that side, steadily. The spin's angular momentum then tilts at \
         `M` per second. Reproduce: `esail run --case esail-160m --set spin.control=false \
         --set esail.modulation.law=\\\"harmonic\\\" --set esail.modulation.g0={g0} --set \
         esail.modulation.amplitude={a}`.\n"
    );
    let Some(run) = Run::read(runs, MODULATED) else {
        missing(r, MODULATED);
        return Ok(());
    };
    let c = &run.case;
    let tc = &c.tether;
    let n = tc.count as f64;
    let u = 400e3;
    let density = 7.3e6 * (AU_M / (c.orbit.radius_au * AU_M)).powi(2);
    let k = 0.18 * (EPS0 * PROTON_MASS * density).sqrt();
    let volts = case::Esail::VOLTAGE_V;
    let l = tc.initial_length_m;
    let arm = tc.anchors_m[0][0].hypot(tc.anchors_m[0][1]);
    // The Sun-facing sail's geometry at t = 0: the Sun line +X_g, the spin axis along it, phase
    // 0 along the spin axis x the orbit normal (-Y_g), phi turning it about the spin axis.
    let u_hat = Vector3::x();
    let s0 = u_hat.cross(&Vector3::z());
    let phi_r = phi.to_radians();
    let s_hat = s0 * phi_r.cos() + u_hat.cross(&s0) * phi_r.sin();
    let expect = s_hat.cross(&u_hat) * (k * u * volts * a * n / 2.0 * (arm * l + l * l / 2.0));
    let torque = mean_vec(&run, "esail_torque", "nm", 0.0).unwrap_or_default();
    let end = run.end();
    let l0 = run.vec_at("angular_momentum_", "_kgm2ps", 0.0);
    let l1 = run.vec_at("angular_momentum_", "_kgm2ps", end);
    let dl = match (l0, l1) {
        (Some(a), Some(b)) => b - a,
        _ => Vector3::repeat(f64::NAN),
    };
    let v = |x: Vector3<f64>| format!("({:.4e}, {:.4e}, {:.4e})", x.x, x.y, x.z);
    let _ = writeln!(r, "| | esail | formula |\n|---|---|---|");
    let _ = writeln!(
        r,
        "| torque about the centre of mass, mean of the rows (N m, G axes) | {} | {} |",
        v(torque),
        v(expect)
    );
    let _ = writeln!(
        r,
        "| difference, \\|M - M_formula\\| / \\|M_formula\\| | {:.2e} (at t = 0: below 1e-6, \
         `tests/esail.rs`) | |",
        (torque - expect).norm() / expect.norm()
    );
    let _ = writeln!(
        r,
        "| change of angular momentum over {end:.0} s (kg m^2/s) | {} | {} (M t) |",
        v(dl),
        v(expect * end)
    );
    let spin_l = l0.map_or(f64::NAN, |l| l.norm());
    let _ = writeln!(
        r,
        "| tilt of the angular momentum over {end:.0} s (deg) | {:.4} | {:.4} |",
        l1.zip(l0)
            .map_or(f64::NAN, |(b, a)| b.angle(&a).to_degrees()),
        (expect.norm() * end / spin_l).atan().to_degrees()
    );
    let t = run.t();
    let mut panels = Vec::new();
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let formula = vec![expect[i]; t.len()];
        panels.push(
            Panel::new(
                format!("({}) torque, {axis}", ["a", "b", "c"][i]),
                T_AXIS,
                "M (N m)",
            )
            .with(Curve::new(
                t,
                run.col(&format!("esail_torque_{axis}_nm")),
                "esail".into(),
                0,
            ))
            .with(Curve::new(t, &formula, "formula".into(), 1)),
        );
    }
    let file = out.join("figures/esail_modulation.png");
    let title = "The torque of a harmonic voltage modulation";
    render_panels(&file, (1400, 500), title, (1, 3), &panels)?;
    let _ = writeln!(
        r,
        "\n{}",
        figure_item(out, &file, title, &[run.record.dir.join("timeseries.csv")])
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rigid_sail_s_thrust_is_half_the_sail_angle_s_lean_for_small_angles() {
        // Sun-facing: sigma N L along the Sun line; edge-on: half of it, along the Sun line.
        assert_eq!(rigid(0.0), (1.0, 0.0));
        let (m, a) = rigid(std::f64::consts::FRAC_PI_2);
        assert!((m - 0.5).abs() < 1e-15 && a.abs() < 1e-7);
        // 35 deg: 15.70 deg (esail-tilted).
        let a = rigid(35f64.to_radians()).1.to_degrees();
        assert!((a - 15.70).abs() < 0.005, "{a}");
        let small = 1e-3;
        assert!((rigid(small).1 / small - 0.5).abs() < 1e-3);
    }

    #[test]
    fn every_run_of_the_section_is_a_valid_case() {
        for (name, c) in runs() {
            case::validate(&c).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}
