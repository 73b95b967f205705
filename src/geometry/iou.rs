//! Overlap measures on `xyxy` boxes: IoU (Bewley 2016 SORT; Zhang 2022 ByteTrack), GIoU
//! (Rezatofighi 2019) and DIoU (Zheng 2020), plus the batched IoU matrix used for
//! association.
//!
//! `plus_one` reproduces the `cython_bbox.bbox_overlaps` convention used by the official
//! ByteTrack code: widths and heights are `x2 - x1 + 1`, `y2 - y1 + 1`.
//!
//! Guards (never NaN): an empty intersection counts as area `0`; a non-positive union, or a non-finite
//! ratio all give IoU `0`; negative extents count as zero area. Results are clamped to
//! `[0, 1]`. Operation order per pair (mirrored by the WGSL kernel): intersection
//! width, height, product; each area; `union = area_a + area_b - inter`; `inter / union`.

/// Intersection area of two `xyxy` boxes, `pad` added to every extent.
fn intersection(a: [f32; 4], b: [f32; 4], pad: f32) -> f32 {
    let iw = a[2].min(b[2]) - a[0].max(b[0]) + pad;
    let ih = a[3].min(b[3]) - a[1].max(b[1]) + pad;
    if iw > 0.0 && ih > 0.0 { iw * ih } else { 0.0 }
}

/// True when the intersection of two `xyxy` boxes, `pad` added to every extent, is positive:
/// the pairs whose IoU can be non-zero (the candidates of sparse association).
pub(crate) fn intersects(a: [f32; 4], b: [f32; 4], pad: f32) -> bool {
    intersection(a, b, pad) > 0.0
}

/// Area of an `xyxy` box, `pad` added to every extent; negative extents count as zero.
fn area(a: [f32; 4], pad: f32) -> f32 {
    (a[2] - a[0] + pad).max(0.0) * (a[3] - a[1] + pad).max(0.0)
}

/// Intersection and union areas of two `xyxy` boxes, `pad` added to every extent.
fn inter_union(a: [f32; 4], b: [f32; 4], pad: f32) -> (f32, f32) {
    let inter = intersection(a, b, pad);
    (inter, area(a, pad) + area(b, pad) - inter)
}

/// `inter / union`, `0` when the union is not positive or the ratio is not finite.
fn ratio(inter: f32, union: f32) -> f32 {
    if union.is_nan() || union <= 0.0 {
        return 0.0;
    }
    let v = inter / union;
    if v >= 0.0 { v.min(1.0) } else { 0.0 }
}

/// Intersection over union of two `xyxy` boxes (continuous convention), in `[0, 1]`.
pub fn iou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let (i, u) = inter_union(a, b, 0.0);
    ratio(i, u)
}

/// IoU with the `cython_bbox` "+1 pixel" convention (official ByteTrack), in `[0, 1]`.
pub fn iou_plus_one(a: [f32; 4], b: [f32; 4]) -> f32 {
    let (i, u) = inter_union(a, b, 1.0);
    ratio(i, u)
}

/// Area of the smallest axis-aligned box enclosing both boxes, and its squared diagonal.
fn enclosing(a: [f32; 4], b: [f32; 4]) -> (f32, f32) {
    let cw = a[2].max(b[2]) - a[0].min(b[0]);
    let ch = a[3].max(b[3]) - a[1].min(b[1]);
    (cw.max(0.0) * ch.max(0.0), cw * cw + ch * ch)
}

