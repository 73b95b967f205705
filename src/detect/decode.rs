//! Post-processing of the YOLOv8 detection head, as Ultralytics YOLOv8's
//! `ops.non_max_suppression` (single label per box, `agnostic=False`) followed by
//! `ops.scale_boxes`.
//!
//! The head output is `[1, 4 + C, N]`, channel-major: for anchor `a`, rows `0..4` hold
//! `cx, cy, w, h` in network-input pixels and rows `4..4 + C` the class scores. Each anchor is
//! decoded independently ([`decode_anchor`]: best class, strict `score > conf` test, class
//! filter, `xywh` to `xyxy`), which a compute shader mirrors one invocation per anchor. The
//! candidates are then sorted by score (descending, stable), capped at [`MAX_NMS`], and
//! greedily suppressed per class (IoU strictly above the threshold, as torchvision's `nms`),
//! keeping at most `max_det`. The kept boxes are mapped back to source-image pixels
//! ([`Letterbox::to_source`]).

use serde::Serialize;

use super::letterbox::Letterbox;
use crate::geometry::iou;
use crate::{Error, Result};

/// Most candidates that enter NMS (Ultralytics' `max_nms`).
pub const MAX_NMS: usize = 30_000;

/// One detection in source-image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// Left edge.
    pub x: f32,
    /// Top edge.
    pub y: f32,
    /// Width.
    pub w: f32,
    /// Height.
    pub h: f32,
    /// Score of the best class.
    pub score: f32,
    /// Index of the best class.
    pub class: usize,
}

impl Detection {
    /// The box as `[x, y, w, h]` (top-left, size).
    pub fn tlwh(&self) -> [f32; 4] {
        [self.x, self.y, self.w, self.h]
    }

    /// The box as `[x1, y1, x2, y2]`.
    pub fn xyxy(&self) -> [f32; 4] {
        [self.x, self.y, self.x + self.w, self.y + self.h]
    }
}

/// A decoded anchor before NMS, in network-input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Box corners `[x1, y1, x2, y2]`.
    pub xyxy: [f32; 4],
    /// Best class score.
    pub score: f32,
    /// Best class index.
    pub class: usize,
}

/// Layout of a head output: `num_classes` score rows after the 4 box rows, `num_anchors`
/// columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeadShape {
    /// Number of classes `C`.
    pub num_classes: usize,
    /// Number of anchors `N`.
    pub num_anchors: usize,
}

/// Most classes a detection head may have (LVIS has 1203, Objects365 365): bounds what a
/// model's declared output shape makes crowdsort allocate (class names, masks).
pub const MAX_CLASSES: usize = 1 << 16;

impl HeadShape {
    /// The number of classes `C` of a model whose declared output shape is `[1, 4 + C, N]`
    /// (batch and anchors may be dynamic, -1); errors naming `tensor` unless
    /// `1 <= C <= MAX_CLASSES`.
    pub fn classes_of(shape: &[i64], tensor: &str) -> Result<usize> {
        match shape[..] {
            [1 | -1, rows, 1.. | -1] if rows > 4 && rows - 4 <= MAX_CLASSES as i64 => {
                Ok(rows as usize - 4)
            }
            _ => Err(Error::Model {
                tensor: tensor.into(),
                msg: format!(
                    "expected shape [1, 4 + classes, anchors] with 1 <= classes <= \
                     {MAX_CLASSES}, found {shape:?}"
                ),
            }),
        }
    }

    /// The layout of an output that a run produced with shape `shape` for a model of
    /// `num_classes` classes: `[1, 4 + num_classes, N]` with `N >= 1`, else an error naming
    /// `tensor`.
    pub fn of_output(shape: &[i64], num_classes: usize, tensor: &str) -> Result<Self> {
        match shape[..] {
            [1, rows, n] if rows == 4 + num_classes as i64 && n > 0 => Ok(HeadShape {
                num_classes,
                num_anchors: usize::try_from(n).unwrap_or(usize::MAX),
            }),
            _ => Err(Error::Model {
                tensor: tensor.into(),
                msg: format!(
                    "produced shape {shape:?}, expected [1, {}, anchors]",
                    4 + num_classes
                ),
            }),
        }
    }

    /// Number of values of the output tensor, `(4 + C) * N` (saturating at `usize::MAX`, a
    /// length no output has).
    pub fn len(&self) -> usize {
        self.num_classes
            .saturating_add(4)
            .saturating_mul(self.num_anchors)
    }

