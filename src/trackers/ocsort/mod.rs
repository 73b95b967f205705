//! OC-SORT (Cao et al. 2023, "Observation-Centric SORT: Rethinking SORT for Robust
//! Multi-Object Tracking"), following `noahcao/OC_SORT` `trackers/ocsort_tracker/ocsort.py`
//! (`OCSort.update`), `association.py` and `kalmanfilter.py`.
//!
//! Per frame: detections scoring above `det_thresh` are matched to the Kalman predictions on
//! IoU plus the observation-centric momentum term (OCM); optionally (BYTE) the low-score ones
//! are matched to the remaining predictions; the remaining high-score detections are then
//! matched to the remaining tracks' last observations (observation-centric recovery, OCR).
//! A track observed again after a gap re-updates its filter along a virtual trajectory (ORU).
//! Reported boxes are the tracks' last observations.
//!
//! On the shared compute backend: Kalman predict of all tracks, the IoU matrices (first
//! round, and the BYTE / OCR rounds with `asso_func = iou`; GIoU, DIoU, CIoU and centre
//! distance have no kernel and stay on the host) and the Kalman update of every match. ORU's
//! re-update of one track along its virtual trajectory after a gap (a few predicts and
//! updates of a single track) stays on the host `TrackBatch`: it is per-track bookkeeping.
//!
//! The first round's direction term is added to every pair, overlapping or not, as the
//! official code does, so that round is dense by nature: a pair with IoU 0, which is always
//! rejected, can still take a detection from a valid match. On the sparse path
//! ([`crate::association::sparse`], taken by [`AssociationMode::Auto`] only above
//! [`crate::association::sparse::DENSE_MAX_PAIRS`] pairs, i.e. in crowds of several hundred
//! and more) the term counts on overlapping pairs only (deviation): the round then splits into
//! independent components. On the seven MOT17 FRCNN sequences forcing the sparse path moves
//! HOTA from 47.020 to 46.995. The BYTE and OCR rounds are exact on both paths.
//!
//! Deviation: the predicts inside ORU use the SORT predict of [`crate::motion`], which zeroes an
//! area velocity that would make the area non-positive; the official filter's plain predict
//! never meets that case on a box it has just been updated with.

mod association;
mod observations;
mod recent;

pub use association::AssoFunc;

use serde::{Deserialize, Serialize};

use super::phases::{Phase, timed};
use super::sort::{
    associate, associate_sparse, predicted_xyxy, rematch_sparse, retain_slots, state_is_valid,
};
use super::{AssociationMode, FrameInput, StageSpec, TrackOutput, Tracker};
use crate::association::assignment::{Solver, linear_sum_assignment};
use crate::association::sparse::StageCost;
use crate::compute::SharedBackend;
use crate::geometry::tlwh_to_xyxy;
use crate::motion::cmc::apply_warp_all;
use crate::motion::{MotionModel, TrackBatch};
use crate::{Error, Result};
use association::direction_term;
use observations::{Observation, OcTrack, observe_all};

/// OC-SORT parameters; `Default` gives the official defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OcSortConfig {
    /// Detections scoring strictly above this take part in the first and OCR rounds and may
    /// start tracks. Default 0.6.
    pub det_thresh: f32,
    /// Lower bound (exclusive) of the scores the BYTE round uses; its upper bound (exclusive)
    /// is `det_thresh`. Default 0.1.
    pub low_thresh: f32,
    /// Frames a track may go unmatched before it is deleted. Default 30.
    pub max_age: u32,
    /// Consecutive matches a track needs before it is reported (every track is reported during
    /// the first `min_hits` frames). Default 3.
    pub min_hits: u32,
    /// Smallest similarity (IoU in the first round, `asso_func` in the others) for a match.
    /// Default 0.3.
    pub iou_threshold: f32,
    /// How many frames back the OCM direction is measured. Default 3.
    pub delta_t: u32,
    /// Weight of the OCM direction-consistency term (`inertia`, `vdc_weight`). Default 0.2.
    pub inertia: f32,
    /// Similarity of the BYTE and OCR rounds. Default `iou`.
    pub asso_func: AssoFunc,
    /// Whether to run the BYTE round on low-score detections. Default false.
    pub use_byte: bool,
    /// Camera-motion compensation, as Deep OC-SORT adds it: after the predict, the Kalman box
    /// and the boxes each track keeps (observations, ORU state) are moved by the frame's
    /// camera warp (`--cmc`, `--warps-file`). Default false: the official OC-SORT has none.
    pub cmc: bool,
}

