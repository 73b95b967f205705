//! HOTA, Higher Order Tracking Accuracy (Luiten et al., IJCV 2021), with its detection,
//! association and localisation sub-metrics at the 19 thresholds alpha = 0.05..0.95, computed
//! exactly as TrackEval's `trackeval/metrics/hota.py`: one Hungarian matching per frame on
//! `global alignment x IoU`, shared by all alphas, then per-alpha counting.
//!
//! The per-pair matrices (potential matches, and match counts per alpha) are kept sparse, over
//! the (gt id, tracker id) pairs that ever overlap.

use super::data::{SeqData, Sparse};
use super::matching::Matcher;
use super::pairs::PairTable;
use crate::Result;

const EPS: f64 = f64::EPSILON;
/// Number of alpha thresholds.
pub const NUM_ALPHAS: usize = 19;

/// The alpha thresholds as `np.arange(0.05, 0.99, 0.05)` produces them.
pub fn alphas() -> [f64; NUM_ALPHAS] {
    std::array::from_fn(|i| 0.05 + i as f64 * 0.05)
}

/// Per-alpha array.
pub type Alphas = [f64; NUM_ALPHAS];

/// HOTA results per alpha; ratios are fractions, not percent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hota {
    /// `HOTA_TP`.
    pub tp: Alphas,
    /// `HOTA_FN`.
    pub fn_: Alphas,
    /// `HOTA_FP`.
    pub fp: Alphas,
    /// `AssA`.
    pub ass_a: Alphas,
    /// `AssRe`.
    pub ass_re: Alphas,
    /// `AssPr`.
    pub ass_pr: Alphas,
    /// `LocA`.
    pub loc_a: Alphas,
    /// `DetRe`.
    pub det_re: Alphas,
    /// `DetPr`.
    pub det_pr: Alphas,
    /// `DetA`.
    pub det_a: Alphas,
    /// `HOTA`.
    pub hota: Alphas,
    /// `OWTA`: `sqrt(DetRe * AssA)`.
    pub owta: Alphas,
}

impl Hota {
    /// Every field zero.
    pub(super) fn zeros() -> Hota {
        let z = [0.0; NUM_ALPHAS];
        Hota {
            tp: z,
            fn_: z,
            fp: z,
            ass_a: z,
            ass_re: z,
            ass_pr: z,
            loc_a: z,
            det_re: z,
            det_pr: z,
            det_a: z,
            hota: z,
            owta: z,
        }
    }

    /// Fills the fields that derive from the counts and AssA (TrackEval's
    /// `_compute_final_fields`).
    fn finalise(mut self) -> Hota {
        for a in 0..NUM_ALPHAS {
            let (tp, fneg, fpos) = (self.tp[a], self.fn_[a], self.fp[a]);
            self.det_re[a] = tp / (tp + fneg).max(1.0);
            self.det_pr[a] = tp / (tp + fpos).max(1.0);
            self.det_a[a] = tp / (tp + fneg + fpos).max(1.0);
            self.hota[a] = (self.det_a[a] * self.ass_a[a]).sqrt();
            self.owta[a] = (self.det_re[a] * self.ass_a[a]).sqrt();
        }
        self
    }

    /// `HOTA(0)`: HOTA at the lowest alpha.
    pub fn hota0(&self) -> f64 {
        self.hota[0]
    }

    /// `LocA(0)`: LocA at the lowest alpha.
    pub fn loc_a0(&self) -> f64 {
        self.loc_a[0]
    }

    /// `HOTALocA(0)`: `HOTA(0) * LocA(0)`.
    pub fn hota_loc_a0(&self) -> f64 {
        self.hota0() * self.loc_a0()
    }

