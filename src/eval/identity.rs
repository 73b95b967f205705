//! Identity metrics (Ristani et al. 2016, "Performance Measures and a Data Set for Multi-Target,
//! Multi-Camera Tracking"): IDF1, IDR, IDP from the optimal one-to-one matching of gt and tracker
//! trajectories, with TrackEval's semantics (`trackeval/metrics/identity.py`: a frame-level match
//! is IoU >= 0.5).
//!
//! TrackEval solves a dense `(G + T)^2` assignment; its optimum keeps exactly the gt/tracker
//! pairs of a maximum-weight matching on the co-occurrence counts, so this module solves that
//! matching on the (sparse) co-occurrence graph instead. The counts are integers, so the
//! total is identical, at a fraction of the memory and time.

use super::data::SeqData;
use super::pairs::PairTable;
#[cfg(doc)]
use crate::association::assignment::Solver;

const THRESHOLD: f64 = 0.5;

/// Identity results; ratios are fractions, not percent.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Identity {
    /// `IDTP`: boxes matched under the trajectory matching.
    pub idtp: u64,
    /// `IDFN`: ground-truth boxes not matched.
    pub idfn: u64,
    /// `IDFP`: tracker boxes not matched.
    pub idfp: u64,
    /// `IDF1`.
    pub idf1: f64,
    /// `IDR`: identity recall.
    pub idr: f64,
    /// `IDP`: identity precision.
    pub idp: f64,
}

impl Identity {
    /// Derives IDF1/IDR/IDP from the counts.
    pub fn from_counts(idtp: u64, idfn: u64, idfp: u64) -> Identity {
        let (tp, fneg, fpos) = (idtp as f64, idfn as f64, idfp as f64);
        Identity {
            idtp,
            idfn,
            idfp,
            idr: tp / (tp + fneg).max(1.0),
            idp: tp / (tp + fpos).max(1.0),
            idf1: tp / (tp + 0.5 * fpos + 0.5 * fneg).max(1.0),
        }
    }

    /// Combines sequences: counts summed, ratios recomputed.
    pub fn combine(parts: &[Identity]) -> Identity {
        let sum = |f: fn(&Identity) -> u64| parts.iter().map(f).sum();
        Identity::from_counts(sum(|p| p.idtp), sum(|p| p.idfn), sum(|p| p.idfp))
    }
}

/// Evaluates the identity metrics on one sequence.
pub fn eval_identity(data: &SeqData) -> Identity {
    let (num_gt, num_tr) = (data.num_gt_dets() as u64, data.num_tracker_dets() as u64);
    // Co-occurrence counts (none when either side is empty: IDTP 0, as TrackEval's early
    // return gives) of (gt id, tracker id) at IoU >= 0.5.
    let mut table = PairTable::default();
    let mut counts: Vec<u32> = Vec::new();
    for frame in data.frames() {
        for (i, j, s) in frame.similarity.entries() {
            if s >= THRESHOLD {
                let p = table.index_of(frame.gt_ids[i], frame.tracker_ids[j]);
                if p == counts.len() {
                    counts.push(0);
                }
                counts[p] += 1;
            }
        }
    }
    let idtp = max_weight_matching(
        data.num_gt_ids,
        data.num_tracker_ids,
        table.pairs(),
        &counts,
    );
    Identity::from_counts(idtp, num_gt - idtp, num_tr - idtp)
}