impl Default for OcSortConfig {
    fn default() -> Self {
        Self {
            det_thresh: 0.6,
            low_thresh: 0.1,
            max_age: 30,
            min_hits: 3,
            iou_threshold: 0.3,
            delta_t: 3,
            inertia: 0.2,
            asso_func: AssoFunc::Iou,
            use_byte: false,
            cmc: false,
        }
    }
}

/// The OC-SORT tracker.
#[derive(Debug, Clone)]
pub struct OcSort {
    cfg: OcSortConfig,
    batch: TrackBatch,
    tracks: Vec<OcTrack>,
    frame_count: u32,
    next_id: u64,
    backend: SharedBackend,
    mode: AssociationMode,
    solver: Solver,
}

impl OcSort {
    /// A tracker with the given parameters; errors when a parameter is out of range.
    pub fn new(cfg: OcSortConfig) -> Result<Self> {
        Self::with_backend(cfg, SharedBackend::cpu())
    }

    /// As [`Self::new`], running the numeric kernels on `backend`.
    pub fn with_backend(cfg: OcSortConfig, backend: SharedBackend) -> Result<Self> {
        let finite = [cfg.det_thresh, cfg.low_thresh, cfg.inertia];
        if !finite.iter().all(|v| v.is_finite()) || !(0.0..=1.0).contains(&cfg.iou_threshold) {
            return Err(Error::Invalid(format!(
                "ocsort: thresholds must be finite and iou_threshold in [0, 1]: {cfg:?}"
            )));
        }
        Ok(Self {
            cfg,
            batch: TrackBatch::new(MotionModel::Xysr),
            tracks: Vec::new(),
            frame_count: 0,
            next_id: 1,
            backend,
            mode: AssociationMode::Auto,
            solver: Solver::new(),
        })
    }

    /// Whether a `rows x cols` round takes the sparse path: the similarity must be IoU (the
    /// other `asso_func`s are non-zero for boxes that do not overlap) and the threshold
    /// positive. `exact` says whether the sparse round equals the dense one (see
    /// [`AssociationMode::sparse`]).
    fn sparse(&self, rows: usize, cols: usize, iou_only: bool, exact: bool) -> bool {
        (iou_only || self.cfg.asso_func == AssoFunc::Iou)
            && self.cfg.iou_threshold > 0.0
            && self.mode.sparse(
                rows,
                cols,
                if exact {
                    StageCost::Iou
                } else {
                    StageCost::Official
                },
            )
    }

    /// `asso_func` similarity `dets x boxes`: IoU on the backend, the others on the host.
    fn similarity(&self, dets: &[[f32; 4]], boxes: &[[f32; 4]]) -> Result<Vec<f32>> {
        match self.cfg.asso_func {
            AssoFunc::Iou => self.backend.iou_matrix(dets, boxes, false),
            f => Ok(f.matrix(dets, boxes)),
        }
    }

    /// The official second rounds (BYTE, OCR) of `dets` against `boxes`: `None` unless some
    /// pair's similarity exceeds the threshold, else a min-cost assignment on `-sim` keeping
    /// the `(det, box)` pairs at or above it.
    fn rematch(
        &mut self,
        dets: &[[f32; 4]],
        boxes: &[[f32; 4]],
    ) -> Result<Option<Vec<(usize, usize)>>> {
        let thr = self.cfg.iou_threshold;
        if self.sparse(dets.len(), boxes.len(), false, true) {
            return rematch_sparse(&self.backend, dets, boxes, thr, &mut self.solver);
        }
        let sim = timed(Phase::Costs, || self.similarity(dets, boxes))?;
        let trks = boxes.len();
        if !sim.iter().any(|&v| v > thr) {
            return Ok(None);
        }
        let cost: Vec<f64> = sim.iter().map(|&v| -f64::from(v)).collect();
        let pairs = timed(Phase::Assign, || {
            linear_sum_assignment(&cost, dets.len(), trks)
        })?;
        Ok(Some(
            pairs
                .into_iter()
                .filter(|&(d, t)| sim[d * trks + t] >= thr)
                .collect(),
        ))
    }

