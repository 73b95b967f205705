//! Min-cost rectangular linear assignment (the shared solver of trackers and metrics).
//!
//! The solver is the shortest-augmenting-path method of D. F. Crouse, "On implementing 2D
//! rectangular assignment algorithms" (IEEE TAES 52(4), 2016), in the exact variant that SciPy's
//! `scipy.optimize.linear_sum_assignment` implements: same scan order of the free columns, same
//! tie-breaking towards unassigned columns, same dual updates and the same handling of tall
//! matrices (solved on the transpose, pairs returned sorted by row). TrackEval's metrics depend on
//! which of several equal-cost optima is picked, so matching SciPy pair for pair matters.
//!
//! The cost-limited variant that ByteTrack calls through `lap.lapjv(cost, extend_cost=True,
//! cost_limit=limit)` is in [`super::limited`].

use crate::{Error, Result};

const NONE: usize = usize::MAX;

/// Assigned `(row, col)` pairs, sorted by row.
pub type Pairs = Vec<(usize, usize)>;

/// Reusable scratch buffers for [`Solver::solve`], so that repeated solves (one per frame in the
/// metrics and trackers) do not allocate.
#[derive(Debug, Default, Clone)]
pub struct Solver {
    work: Vec<f64>,
    u: Vec<f64>,
    col4row: Vec<usize>,
    /// The rows and the columns the current search reached, in the order it reached them.
    reached_rows: Vec<usize>,
    reached_cols: Vec<usize>,
    cols: Vec<Col>,
    remaining: Vec<usize>,
}

/// Per-column state of the search, kept together for locality.
#[derive(Debug, Clone, Copy)]
struct Col {
    /// Dual variable.
    v: f64,
    /// Shortest path cost found so far in the current search.
    shortest: f64,
    /// Predecessor row on that path.
    path: usize,
    /// Row assigned to the column, or `NONE`.
    row4col: usize,
}

impl Solver {
    /// A solver with empty buffers; they grow to the largest problem solved.
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves the min-cost assignment of the row-major `rows` x `cols` matrix `cost` and writes
    /// the `min(rows, cols)` assigned `(row, col)` pairs into `out` (cleared first), sorted by row.
    ///
    /// Errors on a length mismatch, NaN or `-inf` entries, and on an infeasible matrix (no
    /// complete assignment of finite cost); `+inf` entries are forbidden pairs.
    pub fn solve(&mut self, cost: &[f64], rows: usize, cols: usize, out: &mut Pairs) -> Result<()> {
        self.run(cost, (rows, cols), false, out)
    }

    /// Like [`Solver::solve`], maximising the total instead (SciPy's `maximize=True`: the
    /// matrix is negated, which is exact in floating point).
    pub fn solve_max(
        &mut self,
        score: &[f64],
        rows: usize,
        cols: usize,
        out: &mut Pairs,
    ) -> Result<()> {
        self.run(score, (rows, cols), true, out)
    }

    fn run(
        &mut self,
        cost: &[f64],
        dims: (usize, usize),
        neg: bool,
        out: &mut Pairs,
    ) -> Result<()> {
        let (rows, cols) = dims;
        out.clear();
        if rows.checked_mul(cols) != Some(cost.len()) {
            let n = cost.len();
            return Err(Error::Invalid(format!(
                "assignment: {n} costs for a {rows} x {cols} matrix"
            )));
        }
        // Like SciPy, solve a tall matrix on its transpose, in a (possibly negated) copy; a
        // wide one to minimise is solved as it is.
        let transpose = cols < rows;
        let (nr, nc) = if transpose { (cols, rows) } else { dims };
        if transpose || neg {
            let mut work = std::mem::take(&mut self.work);
            work.clear();
            let sign = if neg { -1.0 } else { 1.0 };
            if transpose {
                let column = |j| (0..rows).map(move |i| sign * cost[i * cols + j]);
                work.extend((0..cols).flat_map(column));
            } else {
                work.extend(cost.iter().map(|&c| sign * c));
            }
            let solved = self.solve_wide(&work, nr, nc);
            self.work = work;
            solved?;
        } else {
            self.solve_wide(cost, nr, nc)?;
        }
        let pairs = self.col4row[..nr].iter().enumerate();
        if transpose {
            // col4row of the transpose maps each original column to its original row.
            out.extend(pairs.map(|(c, &r)| (r, c)));
            out.sort_unstable();
        } else {
            out.extend(pairs.map(|(r, &c)| (r, c)));
        }
        Ok(())
    }

