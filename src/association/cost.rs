//! Cost matrices for association, row-major `tracks x detections` `f32`.
//!
//! * IoU cost (Bewley 2016 SORT) and score fusion (Zhang 2022 ByteTrack `fuse_score`).
//! * Cosine appearance distance and Mahalanobis gating (Wojke 2017 DeepSORT
//!   `gate_cost_matrix`), and the appearance/motion blend of Du 2023 (StrongSORT).
//!
//! Shapes are implied by slice lengths; mismatched lengths never panic: only the
//! overlapping part is processed.

use crate::geometry::{iou, iou_matrix, iou_plus_one, overlapping_map};

/// `1 - IoU` for every track/detection pair (`xyxy`), row-major. `plus_one` selects the
/// `cython_bbox` convention of official ByteTrack.
pub fn iou_cost(tracks_xyxy: &[[f32; 4]], dets_xyxy: &[[f32; 4]], plus_one: bool) -> Vec<f32> {
    let mut m = iou_matrix(tracks_xyxy, dets_xyxy, plus_one);
    for v in &mut m {
        *v = 1.0 - *v;
    }
    m
}

/// `(a, b, IoU)` for the pairs of `xyxy` boxes with a positive IoU only, sorted by `a` then
/// `b`, the same `f32` values as [`iou_matrix`] (`plus_one`: the `cython_bbox` convention).
pub fn iou_pairs(a_xyxy: &[[f32; 4]], b_xyxy: &[[f32; 4]], plus_one: bool) -> Vec<(u32, u32, f32)> {
    let (pad, f) = if plus_one {
        (1.0, iou_plus_one as fn([f32; 4], [f32; 4]) -> f32)
    } else {
        (0.0, iou as fn([f32; 4], [f32; 4]) -> f32)
    };
    overlapping_map(a_xyxy, b_xyxy, pad, |i, j| {
        let v = f(a_xyxy[i as usize], b_xyxy[j as usize]);
        (v > 0.0).then_some((i, j, v))
    })
}

/// The sparse twin of [`iou_cost`]: `(track, detection, 1 - IoU)` for the pairs with a
/// positive IoU only (every other pair costs exactly 1), sorted by track then detection, the
/// same `f32` values as the dense matrix.
pub fn iou_cost_pairs(
    tracks_xyxy: &[[f32; 4]],
    dets_xyxy: &[[f32; 4]],
    plus_one: bool,
) -> Vec<(u32, u32, f32)> {
    let mut pairs = iou_pairs(tracks_xyxy, dets_xyxy, plus_one);
    for p in &mut pairs {
        p.2 = 1.0 - p.2;
    }
    pairs
}

/// ByteTrack `fuse_score`: `cost = 1 - (1 - cost) * score[col]` for a row-major matrix
/// with `cols` columns. Does nothing when `cols == 0`.
pub fn fuse_score(cost: &mut [f32], cols: usize, det_scores: &[f32]) {
    if cols == 0 {
        return;
    }
    for row in cost.chunks_mut(cols) {
        for (c, &s) in row.iter_mut().zip(det_scores) {
            *c = fused(*c, s);
        }
    }
}

/// One entry of [`fuse_score`]: `1 - (1 - cost) * score`.
pub fn fused(cost: f32, score: f32) -> f32 {
    1.0 - (1.0 - cost) * score
}

/// Scale every `dim`-long row to unit L2 norm in place, the squared norm summed as [`dot`]
/// sums (`shaders/norm_common.wgsl`, shared by the L2 and EMA kernels, repeats it exactly).
/// All-zero (or non-finite norm) rows are left unchanged. A trailing partial row is ignored.
pub fn l2_normalize(rows: &mut [f32], dim: usize) {
    if dim == 0 {
        return;
    }
    for row in rows.chunks_exact_mut(dim) {
        let n = dot(row, row).sqrt();
        if n > 0.0 && n.is_finite() {
            for v in row.iter_mut() {
                *v /= n;
            }
        }
    }
}

