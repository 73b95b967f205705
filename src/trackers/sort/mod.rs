//! SORT (Bewley et al. 2016, "Simple Online and Realtime Tracking"), following the official
//! `abewley/sort` `sort.py`: an xysr constant-velocity Kalman filter per track, one IoU
//! association per frame (taken directly when it is already one-to-one, otherwise solved as a
//! min-cost assignment on `-IoU`), new tracks from unmatched detections, and output of the
//! updated Kalman boxes of tracks that were matched this frame and have a long enough hit streak.
//!
//! The association helper and the order-preserving slot removal are shared with OC-SORT.
//! Kalman predict, the IoU matrix and the Kalman update of the matches run on the shared
//! compute backend.

use serde::{Deserialize, Serialize};

use super::phases::{Phase, timed};
use super::{AssociationMode, FrameInput, StageSpec, TrackOutput, Tracker};
use crate::association::assignment::Solver;
use crate::association::sparse::StageCost;
use crate::compute::SharedBackend;
use crate::geometry::{tlwh_to_xyxy, xysr_to_xyxy};
use crate::motion::cmc::apply_warp_all;
use crate::motion::{MotionModel, TrackBatch};
use crate::{Error, Result};

/// SORT parameters; `Default` gives the official defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SortConfig {
    /// Frames a track may go unmatched before it is deleted (it is deleted once its frames
    /// since the last match exceed this). Default 1.
    pub max_age: u32,
    /// Consecutive matches a track needs before it is reported (every track is reported during
    /// the first `min_hits` frames of a sequence). Default 3.
    pub min_hits: u32,
    /// Smallest IoU between a detection and a predicted track box for them to be matched.
    /// Default 0.3.
    pub iou_threshold: f32,
    /// Camera-motion compensation, BoT-SORT style: after the predict, every track's box is
    /// moved by the frame's camera warp (`--cmc`, `--warps-file`; StrongSORT's
    /// `camera_update` on the box). Default false: the official SORT has none.
    pub cmc: bool,
}

impl Default for SortConfig {
    fn default() -> Self {
        Self {
            max_age: 1,
            min_hits: 3,
            iou_threshold: 0.3,
            cmc: false,
        }
    }
}

/// Bookkeeping of one SORT track (its Kalman state lives in the tracker's [`TrackBatch`]).
#[derive(Debug, Clone)]
struct SortTrack {
    id: u64,
    time_since_update: u32,
    hit_streak: u32,
    score: f32,
}

/// The SORT tracker.
#[derive(Debug, Clone)]
pub struct Sort {
    cfg: SortConfig,
    batch: TrackBatch,
    tracks: Vec<SortTrack>,
    frame_count: u32,
    next_id: u64,
    backend: SharedBackend,
    mode: AssociationMode,
    solver: Solver,
}

impl Sort {
    /// A tracker with the given parameters; errors when a parameter is out of range.
    pub fn new(cfg: SortConfig) -> Result<Self> {
        Self::with_backend(cfg, SharedBackend::cpu())
    }