    /// Combines sequences: counts summed, AssA/AssRe/AssPr averaged with `HOTA_TP` weights,
    /// LocA weighted by `HOTA_TP` (TrackEval's `combine_sequences`).
    pub fn combine(parts: &[Hota]) -> Hota {
        let mut res = Hota::zeros();
        for a in 0..NUM_ALPHAS {
            let sum = |f: &dyn Fn(&Hota) -> f64| parts.iter().fold(0.0, |acc, p| acc + f(p));
            res.tp[a] = sum(&|p| p.tp[a]);
            res.fn_[a] = sum(&|p| p.fn_[a]);
            res.fp[a] = sum(&|p| p.fp[a]);
            let weight = res.tp[a].max(1.0);
            res.ass_re[a] = sum(&|p| p.ass_re[a] * p.tp[a]) / weight;
            res.ass_pr[a] = sum(&|p| p.ass_pr[a] * p.tp[a]) / weight;
            res.ass_a[a] = sum(&|p| p.ass_a[a] * p.tp[a]) / weight;
            res.loc_a[a] = sum(&|p| p.loc_a[a] * p.tp[a]).max(1e-10) / res.tp[a].max(1e-10);
        }
        res.finalise()
    }
}

/// numpy's pairwise summation of a contiguous array (`np.sum`, `np.mean`), for bit-identical
/// results.
pub(crate) fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        a.iter().fold(0.0, |s, &x| s + x)
    } else if n <= 128 {
        let mut r: [f64; 8] = std::array::from_fn(|k| a[k]);
        let full = n - n % 8;
        for chunk in a[8..full].chunks_exact(8) {
            for k in 0..8 {
                r[k] += chunk[k];
            }
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[full..] {
            res += x;
        }
        res
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_sum(&a[..half]) + pairwise_sum(&a[half..])
    }
}

/// [`pairwise_sum`] of a dense row of length `n` that is zero except at the ascending columns
/// `cols` (values `vals`), without forming it: adding a zero is exact, so only the grouping of
/// the non-zero values into numpy's blocks and accumulators matters, and that follows from
/// their columns. `lo` is the first column of the (sub)row.
pub(crate) fn pairwise_sum_sparse(lo: usize, n: usize, cols: &[u32], vals: &[f64]) -> f64 {
    if vals.is_empty() {
        return 0.0;
    }
    if n < 8 {
        vals.iter().fold(0.0, |s, &x| s + x)
    } else if n <= 128 {
        let full = n - n % 8;
        let mut r = [0.0f64; 8];
        let mut res = None;
        for (&c, &x) in cols.iter().zip(vals) {
            let off = c as usize - lo;
            if off < full {
                r[off % 8] += x;
            } else {
                let sum = res.get_or_insert(
                    ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])),
                );
                *sum += x;
            }
        }
        res.unwrap_or(((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])))
    } else {
        let half = n / 2;
        let half = half - half % 8;
        let split = cols.partition_point(|&c| (c as usize) < lo + half);
        pairwise_sum_sparse(lo, half, &cols[..split], &vals[..split])
            + pairwise_sum_sparse(lo + half, n - half, &cols[split..], &vals[split..])
    }
}

