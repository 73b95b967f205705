//! The association of SORT (Bewley et al. 2016, official `associate_detections_to_trackers`)
//! and of OC-SORT's first round (Cao et al. 2023, `association.py` `associate`): when the
//! pairs with `IoU > threshold` are already one-to-one they are taken as they are; otherwise
//! the assignment maximises the total IoU (plus OC-SORT's direction term) over the whole
//! matrix; pairs with `IoU < threshold` are then rejected.
//!
//! Two paths with the same result. [`associate`] solves the dense `dets x tracks` matrix.
//! [`associate_sparse`] finds the overlapping pairs through a grid, checks the one-to-one
//! shortcut on them, and solves each connected component of the overlap graph on its own
//! (see [`crate::association::sparse`] for why that is exact: a pair without overlap has
//! weight 0 and is rejected whatever the threshold, as long as it is positive).
//!
//! Deviation from the official order: unmatched detections and tracks are listed in ascending
//! order (the official code lists the never-assigned ones first, then the rejected pairs,
//! which depends on how the solver breaks ties between zero-weight pairs). New tracks are
//! therefore started in detection order; only the numbering of ids can differ.

use crate::Result;
use crate::association::assignment::{Solver, linear_sum_assignment};
use crate::association::sparse::{Entry, SparseCosts, unmatched};
use crate::compute::SharedBackend;
use crate::trackers::phases::{Phase, timed};

/// Candidate pairs below which their costs are computed on the calling thread (OC-SORT's
/// direction term costs an `acos` a pair; SORT's costs are a copy).
const PARALLEL_MIN_PAIRS: usize = 1024;

/// Outcome of one SORT-style association between detections (rows) and tracks (columns).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Association {
    /// `(detection, track)` pairs, sorted by detection.
    pub matches: Vec<(usize, usize)>,
    /// Unmatched detections, ascending.
    pub unmatched_dets: Vec<usize>,
    /// Unmatched tracks, ascending.
    pub unmatched_tracks: Vec<usize>,
}

impl Association {
    fn from_matches(matches: Vec<(usize, usize)>, dets: usize, tracks: usize) -> Self {
        let (unmatched_dets, unmatched_tracks) = unmatched(&matches, dets, tracks);
        Self {
            matches,
            unmatched_dets,
            unmatched_tracks,
        }
    }
}

/// The dense path. `iou` and the matrix `cost` returns are row-major `dets x tracks`; when the
/// pairs with `IoU > threshold` are already one-to-one they are taken as they are (and `cost`
/// is never called), otherwise the cost is minimised; pairs with `IoU < threshold` are then
/// rejected.
pub(crate) fn associate(
    iou: &[f32],
    dets: usize,
    tracks: usize,
    threshold: f32,
    cost: impl FnOnce() -> Vec<f64>,
) -> Result<Association> {
    if tracks == 0 || dets == 0 {
        return Ok(Association::from_matches(Vec::new(), dets, tracks));
    }
    let listed = (0..dets).flat_map(|d| (0..tracks).map(move |t| (d, t, iou[d * tracks + t])));
    let kept = timed(Phase::Assign, || -> Result<Vec<_>> {
        Ok(match one_to_one(listed, dets, tracks, threshold) {
            Some(p) => p,
            None => linear_sum_assignment(&timed(Phase::Costs, cost), dets, tracks)?
                .into_iter()
                .filter(|&(d, t)| iou[d * tracks + t] >= threshold)
                .collect(),
        })
    })?;
    Ok(Association::from_matches(kept, dets, tracks))
}

