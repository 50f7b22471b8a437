//! The structured LU against the general sparse LU on matrices of its structure, its
//! kernels, its fall-backs and its single-precision factors.

use super::*;

fn rng() -> impl FnMut() -> f64 {
    let mut seed = 12345u64;
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// A pseudo-random matrix with the structure of `blocks` (diagonally weighted so that it
/// is well conditioned, but with zero diagonal entries to need pivoting), as triplets.
/// Eliminated rows: a diagonal and two entries on their group's kept unknowns.
fn structured_matrix(blocks: &Blocks) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let mut rnd = rng();
    let (mut r, mut c, mut v) = (Vec::new(), Vec::new(), Vec::new());
    let mut push = |i: usize, j: usize, x: f64| {
        r.push(i);
        c.push(j);
        v.push(x);
    };
    for &i in &blocks.border {
        for &j in &blocks.border {
            push(i, j, rnd() + if i == j { 4.0 } else { 0.0 });
        }
    }
    for chain in &blocks.chains {
        for (g, grp) in chain.iter().enumerate() {
            let all = |gr: &BlockGroup| {
                gr.kept
                    .iter()
                    .chain(&gr.eliminated)
                    .copied()
                    .collect::<Vec<_>>()
            };
            for (a, &i) in grp.kept.iter().enumerate() {
                for (b, &j) in grp.kept.iter().enumerate() {
                    // The first unknown of a group has a zero diagonal: pivoting needed.
                    let d = if a == b && a > 0 { 6.0 } else { 0.0 };
                    let x = if a == 0 && b == 0 { 0.0 } else { rnd() + d };
                    push(i, j, x);
                }
                for &j in &grp.eliminated {
                    push(i, j, rnd());
                }
                for nbr in [g.wrapping_sub(1), g + 1] {
                    if let Some(o) = chain.get(nbr) {
                        for j in all(o) {
                            push(i, j, 0.5 * rnd());
                        }
                    }
                }
                if g == 0 || g + 1 == chain.len() {
                    for &j in &blocks.border {
                        push(i, j, 0.5 * rnd());
                        push(j, i, 0.5 * rnd());
                    }
                }
            }
            for (a, &i) in grp.eliminated.iter().enumerate() {
                push(i, i, 1.0 + 0.5 * rnd());
                let n = grp.kept.len();
                push(i, grp.kept[a % n], rnd());
                push(i, grp.kept[(a + 1) % n], rnd());
                if g == 0 {
                    // A border row on an eliminated column.
                    push(blocks.border[a % blocks.border.len()], i, rnd());
                }
            }
        }
    }
    // Determined and last pairs.
    for chain in &blocks.chains {
        for (g, grp) in chain.iter().enumerate() {
            let near: Vec<&BlockGroup> = (g.saturating_sub(1)..(g + 2).min(chain.len()))
                .map(|h| &chain[h])
                .collect();
            for (a, &(r, _)) in grp.determined.iter().enumerate() {
                for (b, &(_, c)) in grp.determined.iter().enumerate() {
                    // Zero diagonals ask for pivoting here too.
                    let x = if a == b { 0.0 } else { 3.0 + rnd() };
                    push(r, c, x);
                }
            }
            for &(_, c) in &grp.determined {
                for o in &near {
                    for &i in &o.kept {
                        push(i, c, rnd());
                    }
                }
                for &i in &grp.eliminated {
                    push(i, c, rnd());
                }
                if g == 0 {
                    push(blocks.border[1], c, rnd());
                }
            }
            for &(r, c) in &grp.last {
                push(r, c, 2.0 + rnd());
                for o in &near {
                    let cols = o.kept.iter().chain(&o.eliminated).copied();
                    for j in cols.chain(o.determined.iter().map(|p| p.1)) {
                        push(r, j, rnd());
                    }
                }
            }
        }
    }
    // A duplicate: entries add.
    push(blocks.border[0], blocks.border[0], 1.0);
    (r, c, v)
}

fn check_against_dense(blocks: Blocks, n: usize) {
    let (rows, cols, vals) = structured_matrix(&blocks);
    let mut dense = vec![vec![0.0; n]; n];
    for k in 0..vals.len() {
        dense[rows[k]][cols[k]] += vals[k];
    }
    let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks).unwrap();
    lu.factor(&rows, &cols, &vals).unwrap();
    assert_eq!(lu.fallbacks, 0, "a well-conditioned matrix fell back");
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let mut b: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum())
        .collect();
    let b0 = b.clone();
    lu.solve(&mut b);
    let res: f64 = (0..n)
        .map(|i| ((0..n).map(|j| dense[i][j] * b[j]).sum::<f64>() - b0[i]).abs())
        .fold(0.0, f64::max);
    assert!(res < 1e-12, "residual {res:e}");
    for i in 0..n {
        assert!((b[i] - x[i]).abs() < 1e-12, "x[{i}] = {} vs {}", b[i], x[i]);
    }
}