    /// Whether the output holds no anchors.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Errors unless `out` holds exactly [`HeadShape::len`] values of at least one class (the
    /// check both the CPU and the GPU decoders make).
    pub fn check(&self, out: &[f32]) -> Result<()> {
        if out.len() != self.len() || self.len() == usize::MAX || self.num_classes == 0 {
            return Err(Error::Invalid(format!(
                "detection head: {} values for {} classes x {} anchors",
                out.len(),
                self.num_classes,
                self.num_anchors
            )));
        }
        Ok(())
    }
}

/// Thresholds of the post-processing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmsParams {
    /// Keep boxes whose best score is strictly above this.
    pub conf: f32,
    /// Suppress boxes whose IoU with a kept box of the same class is strictly above this.
    pub iou: f32,
    /// Keep at most this many boxes.
    pub max_det: usize,
}

/// Decodes anchor `a` of `out` (laid out as `head`, length checked by the caller): `None` when
/// its best score is not above `conf`, its class is filtered out by `class_mask`, or any value
/// is not finite. Ties between classes go to the lowest index.
pub fn decode_anchor(
    out: &[f32],
    head: HeadShape,
    a: usize,
    conf: f32,
    class_mask: Option<&[bool]>,
) -> Option<Candidate> {
    let n = head.num_anchors;
    let at = |row: usize| out[row * n + a];
    let (mut class, mut score) = (0, at(4));
    for c in 1..head.num_classes {
        let s = at(4 + c);
        if s > score {
            (class, score) = (c, s);
        }
    }
    // `score > conf` is false for a NaN score, which is dropped with the rest.
    let above = score > conf;
    if !above || class_mask.is_some_and(|m| !m.get(class).copied().unwrap_or(false)) {
        return None;
    }
    let (cx, cy, w, h) = (at(0), at(1), at(2), at(3));
    let xyxy = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
    xyxy.iter()
        .all(|v| v.is_finite())
        .then_some(Candidate { xyxy, score, class })
}

/// Decodes every anchor of `out` ([`decode_anchor`]), in anchor order. Errors when `out` does
/// not have `head.len()` values.
pub fn decode_candidates(
    out: &[f32],
    head: HeadShape,
    conf: f32,
    class_mask: Option<&[bool]>,
) -> Result<Vec<Candidate>> {
    head.check(out)?;
    Ok((0..head.num_anchors)
        .filter_map(|a| decode_anchor(out, head, a, conf, class_mask))
        .collect())
}

/// Per-class greedy NMS: sorts `cands` by score (descending, stable), keeps at most
/// [`MAX_NMS`] of them, and returns the kept candidates in score order, at most `max_det`.
/// A candidate is dropped when its IoU with an already kept candidate of the same class is
/// above `iou_thr`.
pub fn nms(mut cands: Vec<Candidate>, iou_thr: f32, max_det: usize) -> Vec<Candidate> {
    cands.sort_by(|a, b| b.score.total_cmp(&a.score));
    cands.truncate(MAX_NMS);
    let mut kept: Vec<Candidate> = Vec::new();
    for c in cands {
        if kept.len() == max_det {
            break;
        }
        let suppressed = kept
            .iter()
            .any(|k| k.class == c.class && iou(k.xyxy, c.xyxy) > iou_thr);
        if !suppressed {
            kept.push(c);
        }
    }
    kept
}

/// Full post-processing of one head output: decode, NMS, and mapping back to source pixels
/// through `letterbox`. Detections come in descending score order.
pub fn postprocess(
    out: &[f32],
    head: HeadShape,
    letterbox: &Letterbox,
    params: NmsParams,
    class_mask: Option<&[bool]>,
) -> Result<Vec<Detection>> {
    let cands = decode_candidates(out, head, params.conf, class_mask)?;
    Ok(finish(cands, letterbox, params))
}

