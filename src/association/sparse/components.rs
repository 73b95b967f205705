//! The connected components of a sparse candidate graph, in flat arrays (one allocation per
//! field for the whole frame, not three per component), and the solves over them, spread
//! over the cores.
//!
//! Components are found by union-find over the candidate pairs and numbered by their
//! smallest node (rows before columns); a counting sort then lays out each component's
//! rows and columns contiguously, ascending, and its pairs are read in place, row by row.
//! Components are independent problems, so solving them on several threads in contiguous
//! chunks and concatenating the results in component order gives the same pairs whatever
//! the thread count (each component is solved by the same code on any thread).

use super::{Entry, SparseCosts, find};
use crate::Result;
use crate::association::assignment::{Pairs, Solver};

mod matching;
pub use matching::Matcher;

/// The least estimated work (see [`solve_weight`]) a thread takes at a time in
/// [`Components::solve_each`]; less than twice as much in all stays on the calling thread.
/// A thread costs about as much as a few hundred of the small solves (2 x 2 to 4 x 4) that
/// most of a crowd's components need, each of weight 22 to about 64.
const PARALLEL_MIN_WEIGHT: u64 = 8192;

/// Estimated work of solving component `c` on its pairs ([`Matcher`]): a fixed cost per
/// solve, plus its rows and columns, plus its pairs.
fn solve_weight(c: &Component<'_>) -> u64 {
    let pairs: usize = (0..c.rows.len()).map(|i| c.row_entries(i).len()).sum();
    (16 + c.rows.len() + c.cols.len() + 4 * pairs) as u64
}

/// The connected components of a [`SparseCosts`] graph (rows and columns without a
/// candidate belong to none). A component's pairs are read in place from the graph's
/// entries, row by row (every pair of a row is in its row's component), so they are never
/// copied.
#[derive(Debug, Clone, PartialEq)]
pub struct Components<'a> {
    entries: &'a [Entry],
    row_ptr: Vec<u32>,
    rows: Vec<u32>,
    row_start: Vec<u32>,
    cols: Vec<u32>,
    col_start: Vec<u32>,
    /// Per column, its position among its component's columns (for the sub-matrices).
    col_pos: Vec<u32>,
}

/// One component of [`Components`]: its rows and columns (ascending) and its candidate
/// pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component<'a> {
    /// Rows, ascending.
    pub rows: &'a [u32],
    /// Columns, ascending.
    pub cols: &'a [u32],
    entries: &'a [Entry],
    row_ptr: &'a [u32],
    col_pos: &'a [u32],
}

impl<'a> Component<'a> {
    /// The candidate pairs of row `rows[i]`, by column.
    pub fn row_entries(&self, i: usize) -> &'a [Entry] {
        let r = self.rows[i] as usize;
        &self.entries[self.row_ptr[r] as usize..self.row_ptr[r + 1] as usize]
    }

    /// The index in the graph's entries ([`SparseCosts::entries`]) of the candidate pair at
    /// row position `i` and column position `j`, if there is one.
    pub fn index_at(&self, i: usize, j: usize) -> Option<usize> {
        let (r, col) = (self.rows[i] as usize, self.cols[j]);
        let start = self.row_ptr[r] as usize;
        let row = self.row_entries(i);
        let k = row.partition_point(|e| e.col < col);
        row.get(k)
            .is_some_and(|e| e.col == col)
            .then_some(start + k)
    }

    /// Whether the component is one pair alone in its row and its column.
    pub fn is_isolated(&self) -> bool {
        self.rows.len() == 1 && self.cols.len() == 1
    }

    /// Writes each candidate's cost into the row-major sub-matrix `out` (rows `stride` long)
    /// at its row and column positions within [`Component::rows`] and [`Component::cols`].
    pub fn scatter_costs(&self, out: &mut [f64], stride: usize) {
        for i in 0..self.rows.len() {
            for e in self.row_entries(i) {
                out[i * stride + self.col_pos[e.col as usize] as usize] = e.cost;
            }
        }
    }

    /// Whether the component has no choice to make beyond its cheapest pair: one row or one
    /// column (an isolated pair included).
    pub fn is_trivial(&self) -> bool {
        self.rows.len() == 1 || self.cols.len() == 1
    }

    /// The index in the graph's entries of its cheapest pair, the first in `(row, col)` order
    /// among equal costs (as SciPy's scan assigns a one-row or one-column matrix).
    pub fn cheapest_index(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for i in 0..self.rows.len() {
            let start = self.row_ptr[self.rows[i] as usize] as usize;
            for (k, e) in self.row_entries(i).iter().enumerate() {
                if best.is_none_or(|b| self.entries[b].cost > e.cost) {
                    best = Some(start + k);
                }
            }
        }
        best
    }
}