fn kept(v: Vec<Vec<usize>>) -> Vec<BlockGroup> {
    v.into_iter()
        .map(|kept| BlockGroup {
            kept,
            ..Default::default()
        })
        .collect()
}

#[test]
fn solves_an_arrowhead_of_chains_like_a_dense_lu() {
    // Border of 3 unknowns, chains of 4 and 2 groups of sizes 3 and 2, numbered out of order.
    let blocks = Blocks {
        border: vec![20, 0, 7],
        chains: vec![
            kept(vec![
                vec![1, 2, 3],
                vec![4, 5, 6],
                vec![8, 9, 10],
                vec![11, 12, 13],
            ]),
            kept(vec![vec![14, 15], vec![16, 17], vec![18, 19], vec![21, 22]]),
        ],
        alike: Vec::new(),
    };
    check_against_dense(blocks, 23);
}

/// Two chains over 34 unknowns, one or two eliminated unknowns in every group.
fn with_eliminated() -> Blocks {
    let g = |kept: Vec<usize>, eliminated: Vec<usize>| BlockGroup {
        kept,
        eliminated,
        ..Default::default()
    };
    Blocks {
        border: vec![20, 0, 7],
        chains: vec![
            vec![
                g(vec![1, 2, 3], vec![23, 24]),
                g(vec![4, 5, 6], vec![25]),
                g(vec![8, 9, 10], vec![26, 27]),
                g(vec![11, 12, 13], vec![28]),
            ],
            vec![
                g(vec![14, 15], vec![29]),
                g(vec![16, 17], vec![30, 31]),
                g(vec![18, 19], vec![32]),
                g(vec![21, 22], vec![33]),
            ],
        ],
        alike: Vec::new(),
    }
}

/// [`with_eliminated`] with two determined and one last pair in every group (their rows
/// and columns different unknowns, as a prescribed state's are), over 58 unknowns: every
/// kind of place.
fn with_every_kind() -> (Blocks, usize) {
    let mut blocks = with_eliminated();
    let mut next = 34;
    for chain in &mut blocks.chains {
        for grp in chain.iter_mut() {
            let (a, b, c) = (next, next + 1, next + 2);
            next += 3;
            // Unknown `a`'s row determines `b`, `b`'s row gives `a` last; `c` pairs
            // with itself.
            grp.determined = vec![(a, b), (c, c)];
            grp.last = vec![(b, a)];
        }
    }
    (blocks, next)
}

#[test]
fn determined_and_last_unknowns_solve_like_a_dense_lu() {
    let (blocks, n) = with_every_kind();
    check_against_dense(blocks, n);
}

