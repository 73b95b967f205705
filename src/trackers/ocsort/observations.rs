//! Per-track observation state of OC-SORT (Cao et al. 2023, "Observation-Centric SORT"),
//! following `noahcao/OC_SORT` `trackers/ocsort_tracker/ocsort.py` (`KalmanBoxTracker`) and
//! `kalmanfilter.py` (`KalmanFilterNew.freeze` / `unfreeze`):
//!
//! * the last observation and the observations by track age, from which the
//!   observation-centric momentum (OCM) direction is measured `delta_t` frames back;
//! * observation-centric re-update (ORU): when a track is observed again after missing frames,
//!   its filter goes back to the state saved at the first missed frame and is re-updated along
//!   a linear virtual trajectory between the two real observations.

use glam::Mat3;

use super::recent::Recent;
use crate::geometry::{tlwh_to_xysr, tlwh_to_xyxy, xysr_to_tlwh};
use crate::motion::cmc::warp_tlwh;
use crate::motion::kalman::{CovUpdate, correct};
use crate::motion::{MotionModel, TrackBatch, XYSR_R_VAR};

/// A Kalman state: mean and row-major 8x8 covariance.
pub(crate) type State = ([f32; 8], [f32; 64]);

/// The official code's stand-in for "no observation": the box `[-1, -1, -1, -1]`, score -1.
pub(crate) const PLACEHOLDER_XYXY: [f32; 4] = [-1.0; 4];

/// One detection as a track saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Observation {
    /// Box `[x, y, w, h]`.
    pub tlwh: [f32; 4],
    /// Detection score.
    pub score: f32,
}

impl Observation {
    /// The box as `xyxy`.
    pub fn xyxy(&self) -> [f32; 4] {
        tlwh_to_xyxy(self.tlwh)
    }

    /// The official test for a real observation, `sum(x1, y1, x2, y2, score) >= 0`: a box whose
    /// coordinates and score add up to a negative number is treated like the placeholder.
    fn counts(&self) -> bool {
        let b = self.xyxy();
        b[0] + b[1] + b[2] + b[3] + self.score >= 0.0
    }
}

/// Unit direction `[dy, dx]` from the centre of `from` to the centre of `to` (`xyxy`), with the
/// official `1e-6` added to the norm.
pub(crate) fn speed_direction(from: [f32; 4], to: [f32; 4]) -> [f32; 2] {
    let dx = (to[0] + to[2]) / 2.0 - (from[0] + from[2]) / 2.0;
    let dy = (to[1] + to[3]) / 2.0 - (from[1] + from[3]) / 2.0;
    let norm = (dx * dx + dy * dy).sqrt() + 1e-6;
    [dy / norm, dx / norm]
}

/// Filter state saved at the first missed frame (`KalmanFilterNew.freeze`).
#[derive(Debug, Clone)]
struct Frozen {
    mean: [f32; 8],
    cov: [f32; 64],
    /// Length of the measurement history at the freeze (it ends with that frame's miss).
    history_len: usize,
}

/// The ORU bookkeeping of `KalmanFilterNew`: its measurement history is reduced to its length
/// and its last real (or virtual) measurement.
#[derive(Debug, Clone, Default)]
struct ReUpdate {
    observed: bool,
    history_len: usize,
    /// Last non-missing measurement (xysr) and its index in the history.
    last: Option<([f32; 4], usize)>,
    /// Boxed: only a lost track holds one, and inline it would be three quarters of every
    /// track's size (the per-frame passes over a crowd's tracks read them all).
    frozen: Option<Box<Frozen>>,
}

impl ReUpdate {
    /// `update(None)`: remember a missed frame, freezing the filter at the first one.
    fn miss(&mut self, batch: &TrackBatch, slot: usize) {
        self.history_len += 1;
        if self.observed {
            self.frozen = Some(Box::new(Frozen {
                mean: *batch.mean(slot),
                cov: *batch.cov(slot),
                history_len: self.history_len,
            }));
        }
        self.observed = false;
    }

    /// `update(z)`: after a gap, restore the frozen state and re-update it along the virtual
    /// trajectory (one update per frame, predicts in between, on the host: a single track's
    /// replay). The caller then applies the real update (batched on the compute backend).
    fn observe(&mut self, model: &MotionModel, tlwh: [f32; 4]) -> Option<State> {
        let z = tlwh_to_xysr(tlwh);
        let index2 = self.history_len;
        self.history_len += 1;
        let mut state = None;
        self.last = match (self.observed, self.frozen.take(), self.last) {
            (false, Some(f), Some((z1, index1))) => {
                self.history_len = f.history_len.saturating_sub(1);
                let mut s = (f.mean, f.cov);
                let last = self.virtual_updates(model, &mut s, (z1, index1), (z, index2));
                state = Some(s);
                last
            }
            _ => Some((z, index2)),
        };
        self.observed = true;
        state
    }

