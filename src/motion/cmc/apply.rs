//! Camera-motion compensation of track states, following the `camera_update` step of
//! Du 2023 (StrongSORT), which warps Kalman means with a per-frame ECC matrix.
//!
//! The top-left and bottom-right corners of the current box are mapped with the first two
//! rows of the 3x3 warp (no perspective divide, as in the official code; exact for affine
//! warps), and `mean[:4]` is rebuilt from the warped corners. Velocities and covariance are
//! unchanged.

use glam::Mat3;

use crate::geometry::{tlwh_to_xyxy, xyxy_to_tlwh, xyxy_to_xysr};
use crate::motion::{MotionModel, TrackBatch};

/// Map `(x, y, 1)` with rows 0 and 1 of `warp` (in the official code's operation order).
fn warp_point(warp: &Mat3, x: f32, y: f32) -> (f32, f32) {
    let (c0, c1, c2) = (warp.x_axis, warp.y_axis, warp.z_axis);
    (c0.x * x + c1.x * y + c2.x, c0.y * x + c1.y * y + c2.y)
}

/// The `xyxy` box of `tlwh` with its top-left and bottom-right corners mapped by `warp`.
fn warp_corners(warp: &Mat3, tlwh: [f32; 4]) -> [f32; 4] {
    let b = tlwh_to_xyxy(tlwh);
    let (x1, y1) = warp_point(warp, b[0], b[1]);
    let (x2, y2) = warp_point(warp, b[2], b[3]);
    [x1, y1, x2, y2]
}

/// A `tlwh` box with both corners mapped by `warp` (the corner mapping of [`apply_warp`]),
/// for boxes kept outside the Kalman state (e.g. OC-SORT's observations); `None` when the
/// result is not finite.
pub fn warp_tlwh(warp: &Mat3, tlwh: [f32; 4]) -> Option<[f32; 4]> {
    let b = xyxy_to_tlwh(warp_corners(warp, tlwh));
    b.iter().all(|v| v.is_finite()).then_some(b)
}

/// StrongSORT `get_matrix`: `warp` if its Frobenius distance to the identity is below
/// `max_dist` (official: `100`) and all entries are finite, otherwise the identity.
pub fn warp_or_identity(warp: &Mat3, max_dist: f32) -> Mat3 {
    let rows = warp.transpose().to_cols_array_2d();
    let mut d2 = 0.0f32;
    for (r, row) in rows.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            let e = v - if r == c { 1.0 } else { 0.0 };
            d2 += e * e;
        }
    }
    if d2.sqrt() < max_dist {
        *warp
    } else {
        Mat3::IDENTITY
    }
}

/// Warp slot `i`'s current box by `warp` and rebuild `mean[:4]`: `[cx, cy, w/h, h]` for
/// xyah (aspect `0` when the warped height is not positive), `[cx, cy, w*h, w/h]` for
/// xysr. Does nothing for an out-of-range `i` or when the result would not be finite.
pub fn apply_warp(batch: &mut TrackBatch, i: usize, warp: &Mat3) {
    if i >= batch.len() {
        return;
    }
    let [x1, y1, x2, y2] = warp_corners(warp, batch.tlwh(i));
    let (w, h) = (x2 - x1, y2 - y1);
    let state = match batch.model() {
        MotionModel::Xyah(_) => {
            let a = if h > 0.0 { w / h } else { 0.0 };
            [x1 + w / 2.0, y1 + h / 2.0, a, h]
        }
        MotionModel::Xysr => xyxy_to_xysr([x1, y1, x2, y2]),
    };
    if state.iter().all(|v| v.is_finite()) {
        batch.mean_mut(i)[..4].copy_from_slice(&state);
    }
}

