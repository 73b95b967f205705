//! The detection preprocessing of DeepSORT's application (Wojke et al. 2017, official
//! `application_util/preprocessing.py`, used unchanged by StrongSORT): greedy non-maximum
//! suppression in score order, with the "+1 pixel" box extents and an overlap measured as
//! intersection over the area of the lower-scored box. Its output order (best score first)
//! is the order in which the trackers see the detections, so it matters even when the
//! threshold (official `1.0`) suppresses nothing.

/// Indices of the boxes (`tlwh`) that survive suppression, highest score first; among equal
/// scores the later box comes first (the official reversed ascending sort).
///
/// The overlap of two boxes is at most 1, so a `max_overlap` of 1 or more only sorts; a
/// threshold in `[0, 1)` can only suppress boxes that intersect, which a [`BoxGrid`] finds
/// without comparing every pair.
pub fn nms_order(tlwh: &[[f32; 4]], scores: &[f32], max_overlap: f32) -> Vec<usize> {
    let mut idxs: Vec<usize> = (0..tlwh.len().min(scores.len())).collect();
    idxs.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    idxs.reverse();
    if max_overlap >= 1.0 {
        return idxs;
    }
    let corners = |i: usize| {
        let b = tlwh[i];
        [b[0], b[1], b[0] + b[2], b[1] + b[3]]
    };
    let suppresses = |i: usize, j: usize| {
        let ([x1, y1, x2, y2], [a1, b1, a2, b2]) = (corners(i), corners(j));
        let w = (x2.min(a2) - x1.max(a1) + 1.0).max(0.0);
        let h = (y2.min(b2) - y1.max(b1) + 1.0).max(0.0);
        let area = (a2 - a1 + 1.0) * (b2 - b1 + 1.0);
        let ratio = w * h / area;
        !(ratio <= max_overlap || ratio.is_nan())
    };
    let mut pick = Vec::with_capacity(idxs.len());
    if max_overlap < 0.0 || max_overlap.is_nan() {
        // A negative threshold also suppresses boxes that do not touch: every pair counts.
        let mut left = idxs;
        left.reverse();
        while let Some(i) = left.pop() {
            pick.push(i);
            left.retain(|&j| !suppresses(i, j));
        }
        return pick;
    }
    let boxes: Vec<[f32; 4]> = (0..tlwh.len()).map(corners).collect();
    let grid = BoxGrid::new(&boxes);
    let mut rank = vec![usize::MAX; tlwh.len()];
    for (r, &i) in idxs.iter().enumerate() {
        rank[i] = r;
    }
    let (mut gone, mut near) = (vec![false; tlwh.len()], Vec::new());
    for (r, &i) in idxs.iter().enumerate() {
        if gone[i] {
            continue;
        }
        pick.push(i);
        near.clear();
        grid.query(&boxes[i], 2.0, &mut near);
        for &j in &near {
            let j = j as usize;
            if rank[j] > r && !gone[j] && suppresses(i, j) {
                gone[j] = true;
            }
        }
    }
    pick
}

use crate::geometry::BoxGrid;

#[cfg(test)]
mod tests {
    use super::*;

    /// The official loop: pick the best remaining box, drop every remaining box it overlaps
    /// by more than `max_overlap`.
    fn reference(tlwh: &[[f32; 4]], scores: &[f32], max_overlap: f32) -> Vec<usize> {
        let mut idxs: Vec<usize> = (0..tlwh.len()).collect();
        idxs.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
        let c = |i: usize| {
            let b = tlwh[i];
            (b[0], b[1], b[0] + b[2], b[1] + b[3])
        };
        let mut pick = Vec::new();
        while let Some(i) = idxs.pop() {
            pick.push(i);
            let (x1, y1, x2, y2) = c(i);
            idxs.retain(|&j| {
                let (a1, b1, a2, b2) = c(j);
                let w = (x2.min(a2) - x1.max(a1) + 1.0).max(0.0);
                let h = (y2.min(b2) - y1.max(b1) + 1.0).max(0.0);
                let area = (a2 - a1 + 1.0) * (b2 - b1 + 1.0);
                w * h / area <= max_overlap || (w * h / area).is_nan()
            });
        }
        pick
    }

    #[test]
    fn grid_suppression_equals_the_official_loop() {
        let mut state = 3u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for n in [0, 1, 7, 60, 400] {
            let boxes: Vec<[f32; 4]> = (0..n)
                .map(|_| {
                    [
                        next() * 300.0,
                        next() * 300.0,
                        2.0 + next() * 40.0,
                        2.0 + next() * 60.0,
                    ]
                })
                .collect();
            // Quantised scores make ties, which the order must break the official way.
            let scores: Vec<f32> = (0..n).map(|_| (next() * 8.0).floor() / 8.0).collect();
            for t in [-0.5, 0.0, 0.3, 0.7, 0.999, 1.0, 2.0] {
                assert_eq!(
                    nms_order(&boxes, &scores, t),
                    reference(&boxes, &scores, t),
                    "n {n} t {t}"
                );
            }
        }
    }

    #[test]
    fn orders_by_score_and_suppresses_overlaps() {
        let boxes = [
            [0.0, 0.0, 10.0, 10.0],
            [1.0, 1.0, 10.0, 10.0],
            [50.0, 50.0, 10.0, 10.0],
            [80.0, 0.0, 5.0, 5.0],
        ];
        let scores = [0.5, 0.9, 0.7, 0.7];
        // Threshold 1.0 keeps everything, only reordering (ties: later index first).
        assert_eq!(nms_order(&boxes, &scores, 1.0), vec![1, 3, 2, 0]);
        assert_eq!(nms_order(&boxes, &scores, 0.5), vec![1, 3, 2]);
        assert!(nms_order(&[], &[], 1.0).is_empty());
    }
}