/// A matrix added in parts in parallel at its recorded places
/// ([`StructuredLu::replay_parts`]) has the bits of the same parts added one after the
/// other; parts that are not the recorded ones are left to the serial adding, and a part
/// spanning two chains records no parts at all. The same for a matrix located in parts
/// ([`StructuredLu::add_parts`]), and for the first matrix, analysed in parts
/// ([`Analysis::add_parts`]).
#[test]
fn parts_added_in_parallel_sum_like_parts_added_in_turn() {
    let (blocks, n) = with_every_kind();
    let (mut rows, mut cols, mut vals) = structured_matrix(&blocks);
    // The parts: the border's entries, then each chain's (an entry belongs to the chain
    // of its row, or of its column on a border row), in the order of the list; each part
    // given for two "stages", the second with half the values.
    let chain_of = |i: usize| {
        blocks.chains.iter().position(|ch| {
            ch.iter().any(|g| {
                g.kept.contains(&i)
                    || g.eliminated.contains(&i)
                    || g.determined.iter().any(|p| p.0 == i || p.1 == i)
                    || g.last.iter().any(|p| p.0 == i || p.1 == i)
            })
        })
    };
    let part_of = |k: usize| {
        chain_of(rows[k])
            .or_else(|| chain_of(cols[k]))
            .map_or(0, |c| c + 1)
    };
    let count = 1 + blocks.chains.len();
    let mut parts: Vec<Vec<usize>> = (0..count)
        .map(|p| (0..vals.len()).filter(|&k| part_of(k) == p).collect())
        .collect();
    // Each chain's part also adds to border entries (as a tether's anchor torque does to
    // the hub's rows), in values whose sum depends on the order.
    let (b0, b1) = (blocks.border[0], blocks.border[1]);
    for (p, part) in parts.iter_mut().enumerate().skip(1) {
        for (r, c) in [(b0, b1), (b1, b1), (b0, b1)] {
            part.push(vals.len());
            rows.push(r);
            cols.push(c);
            vals.push(1.0 / (3.0 + p as f64) + 1e-3 * vals.len() as f64);
        }
    }
    let (rows, cols, vals) = (rows, cols, vals);
    let value = |stage: usize, k: usize| vals[k] * [1.0, 0.5][stage];
    // In turn; `merge`: chains 1 and 2 as one part.
    let in_turn = |lu: &mut StructuredLu, merge: bool| {
        lu.clear_values();
        for stage in 0..2 {
            for (p, part) in parts.iter().enumerate() {
                if !(merge && p == 2) {
                    lu.begin_part(stage, p.min(if merge { 1 } else { p }));
                }
                for &k in part {
                    lu.add(rows[k], cols[k], value(stage, k)).unwrap();
                }
            }
        }
        lu.factor_values().unwrap();
    };
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
    let solved = |lu: &mut StructuredLu| {
        let mut x = b.clone();
        lu.solve(&mut x);
        x
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let mut serial = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
        in_turn(&mut serial, false);
        in_turn(&mut serial, false);
        let expected = solved(&mut serial);
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
        lu.parallel = true;
        in_turn(&mut lu, false);
        assert_eq!(lu.parallel_parts(), Some(count));
        let (parts, rows, cols) = (&parts, &rows, &cols);
        let fill = |drop_last: bool| {
            move |p: usize, sink: &mut ReplaySink<'_>| {
                for stage in 0..2 {
                    sink.begin_part(stage, p);
                    let part = &parts[p];
                    let end = part.len() - usize::from(drop_last && p == 1 && stage == 1);
                    for &k in &part[..end] {
                        sink.add(rows[k], cols[k], value(stage, k))?;
                    }
                }
                Ok(())
            }
        };
        for _ in 0..2 {
            lu.clear_values();
            assert!(lu.replay_parts(fill(false)));
            lu.factor_values().unwrap();
            let x = solved(&mut lu);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
            }
        }
        // Stage 1 first: refused (a chain sums its terms in stage order).
        lu.clear_values();
        let reversed = lu.replay_parts(|p, sink| {
            for stage in [1, 0] {
                sink.begin_part(stage, p);
                for &k in &parts[p] {
                    sink.add(rows[k], cols[k], value(stage, k))?;
                }
            }
            Ok(())
        });
        assert!(!reversed);
        // One entry short: refused, the values cleared, the adding in turn still right.
        lu.clear_values();
        assert!(!lu.replay_parts(fill(true)));
        in_turn(&mut lu, false);
        let x = solved(&mut lu);
        for i in 0..n {
            assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
        }
        // Located in parts in parallel: recorded as in turn (the same places and parts),
        // or with nothing recorded; the same bits either way.
        let located = |p: usize, sink: &mut PartSink<'_, '_>| {
            for stage in 0..2 {
                sink.begin_part(stage, p);
                for &k in &parts[p] {
                    sink.add(rows[k], cols[k], value(stage, k))?;
                }
            }
            Ok(())
        };
        for unrecorded in [false, true] {
            let mut other = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
            other.parallel = true;
            if unrecorded {
                other.give_up();
            }
            other.clear_values();
            assert!(other.add_parts(count, located));
            other.factor_values().unwrap();
            if unrecorded {
                assert!(!other.replay && other.slots.is_empty());
            } else {
                assert!(other.replay);
                assert_eq!(other.slots, lu.slots);
                let (a, b) = (other.parts.as_ref().unwrap(), lu.parts.as_ref().unwrap());
                assert_eq!((&a.starts, &a.chain), (&b.starts, &b.chain));
            }
            let x = solved(&mut other);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
            }
        }
        // The first matrix, analysed in parts in parallel: the bits of the analysis of
        // the parts in turn.
        let mut first = StructuredLu::begin(n, blocks.clone()).unwrap();
        for stage in 0..2 {
            for part in parts.iter() {
                for &k in part {
                    first.add(rows[k], cols[k], value(stage, k)).unwrap();
                }
            }
        }
        let mut first = first.finish();
        first.factor_values().unwrap();
        let expected = solved(&mut first);
        let analyse = |stray: bool| {
            let mut a = StructuredLu::begin(n, blocks.clone()).unwrap();
            let whole = a.add_parts(count, |p, sink| {
                for stage in 0..2 {
                    sink.begin_part(stage, p);
                    for &k in &parts[p] {
                        sink.add(rows[k], cols[k], value(stage, k))?;
                    }
                    // Part 1 adding one of part 2's entries: refused.
                    if stray && p == 1 {
                        let k = parts[2][0];
                        sink.add(rows[k], cols[k], 0.0)?;
                    }
                }
                Ok(())
            });
            (whole, a)
        };
        let (whole, a) = analyse(false);
        assert!(whole);
        let mut lu = a.finish();
        lu.factor_values().unwrap();
        let x = solved(&mut lu);
        for i in 0..n {
            assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
        }
        assert!(!analyse(true).0);
        // Chains 1 and 2 in one part: no parts to add in parallel.
        let mut merged = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
        merged.parallel = true;
        in_turn(&mut merged, true);
        assert!(merged.replay);
        assert_eq!(merged.parallel_parts(), None);
    });
}