/// Generalised IoU: `iou - (C - U) / C` with `C` the enclosing-box area, in `[-1, 1]`.
/// When `C <= 0` (all-degenerate input) the penalty is `0`.
pub fn giou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let (i, u) = inter_union(a, b, 0.0);
    let (c, _) = enclosing(a, b);
    let penalty = if c > 0.0 { (c - u) / c } else { 0.0 };
    let v = ratio(i, u) - penalty;
    if v.is_finite() {
        v.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

/// Distance IoU: `iou - rho^2 / c^2`, `rho` the centre distance and `c` the enclosing-box
/// diagonal, in `[-1, 1]`. When `c^2 <= 0` the penalty is `0`.
pub fn diou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let (_, c2) = enclosing(a, b);
    let dx = (a[0] + a[2]) / 2.0 - (b[0] + b[2]) / 2.0;
    let dy = (a[1] + a[3]) / 2.0 - (b[1] + b[3]) / 2.0;
    let penalty = if c2 > 0.0 {
        (dx * dx + dy * dy) / c2
    } else {
        0.0
    };
    let v = iou(a, b) - penalty;
    if v.is_finite() {
        v.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

/// IoU of every box in `a` against every box in `b` (`xyxy`), row-major `a.len() x b.len()`.
/// `plus_one` selects the `cython_bbox` convention used by official ByteTrack.
pub fn iou_matrix(a: &[[f32; 4]], b: &[[f32; 4]], plus_one: bool) -> Vec<f32> {
    let pad = if plus_one { 1.0 } else { 0.0 };
    let areas_b: Vec<f32> = b.iter().map(|&rb| area(rb, pad)).collect();
    let mut out = Vec::with_capacity(a.len() * b.len());
    for &ra in a {
        let area_a = area(ra, pad);
        for (&rb, &area_b) in b.iter().zip(&areas_b) {
            // The operations of `inter_union`, with the areas computed once per box.
            let inter = intersection(ra, rb, pad);
            out.push(ratio(inter, area_a + area_b - inter));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        let a = [0.0, 0.0, 10.0, 10.0];
        let b = [5.0, 5.0, 15.0, 15.0];
        assert!((iou(a, b) - 25.0 / 175.0).abs() < 1e-6);
        assert_eq!(iou(a, a), 1.0);
        assert_eq!(iou(a, [20.0, 20.0, 30.0, 30.0]), 0.0);
        // cython_bbox: 6*6 / (121 + 121 - 36)
        assert!((iou_plus_one(a, b) - 36.0 / 206.0).abs() < 1e-6);
        // GIoU: enclosing 225, union 175.
        assert!((giou(a, b) - (25.0 / 175.0 - 50.0 / 225.0)).abs() < 1e-6);
        // DIoU: centres (5,5) and (10,10), enclosing diagonal^2 = 450.
        assert!((diou(a, b) - (25.0 / 175.0 - 50.0 / 450.0)).abs() < 1e-6);
        assert!((giou(a, [20.0, 0.0, 30.0, 10.0]) - (-(300.0 - 200.0) / 300.0)).abs() < 1e-6);
    }

    #[test]
    fn degenerate_boxes_give_zero() {
        let z = [3.0, 3.0, 3.0, 3.0];
        assert_eq!(iou(z, z), 0.0);
        assert_eq!(giou(z, z), 0.0);
        assert_eq!(diou(z, z), 0.0);
        let v = iou([0.0, 0.0, f32::NAN, 1.0], [0.0, 0.0, 1.0, 1.0]);
        assert!((0.0..=1.0).contains(&v));
        assert_eq!(
            iou(
                [0.0, 0.0, f32::INFINITY, 1.0],
                [0.0, 0.0, f32::INFINITY, 1.0]
            ),
            0.0
        );
        assert_eq!(iou([f32::NAN; 4], [0.0, 0.0, 1.0, 1.0]), 0.0);
        assert!(iou_matrix(&[], &[z], true).is_empty());
    }

    #[test]
    fn matrix_layout_is_row_major() {
        let a = [[0.0, 0.0, 10.0, 10.0], [100.0, 100.0, 110.0, 110.0]];
        let b = [
            [100.0, 100.0, 110.0, 110.0],
            [0.0, 0.0, 10.0, 10.0],
            [0.0, 0.0, 5.0, 10.0],
        ];
        let m = iou_matrix(&a, &b, false);
        assert_eq!(m, vec![0.0, 1.0, 0.5, 1.0, 0.0, 0.0]);
        let p = iou_matrix(&a, &b, true);
        assert!((p[2] - 66.0 / 121.0).abs() < 1e-6);
    }

    fn arb_box() -> impl Strategy<Value = [f32; 4]> {
        (-100f32..100.0, -100f32..100.0, -5f32..100.0, -5f32..100.0)
            .prop_map(|(x, y, w, h)| [x, y, x + w, y + h])
    }

    proptest! {
        #[test]
        fn iou_in_unit_interval_and_symmetric(a in arb_box(), b in arb_box()) {
            for v in [iou(a, b), iou_plus_one(a, b)] {
                prop_assert!((0.0..=1.0).contains(&v));
            }
            prop_assert_eq!(iou(a, b), iou(b, a));
            prop_assert_eq!(iou_plus_one(a, b), iou_plus_one(b, a));
            prop_assert!((-1.0..=1.0).contains(&giou(a, b)));
            prop_assert!((-1.0..=1.0).contains(&diou(a, b)));
            prop_assert!((giou(a, b) - giou(b, a)).abs() < 1e-6);
            prop_assert!((diou(a, b) - diou(b, a)).abs() < 1e-6);
            prop_assert!(giou(a, b) <= iou(a, b) + 1e-6);
        }
    }
}
