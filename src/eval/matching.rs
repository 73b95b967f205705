//! Per-frame Hungarian matching for the metrics, on sparse score matrices, with exact shortcuts.
//!
//! TrackEval keeps only the matched pairs of positive score from
//! `linear_sum_assignment(-score)` on the dense matrix. With non-negative scores, every optimal
//! assignment restricted to a connected component of the positive entries (rows and columns
//! joined by a positive score) is an optimal matching of that component, and the components add
//! up. So when each component's best matching is unique, by a margin that floating-point
//! rounding cannot bridge, those matchings are what SciPy returns, and the dense matrix is never
//! needed:
//! - a component of one pair is that pair;
//! - a small one (at most 16 rows, 16 columns, 64 pairs) is searched exhaustively (branch and
//!   bound, at most 2,000 steps);
//! - a larger one is solved alone by the SciPy-exact solver, and its optimum is proved unique
//!   by solving it once more without each matched pair in turn (every other matching of equal
//!   total lacks one of them); this is bounded by a work budget.
//!
//! Any other matrix (a tie, a component over the budget, a negative or NaN score) goes to the
//! SciPy-exact solver on the whole dense matrix, whose tie-breaking then decides.

use super::data::Sparse;
use crate::Result;
use crate::association::assignment::{Pairs, Solver};

/// Largest component searched exhaustively.
const MAX_SIDE: usize = 16;
const MAX_EDGES: usize = 64;
/// Search steps allowed per component before giving up (to the solver).
const MAX_STEPS: usize = 2_000;
/// Best and second-best totals closer than this (relative) count as a tie.
const TIE: f64 = 1e-9;
/// Largest `rows x cols x (matched pairs + 1)` solved for one component with its uniqueness
/// proof (a few milliseconds).
const COMPONENT_BUDGET: usize = 4_000_000;

/// Reusable buffers for [`Matcher::solve_max`].
#[derive(Default)]
pub(crate) struct Matcher {
    solver: Solver,
    parent: Vec<usize>,
    /// `(row, entry)` of the positive scores, in row-major order.
    positive: Vec<(usize, usize)>,
    /// Start of each component root's pairs in `grouped`.
    starts: Vec<usize>,
    /// `(root, row, entry)` of every positive score, grouped by component, row-major inside.
    grouped: Vec<(usize, usize, usize)>,
    /// A dense matrix (a component's, or the whole frame's for the fallback).
    dense: Vec<f64>,
    pairs: Pairs,
}

/// Root of node `x` in the union-find forest `parent` (with path halving).
fn root(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Exhaustive search of one component's matchings: the best total, the second best, and the
/// pairs of the best.
struct Search<'a> {
    /// The component's positive pairs `(row, local col, score, entry)`, grouped by row.
    edges: &'a [(usize, usize, f64, usize)],
    /// Start of each row's pairs in `edges`, plus the end.
    row_starts: Vec<usize>,
    /// `rest[i]`: the sum of the best score of every row from `i` on (a bound on what the
    /// remaining rows can add), with a margin for rounding.
    rest: Vec<f64>,
    best: f64,
    second: f64,
    best_pairs: Vec<usize>,
    stack: Vec<usize>,
    steps: usize,
}

impl Search<'_> {
    fn run(&mut self, row: usize, used: u64, total: f64) -> bool {
        self.steps += 1;
        if self.steps > MAX_STEPS {
            return false;
        }
        // Nothing below can reach the second best: it cannot change the best two totals.
        if total + self.rest[row] < self.second {
            return true;
        }
        if row + 1 == self.row_starts.len() {
            if total > self.best {
                self.second = self.best;
                self.best = total;
                self.best_pairs.clone_from(&self.stack);
            } else if total > self.second {
                self.second = total;
            }
            return true;
        }
        // This row matched to each free column (best scores first), then unmatched.
        for e in self.row_starts[row]..self.row_starts[row + 1] {
            let (_, col, s, _) = self.edges[e];
            if used & (1 << col) == 0 {
                self.stack.push(e);
                let ok = self.run(row + 1, used | (1 << col), total + s);
                self.stack.pop();
                if !ok {
                    return false;
                }
            }
        }
        self.run(row + 1, used, total)
    }
}

