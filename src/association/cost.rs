//! Cost matrices for association, row-major `tracks x detections` `f32`.
//!
//! * IoU cost (Bewley 2016 SORT) and score fusion (Zhang 2022 ByteTrack `fuse_score`).
//! * Cosine appearance distance and Mahalanobis gating (Wojke 2017 DeepSORT
//!   `gate_cost_matrix`), and the appearance/motion blend of Du 2023 (StrongSORT).
//!
//! Shapes are implied by slice lengths; mismatched lengths never panic: only the
//! overlapping part is processed.

use crate::geometry::iou_matrix;

/// `1 - IoU` for every track/detection pair (`xyxy`), row-major. `plus_one` selects the
/// `cython_bbox` convention of official ByteTrack.
pub fn iou_cost(tracks_xyxy: &[[f32; 4]], dets_xyxy: &[[f32; 4]], plus_one: bool) -> Vec<f32> {
    let mut m = iou_matrix(tracks_xyxy, dets_xyxy, plus_one);
    for v in &mut m {
        *v = 1.0 - *v;
    }
    m
}

/// ByteTrack `fuse_score`: `cost = 1 - (1 - cost) * score[col]` for a row-major matrix
/// with `cols` columns. Does nothing when `cols == 0`.
pub fn fuse_score(cost: &mut [f32], cols: usize, det_scores: &[f32]) {
    if cols == 0 {
        return;
    }
    for row in cost.chunks_mut(cols) {
        for (c, s) in row.iter_mut().zip(det_scores) {
            *c = 1.0 - (1.0 - *c) * s;
        }
    }
}

/// Scale every `dim`-long row to unit L2 norm in place. All-zero (or non-finite norm)
/// rows are left unchanged. A trailing partial row is ignored.
pub fn l2_normalize(rows: &mut [f32], dim: usize) {
    if dim == 0 {
        return;
    }
    for row in rows.chunks_exact_mut(dim) {
        let mut n2 = 0.0f32;
        for v in row.iter() {
            n2 += v * v;
        }
        let n = n2.sqrt();
        if n > 0.0 && n.is_finite() {
            for v in row.iter_mut() {
                *v /= n;
            }
        }
    }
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
            let mut dot = 0.0f32;
            for (x, y) in ra.iter().zip(rb) {
                dot += x * y;
            }
            out.push(1.0 - dot);
        }
    }
    out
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
    for (c, g) in r.iter_mut().zip(gating) {
        if g.is_nan() || *g > threshold {
            *c = inf;
        }
    }
}

/// StrongSORT motion fusion for one cost row: `cost = lambda * app + (1 - lambda) * maha`,
/// then entries whose gating distance exceeds `threshold` (or is NaN) are set to `inf`
/// (official: `lambda = 0.98`). The official code blends after gating, which leaves gated
/// entries at `lambda * inf + (1 - lambda) * maha`; both exceed any matching threshold,
/// so the assignment is the same.
pub fn fuse_motion(appearance: &mut [f32], gating: &[f32], lambda: f32, threshold: f32, inf: f32) {
    for (c, g) in appearance.iter_mut().zip(gating) {
        *c = if *g <= threshold {
            lambda * *c + (1.0 - lambda) * *g
        } else {
            inf
        };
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
        fuse_score(&mut c, 0, &[]);
        fuse_score(&mut c, 3, &[1.0]);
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
        l2_normalize(&mut a, 0);
    }

    #[test]
    fn gating_and_fusion() {
        let mut c = vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        gate_cost(&mut c, 3, 1, &[1.0, 20.0, f32::NAN], 9.4877, 1e5);
        assert_eq!(c, vec![0.1, 0.2, 0.3, 0.4, 1e5, 1e5]);
        gate_cost(&mut c, 3, 5, &[100.0; 3], 1.0, 1e5);
        gate_cost(&mut c, usize::MAX, 2, &[100.0; 3], 1.0, 1e5);
        let mut row = vec![0.2, 0.3];
        fuse_motion(&mut row, &[5.0, 10.0], 0.98, 9.4877, 1e5);
        assert!((row[0] - (0.98 * 0.2 + 0.02 * 5.0)).abs() < 1e-6);
        assert_eq!(row[1], 1e5);
    }
}
