//! CLEAR MOT metrics (Bernardin & Stiefelhagen 2008): MOTA, MOTP, ID switches, mostly
//! tracked/lost and fragmentations, computed exactly as TrackEval's `trackeval/metrics/clear.py`
//! (per-frame Hungarian matching at IoU >= 0.5 that first keeps the previous frame's matches).

use super::data::{SeqData, Sparse};
use super::matching::Matcher;
use crate::Result;

const EPS: f64 = f64::EPSILON;
const THRESHOLD: f64 = 0.5;
const NONE: u32 = u32::MAX;

/// The summable counts of CLEAR (TrackEval's `summed_fields`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ClearCounts {
    /// `CLR_TP`: matched ground-truth boxes.
    pub true_pos: u64,
    /// `CLR_FN`: unmatched ground-truth boxes.
    pub false_neg: u64,
    /// `CLR_FP`: unmatched tracker boxes.
    pub false_pos: u64,
    /// `IDSW`: identity switches.
    pub id_switches: u64,
    /// `MT`: ground-truth tracks matched in more than 80% of their frames.
    pub mostly_tracked: u64,
    /// `PT`: ground-truth tracks matched in 20% to 80% of their frames.
    pub partially_tracked: u64,
    /// `ML`: ground-truth tracks matched in less than 20% of their frames.
    pub mostly_lost: u64,
    /// `Frag`: times a ground-truth track resumes being tracked after an interruption.
    pub fragmentations: u64,
    /// `CLR_Frames`: frames evaluated.
    pub frames: u64,
    /// `MOTP_sum`: total IoU of the matches.
    pub motp_sum: f64,
}

impl std::ops::Add for ClearCounts {
    type Output = ClearCounts;

    fn add(self, o: ClearCounts) -> ClearCounts {
        ClearCounts {
            true_pos: self.true_pos + o.true_pos,
            false_neg: self.false_neg + o.false_neg,
            false_pos: self.false_pos + o.false_pos,
            id_switches: self.id_switches + o.id_switches,
            mostly_tracked: self.mostly_tracked + o.mostly_tracked,
            partially_tracked: self.partially_tracked + o.partially_tracked,
            mostly_lost: self.mostly_lost + o.mostly_lost,
            fragmentations: self.fragmentations + o.fragmentations,
            frames: self.frames + o.frames,
            motp_sum: self.motp_sum + o.motp_sum,
        }
    }
}

/// CLEAR results: the counts and the ratios derived from them (as fractions, not percent).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Clear {
    /// The summable counts.
    pub counts: ClearCounts,
    /// `MOTA`: `(TP - FP - IDSW) / (TP + FN)`.
    pub mota: f64,
    /// `MOTP`: mean IoU of the matches.
    pub motp: f64,
    /// `MODA`: `(TP - FP) / (TP + FN)`.
    pub moda: f64,
    /// `CLR_Re`: recall.
    pub recall: f64,
    /// `CLR_Pr`: precision.
    pub precision: f64,
    /// `MTR`: fraction of ground-truth tracks mostly tracked.
    pub mt_ratio: f64,
    /// `PTR`: fraction partially tracked.
    pub pt_ratio: f64,
    /// `MLR`: fraction mostly lost.
    pub ml_ratio: f64,
    /// `sMOTA`: `(MOTP_sum - FP - IDSW) / (TP + FN)`.
    pub smota: f64,
    /// `CLR_F1`: detection F1.
    pub f1: f64,
    /// `FP_per_frame`.
    pub fp_per_frame: f64,
    /// `MOTAL`: MOTA with `log10(IDSW)`.
    pub motal: f64,
}

impl Clear {
    /// Derives the ratios from `counts` (TrackEval's `_compute_final_fields`).
    pub fn from_counts(counts: ClearCounts) -> Clear {
        let c = counts;
        let (tp, fneg, fpos) = (c.true_pos as f64, c.false_neg as f64, c.false_pos as f64);
        let idsw = c.id_switches as f64;
        let num_gt_ids = (c.mostly_tracked + c.mostly_lost + c.partially_tracked) as f64;
        let gt = (tp + fneg).max(1.0);
        let log_idsw = if c.id_switches > 0 {
            idsw.log10()
        } else {
            idsw
        };
        Clear {
            counts,
            mt_ratio: c.mostly_tracked as f64 / num_gt_ids.max(1.0),
            ml_ratio: c.mostly_lost as f64 / num_gt_ids.max(1.0),
            pt_ratio: c.partially_tracked as f64 / num_gt_ids.max(1.0),
            recall: tp / gt,
            precision: tp / (tp + fpos).max(1.0),
            moda: (tp - fpos) / gt,
            mota: (tp - fpos - idsw) / gt,
            motp: c.motp_sum / tp.max(1.0),
            smota: (c.motp_sum - fpos - idsw) / gt,
            f1: tp / (tp + 0.5 * fneg + 0.5 * fpos).max(1.0),
            fp_per_frame: fpos / (c.frames as f64).max(1.0),
            motal: (tp - fpos - log_idsw) / gt,
        }
    }

