//! StrongSORT (Du et al., "StrongSORT: Make DeepSORT Great Again", IEEE TMM 2023), following
//! the official dyhBUPT/StrongSORT code (`deep_sort/*`, `opts.py`, `deep_sort_app.py`) with
//! the switches `--ECC --NSA --EMA --MC --woC` (and `--BoT`'s thresholds): camera-motion
//! compensation of the tracks before predict, the NSA Kalman filter, an EMA appearance
//! embedding per track, a cost blending appearance with Mahalanobis distance, and one global
//! appearance stage instead of the cascade. StrongSORT++'s Gaussian-smoothed interpolation is
//! the offline pass [`crate::trackers::postprocess::gsi`].

use serde::{Deserialize, Serialize};

use crate::appearance::GalleryKind;
use crate::compute::SharedBackend;
use crate::trackers::deepsort::engine::{Engine, EngineParams};
use crate::trackers::deepsort::{check_finite, iou_stage};
use crate::trackers::{AssociationMode, EmbedFilter, FrameInput, StageSpec, TrackOutput, Tracker};
use crate::{Error, Result};

/// StrongSORT settings; `Default` gives the official values of `opts.py` for
/// `--BoT --ECC --NSA --EMA --MC --woC`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrongSortConfig {
    /// Detections scoring below this are ignored (default 0.6).
    pub min_confidence: f32,
    /// Detections with a smaller box height are ignored (default 0).
    pub min_detection_height: f32,
    /// Non-maximum suppression threshold of the app; 1.0 (default) suppresses nothing.
    pub nms_max_overlap: f32,
    /// Largest (blended) appearance cost accepted (default 0.45: 0.4 for BoT + 0.05 for MC).
    pub max_cosine_distance: f32,
    /// EMA embedding update (`--EMA`, default true); false keeps a bank of `nn_budget`.
    pub ema: bool,
    /// EMA momentum: weight of the previous embedding (default 0.9).
    pub ema_alpha: f32,
    /// Bank size when `ema` is false (default 100, as `opts.py` sets without EMA).
    pub nn_budget: usize,
    /// NSA Kalman filter: measurement noise scaled by `1 - score` (`--NSA`, default true).
    pub nsa: bool,
    /// Blend appearance with Mahalanobis distance (`--MC`, default true).
    pub mc: bool,
    /// Appearance weight `lambda` of the blend (default 0.98).
    pub mc_lambda: f32,
    /// Use DeepSORT's matching cascade; false (default, `--woC`) matches globally.
    pub cascade: bool,
    /// Warp tracks by the per-frame camera motion when the input has it (`--ECC`, default true).
    pub ecc: bool,
    /// Warps farther than this from the identity (Frobenius norm) are ignored (default 100).
    pub max_warp_distance: f32,
    /// Largest `1 - IoU` accepted by the IoU stage (default 0.7).
    pub max_iou_distance: f32,
    /// Consecutive misses after which a confirmed track is deleted (default 30).
    pub max_age: u32,
    /// Hits needed to confirm a track (default 3).
    pub n_init: u32,
}

impl Default for StrongSortConfig {
    fn default() -> Self {
        Self {
            min_confidence: 0.6,
            min_detection_height: 0.0,
            nms_max_overlap: 1.0,
            max_cosine_distance: 0.45,
            ema: true,
            ema_alpha: 0.9,
            nn_budget: 100,
            nsa: true,
            mc: true,
            mc_lambda: 0.98,
            cascade: false,
            ecc: true,
            max_warp_distance: 100.0,
            max_iou_distance: 0.7,
            max_age: 30,
            n_init: 3,
        }
    }
}

/// The StrongSORT tracker. Needs an embedding per detection; uses `FrameInput::warp` when
/// `ecc` is on.
#[derive(Debug, Clone)]
pub struct StrongSort {
    pub(in crate::trackers) engine: Engine,
}