/// StrongSORT's EMA step on one embedding row (Du et al. 2023): `e = alpha * e + (1 - alpha) *
/// new`, then [`l2_normalize`]d. The CPU backend's `ema_update` and the galleries' in-place
/// update both use it, so they give the same bits.
pub fn ema_blend(e: &mut [f32], new: &[f32], alpha: f32) {
    let beta = 1.0 - alpha;
    for (x, y) in e.iter_mut().zip(new) {
        *x = alpha * *x + beta * y;
    }
    let dim = e.len();
    l2_normalize(e, dim);
}

/// Cosine distance `1 - a_i . b_j` between the `dim`-long rows of `a` and `b` (DeepSORT
/// `_cosine_distance` with normalised data; normalise with [`l2_normalize`] first).
/// Row-major `rows(a) x rows(b)`; empty when `dim == 0`.
pub fn cosine_distance(a: &[f32], b: &[f32], dim: usize) -> Vec<f32> {
    if dim == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity((a.len() / dim) * (b.len() / dim));
    for ra in a.chunks_exact(dim) {
        for rb in b.chunks_exact(dim) {
            out.push(1.0 - dot(ra, rb));
        }
    }
    out
}

/// Lanes of [`dot`]'s partial sums.
pub const DOT_LANES: usize = 8;

/// The dot product of `a` and `b` (the shorter length) in a fixed order that the compiler can
/// vectorise and `shaders/cosine.wgsl` (and the norms of `norm_common.wgsl`) repeat
/// exactly: lane `l` sums the products at `k = l mod 8` over the whole blocks of 8, the lanes are combined as
/// `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`, then the leftover products are added
/// in index order.
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let whole = n / DOT_LANES * DOT_LANES;
    let mut acc = [0.0f32; DOT_LANES];
    for (ca, cb) in a[..whole]
        .chunks_exact(DOT_LANES)
        .zip(b[..whole].chunks_exact(DOT_LANES))
    {
        for l in 0..DOT_LANES {
            acc[l] += ca[l] * cb[l];
        }
    }
    let s = [
        acc[0] + acc[4],
        acc[1] + acc[5],
        acc[2] + acc[6],
        acc[3] + acc[7],
    ];
    let mut d = (s[0] + s[2]) + (s[1] + s[3]);
    for k in whole..n {
        d += a[k] * b[k];
    }
    d
}

/// DeepSORT `gate_cost_matrix` for one track: in row `row` of a matrix with `cols`
/// columns, entries whose gating distance exceeds `threshold` become `inf`.
/// NaN gating distances are gated too.
pub fn gate_cost(
    cost: &mut [f32],
    cols: usize,
    row: usize,
    gating: &[f32],
    threshold: f32,
    inf: f32,
) {
    let Some(start) = row.checked_mul(cols) else {
        return;
    };
    let Some(r) = cost.get_mut(start..start.saturating_add(cols).min(cost.len())) else {
        return;
    };
    for (c, &g) in r.iter_mut().zip(gating) {
        *c = gated(*c, g, threshold, inf);
    }
}

/// One entry of [`gate_cost`]: `inf` when the gating distance `g` exceeds `threshold` or is
/// NaN, else `cost`.
pub fn gated(cost: f32, g: f32, threshold: f32, inf: f32) -> f32 {
    if within_gate(g, threshold) { cost } else { inf }
}

/// Whether the gating distance `g` passes the gate: at most `threshold` (the official code
/// gates `> threshold`; a NaN distance is gated too).
pub fn within_gate(g: f32, threshold: f32) -> bool {
    g <= threshold
}

/// StrongSORT motion fusion for one cost row: `cost = lambda * app + (1 - lambda) * maha`,
/// then entries whose gating distance exceeds `threshold` (or is NaN) are set to `inf`
/// (official: `lambda = 0.98`). The official code blends after gating, which leaves gated
/// entries at `lambda * inf + (1 - lambda) * maha`; both exceed any matching threshold,
/// so the assignment is the same.
pub fn fuse_motion(appearance: &mut [f32], gating: &[f32], lambda: f32, threshold: f32, inf: f32) {
    for (c, &g) in appearance.iter_mut().zip(gating) {
        *c = fused_motion(*c, g, lambda, threshold, inf);
    }
}

