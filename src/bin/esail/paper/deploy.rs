//! Report sections on the two controlled deployments beyond the paper: four tethers from
//! 10 m to 2 km (`deploy-2km`, a minute: in every `esail paper`) and to 20 km, the length
//! of a real E-sail's tethers (`deploy-20km`, long: only with `--beyond`).
//!
//! Each is checked against the relative equilibrium it should hold: a radial tether
//! (`alpha = 0`), the Coriolis thrust `2 Omega [m r_dot + mu L (v/6 + r_dot/3)]` while it
//! deploys (thrust.rs) and, at the end, the centrifugal tension at the anchor
//! `m Omega^2 (R + L (1 + eps)) + mu Omega^2 ((R + L)^2 - R^2) / 2`. The strain `eps = T / EA`
//! matters at 20 km (0.7 %): it lengthens the radius, and because it grows in proportion to
//! `L` the chord grows at `r_dot = v (1 + 2 eps)`.

use super::Section;
use super::run::Run;
use crate::figures::{Curve, Panel, T_AXIS, render_panels};
use crate::report::{RunRecord, figure_item};
use esail::case::{self, Case};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const SECTION_2KM: Section = Section {
    beyond: false,
    runs: runs_2km,
    write: write_2km,
};

pub const SECTION_20KM: Section = Section {
    beyond: true,
    runs: runs_20km,
    write: write_20km,
};

const NAME_2KM: &str = "deploy-2km";
const NAME_20KM: &str = "deploy-20km";

/// The built-in case as it is, with geometry snapshots this far apart (the study's default
/// of 10 s would write 100 MB of snapshots for the 20 km run).
fn built_in(name: &str, geometry_s: f64) -> Vec<(String, Case)> {
    case::builtin(name)
        .map(|mut c| {
            c.output.geometry_interval_s = Some(geometry_s);
            vec![(name.to_string(), c)]
        })
        .unwrap_or_default()
}

fn runs_2km() -> Vec<(String, Case)> {
    built_in(NAME_2KM, 100.0)
}

fn runs_20km() -> Vec<(String, Case)> {
    built_in(NAME_20KM, 1000.0)
}

fn write_2km(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::from(
        "## Controlled deployment to 2 km\n\n\
         The paper's conclusion asks for better deployment control: its constant 0.005 N \
         thrust lets every case lag and, run long enough, wrap (case D wraps at 7556 s with \
         1521 m out). Here four tethers are deployed from 10 m to 2 km at the paper's 0.2 m/s \
         under the libration law (the aims: `|alpha| <= 5 deg` throughout, no wrap, at most \
         2 min wall). Reproduce: `esail run --case deploy-2km`; `esail case deploy-2km` \
         prints its settings, and `src/case/presets.rs` (`controlled_deployment`) says why each \
         was chosen.\n",
    );
    section(&mut r, runs, out, NAME_2KM)?;
    Ok(r)
}

fn write_20km(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::from(
        "## Full-length deployment to 20 km\n\n\
         The size of a real E-sail: four tethers from 10 m to 20 km, the same control as the \
         2 km deployment with at most 16 elements per tether (the aim: at most 30 min wall). Reproduce: `esail run --case deploy-20km` (or `esail paper --beyond`).\n",
    );
    section(&mut r, runs, out, NAME_20KM)?;
    Ok(r)
}

/// What the equilibrium predicts for a case.
struct Sail {
    omega: f64,
    speed: f64,
    tip_mass: f64,
    mu: f64,
    ea: f64,
    anchor_r: f64,
}

impl Sail {
    fn of(c: &Case) -> Self {
        let t = &c.tether;
        Self {
            omega: c.spin.rate_degps[2].to_radians(),
            speed: c.deployment.speed_mps,
            tip_mass: t.remote_unit_mass_kg,
            mu: t.density_kgpm3 * std::f64::consts::PI * t.diameter_m.powi(2) / 4.0,
            ea: t.youngs_modulus_pa * std::f64::consts::PI * t.diameter_m.powi(2) / 4.0,
            anchor_r: t.anchors_m[0][0].hypot(t.anchors_m[0][1]),
        }
    }

