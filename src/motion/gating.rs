//! Mahalanobis gating (Wojke 2017 DeepSORT; reused by Du 2023 StrongSORT).
//!
//! The gating distance is the squared Mahalanobis distance between a track's projected
//! state `(H x, H P H^T + R)` and each detection, computed as `|L^-1 d|^2` with `L` the
//! lower Cholesky factor (order: project, Cholesky of the leading 4 or 2 dims, forward
//! substitution per detection, sum of squares in index order). `R` is the model's
//! measurement noise without NSA scaling, as in the official code.

use super::kalman::{cholesky4, forward_solve4, innovation_cov};
use super::{MotionModel, TrackBatch};

/// 0.95 quantiles of the chi-square distribution for 1..=9 degrees of freedom:
/// `CHI2INV95[dof - 1]` (DeepSORT `chi2inv95`). Use index 3 for 4 dims, 1 for 2 dims.
pub const CHI2INV95: [f32; 9] = [
    3.8415, 5.9915, 7.8147, 9.4877, 11.070, 12.592, 14.067, 15.507, 16.919,
];

/// Chi-square 0.95 quantile for `dof` degrees of freedom (`1..=9`), `None` otherwise.
pub fn chi2inv95(dof: usize) -> Option<f32> {
    dof.checked_sub(1).and_then(|i| CHI2INV95.get(i).copied())
}

/// The gate of one track: its projected mean and the Cholesky factor of its innovation
/// covariance, ready to measure detections.
#[derive(Debug, Clone, Copy)]
pub struct Gate {
    mean: [f32; 8],
    l: [f32; 16],
    n: usize,
}

impl Gate {
    /// Squared Mahalanobis distance of a `tlwh` detection measured with `model`
    /// (`f32::INFINITY` when not finite): the operations of [`TrackBatch::gating_distance`].
    pub fn distance(&self, model: &MotionModel, det: [f32; 4]) -> f32 {
        let z = model.measurement(det);
        let mut d = [0.0f32; 4];
        for j in 0..self.n {
            d[j] = z[j] - self.mean[j];
        }
        let y = forward_solve4(&self.l, d, self.n);
        let mut sq = 0.0f32;
        for v in &y[..self.n] {
            sq += v * v;
        }
        if sq.is_finite() { sq } else { f32::INFINITY }
    }

    /// Half-widths `[rx, ry]` of an axis-aligned box around the projected centre
    /// (`mean[0], mean[1]`) outside which every measurement has a distance above
    /// `threshold`, or `None` when no such bound can be given (a floored Cholesky pivot or a
    /// non-finite state). Both measurement models have the box centre in their first two
    /// dims. The first dimension is bounded through the factor itself
    /// (`distance >= (dx / L00)^2`), the second through the marginal variance
    /// (`distance >= dy^2 / S11` for a positive definite `S`), each with a safety margin.
    pub fn bounds(&self, threshold: f32) -> Option<[f32; 2]> {
        let pivots_ok = (0..self.n).all(|j| self.l[j * 4 + j] > 1.001e-6);
        let s11 = self.l[4] * self.l[4] + self.l[5] * self.l[5];
        let t = threshold.max(0.0).sqrt();
        let r = [t * self.l[0] * 1.01 + 1e-3, t * s11.sqrt() * 1.05 + 1e-3];
        (pivots_ok
            && self.n >= 2
            && r.iter().all(|v| v.is_finite())
            && self.mean[..2].iter().all(|v| v.is_finite()))
        .then_some(r)
    }

    /// A gate from a track's mean and the lower Cholesky factor of its innovation covariance,
    /// packed row by row (`l00, l10, l11, l20, ...`, as `shaders/gate_factor.wgsl` writes it),
    /// over `n` dims (4, or 2 for the position only; the entries beyond are zero).
    pub fn from_factor(mean: [f32; 8], packed: &[f32; 10], n: usize) -> Gate {
        let mut l = [0.0f32; 16];
        let mut k = 0;
        for a in 0..4 {
            for j in 0..=a {
                l[a * 4 + j] = packed[k];
                k += 1;
            }
        }
        Gate {
            mean,
            l,
            n: n.min(4),
        }
    }