/// [`apply_warp`] on every track of the batch.
pub fn apply_warp_all(batch: &mut TrackBatch, warp: &Mat3) {
    for i in 0..batch.len() {
        apply_warp(batch, i, warp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::warps::warp_from_rows;

    const SHIFT: Mat3 = Mat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 5.0, -3.0, 1.0]);

    #[test]
    fn translation_moves_box_and_keeps_velocity() {
        for model in [MotionModel::Xyah(Default::default()), MotionModel::Xysr] {
            let mut b = TrackBatch::new(model);
            b.push([10.0, 20.0, 30.0, 60.0]);
            b.mean_mut(0)[4] = 2.0;
            apply_warp(&mut b, 0, &SHIFT);
            let t = b.tlwh(0);
            for (v, e) in t.iter().zip([15.0, 17.0, 30.0, 60.0]) {
                assert!((v - e).abs() < 1e-4, "{t:?}");
            }
            assert_eq!(b.mean(0)[4], 2.0);
        }
    }

    #[test]
    fn scaling_matches_hand_computation() {
        let mut b = TrackBatch::new(MotionModel::Xyah(Default::default()));
        b.push([10.0, 20.0, 30.0, 60.0]);
        let s = warp_from_rows([[2.0, 0.0, 1.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]]);
        apply_warp_all(&mut b, &s);
        // corners (10,20),(40,80) -> (21,10),(81,40): w 60, h 30
        let m = b.mean(0);
        assert_eq!(m[..4], [51.0, 25.0, 2.0, 30.0]);
    }

    #[test]
    fn degenerate_warps_are_harmless() {
        let mut b = TrackBatch::new(MotionModel::Xyah(Default::default()));
        b.push([10.0, 20.0, 30.0, 60.0]);
        let before = *b.mean(0);
        apply_warp(&mut b, 0, &Mat3::NAN);
        assert_eq!(*b.mean(0), before);
        apply_warp(&mut b, 7, &SHIFT);
        assert_eq!(*b.mean(0), before);
        // Every corner to the origin: a box of no height, its aspect 0.
        apply_warp(&mut b, 0, &Mat3::ZERO);
        assert_eq!(b.mean(0)[..4], [0.0; 4]);
        assert_eq!(b.mean(0)[4..], before[4..]);
        assert_eq!(
            warp_or_identity(&Mat3::from_cols_array(&[1e3; 9]), 100.0),
            Mat3::IDENTITY
        );
        assert_eq!(warp_or_identity(&Mat3::NAN, 100.0), Mat3::IDENTITY);
        assert_eq!(warp_or_identity(&SHIFT, 100.0), SHIFT);
    }

    #[test]
    fn an_affine_warp_matches_hand_computation() {
        // Corners (10, 20) and (40, 80) to (22, 21.5) and (82, 89): w 60, h 67.5.
        let w = warp_from_rows([[1.0, 0.5, 2.0], [0.25, 1.0, -1.0], [0.0, 0.0, 1.0]]);
        for (model, want) in [
            (
                MotionModel::Xyah(Default::default()),
                [52.0, 55.25, 60.0 / 67.5, 67.5],
            ),
            (MotionModel::Xysr, [52.0, 55.25, 4050.0, 60.0 / 67.5]),
        ] {
            let mut b = TrackBatch::new(model);
            b.push([10.0, 20.0, 30.0, 60.0]);
            apply_warp(&mut b, 0, &w);
            for (v, e) in b.mean(0)[..4].iter().zip(want) {
                assert!((v - e).abs() <= 1e-5 * e.abs().max(1.0), "{:?}", b.mean(0));
            }
        }
        let t = warp_tlwh(&w, [10.0, 20.0, 30.0, 60.0]).unwrap();
        assert_eq!(t, [22.0, 21.5, 60.0, 67.5]);
        assert_eq!(warp_tlwh(&Mat3::NAN, [10.0, 20.0, 30.0, 60.0]), None);
    }

    #[test]
    fn warps_at_the_distance_limit_are_ignored() {
        // Frobenius distances to the identity: 5 for the shift, sqrt(2) for the scale.
        let shift = Mat3::from_translation(glam::vec2(3.0, 4.0));
        assert_eq!(warp_or_identity(&shift, 5.0), Mat3::IDENTITY);
        assert_eq!(warp_or_identity(&shift, 5.001), shift);
        let scale = Mat3::from_diagonal(glam::vec3(2.0, 2.0, 1.0));
        assert_eq!(warp_or_identity(&scale, 1.414), Mat3::IDENTITY);
        assert_eq!(warp_or_identity(&scale, 1.4143), scale);
    }
}