impl<'a> Components<'a> {
    /// The components of `costs`, whose entries must be sorted by `(row, col)` and in range
    /// (see [`SparseCosts::check`]).
    pub fn of(costs: &'a SparseCosts) -> Self {
        let n = costs.rows + costs.cols;
        let col_node = |c: u32| costs.rows + c as usize;
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut used = vec![false; n];
        let row_ptr = costs.row_starts();
        for r in 0..costs.rows {
            let row = &costs.entries[row_ptr[r] as usize..row_ptr[r + 1] as usize];
            used[r] = !row.is_empty();
            // Only a row's own pairs join its node, and they are all here: it starts as its
            // own root, and the root of its tree is carried along instead of looked up.
            let mut root = r;
            for e in row {
                let c = col_node(e.col);
                used[c] = true;
                let other = find(&mut parent, c);
                if other != root {
                    parent[root.max(other)] = root.min(other) as u32;
                    root = root.min(other);
                }
            }
        }
        // Roots are only ever linked below a smaller root and paths halved towards them, so
        // every node's parent is at most the node itself and each root is its component's
        // smallest node. One ascending pass therefore numbers the components in the order of
        // their smallest node, a node taking its parent's number, which is already final.
        let mut id = vec![u32::MAX; n];
        let mut count = 0u32;
        for node in (0..n).filter(|&v| used[v]) {
            let p = parent[node] as usize;
            id[node] = if p == node {
                count += 1;
                count - 1
            } else {
                id[p]
            };
        }
        let count = count as usize;
        let row_ids = (0..costs.rows)
            .filter(|&r| used[r])
            .map(|r| (id[r], r as u32));
        let (rows, row_start) = bucket(count, row_ids, |_, _| ());
        let col_ids = (0..costs.cols as u32)
            .filter(|&c| used[col_node(c)])
            .map(|c| (id[col_node(c)], c));
        let mut col_pos = vec![u32::MAX; costs.cols];
        let (cols, col_start) = bucket(count, col_ids, |c, pos| col_pos[c as usize] = pos);
        Self {
            entries: &costs.entries,
            row_ptr,
            rows,
            row_start,
            cols,
            col_start,
            col_pos,
        }
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.row_start.len().saturating_sub(1)
    }

    /// Whether there is none (no candidate pair).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Component `k` (`k < len()`).
    pub fn get(&self, k: usize) -> Component<'_> {
        let range = |start: &[u32]| start[k] as usize..start[k + 1] as usize;
        Component {
            rows: &self.rows[range(&self.row_start)],
            cols: &self.cols[range(&self.col_start)],
            entries: self.entries,
            row_ptr: &self.row_ptr,
            col_pos: &self.col_pos,
        }
    }

    /// The components in order.
    pub fn iter(&self) -> impl Iterator<Item = Component<'_>> {
        (0..self.len()).map(|k| self.get(k))
    }

    /// `solve(component, solver, scratch, out)` for each component of `ids`, the outputs
    /// concatenated in the order of `ids`: on the calling thread with `solver` when there is
    /// little to solve, else over the cores in contiguous chunks of about equal estimated work
    /// (see [`crate::parallel::map_balanced`]). The first error, in `ids` order, is returned.
    pub fn solve_each<T: Send>(
        &self,
        ids: &[u32],
        solver: &mut Solver,
        solve: impl Fn(Component<'_>, &mut Solver, &mut Scratch, &mut Vec<T>) -> Result<()> + Sync,
    ) -> Result<Vec<T>> {
        let run = |ids: &[u32], solver: &mut Solver| -> Result<Vec<T>> {
            let (mut scratch, mut out) = (Scratch::default(), Vec::new());
            for &k in ids {
                solve(self.get(k as usize), solver, &mut scratch, &mut out)?;
            }
            Ok(out)
        };
        let weight = |&k: &u32| solve_weight(&self.get(k as usize));
        // The chunk that finds `solver` free reuses its buffers (all of them when one thread
        // solves everything); the others start their own. Buffers never change a result.
        let shared = std::sync::Mutex::new(solver);
        let parts = crate::parallel::map_balanced(ids, weight, PARALLEL_MIN_WEIGHT, |chunk| {
            match shared.try_lock() {
                Ok(mut solver) => run(chunk, &mut solver),
                Err(_) => run(chunk, &mut Solver::new()),
            }
        });
        let mut out = Vec::new();
        for part in parts {
            out.extend(part?);
        }
        Ok(out)
    }
}

/// Reusable buffers of one thread's component solves.
#[derive(Debug, Default)]
pub struct Scratch {
    /// A component's dense sub-matrix.
    pub sub: Vec<f64>,
    /// The solver's assigned positions in it.
    pub pairs: Pairs,
    /// The buffers of the solves on the candidate pairs alone.
    pub matcher: Matcher,
}

/// Counting sort of `(bucket, item)` into `buckets` contiguous runs (items keep their input
/// order within a run): the items and the runs' starts (`buckets + 1` offsets). `placed`
/// learns each item's position within its run.
fn bucket<T: Copy + Default>(
    buckets: usize,
    items: impl Iterator<Item = (u32, T)> + Clone,
    mut placed: impl FnMut(T, u32),
) -> (Vec<T>, Vec<u32>) {
    let mut start = vec![0u32; buckets + 1];
    for (b, _) in items.clone() {
        start[b as usize + 1] += 1;
    }
    for k in 0..buckets {
        start[k + 1] += start[k];
    }
    let mut at = start.clone();
    let mut out = vec![T::default(); start[buckets] as usize];
    for (b, item) in items {
        let b = b as usize;
        out[at[b] as usize] = item;
        placed(item, at[b] - start[b]);
        at[b] += 1;
    }
    (out, start)
}