/// Total weight of a maximum-weight matching of the bipartite graph (gt nodes `0..num_gt`,
/// tracker nodes `0..num_tr`) with the given positive integer edge weights.
///
/// Sparse successive shortest paths: each gt in turn is matched by a Dijkstra search over the
/// edges alone (Crouse's dual updates, as in [`Solver`], with a heap instead of a scan of every
/// column), where leaving a gt unmatched is a private extra column of cost `W` and an edge of
/// weight `w` costs `W - w` (`W` the largest weight). Integer costs make every step exact, and
/// memory and time follow the edges, not `gts x trackers` of a component.
pub(super) fn max_weight_matching(
    num_gt: usize,
    num_tr: usize,
    edges: &[(u32, u32)],
    weights: &[u32],
) -> u64 {
    const NONE: u32 = u32::MAX;
    let top = i64::from(weights.iter().copied().max().unwrap_or(0));
    // Edges by gt (counting sort), as (tracker column, cost).
    let mut starts = vec![0usize; num_gt + 1];
    edges.iter().for_each(|&(g, _)| starts[g as usize + 1] += 1);
    for g in 0..num_gt {
        starts[g + 1] += starts[g];
    }
    let mut fill = starts.clone();
    let mut adj = vec![(0u32, 0i64); edges.len()];
    for (&(g, t), &w) in edges.iter().zip(weights) {
        adj[fill[g as usize]] = (t, top - i64::from(w));
        fill[g as usize] += 1;
    }
    // Columns: the trackers, then one "unmatched" column per gt.
    let cols = num_tr + num_gt;
    let (mut u, mut v) = (vec![0i64; num_gt], vec![0i64; cols]);
    let (mut col4row, mut row4col) = (vec![NONE; num_gt], vec![NONE; cols]);
    let (mut shortest, mut path, mut done) =
        (vec![i64::MAX; cols], vec![NONE; cols], vec![false; cols]);
    let (mut visited_rows, mut visited_cols, mut touched) = (Vec::new(), Vec::new(), Vec::new());
    let mut heap = std::collections::BinaryHeap::new();
    // A gt without edges goes straight to its own column (nothing to skip: it costs one heap
    // push and pop).
    for start in 0..num_gt {
        let (mut row, mut min_val) = (start, 0i64);
        visited_rows.clear();
        visited_cols.clear();
        heap.clear();
        let sink = loop {
            visited_rows.push(row);
            let own = (num_tr + row, top);
            let row_edges = adj[starts[row]..starts[row + 1]]
                .iter()
                .map(|&(t, c)| (t as usize, c));
            for (col, cost) in row_edges.chain(std::iter::once(own)) {
                let reduced = min_val + cost - u[row] - v[col];
                if !done[col] && reduced < shortest[col] {
                    if shortest[col] == i64::MAX {
                        touched.push(col);
                    }
                    shortest[col] = reduced;
                    path[col] = row as u32;
                    heap.push(std::cmp::Reverse((reduced, col)));
                }
            }
            // The own column is always reachable, so the heap never runs dry.
            let col = loop {
                let std::cmp::Reverse((d, col)) = heap.pop().expect("own column in the heap");
                if !done[col] && d == shortest[col] {
                    break col;
                }
            };
            min_val = shortest[col];
            done[col] = true;
            visited_cols.push(col);
            if row4col[col] == NONE {
                break col;
            }
            row = row4col[col] as usize;
        };
        // Crouse's dual updates keep every reduced cost non-negative.
        u[start] += min_val;
        for &r in &visited_rows[1..] {
            u[r] += min_val - shortest[col4row[r] as usize];
        }
        for &c in &visited_cols {
            v[c] -= min_val - shortest[c];
        }
        let mut col = sink;
        loop {
            let r = path[col] as usize;
            row4col[col] = r as u32;
            let prev = std::mem::replace(&mut col4row[r], col as u32);
            if r == start {
                break;
            }
            col = prev as usize;
        }
        for c in touched.drain(..) {
            shortest[c] = i64::MAX;
            done[c] = false;
        }
    }
    // A gt left on its own column (index `num_tr` or more) finds no edge to it and adds 0.
    (0..num_gt)
        .map(|g| {
            let cost = adj[starts[g]..starts[g + 1]]
                .iter()
                .find(|e| e.0 == col4row[g])
                .map_or(top, |e| e.1);
            (top - cost) as u64
        })
        .sum()
}
