//! The relative equilibrium of a straight tether spinning rigidly with the hub: the node
//! positions at which the tension balances the centrifugal load of the discrete
//! (consistent-mass) equations. What a run starts from, pre-stretched. And the coning of
//! such a tether pushed across its spin plane (the E-sail's).

use super::element::Section;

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

/// A straight tether spinning with its hub, for the statics of [`coning`].
#[derive(Debug, Clone, Copy)]
pub struct SpinningTether {
    /// Spin rate (rad/s).
    pub omega: f64,
    /// Line density (kg/m), remote unit (kg), anchor radius and length (m).
    pub mu: f64,
    pub tip_mass: f64,
    pub anchor_radius: f64,
    pub length: f64,
}

/// The coning angle (rad) of a spinning tether pushed across its spin plane by `sigma` per
/// length (N/m) while the whole sail accelerates at `accel` (m/s^2) the same way: the angle
/// `beta = atan(z / L)` of its chord out of the spin plane, from statics in the frame that
/// spins and accelerates with the sail.
///
/// At radius `s` the tether carries the centrifugal tension `T(s) = omega^2 [m (R + L) + mu
/// ((R + L)^2 - s^2) / 2]`; across the spin plane it feels `q = sigma - mu a` per length, and
/// `-m a` at its tip. For small slopes the balance of the part outboard of `s` is `T z' = q (R
/// + L - s) - m a`, so the remote unit lies `z = int_R^(R+L) [q (R + L - s) - m a] / T ds`
/// downwind. Leaves out the elastic stretch (`T / EA`) and terms in the slope squared.
pub fn coning(t: &SpinningTether, sigma: f64, accel: f64) -> f64 {
    let (r, l, m, mu) = (t.anchor_radius, t.length, t.tip_mass, t.mu);
    let q = sigma - mu * accel;
    let integrand = |s: f64| {
        let tension = t.omega * t.omega * (m * (r + l) + mu * ((r + l).powi(2) - s * s) / 2.0);
        (q * (r + l - s) - m * accel) / tension
    };
    // Simpson's rule; the integrand is a smooth ratio of low-order polynomials.
    let steps = 2000;
    let ds = l / steps as f64;
    let sum: f64 = (0..=steps)
        .map(|i| {
            let w = match i {
                0 => 1.0,
                i if i == steps => 1.0,
                i if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            w * integrand(r + i as f64 * ds)
        })
        .sum();
    (sum * ds / 3.0 / l).atan()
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
