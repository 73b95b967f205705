//! Conversions between the four box forms used by SORT-family trackers.
//!
//! * `tlwh` `[x, y, w, h]`: top-left corner, width, height (MOTChallenge files).
//! * `xyxy` `[x1, y1, x2, y2]`: top-left and bottom-right corners.
//! * `xyah` `[cx, cy, w/h, h]`: the DeepSORT / ByteTrack / StrongSORT measurement
//!   (Wojke 2017; Zhang 2022; Du 2023).
//! * `xysr` `[cx, cy, w*h, w/h]`: the SORT / OC-SORT measurement (Bewley 2016; Cao 2023).
//!
//! Degenerate inputs never yield NaN: an aspect ratio `w/h` with `h <= 0` is defined as
//! `0`, and an `xysr` box with `s * r <= 0` maps to a zero-size box at its centre.

/// `[x, y, w, h]` to `[x1, y1, x2, y2]`.
pub fn tlwh_to_xyxy(b: [f32; 4]) -> [f32; 4] {
    [b[0], b[1], b[0] + b[2], b[1] + b[3]]
}

/// `[x1, y1, x2, y2]` to `[x, y, w, h]`.
pub fn xyxy_to_tlwh(b: [f32; 4]) -> [f32; 4] {
    [b[0], b[1], b[2] - b[0], b[3] - b[1]]
}

/// Aspect ratio `w / h`, defined as `0` when `h <= 0` (or NaN) so it never produces NaN/inf.
fn aspect(w: f32, h: f32) -> f32 {
    if h > 0.0 { w / h } else { 0.0 }
}

/// `[x, y, w, h]` to `[cx, cy, w/h, h]` (aspect ratio `0` when `h <= 0`).
pub fn tlwh_to_xyah(b: [f32; 4]) -> [f32; 4] {
    [
        b[0] + b[2] / 2.0,
        b[1] + b[3] / 2.0,
        aspect(b[2], b[3]),
        b[3],
    ]
}

/// `[cx, cy, w/h, h]` to `[x, y, w, h]` with `w = a * h`.
pub fn xyah_to_tlwh(b: [f32; 4]) -> [f32; 4] {
    let w = b[2] * b[3];
    [b[0] - w / 2.0, b[1] - b[3] / 2.0, w, b[3]]
}

/// `[x1, y1, x2, y2]` to `[cx, cy, w*h, w/h]` (SORT `convert_bbox_to_z`; `r = 0` when `h <= 0`).
pub fn xyxy_to_xysr(b: [f32; 4]) -> [f32; 4] {
    let w = b[2] - b[0];
    let h = b[3] - b[1];
    [b[0] + w / 2.0, b[1] + h / 2.0, w * h, aspect(w, h)]
}

/// `[cx, cy, s, r]` to `[x1, y1, x2, y2]` with `w = sqrt(s * r)`, `h = s / w`
/// (SORT `convert_x_to_bbox`). When `s * r <= 0` (or NaN) the box has zero size.
pub fn xysr_to_xyxy(b: [f32; 4]) -> [f32; 4] {
    let sr = b[2] * b[3];
    let (w, h) = if sr > 0.0 {
        let w = sr.sqrt();
        (w, b[2] / w)
    } else {
        (0.0, 0.0)
    };
    [
        b[0] - w / 2.0,
        b[1] - h / 2.0,
        b[0] + w / 2.0,
        b[1] + h / 2.0,
    ]
}

/// `[x, y, w, h]` to `[cx, cy, w*h, w/h]`, via `xyxy` exactly as SORT does.
pub fn tlwh_to_xysr(b: [f32; 4]) -> [f32; 4] {
    xyxy_to_xysr(tlwh_to_xyxy(b))
}

/// `[cx, cy, s, r]` to `[x, y, w, h]`, via `xyxy`.
pub fn xysr_to_tlwh(b: [f32; 4]) -> [f32; 4] {
    xyxy_to_tlwh(xysr_to_xyxy(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: [f32; 4], b: [f32; 4], tol: f32) -> bool {
        a.iter()
            .zip(b.iter())
            .all(|(x, y)| (x - y).abs() <= tol * (1.0 + x.abs().max(y.abs())))
    }

    #[test]
    fn known_values() {
        let t = [10.0, 20.0, 30.0, 60.0];
        assert_eq!(tlwh_to_xyxy(t), [10.0, 20.0, 40.0, 80.0]);
        assert_eq!(xyxy_to_tlwh([10.0, 20.0, 40.0, 80.0]), t);
        assert_eq!(tlwh_to_xyah(t), [25.0, 50.0, 0.5, 60.0]);
        assert_eq!(xyah_to_tlwh([25.0, 50.0, 0.5, 60.0]), t);
        assert_eq!(
            xyxy_to_xysr([10.0, 20.0, 40.0, 80.0]),
            [25.0, 50.0, 1800.0, 0.5]
        );
        assert_eq!(
            xysr_to_xyxy([25.0, 50.0, 1800.0, 0.5]),
            [10.0, 20.0, 40.0, 80.0]
        );
    }

    #[test]
    fn degenerate_inputs_do_not_produce_nan() {
        let a = tlwh_to_xyah([1.0, 2.0, 3.0, 0.0]);
        assert_eq!(a, [2.5, 2.0, 0.0, 0.0]);
        let s = xyxy_to_xysr([1.0, 1.0, 1.0, 1.0]);
        assert!(s.iter().all(|v| v.is_finite()));
        assert_eq!(xysr_to_xyxy([5.0, 6.0, -4.0, 1.0]), [5.0, 6.0, 5.0, 6.0]);
        assert_eq!(xysr_to_xyxy([5.0, 6.0, 4.0, 0.0]), [5.0, 6.0, 5.0, 6.0]);
        assert_eq!(xysr_to_xyxy([5.0, 6.0, f32::NAN, 1.0])[2], 5.0);
    }

    proptest! {
        #[test]
        fn tlwh_xyxy_round_trip(x in -1e3f32..1e3, y in -1e3f32..1e3, w in 0f32..1e3, h in 0f32..1e3) {
            let t = [x, y, w, h];
            prop_assert!(close(xyxy_to_tlwh(tlwh_to_xyxy(t)), t, 1e-4));
        }

        #[test]
        fn tlwh_xyah_round_trip(x in -1e3f32..1e3, y in -1e3f32..1e3, w in 0f32..1e3, h in 0.1f32..1e3) {
            let t = [x, y, w, h];
            prop_assert!(close(xyah_to_tlwh(tlwh_to_xyah(t)), t, 1e-4));
        }

        #[test]
        fn xyxy_xysr_round_trip(x in -1e3f32..1e3, y in -1e3f32..1e3, w in 0.1f32..1e3, h in 0.1f32..1e3) {
            let b = [x, y, x + w, y + h];
            prop_assert!(close(xysr_to_xyxy(xyxy_to_xysr(b)), b, 1e-4));
            prop_assert!(close(xysr_to_tlwh(tlwh_to_xysr([x, y, w, h])), [x, y, w, h], 1e-4));
        }
    }
}
