//! The half-size complex system (Hairer & Wanner II, section IV.8), measured.
//!
//! With one Jacobian for both stages (simplified Newton), the 2-stage Gauss-Legendre Newton
//! matrix is `I (x) P + h A (x) Q` (`P`: the stage residual's derivatives by `K` and
//! `lambda`, `Q`: by `Z`). `A`'s eigenvalues are `mu = 1/4 +- i sqrt(1/48)`, so in `A`'s
//! eigenbasis it splits into `P + h mu Q` and its conjugate: one complex system of half the
//! size. This example builds both from a sail's stage Jacobian after one step and times
//! faer's sparse LU (COLAMD, simplicial, as `integrator.linear_solver = "sparse"`) on each:
//! factorisation and solve, plus esail's own solve of the real matrix.
//!
//! `cargo run --release --example complex_half_size [TETHERSxELEMENTS ...]` (default 4x1
//! 4x4 4x16 16x16 100x32).

use esail::case::scaling_case;
use esail::integrate::gauss_legendre::A;
use esail::integrate::linear::SparseLu;
use esail::integrate::{Dae, StageJacobian};
use esail::sim::Simulation;
use faer::c64;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{LuSymbolicParams, NumericLu, factorize_symbolic_lu};
use faer::sparse::linalg::{SupernodalThreshold, colamd};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par};
use std::time::Instant;

/// Compressed columns of `n x n` triplets, duplicates summed.
fn csc<T: Copy + std::ops::AddAssign>(
    n: usize,
    t: &[(usize, usize, T)],
) -> (SymbolicSparseColMat<usize>, Vec<T>) {
    let mut order: Vec<usize> = (0..t.len()).collect();
    order.sort_unstable_by_key(|&k| (t[k].1, t[k].0));
    let mut col_ptr = vec![0usize; n + 1];
    let (mut rows, mut vals): (Vec<usize>, Vec<T>) = (Vec::new(), Vec::new());
    let mut last = (usize::MAX, usize::MAX);
    for &k in &order {
        let (r, c, v) = t[k];
        if (c, r) == last {
            *vals.last_mut().expect("an entry") += v;
        } else {
            rows.push(r);
            vals.push(v);
            col_ptr[c + 1] += 1;
            last = (c, r);
        }
    }
    for c in 0..n {
        col_ptr[c + 1] += col_ptr[c];
    }
    (
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        vals,
    )
}

