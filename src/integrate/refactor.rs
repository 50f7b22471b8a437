//! Refactorisation along a known pivot sequence (what KLU calls `refactor`): faer's simplicial
//! LU (left-looking Gilbert-Peierls with partial pivoting by rows) replayed on a new matrix of
//! the same pattern. Each column's sparse triangular solve visits the rows that faer's
//! depth-first search found for it, in the same order, so the replay does faer's
//! floating-point operations in faer's order and gives its factors to the bit, without the
//! searches (most of a factorisation of these small, filled patterns; BENCHMARKS.md). Where
//! the new values would make faer pick another pivot the replay stops, and the caller
//! factorises afresh (and records that one).

use faer::sparse::linalg::lu::simplicial::SimplicialLu;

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

/// A factorisation's pivot sequence, the rows each column's solve visits, and the factors'
/// layout, with room for new values.
pub(super) struct Replay {
    /// Per factor column `j`: the column of `A` it factors (faer's column permutation).
    a_col: Vec<u32>,
    /// Per factor column: the rows its solve visits, in faer's (topological) order.
    reach_ptr: Vec<u32>,
    reach: Vec<u32>,
    /// The factor column at which each row became a pivot (faer's `row_perm_inv`), and each
    /// column's pivot row (`row_perm`).
    pivot_col: Vec<u32>,
    pivot_row: Vec<u32>,
    /// `L` by columns, its rows in the matrix's numbering (the pivot first), and in faer's
    /// (pivot order) for the solve; values as the last replay made them.
    l_ptr: Vec<usize>,
    l_row: Vec<u32>,
    l_row_pivot: Vec<usize>,
    l_val: Vec<f64>,
    /// `U` by columns in faer's layout (the diagonal last).
    u_ptr: Vec<usize>,
    u_row: Vec<usize>,
    u_val: Vec<f64>,
    x: Vec<f64>,
}

impl Replay {
    /// Record the factorisation `lu` (with its row permutation `row_perm` / `row_perm_inv`)
    /// of a matrix with column pointers `a_ptr` and row indices `a_row`, factored in the
    /// column order `col_perm`.
    pub fn record(
        lu: &SimplicialLu<usize, f64>,
        row_perm: &[usize],
        row_perm_inv: &[usize],
        col_perm: &[usize],
        a_ptr: &[usize],
        a_row: &[usize],
    ) -> Self {
        let n = row_perm.len();
        let idx = |v: usize| u32::try_from(v).expect("LU of more than 2^32 entries");
        let (l, u) = (lu.l_factor_unsorted(), lu.u_factor_unsorted());
        let l_ptr = l.col_ptr().to_vec();
        let l_row_pivot = l.row_idx().to_vec();
        let l_row: Vec<u32> = l_row_pivot.iter().map(|&i| idx(row_perm[i])).collect();
        let pivot_col: Vec<u32> = row_perm_inv.iter().map(|&c| idx(c)).collect();
        // faer's search for column `j`, on `L`'s first `j` columns: from each row of `A`'s
        // column in turn, depth first through the columns of rows already pivots, each row
        // placed when its search is done, the finished ones filling `xi` from the back.
        let mut reach_ptr = Vec::with_capacity(n + 1);
        let mut reach = Vec::new();
        let mut marked = vec![0u32; n];
        let mut xi = vec![0u32; n];
        let mut stack = vec![0usize; n];
        reach_ptr.push(0);
        for j in 0..n {
            let mark = idx(j + 1);
            let mut tail = n;
            let pj = col_perm[j];
            for &b in &a_row[a_ptr[pj]..a_ptr[pj + 1]] {
                if marked[b] >= mark {
                    continue;
                }
                let mut head = 1usize;
                xi[0] = idx(b);
                'dfs: while head > 0 {
                    let b = xi[head - 1] as usize;
                    let pb = pivot_col[b] as usize;
                    let range = if pb < j {
                        l_ptr[pb]..l_ptr[pb + 1]
                    } else {
                        0..0
                    };
                    if marked[b] < mark {
                        marked[b] = mark;
                        stack[head - 1] = range.start;
                    }
                    for ptr in stack[head - 1]..range.end {
                        let i = l_row[ptr] as usize;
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
            reach.extend_from_slice(&xi[tail..]);
            reach_ptr.push(idx(reach.len()));
        }
        Self {
            a_col: col_perm.iter().map(|&c| idx(c)).collect(),
            reach_ptr,
            reach,
            pivot_col,
            pivot_row: row_perm.iter().map(|&r| idx(r)).collect(),
            l_ptr,
            l_row,
            l_row_pivot,
            l_val: l.val().to_vec(),
            u_ptr: u.col_ptr().to_vec(),
            u_row: u.row_idx().to_vec(),
            u_val: u.val().to_vec(),
            x: vec![0.0; n],
        }
    }

    /// The factors the last replay made (or the recorded ones), rows in pivot order.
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

    /// Factor the matrix with values `a_val` (the recorded pattern's) along the recorded
    /// pivots; `false` (factors unusable) where faer would have pivoted elsewhere.
    pub fn run(&mut self, a_ptr: &[usize], a_row: &[usize], a_val: &[f64]) -> bool {
        let n = self.pivot_row.len();
        let x = &mut self.x;
        for j in 0..n {
            let pj = self.a_col[j] as usize;
            for p in a_ptr[pj]..a_ptr[pj + 1] {
                x[a_row[p]] += a_val[p];
            }
            let reach = &self.reach[self.reach_ptr[j] as usize..self.reach_ptr[j + 1] as usize];
            for &i in reach {
                let k = self.pivot_col[i as usize] as usize;
                if k >= j {
                    continue;
                }
                let xi = x[i as usize];
                let range = self.l_ptr[k] + 1..self.l_ptr[k + 1];
                for (&r, &v) in self.l_row[range.clone()].iter().zip(&self.l_val[range]) {
                    x[r as usize] -= v * xi;
                }
            }
            // faer's choice: the first largest magnitude among the rows not yet pivots.
            let mut best = n;
            let mut best_val = -1.0f64;
            let mut u_pos = self.u_ptr[j];
            for &i in reach {
                let xi = x[i as usize];
                if self.pivot_col[i as usize] as usize >= j {
                    let val = xi.abs();
                    if matches!(
                        val.partial_cmp(&best_val),
                        None | Some(core::cmp::Ordering::Greater)
                    ) {
                        best = i as usize;
                        best_val = val;
                    }
                } else {
                    self.u_val[u_pos] = xi;
                    u_pos += 1;
                }
            }
            if best != self.pivot_row[j] as usize {
                for &i in reach {
                    x[i as usize] = 0.0;
                }
                return false;
            }
            let x_piv = x[best];
            let x_piv_inv = x_piv.recip();
            self.u_val[u_pos] = x_piv;
            let mut l_pos = self.l_ptr[j];
            self.l_val[l_pos] = 1.0;
            l_pos += 1;
            for &i in reach {
                if self.pivot_col[i as usize] as usize > j {
                    self.l_val[l_pos] = x[i as usize] * x_piv_inv;
                    l_pos += 1;
                }
                x[i as usize] = 0.0;
            }
        }
        true
    }
}