    /// Core solve for `nr <= nc` on a row-major `nr` x `nc` matrix; fills `self.col4row`.
    fn solve_wide(&mut self, cost: &[f64], nr: usize, nc: usize) -> Result<()> {
        if let Some(bad) = cost.iter().find(|c| c.is_nan() || **c == f64::NEG_INFINITY) {
            return Err(Error::Invalid(format!("assignment: invalid cost {bad}")));
        }
        reset(&mut self.u, nr, 0.0);
        reset(&mut self.col4row, nr, NONE);
        reset(&mut self.remaining, nc, 0);
        let free = Col {
            v: 0.0,
            shortest: f64::INFINITY,
            path: NONE,
            row4col: NONE,
        };
        reset(&mut self.cols, nc, free);
        for cur in 0..nr {
            let (sink, min_val) = self.augmenting_path(cost, nc, cur)?;
            // Dual update, of the rows and columns the search reached only (each entry's
            // update depends on its own values alone, so the order does not matter).
            self.u[cur] += min_val;
            for &i in self.reached_rows.iter().filter(|&&i| i != cur) {
                self.u[i] += min_val - self.cols[self.col4row[i]].shortest;
            }
            for &j in &self.reached_cols {
                let col = &mut self.cols[j];
                col.v -= min_val - col.shortest;
            }
            // Augment along the alternating path that ends at `sink`.
            let mut j = sink;
            loop {
                let i = self.cols[j].path;
                self.cols[j].row4col = i;
                std::mem::swap(&mut self.col4row[i], &mut j);
                if i == cur {
                    break;
                }
            }
        }
        Ok(())
    }

    /// Dijkstra-like search for the shortest augmenting path from row `start`; returns the sink
    /// column and the path length.
    fn augmenting_path(&mut self, cost: &[f64], nc: usize, start: usize) -> Result<(usize, f64)> {
        let mut min_val = 0.0;
        let mut num_remaining = nc;
        // Reverse order, as SciPy does, so that a constant matrix yields the identity.
        for (it, slot) in self.remaining.iter_mut().enumerate() {
            *slot = nc - it - 1;
        }
        for col in &mut self.cols {
            col.shortest = f64::INFINITY;
        }
        self.reached_rows.clear();
        self.reached_cols.clear();
        let cols = &mut self.cols[..nc];
        let mut i = start;
        loop {
            let mut index = NONE;
            let mut lowest = f64::INFINITY;
            self.reached_rows.push(i);
            let row = &cost[i * nc..(i + 1) * nc];
            let ui = self.u[i];
            for (it, &j) in self.remaining[..num_remaining].iter().enumerate() {
                let col = &mut cols[j];
                let r = min_val + row[j] - ui - col.v;
                if r < col.shortest {
                    col.path = i;
                    col.shortest = r;
                }
                let s = col.shortest;
                if s < lowest || (s == lowest && col.row4col == NONE) {
                    lowest = s;
                    index = it;
                }
            }
            min_val = lowest;
            if min_val == f64::INFINITY || index == NONE {
                return Err(Error::Invalid(
                    "assignment: cost matrix is infeasible (no complete finite assignment)".into(),
                ));
            }
            let j = self.remaining[index];
            self.reached_cols.push(j);
            num_remaining -= 1;
            self.remaining[index] = self.remaining[num_remaining];
            if cols[j].row4col == NONE {
                return Ok((j, min_val));
            }
            i = cols[j].row4col;
        }
    }
}

fn reset<T: Copy>(buf: &mut Vec<T>, len: usize, value: T) {
    buf.clear();
    buf.resize(len, value);
}

/// Min-cost assignment of a row-major `rows` x `cols` cost matrix, exactly as SciPy's
/// `linear_sum_assignment`: `min(rows, cols)` `(row, col)` pairs sorted by row.
///
/// Errors on NaN or `-inf` entries, a length mismatch, or an infeasible matrix.
pub fn linear_sum_assignment(cost: &[f64], rows: usize, cols: usize) -> Result<Pairs> {
    let mut out = Vec::with_capacity(rows.min(cols));
    Solver::new().solve(cost, rows, cols, &mut out)?;
    Ok(out)
}

