//! Every Jacobian block of the stage residual against central finite differences.
//!
//! The blocks are computed with dual numbers (exact to round-off); this checks them, and the
//! assembly of the hand-written constant blocks, against an independent differentiation of
//! the residual itself, at a generic state: several elements per tether, moving drum nodes,
//! thrust, control on, initial libration, random perturbations of every state, stage
//! derivative and multiplier, and a reference orbit close enough to the "Sun" for the
//! gravity and gravity-gradient blocks to be visible.

mod common;

use common::{Lcg, case};
use esail::integrate::{Dae, StageJacobian, Triplets};
use esail::setup;
use nalgebra::DMatrix;

fn dense(t: &Triplets<u32>, rows: usize, cols: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows, cols);
    for n in 0..t.len() {
        let (r, c, v) = t.get(n);
        m[(r, c)] += v;
    }
    m
}

#[derive(Clone, Copy)]
enum Wrt {
    K,
    Z,
    L,
}

/// One block of the Jacobian (by `K`, `Z` or `lambda`): the analytic entries, the central
/// differences of the residual, and their round-off.
struct Block {
    wrt: Wrt,
    analytic: DMatrix<f64>,
    fd: DMatrix<f64>,
    noise: DMatrix<f64>,
}

/// The three blocks of case `c`'s model at a state perturbed by `seed`.
fn blocks(c: &esail::case::Case, seed: u64) -> Vec<Block> {
    let (model, z0) = setup::build(c);
    let (nz, nl) = (model.n_states(), model.n_multipliers());
    let mut rng = Lcg(seed);
    let z: Vec<f64> = z0.iter().map(|&v| v + 1e-3 * rng.next()).collect();
    let k: Vec<f64> = (0..nz).map(|_| 1e-2 * rng.next()).collect();
    let lam: Vec<f64> = (0..nl).map(|_| 1e-2 * rng.next()).collect();
    let t = 3.7;
    let mut jac = StageJacobian::default();
    model.jacobian(t, &z, &k, &lam, &mut jac);
    let nr = nz + nl;
    let mut out = Vec::new();
    for (wrt, trip, n) in [
        (Wrt::K, &jac.dk, nz),
        (Wrt::Z, &jac.dz, nz),
        (Wrt::L, &jac.dl, nl),
    ] {
        let analytic = dense(trip, nr, n);
        let mut fd = DMatrix::zeros(nr, n);
        // Round-off in a central difference: ~1e-16 |r| / h per row and column.
        let mut noise = DMatrix::zeros(nr, n);
        let (mut rp, mut rm) = (vec![0.0; nr], vec![0.0; nr]);
        for col in 0..n {
            let (mut zp, mut kp, mut lp) = (z.clone(), k.clone(), lam.clone());
            let (mut zm, mut km, mut lm) = (z.clone(), k.clone(), lam.clone());
            let base = match wrt {
                Wrt::K => k[col],
                Wrt::Z => z[col],
                Wrt::L => lam[col],
            };
            let h = 1e-6 * base.abs().max(1e-2);
            match wrt {
                Wrt::K => {
                    kp[col] += h;
                    km[col] -= h
                }
                Wrt::Z => {
                    zp[col] += h;
                    zm[col] -= h
                }
                Wrt::L => {
                    lp[col] += h;
                    lm[col] -= h
                }
            }
            model.residual(t, &zp, &kp, &lp, &mut rp);
            model.residual(t, &zm, &km, &lm, &mut rm);
            for r in 0..nr {
                fd[(r, col)] = (rp[r] - rm[r]) / (2.0 * h);
                noise[(r, col)] = 1e-14 * rp[r].abs().max(rm[r].abs()) / h;
            }
        }
        out.push(Block {
            wrt,
            analytic,
            fd,
            noise,
        });
    }
    out
}

