//! Min-cost rectangular linear assignment (the shared solver of trackers and metrics).
//!
//! The solver is the shortest-augmenting-path method of D. F. Crouse, "On implementing 2D
//! rectangular assignment algorithms" (IEEE TAES 52(4), 2016), in the exact variant that SciPy's
//! `scipy.optimize.linear_sum_assignment` implements: same scan order of the free columns, same
//! tie-breaking towards unassigned columns, same dual updates and the same handling of tall
//! matrices (solved on the transpose, pairs returned sorted by row). TrackEval's metrics depend on
//! which of several equal-cost optima is picked, so matching SciPy pair for pair matters.
//!
//! [`assign_with_limit`] adds the cost-limited variant that ByteTrack calls through
//! `lap.lapjv(cost, extend_cost=True, cost_limit=limit)`.

use crate::{Error, Result};

const NONE: usize = usize::MAX;

/// Reusable scratch buffers for [`Solver::solve`], so that repeated solves (one per frame in the
/// metrics and trackers) do not allocate.
#[derive(Debug, Default, Clone)]
pub struct Solver {
    transposed: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    shortest: Vec<f64>,
    path: Vec<usize>,
    col4row: Vec<usize>,
    row4col: Vec<usize>,
    visited_rows: Vec<bool>,
    visited_cols: Vec<bool>,
    remaining: Vec<usize>,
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
    pub fn solve(
        &mut self,
        cost: &[f64],
        rows: usize,
        cols: usize,
        out: &mut Vec<(usize, usize)>,
    ) -> Result<()> {
        out.clear();
        check_matrix(cost, rows, cols)?;
        if rows == 0 || cols == 0 {
            return Ok(());
        }
        if rows <= cols {
            self.solve_wide(cost, rows, cols)?;
            out.extend(
                self.col4row[..rows]
                    .iter()
                    .enumerate()
                    .map(|(r, &c)| (r, c)),
            );
        } else {
            let mut transposed = std::mem::take(&mut self.transposed);
            transposed.clear();
            transposed.extend((0..cols).flat_map(|j| (0..rows).map(move |i| cost[i * cols + j])));
            let solved = self.solve_wide(&transposed, cols, rows);
            self.transposed = transposed;
            solved?;
            // col4row of the transpose maps each original column to its original row.
            out.extend(
                self.col4row[..cols]
                    .iter()
                    .enumerate()
                    .map(|(c, &r)| (r, c)),
            );
            out.sort_unstable();
        }
        Ok(())
    }

    /// Like [`Solver::solve`], maximising the total instead (SciPy's `maximize=True`: the
    /// matrix is negated, which is exact in floating point).
    pub fn solve_max(
        &mut self,
        score: &[f64],
        rows: usize,
        cols: usize,
        out: &mut Vec<(usize, usize)>,
    ) -> Result<()> {
        let negated: Vec<f64> = score.iter().map(|&s| -s).collect();
        self.solve(&negated, rows, cols, out)
    }