    /// Combines sequences: counts summed, ratios recomputed.
    pub fn combine(parts: &[Clear]) -> Clear {
        Clear::from_counts(
            parts
                .iter()
                .fold(ClearCounts::default(), |acc, p| acc + p.counts),
        )
    }
}

/// Evaluates CLEAR on one sequence.
pub fn eval_clear(data: &SeqData, matcher: &mut Matcher) -> Result<Clear> {
    let mut c = ClearCounts::default();
    // TrackEval returns early for an empty side: only the counts, MLR = 1, other ratios 0.
    if data.num_tracker_dets() == 0 || data.num_gt_dets() == 0 {
        if data.num_tracker_dets() == 0 {
            c.false_neg = data.num_gt_dets() as u64;
            c.mostly_lost = data.num_gt_ids as u64;
        } else {
            c.false_pos = data.num_tracker_dets() as u64;
        }
        return Ok(Clear {
            counts: c,
            ml_ratio: 1.0,
            ..Clear::default()
        });
    }
    let n = data.num_gt_ids;
    let mut gt_count = vec![0u32; n];
    let mut matched_count = vec![0u32; n];
    let mut frag_count = vec![0u32; n];
    // Last tracker id matched to each gt id (any earlier frame), and in the last matched frame.
    let mut prev_id = vec![NONE; n];
    let mut prev_step_id = vec![NONE; n];
    let mut prev_step_gts: Vec<u32> = Vec::new();
    let mut scores = Vec::new();
    let mut matches = Vec::new();
    let mut matched: Vec<(u32, u32, bool)> = Vec::new();
    for frame in data.frames() {
        let (gt, tr, sim) = (frame.gt_ids, frame.tracker_ids, frame.similarity);
        if gt.is_empty() {
            c.false_pos += tr.len() as u64;
            continue;
        }
        if tr.is_empty() {
            c.false_neg += gt.len() as u64;
            gt.iter().for_each(|&g| gt_count[g as usize] += 1);
            continue;
        }
        let nt = tr.len();
        scores.clear();
        for i in 0..gt.len() {
            let prev = prev_step_id[gt[i] as usize];
            let (cols, vals) = sim.row(i);
            scores.extend(cols.iter().zip(vals).map(|(&j, &s)| {
                if s < THRESHOLD - EPS {
                    0.0
                } else {
                    1000.0 * f64::from(u8::from(tr[j as usize] == prev)) + s
                }
            }));
        }
        let score = Sparse {
            values: &scores,
            ..sim
        };
        matcher.solve_max(score, &mut matches)?;
        matched.clear();
        let mut frame_iou = 0.0;
        for &(r, k) in &matches {
            if scores[k] > EPS {
                let (g, t) = (gt[r], tr[sim.col_idx[k] as usize]);
                let last = prev_id[g as usize];
                if last != NONE && last != t {
                    c.id_switches += 1;
                }
                matched.push((g, t, prev_step_id[g as usize] != NONE));
                frame_iou += sim.values[k];
            }
        }
        gt.iter().for_each(|&g| gt_count[g as usize] += 1);
        for &g in &prev_step_gts {
            prev_step_id[g as usize] = NONE;
        }
        prev_step_gts.clear();
        for &(g, t, was_tracked) in &matched {
            let g = g as usize;
            matched_count[g] += 1;
            prev_id[g] = t;
            prev_step_id[g] = t;
            prev_step_gts.push(g as u32);
            if !was_tracked {
                frag_count[g] += 1;
            }
        }
        let m = matched.len() as u64;
        c.true_pos += m;
        c.false_neg += gt.len() as u64 - m;
        c.false_pos += nt as u64 - m;
        // TrackEval adds only when something matched; adding a frame's zero is the same.
        c.motp_sum += frame_iou;
    }
    for (&count, &hit) in gt_count.iter().zip(&matched_count) {
        if count > 0 {
            let ratio = f64::from(hit) / f64::from(count);
            if ratio > 0.8 {
                c.mostly_tracked += 1;
            } else if ratio >= 0.2 {
                c.partially_tracked += 1;
            }
        }
    }
    c.mostly_lost = n as u64 - c.mostly_tracked - c.partially_tracked;
    c.fragmentations = frag_count
        .iter()
        .filter(|&&f| f > 0)
        .map(|&f| u64::from(f) - 1)
        .sum();
    c.frames = data.num_timesteps as u64;
    Ok(Clear::from_counts(c))
}
