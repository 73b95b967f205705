//! Motion models: batched constant-velocity Kalman filters over all tracks.
//!
//! * [`MotionModel::Xyah`]: state `[cx, cy, a, h, vcx, vcy, va, vh]` with noise relative
//!   to the box height, as in Wojke 2017 (DeepSORT) and Zhang 2022 (ByteTrack); with
//!   [`XyahParams::nsa`] the measurement noise follows the NSA Kalman filter of Du 2023
//!   (StrongSORT).
//! * [`MotionModel::Xysr`]: state `[cx, cy, s, r, vcx, vcy, vs]` (padded to 8 with a zero)
//!   with the fixed noise of Bewley 2016 (SORT), reused by Cao 2023 (OC-SORT).
//!
//! [`TrackBatch`] stores the filters struct-of-arrays (`mean[i]: [f32; 8]`,
//! `cov[i]: [f32; 64]` row-major 8x8) so that the same buffers can be uploaded to a WGSL
//! kernel; the per-track operations live in [`kalman`].

pub mod cmc;
pub mod gating;
pub mod kalman;

pub use cmc::apply_warp;
pub use gating::{CHI2INV95, Gate, chi2inv95};

use crate::geometry::{tlwh_to_xyah, tlwh_to_xysr, xyah_to_tlwh, xysr_to_tlwh};
use kalman::{CovUpdate, correct, diag_from_std, diag_from_var, propagate};

/// Noise weights of the xyah filter (DeepSORT / ByteTrack / StrongSORT).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XyahParams {
    /// Position noise relative to box height (paper: `1/20`).
    pub std_weight_position: f32,
    /// Velocity noise relative to box height (paper: `1/160`).
    pub std_weight_velocity: f32,
    /// StrongSORT NSA: scale the measurement noise standard deviation by `1 - confidence`.
    pub nsa: bool,
}

impl Default for XyahParams {
    /// Paper values: `1/20`, `1/160`, NSA off.
    fn default() -> Self {
        Self {
            std_weight_position: 1.0 / 20.0,
            std_weight_velocity: 1.0 / 160.0,
            nsa: false,
        }
    }
}

/// Which Kalman filter a [`TrackBatch`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionModel {
    /// DeepSORT-style xyah filter with height-relative noise.
    Xyah(XyahParams),
    /// SORT / OC-SORT xysr filter (abewley/sort `KalmanBoxTracker` parameters).
    Xysr,
}

/// SORT initial state variances: `P = 10 * diag(1, 1, 1, 1, 1000, 1000, 1000)` (pad `0`).
const XYSR_P0_VAR: [f32; 8] = [10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4, 0.0];
/// SORT process noise variances `Q = diag(1, 1, 1, 1, 1e-2, 1e-2, 1e-4)` (pad `0`).
const XYSR_Q_VAR: [f32; 8] = [1.0, 1.0, 1.0, 1.0, 1e-2, 1e-2, 1e-4, 0.0];
/// SORT measurement noise variances `R = diag(1, 1, 10, 10)`.
pub const XYSR_R_VAR: [f32; 4] = [1.0, 1.0, 10.0, 10.0];

impl MotionModel {
    /// Convert a `tlwh` box to this model's measurement vector (xyah or xysr).
    pub fn measurement(&self, tlwh: [f32; 4]) -> [f32; 4] {
        match self {
            MotionModel::Xyah(_) => tlwh_to_xyah(tlwh),
            MotionModel::Xysr => tlwh_to_xysr(tlwh),
        }
    }

    /// Measurement noise variances `diag(R)` for a state with the given mean.
    /// `confidence` is used only by xyah with NSA (std scaled by `1 - confidence`,
    /// confidence clamped to `[0, 1]`, NaN treated as `0`).
    pub fn measurement_noise(&self, mean: &[f32; 8], confidence: f32) -> [f32; 4] {
        match self {
            MotionModel::Xyah(p) => {
                let h = mean[3];
                let mut std = [
                    p.std_weight_position * h,
                    p.std_weight_position * h,
                    1e-1,
                    p.std_weight_position * h,
                ];
                if p.nsa {
                    let c = if confidence > 0.0 {
                        confidence.min(1.0)
                    } else {
                        0.0
                    };
                    for v in &mut std {
                        *v *= 1.0 - c;
                    }
                }
                std.map(|v| v * v)
            }
            MotionModel::Xysr => XYSR_R_VAR,
        }
    }