/// Later matrices of a pattern are added at the places recorded from the first one
/// added after the analysis, with the bits of a solver that locates every entry; a
/// matrix with fewer or more entries than the recorded one is still added right (its
/// entries located from then on).
#[test]
fn recorded_places_add_later_matrices_like_located_ones() {
    let (blocks, n) = with_every_kind();
    let (rows, cols, vals) = structured_matrix(&blocks);
    let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
    let check = |lu: &mut StructuredLu, rows: &[usize], cols: &[usize], vals: &[f64]| {
        lu.factor(rows, cols, vals).unwrap();
        // Its first matrix after the analysis: every entry located.
        let mut fresh = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
        fresh.factor(rows, cols, vals).unwrap();
        let (mut x, mut y) = (b.clone(), b.clone());
        lu.solve(&mut x);
        fresh.solve(&mut y);
        for i in 0..n {
            assert_eq!(x[i].to_bits(), y[i].to_bits(), "x[{i}]");
        }
    };
    for round in 0..3 {
        let scaled: Vec<f64> = vals
            .iter()
            .map(|v| v * (1.0 + 0.25 * round as f64))
            .collect();
        check(&mut lu, &rows, &cols, &scaled);
        // Recorded by the first, replayed by the others.
        assert!(lu.replay, "round {round}");
        assert_eq!(lu.slots.len(), vals.len());
    }
    // One entry more (a duplicate of the first): located, and the pattern is located
    // from then on.
    fn more<T: Copy>(v: &[T]) -> Vec<T> {
        [v, &v[..1]].concat()
    }
    check(&mut lu, &more(&rows), &more(&cols), &more(&vals));
    assert!(!lu.replay && lu.unrecorded && lu.slots.is_empty());
    check(&mut lu, &rows, &cols, &vals);
    // Fewer: the first ones replayed, then recording given up.
    let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
    check(&mut lu, &rows, &cols, &vals);
    let k = vals.len() - 1;
    check(&mut lu, &rows[..k], &cols[..k], &vals[..k]);
    assert!(!lu.replay && lu.unrecorded);
    check(&mut lu, &rows, &cols, &vals);
}

/// `A x` for the triplets.
fn apply(rows: &[usize], cols: &[usize], vals: &[f64], x: &[f64]) -> Vec<f64> {
    let mut b = vec![0.0; x.len()];
    for k in 0..vals.len() {
        b[rows[k]] += vals[k] * x[cols[k]];
    }
    b
}

/// The structured solve of `x_true` through the matrix of triplets `(rows, cols, vals)`
/// laid out as `blocks`: the largest error of the solution, and the factorisations that
/// fell back to the sparse LU.
fn solve_error(
    blocks: Blocks,
    (rows, cols, vals): (&[usize], &[usize], &[f64]),
    x_true: &[f64],
) -> (f64, u64) {
    let mut lu = StructuredLu::analyze(x_true.len(), rows, cols, blocks).unwrap();
    lu.factor(rows, cols, vals).unwrap();
    let mut x = apply(rows, cols, vals, x_true);
    lu.solve(&mut x);
    let err = x
        .iter()
        .zip(x_true)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    (err, lu.fallbacks)
}

/// A chain of two one-unknown groups, `[[p, 1], [1, 1]]`.
fn two_by_two(p: f64) -> (Blocks, [usize; 4], [usize; 4], [f64; 4]) {
    let blocks = Blocks {
        border: vec![],
        chains: vec![kept(vec![vec![0], vec![1]])],
        alike: Vec::new(),
    };
    (blocks, [0, 0, 1, 1], [0, 1, 0, 1], [p, 1.0, 1.0, 1.0])
}

