//! The numeric LU of the sparse solver: faer's simplicial left-looking LU (Gilbert-Peierls,
//! partial pivoting by rows), operation for operation, so its factors are faer's to the bit
//! (tested against faer), plus what faer lacks, a refactorisation along the last pivot
//! sequence (what KLU calls `refactor`). Each column's sparse triangular solve visits the
//! rows its depth-first search found, in the search's order; a refactorisation of a matrix of
//! the same pattern visits the recorded ones without searching (most of a factorisation of
//! these small, filled patterns: case E adaptive spent 55 % of its run in faer's
//! factorisation, BENCHMARKS.md). At the first column whose new values make another row the
//! pivot, it searches again from there on, as a fresh factorisation would.

/// One triangle by columns as faer lays it out: column pointers, rows, values.
pub(super) struct Columns<'a> {
    pub ptr: &'a [usize],
    pub row: &'a [usize],
    pub val: &'a [f64],
}

impl<'a> Columns<'a> {
    /// Column `j`'s rows and values.
    pub fn col(&self, j: usize) -> (&'a [usize], &'a [f64]) {
        let r = self.ptr[j]..self.ptr[j + 1];
        (&self.row[r.clone()], &self.val[r])
    }
}

/// A matrix's CSC pattern and values.
pub(super) struct Csc<'a> {
    pub ptr: &'a [usize],
    pub row: &'a [usize],
    pub val: &'a [f64],
}

/// What a factorisation did to the pivot sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Pivots {
    /// Those of the last factorisation: the factors' layout is unchanged.
    Kept,
    /// New from some column on (or the first factorisation).
    Moved,
}

/// The factors `P A Q = L U` with, per column, the rows its solve visits.
pub(super) struct Numeric {
    n: usize,
    /// Per factor column `j`: the column of `A` it factors (the column permutation).
    a_col: Vec<usize>,
    /// Columns factored so far with a known pivot (0 before the first factorisation).
    done: usize,
    /// Per factor column: the rows its solve visits, in the search's (topological) order.
    reach_ptr: Vec<usize>,
    reach: Vec<u32>,
    /// The factor column at which each row became a pivot (`NONE`: not yet), and each
    /// column's pivot row: faer's `row_perm_inv` and `row_perm`.
    pivot_col: Vec<u32>,
    pivot_row: Vec<u32>,
    /// `L` by columns (unit diagonal first), rows in the matrix's numbering and, for the
    /// solve, in pivot order; `U` by columns (diagonal last), rows in pivot order.
    l_ptr: Vec<usize>,
    l_row: Vec<u32>,
    l_row_pivot: Vec<usize>,
    l_val: Vec<f64>,
    u_ptr: Vec<usize>,
    u_row: Vec<usize>,
    u_val: Vec<f64>,
    /// Scratch: the column being solved, search marks, the search's stack.
    x: Vec<f64>,
    marked: Vec<u32>,
    xi: Vec<u32>,
    stack: Vec<usize>,
}

const NONE: u32 = u32::MAX;

fn idx(v: usize) -> u32 {
    u32::try_from(v).expect("LU of more than 2^32 rows")
}

impl Numeric {
    /// For an `n x n` matrix factored in the column order `col_perm` (`A`'s column of each
    /// factor column).
    pub fn new(col_perm: &[usize]) -> Self {
        let n = col_perm.len();
        assert!(n < NONE as usize, "LU of more than 2^32 rows");
        Self {
            n,
            a_col: col_perm.to_vec(),
            done: 0,
            reach_ptr: vec![0],
            reach: Vec::new(),
            pivot_col: vec![NONE; n],
            pivot_row: vec![NONE; n],
            l_ptr: vec![0],
            l_row: Vec::new(),
            l_row_pivot: Vec::new(),
            l_val: Vec::new(),
            u_ptr: vec![0],
            u_row: Vec::new(),
            u_val: Vec::new(),
            x: vec![0.0; n],
            marked: vec![0; n],
            xi: vec![0; n],
            stack: vec![0; n],
        }
    }