    /// As [`Self::new`], running the numeric kernels on `backend`.
    pub fn with_backend(cfg: SortConfig, backend: SharedBackend) -> Result<Self> {
        if !(0.0..=1.0).contains(&cfg.iou_threshold) {
            return Err(Error::Invalid(format!(
                "sort: iou_threshold {} is not in [0, 1]",
                cfg.iou_threshold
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

    /// The tracker's parameters.
    pub fn config(&self) -> &SortConfig {
        &self.cfg
    }

    /// Whether a `dets x tracks` association takes the sparse path: as the association mode
    /// chooses, for a positive IoU threshold (with a threshold of 0 a pair without overlap
    /// may be kept, so every pair is a candidate).
    fn sparse_path(&self, dets: usize, tracks: usize) -> bool {
        self.cfg.iou_threshold > 0.0 && self.mode.sparse(dets, tracks, StageCost::Iou)
    }
}

impl Tracker for Sort {
    fn name(&self) -> &'static str {
        "sort"
    }

    fn stages(&self) -> Vec<StageSpec> {
        vec![StageSpec {
            name: "IoU",
            tracks: "all (Kalman prediction)",
            detections: "all",
            cost: "1 - IoU",
            threshold: 1.0 - self.cfg.iou_threshold,
        }]
    }

    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>> {
        let dets = &input.detections;
        dets.validate(input.frame)?;
        self.frame_count += 1;

        timed(Phase::Predict, || self.backend.predict(&mut self.batch))?;
        if let (true, Some(warp)) = (self.cfg.cmc, input.warp) {
            apply_warp_all(&mut self.batch, &warp);
        }
        let mut keep = Vec::with_capacity(self.tracks.len());
        for (i, t) in self.tracks.iter_mut().enumerate() {
            if t.time_since_update > 0 {
                t.hit_streak = 0;
            }
            t.time_since_update += 1;
            keep.push(state_is_valid(self.batch.mean(i)));
        }
        retain_slots(&mut self.batch, &mut self.tracks, &keep);

        let det_xyxy: Vec<[f32; 4]> = dets.tlwh.iter().map(|&b| tlwh_to_xyxy(b)).collect();
        let trk_xyxy = predicted_xyxy(&self.batch);
        let thr = self.cfg.iou_threshold;
        let a = if self.sparse_path(det_xyxy.len(), trk_xyxy.len()) {
            associate_sparse(
                &self.backend,
                &det_xyxy,
                &trk_xyxy,
                thr,
                |_, _| 0.0,
                &mut self.solver,
            )?
        } else {
            let iou = timed(Phase::Costs, || {
                self.backend.iou_matrix(&det_xyxy, &trk_xyxy, false)
            })?;
            let cost = || iou.iter().map(|&v| -f64::from(v)).collect();
            associate(&iou, det_xyxy.len(), trk_xyxy.len(), thr, cost)?
        };

        let pairs: Vec<(usize, usize)> = a.matches.iter().map(|&(d, t)| (t, d)).collect();
        timed(Phase::Update, || {
            self.backend
                .update(&mut self.batch, &pairs, dets.tlwh, dets.scores)
        })?;
        for &(d, t) in &a.matches {
            let trk = &mut self.tracks[t];
            trk.time_since_update = 0;
            trk.hit_streak += 1;
            trk.score = dets.scores[d];
        }
        for &d in &a.unmatched_dets {
            self.batch.push(dets.tlwh[d]);
            self.tracks.push(SortTrack {
                id: self.next_id,
                time_since_update: 0,
                hit_streak: 0,
                score: dets.scores[d],
            });
            self.next_id += 1;
        }

        // The official loop walks the tracks backwards, reporting and deleting as it goes.
        let mut out = Vec::new();
        let mut keep = vec![true; self.tracks.len()];
        for i in (0..self.tracks.len()).rev() {
            let t = &self.tracks[i];
            if t.time_since_update < 1
                && (t.hit_streak >= self.cfg.min_hits || self.frame_count <= self.cfg.min_hits)
            {
                out.push(TrackOutput {
                    id: t.id,
                    tlwh: self.batch.tlwh(i),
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
            samples: 0,
        }
    }

    fn set_association(&mut self, mode: AssociationMode) {
        self.mode = mode;
    }
}

/// False when the official code would find NaN in the predicted box: `sqrt(s * r)` of a
/// non-positive product, or a non-finite state.
pub(crate) fn state_is_valid(mean: &[f32; 8]) -> bool {
    mean[..4].iter().all(|v| v.is_finite()) && mean[2] * mean[3] > 0.0
}

/// The current Kalman box of every slot, `xyxy`.
pub(crate) fn predicted_xyxy(batch: &TrackBatch) -> Vec<[f32; 4]> {
    batch
        .means()
        .iter()
        .map(|m| xysr_to_xyxy([m[0], m[1], m[2], m[3]]))
        .collect()
}

/// Keeps the slots whose `keep` flag is true (missing flags keep), in their original order,
/// in both the Kalman batch and the parallel track list.
pub(crate) fn retain_slots<T>(batch: &mut TrackBatch, tracks: &mut Vec<T>, keep: &[bool]) {
    batch.retain(keep);
    let mut r = 0;
    tracks.retain(|_| {
        r += 1;
        keep.get(r - 1).copied().unwrap_or(true)
    });
}

mod association;

pub(crate) use association::{associate, associate_sparse, rematch_sparse};

#[cfg(test)]
mod tests;
#[cfg(test)]
pub(crate) mod tests_reference;
