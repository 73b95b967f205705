//! Reference test of HOTA: a plain dense transcription of TrackEval's `trackeval/metrics/hota.py`
//! (dense potential-match and per-alpha match-count matrices, one max assignment per frame) is
//! compared with the sparse implementation on seeded random sequences, and the combination over
//! sequences with TrackEval's `combine_sequences` on the same results.

use super::tests_reference::{lcg, random_sequence};
use super::*;
use crate::association::assignment::linear_sum_assignment_max;

const EPS: f64 = f64::EPSILON;

/// TrackEval's `_compute_final_fields`: DetRe, DetPr, DetA, HOTA and OWTA from the rest.
fn final_fields(mut h: Hota) -> Hota {
    for a in 0..NUM_ALPHAS {
        let (tp, fneg, fpos) = (h.tp[a], h.fn_[a], h.fp[a]);
        h.det_re[a] = tp / f64::max(1.0, tp + fneg);
        h.det_pr[a] = tp / f64::max(1.0, tp + fpos);
        h.det_a[a] = tp / f64::max(1.0, tp + fneg + fpos);
        h.hota[a] = (h.det_a[a] * h.ass_a[a]).sqrt();
        h.owta[a] = (h.det_re[a] * h.ass_a[a]).sqrt();
    }
    h
}

/// TrackEval's HOTA, line by line on dense matrices.
fn reference_hota(d: &SeqData) -> Hota {
    let mut res = Hota::zeros();
    if d.num_tracker_dets() == 0 || d.num_gt_dets() == 0 {
        res.fn_ = [d.num_gt_dets() as f64; NUM_ALPHAS];
        res.fp = [d.num_tracker_dets() as f64; NUM_ALPHAS];
        res.loc_a = [1.0; NUM_ALPHAS];
        return res;
    }
    let (g, t) = (d.num_gt_ids, d.num_tracker_ids);
    let mut potential = vec![0.0; g * t];
    let (mut gt_id_count, mut tracker_id_count) = (vec![0.0; g], vec![0.0; t]);
    for f in d.frames() {
        let (gt, tr) = (f.gt_ids, f.tracker_ids);
        let (ng, nt) = (gt.len(), tr.len());
        let sim = f.similarity.to_dense();
        let col_sum: Vec<f64> = (0..nt)
            .map(|j| (0..ng).map(|i| sim[i * nt + j]).sum())
            .collect();
        let row_sum: Vec<f64> = (0..ng)
            .map(|i| sim[i * nt..(i + 1) * nt].iter().sum())
            .collect();
        for i in 0..ng {
            for j in 0..nt {
                let denom = col_sum[j] + row_sum[i] - sim[i * nt + j];
                if denom > EPS {
                    potential[gt[i] as usize * t + tr[j] as usize] += sim[i * nt + j] / denom;
                }
            }
        }
        gt.iter().for_each(|&i| gt_id_count[i as usize] += 1.0);
        tr.iter().for_each(|&j| tracker_id_count[j as usize] += 1.0);
    }
    let alignment: Vec<f64> = (0..g * t)
        .map(|k| potential[k] / (gt_id_count[k / t] + tracker_id_count[k % t] - potential[k]))
        .collect();
    let mut matches_counts = vec![vec![0.0; g * t]; NUM_ALPHAS];
    let alphas = alphas();
    for f in d.frames() {
        let (gt, tr) = (f.gt_ids, f.tracker_ids);
        let (ng, nt) = (gt.len(), tr.len());
        if ng == 0 || nt == 0 {
            for a in 0..NUM_ALPHAS {
                res.fp[a] += nt as f64;
                res.fn_[a] += ng as f64;
            }
            continue;
        }
        let sim = f.similarity.to_dense();
        let score: Vec<f64> = (0..ng * nt)
            .map(|k| alignment[gt[k / nt] as usize * t + tr[k % nt] as usize] * sim[k])
            .collect();
        let pairs = linear_sum_assignment_max(&score, ng, nt).unwrap();
        for (a, &alpha) in alphas.iter().enumerate() {
            let hits: Vec<_> = pairs
                .iter()
                .filter(|&&(i, j)| sim[i * nt + j] >= alpha - EPS)
                .collect();
            let m = hits.len() as f64;
            res.tp[a] += m;
            res.fn_[a] += ng as f64 - m;
            res.fp[a] += nt as f64 - m;
            res.loc_a[a] += hits.iter().map(|&&(i, j)| sim[i * nt + j]).sum::<f64>();
            for &&(i, j) in &hits {
                matches_counts[a][gt[i] as usize * t + tr[j] as usize] += 1.0;
            }
        }
    }
    for (a, counts) in matches_counts.iter().enumerate() {
        let (mut ass_a, mut ass_re, mut ass_pr) = (0.0, 0.0, 0.0);
        for (k, &mc) in counts.iter().enumerate() {
            let (gc, tc) = (gt_id_count[k / t], tracker_id_count[k % t]);
            ass_a += mc * (mc / f64::max(1.0, gc + tc - mc));
            ass_re += mc * (mc / f64::max(1.0, gc));
            ass_pr += mc * (mc / f64::max(1.0, tc));
        }
        let tp = f64::max(1.0, res.tp[a]);
        (res.ass_a[a], res.ass_re[a], res.ass_pr[a]) = (ass_a / tp, ass_re / tp, ass_pr / tp);
        res.loc_a[a] = f64::max(1e-10, res.loc_a[a]) / f64::max(1e-10, res.tp[a]);
    }
    final_fields(res)
}