/// One entry of [`fuse_motion`].
pub fn fused_motion(appearance: f32, g: f32, lambda: f32, threshold: f32, inf: f32) -> f32 {
    if within_gate(g, threshold) {
        lambda * appearance + (1.0 - lambda) * g
    } else {
        inf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_cost_and_fuse_score() {
        let t = [[0.0, 0.0, 10.0, 10.0]];
        let d = [
            [0.0, 0.0, 10.0, 10.0],
            [0.0, 0.0, 5.0, 10.0],
            [50.0, 50.0, 60.0, 60.0],
        ];
        let mut c = iou_cost(&t, &d, false);
        assert_eq!(c, vec![0.0, 0.5, 1.0]);
        fuse_score(&mut c, 3, &[0.5, 0.8, 0.9]);
        assert_eq!(c, vec![0.5, 0.6, 1.0]);
        // No columns: unchanged. Fewer scores than columns: only the scored column changes,
        // 1 - (1 - 0.5) * 0.5 = 0.75.
        fuse_score(&mut c, 0, &[]);
        assert_eq!(c, vec![0.5, 0.6, 1.0]);
        fuse_score(&mut c, 3, &[0.5]);
        assert_eq!(c, vec![0.75, 0.6, 1.0]);
        // A trailing partial row is fused too (chunks of `cols`): 1 - (1 - 0.6) * 0.5 = 0.8.
        let mut partial = vec![0.5, 0.5, 0.6];
        fuse_score(&mut partial, 2, &[0.5, 1.0]);
        assert_eq!(partial, vec![0.75, 0.5, 0.8]);
        assert!(iou_cost(&[], &d, false).is_empty());
        assert!(iou_cost(&t, &[], true).is_empty());
    }

    #[test]
    fn iou_pairs_keep_the_overlapping_pairs_with_the_matrix_values() {
        let t = [[0.0, 0.0, 10.0, 10.0], [100.0, 100.0, 110.0, 110.0]];
        // The last detection touches the first track's right edge: IoU 0 with continuous
        // extents, 11 / 231 with cython_bbox's extra pixel.
        let d = [
            [100.0, 100.0, 110.0, 110.0],
            [0.0, 0.0, 10.0, 10.0],
            [0.0, 0.0, 5.0, 10.0],
            [10.0, 0.0, 20.0, 10.0],
        ];
        assert_eq!(
            iou_pairs(&t, &d, false),
            vec![(0, 1, 1.0), (0, 2, 0.5), (1, 0, 1.0)]
        );
        assert_eq!(
            iou_cost_pairs(&t, &d, false),
            vec![(0, 1, 0.0), (0, 2, 0.5), (1, 0, 0.0)]
        );
        let plus = iou_pairs(&t, &d, true);
        let ij: Vec<(u32, u32)> = plus.iter().map(|p| (p.0, p.1)).collect();
        assert_eq!(ij, vec![(0, 1), (0, 2), (0, 3), (1, 0)]);
        // The same bits as the dense matrix, pair for pair (66 / 121 and 11 / 231 here).
        let dense = iou_matrix(&t, &d, true);
        for &(i, j, v) in &plus {
            assert_eq!(v.to_bits(), dense[i as usize * 4 + j as usize].to_bits());
        }
        assert!((plus[1].2 - 66.0 / 121.0).abs() < 1e-7);
        assert!((plus[2].2 - 11.0 / 231.0).abs() < 1e-7);
        let cost = iou_cost_pairs(&t, &d, true);
        assert_eq!(cost[2], (0, 3, 1.0 - plus[2].2));
        // A track so wide that its area overflows overlaps the first detection, but its IoU
        // rounds to 0: no pair.
        assert!(iou_pairs(&[[0.0, 0.0, 3e38, 10.0]], &d[1..2], false).is_empty());
        assert!(iou_pairs(&[], &d, true).is_empty());
        assert!(iou_cost_pairs(&t, &[], false).is_empty());
    }

    #[test]
    fn cosine_of_normalised_rows() {
        let mut a = vec![3.0, 4.0, 0.0, 0.0];
        l2_normalize(&mut a, 2);
        assert_eq!(a, vec![0.6, 0.8, 0.0, 0.0]);
        let b = vec![1.0, 0.0, 0.0, 1.0, 0.6, 0.8];
        let d = cosine_distance(&a, &b, 2);
        assert_eq!(d.len(), 6);
        let e = [0.4, 0.2, 0.0, 1.0, 1.0, 1.0];
        for (x, y) in d.iter().zip(e) {
            assert!((x - y).abs() < 1e-6);
        }
        assert!(cosine_distance(&a, &b, 0).is_empty());
        // dim 0 and a trailing partial row leave the data as it is; a zero row stays zero.
        l2_normalize(&mut a, 0);
        assert_eq!(a, vec![0.6, 0.8, 0.0, 0.0]);
        let mut tail = vec![0.0, 0.0, 3.0];
        l2_normalize(&mut tail, 2);
        assert_eq!(tail, vec![0.0, 0.0, 3.0]);
        // Partial rows of `b` are ignored: 2 x 1 distances.
        assert_eq!(cosine_distance(&a, &[1.0, 0.0, 5.0], 2).len(), 2);
    }

    #[test]
    fn dot_is_a_dot_product_for_every_length() {
        for n in 0..40 {
            let a: Vec<f32> = (0..n).map(|k| ((k * 7 % 11) as f32 - 5.0) * 0.1).collect();
            let b: Vec<f32> = (0..n).map(|k| ((k * 3 % 13) as f32 - 6.0) * 0.3).collect();
            let want: f64 = a
                .iter()
                .zip(&b)
                .map(|(x, y)| f64::from(*x) * f64::from(*y))
                .sum();
            assert!((f64::from(dot(&a, &b)) - want).abs() < 1e-5, "n = {n}");
        }
        // Lanes are combined in the documented order: with these magnitudes a sequential sum
        // would lose the 1.0 of lane 1 against lane 0's 1e8 before lane 4 cancels it.
        let mut a = vec![0.0f32; 8];
        a[0] = 1e8;
        a[1] = 1.0;
        a[4] = -1e8;
        assert_eq!(dot(&a, &[1.0; 8]), 1.0);
        assert_eq!(dot(&a, &[1.0; 3]), 1e8 + 1.0); // shorter: all tail, in order
    }

    #[test]
    fn gating_and_fusion() {
        let mut c = vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        gate_cost(&mut c, 3, 1, &[1.0, 20.0, f32::NAN], 9.4877, 1e5);
        assert_eq!(c, vec![0.1, 0.2, 0.3, 0.4, 1e5, 1e5]);
        // A row past the end, or one whose offset overflows, changes nothing.
        gate_cost(&mut c, 3, 5, &[100.0; 3], 1.0, 1e5);
        gate_cost(&mut c, usize::MAX, 2, &[100.0; 3], 1.0, 1e5);
        assert_eq!(c, vec![0.1, 0.2, 0.3, 0.4, 1e5, 1e5]);
        // A short gating row gates only its own entries; at the threshold is not gated.
        gate_cost(&mut c, 3, 0, &[9.4877, 9.5], 9.4877, 1e5);
        assert_eq!(c, vec![0.1, 1e5, 0.3, 0.4, 1e5, 1e5]);
        let mut row = vec![0.2, 0.3];
        fuse_motion(&mut row, &[5.0, 10.0], 0.98, 9.4877, 1e5);
        assert!((row[0] - (0.98 * 0.2 + 0.02 * 5.0)).abs() < 1e-6);
        assert_eq!(row[1], 1e5);
        // NaN gating distances are gated by fusion too (`g <= threshold` is false).
        assert_eq!(fused_motion(0.2, f32::NAN, 0.98, 9.4877, 1e5), 1e5);
        // 0.98 * 0.5 + 0.02 * 9.4877 = 0.49 + 0.189754 = 0.679754: at the threshold, kept.
        assert!((fused_motion(0.5, 9.4877, 0.98, 9.4877, 1e5) - 0.679_754).abs() < 1e-6);
    }
}