    /// Initial mean and covariance for a track started from a `tlwh` measurement.
    fn initiate(&self, tlwh: [f32; 4]) -> ([f32; 8], [f32; 64]) {
        let z = self.measurement(tlwh);
        let mean = [z[0], z[1], z[2], z[3], 0.0, 0.0, 0.0, 0.0];
        let cov = match self {
            MotionModel::Xyah(p) => {
                let (wp, wv, h) = (p.std_weight_position, p.std_weight_velocity, z[3]);
                diag_from_std([
                    2.0 * wp * h,
                    2.0 * wp * h,
                    1e-2,
                    2.0 * wp * h,
                    10.0 * wv * h,
                    10.0 * wv * h,
                    1e-5,
                    10.0 * wv * h,
                ])
            }
            MotionModel::Xysr => diag_from_var(XYSR_P0_VAR),
        };
        (mean, cov)
    }

    /// Predict one track in place.
    fn predict(&self, mean: &mut [f32; 8], cov: &mut [f32; 64]) {
        match self {
            MotionModel::Xyah(p) => {
                let (wp, wv, h) = (p.std_weight_position, p.std_weight_velocity, mean[3]);
                let std = [wp * h, wp * h, 1e-2, wp * h, wv * h, wv * h, 1e-5, wv * h];
                propagate(mean, cov, std.map(|v| v * v));
            }
            MotionModel::Xysr => {
                // SORT: an area velocity that would make the area non-positive is zeroed.
                if mean[6] + mean[2] <= 0.0 {
                    mean[6] = 0.0;
                }
                clear_pad(mean, cov);
                propagate(mean, cov, XYSR_Q_VAR);
            }
        }
    }

    /// Update one track in place with a `tlwh` measurement.
    fn update(&self, mean: &mut [f32; 8], cov: &mut [f32; 64], tlwh: [f32; 4], confidence: f32) {
        let z = self.measurement(tlwh);
        let r = self.measurement_noise(mean, confidence);
        match self {
            MotionModel::Xyah(_) => correct(mean, cov, z, r, CovUpdate::Simple),
            MotionModel::Xysr => {
                clear_pad(mean, cov);
                correct(mean, cov, z, r, CovUpdate::Joseph);
            }
        }
    }

    /// Current state as a `tlwh` box.
    fn tlwh(&self, mean: &[f32; 8]) -> [f32; 4] {
        let m = [mean[0], mean[1], mean[2], mean[3]];
        match self {
            MotionModel::Xyah(_) => xyah_to_tlwh(m),
            MotionModel::Xysr => xysr_to_tlwh(m),
        }
    }
}

/// Force the xysr padding dimension (index 7) to zero in mean and covariance.
fn clear_pad(mean: &mut [f32; 8], cov: &mut [f32; 64]) {
    mean[7] = 0.0;
    for k in 0..8 {
        cov[7 * 8 + k] = 0.0;
        cov[k * 8 + 7] = 0.0;
    }
}

/// All tracks' Kalman states, struct-of-arrays, one [`MotionModel`] for the batch.
///
/// Slots are dense `0..len()`; [`TrackBatch::swap_remove`] moves the last slot into the
/// removed one, so callers keep their own index bookkeeping. Methods that take a slot
/// index do nothing (or return an empty/zero value) when it is out of range, except the
/// reference accessors, which panic like slice indexing.
#[derive(Clone, Debug)]
pub struct TrackBatch {
    model: MotionModel,
    means: Vec<[f32; 8]>,
    covs: Vec<[f32; 64]>,
}

impl TrackBatch {
    /// Empty batch running `model`.
    pub fn new(model: MotionModel) -> Self {
        Self {
            model,
            means: Vec::new(),
            covs: Vec::new(),
        }
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.means.len()
    }

    /// `true` when the batch holds no tracks.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// The motion model of this batch.
    pub fn model(&self) -> &MotionModel {
        &self.model
    }

    /// Initiate a track from a `tlwh` measurement; returns its slot index.
    pub fn push(&mut self, tlwh: [f32; 4]) -> usize {
        let (m, c) = self.model.initiate(tlwh);
        self.means.push(m);
        self.covs.push(c);
        self.means.len() - 1
    }

    /// Remove slot `i`; the last slot moves into `i`. Out-of-range `i` is ignored.
    pub fn swap_remove(&mut self, i: usize) {
        if i < self.len() {
            self.means.swap_remove(i);
            self.covs.swap_remove(i);
        }
    }

    /// Mean of slot `i`. Panics if `i >= len()`.
    pub fn mean(&self, i: usize) -> &[f32; 8] {
        &self.means[i]
    }

