//! ByteTrack (Zhang et al., "ByteTrack: Multi-Object Tracking by Associating Every Detection
//! Box", ECCV 2022), following the official `BYTETracker.update` of ifzhang/ByteTrack
//! (`yolox/tracker/byte_tracker.py`, `matching.py`) step by step:
//!
//! 1. split detections into high (`score > track_thresh`) and low
//!    (`low_thresh < score < track_thresh`);
//! 2. predict the confirmed and lost tracks (a lost track's height velocity is zeroed first;
//!    tentative tracks are not predicted), match them to the high detections on
//!    `1 - IoU * score` (`fuse_score`; plain `1 - IoU` in MOT20 mode); matched lost tracks are
//!    re-found;
//! 3. match the still unmatched confirmed tracks to the low detections on `1 - IoU`; those left
//!    become lost;
//! 4. match the tentative tracks to the high detections left over; unmatched tentative tracks
//!    are removed;
//! 5. start a track from every remaining high detection scoring at least
//!    `track_thresh + new_track_margin` (confirmed at once only in the first frame);
//! 6. remove lost tracks older than the buffer, rebuild the lists in the official order and
//!    drop duplicate tracked/lost pairs.
//!
//! Every assignment is `lap.lapjv(extend_cost=True, cost_limit)`
//! ([`assign_with_limit`]); reported are the confirmed tracked tracks with their Kalman box.
//! Kalman predict (of the confirmed and lost tracks only), the IoU matrices and the Kalman
//! updates of each stage's matches run on the shared compute backend.

mod config;
mod track;

pub use config::ByteTrackConfig;

use config::ScoreThresholds;
use track::{Store, Track};

use crate::association::assignment::Solver;
use crate::association::cost::{fuse_score, fused};
use crate::association::limited::{LimitedAssignment, assign_with_limit, assign_with_limit_sparse};
use crate::association::sparse::StageCost;
use crate::association::sparse::{Entry, SparseCosts};
use crate::compute::SharedBackend;
use crate::geometry::tlwh_to_xyxy;
use crate::motion::cmc::apply_warp;
use crate::motion::{MotionModel, XyahParams};
use crate::trackers::lifecycle::{Lifecycle, TrackState, max_frames_lost};
use crate::trackers::phases::{Phase, timed};
use crate::trackers::{
    AssociationMode, Detections, FrameInput, StageSpec, TrackOutput, Tracker, kernels,
};
use crate::{Error, Result};

/// The ByteTrack tracker. Frame arithmetic (first-frame activation, the lost-track buffer) runs
/// on its own count of `update` calls since the last reset, like the official `frame_id`.
#[derive(Debug, Clone)]
pub struct ByteTrack {
    config: ByteTrackConfig,
    thresholds: ScoreThresholds,
    max_lost: u32,
    frame: u32,
    next_id: u64,
    store: Store,
    backend: SharedBackend,
    mode: AssociationMode,
    solver: Solver,
}

impl ByteTrack {
    /// A tracker for a video at `frame_rate` frames per second (which scales the lost-track
    /// buffer) unless the configuration fixes one. Errors on an invalid configuration or a
    /// non-positive frame rate.
    pub fn new(config: ByteTrackConfig, frame_rate: f64) -> Result<Self> {
        Self::with_backend(config, frame_rate, SharedBackend::cpu())
    }