/// Max-score assignment (SciPy's `linear_sum_assignment(score, maximize=True)`, which is what
/// TrackEval's `linear_sum_assignment(-score)` computes).
pub fn linear_sum_assignment_max(score: &[f64], rows: usize, cols: usize) -> Result<Pairs> {
    let mut out = Vec::with_capacity(rows.min(cols));
    Solver::new().solve_max(score, rows, cols, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SciPy 1.17 `linear_sum_assignment` on integer matrices with many ties (`i` = +inf):
    /// `rows cols | row-major costs | row,col pairs`. `scripts/scipy_assignment_cases.py`
    /// prints SciPy's pairs for each matrix again.
    const SCIPY_CASES: &[&str] = &[
        "3 5 | 0 4 1 4 9 5 0 5 1 7 9 9 6 8 3 | 0,0 1,1 2,4",
        "6 3 | 2 1 2 0 1 2 2 2 2 0 2 1 2 0 0 0 2 2 | 1,0 3,2 4,1",
        "4 6 | 2 i i 0 0 0 1 i i i 1 2 i 2 i i 2 0 i 0 i i i 1 | 0,3 1,0 2,5 3,1",
        "6 5 | 6 4 2 8 9 2 2 3 4 2 4 9 3 9 5 3 9 4 7 3 9 7 8 0 1 0 5 4 9 2 | 0,2 1,1 3,4 4,3 5,0",
        "2 6 | 0 2 0 1 0 1 2 2 2 2 1 2 | 0,0 1,4",
        "5 6 | i 2 1 2 2 0 2 2 2 2 1 0 2 1 2 0 1 2 i 2 1 i i 2 1 0 0 2 1 0 | 0,5 1,4 2,3 3,2 4,1",
        "6 4 | 0 0 0 1 2 2 0 2 1 2 1 1 1 2 1 0 1 2 2 1 2 0 2 1 | 0,0 1,2 3,3 5,1",
        "5 3 | 1 1 1 2 1 2 2 0 2 0 0 1 2 1 2 | 0,2 2,1 3,0",
        // Square: SciPy solves it as it is; its transpose has another optimum (0,0 1,3 2,2 3,1).
        "4 4 | 2 1 2 2 1 2 2 0 0 0 0 2 2 0 1 2 | 0,1 1,3 2,0 3,2",
        // Equal path lengths keep the first predecessor (`<`, not `<=`): else 0,1 1,2 2,0.
        "4 3 | 0 0 2 2 0 0 1 1 2 1 1 1 | 0,0 1,2 2,1",
        // Equal shortest columns: the first scanned wins unless a later one is free; else 0,1 1,0.
        "5 2 | 0 0 0 2 2 1 0 0 0 1 | 0,0 3,1",
    ];

    fn nums<T: std::str::FromStr>(s: &str) -> Vec<T> {
        s.split([' ', ','])
            .filter(|t| !t.is_empty())
            .filter_map(|t| t.parse().ok())
            .collect()
    }

    /// Deterministic splitmix64 values in `[0, 1)`.
    fn rng(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let z = (*state ^ (*state >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Minimum total over all assignments of the rows (`rows <= cols`) by enumeration.
    fn brute_force(m: &[f64], r: usize, n: (usize, usize), used: &mut [bool]) -> f64 {
        if r == n.0 {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for c in 0..n.1 {
            if !used[c] {
                used[c] = true;
                best = best.min(m[r * n.1 + c] + brute_force(m, r + 1, n, used));
                used[c] = false;
            }
        }
        best
    }

    #[test]
    fn matches_scipy_pairs_on_ties() {
        for line in SCIPY_CASES {
            let parts: Vec<&str> = line.split('|').collect();
            let (dims, want) = (nums::<usize>(parts[0]), nums::<usize>(parts[2]));
            let cost = nums::<f64>(&parts[1].replace('i', "inf"));
            let got = linear_sum_assignment(&cost, dims[0], dims[1]).unwrap();
            let want: Vec<_> = want.chunks(2).map(|p| (p[0], p[1])).collect();
            assert_eq!(got, want, "{line}");
        }
        // A constant matrix gives the identity, both ways round.
        let diag = vec![(0, 0), (1, 1), (2, 2)];
        assert_eq!(linear_sum_assignment(&[1.0; 12], 3, 4).unwrap(), diag);
        assert_eq!(linear_sum_assignment(&[1.0; 12], 4, 3).unwrap(), diag);
    }

    #[test]
    fn optimal_against_brute_force() {
        let (mut state, mut solver, mut out) = (42u64, Solver::new(), Vec::new());
        for case in 0..600 {
            let rows = 1 + (rng(&mut state) * 6.0) as usize;
            let cols = 1 + (rng(&mut state) * 6.0) as usize;
            let cost: Vec<f64> = (0..rows * cols)
                .map(|_| match (case % 3, rng(&mut state)) {
                    (0, x) => (x * 4.0).floor(),
                    (1, x) if x < 0.2 => f64::INFINITY,
                    (_, x) => x * 10.0 - 5.0,
                })
                .collect();
            let t: Vec<f64> = (0..cols * rows)
                .map(|k| cost[(k % rows) * cols + k / rows])
                .collect();
            let (m, n) = [(&cost, (rows, cols)), (&t, (cols, rows))][usize::from(rows > cols)];
            let best = brute_force(m, 0, n, &mut vec![false; n.1]);
            if solver.solve(&cost, rows, cols, &mut out).is_err() {
                assert!(
                    best.is_infinite(),
                    "case {case}: failed on a feasible matrix"
                );
                continue;
            }
            assert_eq!(out.len(), rows.min(cols));
            assert!(out.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 != w[1].1));
            let total: f64 = out.iter().map(|&(r, c)| cost[r * cols + c]).sum();
            assert!(
                (total - best).abs() <= 1e-9,
                "case {case}: {total} vs {best}"
            );
        }
    }

    #[test]
    fn maximise_and_errors() {
        let score = [0.9, 0.1, 0.8, 0.7];
        assert_eq!(
            linear_sum_assignment_max(&score, 2, 2).unwrap(),
            vec![(0, 0), (1, 1)]
        );
        for (cost, rows, cols) in [
            (&[f64::NAN, 1.0][..], 1, 2),
            (&[f64::NEG_INFINITY], 1, 1),
            (&[f64::INFINITY; 4], 2, 2),
            (&[1.0; 3], 2, 2),
        ] {
            assert!(linear_sum_assignment(cost, rows, cols).is_err());
        }
        assert!(linear_sum_assignment(&[], 0, 5).unwrap().is_empty());
    }
}
