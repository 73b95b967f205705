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

mod batch;
pub mod cmc;
pub mod gating;
pub mod kalman;

pub(crate) use batch::HOST;
pub use batch::TrackBatch;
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
    pub(crate) fn predict(&self, mean: &mut [f32; 8], cov: &mut [f32; 64]) {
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
            MotionModel::Xyah(_) => {
                correct(mean, cov, z, r, CovUpdate::Simple);
            }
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

#[cfg(test)]
mod tests;