    /// As [`Self::new`], running the numeric kernels on `backend`.
    pub fn with_backend(
        config: ByteTrackConfig,
        frame_rate: f64,
        backend: SharedBackend,
    ) -> Result<Self> {
        config.validate()?;
        let frame_rate = config.frame_rate.unwrap_or(frame_rate);
        if !(frame_rate.is_finite() && frame_rate > 0.0) {
            return Err(Error::Invalid(format!(
                "bytetrack: frame rate must be positive, got {frame_rate}"
            )));
        }
        let model = MotionModel::Xyah(XyahParams {
            std_weight_position: config.std_weight_position,
            std_weight_velocity: config.std_weight_velocity,
            nsa: false,
        });
        Ok(Self {
            thresholds: config.score_thresholds(),
            max_lost: max_frames_lost(config.track_buffer, frame_rate),
            frame: 0,
            next_id: 1,
            store: Store::new(model),
            config,
            backend,
            mode: AssociationMode::Auto,
            solver: Solver::new(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &ByteTrackConfig {
        &self.config
    }

    /// How many frames a lost track is kept (`int(frame_rate / 30 * track_buffer)`).
    pub fn max_frames_lost(&self) -> u32 {
        self.max_lost
    }

    /// Whether a `rows x cols` stage with cost limit `limit` takes the sparse path: as the
    /// association mode chooses, when the limit is at most 1 (a pair without overlap costs 1,
    /// fused or not, so it can never be below such a limit and needs no candidate).
    fn sparse_path(&self, rows: usize, cols: usize, limit: f64) -> bool {
        self.mode.sparse(rows, cols, StageCost::Iou) && limit <= 1.0
    }

    /// Assignment of the tracks in `slots` to the detections `dets` (indices into the frame).
    fn associate(
        &mut self,
        slots: &[usize],
        dets: &[usize],
        frame: &FrameDets,
        fuse: bool,
        limit: f64,
    ) -> Result<LimitedAssignment> {
        let det_xyxy: Vec<[f32; 4]> = dets.iter().map(|&i| frame.xyxy[i]).collect();
        let trk_xyxy = self.store.xyxy(slots);
        let fuse = fuse && !self.config.mot20;
        let plus_one = self.config.iou_plus_one;
        if self.sparse_path(slots.len(), dets.len(), limit) {
            let costs = timed(Phase::Costs, || -> Result<SparseCosts> {
                let mut costs = SparseCosts::new(slots.len(), dets.len());
                let pairs = kernels::iou_cost_pairs(&self.backend, &trk_xyxy, &det_xyxy, plus_one)?;
                for (row, col, mut c) in pairs {
                    if fuse {
                        c = fused(c, frame.scores[dets[col as usize]]);
                    }
                    let cost = f64::from(c);
                    if cost < limit {
                        costs.entries.push(Entry { row, col, cost });
                    }
                }
                Ok(costs)
            })?;
            let solver = &mut self.solver;
            return timed(Phase::Assign, || {
                assign_with_limit_sparse(&costs, limit, solver)
            });
        }
        let cost = timed(Phase::Costs, || -> Result<Vec<f64>> {
            let mut cost = kernels::iou_cost(&self.backend, &trk_xyxy, &det_xyxy, plus_one)?;
            if fuse {
                let scores: Vec<f32> = dets.iter().map(|&i| frame.scores[i]).collect();
                fuse_score(&mut cost, dets.len(), &scores);
            }
            Ok(cost.into_iter().map(f64::from).collect())
        })?;
        timed(Phase::Assign, || {
            assign_with_limit(&cost, slots.len(), dets.len(), limit)
        })
    }

    fn state(&self, slot: usize) -> TrackState {
        self.store.tracks[slot].life.state()
    }

    /// Kalman update (on the backend) and bookkeeping of the matched `(slot, detection)` pairs.
    fn hit(&mut self, pairs: &[(usize, usize)], frame: &FrameDets) -> Result<()> {
        let batch = &mut self.store.batch;
        let backend = &self.backend;
        timed(Phase::Update, || {
            backend.update(batch, pairs, frame.tlwh, frame.scores)
        })?;
        for &(slot, det) in pairs {
            self.store.hit(slot, self.frame, frame.scores[det]);
        }
        Ok(())
    }
}

/// One frame's detections, with their `xyxy` boxes.
struct FrameDets<'a> {
    tlwh: &'a [[f32; 4]],
    scores: &'a [f32],
    xyxy: Vec<[f32; 4]>,
}

impl<'a> FrameDets<'a> {
    /// Checks and converts the detections of frame `frame`.
    fn new(d: &Detections<'a>, frame: u32) -> Result<Self> {
        d.validate(frame)?;
        Ok(Self {
            tlwh: d.tlwh,
            scores: d.scores,
            xyxy: d.tlwh.iter().map(|&b| tlwh_to_xyxy(b)).collect(),
        })
    }
}

impl Tracker for ByteTrack {
    fn name(&self) -> &'static str {
        "bytetrack"
    }

    fn stages(&self) -> Vec<StageSpec> {
        let fused = if self.config.mot20 {
            "1 - IoU"
        } else {
            "1 - IoU * score"
        };
        vec![
            StageSpec {
                name: "high-score IoU",
                tracks: "confirmed + lost (predicted)",
                detections: "score > track_thresh",
                cost: fused,
                threshold: self.config.match_thresh as f32,
            },
            StageSpec {
                name: "low-score IoU",
                tracks: "confirmed left by stage 1",
                detections: "low_thresh < score < track_thresh",
                cost: "1 - IoU",
                threshold: self.config.second_match_thresh as f32,
            },
            StageSpec {
                name: "unconfirmed IoU",
                tracks: "tentative (started last frame)",
                detections: "score > track_thresh, left by stage 1",
                cost: fused,
                threshold: self.config.unconfirmed_match_thresh as f32,
            },
        ]
    }

    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>> {
        let dets = FrameDets::new(&input.detections, input.frame)?;
        self.frame += 1;
        let f = self.frame;
        let th = self.thresholds;
        let high: Vec<usize> = (0..dets.scores.len())
            .filter(|&i| dets.scores[i] > th.high)
            .collect();
        let low: Vec<usize> = (0..dets.scores.len())
            .filter(|&i| dets.scores[i] > th.low && dets.scores[i] < th.high)
            .collect();

        // Stage 1: confirmed + lost tracks vs high detections.
        let (unconfirmed, mut pool): (Vec<usize>, Vec<usize>) = self
            .store
            .tracked
            .iter()
            .partition(|&&s| self.state(s) == TrackState::Tentative);
        pool.extend_from_slice(&self.store.lost);
        for &s in &pool {
            if self.state(s) != TrackState::Confirmed {
                self.store.batch.mean_mut(s)[7] = 0.0;
            }
        }
        let batch = &mut self.store.batch;
        timed(Phase::Predict, || self.backend.predict_slots(batch, &pool))?;
        if let (true, Some(warp)) = (self.config.cmc, input.warp) {
            for &s in pool.iter().chain(&unconfirmed) {
                apply_warp(batch, s, &warp);
            }
        }
        let (matches, pool_left, high_left) =
            self.associate(&pool, &high, &dets, true, self.config.match_thresh)?;
        let mut refound = Vec::new();
        for &(r, _) in &matches {
            if self.state(pool[r]) != TrackState::Confirmed {
                refound.push(pool[r]);
            }
        }
        let pairs: Vec<(usize, usize)> = matches.iter().map(|&(r, c)| (pool[r], high[c])).collect();
        self.hit(&pairs, &dets)?;

        // Stage 2: confirmed tracks left vs low detections.
        let rest: Vec<usize> = pool_left
            .into_iter()
            .map(|r| pool[r])
            .filter(|&s| self.state(s) == TrackState::Confirmed)
            .collect();
        let (matches, rest_left, _) =
            self.associate(&rest, &low, &dets, false, self.config.second_match_thresh)?;
        let pairs: Vec<(usize, usize)> = matches.iter().map(|&(r, c)| (rest[r], low[c])).collect();
        self.hit(&pairs, &dets)?;
        let newly_lost: Vec<usize> = rest_left.into_iter().map(|r| rest[r]).collect();
        for &s in &newly_lost {
            self.store.tracks[s].life.miss(f);
        }

        // Stage 3: tentative tracks vs the high detections left.
        let left: Vec<usize> = high_left.into_iter().map(|c| high[c]).collect();
        let (matches, unconfirmed_left, left_left) = self.associate(
            &unconfirmed,
            &left,
            &dets,
            true,
            self.config.unconfirmed_match_thresh,
        )?;
        let pairs: Vec<(usize, usize)> = matches
            .iter()
            .map(|&(r, c)| (unconfirmed[r], left[c]))
            .collect();
        self.hit(&pairs, &dets)?;
        for r in unconfirmed_left {
            self.store.tracks[unconfirmed[r]].life.miss(f);
        }

        // New tracks.
        let mut born = Vec::new();
        for c in left_left {
            let i = left[c];
            if dets.scores[i] < th.new_track {
                continue;
            }
            let track = Track {
                id: self.next_id,
                life: Lifecycle::new(f, f == 1),
                score: dets.scores[i],
            };
            self.next_id += 1;
            born.push(self.store.push(dets.tlwh[i], track));
        }

        // Expiry and the official list bookkeeping.
        let st = &mut self.store;
        for &s in &st.lost {
            st.tracks[s].life.expire(f, self.max_lost);
        }
        let tracks = &st.tracks;
        st.tracked.retain(|&s| {
            matches!(
                tracks[s].life.state(),
                TrackState::Tentative | TrackState::Confirmed
            )
        });
        st.tracked.extend(born);
        st.tracked.extend(refound);
        st.lost
            .retain(|&s| tracks[s].life.state() != TrackState::Confirmed);
        st.lost.extend(newly_lost);
        // Tracks marked removed in an earlier frame leave the lost list now (the official
        // `sub_stracks(lost, removed)` runs before this frame's removals are added).
        st.lost
            .retain(|&s| tracks[s].life.first_removed().is_none_or(|r| r >= f));
        let sparse = self
            .mode
            .sparse(st.tracked.len(), st.lost.len(), StageCost::Iou);
        let (thresh, plus_one) = (self.config.duplicate_thresh, self.config.iou_plus_one);
        timed(Phase::Costs, || {
            st.remove_duplicates((&self.backend, sparse), thresh, plus_one)
        })?;
        st.compact();

        let mut out: Vec<TrackOutput> = st
            .tracked
            .iter()
            .filter(|&&s| st.tracks[s].life.state() == TrackState::Confirmed)
            .map(|&s| TrackOutput {
                id: st.tracks[s].id,
                tlwh: st.batch.tlwh(s),
                score: st.tracks[s].score,
            })
            .collect();
        self.config.filter.apply(&mut out);
        Ok(out)
    }

    fn reset(&mut self) {
        self.frame = 0;
        self.next_id = 1;
        self.store.clear();
    }

    fn state_size(&self) -> crate::trackers::StateSize {
        crate::trackers::StateSize {
            tracks: self.store.tracks.len(),
            lost: self.store.lost.len(),
            samples: 0,
        }
    }

    fn set_association(&mut self, mode: AssociationMode) {
        self.mode = mode;
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_reference;
