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

#[cfg(test)]
impl AssoFunc {
    /// Every similarity, for the tests.
    pub(crate) const ALL: [Self; 5] = [Self::Iou, Self::Giou, Self::Diou, Self::Ciou, Self::CtDist];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Tolerance of the hand-computed values below: f32 arithmetic on boxes of size ~10 to
    /// 20 (a few ulps of 1.0, 1.2e-7 each), so 1e-6 absolute.
    const TOL: f32 = 1e-6;

    fn close(got: &[f32], want: &[f64]) {
        assert_eq!(got.len(), want.len());
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (f64::from(*g) - w).abs() <= f64::from(TOL),
                "[{k}]: {g} vs {w}"
            );
        }
    }

    const A: [f32; 4] = [0.0, 0.0, 10.0, 10.0];
    /// Overlaps `A` in a 5 x 5 square.
    const B: [f32; 4] = [5.0, 5.0, 15.0, 15.0];
    /// Beside `A`, no overlap, centre 20 px to the right.
    const C: [f32; 4] = [20.0, 0.0, 30.0, 10.0];

    /// GIoU of A and B: inter 25, union 100 + 100 - 25 = 175, enclosing box 15 x 15 = 225:
    /// giou = 25/175 - (225 - 175)/225 = 1/7 - 2/9 = -5/63, rescaled (1 - 5/63)/2 = 29/63.
    /// A and C: IoU 0, enclosing 30 x 10 = 300, union 200: giou = -100/300 = -1/3 -> 1/3.
    #[test]
    fn giou_matrix_by_hand() {
        let m = AssoFunc::Giou.matrix(&[A], &[B, C]);
        close(&m, &[29.0 / 63.0, 1.0 / 3.0]);
    }

    /// DIoU of A and B: centres (5, 5) and (10, 10), rho^2 = 25 + 25 = 50, enclosing diagonal
    /// c^2 = 15^2 + 15^2 = 450: diou = 1/7 - 50/450 = 1/7 - 1/9 = 2/63 -> (1 + 2/63)/2 =
    /// 65/126. A and C: rho^2 = 400, c^2 = 30^2 + 10^2 = 1000: diou = -0.4 -> 0.3.
    #[test]
    fn diou_matrix_by_hand() {
        let m = AssoFunc::Diou.matrix(&[A], &[B, C]);
        close(&m, &[65.0 / 126.0, 0.3]);
    }

    /// CIoU of A = [0,0,10,10] and D = [0,0,10,21] (D contains A): IoU = 100 / 210 = 10/21;
    /// centres (5, 5) and (5, 10.5): rho^2 = 30.25, enclosing = D, c^2 = 10^2 + 21^2 = 541,
    /// diou = 10/21 - 30.25/541 = 0.476190476 - 0.055914972 = 0.420275504. The aspect term
    /// pads heights by one pixel: atan(10/22) - atan(10/11) = 0.426627493 - 0.737815060 =
    /// -0.311187567, v = 4/pi^2 * 0.0968377 = 0.039246842, alpha = v / (1 - 10/21 + v) =
    /// 0.069703221, ciou = 0.420275504 - alpha v (0.002735631) = 0.417539873, rescaled
    /// (1 + ciou)/2 = 0.708769936. For A and B (equal aspects) v = 0 and CIoU is DIoU.
    #[test]
    fn ciou_by_hand() {
        let d = [0.0, 0.0, 10.0, 21.0];
        close(&[ciou(A, d)], &[0.417_539_872_597_271_5]);
        let m = AssoFunc::Ciou.matrix(&[A], &[d, B]);
        close(&m, &[0.708_769_936_298_635_7, 65.0 / 126.0]);
    }

    /// Centre distances from A's centre (5, 5): to B's (10, 10) sqrt(50) = 7.0710678, to C's
    /// (25, 5) 20 = the largest: 1 - 7.0710678/20 = 0.6464466 and 1 - 20/20 = 0. All
    /// distances 0 (a box against itself) give 0, not the official NaN of 0/0.
    #[test]
    fn centre_distance_by_hand() {
        let m = AssoFunc::CtDist.matrix(&[A], &[B, C]);
        close(&m, &[1.0 - 50f64.sqrt() / 20.0, 0.0]);
        assert_eq!(AssoFunc::CtDist.matrix(&[A], &[A]), vec![0.0]);
        assert!(AssoFunc::CtDist.matrix(&[], &[A]).is_empty());
    }

    /// IoU of A and B is 25/175 = 1/7; rows are detections, columns boxes.
    #[test]
    fn iou_matrix_rows_are_detections() {
        let m = AssoFunc::Iou.matrix(&[A, C], &[B, C]);
        close(&m, &[1.0 / 7.0, 0.0, 0.0, 1.0]);
    }

    /// OCM term: the detection's centre (15, 5) is 10 px right of the observation's (5, 5),
    /// direction u = (1, 0); the track's velocity (vx, vy) = (0.5, 0.866) is 60 degrees from
    /// it: cos = 0.5 * 10 / (10 + 1e-6) = 0.49999995, acos = pi/3, (pi/2 - pi/3)/pi = 1/6,
    /// times inertia 0.2 and score 0.9: 0.03. Opposite velocity: the 1e-6 in the norm leaves
    /// cos one f32 step above -1, -(1 - 1.19e-7), so acos = pi - sqrt(2 * 1.19e-7) =
    /// pi - 4.88e-4 and the term is 0.18 * (-1/2 + 4.88e-4/pi) = -0.09 + 2.80e-5 = -0.089972.
    /// Without an earlier observation, or with a negative score: 0.
    #[test]
    fn direction_term_by_hand() {
        let prev = Observation {
            tlwh: [0.0, 0.0, 10.0, 10.0],
            score: 0.9,
        };
        let det = [10.0, 0.0, 20.0, 10.0];
        let sixty = [0.866_025_4, 0.5];
        let t = direction_term(det, 0.9, sixty, Some(prev), 0.2);
        // 1e-6 relative to 1 in cos becomes ~1e-7 in the term: 1e-6 absolute.
        assert!((t - 0.03).abs() <= TOL, "{t}");
        let t = direction_term(det, 0.9, [0.0, -1.0], Some(prev), 0.2);
        assert!((t + 0.089_972).abs() <= TOL, "{t}");
        assert_eq!(direction_term(det, 0.9, sixty, None, 0.2), 0.0);
        let stale = Observation {
            score: -1.0,
            ..prev
        };
        assert_eq!(direction_term(det, 0.9, sixty, Some(stale), 0.2), 0.0);
    }

    /// The official `iou_batch`, `giou_batch`, `diou_batch`, `ciou_batch` and `ct_dist`
    /// (`association.py`) in float64, one pair at a time (`ct_dist`'s maximum over the matrix
    /// is the caller's). Boxes with positive sides, as the official `assert` requires.
    fn official(f: AssoFunc, a: [f64; 4], b: [f64; 4]) -> f64 {
        let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
        let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
        let wh = w * h;
        let union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - wh;
        let iou = wh / union;
        let (cx1, cy1) = ((a[0] + a[2]) / 2.0, (a[1] + a[3]) / 2.0);
        let (cx2, cy2) = ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
        let inner = (cx1 - cx2).powi(2) + (cy1 - cy2).powi(2);
        let (wc, hc) = (
            a[2].max(b[2]) - a[0].min(b[0]),
            a[3].max(b[3]) - a[1].min(b[1]),
        );
        let outer = wc * wc + hc * hc;
        match f {
            AssoFunc::Iou => iou,
            AssoFunc::Giou => (iou - (wc * hc - union) / (wc * hc) + 1.0) / 2.0,
            AssoFunc::Diou => (iou - inner / outer + 1.0) / 2.0,
            AssoFunc::Ciou => {
                let (w1, h1) = (a[2] - a[0], a[3] - a[1] + 1.0);
                let (w2, h2) = (b[2] - b[0], b[3] - b[1] + 1.0);
                let arctan = (w2 / h2).atan() - (w1 / h1).atan();
                let v = 4.0 / (std::f64::consts::PI.powi(2)) * arctan * arctan;
                let alpha = v / (1.0 - iou + v);
                (iou - inner / outer - alpha * v + 1.0) / 2.0
            }
            AssoFunc::CtDist => inner.sqrt(),
        }
    }

    /// Every similarity on 300 seeded matrices of boxes up to 100 px, overlapping or not,
    /// against the float64 transcription, within 1e-6: f32 arithmetic on coordinates up to
    /// 400 px (measured: at most 2.2e-7 off, centre distance and CIoU the farthest).
    #[test]
    fn similarities_equal_the_official_batch_functions() {
        let mut rng = crate::synth::rng::Rng::new(0xa550, 0, 0);
        let mut boxes = |n: usize| -> Vec<[f32; 4]> {
            (0..n)
                .map(|_| {
                    let (x, y) = (rng.range(0.0, 300.0), rng.range(0.0, 300.0));
                    let (w, h) = (rng.range(1.0, 100.0), rng.range(1.0, 100.0));
                    [x, y, x + w, y + h].map(|v| v as f32)
                })
                .collect()
        };
        let funcs = AssoFunc::ALL;
        let mut overlapping = 0;
        for run in 0..300 {
            let (dets, trks) = (boxes(1 + run % 7), boxes(1 + run % 5));
            let wide = |b: &[f32; 4]| b.map(f64::from);
            for f in funcs {
                let got = f.matrix(&dets, &trks);
                let mut want: Vec<f64> = dets
                    .iter()
                    .flat_map(|d| trks.iter().map(move |t| official(f, wide(d), wide(t))))
                    .collect();
                if f == AssoFunc::CtDist {
                    let max = want.iter().copied().fold(0.0, f64::max);
                    want.iter_mut().for_each(|v| *v = 1.0 - *v / max);
                }
                for (k, (&g, &w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (f64::from(g) - w).abs() <= 1e-6,
                        "{f:?} run {run} [{k}]: {g} vs {w}"
                    );
                    overlapping += usize::from(f == AssoFunc::Iou && w > 0.0);
                }
                assert_eq!(got.len(), want.len());
            }
        }
        assert!(overlapping > 100, "{overlapping}");
    }
}
