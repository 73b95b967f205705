//! The crowd and detector knobs of [`super::SynthConfig`], with their documented defaults.

use serde::{Deserialize, Serialize};

/// How people look and walk. Lengths are pixels at the camera's starting zoom; speeds are in
/// body heights per second (1.3 m/s for a 1.7 m person is 0.76).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdConfig {
    /// Smallest body height (default 40 px).
    pub min_height: f32,
    /// Largest body height (default 120 px); heights are uniform in between.
    pub max_height: f32,
    /// Mean width / height of a box (default 0.41); each person gets up to +-15 % of it.
    pub aspect: f32,
    /// Perspective strength `p` in `[0, 1)`: heights are multiplied by
    /// `1 + p * (2 * y / H - 1)` for a foot point at scene row `y` (default 0: none).
    pub perspective: f32,
    /// Mean walking speed in body heights per second (default 0.75).
    pub speed: f32,
    /// Spread of the walking speed between groups, same unit (default 0.2).
    pub speed_std: f32,
    /// Mean group size (default 1.6): groups of `1 + Poisson(mean - 1)` people, at most 6,
    /// walk together side by side.
    pub mean_group_size: f32,
    /// Fraction of groups walking in the crossing flows (default 0.45).
    pub flow_fraction: f32,
    /// Number of flow axes (default 2: left-right and top-bottom, each walked both ways);
    /// axis `k` has the direction `k * 180 / flows` degrees.
    pub flows: u32,
    /// Fraction of groups standing still for the whole sequence (default 0.1).
    pub static_fraction: f32,
    /// Fraction of groups drawn to a hot spot, where they linger (default 0.25).
    pub hotspot_fraction: f32,
    /// Hot spots per 1920x1080 of scene area (default 3; at least one when
    /// `hotspot_fraction > 0`).
    pub hotspots: f32,
    /// Radius of a hot spot (default 120 px).
    pub hotspot_radius: f32,
    /// Mean time a group lingers at a hot spot before wandering off (default 8 s).
    pub hotspot_dwell: f32,
}

impl Default for CrowdConfig {
    fn default() -> Self {
        Self {
            min_height: 40.0,
            max_height: 120.0,
            aspect: 0.41,
            perspective: 0.0,
            speed: 0.75,
            speed_std: 0.2,
            mean_group_size: 1.6,
            flow_fraction: 0.45,
            flows: 2,
            static_fraction: 0.1,
            hotspot_fraction: 0.25,
            hotspots: 3.0,
            hotspot_radius: 120.0,
            hotspot_dwell: 8.0,
        }
    }
}

/// The detector model: which people are found, how well, with which score, plus false
/// positives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Probability of detecting a fully visible person (default 0.95).
    pub recall: f32,
    /// Visibility at which the detection probability is half of `recall` (default 0.3).
    pub miss_visibility: f32,
    /// Width of the logistic fall of the detection probability with visibility (default 0.08).
    pub miss_softness: f32,
    /// Box jitter as a fraction of the box size: centre offsets `N(0, jitter * w|h)`, sizes
    /// times `exp(N(0, jitter))` (default 0.05).
    pub jitter: f32,
    /// Score of a fully visible person (median, default 0.9); it falls to `score_occluded` at
    /// visibility 0 as `visibility^0.7`.
    pub score_visible: f32,
    /// Score of a fully occluded person (median, default 0.25).
    pub score_occluded: f32,
    /// Spread of the score around its mean, as a standard deviation in logit space
    /// (`score = sigmoid(logit(mean) + score_std * N(0, 1))`, default 0.5: a fully visible
    /// person scores 0.82-0.95 two times in three).
    pub score_std: f32,
    /// False positives per frame as a fraction of the people in view (Poisson, default 0.04);
    /// half are partial boxes on a person, half anywhere. Scores are `0.1 + 0.6 * u^3`.
    pub false_positives: f32,
    /// Detections scoring below this are dropped (default 0.1, YOLO's usual `conf`).
    pub min_score: f32,
    /// Embedding noise of a fully visible person (default 0.25): the row is the identity
    /// vector plus Gaussian noise of this norm, L2-normalised.
    pub embedding_noise: f32,
    /// Extra embedding noise at visibility 0 (default 1.0; linear in `1 - visibility`).
    pub embedding_occlusion_noise: f32,
    /// Cosine similarity between different people's identity vectors (default 0.4, about
    /// what OSNet gives): every identity shares this much of a common direction.
    pub embedding_similarity: f32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            recall: 0.95,
            miss_visibility: 0.3,
            miss_softness: 0.08,
            jitter: 0.05,
            score_visible: 0.9,
            score_occluded: 0.25,
            score_std: 0.5,
            false_positives: 0.04,
            min_score: 0.1,
            embedding_noise: 0.25,
            embedding_occlusion_noise: 1.0,
            embedding_similarity: 0.4,
        }
    }
}