/// NMS of `cands` (in anchor order, or any order already sorted by score descending then
/// anchor ascending) and mapping of the kept boxes back to source pixels through `letterbox`.
pub fn finish(cands: Vec<Candidate>, letterbox: &Letterbox, params: NmsParams) -> Vec<Detection> {
    nms(cands, params.iou, params.max_det)
        .into_iter()
        .map(|c| {
            let [x1, y1, x2, y2] = letterbox.to_source(c.xyxy);
            Detection {
                x: x1,
                y: y1,
                w: x2 - x1,
                h: y2 - y1,
                score: c.score,
                class: c.class,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A head output for boxes `(cx, cy, w, h, scores...)`, channel-major.
    fn head(anchors: &[[f32; 6]]) -> (Vec<f32>, HeadShape) {
        let n = anchors.len();
        let mut out = vec![0.0; 6 * n];
        for (a, vals) in anchors.iter().enumerate() {
            for (row, v) in vals.iter().enumerate() {
                out[row * n + a] = *v;
            }
        }
        let shape = HeadShape {
            num_classes: 2,
            num_anchors: n,
        };
        (out, shape)
    }

    #[test]
    fn decode_picks_best_class_and_thresholds_strictly() {
        let (out, shape) = head(&[
            [10.0, 20.0, 4.0, 6.0, 0.1, 0.5],
            [10.0, 20.0, 4.0, 6.0, 0.25, 0.2],
            [10.0, 20.0, 4.0, 6.0, 0.3, 0.3],
        ]);
        let c = decode_candidates(&out, shape, 0.25, None).unwrap();
        assert_eq!(c.len(), 2); // anchor 1 scores exactly 0.25: not kept
        assert_eq!((c[0].class, c[0].score), (1, 0.5));
        assert_eq!(c[0].xyxy, [8.0, 17.0, 12.0, 23.0]);
        assert_eq!(c[1].class, 0); // a tie goes to the lower class
        let only0 = decode_candidates(&out, shape, 0.25, Some(&[true, false])).unwrap();
        assert_eq!(only0.len(), 1);
        assert_eq!(only0[0].score, 0.3);
    }

    #[test]
    fn decode_rejects_bad_lengths_and_non_finite_values() {
        let (out, shape) = head(&[[f32::NAN, 0.0, 1.0, 1.0, 0.9, 0.0]]);
        assert!(
            decode_candidates(&out, shape, 0.25, None)
                .unwrap()
                .is_empty()
        );
        let (out, shape) = head(&[[0.0, 0.0, 1.0, 1.0, f32::NAN, 0.0]]);
        assert!(
            decode_candidates(&out, shape, 0.25, None)
                .unwrap()
                .is_empty()
        );
        assert!(decode_candidates(&out[1..], shape, 0.25, None).is_err());
    }

    fn cand(x1: f32, score: f32, class: usize) -> Candidate {
        Candidate {
            xyxy: [x1, 0.0, x1 + 10.0, 10.0],
            score,
            class,
        }
    }

    #[test]
    fn nms_is_per_class_and_sorted() {
        // IoU of boxes shifted by 1: 90 / 110 = 0.818 > 0.7; shifted by 3: 70 / 130 = 0.54.
        let kept = nms(
            vec![
                cand(1.0, 0.8, 0),
                cand(0.0, 0.9, 0),
                cand(0.0, 0.85, 1),
                cand(3.0, 0.7, 0),
            ],
            0.7,
            300,
        );
        let got: Vec<(f32, usize)> = kept.iter().map(|c| (c.score, c.class)).collect();
        assert_eq!(got, [(0.9, 0), (0.85, 1), (0.7, 0)]);
    }

    #[test]
    fn nms_threshold_is_strict_and_max_det_caps() {
        // Shift 5: IoU = 50 / 150 = 1/3; with a threshold of exactly 1/3 both stay.
        let two = vec![cand(0.0, 0.9, 0), cand(5.0, 0.8, 0)];
        assert_eq!(nms(two.clone(), 1.0 / 3.0, 300).len(), 2);
        assert_eq!(nms(two.clone(), 0.3, 300).len(), 1);
        assert_eq!(nms(two, 1.0, 1).len(), 1);
    }

    #[test]
    fn nms_keeps_equal_scores_in_input_order() {
        let kept = nms(vec![cand(0.0, 0.5, 0), cand(50.0, 0.5, 0)], 0.7, 300);
        assert_eq!(kept[0].xyxy[0], 0.0);
        assert_eq!(kept[1].xyxy[0], 50.0);
    }

    #[test]
    fn postprocess_maps_to_source_pixels() {
        // 1920x1080 into 640: gain 1/3, 140 rows of padding on top.
        let lb = Letterbox::new(1920, 1080, 640, 640).unwrap();
        let (out, shape) = head(&[
            [100.0, 240.0, 20.0, 40.0, 0.9, 0.1],
            [635.0, 150.0, 20.0, 40.0, 0.1, 0.6],
        ]);
        let params = NmsParams {
            conf: 0.25,
            iou: 0.7,
            max_det: 300,
        };
        let dets = postprocess(&out, shape, &lb, params, None).unwrap();
        assert_eq!(dets.len(), 2);
        let close = |a: [f32; 4], b: [f32; 4]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
        assert!(
            close(dets[0].tlwh(), [270.0, 240.0, 60.0, 120.0]),
            "{:?}",
            dets[0]
        );
        // Clipped at the right and top edges: x2 = 645 * 3 -> 1920, y1 = (130 - 140) * 3 -> 0.
        assert!(
            close(dets[1].xyxy(), [1875.0, 0.0, 1920.0, 90.0]),
            "{:?}",
            dets[1]
        );
        assert_eq!(dets[1].class, 1);
    }
}