impl Matcher {
    /// The pairs of positive score in SciPy's `linear_sum_assignment(score, maximize=True)` on
    /// the dense form of `score`, as `(row, entry)` (the entry's index in `score`), sorted by
    /// row, in `out`.
    pub(crate) fn solve_max(&mut self, score: Sparse<'_>, out: &mut Pairs) -> Result<()> {
        if !self.by_components(score, out)? {
            score.fill_dense(&mut self.dense);
            self.solver
                .solve_max(&self.dense, score.rows(), score.cols, &mut self.pairs)?;
            out.clear();
            for &(r, c) in &self.pairs {
                let (cols, vals) = score.row(r);
                if let Ok(k) = cols.binary_search(&(c as u32))
                    && vals[k] > 0.0
                {
                    out.push((r, score.row_range(r).start + k));
                }
            }
        }
        out.sort_unstable();
        Ok(())
    }

    /// The shortcut: `false` (with `out` in any state) when the whole matrix must be solved.
    fn by_components(&mut self, score: Sparse<'_>, out: &mut Pairs) -> Result<bool> {
        out.clear();
        self.positive.clear();
        for i in 0..score.rows() {
            for k in score.row_range(i) {
                let s = score.values[k];
                if s > 0.0 {
                    self.positive.push((i, k));
                } else if s.is_nan() || s < 0.0 {
                    return Ok(false);
                }
            }
        }
        let rows = score.rows();
        let col_of = |k: usize| score.col_idx[k] as usize;
        let nodes = rows + score.cols;
        self.parent.clear();
        self.parent.extend(0..nodes);
        for &(r, k) in &self.positive {
            let (a, b) = (
                root(&mut self.parent, r),
                root(&mut self.parent, rows + col_of(k)),
            );
            self.parent[a.max(b)] = a.min(b);
        }
        // Counting sort of the pairs by component root (stable: row-major inside).
        self.starts.clear();
        self.starts.resize(nodes + 1, 0);
        for &(r, _) in &self.positive {
            let root = root(&mut self.parent, r);
            self.starts[root + 1] += 1;
        }
        for i in 0..nodes {
            self.starts[i + 1] += self.starts[i];
        }
        self.grouped.clear();
        self.grouped.resize(self.positive.len(), (0, 0, 0));
        for &(r, k) in &self.positive {
            let root = self.parent[r];
            let slot = &mut self.starts[root];
            self.grouped[*slot] = (root, r, k);
            *slot += 1;
        }
        // `starts[r]` is now the end of component r's pairs.
        let mut start = 0;
        let grouped = std::mem::take(&mut self.grouped);
        let mut unique = true;
        while start < grouped.len() && unique {
            let end = self.starts[grouped[start].0];
            let group = &grouped[start..end];
            start = end;
            unique = match group {
                [(_, r, k)] => {
                    out.push((*r, *k));
                    true
                }
                _ if group.len() <= MAX_EDGES && search_component(group, score, out) => true,
                _ => self.solve_component(group, score, out)?,
            };
        }
        self.grouped = grouped;
        Ok(unique)
    }