    /// The tracker's parameters.
    pub fn config(&self) -> &OcSortConfig {
        &self.cfg
    }
}

/// Sorted `a` without the elements of `b` (numpy's `setdiff1d`).
fn setdiff(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut drop = b.to_vec();
    drop.sort_unstable();
    let mut v: Vec<usize> = a
        .iter()
        .copied()
        .filter(|x| drop.binary_search(x).is_err())
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

impl Tracker for OcSort {
    fn name(&self) -> &'static str {
        "ocsort"
    }

    fn stages(&self) -> Vec<StageSpec> {
        let thr = 1.0 - self.cfg.iou_threshold;
        let mut stages = vec![StageSpec {
            name: "IoU + OCM",
            tracks: "all (Kalman prediction)",
            detections: "score > det_thresh",
            cost: "1 - IoU - inertia * score * direction consistency (gated on IoU)",
            threshold: thr,
        }];
        if self.cfg.use_byte {
            stages.push(StageSpec {
                name: "BYTE",
                tracks: "unmatched (Kalman prediction)",
                detections: "low_thresh < score < det_thresh",
                cost: "1 - asso_func",
                threshold: thr,
            });
        }
        stages.push(StageSpec {
            name: "OCR",
            tracks: "unmatched (last observation)",
            detections: "unmatched, score > det_thresh",
            cost: "1 - asso_func",
            threshold: thr,
        });
        stages
    }

    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>> {
        let dets = &input.detections;
        dets.validate(input.frame)?;
        self.frame_count += 1;
        let obs = |i: usize| Observation {
            tlwh: dets.tlwh[i],
            score: dets.scores[i],
        };
        let (hi, lo) = (self.cfg.det_thresh, self.cfg.low_thresh);
        let high: Vec<usize> = (0..dets.len()).filter(|&i| dets.scores[i] > hi).collect();
        let low: Vec<usize> = (0..dets.len())
            .filter(|&i| dets.scores[i] > lo && dets.scores[i] < hi)
            .collect();

        timed(Phase::Predict, || self.backend.predict(&mut self.batch))?;
        if let (true, Some(warp)) = (self.cfg.cmc, input.warp) {
            apply_warp_all(&mut self.batch, &warp);
            self.tracks.iter_mut().for_each(|t| t.warp(&warp));
        }
        let mut keep = Vec::with_capacity(self.tracks.len());
        for (i, t) in self.tracks.iter_mut().enumerate() {
            t.predict();
            keep.push(state_is_valid(self.batch.mean(i)));
        }
        retain_slots(&mut self.batch, &mut self.tracks, &keep);
        let trk_xyxy = predicted_xyxy(&self.batch);
        // One pass over the tracks for what the rounds read of each.
        let n = self.tracks.len();
        let (mut last_xyxy, mut velocities, mut previous) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for t in &self.tracks {
            last_xyxy.push(t.last_xyxy());
            velocities.push(t.velocity());
            previous.push(t.previous_observation());
        }

        // First round: IoU + OCM against the Kalman predictions.
        let det_xyxy: Vec<[f32; 4]> = high.iter().map(|&i| tlwh_to_xyxy(dets.tlwh[i])).collect();
        let det_scores: Vec<f32> = high.iter().map(|&i| dets.scores[i]).collect();
        let inertia = self.cfg.inertia;
        let angle = |d: usize, t: usize| {
            let v = direction_term(
                det_xyxy[d],
                det_scores[d],
                velocities[t],
                previous[t],
                inertia,
            );
            f64::from(v)
        };
        let thr = self.cfg.iou_threshold;
        let first = if self.sparse(det_xyxy.len(), trk_xyxy.len(), true, false) {
            associate_sparse(
                &self.backend,
                &det_xyxy,
                &trk_xyxy,
                thr,
                angle,
                &mut self.solver,
            )?
        } else {
            let iou = timed(Phase::Costs, || {
                self.backend.iou_matrix(&det_xyxy, &trk_xyxy, false)
            })?;
            let n = trk_xyxy.len();
            let cost = || {
                let weight = |(k, &v): (usize, &f32)| -(f64::from(v) + angle(k / n, k % n));
                iou.iter().enumerate().map(weight).collect()
            };
            associate(&iou, det_xyxy.len(), n, thr, cost)?
        };
        // `(track, detection)` pairs whose Kalman update runs on the backend after the rounds.
        let mut updates: Vec<(usize, usize)> =
            first.matches.iter().map(|&(d, t)| (t, high[d])).collect();
        updates.sort_unstable();
        observe_all(&mut self.tracks, &mut self.batch, &updates, obs);
        let mut u_dets = first.unmatched_dets;
        let mut u_trks = first.unmatched_tracks;

        // BYTE round: low-score detections against the remaining predictions.
        if self.cfg.use_byte && !low.is_empty() && !u_trks.is_empty() {
            let low_xyxy: Vec<[f32; 4]> = low.iter().map(|&i| tlwh_to_xyxy(dets.tlwh[i])).collect();
            let boxes: Vec<[f32; 4]> = u_trks.iter().map(|&t| trk_xyxy[t]).collect();
            if let Some(pairs) = self.rematch(&low_xyxy, &boxes)? {
                let mut done = Vec::new();
                for (d, j) in pairs {
                    let t = u_trks[j];
                    self.tracks[t].observe(&mut self.batch, t, obs(low[d]));
                    updates.push((t, low[d]));
                    done.push(t);
                }
                u_trks = setdiff(&u_trks, &done);
            }
        }

        // OCR round: remaining high-score detections against the last observations.
        if !u_dets.is_empty() && !u_trks.is_empty() {
            let left: Vec<[f32; 4]> = u_dets.iter().map(|&d| det_xyxy[d]).collect();
            let boxes: Vec<[f32; 4]> = u_trks.iter().map(|&t| last_xyxy[t]).collect();
            if let Some(pairs) = self.rematch(&left, &boxes)? {
                let (mut done_d, mut done_t) = (Vec::new(), Vec::new());
                for (i, j) in pairs {
                    let (d, t) = (u_dets[i], u_trks[j]);
                    self.tracks[t].observe(&mut self.batch, t, obs(high[d]));
                    updates.push((t, high[d]));
                    done_d.push(d);
                    done_t.push(t);
                }
                u_dets = setdiff(&u_dets, &done_d);
                u_trks = setdiff(&u_trks, &done_t);
            }
        }

        timed(Phase::Update, || {
            self.backend
                .update(&mut self.batch, &updates, dets.tlwh, dets.scores)
        })?;
        let freezing: Vec<usize> = u_trks
            .iter()
            .copied()
            .filter(|&t| self.tracks[t].freezes_on_miss())
            .collect();
        self.backend.fetch(&mut self.batch, &freezing)?;
        for &t in &u_trks {
            self.tracks[t].miss(&self.batch, t);
        }
        for &d in &u_dets {
            self.batch.push(dets.tlwh[high[d]]);
            let track = OcTrack::new(self.next_id, obs(high[d]), self.cfg.delta_t);
            self.tracks.push(track);
            self.next_id += 1;
        }

        // Reported and deleted walking the tracks backwards, as the official loop does.
        let mut out = Vec::new();
        let mut keep = vec![true; self.tracks.len()];
        for i in (0..self.tracks.len()).rev() {
            let t = &self.tracks[i];
            if t.time_since_update < 1
                && (t.hit_streak >= self.cfg.min_hits || self.frame_count <= self.cfg.min_hits)
            {
                out.push(TrackOutput {
                    id: t.id,
                    tlwh: t.output_tlwh(&self.batch, i),
                    score: t.score,
                });
            }
            keep[i] = t.time_since_update <= self.cfg.max_age;
        }
        retain_slots(&mut self.batch, &mut self.tracks, &keep);
        Ok(out)
    }

    fn reset(&mut self) {
        self.batch = TrackBatch::new(MotionModel::Xysr);
        self.tracks.clear();
        self.frame_count = 0;
        self.next_id = 1;
    }

    fn state_size(&self) -> super::StateSize {
        super::StateSize {
            tracks: self.tracks.len(),
            lost: self
                .tracks
                .iter()
                .filter(|t| t.time_since_update > 0)
                .count(),
            samples: self.tracks.iter().map(OcTrack::observations).sum(),
        }
    }

    fn set_association(&mut self, mode: AssociationMode) {
        self.mode = mode;
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_oru;
#[cfg(test)]
mod tests_reference;