/// Evaluates HOTA on one sequence.
pub fn eval_hota(data: &SeqData, matcher: &mut Matcher) -> Result<Hota> {
    // TrackEval returns early for an empty side (all FN or all FP, LocA 1, the rest 0); the
    // general path below gives exactly that, so there is no special case.
    let mut res = Hota::zeros();
    let alphas = alphas();
    let mut gt_count = vec![0.0f64; data.num_gt_ids];
    let mut tr_count = vec![0.0f64; data.num_tracker_ids];
    // Pass 1: soft potential-match counts per overlapping pair.
    let mut table = PairTable::default();
    let mut potential: Vec<f64> = Vec::new();
    let mut pair_of: Vec<u32> = Vec::with_capacity(data.num_gt_dets());
    let mut col_sum = Vec::new();
    for frame in data.frames() {
        let (gt, tr, sim) = (frame.gt_ids, frame.tracker_ids, frame.similarity);
        let nt = tr.len();
        // numpy's column sums add the rows in order; zeros change nothing.
        col_sum.clear();
        col_sum.resize(nt, 0.0);
        for (_, j, s) in sim.entries() {
            col_sum[j] += s;
        }
        for (i, &g) in gt.iter().enumerate() {
            let (cols, vals) = sim.row(i);
            let row_sum = pairwise_sum_sparse(0, nt, cols, vals);
            for (&j, &s) in cols.iter().zip(vals) {
                let p = table.index_of(g, tr[j as usize]);
                if p == potential.len() {
                    potential.push(0.0);
                }
                let denom = col_sum[j as usize] + row_sum - s;
                if denom > EPS {
                    potential[p] += s / denom;
                }
                pair_of.push(p as u32);
            }
        }
        gt.iter().for_each(|&g| gt_count[g as usize] += 1.0);
        tr.iter().for_each(|&t| tr_count[t as usize] += 1.0);
    }
    // Global alignment score of each pair.
    let pairs = table.pairs();
    let alignment: Vec<f64> = pairs
        .iter()
        .zip(&potential)
        .map(|(&(g, t), &pm)| pm / (gt_count[g as usize] + tr_count[t as usize] - pm))
        .collect();

    // Pass 2: one matching per frame, counted at every alpha.
    let mut match_slot = vec![u32::MAX; table.len()];
    let mut match_counts: Vec<[u32; NUM_ALPHAS]> = Vec::new();
    let (mut scores, mut matches) = (Vec::new(), Vec::new());
    let mut entry = 0;
    for frame in data.frames() {
        let (gt, tr, sim) = (frame.gt_ids, frame.tracker_ids, frame.similarity);
        // A frame with an empty side needs no case of its own: nothing matches, and every box
        // counts as FN or FP below.
        let (ng, nt) = (gt.len(), tr.len());
        let nnz = sim.values.len();
        let pair_ids = &pair_of[entry..entry + nnz];
        entry += nnz;
        scores.clear();
        scores.extend(
            sim.values
                .iter()
                .zip(pair_ids)
                .map(|(&s, &p)| alignment[p as usize] * s),
        );
        let score = Sparse {
            values: &scores,
            ..sim
        };
        matcher.solve_max(score, &mut matches)?;
        let mut frame_tp = [0u32; NUM_ALPHAS];
        let mut frame_loc = [0.0f64; NUM_ALPHAS];
        for &(_, k) in &matches {
            let s = sim.values[k];
            let passed = alphas.iter().take_while(|&&al| s >= al - EPS).count();
            if passed == 0 {
                continue;
            }
            let p = pair_ids[k] as usize;
            if match_slot[p] == u32::MAX {
                match_slot[p] = match_counts.len() as u32;
                match_counts.push([0; NUM_ALPHAS]);
            }
            let counts = &mut match_counts[match_slot[p] as usize];
            for a in 0..passed {
                frame_tp[a] += 1;
                frame_loc[a] += s;
                counts[a] += 1;
            }
        }
        for a in 0..NUM_ALPHAS {
            let m = f64::from(frame_tp[a]);
            res.tp[a] += m;
            res.fn_[a] += ng as f64 - m;
            res.fp[a] += nt as f64 - m;
            // TrackEval adds only when something matched; adding a frame's zero is the same.
            res.loc_a[a] += frame_loc[a];
        }
    }

    // Association scores, summed over matched pairs.
    let matched_pairs = match_slot
        .iter()
        .enumerate()
        .filter(|(_, s)| **s != u32::MAX)
        .map(|(p, &s)| (pairs[p], &match_counts[s as usize]));
    let (mut ass_a, mut ass_re, mut ass_pr) =
        ([0.0; NUM_ALPHAS], [0.0; NUM_ALPHAS], [0.0; NUM_ALPHAS]);
    for ((g, t), counts) in matched_pairs {
        let (gc, tc) = (gt_count[g as usize], tr_count[t as usize]);
        for a in 0..NUM_ALPHAS {
            let mc = f64::from(counts[a]);
            ass_a[a] += mc * (mc / (gc + tc - mc).max(1.0));
            ass_re[a] += mc * (mc / gc.max(1.0));
            ass_pr[a] += mc * (mc / tc.max(1.0));
        }
    }
    for a in 0..NUM_ALPHAS {
        let tp = res.tp[a].max(1.0);
        res.ass_a[a] = ass_a[a] / tp;
        res.ass_re[a] = ass_re[a] / tp;
        res.ass_pr[a] = ass_pr[a] / tp;
        res.loc_a[a] = res.loc_a[a].max(1e-10) / res.tp[a].max(1e-10);
    }
    Ok(res.finalise())
}
