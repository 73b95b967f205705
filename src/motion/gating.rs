//! Mahalanobis gating (Wojke 2017 DeepSORT; reused by Du 2023 StrongSORT).
//!
//! The gating distance is the squared Mahalanobis distance between a track's projected
//! state `(H x, H P H^T + R)` and each detection, computed as `|L^-1 d|^2` with `L` the
//! lower Cholesky factor (order: project, Cholesky of the leading 4 or 2 dims, forward
//! substitution per detection, sum of squares in index order). `R` is the model's
//! measurement noise without NSA scaling, as in the official code.

use super::TrackBatch;
use super::kalman::{cholesky4, forward_solve4, innovation_cov};

/// 0.95 quantiles of the chi-square distribution for 1..=9 degrees of freedom:
/// `CHI2INV95[dof - 1]` (DeepSORT `chi2inv95`). Use index 3 for 4 dims, 1 for 2 dims.
pub const CHI2INV95: [f32; 9] = [
    3.8415, 5.9915, 7.8147, 9.4877, 11.070, 12.592, 14.067, 15.507, 16.919,
];

/// Chi-square 0.95 quantile for `dof` degrees of freedom (`1..=9`), `None` otherwise.
pub fn chi2inv95(dof: usize) -> Option<f32> {
    dof.checked_sub(1).and_then(|i| CHI2INV95.get(i).copied())
}

impl TrackBatch {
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
        let (Some(mean), Some(cov)) = (self.means.get(i), self.covs.get(i)) else {
            return vec![f32::INFINITY; dets_tlwh.len()];
        };
        let n = if only_position { 2 } else { 4 };
        let s = innovation_cov(cov, self.model.measurement_noise(mean, 0.0));
        let l = cholesky4(&s, n);
        dets_tlwh
            .iter()
            .map(|&det| {
                let z = self.model.measurement(det);
                let mut d = [0.0f32; 4];
                for j in 0..n {
                    d[j] = z[j] - mean[j];
                }
                let y = forward_solve4(&l, d, n);
                let mut sq = 0.0f32;
                for v in &y[..n] {
                    sq += v * v;
                }
                if sq.is_finite() { sq } else { f32::INFINITY }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::MotionModel;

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