/// Each entry within 1e-6 of its row's largest, 1e-7 of itself and the round-off.
fn compare(b: &Block) {
    let (analytic, fd) = (&b.analytic, &b.fd);
    for r in 0..analytic.nrows() {
        let scale = analytic.row(r).amax().max(fd.row(r).amax()).max(1e-12);
        for col in 0..analytic.ncols() {
            let (a, f) = (analytic[(r, col)], fd[(r, col)]);
            assert!(
                (a - f).abs() <= 1e-6 * scale + 1e-7 * a.abs() + b.noise[(r, col)],
                "row {r} col {col} ({}): analytic {a:e} vs finite difference {f:e} (row scale {scale:e})",
                match b.wrt {
                    Wrt::K => "d/dK",
                    Wrt::Z => "d/dZ",
                    Wrt::L => "d/dlambda",
                }
            );
        }
    }
}

fn check(c: &esail::case::Case, seed: u64) {
    for b in blocks(c, seed) {
        compare(&b);
    }
}

fn generic_case() -> esail::case::Case {
    let mut c = case("E");
    c.tether.initial_elements = 3;
    c.tether.initial_alpha_deg = Some(vec![5.0, -3.0, 1.0, 0.5]);
    c.tether.initial_beta_deg = Some(vec![-2.0, 4.0, 0.0, 1.0]);
    c.thrust.force_n = 0.05;
    c
}

#[test]
fn stage_jacobian_matches_finite_differences() {
    check(&generic_case(), 1);
}

#[test]
fn gravity_blocks_match_finite_differences_near_a_strong_attractor() {
    // 10 km from a body with mu = 1e9: gravity gradient 2e-3 s^-2, large enough to check.
    let mut c = generic_case();
    c.orbit.radius_au = 1.0e4 / esail::force::gravity::AU_M;
    c.orbit.mu_sun_m3ps2 = 1.0e9;
    check(&c, 2);
}

#[test]
fn jacobian_matches_without_control_and_with_one_element() {
    let mut c = generic_case();
    c.spin.control = false;
    c.tether.initial_elements = 1;
    check(&c, 3);
}

#[test]
fn damped_tether_jacobian_matches_finite_differences() {
    // Kelvin-Voigt damping as a fraction of critical (c grows with each element's length,
    // the drum element's included), then a c large enough that some perturbed elements
    // clamp at zero tension (the damping relaxing them, never pushing).
    for (damping, seed) in [(-0.8, 4), (300.0, 5)] {
        let mut c = generic_case();
        c.tether.axial_damping = damping;
        check(&c, seed);
    }
}

/// The parts a structured solver adds one at a time are the whole Jacobian's lists, cut:
/// concatenated they are the same entries in the same order to the bit (so its sums are the
/// same), the first holds only the hub's rows, and each later one only its tether's rows and
/// multiplier columns besides the hub's.
#[test]
fn e_sail_load_blocks_match_finite_differences() {
    // 2e9 V: a load of ~0.05 N/m, large enough beside the elements' stiffness for a wrong
    // block to show; the aberrated wind, which is not along the reference Sun line.
    // The trapped-electron law, not linear in the wind across the tether, as well.
    for (wind, model) in [
        ("sunline", "janhunen"),
        ("aberrated", "janhunen"),
        ("aberrated", "trapped"),
    ] {
        let mut c = generic_case();
        c.esail = Some(esail::case::Esail {
            enabled: true,
            model: Some(model.into()),
            voltage_v: Some(esail::case::Voltage::All(2e9)),
            wind: Some(wind.into()),
            // A function of time only: nothing of it may reach the Jacobian.
            modulation: Some(esail::case::Modulation {
                law: Some("harmonic".into()),
                g0: Some(0.6),
                amplitude: Some(0.3),
                phase_deg: Some(10.0),
                ..Default::default()
            }),
            ..Default::default()
        });
        check(&c, 7);
    }
}