/// `[[1e-12, 1], [1, 1]]` (condition number 2.6): without pivoting across its two groups
/// the second block becomes `1 - 1e12` and the solve is off by 7.5e-5; the growth check
/// sends it to the sparse LU, which pivots on the 1 and solves it to round-off.
#[test]
fn a_chain_whose_block_grows_by_1e12_is_solved_to_round_off_by_the_sparse_lu() {
    let (blocks, rows, cols, vals) = two_by_two(1e-12);
    let (err, fallbacks) = solve_error(blocks, (&rows, &cols, &vals), &[0.3, -0.7]);
    assert!(err < 1e-15, "error {err:e}");
    assert_eq!(fallbacks, 1);
}

/// `[[0, 1], [1, 1]]` is not singular (its inverse is `[[-1, 1], [1, 0]]`), but its first
/// group's block is: the sparse LU solves it.
#[test]
fn a_chain_with_an_exactly_zero_block_is_solved_by_the_sparse_lu() {
    let (blocks, rows, cols, vals) = two_by_two(0.0);
    let (err, fallbacks) = solve_error(blocks, (&rows, &cols, &vals), &[0.3, -0.7]);
    assert!(err < 1e-15, "error {err:e}");
    assert_eq!(fallbacks, 1);
}

/// A chain of three groups of three and a border of two, the last group's block singular
/// to 1e-15 (its first two rows equal on its kept columns, no entries on the group before,
/// so the elimination leaves it as it is) while the border's columns and rows make the
/// whole matrix well conditioned: the block's pivot fails [`PIVOT_MIN`] (no growth follows
/// it in the chain), and the sparse LU solves it to round-off. The counter counts each
/// factorisation.
#[test]
fn a_chain_with_a_near_singular_last_block_is_solved_by_the_sparse_lu() {
    let blocks = || Blocks {
        border: vec![9, 10],
        chains: vec![kept(vec![vec![0, 1, 2], vec![3, 4, 5], vec![6, 7, 8]])],
        alike: Vec::new(),
    };
    let mut rnd = rng();
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut push = |r: usize, c: usize, v: f64| {
        rows.push(r);
        cols.push(c);
        vals.push(v);
    };
    let group = |i: usize| i / 3;
    for r in 0..9 {
        for c in 0..9 {
            let (gr, gc) = (group(r), group(c));
            if gr == 2 && gc == 2 {
                // Rows 6 and 7 equal but for 1e-15; row 8 independent.
                let v = [[2.0, 1.0, -1.0], [2.0, 1.0, -1.0], [0.5, 3.0, 1.0]][r - 6][c - 6];
                push(r, c, v + if (r, c) == (7, 7) { 1e-15 } else { 0.0 });
            } else if gr == gc {
                push(r, c, rnd() + if r == c { 4.0 } else { 0.0 });
            } else if gr + 1 == gc || (gr == gc + 1 && gr != 2) {
                push(r, c, 0.5 * rnd());
            }
        }
    }
    // The border tells rows 6 and 7 (and their columns) apart.
    for (r, c, v) in [(6, 9, 1.0), (7, 10, -1.0), (9, 6, 1.0), (10, 7, 1.0)] {
        push(r, c, v);
    }
    for (r, c, v) in [(9, 9, 1.0), (10, 10, 1.0), (9, 10, 0.2), (10, 9, -0.3)] {
        push(r, c, v);
    }
    let x_true: Vec<f64> = (0..11).map(|i| (0.9 * i as f64).cos()).collect();
    let (err, fallbacks) = solve_error(blocks(), (&rows, &cols, &vals), &x_true);
    assert!(err < 1e-13, "error {err:e}");
    assert_eq!(fallbacks, 1);
    // Factorised again with the same solver: counted again, solved the same.
    let mut lu = StructuredLu::analyze(11, &rows, &cols, blocks()).unwrap();
    for k in 1..=2 {
        lu.factor(&rows, &cols, &vals).unwrap();
        assert_eq!(lu.fallbacks, k);
        assert_eq!(lu.factorizations, k);
    }
    let mut x = apply(&rows, &cols, &vals, &x_true);
    lu.solve(&mut x);
    let again = x
        .iter()
        .zip(&x_true)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(again < 1e-13, "error {again:e}");
}