    /// Solves one component alone and proves its optimum unique (see the module doc); `false`
    /// for a tie or a component over the budget.
    fn solve_component(
        &mut self,
        group: &[(usize, usize, usize)],
        score: Sparse<'_>,
        out: &mut Pairs,
    ) -> Result<bool> {
        let mut rows: Vec<usize> = group.iter().map(|e| e.1).collect();
        rows.dedup();
        let mut cols: Vec<usize> = group.iter().map(|e| score.col_idx[e.2] as usize).collect();
        cols.sort_unstable();
        cols.dedup();
        let (nr, nc) = (rows.len(), cols.len());
        if nr * nc * (nr.min(nc) + 1) > COMPONENT_BUDGET {
            return Ok(false);
        }
        self.dense.clear();
        self.dense.resize(nr * nc, 0.0);
        let mut entry = vec![0usize; nr * nc];
        for &(_, r, k) in group {
            let (i, j) = (
                rows.partition_point(|&x| x < r),
                cols.partition_point(|&x| x < score.col_idx[k] as usize),
            );
            self.dense[i * nc + j] = score.values[k];
            entry[i * nc + j] = k;
        }
        let best = self.solve_total(nr, nc)?;
        let matched: Vec<usize> = self
            .pairs
            .iter()
            .map(|&(i, j)| i * nc + j)
            .filter(|&f| self.dense[f] > 0.0)
            .collect();
        out.extend(matched.iter().map(|&f| (rows[f / nc], entry[f])));
        for &f in &matched {
            let kept = std::mem::replace(&mut self.dense[f], 0.0);
            let without = self.solve_total(nr, nc)?;
            self.dense[f] = kept;
            if best - without <= TIE * best.abs() {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Solves `self.dense` (`nr x nc`) into `self.pairs`; the total score.
    fn solve_total(&mut self, nr: usize, nc: usize) -> Result<f64> {
        self.solver
            .solve_max(&self.dense, nr, nc, &mut self.pairs)?;
        Ok(self
            .pairs
            .iter()
            .map(|&(i, j)| self.dense[i * nc + j])
            .sum())
    }
}

/// Finds the unique best matching of one component (`group`: `(root, row, entry)` sorted by
/// row), appending its `(row, entry)` pairs to `out`; `false` for a tie or a component too
/// large to search.
fn search_component(group: &[(usize, usize, usize)], score: Sparse<'_>, out: &mut Pairs) -> bool {
    let col_of = |k: usize| score.col_idx[k] as usize;
    let mut local_cols: Vec<usize> = group.iter().map(|e| col_of(e.2)).collect();
    local_cols.sort_unstable();
    local_cols.dedup();
    let mut edges = Vec::with_capacity(group.len());
    let mut row_starts = vec![0];
    for (i, &(_, r, k)) in group.iter().enumerate() {
        if i > 0 && group[i - 1].1 != r {
            row_starts.push(edges.len());
        }
        let local = local_cols.partition_point(|&x| x < col_of(k));
        edges.push((r, local, score.values[k], k));
    }
    row_starts.push(edges.len());
    if row_starts.len() - 1 > MAX_SIDE || local_cols.len() > MAX_SIDE {
        return false;
    }
    let mut rest = vec![0.0; row_starts.len()];
    for row in (0..row_starts.len() - 1).rev() {
        let span = &mut edges[row_starts[row]..row_starts[row + 1]];
        span.sort_by(|a, b| b.2.total_cmp(&a.2));
        rest[row] = rest[row + 1] + span[0].2;
    }
    let slack = 1.0 + 4.0 * TIE;
    rest.iter_mut().for_each(|r| *r *= slack);
    let mut search = Search {
        edges: &edges,
        row_starts,
        rest,
        best: f64::NEG_INFINITY,
        second: f64::NEG_INFINITY,
        best_pairs: Vec::new(),
        stack: Vec::new(),
        steps: 0,
    };
    if !search.run(0, 0, 0.0) || search.best - search.second <= TIE * search.best.abs() {
        return false;
    }
    out.extend(search.best_pairs.iter().map(|&e| (edges[e].0, edges[e].3)));
    true
}

#[cfg(test)]
impl Matcher {
    /// [`Matcher::solve_max`] on a dense row-major matrix (zeros left out): the matched
    /// `(row, col)` pairs.
    pub(crate) fn solve_dense(&mut self, score: &[f64], rows: usize, cols: usize) -> Pairs {
        let csr = tests::Csr::new(score, cols, |v| v != 0.0);
        assert_eq!(csr.row_ends.len(), rows);
        let mut out = Vec::new();
        self.solve_max(csr.view(), &mut out).unwrap();
        csr.cols_of(&out)
    }
}

#[cfg(test)]
pub(super) mod tests;