    /// The Coriolis law in steady deployment at reel speed `v` and deployed length `l`: the
    /// chord grows at `v (1 + 2 eps)`.
    fn coriolis(&self, v: f64, l: f64) -> f64 {
        let chord_rate = v * (1.0 + 2.0 * self.tension(l) / self.ea);
        2.0 * self.omega * (self.tip_mass * chord_rate + self.mu * l * (v / 6.0 + chord_rate / 3.0))
    }

    /// The tension at the anchor of a radial tether of deployed length `l` spinning at
    /// `omega`, the remote unit's radius stretched by `eps = T / EA` (a fixed point: `eps` is
    /// below 1 %, three passes are plenty).
    fn tension(&self, l: f64) -> f64 {
        let (r, w2) = (self.anchor_r, self.omega * self.omega);
        let tether = self.mu * w2 * ((r + l).powi(2) - r * r) / 2.0;
        let mut t = 0.0;
        for _ in 0..3 {
            t = self.tip_mass * w2 * (r + l * (1.0 + t / self.ea)) + tether;
        }
        t
    }
}

fn section(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
    name: &str,
) -> anyhow::Result<()> {
    let Some(run) = Run::read(runs, name) else {
        let _ = writeln!(
            r,
            "The run `{name}` is not in this study{}.",
            if name == NAME_20KM {
                " (it runs with `esail paper --beyond`)"
            } else {
                ""
            }
        );
        return Ok(());
    };
    let c = &run.case;
    let s = &run.record.summary;
    let sail = Sail::of(c);
    let tethers = c.tether.count;
    let target = c.deployment.target_length_m.unwrap_or(f64::NAN);
    let ramp = c.deployment.ramp_s.unwrap_or(0.0);
    let (t, len) = (run.t(), run.col("length_m_1"));

    let _ = writeln!(r, "\n### Settings\n");
    let _ = writeln!(r, "| | |\n|---|---|");
    let th = &c.thrust;
    let rows = [
        (
            "reel speed, ramp",
            format!(
                "{} m/s, ramped up over the first {ramp} s and down over the last {ramp} s \
                 before the target",
                sail.speed
            ),
        ),
        (
            "target length",
            format!("{target} m (from {} m)", c.tether.initial_length_m),
        ),
        (
            "thrust law",
            format!(
                "`{}`: Coriolis feed-forward, k_alpha = {} N/rad, k_rate = {} N s/rad, \
                 saturation {} N, sampled every {} s and held in between",
                th.law.as_deref().unwrap_or("constant"),
                th.k_alpha_n_per_rad.unwrap_or(0.0),
                th.k_rate_ns_per_rad.unwrap_or(0.0),
                th.max_force_n.unwrap_or(f64::INFINITY),
                th.sample_period().unwrap_or(0.0)
            ),
        ),
        (
            "mesh",
            format!(
                "L_s = {} m, split at {} L_s, at most {} elements per tether (merging)",
                c.deployment.element_length_m,
                c.deployment.max_element_ratio,
                c.deployment.max_elements.unwrap_or(usize::MAX)
            ),
        ),
        (
            "axial damping",
            format!(
                "{} of each element's critical damping (Kelvin-Voigt)",
                -c.tether.axial_damping
            ),
        ),
        (
            "step",
            format!(
                "`{}`, rtol {:e}, atol {:e}, error norm `{}`, a row every {} s (rows and \
                 thrust samples cap the step)",
                c.integrator.step,
                c.integrator.rtol,
                c.integrator.atol,
                c.integrator.error_norm.as_deref().unwrap_or("remote_units"),
                c.output.interval_s
            ),
        ),
    ];
    for (k, v) in rows {
        let _ = writeln!(r, "| {k} | {v} |");
    }

    // Where the drums reach the target (the first row at it).
    let stop = t
        .iter()
        .zip(len)
        .find(|(_, l)| (**l - target).abs() <= 1e-9 * target)
        .map(|(t, _)| *t);
    let alpha_max = (1..=tethers)
        .filter_map(|j| run.max_in(&format!("alpha_deg_{j}"), 0.0, f64::INFINITY))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let beta_max = (1..=tethers)
        .filter_map(|j| run.max_in(&format!("beta_deg_{j}"), 0.0, f64::INFINITY))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let thrust_max = (1..=tethers)
        .filter_map(|j| run.max_in(&format!("thrust_n_{j}"), 0.0, f64::INFINITY))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    // Mid-deployment: the row at half the target, past the ramp.
    let mid = 0.5 * target;
    let mid_t = t.iter().zip(len).find(|(_, l)| **l >= mid).map(|(t, _)| *t);
    let slack_rows = (1..=tethers)
        .map(|j| run.slack_fraction(&format!("tension_tip_n_{j}"), ramp, run.end()))
        .fold(0.0, f64::max);
    let end = run.end();
    let at_len = |t: f64| run.at("length_m_1", t).unwrap_or(f64::NAN);

    let _ = writeln!(r, "\n### Result\n");
    let _ = writeln!(r, "| | esail | expected |\n|---|---|---|");
    let wrap = s.wrap.as_ref().map_or("none".to_string(), |w| {
        format!(
            "tether {} at {:.1} s, {:.1} m",
            w.tether, w.time_s, w.length_m
        )
    });
    let _ = writeln!(
        r,
        "| status, wrap | {} at {:.0} s, wrap: {wrap} | completed, no wrap |",
        s.status, s.t_final_s
    );
    let _ = writeln!(
        r,
        "| drums at the target | {} | {:.0} s (ramps included) |",
        stop.map_or("not reached".into(), |t| format!("{t:.0} s")),
        ramp + (target - c.tether.initial_length_m) / sail.speed
    );
    if let Some((a, at)) = alpha_max {
        let _ = writeln!(
            r,
            "| max \\|alpha\\| (deg), all tethers and rows | {a:.4} at {at:.0} s ({:.0} m) | <= 5 |",
            at_len(at)
        );
    }
    if let Some((b, at)) = beta_max {
        let _ = writeln!(
            r,
            "| max \\|beta\\| (deg) | {b:.4} at {at:.0} s | 0 (no out-of-plane load) |"
        );
    }
    if let Some(tm) = mid_t {
        let v = sail.speed;
        let _ = writeln!(
            r,
            "| thrust at {mid:.0} m (N), tether 1 | {:.4e} | {:.4e} (2 Omega [m r_dot + mu L (v/6 + r_dot/3)], r_dot = v (1 + 2 T/EA)) |",
            run.at("thrust_n_1", tm).unwrap_or(f64::NAN),
            sail.coriolis(v, at_len(tm))
        );
    }
    if let Some((f, at)) = thrust_max {
        let _ = writeln!(
            r,
            "| max \\|thrust\\| (N) | {f:.4e} at {at:.0} s | <= {} (saturation) |",
            th.max_force_n.unwrap_or(f64::INFINITY)
        );
    }
    let l_end = at_len(end);
    let _ = writeln!(
        r,
        "| hub-side tension at {end:.0} s (N), tether 1 | {:.4e} | {:.4e} (centrifugal, L = {l_end:.1} m stretched by T/EA) |",
        run.at("tension_hub_n_1", end).unwrap_or(f64::NAN),
        sail.tension(l_end)
    );
    let _ = writeln!(
        r,
        "| rows with a slack remote-unit element after the ramp | {:.2} % | 0 |",
        100.0 * slack_rows
    );
    let _ = writeln!(
        r,
        "| elements per tether at the end; splits, merges | {:.0}; {}, {} | <= {} |",
        run.at("elements_1", end).unwrap_or(f64::NAN),
        s.splits,
        s.merges,
        c.deployment.max_elements.unwrap_or(usize::MAX)
    );
    let _ = writeln!(
        r,
        "| steps, rejected; largest step | {}, {}; {:.3} s | |",
        s.steps, s.rejected_steps, s.dt_max_s
    );
    let _ = writeln!(
        r,
        "| Newton iterations max / mean | {} / {:.2} | |",
        s.newton_iters_max, s.newton_iters_mean
    );
    let _ = writeln!(
        r,
        "| wall time of this run (s) | {:.0} (on the machine that wrote this report, \
         sharing it with the study's other runs) | |",
        s.wall_s
    );

    // The figure.
    let file = out.join("figures").join(format!("deploy_{name}.png"));
    let title = format!(
        "Controlled deployment {} m -> {:.0} km ({name})",
        c.tether.initial_length_m,
        target / 1000.0
    );
    let per_tether = |caption: &str, col: &str, y: &str| {
        let mut p = Panel::new(caption.to_string(), T_AXIS, y);
        for j in 1..=tethers {
            p = p.with(Curve::new(
                t,
                run.col(&format!("{col}_{j}")),
                format!("tether {j}"),
                j - 1,
            ));
        }
        p
    };
    // The feed-forward the steady law gives at the measured reel-out rate.
    let rate: Vec<f64> = (0..t.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(t.len() - 1));
            if b > a {
                (len[b] - len[a]) / (t[b] - t[a])
            } else {
                0.0
            }
        })
        .collect();
    let ff: Vec<f64> = rate
        .iter()
        .zip(len)
        .map(|(v, l)| sail.coriolis(*v, *l))
        .collect();
    let thrust = per_tether("(c) thrust applied", "thrust_n", "thrust (N)").with(Curve::new(
        t,
        &ff,
        "Coriolis law, steady".into(),
        tethers,
    ));
    let eq: Vec<f64> = len.iter().map(|l| sail.tension(*l)).collect();
    let tension = Panel::new("(d) tension, tether 1".into(), T_AXIS, "tension (N)")
        .with(Curve::new(
            t,
            run.col("tension_hub_n_1"),
            "hub side".into(),
            0,
        ))
        .with(Curve::new(
            t,
            run.col("tension_tip_n_1"),
            "remote-unit side".into(),
            1,
        ))
        .with(Curve::new(t, &eq, "centrifugal equilibrium".into(), 2));
    let length_km: Vec<f64> = len.iter().map(|l| l / 1000.0).collect();
    let length = Panel::new("(e) deployed length, tether 1".into(), T_AXIS, "L (km)")
        .with(Curve::new(t, &length_km, "length".into(), 0));
    let dt = Panel::new(
        "(f) adaptive step (last of each row)".into(),
        T_AXIS,
        "dt (s)",
    )
    .log_y()
    .with(Curve::new(t, run.col("dt_s"), "dt".into(), 0));
    let panels = vec![
        per_tether("(a) in-plane angle α", "alpha_deg", "α (deg)"),
        per_tether("(b) out-of-plane angle β", "beta_deg", "β (deg)"),
        thrust,
        tension,
        length,
        dt,
    ];
    std::fs::create_dir_all(out.join("figures"))?;
    render_panels(&file, (1400, 1150), &title, (3, 2), &panels)?;
    let _ = writeln!(
        r,
        "\n{}",
        figure_item(out, &file, &title, &[run.record.dir.join("timeseries.csv")])
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use esail::sim::Simulation;

    #[test]
    fn the_centrifugal_tension_is_case_as_prestretched_start() {
        // Case A starts at its spinning relative equilibrium: the hub-side tension of a 10 m
        // tether is the formula's (the strain, 4e-6, is below the tolerance).
        let c = case::builtin("A").unwrap();
        let sim = Simulation::new(&c);
        let t = sim.observe().tethers[0].tension_hub;
        let expect = Sail::of(&c).tension(c.tether.initial_length_m);
        assert!((t - expect).abs() <= 1e-4 * expect, "{t} vs {expect}");
    }

    #[test]
    fn the_coriolis_feed_forward_is_the_laws_steady_value() {
        let c = case::builtin("deploy-2km").unwrap();
        let sail = Sail::of(&c);
        let law = esail::tether::thrust::Law {
            kind: esail::tether::thrust::Kind::Coriolis,
            spin: sail.omega,
            ..esail::tether::thrust::Law::constant(0.0)
        };
        let reading = esail::tether::thrust::Reading {
            speed: 0.2,
            length: 1000.0,
            chord_rate: 0.2 * (1.0 + 2.0 * sail.tension(1000.0) / sail.ea),
            tip_mass: sail.tip_mass,
            mu: sail.mu,
            alpha: 0.0,
            alpha_rate: 0.0,
        };
        let f = law.force(&reading);
        assert!((f - sail.coriolis(0.2, 1000.0)).abs() <= 1e-15, "{f}");
    }
}
