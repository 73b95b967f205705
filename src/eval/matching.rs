//! Per-frame Hungarian matching for the metrics, with an exact shortcut.
//!
//! TrackEval keeps only the matched pairs of positive score from
//! `linear_sum_assignment(-score)`. When no row and no column holds more than one positive
//! score, every optimal assignment contains exactly those positive entries (each is counted at
//! most once and the rest are zero), so they are the answer without running the solver. Any
//! other matrix goes to the SciPy-exact solver, whose tie-breaking then decides.

use crate::Result;
use crate::association::assignment::{Pairs, Solver};

/// Reusable buffers for [`Matcher::solve_max`].
#[derive(Default)]
pub(crate) struct Matcher {
    solver: Solver,
    row_hits: Vec<u32>,
    col_hits: Vec<u32>,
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
        self.row_hits.clear();
        self.row_hits.resize(rows, 0);
        self.col_hits.clear();
        self.col_hits.resize(cols, 0);
        let mut conflict = false;
        for (k, _) in score.iter().enumerate().filter(|(_, s)| **s > 0.0) {
            let (r, c) = (k / cols, k % cols);
            self.row_hits[r] += 1;
            self.col_hits[c] += 1;
            conflict |= self.row_hits[r] > 1 || self.col_hits[c] > 1;
            if conflict {
                break;
            }
        }
        if conflict || score.iter().any(|s| s.is_nan() || *s < 0.0) {
            return self.solver.solve_max(score, rows, cols, out);
        }
        out.clear();
        out.extend(
            score
                .iter()
                .enumerate()
                .filter(|(_, s)| **s > 0.0)
                .map(|(k, _)| (k / cols, k % cols)),
        );
        Ok(())
    }
}
