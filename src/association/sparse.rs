//! Sparse association: the costs of candidate pairs only (found by spatial gating, see
//! [`crate::geometry::BoxGrid`]), split into the connected components of the candidate
//! graph, each component solved on its candidate pairs alone ([`Matcher`]: the shortest
//! augmenting paths of the shared exact solver, [`Solver`], over the pairs instead of a dense
//! sub-matrix).
//!
//! Why the split is exact. Each stage of the SORT family fills the pairs that are not
//! candidates with one constant and then drops every assigned pair that is not a candidate:
//! `0` on `-IoU` (SORT, OC-SORT: a non-overlapping pair has IoU 0 and is below any positive
//! threshold), `max_distance + 1e-5` on gated costs (DeepSORT `min_cost_matching`), and
//! lapjv's `limit / 2` padding (ByteTrack). With such a constant the optimum of the whole
//! matrix is, up to pairs that are dropped anyway, the union of the optima of the components:
//! an assignment can only gain from a candidate pair, and candidate pairs never cross
//! components. Results therefore equal the dense path's whenever its optimum is unique (ties
//! between equal-cost optima may be broken differently; with real-valued costs they do not
//! occur), and memory and time follow the number of candidate pairs instead of `rows x cols`.
//!
//! Why not a dense sub-matrix per component. Above about three times the default density of
//! [`crate::synth`] (900 people on a 1920x1080 frame) the overlap graph percolates: one
//! component holds much of the crowd, whose sub-matrix grows as its rows times its columns
//! and its dense solve as their cube, while its pairs stay a few per row (the README gives
//! the figures).

use super::assignment::Solver;
use crate::{Error, Result};

mod components;
pub use components::{Component, Components, Matcher, Scratch};

/// In [`AssociationMode::Auto`], stages of more pairs than this take the sparse path on every
/// backend, and a stage whose sparse form deviates from the official code (OC-SORT's first
/// round) stays dense up to it.
pub const DENSE_MAX_PAIRS: usize = 250_000;

/// IoU stages of at most this many pairs stay dense in [`AssociationMode::Auto`]: below about
/// 64 x 64 the grid costs more than the matrix (measured on the CPU with SORT and ByteTrack on
/// random walkers; MOT17's frames are smaller). Above it the sparse path wins on a GPU too:
/// its pairs are found on the device, and solving the small components costs far less than
/// reading back and solving the whole matrix.
pub const CPU_IOU_DENSE_MAX_PAIRS: usize = 4096;

/// What a stage's costs are, which decides where [`AssociationMode::Auto`] takes the sparse
/// path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageCost {
    /// IoU or score-fused IoU: sparse above [`CPU_IOU_DENSE_MAX_PAIRS`] pairs on every backend.
    Iou,
    /// Mahalanobis-gated motion and appearance costs: always sparse, on every backend. The
    /// sparse path asks the backend for every track's gate once a frame (one round trip on a
    /// GPU, batched over a stream group's streams) and computes the candidates' costs on the
    /// host; the dense path would run the gating and cosine kernels once per matching-cascade
    /// level, two round trips a level (DeepSORT at 800 people: 46 submissions and 24 round
    /// trips a frame).
    Gated,
    /// A stage whose sparse form deviates from the official code: dense up to
    /// [`DENSE_MAX_PAIRS`] on every backend.
    Official,
}

/// Which path a tracker's association stages take. Both give the same tracks; see the
/// module docs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum AssociationMode {
    /// By [`StageCost`]: IoU stages sparse above [`CPU_IOU_DENSE_MAX_PAIRS`] pairs, gated
    /// appearance stages always, stages whose sparse form deviates above [`DENSE_MAX_PAIRS`];
    /// the same on every backend.
    #[default]
    Auto,
    /// Always the dense `tracks x detections` matrices.
    Dense,
    /// Always candidate pairs from spatial gating.
    Sparse,
}

impl AssociationMode {
    /// Whether a `rows x cols` stage of `cost` takes the sparse path.
    pub fn sparse(self, rows: usize, cols: usize, cost: StageCost) -> bool {
        let pairs = rows.saturating_mul(cols);
        match self {
            Self::Dense => false,
            Self::Sparse => true,
            Self::Auto => match cost {
                StageCost::Iou => pairs > CPU_IOU_DENSE_MAX_PAIRS,
                StageCost::Gated => true,
                StageCost::Official => pairs > DENSE_MAX_PAIRS,
            },
        }
    }
}

/// One candidate pair and its cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// Row (track) index.
    pub row: u32,
    /// Column (detection) index.
    pub col: u32,
    /// Cost of the pair.
    pub cost: f64,
}

/// The candidate pairs of a `rows x cols` problem, sorted by row then column, each once.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SparseCosts {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Candidate pairs, sorted by `(row, col)`.
    pub entries: Vec<Entry>,
}

