//! Identity metrics (Ristani et al. 2016, "Performance Measures and a Data Set for Multi-Target,
//! Multi-Camera Tracking"): IDF1, IDR, IDP from the optimal one-to-one matching of gt and tracker
//! trajectories, with TrackEval's semantics (`trackeval/metrics/identity.py`: a frame-level match
//! is IoU >= 0.5).
//!
//! TrackEval solves a dense `(G + T)^2` assignment; its optimum keeps exactly the gt/tracker
//! pairs of a maximum-weight matching on the co-occurrence counts, so this module solves that
//! matching per connected component of the (sparse) co-occurrence graph instead. The counts
//! are integers, so the result is identical, at a fraction of the memory and time.

use super::data::SeqData;
use super::pairs::PairTable;
use crate::Result;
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
pub fn eval_identity(data: &SeqData, solver: &mut Solver) -> Result<Identity> {
    let (num_gt, num_tr) = (data.num_gt_dets() as u64, data.num_tracker_dets() as u64);
    if num_tr == 0 || num_gt == 0 {
        return Ok(Identity::from_counts(0, num_gt, num_tr));
    }
    // Co-occurrence counts of (gt id, tracker id) at IoU >= 0.5.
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
        solver,
    )?;
    Ok(Identity::from_counts(idtp, num_gt - idtp, num_tr - idtp))
}

/// Total weight of a maximum-weight matching of the bipartite graph with the given weighted
/// edges, solved exactly per connected component.
fn max_weight_matching(
    num_gt: usize,
    num_tr: usize,
    edges: &[(u32, u32)],
    weights: &[u32],
    solver: &mut Solver,
) -> Result<u64> {
    // Union-find over gt nodes 0..num_gt and tracker nodes num_gt.. .
    let mut parent: Vec<usize> = (0..num_gt + num_tr).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for &(g, t) in edges {
        let (a, b) = (
            find(&mut parent, g as usize),
            find(&mut parent, num_gt + t as usize),
        );
        if a != b {
            parent[a] = b;
        }
    }
    // Edges grouped by component root.
    let mut by_root: Vec<(usize, usize)> = edges
        .iter()
        .enumerate()
        .map(|(e, &(g, _))| (find(&mut parent, g as usize), e))
        .collect();
    by_root.sort_unstable();
    let mut local = vec![u32::MAX; num_gt + num_tr];
    let (mut gts, mut trs, mut cost, mut matches) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut total = 0u64;
    for group in by_root.chunk_by(|a, b| a.0 == b.0) {
        if let [(_, e)] = group {
            total += u64::from(weights[*e]);
            continue;
        }
        gts.clear();
        trs.clear();
        for &(_, e) in group {
            let (g, t) = (edges[e].0 as usize, num_gt + edges[e].1 as usize);
            for (node, list) in [(g, &mut gts), (t, &mut trs)] {
                if local[node] == u32::MAX {
                    local[node] = list.len() as u32;
                    list.push(node);
                }
            }
        }
        let nt = trs.len();
        cost.clear();
        cost.resize(gts.len() * nt, 0.0);
        for &(_, e) in group {
            let (g, t) = (edges[e].0 as usize, num_gt + edges[e].1 as usize);
            cost[local[g] as usize * nt + local[t] as usize] = f64::from(weights[e]);
        }
        solver.solve_max(&cost, gts.len(), nt, &mut matches)?;
        total += matches
            .iter()
            .map(|&(r, c)| cost[r * nt + c] as u64)
            .sum::<u64>();
        for &node in gts.iter().chain(&trs) {
            local[node] = u32::MAX;
        }
    }
    Ok(total)
}
