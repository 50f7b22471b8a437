//! From a case file to the assembled model and its initial state (MODEL.md section 11):
//! straight tethers rotating rigidly with the hub, pre-stretched to the discrete relative
//! equilibrium of the spinning sail, material streaming out at the deployment speed.

use crate::case::Case;
use crate::control::Controller;
use crate::force::gravity::{AU_M, Orbit};
use crate::frame::r0;
use crate::hub::{self, Cylinder};
use crate::system::Model;
use crate::tether::element::Section;
use crate::tether::thrust::{self, Law};
use crate::tether::{Drum, Tether, split};
use nalgebra::Vector3;

/// Stretched distances `s_i` of the nodes from the anchor (s_0 = 0) for a straight radial
/// tether of element lengths `ell` spinning at `w` about the hub axis, anchor at radius `r_a`:
/// the static equilibrium, in the rotating frame, of the discrete (consistent-mass) equations.
pub fn relative_equilibrium(
    ell: &[f64],
    sec: &Section,
    tip_mass: f64,
    r_a: f64,
    w: f64,
) -> Vec<f64> {
    let n = ell.len();
    let mut s: Vec<f64> = std::iter::once(0.0)
        .chain(ell.iter().scan(0.0, |acc, l| {
            *acc += l;
            Some(*acc)
        }))
        .collect();
    let w2 = w * w;
    for _ in 0..50 {
        let tension = |k: usize, s: &[f64]| sec.ea * ((s[k + 1] - s[k]) / ell[k] - 1.0);
        let mut f = vec![0.0; n];
        // The Jacobian is tridiagonal: sub-, main and super-diagonal.
        let (mut sub, mut diag, mut sup) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 1..=n {
            let row = i - 1;
            let mut fi = -tension(i - 1, &s);
            diag[row] -= sec.ea / ell[i - 1];
            if i >= 2 {
                sub[row] += sec.ea / ell[i - 1];
            }
            if i < n {
                fi += tension(i, &s);
                diag[row] -= sec.ea / ell[i];
                sup[row] += sec.ea / ell[i];
            }
            // Consistent-mass centrifugal load: rows of mu ell [[1/3, 1/6], [1/6, 1/3]].
            let mut load = 0.0;
            let mut dload = [0.0; 3];
            let left = sec.mu * ell[i - 1];
            load += left * ((r_a + s[i - 1]) / 6.0 + (r_a + s[i]) / 3.0);
            dload[1] += left / 3.0;
            dload[0] += left / 6.0;
            if i < n {
                let right = sec.mu * ell[i];
                load += right * ((r_a + s[i]) / 3.0 + (r_a + s[i + 1]) / 6.0);
                dload[1] += right / 3.0;
                dload[2] += right / 6.0;
            } else {
                load += tip_mass * (r_a + s[i]);
                dload[1] += tip_mass;
            }
            fi += w2 * load;
            diag[row] += w2 * dload[1];
            if i >= 2 {
                sub[row] += w2 * dload[0];
            }
            if i < n {
                sup[row] += w2 * dload[2];
            }
            f[row] = fi;
        }
        let Some(ds) = solve_tridiagonal(&sub, &mut diag, &sup, &mut f) else {
            break;
        };
        for i in 0..n {
            s[i + 1] += ds[i];
        }
        if ds.iter().fold(0.0f64, |m, d| m.max(d.abs())) <= 1e-15 * s[n] {
            break;
        }
    }
    s
}

/// `-f` solved against the tridiagonal `(sub, diag, sup)` by elimination without pivoting
/// (the tension Jacobian is diagonally dominant: a chain of springs held at the anchor),
/// O(n) where a dense LU was O(n^3). `None` on a zero pivot. Overwrites `diag` and `f`.
fn solve_tridiagonal(
    sub: &[f64],
    diag: &mut [f64],
    sup: &[f64],
    f: &mut [f64],
) -> Option<Vec<f64>> {
    let n = f.len();
    for i in 1..n {
        if diag[i - 1] == 0.0 {
            return None;
        }
        let m = sub[i] / diag[i - 1];
        diag[i] -= m * sup[i - 1];
        f[i] -= m * f[i - 1];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        if diag[i] == 0.0 || !diag[i].is_finite() {
            return None;
        }
        let next = if i + 1 < n { sup[i] * x[i + 1] } else { 0.0 };
        x[i] = (-f[i] - next) / diag[i];
    }
    Some(x)
}