/// The sparse path, equal to [`associate`] with `cost = -(IoU + extra)` for a positive
/// `threshold`: only the pairs of `det_xyxy x trk_xyxy` that overlap are looked at, and
/// `extra(det, track)` (OC-SORT's direction term) is added to those pairs only. The pairs come
/// from `backend` (on a GPU, found on the device).
pub(crate) fn associate_sparse(
    backend: &SharedBackend,
    det_xyxy: &[[f32; 4]],
    trk_xyxy: &[[f32; 4]],
    threshold: f32,
    extra: impl Fn(usize, usize) -> f64 + Sync,
    solver: &mut Solver,
) -> Result<Association> {
    let (dets, tracks) = (det_xyxy.len(), trk_xyxy.len());
    let (costs, sim) = timed(Phase::Costs, || {
        overlap_costs(backend, det_xyxy, trk_xyxy, extra)
    })?;
    let listed = costs
        .entries
        .iter()
        .zip(&sim)
        .map(|(e, &v)| (e.row as usize, e.col as usize, v));
    let kept = timed(Phase::Assign, || {
        match one_to_one(listed, dets, tracks, threshold) {
            Some(p) => Ok(p),
            None => solve_keep(&costs, &sim, threshold, solver),
        }
    })?;
    Ok(Association::from_matches(kept, dets, tracks))
}

/// OC-SORT's second rounds (BYTE, OCR) with IoU on the sparse path: `None` unless some pair's
/// IoU exceeds `threshold`, else the max-IoU assignment's `(det, box)` pairs at or above it.
pub(crate) fn rematch_sparse(
    backend: &SharedBackend,
    det_xyxy: &[[f32; 4]],
    boxes: &[[f32; 4]],
    threshold: f32,
    solver: &mut Solver,
) -> Result<Option<Vec<(usize, usize)>>> {
    let (costs, sim) = timed(Phase::Costs, || {
        overlap_costs(backend, det_xyxy, boxes, |_, _| 0.0)
    })?;
    if !sim.iter().any(|&v| v > threshold) {
        return Ok(None);
    }
    timed(Phase::Assign, || {
        solve_keep(&costs, &sim, threshold, solver)
    })
    .map(Some)
}

/// The overlapping pairs with their cost `-(IoU + extra)` and, in the same order, their IoU.
fn overlap_costs(
    backend: &SharedBackend,
    det_xyxy: &[[f32; 4]],
    trk_xyxy: &[[f32; 4]],
    extra: impl Fn(usize, usize) -> f64 + Sync,
) -> Result<(SparseCosts, Vec<f32>)> {
    let pairs = backend.iou_pairs(det_xyxy, trk_xyxy, false)?;
    let mut costs = SparseCosts::new(det_xyxy.len(), trk_xyxy.len());
    // Over the cores in contiguous chunks of pairs (each cost depends on its pair alone).
    costs.entries = crate::parallel::flat_map_chunks(&pairs, PARALLEL_MIN_PAIRS, |_, chunk| {
        let entry = |&(d, t, v): &(u32, u32, f32)| Entry {
            row: d,
            col: t,
            cost: -(f64::from(v) + extra(d as usize, t as usize)),
        };
        chunk.iter().map(entry).collect()
    });
    Ok((costs, pairs.into_iter().map(|p| p.2).collect()))
}

/// The assignment of every component (non-candidates weigh 0), keeping the pairs whose IoU
/// (`sim`, in entry order) is at least `threshold`.
fn solve_keep(
    costs: &SparseCosts,
    sim: &[f32],
    threshold: f32,
    solver: &mut Solver,
) -> Result<Vec<(usize, usize)>> {
    Ok(costs
        .solve_components_at(0.0, solver)?
        .into_iter()
        .filter(|&k| sim[k] >= threshold)
        .map(|k| (costs.entries[k].row as usize, costs.entries[k].col as usize))
        .collect())
}

/// The pairs `IoU > threshold` of `(det, track, iou)` in row-major order, if every row and
/// every column holds at most one and there is at least one (the official shortcut); `None`
/// otherwise.
fn one_to_one(
    pairs: impl Iterator<Item = (usize, usize, f32)>,
    dets: usize,
    tracks: usize,
    threshold: f32,
) -> Option<Vec<(usize, usize)>> {
    let (mut row_count, mut col_count) = (vec![0u32; dets], vec![0u32; tracks]);
    let mut out = Vec::new();
    for (d, t, _) in pairs.filter(|p| p.2 > threshold) {
        row_count[d] += 1;
        col_count[t] += 1;
        if row_count[d] > 1 || col_count[t] > 1 {
            return None;
        }
        out.push((d, t));
    }
    (!out.is_empty()).then_some(out)
}