    /// Linear interpolation of centre, width and height between two measurements, each
    /// virtual measurement updating the state `(mean, cov)` (the frozen one) in place; returns
    /// the last virtual measurement, which ends the history.
    fn virtual_updates(
        &mut self,
        model: &MotionModel,
        (mean, cov): &mut State,
        (z1, index1): ([f32; 4], usize),
        (z2, index2): ([f32; 4], usize),
    ) -> Option<([f32; 4], usize)> {
        let (w1, h1) = ((z1[2] * z1[3]).sqrt(), (z1[2] / z1[3]).sqrt());
        let (w2, h2) = ((z2[2] * z2[3]).sqrt(), (z2[2] / z2[3]).sqrt());
        let gap = index2.saturating_sub(index1);
        let g = gap as f32;
        let step = [
            (z2[0] - z1[0]) / g,
            (z2[1] - z1[1]) / g,
            (w2 - w1) / g,
            (h2 - h1) / g,
        ];
        let mut last = None;
        for i in 0..gap {
            let k = (i + 1) as f32;
            let (w, h) = (w1 + k * step[2], h1 + k * step[3]);
            let vz = [z1[0] + k * step[0], z1[1] + k * step[1], w * h, w / h];
            let (mut m, mut c) = (*mean, *cov);
            // A non-finite virtual update is skipped; the real update that follows re-initiates
            // the track if its state stays broken (`SharedBackend::update`).
            if correct(&mut m, &mut c, vz, XYSR_R_VAR, CovUpdate::Joseph) {
                (*mean, *cov) = (m, c);
            }
            last = Some((vz, self.history_len));
            self.history_len += 1;
            if i + 1 != gap {
                model.predict(mean, cov);
            }
        }
        last
    }
}

/// One OC-SORT track (its Kalman state lives in the tracker's [`TrackBatch`]).
#[derive(Debug, Clone)]
pub(crate) struct OcTrack {
    /// Track id.
    pub id: u64,
    /// Frames since the last match (0 right after one).
    pub time_since_update: u32,
    /// Consecutive matched frames.
    pub hit_streak: u32,
    /// Score of the last matched detection.
    pub score: f32,
    /// Number of predicts so far; observations are keyed by it.
    age: u32,
    last: Option<Observation>,
    /// Recent observations by age, ascending; the most recent one is never dropped.
    recent: Recent,
    velocity: Option<[f32; 2]>,
    delta_t: u32,
    oru: ReUpdate,
}

impl OcTrack {
    /// The number of observations kept (the recent ones the velocity and OCR read).
    pub fn observations(&self) -> usize {
        self.recent.len()
    }

    /// A track started from `det` (its filter is initialised, but the detection is not yet an
    /// observation, as in the official code).
    pub fn new(id: u64, det: Observation, delta_t: u32) -> Self {
        Self {
            id,
            time_since_update: 0,
            hit_streak: 0,
            score: det.score,
            age: 0,
            last: None,
            recent: Recent::default(),
            velocity: None,
            delta_t,
            oru: ReUpdate::default(),
        }
    }

    /// The per-frame counters of a predict (the backend predicts every track's Kalman state).
    pub fn predict(&mut self) {
        self.age += 1;
        if self.time_since_update > 0 {
            self.hit_streak = 0;
        }
        self.time_since_update += 1;
    }

    /// Moves the boxes this track keeps beside its Kalman state (last and recent
    /// observations, ORU's last measurement and frozen state) by the camera `warp`, as Deep
    /// OC-SORT's camera-motion correction does; the velocity direction is left as it is.
    pub fn warp(&mut self, warp: &Mat3) {
        let xysr = |z: [f32; 4]| {
            let w = tlwh_to_xysr(warp_tlwh(warp, xysr_to_tlwh(z))?);
            w.iter().all(|v| v.is_finite()).then_some(w)
        };
        for o in self.last.iter_mut().chain(self.recent.observations_mut()) {
            if let Some(b) = warp_tlwh(warp, o.tlwh) {
                o.tlwh = b;
            }
        }
        if let Some((z, _)) = &mut self.oru.last
            && let Some(w) = xysr(*z)
        {
            *z = w;
        }
        if let Some(f) = &mut self.oru.frozen
            && let Some(w) = xysr([f.mean[0], f.mean[1], f.mean[2], f.mean[3]])
        {
            f.mean[..4].copy_from_slice(&w);
        }
    }

