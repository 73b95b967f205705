//! The detection preprocessing of DeepSORT's application (Wojke et al. 2017, official
//! `application_util/preprocessing.py`, used unchanged by StrongSORT): greedy non-maximum
//! suppression in score order, with the "+1 pixel" box extents and an overlap measured as
//! intersection over the area of the lower-scored box. Its output order (best score first)
//! is the order in which the trackers see the detections, so it matters even when the
//! threshold (official `1.0`) suppresses nothing.

/// Indices of the boxes (`tlwh`) that survive suppression, highest score first; among equal
/// scores the later box comes first (the official reversed ascending sort).
pub fn nms_order(tlwh: &[[f32; 4]], scores: &[f32], max_overlap: f32) -> Vec<usize> {
    let mut idxs: Vec<usize> = (0..tlwh.len().min(scores.len())).collect();
    idxs.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    let corners = |i: usize| {
        let b = tlwh[i];
        (b[0], b[1], b[0] + b[2], b[1] + b[3])
    };
    let mut pick = Vec::with_capacity(idxs.len());
    while let Some(i) = idxs.pop() {
        pick.push(i);
        let (x1, y1, x2, y2) = corners(i);
        idxs.retain(|&j| {
            let (a1, b1, a2, b2) = corners(j);
            let w = (x2.min(a2) - x1.max(a1) + 1.0).max(0.0);
            let h = (y2.min(b2) - y1.max(b1) + 1.0).max(0.0);
            let area = (a2 - a1 + 1.0) * (b2 - b1 + 1.0);
            w * h / area <= max_overlap || (w * h / area).is_nan()
        });
    }
    pick
}

#[cfg(test)]
mod tests {
    use super::*;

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