/// TrackEval's `combine_sequences` for HOTA.
fn reference_combine(parts: &[Hota]) -> Hota {
    let mut res = Hota::zeros();
    for a in 0..NUM_ALPHAS {
        let sum = |f: &dyn Fn(&Hota) -> f64| parts.iter().map(f).sum::<f64>();
        res.tp[a] = sum(&|p| p.tp[a]);
        res.fn_[a] = sum(&|p| p.fn_[a]);
        res.fp[a] = sum(&|p| p.fp[a]);
        let weight = f64::max(1.0, res.tp[a]);
        res.ass_a[a] = sum(&|p| p.ass_a[a] * p.tp[a]) / weight;
        res.ass_re[a] = sum(&|p| p.ass_re[a] * p.tp[a]) / weight;
        res.ass_pr[a] = sum(&|p| p.ass_pr[a] * p.tp[a]) / weight;
        let loc = sum(&|p| p.loc_a[a] * p.tp[a]);
        res.loc_a[a] = f64::max(1e-10, loc) / f64::max(1e-10, res.tp[a]);
    }
    final_fields(res)
}

/// Every field of `got` within `1e-9` (relative to 1) of `want`.
fn assert_close(got: &Hota, want: &Hota, what: &str) {
    let fields = |h: &Hota| {
        [
            h.tp, h.fn_, h.fp, h.ass_a, h.ass_re, h.ass_pr, h.loc_a, h.det_re, h.det_pr, h.det_a,
            h.hota, h.owta,
        ]
    };
    let names = [
        "TP", "FN", "FP", "AssA", "AssRe", "AssPr", "LocA", "DetRe", "DetPr", "DetA", "HOTA",
        "OWTA",
    ];
    for ((g, w), name) in fields(got).iter().zip(fields(want)).zip(names) {
        for a in 0..NUM_ALPHAS {
            let tol = 1e-9 * w[a].abs().max(1.0);
            assert!(
                (g[a] - w[a]).abs() <= tol,
                "{what}: {name}[{a}] {} vs {}",
                g[a],
                w[a]
            );
        }
    }
}

#[test]
fn hota_equals_a_dense_transcription_of_trackeval() {
    let mut next = lcg(0xd1b5_4a32_d192_ed03);
    // Each alpha and the values an epsilon below it, where TrackEval's `>= alpha - eps` decides,
    // and an IoU of eps itself (alone in its row and column, its soft match is skipped).
    let mut boundary: Vec<f64> = alphas().iter().flat_map(|&a| [a, a - EPS]).collect();
    boundary.extend([EPS; 8]);
    let mut parts = Vec::new();
    let mut reference_parts = Vec::new();
    let mut matched_below_half = 0.0;
    for case in 0..300 {
        let (gts, trs) = (1 + (next() * 6.0) as u32, 1 + (next() * 8.0) as u32);
        let d = random_sequence(&mut next, gts, trs, &boundary);
        let got = evaluate(&d).unwrap().hota;
        let want = reference_hota(&d);
        assert_close(&got, &want, &format!("case {case}"));
        let first = (got.hota0(), got.loc_a0(), got.hota_loc_a0());
        let product = want.hota[0] * want.loc_a[0];
        assert!((first.2 - product).abs() < 1e-9, "case {case}: {first:?}");
        assert_eq!(
            (first.0, first.1),
            (got.hota[0], got.loc_a[0]),
            "case {case}"
        );
        matched_below_half += want.tp[0] - want.tp[9];
        parts.push(got);
        reference_parts.push(want);
    }
    // Matches below alpha 0.5 occur, so the low alphas are not all alike.
    assert!(matched_below_half > 100.0, "{matched_below_half}");
    // Single sequences too: their `HOTA_TP` may be 0 or 1 at the high alphas.
    for (part, want) in parts.iter().zip(&reference_parts) {
        let want = reference_combine(std::slice::from_ref(want));
        assert_close(&Hota::combine(std::slice::from_ref(part)), &want, "one");
    }
    for chunk in [&parts[..1], &parts[..7], &parts[..]] {
        let want = reference_combine(&reference_parts[..chunk.len()]);
        assert_close(&Hota::combine(chunk), &want, "combined");
    }
}