/// Factors applied in single precision solve to about single precision's rounding times
/// the conditioning (this matrix: 5e-6 of the solution), and as the double ones when
/// asked for double.
#[test]
fn single_precision_factors_solve_to_their_rounding() {
    let n = 34;
    let (rows, cols, vals) = structured_matrix(&with_eliminated());
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let b = apply(&rows, &cols, &vals, &x);
    let mut solved = Vec::new();
    for p in [FactorPrecision::Double, FactorPrecision::Single] {
        let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
        lu.set_precision(p);
        lu.factor(&rows, &cols, &vals).unwrap();
        assert_eq!(lu.single(), p == FactorPrecision::Single);
        assert_eq!(lu.single_rejected, 0);
        let mut y = b.clone();
        lu.solve(&mut y);
        solved.push(y);
    }
    let err = |y: &[f64]| {
        y.iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    assert!(err(&solved[0]) < 1e-12, "double: {:e}", err(&solved[0]));
    let e = err(&solved[1]);
    assert!(e < 2e-5 && e > 1e-12, "single: {e:e}");
    // Auto keeps a matrix this small in double precision.
    let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
    lu.factor(&rows, &cols, &vals).unwrap();
    assert!(!lu.single());
    // A second matrix (twice the first: the solution halves) is rounded into the same
    // storage.
    let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
    lu.set_precision(FactorPrecision::Single);
    lu.factor(&rows, &cols, &vals).unwrap();
    let twice: Vec<f64> = vals.iter().map(|v| 2.0 * v).collect();
    lu.factor(&rows, &cols, &twice).unwrap();
    assert!(lu.single());
    let mut y = b.clone();
    lu.solve(&mut y);
    let e = y
        .iter()
        .zip(&x)
        .map(|(a, b)| (a - 0.5 * b).abs())
        .fold(0.0, f64::max);
    assert!(e < 2e-5, "second matrix: {e:e}");
    // Factorising again without assembling again would factorise the rounded values.
    assert!(lu.factor_values().is_err());
}

/// A chain whose rounded factors would solve it badly (two rows equal to 1e-9 of their
/// size) keeps its double factors, and the rejection is counted; the other chain's pass.
#[test]
fn badly_conditioned_factors_stay_double() {
    let n = 34;
    let (rows, cols, mut vals) = structured_matrix(&with_eliminated());
    // Rows 5 and 6 (chain 0, one group's, with the same pattern): row 6 := row 5 + 1e-9
    // row 6.
    let at = |r: usize, c: usize| (0..rows.len()).find(|&k| rows[k] == r && cols[k] == c);
    for k6 in (0..rows.len()).filter(|&k| rows[k] == 6) {
        let k5 = at(5, cols[k6]).unwrap();
        vals[k6] = vals[k5] + 1e-9 * vals[k6];
    }
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let b = apply(&rows, &cols, &vals, &x);
    let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
    lu.set_precision(FactorPrecision::Single);
    lu.factor(&rows, &cols, &vals).unwrap();
    assert!(
        !lu.chains[0].single,
        "chain 0's rounded factors should fail their check"
    );
    assert!(lu.chains[1].single);
    assert!(!lu.single());
    assert_eq!(lu.single_rejected, 1);
    let mut y = b.clone();
    lu.solve(&mut y);
    let r = apply(&rows, &cols, &vals, &y);
    let res = r
        .iter()
        .zip(&b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(res < 1e-5, "residual: {res:e}");
}

/// A fold block beyond single precision's range (an eliminated row of diagonal 1e-40 and
/// no other entries: `J_KE / d` ~ 1e40) keeps its chain double, whatever its blocks.
#[test]
fn factors_beyond_single_range_stay_double() {
    let n = 34;
    let (rows, cols, mut vals) = structured_matrix(&with_eliminated());
    for k in (0..rows.len()).filter(|&k| rows[k] == 23) {
        vals[k] = if cols[k] == 23 { 1e-40 } else { 0.0 };
    }
    let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
    lu.set_precision(FactorPrecision::Single);
    lu.factor(&rows, &cols, &vals).unwrap();
    assert!(!lu.chains[0].single);
    assert!(lu.chains[1].single);
    assert_eq!(lu.single_rejected, 1);
}

#[test]
fn eliminated_unknowns_are_condensed_exactly() {
    // As above, with one or two eliminated unknowns in every group.
    let blocks = with_eliminated();
    check_against_dense(blocks, 34);
}

#[test]
fn rejects_entries_outside_the_declared_structure() {
    let blocks = Blocks {
        border: vec![0],
        chains: vec![kept(vec![vec![1], vec![2], vec![3]])],
        alike: Vec::new(),
    };
    // Group 0 coupled to group 2.
    let err = StructuredLu::analyze(4, &[1, 0, 2, 3], &[3, 0, 2, 3], blocks).err();
    assert!(matches!(err, Some(LinearError::Symbolic(_))), "{err:?}");
    // An eliminated row with an entry in the next group.
    let blocks = Blocks {
        border: vec![0],
        chains: vec![vec![
            BlockGroup {
                kept: vec![1],
                eliminated: vec![2],
                ..Default::default()
            },
            BlockGroup {
                kept: vec![3],
                ..Default::default()
            },
        ]],
        alike: Vec::new(),
    };
    let err = StructuredLu::analyze(4, &[2, 2], &[2, 3], blocks).err();
    assert!(matches!(err, Some(LinearError::Symbolic(_))), "{err:?}");
}

/// Chains of `groups[c]` groups each with every kind of unknown, after a border of three:
/// chains of equal length have the same shape.
fn chains_of(groups: &[usize]) -> (Blocks, usize) {
    let mut next = 3;
    let mut take = |k: usize| {
        let v: Vec<usize> = (next..next + k).collect();
        next += k;
        v
    };
    let chains = groups
        .iter()
        .map(|&ng| {
            (0..ng)
                .map(|g| {
                    let kept = take(3);
                    let eliminated = take(1 + g % 2);
                    let d = take(3);
                    BlockGroup {
                        kept,
                        eliminated,
                        determined: vec![(d[0], d[1]), (d[2], d[2])],
                        last: vec![(d[1], d[0])],
                    }
                })
                .collect()
        })
        .collect();
    let blocks = Blocks {
        border: vec![0, 1, 2],
        chains,
        alike: Vec::new(),
    };
    (blocks, next)
}

/// Four chains of the same shape are solved side by side in lanes ([`super::lanes`]) to the
/// bits of solving them one by one, in double and in single precision; the chains after
/// them, of another shape, one by one. The solution is the dense LU's.
#[test]
fn chains_in_lanes_solve_to_the_bits_of_chains_one_by_one() {
    let (blocks, n) = chains_of(&[5, 5, 5, 5, 5, 4]);
    let (rows, cols, vals) = structured_matrix(&blocks);
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let b = apply(&rows, &cols, &vals, &x);
    for p in [FactorPrecision::Double, FactorPrecision::Single] {
        let (blocks, _) = chains_of(&[5, 5, 5, 5, 5, 4]);
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks).unwrap();
        lu.set_precision(p);
        lu.factor(&rows, &cols, &vals).unwrap();
        assert_eq!(lu.fallbacks, 0);
        assert_eq!(lu.single(), p == FactorPrecision::Single);
        assert!(
            lu.batches[0].is_some(),
            "the first four chains are in lanes"
        );
        assert!(
            lu.batches[1].is_none(),
            "two chains of different lengths are not"
        );
        let mut in_lanes = b.clone();
        lu.solve(&mut in_lanes);
        lu.batches.iter_mut().for_each(|b| *b = None);
        let mut one_by_one = b.clone();
        lu.solve(&mut one_by_one);
        for i in 0..n {
            assert_eq!(
                in_lanes[i].to_bits(),
                one_by_one[i].to_bits(),
                "{p:?}: x[{i}] = {} in lanes, {} one by one",
                in_lanes[i],
                one_by_one[i]
            );
        }
        let err = in_lanes
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // Single: the rounding (6e-8) times these random blocks' conditioning.
        let tol = if p == FactorPrecision::Double {
            1e-12
        } else {
            1e-4
        };
        assert!(err < tol, "{p:?}: {err:e}");
    }
}

/// A rotation by `a` about the axis `(1, 2, 3)` normalised, row-major.
fn rotation(a: f64) -> [[f64; 3]; 3] {
    let n = 14f64.sqrt();
    let (x, y, z) = (1.0 / n, 2.0 / n, 3.0 / n);
    let (s, c) = a.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

#[test]
fn chains_like_a_leader_solve_with_its_factors_turned() {
    // Two leaders and nine chains like them, taking turns as a sail's tethers do (chain c
    // like leader c % 2), each its blocks turned by its own rotation (`T M T^T`, every
    // 3-vector: a group's two kept ones and its eliminated one, beside an eliminated scalar),
    // and its own border couplings: solved with its leader's factors, turned, side by side with
    // up to three others of its leader (five of the first: four, then one alone), the solution
    // is the dense LU's.
    const GROUPS: usize = 3;
    const PER: usize = 10; // 6 kept, then 3 + 1 eliminated
    let (nb, nc) = (3, 11);
    let n = nb + nc * GROUPS * PER;
    let at = |c: usize, local: usize| nb + c * GROUPS * PER + local;
    let mut rnd = rng();
    // Each leader's own blocks, dense over its local unknowns.
    let len = GROUPS * PER;
    let mut leader_blocks = || {
        let mut m = vec![vec![0.0; len]; len];
        for g in 0..GROUPS {
            let o = g * PER;
            for i in 0..6 {
                for h in g.saturating_sub(1)..(g + 2).min(GROUPS) {
                    for j in 0..PER {
                        m[o + i][h * PER + j] = 0.5 * rnd();
                    }
                }
                m[o + i][o + i] += 6.0;
                // Eliminated rows: a diagonal (the same on a 3-vector) and their group's kept.
                for e in 0..4 {
                    m[o + 6 + e][o + i] = rnd();
                }
            }
            for e in 0..3 {
                m[o + 6 + e][o + 6 + e] = 1.3;
            }
            m[o + 9][o + 9] = 1.7;
        }
        m
    };
    let ms = [leader_blocks(), leader_blocks()];
    let turns: Vec<[[f64; 3]; 3]> = (0..nc).map(|c| rotation(0.4 + 0.9 * c as f64)).collect();
    // T of chain c as a dense matrix over its local unknowns.
    let t_of = |c: usize| {
        let mut t = vec![vec![0.0; len]; len];
        for g in 0..GROUPS {
            for v in [0, 3, 6] {
                let o = g * PER + v;
                for i in 0..3 {
                    for j in 0..3 {
                        t[o + i][o + j] = if c < 2 {
                            f64::from(u8::from(i == j))
                        } else {
                            turns[c][i][j]
                        };
                    }
                }
            }
            t[g * PER + 9][g * PER + 9] = 1.0;
        }
        t
    };
    let mut dense = vec![vec![0.0; n]; n];
    for c in 0..nc {
        let (t, m) = (t_of(c), &ms[c % 2]);
        for i in 0..len {
            for j in 0..len {
                let v: f64 = (0..len)
                    .flat_map(|p| (0..len).map(move |q| (p, q)))
                    .filter(|&(p, q)| t[i][p] != 0.0 && t[j][q] != 0.0)
                    .map(|(p, q)| t[i][p] * m[p][q] * t[j][q])
                    .sum();
                dense[at(c, i)][at(c, j)] = if v.abs() > 1e-13 { v } else { 0.0 };
            }
        }
        // Its own couplings to the border: its first group's kept rows and columns, and a
        // border row on an eliminated column.
        for i in 0..6 {
            for b in 0..nb {
                dense[at(c, i)][b] = 0.5 * rnd();
                dense[b][at(c, i)] = 0.5 * rnd();
            }
        }
        dense[1][at(c, 7)] = rnd();
    }
    for i in 0..nb {
        for j in 0..nb {
            dense[i][j] = rnd() + if i == j { 40.0 } else { 0.0 };
        }
    }
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in 0..n {
            // (A turned diagonal leaves round-off off it: no entry.)
            if dense[i][j].abs() > 1e-13 {
                rows.push(i);
                cols.push(j);
                vals.push(dense[i][j]);
            }
        }
    }
    let blocks = Blocks {
        border: (0..nb).collect(),
        chains: (0..nc)
            .map(|c| {
                (0..GROUPS)
                    .map(|g| BlockGroup {
                        kept: (0..6).map(|i| at(c, g * PER + i)).collect(),
                        eliminated: (6..10).map(|i| at(c, g * PER + i)).collect(),
                        ..Default::default()
                    })
                    .collect()
            })
            .collect(),
        alike: (0..nc)
            .map(|c| {
                (c > 1).then_some(super::Like {
                    leader: c % 2,
                    turn: turns[c],
                })
            })
            .collect(),
    };
    let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks).unwrap();
    assert_eq!(lu.leaders, 2, "the chains were not taken as alike");
    let side_by_side: Vec<(usize, &[usize])> = (lu.followers.iter())
        .map(|f| (f.leader, &f.chains[..]))
        .collect();
    let expected: [(usize, &[usize]); 3] = [(0, &[2, 4, 6, 8]), (1, &[3, 5, 7, 9]), (0, &[10])];
    assert_eq!(side_by_side, expected);
    lu.factor(&rows, &cols, &vals).unwrap();
    assert_eq!(lu.fallbacks, 0);
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let mut b = apply(&rows, &cols, &vals, &x);
    let b0 = b.clone();
    lu.solve(&mut b);
    let worst = (0..n).map(|i| (b[i] - x[i]).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-11, "off by {worst:e}");
    // Twice the matrix, added at the places the first recorded (the followers' blocks,
    // fold blocks and last rows dropped): half the solution.
    let twice: Vec<f64> = vals.iter().map(|v| 2.0 * v).collect();
    lu.factor(&rows, &cols, &twice).unwrap();
    assert!(
        lu.replay,
        "the second matrix was not added at recorded places"
    );
    assert_eq!(lu.fallbacks, 0);
    let mut b = b0;
    lu.solve(&mut b);
    let worst = (0..n)
        .map(|i| (2.0 * b[i] - x[i]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-11, "replayed, off by {worst:e}");
}