    /// The OCM direction `[dy, dx]`, zero before two observations.
    pub fn velocity(&self) -> [f32; 2] {
        self.velocity.unwrap_or([0.0, 0.0])
    }

    /// The last observation's box (`xyxy`), or the placeholder.
    pub fn last_xyxy(&self) -> [f32; 4] {
        self.last.map_or(PLACEHOLDER_XYXY, |o| o.xyxy())
    }

    /// `k_previous_obs`: the oldest observation among the last `delta_t` ages (`age - delta_t`
    /// to `age - 1`), else the most recent one; `None` without observations. The official code
    /// looks the ages up one by one from the oldest; the keys ascend, so the first key in that
    /// range, in one pass, is the same observation.
    pub fn previous_observation(&self) -> Option<Observation> {
        let age = u64::from(self.age);
        self.recent
            .iter()
            .find(|(k, _)| u64::from(*k) < age && u64::from(*k) + u64::from(self.delta_t) >= age)
            .or_else(|| self.recent.back())
            .map(|(_, o)| *o)
    }

    /// Associates `det` with the track this frame; the caller runs the Kalman update with it
    /// (batched on the compute backend).
    pub fn observe(&mut self, batch: &mut TrackBatch, slot: usize, det: Observation) {
        let model = *batch.model();
        if let Some((mean, cov)) = self.observe_state(&model, det) {
            batch.set_state(slot, mean, cov);
        }
    }

    /// As [`OcTrack::observe`] without the batch: returns the state the track's slot takes
    /// when ORU re-updated it (observed again after missing frames; its frozen state re-updated
    /// along the virtual trajectory), for the caller to write.
    pub fn observe_state(&mut self, model: &MotionModel, det: Observation) -> Option<State> {
        if let Some(last) = self.last.filter(Observation::counts) {
            let from = self.previous_observation().unwrap_or(last);
            self.velocity = Some(speed_direction(from.xyxy(), det.xyxy()));
        }
        self.last = Some(det);
        // Only the ages `k_previous_obs` can still read are kept (`k + delta_t >= age`); the
        // newest observation always is.
        let oldest = self.age.saturating_sub(self.delta_t);
        self.recent.push((self.age, det), oldest);
        self.time_since_update = 0;
        self.hit_streak += 1;
        self.score = det.score;
        self.oru.observe(model, det.tlwh)
    }

    /// Whether [`OcTrack::miss`] reads the filter's state (the first miss after an
    /// observation freezes it): the caller fetches those tracks from a device first.
    pub fn freezes_on_miss(&self) -> bool {
        self.oru.observed
    }

    /// Records that the track went unmatched this frame.
    pub fn miss(&mut self, batch: &TrackBatch, slot: usize) {
        self.oru.miss(batch, slot);
    }

    /// The reported box: the last observation, or the Kalman box before there is one.
    pub fn output_tlwh(&self, batch: &TrackBatch, slot: usize) -> [f32; 4] {
        match self.last.filter(Observation::counts) {
            Some(o) => o.tlwh,
            None => batch.tlwh(slot),
        }
    }
}

/// Tracks below which [`observe_all`] stays on the calling thread.
const PARALLEL_MIN_OBSERVED: usize = 1024;

/// Observes the `(track, detection)` pairs `updates` (sorted, one per track) with the
/// observations `obs(detection)`: over the cores in contiguous chunks of tracks (each
/// observation touches its own track alone), then the states that ORU re-updated are written
/// into their slots in track order, so the result is the same whatever the thread count.
pub(crate) fn observe_all(
    tracks: &mut [OcTrack],
    batch: &mut TrackBatch,
    updates: &[(usize, usize)],
    obs: impl Fn(usize) -> Observation + Sync,
) {
    let model = *batch.model();
    let states = crate::parallel::map_chunks_mut(tracks, PARALLEL_MIN_OBSERVED, |start, chunk| {
        let end = start + chunk.len();
        let (lo, hi) = (
            updates.partition_point(|u| u.0 < start),
            updates.partition_point(|u| u.0 < end),
        );
        let mut states = Vec::new();
        for &(t, d) in &updates[lo..hi] {
            if let Some(s) = chunk[t - start].observe_state(&model, obs(d)) {
                states.push((t, s));
            }
        }
        states
    });
    for (t, (mean, cov)) in states.into_iter().flatten() {
        batch.set_state(t, mean, cov);
    }
}

#[cfg(test)]
mod tests;