    /// Mutable mean of slot `i`. Panics if `i >= len()`.
    pub fn mean_mut(&mut self, i: usize) -> &mut [f32; 8] {
        &mut self.means[i]
    }

    /// Covariance (row-major 8x8) of slot `i`. Panics if `i >= len()`.
    pub fn cov(&self, i: usize) -> &[f32; 64] {
        &self.covs[i]
    }

    /// Mutable covariance of slot `i`. Panics if `i >= len()`.
    pub fn cov_mut(&mut self, i: usize) -> &mut [f32; 64] {
        &mut self.covs[i]
    }

    /// All means, slot order (the SoA buffer a GPU kernel reads).
    pub fn means(&self) -> &[[f32; 8]] {
        &self.means
    }

    /// All covariances, slot order.
    pub fn covs(&self) -> &[[f32; 64]] {
        &self.covs
    }

    /// All means and covariances, mutable (a compute backend writes results back here).
    pub fn state_mut(&mut self) -> (&mut [[f32; 8]], &mut [[f32; 64]]) {
        (&mut self.means, &mut self.covs)
    }

    /// Kalman predict for every track (in parallel over chunks of tracks for large batches;
    /// each track's arithmetic is the same whichever thread runs it).
    pub fn predict_all(&mut self) {
        let model = self.model;
        crate::parallel::for_each_chunk_mut2(&mut self.means, &mut self.covs, 2048, |_, ms, cs| {
            for (m, c) in ms.iter_mut().zip(cs.iter_mut()) {
                model.predict(m, c);
            }
        });
    }

    /// Kalman predict of the slots in `slots` only (out-of-range ones skipped), in place;
    /// large batches in parallel over chunks of slots.
    pub fn predict_slots(&mut self, slots: &[usize]) {
        let model = self.model;
        let mut chosen = vec![false; self.len()];
        for &s in slots {
            if let Some(c) = chosen.get_mut(s) {
                *c = true;
            }
        }
        let chosen = &chosen;
        crate::parallel::for_each_chunk_mut2(
            &mut self.means,
            &mut self.covs,
            2048,
            |start, ms, cs| {
                for (k, (m, c)) in ms.iter_mut().zip(cs.iter_mut()).enumerate() {
                    if chosen[start + k] {
                        model.predict(m, c);
                    }
                }
            },
        );
    }

    /// Kalman update of the `(slot, detection)` pairs `matches` (distinct, in-range slots;
    /// out-of-range slots and detections are skipped) with `tlwh` boxes and confidences
    /// `conf` (a missing entry counts as 0), in place; large batches in parallel over chunks
    /// of slots.
    pub fn update_many(&mut self, matches: &[(usize, usize)], dets: &[[f32; 4]], conf: &[f32]) {
        let model = self.model;
        let mut det_of = vec![u32::MAX; self.len()];
        for &(t, d) in matches {
            if t < det_of.len() && d < dets.len() {
                det_of[t] = d as u32;
            }
        }
        let det_of = &det_of;
        let min_chunk = if matches.len() >= 2048 {
            2048
        } else {
            usize::MAX
        };
        crate::parallel::for_each_chunk_mut2(
            &mut self.means,
            &mut self.covs,
            min_chunk,
            |start, ms, cs| {
                for (k, (m, c)) in ms.iter_mut().zip(cs.iter_mut()).enumerate() {
                    let d = det_of[start + k];
                    if d != u32::MAX {
                        let d = d as usize;
                        model.update(m, c, dets[d], conf.get(d).copied().unwrap_or(0.0));
                    }
                }
            },
        );
    }

    /// Kalman predict for slot `i` only.
    pub fn predict(&mut self, i: usize) {
        if let (Some(m), Some(c)) = (self.means.get_mut(i), self.covs.get_mut(i)) {
            self.model.predict(m, c);
        }
    }

    /// Kalman update of slot `i` with a `tlwh` detection. `confidence` matters only for
    /// xyah with NSA (StrongSORT).
    pub fn update(&mut self, i: usize, tlwh: [f32; 4], confidence: f32) {
        if let (Some(m), Some(c)) = (self.means.get_mut(i), self.covs.get_mut(i)) {
            self.model.update(m, c, tlwh, confidence);
        }
    }

    /// Current state of slot `i` as `tlwh` (`[0; 4]` if out of range).
    pub fn tlwh(&self, i: usize) -> [f32; 4] {
        self.means.get(i).map_or([0.0; 4], |m| self.model.tlwh(m))
    }
}