    /// The projected centre `(x, y)`.
    pub fn centre(&self) -> [f32; 2] {
        [self.mean[0], self.mean[1]]
    }
}

impl TrackBatch {
    /// The gate of slot `i` (see [`TrackBatch::gating_distance`]), `None` when out of range.
    pub fn gate(&self, i: usize, only_position: bool) -> Option<Gate> {
        if i >= self.len() {
            return None;
        }
        let (mean, cov) = (self.mean(i), self.cov(i));
        let n = if only_position { 2 } else { 4 };
        let s = innovation_cov(cov, self.model().measurement_noise(mean, 0.0));
        Some(Gate {
            mean: *mean,
            l: cholesky4(&s, n),
            n,
        })
    }

    /// Squared Mahalanobis distance of slot `i` to every `tlwh` detection, in the model's
    /// measurement space (xyah for DeepSORT / StrongSORT; xysr is also supported, with
    /// SORT's `R`). `only_position` uses the first two dims (centre), compare against
    /// `CHI2INV95[1]`; otherwise four dims, `CHI2INV95[3]`. Non-finite distances are
    /// reported as `f32::INFINITY`; an out-of-range `i` yields all `f32::INFINITY`.
    pub fn gating_distance(
        &self,
        i: usize,
        dets_tlwh: &[[f32; 4]],
        only_position: bool,
    ) -> Vec<f32> {
        match self.gate(i, only_position) {
            Some(g) => dets_tlwh
                .iter()
                .map(|&d| g.distance(self.model(), d))
                .collect(),
            None => vec![f32::INFINITY; dets_tlwh.len()],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::MotionModel;

    /// xorshift64* in `[0, 1)`.
    fn rng(state: &mut u64) -> f32 {
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn every_detection_within_the_gate_lies_within_the_bounds() {
        let mut state = 99u64;
        let mut inside = 0;
        for model in [
            MotionModel::Xyah(Default::default()),
            MotionModel::Xyah(crate::motion::XyahParams {
                nsa: true,
                ..Default::default()
            }),
            MotionModel::Xysr,
        ] {
            let mut b = TrackBatch::new(model);
            for k in 0..200 {
                let t = [
                    rng(&mut state) * 500.0,
                    rng(&mut state) * 500.0,
                    10.0 + rng(&mut state) * 60.0,
                    20.0 + rng(&mut state) * 120.0,
                ];
                let s = b.push(t);
                // Age some tracks so their covariance grows and tilt some by a camera warp
                // (which correlates x and y).
                for _ in 0..(k % 7) {
                    b.predict(s);
                }
                if k % 3 == 0 {
                    let a = (rng(&mut state) - 0.5) * 0.4;
                    let w = crate::io::warps::warp_from_rows([
                        [a.cos(), -a.sin(), 3.0],
                        [a.sin(), a.cos(), -2.0],
                        [0.0, 0.0, 1.0],
                    ]);
                    crate::motion::apply_warp(&mut b, s, &w);
                }
                let g = b.gate(s, false).unwrap();
                let [rx, ry] = g.bounds(CHI2INV95[3]).expect("a regular track has bounds");
                let [cx, cy] = g.centre();
                for _ in 0..200 {
                    let (dx, dy) = (
                        (rng(&mut state) - 0.5) * 4.0 * rx,
                        (rng(&mut state) - 0.5) * 4.0 * ry,
                    );
                    let det = [
                        cx + dx - t[2] / 2.0,
                        cy + dy - t[3] / 2.0,
                        t[2] * (0.8 + 0.4 * rng(&mut state)),
                        t[3] * (0.8 + 0.4 * rng(&mut state)),
                    ];
                    let z = b.model().measurement(det);
                    if g.distance(b.model(), det) <= CHI2INV95[3] {
                        inside += 1;
                        assert!(
                            (z[0] - cx).abs() <= rx && (z[1] - cy).abs() <= ry,
                            "{k}: outside the bounds"
                        );
                    }
                }
            }
        }
        assert!(inside > 1000, "only {inside} detections fell inside a gate");
        // A degenerate track gives no bounds (the caller then considers every detection).
        let mut b = TrackBatch::new(MotionModel::Xyah(Default::default()));
        b.push([0.0, 0.0, 0.0, 0.0]);
        assert!(b.gate(0, false).unwrap().bounds(CHI2INV95[3]).is_none());
        assert!(b.gate(1, false).is_none());
    }

    #[test]
    fn packed_factors_bounds_and_distances_by_hand() {
        // A factor with x and y correlated, packed row by row: S00 = 4, S11 = 1 + 9 = 10.
        let mean = [10.0, 20.0, 0.5, 80.0, 0.0, 0.0, 0.0, 0.0];
        let packed = [2.0, 1.0, 3.0, 0.5, -0.5, 1.5, 0.25, 0.75, -0.25, 2.0];
        let g = Gate::from_factor(mean, &packed, 4);
        let l = [
            2.0, 0.0, 0.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.5, -0.5, 1.5, 0.0, 0.25, 0.75, -0.25, 2.0,
        ];
        assert_eq!((g.l, g.n, g.centre()), (l, 4, [10.0, 20.0]));
        assert_eq!(Gate::from_factor(mean, &packed, 9).n, 4);
        // The gate's ellipse reaches t sqrt(S00) in x and t sqrt(S11) in y (t the root of the
        // threshold); the bounds add 1% and 5% and a thousandth of a pixel.
        let threshold = CHI2INV95[3];
        let t = threshold.sqrt();
        let want = [t * 2.0 * 1.01 + 1e-3, t * 10f32.sqrt() * 1.05 + 1e-3];
        assert_eq!(g.bounds(threshold), Some(want));
        assert_eq!(Gate::from_factor(mean, &packed, 1).bounds(threshold), None);
        // A pivot at the floor's threshold (the floored pivot is 1e-6) gives no bounds.
        let mut floored = packed;
        floored[0] = 1.001e-6;
        assert_eq!(Gate::from_factor(mean, &floored, 4).bounds(threshold), None);
        floored[0] = 1.002e-6;
        assert!(
            Gate::from_factor(mean, &floored, 4)
                .bounds(threshold)
                .is_some()
        );
        // A measurement at `mean + L y` lies at distance |y|^2: y = (1, 1, 1, 1) gives
        // z - mean = (2, 4, 1.5, 2.75), i.e. centre (12, 24), aspect 2, height 82.75.
        let model = MotionModel::Xyah(Default::default());
        let (h, a) = (82.75f32, 2.0f32);
        let det = [12.0 - a * h / 2.0, 24.0 - h / 2.0, a * h, h];
        let d = g.distance(&model, det);
        assert!((d - 4.0).abs() < 1e-4, "distance {d}");
        // On the position alone: L2 y = (2, 4) gives y = (1, 1).
        let d2 = Gate::from_factor(mean, &packed, 2).distance(&model, det);
        assert!((d2 - 2.0).abs() < 1e-4, "distance {d2}");
    }

    #[test]
    fn table_lookup() {
        assert_eq!(chi2inv95(4), Some(9.4877));
        assert_eq!(chi2inv95(2), Some(5.9915));
        assert_eq!(chi2inv95(0), None);
        assert_eq!(chi2inv95(10), None);
    }

    #[test]
    fn own_measurement_has_zero_distance_and_far_boxes_are_gated() {
        let mut b = TrackBatch::new(MotionModel::Xyah(Default::default()));
        let t = [100.0, 50.0, 40.0, 100.0];
        b.push(t);
        let d = b.gating_distance(0, &[t, [400.0, 50.0, 40.0, 100.0]], false);
        assert!(d[0].abs() < 1e-6);
        assert!(d[1] > CHI2INV95[3]);
        let p = b.gating_distance(0, &[t], true);
        assert!(p[0].abs() < 1e-6);
        assert_eq!(b.gating_distance(3, &[t], true), vec![f32::INFINITY]);
    }

    #[test]
    fn zero_height_track_is_finite_or_infinite_never_nan() {
        let mut b = TrackBatch::new(MotionModel::Xyah(Default::default()));
        b.push([0.0, 0.0, 0.0, 0.0]);
        let d = b.gating_distance(0, &[[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]], false);
        assert!(d.iter().all(|v| !v.is_nan()));
    }
}