/// The tether's cross-section as the elements see it (a solid round wire).
pub fn section(tc: &crate::case::Tether) -> Section {
    let area = std::f64::consts::PI * tc.diameter_m * tc.diameter_m / 4.0;
    Section {
        mu: tc.density_kgpm3 * area,
        ea: tc.youngs_modulus_pa * area,
        damping: tc.axial_damping,
    }
}

/// The model and its initial state `Z(0)`.
pub fn build(case: &Case) -> (Model, Vec<f64>) {
    let orbit = Orbit::elliptic(
        case.orbit.radius_au * AU_M,
        case.orbit.eccentricity.unwrap_or(0.0),
        case.orbit.true_anomaly_deg.unwrap_or(0.0).to_radians(),
        case.orbit.mu_sun_m3ps2,
        case.orbit.gravity,
    );
    let hubc = Cylinder {
        mass: case.hub.mass_kg,
        radius: case.hub.radius_m,
        height: case.hub.height_m,
    };
    let rate = Vector3::from(case.spin.rate_degps).map(f64::to_radians);
    let control = Controller {
        omega_d: rate,
        kp: case.spin.kp,
        kd: case.spin.kd,
        enabled: case.spin.control && !(case.spin.kp == 0.0 && case.spin.kd == 0.0),
        sail_angle: case.spin.sail_angle_deg.unwrap_or(0.0).to_radians(),
    };
    let tc = &case.tether;
    let section = section(tc);
    let n_el = tc.initial_elements.max(1);
    let ell = vec![tc.initial_length_m / n_el as f64; n_el];
    let p_ref: Vec<f64> = (0..=n_el)
        .map(|i| i as f64 * tc.initial_length_m / n_el as f64)
        .collect();
    let dep = &case.deployment;
    let thrust_law = Law {
        kind: case
            .thrust
            .law
            .as_deref()
            .and_then(thrust::Kind::parse)
            .unwrap_or(thrust::Kind::Constant),
        force: case.thrust.force_n,
        k_alpha: case.thrust.k_alpha_n_per_rad.unwrap_or(0.0),
        k_rate: case.thrust.k_rate_ns_per_rad.unwrap_or(0.0),
        max_force: case.thrust.max_force_n.unwrap_or(f64::INFINITY),
        spin: rate.z,
        on: true,
    };
    let split_velocity = dep
        .split_velocity
        .as_deref()
        .and_then(split::Velocity::parse)
        .unwrap_or(split::Velocity::Material);
    let drum = Drum::profiled(
        dep.speed_mps,
        dep.ramp_s.unwrap_or(0.0),
        dep.target_length_m.map(|l| l - tc.initial_length_m),
    );
    let mut tethers = Vec::with_capacity(tc.count);
    for j in 0..tc.count {
        let anchor = Vector3::from(tc.anchors_m[j]);
        let radial = Vector3::new(anchor.x, anchor.y, 0.0).normalize();
        let ls = (1.0 + 0.01 * j as f64) * case.deployment.element_length_m;
        tethers.push(Tether {
            anchor,
            radial,
            section,
            tip_mass: tc.remote_unit_mass_kg,
            thrust: case.thrust.force_n,
            thrust_law,
            split_velocity,
            split_length: ls,
            max_length: case.deployment.max_element_ratio * ls,
            split: case.deployment.split,
            max_elements: case.deployment.max_elements,
            drum,
            p_ref: p_ref.clone(),
        });
    }
    let mut model = Model::new(orbit, hubc, control, tethers);
    model.wind = case
        .esail
        .as_ref()
        .and_then(|e| e.solar_wind(case.tether.count));

    let mut z = vec![0.0; model.layout.n_z];
    z[hub::RATE..hub::RATE + 3].copy_from_slice(rate.as_slice());
    // The sail angle: a roll about body x, the orbit normal (`T_b2g = R0 Rx(delta)`), which
    // turns the spin axis from the Sun line towards the orbital motion for delta > 0.
    let delta = control.sail_angle;
    z[hub::ATT] = delta;
    let t0 = r0() * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), delta).into_inner();
    for (j, tether) in model.tethers.iter().enumerate() {
        let deg = |v: &Option<Vec<f64>>| v.as_ref().map_or(0.0, |a| a[j].to_radians());
        let (alpha, beta) = (deg(&tc.initial_alpha_deg), deg(&tc.initial_beta_deg));
        let dir = tether.radial * (beta.cos() * alpha.cos())
            + tether.spin_direction() * (beta.cos() * alpha.sin())
            + Vector3::z() * beta.sin();
        let r_a = tether.anchor.xy().norm();
        let s = if tc.prestretch {
            relative_equilibrium(&ell, &section, tether.tip_mass, r_a, rate.z)
        } else {
            p_ref.clone()
        };
        let speed = tether.drum.speed_at(0.0);
        for (i, &si) in s.iter().enumerate() {
            let body = tether.anchor + dir * si;
            let stream = if i == 0 {
                Vector3::zeros()
            } else {
                dir * speed
            };
            let x = t0 * body;
            let v = t0 * (rate.cross(&body) + stream);
            let b = model.node(j, i);
            z[b..b + 3].copy_from_slice(x.as_slice());
            z[b + 3] = tether.p_ref[i];
            z[b + 4..b + 7].copy_from_slice(v.as_slice());
            z[b + 7] = if i == 0 { -speed } else { 0.0 };
        }
    }
    (model, z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_element_equilibrium_matches_the_closed_form() {
        // E A eps = w^2 [m_RU r_b + mu ell (r_a/6 + r_b/3)], r_b = r_a + ell (1 + eps).
        let sec = Section {
            mu: 6.16e-6,
            ea: 299.4,
            damping: 0.0,
        };
        let (r_a, ell, m, w) = (2.0, 10.0, 1.5, 0.48f64.to_radians());
        let s = relative_equilibrium(&[ell], &sec, m, r_a, w);
        let eps = s[1] / ell - 1.0;
        let rb = r_a + s[1];
        let rhs = w * w * (m * rb + sec.mu * ell * (r_a / 6.0 + rb / 3.0));
        // eps = s / ell - 1 loses ~10 digits to cancellation at eps ~ 4e-6.
        assert!((sec.ea * eps - rhs).abs() <= 1e-9 * rhs);
    }

    #[test]
    fn many_element_equilibrium_balances_every_node() {
        // Each free node: tension out - tension in + consistent-mass centrifugal load = 0.
        let sec = Section {
            mu: 6.16e-6,
            ea: 299.4,
            damping: 0.0,
        };
        let (r_a, m, w, n) = (2.0, 1.5, 20f64.to_radians(), 200);
        let ell = vec![0.5; n];
        let s = relative_equilibrium(&ell, &sec, m, r_a, w);
        let t = |k: usize| sec.ea * ((s[k + 1] - s[k]) / ell[k] - 1.0);
        for i in 1..=n {
            let left = sec.mu * ell[i - 1] * ((r_a + s[i - 1]) / 6.0 + (r_a + s[i]) / 3.0);
            let (out, right) = if i < n {
                let r = sec.mu * ell[i] * ((r_a + s[i]) / 3.0 + (r_a + s[i + 1]) / 6.0);
                (t(i), r)
            } else {
                (0.0, m * (r_a + s[i]))
            };
            let balance = out - t(i - 1) + w * w * (left + right);
            // Against the tip's centripetal force; 1e-9 for the cancellation in the strains.
            assert!(
                balance.abs() <= 1e-9 * m * w * w * s[n],
                "node {i}: {balance:e}"
            );
        }
    }
}