    pub fn l(&self) -> Columns<'_> {
        Columns {
            ptr: &self.l_ptr,
            row: &self.l_row_pivot,
            val: &self.l_val,
        }
    }

    pub fn u(&self) -> Columns<'_> {
        Columns {
            ptr: &self.u_ptr,
            row: &self.u_row,
            val: &self.u_val,
        }
    }

    /// Each factor row's row of `A` (faer's `row_perm`).
    pub fn row_perm(&self) -> &[u32] {
        &self.pivot_row
    }

    /// Factor `a` (of the pattern this was made for): along the last pivot sequence while it
    /// holds, searching afresh from the first column where it does not.
    pub fn factor(&mut self, a: &Csc) -> Result<Pivots, usize> {
        let n = self.n;
        let mut pivots = if self.done == n {
            Pivots::Kept
        } else {
            // No (complete) sequence to follow: search every column.
            self.pivot_col.fill(NONE);
            self.marked.fill(0);
            Pivots::Moved
        };
        for j in 0..n {
            let pj = self.a_col[j];
            for p in a.ptr[pj]..a.ptr[pj + 1] {
                self.x[a.row[p]] += a.val[p];
            }
            if pivots == Pivots::Moved {
                self.search(j, &a.row[a.ptr[pj]..a.ptr[pj + 1]]);
            }
            let reach = self.reach_ptr[j]..self.reach_ptr[j + 1];
            for r in reach.clone() {
                let i = self.reach[r] as usize;
                let k = self.pivot_col[i];
                if k as usize >= j {
                    continue;
                }
                let xi = self.x[i];
                let col = self.l_ptr[k as usize] + 1..self.l_ptr[k as usize + 1];
                for (&li, &lv) in self.l_row[col.clone()].iter().zip(&self.l_val[col]) {
                    self.x[li as usize] -= lv * xi;
                }
            }
            // The first largest magnitude among the rows not yet pivots (`NONE` is above
            // every column, and so is a later pivot of the recorded sequence).
            let mut best = n;
            let mut best_val = -1.0f64;
            for r in reach.clone() {
                let i = self.reach[r] as usize;
                if self.pivot_col[i] as usize >= j {
                    let val = self.x[i].abs();
                    if matches!(
                        val.partial_cmp(&best_val),
                        None | Some(core::cmp::Ordering::Greater)
                    ) {
                        best = i;
                        best_val = val;
                    }
                }
            }
            if best == n {
                for r in reach {
                    self.x[self.reach[r] as usize] = 0.0;
                }
                self.done = j;
                return Err(j);
            }
            if pivots == Pivots::Kept && best != self.pivot_row[j] as usize {
                // Another pivot from here on: forget the sequence's rest, and its layout.
                pivots = Pivots::Moved;
                self.marked.fill(0);
                for c in &mut self.pivot_col {
                    if *c != NONE && *c as usize >= j {
                        *c = NONE;
                    }
                }
                self.reach.truncate(self.reach_ptr[j + 1]);
                self.reach_ptr.truncate(j + 2);
                self.l_ptr.truncate(j + 1);
                self.u_ptr.truncate(j + 1);
            }
            if pivots == Pivots::Moved {
                self.pivot_col[best] = idx(j);
                self.pivot_row[j] = idx(best);
                self.store_moved(j, best);
            } else {
                self.store_kept(j, best);
            }
        }
        if pivots == Pivots::Moved {
            self.l_row_pivot.clear();
            let pc = &self.pivot_col;
            self.l_row_pivot
                .extend(self.l_row.iter().map(|&i| pc[i as usize] as usize));
        }
        self.done = n;
        Ok(pivots)
    }

    /// faer's depth-first search for column `j` from the rows `b` of `A`'s column, through
    /// the columns of rows already pivots: each row placed when its search is done, the
    /// finished ones filling `xi` from the back; appended to `reach`.
    fn search(&mut self, j: usize, b: &[usize]) {
        let n = self.n;
        let mark = idx(j + 1);
        let mut tail = n;
        let (marked, xi, stack) = (&mut self.marked, &mut self.xi, &mut self.stack);
        for &b in b {
            if marked[b] >= mark {
                continue;
            }
            let mut head = 1usize;
            xi[0] = idx(b);
            'dfs: while head > 0 {
                let b = xi[head - 1] as usize;
                let pb = self.pivot_col[b] as usize;
                let range = if pb < j {
                    self.l_ptr[pb]..self.l_ptr[pb + 1]
                } else {
                    0..0
                };
                if marked[b] < mark {
                    marked[b] = mark;
                    stack[head - 1] = range.start;
                }
                for ptr in stack[head - 1]..range.end {
                    let i = self.l_row[ptr] as usize;
                    if marked[i] == mark {
                        continue;
                    }
                    stack[head - 1] = ptr;
                    xi[head] = idx(i);
                    head += 1;
                    continue 'dfs;
                }
                head -= 1;
                tail -= 1;
                xi[tail] = idx(b);
            }
        }
        self.reach.truncate(self.reach_ptr[j]);
        self.reach.extend_from_slice(&xi[tail..]);
        self.reach_ptr.truncate(j + 1);
        self.reach_ptr.push(self.reach.len());
    }

    /// Column `j` of `U` and `L` from the solved column in `x` (cleared), pivot `best`, laid
    /// out as faer does: `U`'s rows in the order visited, its diagonal last; `L`'s pivot row
    /// first (1), then the rows not yet pivots as visited, divided by the pivot (as a product
    /// with its reciprocal).
    fn store_moved(&mut self, j: usize, best: usize) {
        let reach = self.reach_ptr[j]..self.reach_ptr[j + 1];
        let (l0, u0) = (self.l_ptr[j], self.u_ptr[j]);
        self.l_row.truncate(l0);
        self.l_val.truncate(l0);
        self.u_row.truncate(u0);
        self.u_val.truncate(u0);
        for r in reach.clone() {
            let i = self.reach[r] as usize;
            if (self.pivot_col[i] as usize) < j {
                self.u_row.push(self.pivot_col[i] as usize);
                self.u_val.push(self.x[i]);
            }
        }
        let x_piv = self.x[best];
        let x_piv_inv = x_piv.recip();
        self.u_row.push(j);
        self.u_val.push(x_piv);
        self.u_ptr.truncate(j + 1);
        self.u_ptr.push(self.u_val.len());
        self.l_row.push(idx(best));
        self.l_val.push(1.0);
        for r in reach {
            let i = self.reach[r] as usize;
            if self.pivot_col[i] == NONE {
                self.l_row.push(idx(i));
                self.l_val.push(self.x[i] * x_piv_inv);
            }
            self.x[i] = 0.0;
        }
        self.l_ptr.truncate(j + 1);
        self.l_ptr.push(self.l_val.len());
    }

    /// [`Self::store_moved`] into the recorded layout (same pivot, same rows).
    fn store_kept(&mut self, j: usize, best: usize) {
        let reach = self.reach_ptr[j]..self.reach_ptr[j + 1];
        let mut u_pos = self.u_ptr[j];
        for r in reach.clone() {
            let i = self.reach[r] as usize;
            if (self.pivot_col[i] as usize) < j {
                self.u_val[u_pos] = self.x[i];
                u_pos += 1;
            }
        }
        let x_piv = self.x[best];
        let x_piv_inv = x_piv.recip();
        self.u_val[u_pos] = x_piv;
        let mut l_pos = self.l_ptr[j];
        self.l_val[l_pos] = 1.0;
        l_pos += 1;
        for r in reach {
            let i = self.reach[r] as usize;
            if self.pivot_col[i] as usize > j {
                self.l_val[l_pos] = self.x[i] * x_piv_inv;
                l_pos += 1;
            }
            self.x[i] = 0.0;
        }
    }
}