#[test]
fn the_relative_wind_s_velocity_blocks_match_finite_differences() {
    // The relative wind's load reads the nodes' velocities: tiny beside the elements'
    // stiffness in the whole Jacobian's rows (C lam / 2 against EA / ell), so its part is
    // checked alone, as the difference of the relative and the aberrated wind's Jacobians
    // (and residuals), at 2e11 V, under both laws.
    for model in ["janhunen", "trapped"] {
        let with = |wind: &str| {
            let mut c = generic_case();
            c.esail = Some(esail::case::Esail {
                enabled: true,
                model: Some(model.into()),
                voltage_v: Some(esail::case::Voltage::All(2e11)),
                wind: Some(wind.into()),
                ..Default::default()
            });
            blocks(&c, 8)
        };
        let (relative, aberrated) = (with("relative"), with("aberrated"));
        for (r, a) in relative.iter().zip(&aberrated) {
            let part = Block {
                wrt: r.wrt,
                analytic: &r.analytic - &a.analytic,
                fd: &r.fd - &a.fd,
                noise: &r.noise + &a.noise,
            };
            if matches!(r.wrt, Wrt::Z) {
                assert!(
                    part.analytic.amax() > 0.0,
                    "{model}: the relative wind changes nothing"
                );
            }
            compare(&part);
        }
    }
}

#[test]
fn the_jacobian_in_parts_is_the_whole_one_cut_hub_first_then_tether_by_tether() {
    let c = generic_case();
    let (model, z0) = setup::build(&c);
    let (nz, nl) = (model.n_states(), model.n_multipliers());
    let mut rng = Lcg(6);
    let z: Vec<f64> = z0.iter().map(|&v| v + 1e-3 * rng.next()).collect();
    let k: Vec<f64> = (0..nz).map(|_| 1e-2 * rng.next()).collect();
    let lam: Vec<f64> = (0..nl).map(|_| 1e-2 * rng.next()).collect();
    let mut whole = StageJacobian::default();
    model.jacobian(2.1, &z, &k, &lam, &mut whole);
    let coupling = model.coupling().expect("the sail describes its coupling");
    // The tether that owns a state row or multiplier index (`None`: the hub).
    let owner = |i: usize, multiplier: bool| {
        coupling.chains.iter().position(|chain| {
            chain.iter().any(|g| {
                if multiplier {
                    g.multipliers.contains(&i)
                } else {
                    g.states.contains(&i)
                }
            })
        })
    };
    let row_owner = |r: usize| {
        if r < nz {
            owner(r, false)
        } else {
            owner(r - nz, true)
        }
    };
    let mut joined = StageJacobian::default();
    let mut parts: usize = 0;
    let mut parted = StageJacobian::default();
    model.jacobian_parts(2.1, (&z, &k, &lam), &mut parted, &mut |part| {
        for (from, to) in [
            (&part.dk, &mut joined.dk),
            (&part.dz, &mut joined.dz),
            (&part.dl, &mut joined.dl),
        ] {
            for n in 0..from.len() {
                let (r, col, v) = from.get(n);
                to.push(r, col, v);
                let expected = parts.checked_sub(1);
                assert!(
                    row_owner(r) == expected || (row_owner(r).is_none() && parts > 0),
                    "part {parts}: row {r} belongs to {:?}",
                    row_owner(r)
                );
            }
        }
        // The hub's rows take no `d/dk` terms after the hub's part: with the hub's part
        // first, each of their sums keeps the whole lists' order.
        for n in 0..part.dk.len() {
            let (r, _, _) = part.dk.get(n);
            assert!(
                parts == 0 || row_owner(r).is_some(),
                "part {parts}: d/dk on hub row {r}"
            );
        }
        for n in 0..part.dl.len() {
            let (_, col, _) = part.dl.get(n);
            assert_eq!(
                owner(col, true),
                parts.checked_sub(1),
                "part {parts}: multiplier {col}"
            );
        }
        parts += 1;
    });
    assert_eq!(parts, 1 + c.tether.count);
    assert!(parted.dk.is_empty() && parted.dz.is_empty() && parted.dl.is_empty());
    for (a, b) in [
        (&whole.dk, &joined.dk),
        (&whole.dz, &joined.dz),
        (&whole.dl, &joined.dl),
    ] {
        assert_eq!(a.rows, b.rows);
        assert_eq!(a.cols, b.cols);
        let bits = |t: &Triplets<u32>| t.vals.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(a), bits(b));
    }
}
