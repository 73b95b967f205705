//! OC-SORT association costs (Cao et al. 2023), following `noahcao/OC_SORT`
//! `trackers/ocsort_tracker/association.py`: the observation-centric momentum (OCM)
//! direction-consistency term of the first round, and the box similarities that `asso_func`
//! selects for the BYTE and OCR rounds (GIoU, DIoU and CIoU rescaled from `(-1, 1)` to `(0, 1)`,
//! centre distance normalised by the frame's largest one).

use std::f32::consts::PI;

use serde::{Deserialize, Serialize};

use super::observations::Observation;
use crate::geometry::{diou, giou, iou, iou_matrix};

/// Box similarity used by the BYTE and OCR rounds (the first round always uses IoU).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssoFunc {
    /// Intersection over union.
    #[default]
    Iou,
    /// Generalised IoU, `(giou + 1) / 2`.
    Giou,
    /// Distance IoU, `(diou + 1) / 2`.
    Diou,
    /// Complete IoU, `(ciou + 1) / 2`, with the official one-pixel height padding in the
    /// aspect term.
    Ciou,
    /// `1 - d / d_max`, `d` the centre distance and `d_max` the largest one in the matrix.
    CtDist,
}

impl AssoFunc {
    /// Row-major `dets x boxes` similarity matrix (`xyxy` boxes).
    pub fn matrix(self, dets: &[[f32; 4]], boxes: &[[f32; 4]]) -> Vec<f32> {
        let pairwise = |f: &dyn Fn([f32; 4], [f32; 4]) -> f32| -> Vec<f32> {
            dets.iter()
                .flat_map(|&d| boxes.iter().map(move |&b| (d, b)))
                .map(|(d, b)| f(d, b))
                .collect()
        };
        match self {
            AssoFunc::Iou => iou_matrix(dets, boxes, false),
            AssoFunc::Giou => pairwise(&|d, b| (giou(d, b) + 1.0) / 2.0),
            AssoFunc::Diou => pairwise(&|d, b| (diou(d, b) + 1.0) / 2.0),
            AssoFunc::Ciou => pairwise(&|d, b| (ciou(d, b) + 1.0) / 2.0),
            AssoFunc::CtDist => {
                let mut m = pairwise(&|d, b| {
                    let dx = (d[0] + d[2]) / 2.0 - (b[0] + b[2]) / 2.0;
                    let dy = (d[1] + d[3]) / 2.0 - (b[1] + b[3]) / 2.0;
                    (dx * dx + dy * dy).sqrt()
                });
                let max = m.iter().copied().fold(0.0f32, f32::max);
                for v in &mut m {
                    *v = if max > 0.0 { 1.0 - *v / max } else { 0.0 };
                }
                m
            }
        }
    }
}

/// Complete IoU of two `xyxy` boxes; the aspect term pads heights by one pixel as the official
/// code does. Degenerate pairs give a finite value.
fn ciou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let base = diou(a, b);
    let (wa, ha) = (a[2] - a[0], a[3] - a[1] + 1.0);
    let (wb, hb) = (b[2] - b[0], b[3] - b[1] + 1.0);
    let arctan = (wb / hb).atan() - (wa / ha).atan();
    let v = 4.0 / (PI * PI) * arctan * arctan;
    let denom = 1.0 - iou(a, b) + v;
    let alpha = if denom > 0.0 { v / denom } else { 0.0 };
    let c = base - alpha * v;
    if c.is_finite() { c } else { 0.0 }
}

/// The OCM cost term of one pair: `inertia * score * (pi/2 - acos(v . u)) / pi`, where `v` is
/// the track's observation-centric direction and `u` the unit direction from the track's
/// observation `delta_t` frames back (`previous`) to the detection. Zero for a track without
/// such an observation (or whose observation has a negative score, as the official validity
/// mask reads it).
pub(crate) fn direction_term(
    det: [f32; 4],
    score: f32,
    velocity: [f32; 2],
    previous: Option<Observation>,
    inertia: f32,
) -> f32 {
    let Some(prev) = previous.filter(|o| o.score >= 0.0 || o.score.is_nan()) else {
        return 0.0;
    };
    let (cx, cy) = ((det[0] + det[2]) / 2.0, (det[1] + det[3]) / 2.0);
    let p = prev.xyxy();
    let (dx, dy) = (cx - (p[0] + p[2]) / 2.0, cy - (p[1] + p[3]) / 2.0);
    let norm = (dx * dx + dy * dy).sqrt() + 1e-6;
    let [vy, vx] = velocity;
    let cos = (vx * dx / norm + vy * dy / norm).clamp(-1.0, 1.0);
    let diff = (PI / 2.0 - cos.acos().abs()) / PI;
    diff * inertia * score
}