impl StrongSort {
    /// A tracker with the given settings; errors on non-finite thresholds and on `ema_alpha`
    /// or `mc_lambda` outside `[0, 1]`.
    pub fn new(cfg: &StrongSortConfig) -> Result<Self> {
        Self::with_backend(cfg, SharedBackend::cpu())
    }

    /// As [`Self::new`], running the numeric kernels on `backend`.
    pub fn with_backend(cfg: &StrongSortConfig, backend: SharedBackend) -> Result<Self> {
        check_finite(
            "strongsort",
            &[
                ("min_confidence", cfg.min_confidence),
                ("min_detection_height", cfg.min_detection_height),
                ("nms_max_overlap", cfg.nms_max_overlap),
                ("max_cosine_distance", cfg.max_cosine_distance),
                ("max_warp_distance", cfg.max_warp_distance),
                ("max_iou_distance", cfg.max_iou_distance),
            ],
        )?;
        for (field, v) in [("ema_alpha", cfg.ema_alpha), ("mc_lambda", cfg.mc_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::Invalid(format!(
                    "strongsort: {field} must lie in [0, 1], got {v}"
                )));
            }
        }
        let gallery = if cfg.ema {
            GalleryKind::Ema {
                alpha: cfg.ema_alpha,
            }
        } else {
            GalleryKind::Bank {
                budget: (cfg.nn_budget > 0).then_some(cfg.nn_budget),
            }
        };
        Ok(Self {
            engine: Engine::new(
                EngineParams {
                    min_confidence: cfg.min_confidence,
                    min_detection_height: cfg.min_detection_height,
                    nms_max_overlap: cfg.nms_max_overlap,
                    max_cosine_distance: cfg.max_cosine_distance,
                    gallery,
                    max_iou_distance: cfg.max_iou_distance,
                    max_age: cfg.max_age,
                    n_init: cfg.n_init,
                    nsa: cfg.nsa,
                    mc_lambda: cfg.mc.then_some(cfg.mc_lambda),
                    cascade: cfg.cascade,
                    max_warp_distance: cfg.ecc.then_some(cfg.max_warp_distance),
                },
                backend,
            ),
        })
    }
}

impl Tracker for StrongSort {
    fn name(&self) -> &'static str {
        "strongsort"
    }

    fn stages(&self) -> Vec<StageSpec> {
        let p = self.engine.params();
        let (name, tracks) = if p.cascade {
            (
                "appearance cascade",
                "confirmed, by time_since_update = 1..=max_age",
            )
        } else {
            ("appearance", "confirmed")
        };
        let cost = match (p.mc_lambda.is_some(), p.gallery) {
            (true, GalleryKind::Ema { .. }) => {
                "lambda * cosine distance to the EMA embedding + (1 - lambda) * Mahalanobis, \
                 gated (chi2 0.95, 4 dof)"
            }
            (true, GalleryKind::Bank { .. }) => {
                "lambda * min cosine distance to the bank + (1 - lambda) * Mahalanobis, gated"
            }
            (false, GalleryKind::Ema { .. }) => {
                "cosine distance to the EMA embedding, Mahalanobis-gated"
            }
            (false, GalleryKind::Bank { .. }) => {
                "min cosine distance to the bank, Mahalanobis-gated"
            }
        };
        vec![
            StageSpec {
                name,
                tracks,
                detections: "score >= min_confidence, best first",
                cost,
                threshold: p.max_cosine_distance,
            },
            iou_stage(p.max_iou_distance),
        ]
    }

    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>> {
        self.engine.update(input)
    }

    fn reset(&mut self) {
        self.engine.reset();
    }

    fn state_size(&self) -> crate::trackers::StateSize {
        self.engine.state_size()
    }

    fn set_association(&mut self, mode: AssociationMode) {
        self.engine.mode = mode;
    }

    fn appearance(&self) -> Option<EmbedFilter> {
        let p = self.engine.params();
        Some(EmbedFilter {
            min_score: p.min_confidence,
            min_height: p.min_detection_height,
        })
    }
}