impl SparseCosts {
    /// An empty problem of the given shape.
    pub fn new(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            entries: Vec::new(),
        }
    }

    /// The entries of the row-major dense matrix `cost` for which `keep` holds.
    pub fn from_dense(cost: &[f64], rows: usize, cols: usize, keep: impl Fn(f64) -> bool) -> Self {
        let mut s = Self::new(rows, cols);
        for (k, &c) in cost.iter().enumerate().filter(|(_, c)| keep(**c)) {
            s.entries.push(Entry {
                row: (k / cols) as u32,
                col: (k % cols) as u32,
                cost: c,
            });
        }
        s
    }

    /// Errors unless the entries are in range, sorted by `(row, col)` without repeats, and
    /// their costs are not NaN or `-inf`.
    pub fn check(&self) -> Result<()> {
        let mut prev: Option<(u32, u32)> = None;
        for e in &self.entries {
            if e.row as usize >= self.rows || e.col as usize >= self.cols {
                return Err(Error::Invalid(format!(
                    "sparse assignment: pair ({}, {}) outside {} x {}",
                    e.row, e.col, self.rows, self.cols
                )));
            }
            if prev.is_some_and(|p| p >= (e.row, e.col)) {
                return Err(Error::Invalid(
                    "sparse assignment: pairs not sorted by (row, col) or repeated".into(),
                ));
            }
            if e.cost.is_nan() || e.cost == f64::NEG_INFINITY {
                return Err(Error::Invalid(format!(
                    "sparse assignment: invalid cost {}",
                    e.cost
                )));
            }
            prev = Some((e.row, e.col));
        }
        Ok(())
    }

    /// Where each row's entries start in [`SparseCosts::entries`] (sorted by row): `rows + 1`
    /// offsets, row `r`'s entries at `start[r]..start[r + 1]`.
    pub fn row_starts(&self) -> Vec<u32> {
        let mut start = vec![0u32; self.rows + 1];
        for e in &self.entries {
            start[e.row as usize + 1] += 1;
        }
        for r in 0..self.rows {
            start[r + 1] += start[r];
        }
        start
    }

    /// Min-cost assignment of every connected component of the candidate graph as its dense
    /// sub-matrix would give it, the pairs that are not candidates costing `fill`; returns the
    /// assigned candidate pairs (sorted by row) with their costs. Components of one row or one
    /// column (an isolated pair included) are matched directly, the others solved on their
    /// pairs ([`Matcher`]) unless it leaves them to the sub-matrix (a candidate costing more
    /// than `fill` that the dense solve could be forced to take); all over the cores (see
    /// [`Components::solve_each`]).
    pub fn solve_components(&self, fill: f64, solver: &mut Solver) -> Result<Vec<Entry>> {
        let at = self.solve_components_at(fill, solver)?;
        Ok(at.into_iter().map(|k| self.entries[k]).collect())
    }

    /// As [`SparseCosts::solve_components`], the assigned pairs given as their indices in
    /// [`SparseCosts::entries`] (ascending: the entries are sorted by row), so that a caller
    /// reads what it keeps beside the entries (SORT's IoU) without searching for them.
    pub fn solve_components_at(&self, fill: f64, solver: &mut Solver) -> Result<Vec<usize>> {
        self.check()?;
        let comps = Components::of(self);
        let all: Vec<u32> = (0..comps.len() as u32).collect();
        let solved = comps.solve_each(&all, solver, |comp, solver, scratch, out| {
            if comp.is_trivial() {
                // The solver assigns such a component its cheapest pair; every pair of it is
                // a candidate, so the fill value never competes.
                out.extend(comp.cheapest_index());
                return Ok(());
            }
            if let Some(found) = scratch.matcher.solve(&comp, fill) {
                out.extend(found);
                return Ok(());
            }
            let (k, m) = (comp.rows.len(), comp.cols.len());
            scratch.sub.clear();
            scratch.sub.resize(k * m, fill);
            comp.scatter_costs(&mut scratch.sub, m);
            solver.solve(&scratch.sub, k, m, &mut scratch.pairs)?;
            out.extend(
                scratch
                    .pairs
                    .iter()
                    .filter_map(|&(i, j)| comp.index_at(i, j)),
            );
            Ok(())
        })?;
        // Each row is assigned at most once: placing pairs by row sorts them in linear time.
        let mut by_row: Vec<Option<usize>> = vec![None; self.rows];
        for e in solved {
            by_row[self.entries[e].row as usize] = Some(e);
        }
        Ok(by_row.into_iter().flatten().collect())
    }
}

/// Root of `x` in the union-find forest `parent`, halving paths on the way.
pub(crate) fn find(parent: &mut [u32], mut x: usize) -> usize {
    while parent[x] as usize != x {
        parent[x] = parent[parent[x] as usize];
        x = parent[x] as usize;
    }
    x
}

/// The rows and columns of a `rows x cols` problem that `matches` leaves unmatched, ascending.
pub fn unmatched(matches: &[(usize, usize)], rows: usize, cols: usize) -> (Vec<usize>, Vec<usize>) {
    let (mut row_used, mut col_used) = (vec![false; rows], vec![false; cols]);
    for &(r, c) in matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    (
        (0..rows).filter(|&r| !row_used[r]).collect(),
        (0..cols).filter(|&c| !col_used[c]).collect(),
    )
}

#[cfg(test)]
mod tests;
