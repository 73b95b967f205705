//! Sparse association: the costs of candidate pairs only (found by spatial gating, see
//! [`crate::geometry::BoxGrid`]), split into the connected components of the candidate
//! graph, each component solved with the shared exact solver ([`Solver`], SciPy's
//! `linear_sum_assignment`) on its own small dense sub-matrix.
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
//! occur), and memory and time follow the number of candidate pairs and the size of the
//! largest component instead of `rows x cols`.

use super::assignment::{Pairs, Solver};
use crate::compute::SharedBackend;
use crate::{Error, Result};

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
    /// Mahalanobis-gated motion and appearance costs: always sparse on the CPU; on a GPU dense
    /// (the gating and cosine kernels) up to [`DENSE_MAX_PAIRS`].
    Gated,
    /// A stage whose sparse form deviates from the official code: dense up to
    /// [`DENSE_MAX_PAIRS`] on every backend.
    Official,
}

/// Which path a tracker's association stages take. Both give the same tracks; see the
/// module docs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum AssociationMode {
    /// By [`StageCost`]: IoU stages sparse above [`CPU_IOU_DENSE_MAX_PAIRS`] pairs on every
    /// backend, gated appearance stages always on the CPU and above [`DENSE_MAX_PAIRS`] on a
    /// GPU (where the dense matrices are kernels).
    #[default]
    Auto,
    /// Always the dense `tracks x detections` matrices.
    Dense,
    /// Always candidate pairs from spatial gating.
    Sparse,
}

impl AssociationMode {
    /// Whether a `rows x cols` stage of `cost` running on `backend` takes the sparse path.
    pub fn sparse(
        self,
        backend: &SharedBackend,
        rows: usize,
        cols: usize,
        cost: StageCost,
    ) -> bool {
        let pairs = rows.saturating_mul(cols);
        match self {
            Self::Dense => false,
            Self::Sparse => true,
            Self::Auto => match cost {
                StageCost::Iou => pairs > CPU_IOU_DENSE_MAX_PAIRS,
                StageCost::Gated => backend.is_cpu() || pairs > DENSE_MAX_PAIRS,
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

    /// The entries that are the only candidate of both their row and their column (isolated
    /// pairs, matched directly by every solver), and the others.
    pub fn split_isolated(&self) -> (Vec<Entry>, SparseCosts) {
        let (mut row_deg, mut col_deg) = (vec![0u32; self.rows], vec![0u32; self.cols]);
        for e in &self.entries {
            row_deg[e.row as usize] += 1;
            col_deg[e.col as usize] += 1;
        }
        let (alone, rest): (Vec<Entry>, Vec<Entry>) = self
            .entries
            .iter()
            .partition(|e| row_deg[e.row as usize] == 1 && col_deg[e.col as usize] == 1);
        let rest = SparseCosts {
            entries: rest,
            ..Self::new(self.rows, self.cols)
        };
        (alone, rest)
    }

    /// The connected components of the candidate graph: for each, its rows and columns
    /// (ascending) and its entries (in `(row, col)` order), components ordered by their
    /// smallest node (rows before columns).
    pub fn components(&self) -> Vec<Component> {
        let n = self.rows + self.cols;
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut used = vec![false; n];
        for e in &self.entries {
            let (r, c) = (e.row as usize, self.rows + e.col as usize);
            used[r] = true;
            used[c] = true;
            let (a, b) = (find(&mut parent, r), find(&mut parent, c));
            parent[a.max(b)] = a.min(b) as u32;
        }
        // Roots are the smallest node of each component (unions keep the smaller root).
        let mut slot = vec![u32::MAX; n];
        let mut out: Vec<Component> = Vec::new();
        for node in (0..n).filter(|&v| used[v]) {
            let root = find(&mut parent, node);
            if slot[root] == u32::MAX {
                slot[root] = out.len() as u32;
                out.push(Component::default());
            }
            let comp = &mut out[slot[root] as usize];
            if node < self.rows {
                comp.rows.push(node);
            } else {
                comp.cols.push(node - self.rows);
            }
        }
        for e in &self.entries {
            let root = find(&mut parent, e.row as usize);
            out[slot[root] as usize].entries.push(*e);
        }
        out
    }

    /// Min-cost assignment of every component on its dense sub-matrix, the pairs that are not
    /// candidates costing `fill`; returns the assigned candidate pairs (sorted by row) with
    /// their costs. Components of one pair are matched directly.
    pub fn solve_components(&self, fill: f64, solver: &mut Solver) -> Result<Vec<Entry>> {
        self.check()?;
        let (mut out, rest) = self.split_isolated();
        let (mut sub, mut present, mut pairs) = (Vec::new(), Vec::new(), Pairs::new());
        let mut col_pos = vec![0usize; self.cols];
        for comp in rest.components() {
            let (k, m) = (comp.rows.len(), comp.cols.len());
            if k == 1 || m == 1 {
                // One row or one column: the solver assigns it its cheapest pair (the lowest
                // index among equal costs, as SciPy's scan does); every pair of such a
                // component is a candidate, so the fill value never competes.
                let best = comp.entries.iter().fold(None::<Entry>, |b, e| match b {
                    Some(b) if b.cost <= e.cost => Some(b),
                    _ => Some(*e),
                });
                out.extend(best);
                continue;
            }
            for (j, &c) in comp.cols.iter().enumerate() {
                col_pos[c] = j;
            }
            sub.clear();
            sub.resize(k * m, fill);
            present.clear();
            present.resize(k * m, None);
            let mut r = 0;
            for e in &comp.entries {
                while comp.rows[r] != e.row as usize {
                    r += 1;
                }
                let at = r * m + col_pos[e.col as usize];
                sub[at] = e.cost;
                present[at] = Some(*e);
            }
            solver.solve(&sub, k, m, &mut pairs)?;
            out.extend(pairs.iter().filter_map(|&(i, j)| present[i * m + j]));
        }
        out.sort_unstable_by_key(|e| (e.row, e.col));
        Ok(out)
    }
}

/// One connected component of a [`SparseCosts`] graph.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Component {
    /// Rows of the component, ascending.
    pub rows: Vec<usize>,
    /// Columns of the component, ascending.
    pub cols: Vec<usize>,
    /// Its candidate pairs, in `(row, col)` order.
    pub entries: Vec<Entry>,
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
