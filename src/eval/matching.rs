//! Per-frame Hungarian matching for the metrics, with exact shortcuts.
//!
//! TrackEval keeps only the matched pairs of positive score from
//! `linear_sum_assignment(-score)`. With non-negative scores, every optimal assignment restricted
//! to a connected component of the positive entries (rows and columns joined by a positive
//! score) is an optimal matching of that component, and the components add up. So when each
//! component's best matching is unique, by a margin that floating-point rounding cannot bridge,
//! those matchings are what SciPy returns, and no solver is needed: a component of one pair is
//! that pair; a small one (at most 16 rows, 16 columns, 64 pairs) is searched exhaustively
//! (branch and bound, at most 2,000 steps). Any
//! other matrix (a tie, a large component, a negative or NaN score) goes to the SciPy-exact
//! solver on the whole matrix, whose tie-breaking then decides.

use crate::Result;
use crate::association::assignment::{Pairs, Solver};

/// Largest component searched exhaustively.
const MAX_SIDE: usize = 16;
const MAX_EDGES: usize = 64;
/// Search steps allowed per component before giving up (to the solver).
const MAX_STEPS: usize = 2_000;
/// Best and second-best totals closer than this (relative) count as a tie.
const TIE: f64 = 1e-9;

/// Reusable buffers for [`Matcher::solve_max`].
#[derive(Default)]
pub(crate) struct Matcher {
    solver: Solver,
    parent: Vec<usize>,
    /// Flat indices of the positive scores, in row-major order.
    positive: Vec<usize>,
    /// Start of each component root's pairs in `grouped`.
    starts: Vec<usize>,
    /// `(root, row, col)` of every positive score, grouped by component, row-major inside.
    grouped: Vec<(usize, usize, usize)>,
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
    /// The component's positive pairs `(row, col, score)`, grouped by row.
    edges: &'a [(usize, usize, f64)],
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
            let (_, col, s) = self.edges[e];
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
    /// The pairs of positive score in SciPy's `linear_sum_assignment(score, maximize=True)`,
    /// sorted by row, in `out`; it may also hold pairs of zero score, which callers ignore.
    pub(crate) fn solve_max(
        &mut self,
        score: &[f64],
        rows: usize,
        cols: usize,
        out: &mut Pairs,
    ) -> Result<()> {
        if !self.by_components(score, rows, cols, out) {
            return self.solver.solve_max(score, rows, cols, out);
        }
        out.sort_unstable();
        Ok(())
    }

    /// The shortcut: `false` (with `out` in any state) when the solver must decide.
    fn by_components(&mut self, score: &[f64], rows: usize, cols: usize, out: &mut Pairs) -> bool {
        out.clear();
        self.positive.clear();
        for (k, &s) in score.iter().enumerate() {
            if s > 0.0 {
                self.positive.push(k);
            } else if s.is_nan() || s < 0.0 {
                return false;
            }
        }
        let nodes = rows + cols;
        self.parent.clear();
        self.parent.extend(0..nodes);
        for &k in &self.positive {
            let (a, b) = (
                root(&mut self.parent, k / cols),
                root(&mut self.parent, rows + k % cols),
            );
            self.parent[a.max(b)] = a.min(b);
        }
        // Counting sort of the pairs by component root (stable: row-major inside).
        self.starts.clear();
        self.starts.resize(nodes + 1, 0);
        for &k in &self.positive {
            let r = root(&mut self.parent, k / cols);
            self.starts[r + 1] += 1;
        }
        for i in 0..nodes {
            self.starts[i + 1] += self.starts[i];
        }
        self.grouped.clear();
        self.grouped.resize(self.positive.len(), (0, 0, 0));
        for &k in &self.positive {
            let r = self.parent[k / cols];
            let slot = &mut self.starts[r];
            self.grouped[*slot] = (r, k / cols, k % cols);
            *slot += 1;
        }
        // `starts[r]` is now the end of component r's pairs.
        let mut start = 0;
        while start < self.grouped.len() {
            let end = self.starts[self.grouped[start].0];
            let group = &self.grouped[start..end];
            start = end;
            if let [(_, r, c)] = group {
                out.push((*r, *c));
                continue;
            }
            if group.len() > MAX_EDGES || !search_component(group, score, cols, out) {
                return false;
            }
        }
        true
    }
}

/// Finds the unique best matching of one component (`group`: `(root, row, col)` sorted by row),
/// appending its pairs to `out`; `false` for a tie or a component too large to search.
fn search_component(
    group: &[(usize, usize, usize)],
    score: &[f64],
    cols: usize,
    out: &mut Pairs,
) -> bool {
    let mut local_cols: Vec<usize> = group.iter().map(|e| e.2).collect();
    local_cols.sort_unstable();
    local_cols.dedup();
    let mut edges = Vec::with_capacity(group.len());
    let mut row_starts = vec![0];
    for (i, &(_, r, c)) in group.iter().enumerate() {
        if i > 0 && group[i - 1].1 != r {
            row_starts.push(edges.len());
        }
        let local = local_cols.partition_point(|&x| x < c);
        edges.push((r, local, score[r * cols + c]));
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
    out.extend(
        search
            .best_pairs
            .iter()
            .map(|&e| (edges[e].0, local_cols[edges[e].1])),
    );
    true
}