    /// Core solve for `nr <= nc` on a row-major `nr` x `nc` matrix; fills `self.col4row`.
    fn solve_wide(&mut self, cost: &[f64], nr: usize, nc: usize) -> Result<()> {
        reset(&mut self.u, nr, 0.0);
        reset(&mut self.v, nc, 0.0);
        reset(&mut self.shortest, nc, f64::INFINITY);
        reset(&mut self.path, nc, NONE);
        reset(&mut self.col4row, nr, NONE);
        reset(&mut self.row4col, nc, NONE);
        reset(&mut self.visited_rows, nr, false);
        reset(&mut self.visited_cols, nc, false);
        reset(&mut self.remaining, nc, 0);
        for cur in 0..nr {
            let (sink, min_val) = self.augmenting_path(cost, nc, cur)?;
            // Dual update.
            self.u[cur] += min_val;
            for i in 0..nr {
                if self.visited_rows[i] && i != cur {
                    self.u[i] += min_val - self.shortest[self.col4row[i]];
                }
            }
            for j in 0..nc {
                if self.visited_cols[j] {
                    self.v[j] -= min_val - self.shortest[j];
                }
            }
            // Augment along the alternating path that ends at `sink`.
            let mut j = sink;
            loop {
                let i = self.path[j];
                self.row4col[j] = i;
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
        self.visited_rows.fill(false);
        self.visited_cols.fill(false);
        self.shortest.fill(f64::INFINITY);
        let mut i = start;
        loop {
            let mut index = NONE;
            let mut lowest = f64::INFINITY;
            self.visited_rows[i] = true;
            let row = &cost[i * nc..(i + 1) * nc];
            let ui = self.u[i];
            for it in 0..num_remaining {
                let j = self.remaining[it];
                let r = min_val + row[j] - ui - self.v[j];
                if r < self.shortest[j] {
                    self.path[j] = i;
                    self.shortest[j] = r;
                }
                let s = self.shortest[j];
                if s < lowest || (s == lowest && self.row4col[j] == NONE) {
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
            self.visited_cols[j] = true;
            num_remaining -= 1;
            self.remaining[index] = self.remaining[num_remaining];
            if self.row4col[j] == NONE {
                return Ok((j, min_val));
            }
            i = self.row4col[j];
        }
    }
}

fn reset<T: Copy>(buf: &mut Vec<T>, len: usize, value: T) {
    buf.clear();
    buf.resize(len, value);
}

fn check_matrix(cost: &[f64], rows: usize, cols: usize) -> Result<()> {
    if rows.checked_mul(cols) != Some(cost.len()) {
        return Err(Error::Invalid(format!(
            "assignment: cost has {} entries, expected {rows} x {cols}",
            cost.len()
        )));
    }
    if let Some(bad) = cost.iter().find(|c| c.is_nan() || **c == f64::NEG_INFINITY) {
        return Err(Error::Invalid(format!(
            "assignment: cost matrix contains an invalid entry ({bad})"
        )));
    }
    Ok(())
}

/// Min-cost assignment of a row-major `rows` x `cols` cost matrix, exactly as SciPy's
/// `linear_sum_assignment`: `min(rows, cols)` `(row, col)` pairs sorted by row.
///
/// Errors on NaN or `-inf` entries, a length mismatch, or an infeasible matrix.
pub fn linear_sum_assignment(
    cost: &[f64],
    rows: usize,
    cols: usize,
) -> Result<Vec<(usize, usize)>> {
    let mut out = Vec::with_capacity(rows.min(cols));
    Solver::new().solve(cost, rows, cols, &mut out)?;
    Ok(out)
}

/// Max-score assignment (SciPy's `linear_sum_assignment(score, maximize=True)`, which is what
/// TrackEval's `linear_sum_assignment(-score)` computes).
pub fn linear_sum_assignment_max(
    score: &[f64],
    rows: usize,
    cols: usize,
) -> Result<Vec<(usize, usize)>> {
    let mut out = Vec::with_capacity(rows.min(cols));
    Solver::new().solve_max(score, rows, cols, &mut out)?;
    Ok(out)
}

/// Matched pairs, unmatched rows and unmatched columns of a cost-limited assignment.
pub type LimitedAssignment = (Vec<(usize, usize)>, Vec<usize>, Vec<usize>);

/// Cost-limited assignment with the semantics of `lap.lapjv(cost, extend_cost=True,
/// cost_limit=limit)` as ByteTrack uses it: the matrix is padded to `(rows + cols)` squared with
/// `limit / 2` in the off-diagonal blocks and `0` in the bottom-right block, so a pair is kept
/// only when its cost is below leaving both sides unmatched. Returns the real pairs (sorted by
/// row), the unmatched rows and the unmatched columns (ascending).
///
/// With an infinite `limit` this is a plain rectangular assignment. Equal to lapjv's result
/// whenever the optimum is unique; ties may be broken differently.
pub fn assign_with_limit(
    cost: &[f64],
    rows: usize,
    cols: usize,
    limit: f64,
) -> Result<LimitedAssignment> {
    check_matrix(cost, rows, cols)?;
    if limit.is_nan() {
        return Err(Error::Invalid("assignment: cost limit is NaN".into()));
    }
    let matches = if rows == 0 || cols == 0 {
        Vec::new()
    } else if limit == f64::INFINITY {
        linear_sum_assignment(cost, rows, cols)?
    } else {
        let n = rows + cols;
        let mut ext = vec![limit / 2.0; n * n];
        for i in 0..n {
            let line = &mut ext[i * n..(i + 1) * n];
            if i < rows {
                line[..cols].copy_from_slice(&cost[i * cols..(i + 1) * cols]);
            } else {
                line[cols..].fill(0.0);
            }
        }
        linear_sum_assignment(&ext, n, n)?
            .into_iter()
            .filter(|&(r, c)| r < rows && c < cols)
            .collect()
    };
    let mut row_used = vec![false; rows];
    let mut col_used = vec![false; cols];
    for &(r, c) in &matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    let unmatched = |used: &[bool]| -> Vec<usize> {
        used.iter()
            .enumerate()
            .filter(|(_, u)| !**u)
            .map(|(i, _)| i)
            .collect()
    };
    Ok((matches, unmatched(&row_used), unmatched(&col_used)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Outputs of SciPy 1.17 `linear_sum_assignment` on small integer matrices with many ties
    /// (`i` = +inf): `rows cols | row-major costs | row,col pairs`.
    const SCIPY_CASES: &[&str] = &[
        "1 1 | 2 | 0,0",
        "3 5 | 0 4 1 4 9 5 0 5 1 7 9 9 6 8 3 | 0,0 1,1 2,4",
        "1 4 | 1 1 2 0 | 0,3",
        "6 1 | 3 7 2 6 4 5 | 2,0",
        "6 3 | 2 1 2 0 1 2 2 2 2 0 2 1 2 0 0 0 2 2 | 1,0 3,2 4,1",
        "2 3 | 2 1 8 6 0 2 | 0,0 1,1",
        "4 6 | 2 i i 0 0 0 1 i i i 1 2 i 2 i i 2 0 i 0 i i i 1 | 0,3 1,0 2,5 3,1",
        "6 5 | 6 4 2 8 9 2 2 3 4 2 4 9 3 9 5 3 9 4 7 3 9 7 8 0 1 0 5 4 9 2 | 0,2 1,1 3,4 4,3 5,0",
        "2 6 | 0 2 0 1 0 1 2 2 2 2 1 2 | 0,0 1,4",
        "3 1 | 5 6 1 | 2,0",
        "1 2 | 2 1 | 0,1",
        "1 1 | 3 | 0,0",
        "4 1 | 1 2 i 0 | 3,0",
        "3 4 | 2 1 0 4 5 0 2 6 3 2 0 0 | 0,2 1,1 2,3",
        "4 1 | 2 1 0 1 | 2,0",
        "1 2 | 4 i | 0,0",
        "2 2 | 2 1 0 2 | 0,1 1,0",
        "4 1 | 0 0 9 5 | 0,0",
        "5 6 | i 2 1 2 2 0 2 2 2 2 1 0 2 1 2 0 1 2 i 2 1 i i 2 1 0 0 2 1 0 | 0,5 1,4 2,3 3,2 4,1",
        "6 3 | 4 7 1 3 1 1 6 8 1 6 6 7 7 5 1 7 1 4 | 0,2 1,0 5,1",
        "6 4 | 0 0 0 1 2 2 0 2 1 2 1 1 1 2 1 0 1 2 2 1 2 0 2 1 | 0,0 1,2 3,3 5,1",
        "1 3 | i 4 2 | 0,2",
        "6 2 | 1 0 1 0 0 2 1 0 2 1 0 2 | 0,1 2,0",
        "1 6 | 0 8 4 1 9 4 | 0,0",
        "1 5 | 2 0 1 2 0 | 0,1",
        "2 2 | 0 8 0 7 | 0,0 1,1",
        "5 3 | 1 1 1 2 1 2 2 0 2 0 0 1 2 1 2 | 0,2 2,1 3,0",
        "1 5 | 0 2 i i 3 | 0,0",
    ];

    fn parse_case(line: &str) -> (usize, usize, Vec<f64>, Vec<(usize, usize)>) {
        let mut parts = line.split('|');
        let dims: Vec<usize> = parts
            .next()
            .unwrap()
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        let cost = parts
            .next()
            .unwrap()
            .split_whitespace()
            .map(|t| {
                if t == "i" {
                    f64::INFINITY
                } else {
                    t.parse().unwrap()
                }
            })
            .collect();
        let pairs = parts
            .next()
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (r, c) = p.split_once(',').unwrap();
                (r.parse().unwrap(), c.parse().unwrap())
            })
            .collect();
        (dims[0], dims[1], cost, pairs)
    }

    /// Deterministic splitmix64 generator for the randomised tests.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Minimum total cost over all complete assignments, or `None` if every one is infinite.
    fn brute_force(cost: &[f64], rows: usize, cols: usize) -> Option<f64> {
        fn rec(
            cost: &[f64],
            rows: usize,
            cols: usize,
            r: usize,
            used: &mut [bool],
            acc: f64,
            best: &mut f64,
        ) {
            if r == rows {
                *best = best.min(acc);
                return;
            }
            for c in 0..cols {
                if !used[c] {
                    used[c] = true;
                    rec(
                        cost,
                        rows,
                        cols,
                        r + 1,
                        used,
                        acc + cost[r * cols + c],
                        best,
                    );
                    used[c] = false;
                }
            }
        }
        let t: Vec<f64>;
        let (m, r, c) = if rows <= cols {
            (cost, rows, cols)
        } else {
            t = (0..cols)
                .flat_map(|j| (0..rows).map(move |i| cost[i * cols + j]))
                .collect();
            (&t[..], cols, rows)
        };
        let mut best = f64::INFINITY;
        rec(m, r, c, 0, &mut vec![false; c], 0.0, &mut best);
        best.is_finite().then_some(best)
    }

    fn check_valid(pairs: &[(usize, usize)], rows: usize, cols: usize) {
        assert_eq!(pairs.len(), rows.min(cols));
        assert!(
            pairs.windows(2).all(|w| w[0].0 < w[1].0),
            "sorted by row, rows distinct"
        );
        let mut seen = vec![false; cols];
        for &(r, c) in pairs {
            assert!(r < rows && c < cols && !seen[c]);
            seen[c] = true;
        }
    }

    #[test]
    fn matches_scipy_pairs_on_ties() {
        for line in SCIPY_CASES {
            let (rows, cols, cost, expected) = parse_case(line);
            let got = linear_sum_assignment(&cost, rows, cols).unwrap();
            assert_eq!(got, expected, "case {line}");
        }
    }

    #[test]
    fn constant_matrix_gives_identity() {
        let got = linear_sum_assignment(&[1.0; 12], 3, 4).unwrap();
        assert_eq!(got, vec![(0, 0), (1, 1), (2, 2)]);
        let got = linear_sum_assignment(&[1.0; 12], 4, 3).unwrap();
        assert_eq!(got, vec![(0, 0), (1, 1), (2, 2)]);
    }

    #[test]
    fn optimal_against_brute_force() {
        let mut rng = Rng(42);
        let mut solver = Solver::new();
        let mut out = Vec::new();
        for case in 0..600 {
            let rows = 1 + rng.below(6) as usize;
            let cols = 1 + rng.below(6) as usize;
            let cost: Vec<f64> = (0..rows * cols)
                .map(|_| match case % 3 {
                    0 => rng.below(4) as f64,
                    1 if rng.below(5) == 0 => f64::INFINITY,
                    _ => rng.unit() * 10.0 - 5.0,
                })
                .collect();
            let best = brute_force(&cost, rows, cols);
            match solver.solve(&cost, rows, cols, &mut out) {
                Ok(()) => {
                    check_valid(&out, rows, cols);
                    let total: f64 = out.iter().map(|&(r, c)| cost[r * cols + c]).sum();
                    let best = best.expect("solver found an assignment brute force did not");
                    assert!(
                        (total - best).abs() <= 1e-9,
                        "case {case}: {total} vs {best}"
                    );
                }
                Err(_) => assert!(
                    best.is_none(),
                    "case {case}: solver failed on a feasible matrix"
                ),
            }
        }
    }

    #[test]
    fn maximise_and_errors() {
        let score = [0.9, 0.1, 0.8, 0.7];
        assert_eq!(
            linear_sum_assignment_max(&score, 2, 2).unwrap(),
            vec![(0, 0), (1, 1)]
        );
        assert!(linear_sum_assignment(&[f64::NAN, 1.0], 1, 2).is_err());
        assert!(linear_sum_assignment(&[f64::NEG_INFINITY], 1, 1).is_err());
        assert!(linear_sum_assignment(&[f64::INFINITY; 4], 2, 2).is_err());
        assert!(linear_sum_assignment(&[1.0; 3], 2, 2).is_err());
        assert!(linear_sum_assignment(&[], 0, 5).unwrap().is_empty());
    }

    #[test]
    fn limited_assignment() {
        // Row 0 takes col 1; row 1's remaining options exceed the limit.
        let cost = [0.9, 0.2, 0.95, 0.85, 0.7, 0.99];
        let (m, ur, uc) = assign_with_limit(&cost, 2, 3, 0.8).unwrap();
        assert_eq!(m, vec![(0, 1)]);
        assert_eq!(ur, vec![1]);
        assert_eq!(uc, vec![0, 2]);
        let (m, ur, uc) = assign_with_limit(&[], 0, 3, 0.8).unwrap();
        assert!(m.is_empty() && ur.is_empty());
        assert_eq!(uc, vec![0, 1, 2]);
        let mut rng = Rng(7);
        for _ in 0..300 {
            let rows = rng.below(5) as usize;
            let cols = rng.below(5) as usize;
            let cost: Vec<f64> = (0..rows * cols).map(|_| rng.unit()).collect();
            let limit = rng.unit();
            let (m, ur, uc) = assign_with_limit(&cost, rows, cols, limit).unwrap();
            assert!(m.iter().all(|&(r, c)| cost[r * cols + c] < limit + 1e-12));
            assert_eq!(m.len() + ur.len(), rows);
            assert_eq!(m.len() + uc.len(), cols);
            // Optimality: total matched cost plus `limit` per unmatched pair of sides is minimal.
            let total = m.iter().map(|&(r, c)| cost[r * cols + c]).sum::<f64>()
                + limit / 2.0 * (ur.len() + uc.len()) as f64;
            let n = rows + cols;
            let mut ext = vec![limit / 2.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    if i < rows && j < cols {
                        ext[i * n + j] = cost[i * cols + j];
                    } else if i >= rows && j >= cols {
                        ext[i * n + j] = 0.0;
                    }
                }
            }
            if n > 0 && n <= 7 {
                assert!((total - brute_force(&ext, n, n).unwrap()).abs() < 1e-9);
            }
        }
    }
}