/// Seconds per factorisation and per solve of faer's sparse LU.
fn time_faer<T>(
    n: usize,
    pattern: &SymbolicSparseColMat<usize>,
    vals: &[T],
    rhs: &mut [T],
    abs2: impl Fn(T) -> f64,
) -> (f64, f64)
where
    T: ComplexField + Copy + std::ops::SubAssign + std::ops::Mul<Output = T>,
{
    let dense = 100.0 / n as f64;
    let params = LuSymbolicParams {
        colamd_params: colamd::Control {
            dense_row: dense,
            dense_col: dense,
            aggressive: true,
        },
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
        ..Default::default()
    };
    let symbolic = factorize_symbolic_lu(pattern.as_ref(), params).expect("symbolic LU");
    let req = StackReq::any_of(&[
        symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default()),
        symbolic.solve_in_place_scratch::<T>(1, Par::Seq),
    ]);
    let mut buf = MemBuffer::new(req);
    let mut numeric = NumericLu::<usize, T>::new();
    let a = SparseColMatRef::new(pattern.as_ref(), vals);
    let reps = (2_000_000 / vals.len().max(1)).clamp(3, 2000);
    let start = Instant::now();
    for _ in 0..reps {
        symbolic
            .factorize_numeric_lu(
                &mut numeric,
                a,
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .expect("numeric LU");
    }
    let factor = start.elapsed().as_secs_f64() / reps as f64;
    let lu = symbolic
        .factorize_numeric_lu(
            &mut numeric,
            a,
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .expect("numeric LU");
    // The solve is checked once: relative residual of `A x = rhs`.
    let b0 = rhs.to_vec();
    let b = MatMut::from_column_major_slice_mut(rhs, n, 1);
    lu.solve_in_place_with_conj(Conj::No, b, Par::Seq, MemStack::new(&mut buf));
    let mut r = b0.clone();
    for (c, &x) in rhs.iter().enumerate() {
        let range = pattern.col_range(c);
        for (k, &row) in pattern.row_idx()[range.clone()].iter().enumerate() {
            r[row] -= vals[range.start + k] * x;
        }
    }
    let norm = |v: &[T]| v.iter().map(|&x| abs2(x)).sum::<f64>().sqrt();
    let residual = norm(&r) / norm(&b0);
    assert!(residual < 1e-10, "relative residual {residual:e}");
    rhs.copy_from_slice(&b0);
    let reps = reps * 20;
    let start = Instant::now();
    for _ in 0..reps {
        let b = MatMut::from_column_major_slice_mut(rhs, n, 1);
        lu.solve_in_place_with_conj(Conj::No, b, Par::Seq, MemStack::new(&mut buf));
    }
    (factor, start.elapsed().as_secs_f64() / reps as f64)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sails: Vec<(usize, usize)> = if args.is_empty() {
        vec![(4, 1), (4, 4), (4, 16), (16, 16), (100, 32)]
    } else {
        args.iter()
            .map(|a| {
                let (c, n) = a.split_once('x').expect("TETHERSxELEMENTS");
                (c.parse().expect("tethers"), n.parse().expect("elements"))
            })
            .collect()
    };
    println!(
        "| sail | real 2n | complex n | real factor us | complex factor us | real solve us (faer) | complex solve us (faer) | real solve us (esail) | real matrix entries | complex matrix entries |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mu = c64::new(0.25, (1.0f64 / 48.0).sqrt());
    for (count, n_el) in sails {
        let case = scaling_case(count, n_el)?;
        let mut sim = Simulation::new(&case);
        let z0 = sim.z.clone();
        let t0 = sim.t;
        sim.step()?;
        let h = sim.t - t0;
        let model = &sim.model;
        let (nz, nl) = (model.n_states(), model.n_multipliers());
        let stages = sim.integrator.last_stages().to_vec();
        // Stage 1's state and Jacobian stand for both stages.
        let zs: Vec<f64> = (0..nz)
            .map(|m| z0[m] + h * (A[0][0] * stages[m] + A[0][1] * stages[nz + m]))
            .collect();
        let mut jac = StageJacobian::default();
        let t1 = t0 + h * esail::integrate::gauss_legendre::C[0];
        model.jacobian(
            t1,
            &zs,
            &stages[..nz],
            &stages[2 * nz..2 * nz + nl],
            &mut jac,
        );
        let n = nz + nl;
        // Rows: a stage's nz + nl residual rows; columns: its K (nz), then its lambda (nl).
        let mut real = Vec::new();
        let mut complex = Vec::new();
        for (s, a_s) in A.iter().enumerate() {
            let row = |r: usize| s * n + r;
            for k in 0..jac.dk.len() {
                let (r, c, v) = jac.dk.get(k);
                real.push((row(r), s * n + c, v));
            }
            for k in 0..jac.dl.len() {
                let (r, c, v) = jac.dl.get(k);
                real.push((row(r), s * n + nz + c, v));
            }
            for k in 0..jac.dz.len() {
                let (r, c, v) = jac.dz.get(k);
                for (j, a) in a_s.iter().enumerate() {
                    real.push((row(r), j * n + c, h * a * v));
                }
            }
        }
        for k in 0..jac.dk.len() {
            let (r, c, v) = jac.dk.get(k);
            complex.push((r, c, c64::new(v, 0.0)));
        }
        for k in 0..jac.dl.len() {
            let (r, c, v) = jac.dl.get(k);
            complex.push((r, nz + c, c64::new(v, 0.0)));
        }
        for k in 0..jac.dz.len() {
            let (r, c, v) = jac.dz.get(k);
            complex.push((r, c, mu * (h * v)));
        }
        let (rp, rv) = csc(2 * n, &real);
        let (cp, cv) = csc(n, &complex);
        let mut rb: Vec<f64> = (0..2 * n).map(|i| 1.0 + (i % 7) as f64).collect();
        let mut cb: Vec<c64> = (0..n)
            .map(|i| c64::new(1.0 + (i % 7) as f64, (i % 3) as f64))
            .collect();
        let (rf, rs) = time_faer(2 * n, &rp, &rv, &mut rb, |x| x * x);
        let (cf, cs) = time_faer(n, &cp, &cv, &mut cb, |x| x.re * x.re + x.im * x.im);
        let (rnnz, cnnz) = (rv.len(), cv.len());
        // esail's own solve of the real matrix (the `sparse` path's, faer's factors).
        let (rows, cols): (Vec<usize>, Vec<usize>) = real.iter().map(|e| (e.0, e.1)).unzip();
        let vals: Vec<f64> = real.iter().map(|e| e.2).collect();
        let mut lu = SparseLu::analyze(2 * n, &rows, &cols)?;
        lu.factor(&vals)?;
        let reps = (4_000_000 / rnnz.max(1)).clamp(20, 40_000);
        let mut b: Vec<f64> = (0..2 * n).map(|i| 1.0 + (i % 7) as f64).collect();
        let start = Instant::now();
        for _ in 0..reps {
            lu.solve(&mut b);
        }
        let es = start.elapsed().as_secs_f64() / reps as f64;
        println!(
            "| {count}x{n_el} | {} | {n} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {rnnz} | {cnnz} |",
            2 * n,
            rf * 1e6,
            cf * 1e6,
            rs * 1e6,
            cs * 1e6,
            es * 1e6
        );
    }
    Ok(())
}
