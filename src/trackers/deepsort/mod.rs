//! DeepSORT (Wojke, Bewley and Paulus, "Simple online and realtime tracking with a deep
//! association metric", ICIP 2017), following the official nwojke/deep_sort code
//! (`deep_sort/tracker.py`, `track.py`, `linear_assignment.py`, `nn_matching.py`,
//! `iou_matching.py`, `kalman_filter.py` and the frame loop of `deep_sort_app.py`):
//! a matching cascade on gated nearest-neighbour cosine distance over a bank of the last
//! `nn_budget` embeddings per track, then IoU matching of young and just-lost tracks.

mod appearance;
pub(crate) mod engine;
mod nms;
mod sparse;

use serde::{Deserialize, Serialize};

use crate::appearance::GalleryKind;
use crate::compute::SharedBackend;
use crate::trackers::{AssociationMode, EmbedFilter, FrameInput, StageSpec, TrackOutput, Tracker};
use crate::{Error, Result};
use engine::{Engine, EngineParams};

/// DeepSORT settings; `Default` gives the official `deep_sort_app.py` / `Tracker` defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeepSortConfig {
    /// Detections scoring below this are ignored (default 0.8, `--min_confidence`).
    pub min_confidence: f32,
    /// Detections with a smaller box height are ignored (default 0, `--min_detection_height`).
    pub min_detection_height: f32,
    /// Non-maximum suppression threshold on the app's overlap measure; 1.0 (default)
    /// suppresses nothing (`--nms_max_overlap`).
    pub nms_max_overlap: f32,
    /// Largest cosine distance accepted by the appearance stage (default 0.2,
    /// `--max_cosine_distance`).
    pub max_cosine_distance: f32,
    /// Embeddings kept per track (default 100, as in the official README; 0 keeps all, the
    /// argparse default `None`).
    pub nn_budget: usize,
    /// Largest `1 - IoU` accepted by the IoU stage (default 0.7).
    pub max_iou_distance: f32,
    /// Consecutive misses after which a confirmed track is deleted; also the cascade depth
    /// (default 30).
    pub max_age: u32,
    /// Hits needed to confirm a track (default 3).
    pub n_init: u32,
}

impl Default for DeepSortConfig {
    fn default() -> Self {
        Self {
            min_confidence: 0.8,
            min_detection_height: 0.0,
            nms_max_overlap: 1.0,
            max_cosine_distance: 0.2,
            nn_budget: 100,
            max_iou_distance: 0.7,
            max_age: 30,
            n_init: 3,
        }
    }
}

/// Errors unless every threshold is a number (shared by DeepSORT and StrongSORT configs).
pub(crate) fn check_finite(name: &str, fields: &[(&str, f32)]) -> Result<()> {
    match fields.iter().find(|(_, v)| !v.is_finite()) {
        Some((field, v)) => Err(Error::Invalid(format!(
            "{name}: {field} must be a finite number, got {v}"
        ))),
        None => Ok(()),
    }
}

/// The DeepSORT tracker. Needs an embedding per detection.
#[derive(Debug, Clone)]
pub struct DeepSort {
    engine: Engine,
}

impl DeepSort {
    /// A tracker with the given settings; errors on non-finite thresholds.
    pub fn new(cfg: &DeepSortConfig) -> Result<Self> {
        Self::with_backend(cfg, SharedBackend::cpu())
    }

    /// As [`Self::new`], running the numeric kernels on `backend`.
    pub fn with_backend(cfg: &DeepSortConfig, backend: SharedBackend) -> Result<Self> {
        check_finite(
            "deepsort",
            &[
                ("min_confidence", cfg.min_confidence),
                ("min_detection_height", cfg.min_detection_height),
                ("nms_max_overlap", cfg.nms_max_overlap),
                ("max_cosine_distance", cfg.max_cosine_distance),
                ("max_iou_distance", cfg.max_iou_distance),
            ],
        )?;
        Ok(Self {
            engine: Engine::new(
                EngineParams {
                    min_confidence: cfg.min_confidence,
                    min_detection_height: cfg.min_detection_height,
                    nms_max_overlap: cfg.nms_max_overlap,
                    max_cosine_distance: cfg.max_cosine_distance,
                    gallery: GalleryKind::Bank {
                        budget: (cfg.nn_budget > 0).then_some(cfg.nn_budget),
                    },
                    max_iou_distance: cfg.max_iou_distance,
                    max_age: cfg.max_age,
                    n_init: cfg.n_init,
                    nsa: false,
                    mc_lambda: None,
                    cascade: true,
                    max_warp_distance: None,
                },
                backend,
            ),
        })
    }
}

/// The IoU stage shared by DeepSORT and StrongSORT.
pub(crate) fn iou_stage(threshold: f32) -> StageSpec {
    StageSpec {
        name: "IoU",
        tracks: "tentative + confirmed unmatched with time_since_update == 1",
        detections: "left by the appearance stage",
        cost: "1 - IoU (Kalman box)",
        threshold,
    }
}

impl Tracker for DeepSort {
    fn name(&self) -> &'static str {
        "deepsort"
    }

    fn stages(&self) -> Vec<StageSpec> {
        let p = self.engine.params();
        vec![
            StageSpec {
                name: "appearance cascade",
                tracks: "confirmed, by time_since_update = 1..=max_age",
                detections: "score >= min_confidence, best first",
                cost: "min cosine distance to the last nn_budget embeddings, \
                       Mahalanobis-gated (chi2 0.95, 4 dof)",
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

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_reference;
