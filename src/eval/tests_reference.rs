//! Reference tests of CLEAR and Identity: a plain dense transcription of TrackEval's
//! `trackeval/metrics/clear.py` (one dense score matrix per frame, SciPy-style max assignment,
//! NaN-free bookkeeping with `Option`) is compared with the sparse implementation on seeded
//! random sequences, and the ratio formulas are checked on counts worked out by hand.

use super::tests::dense_idtp;
use super::*;
use crate::association::assignment::linear_sum_assignment_max;

const EPS: f64 = f64::EPSILON;

/// One frame as [`SeqData::from_frames`] takes it: gt ids, tracker ids, dense IoUs.
type DenseFrame = (Vec<u32>, Vec<u32>, Vec<f64>);

/// A linear congruential generator (Knuth's MMIX constants): uniform values in `[0, 1)`.
pub(super) fn lcg(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Ids renumbered `0..n` in sorted order of the ids used anywhere (what preprocessing does).
fn relabel(frames: &mut [DenseFrame], side: fn(&mut DenseFrame) -> &mut Vec<u32>) {
    let mut used: Vec<u32> = frames.iter_mut().flat_map(|f| side(f).clone()).collect();
    used.sort_unstable();
    used.dedup();
    for f in frames.iter_mut() {
        for id in side(f).iter_mut() {
            *id = used.binary_search(id).unwrap() as u32;
        }
    }
}

/// A seeded sequence of up to `gts` gt and `trs` tracker ids per frame with random IoUs: zeros,
/// values in `[0.02, 1)`, and (one in ten) one of the `boundary` values.
pub(super) fn random_sequence(
    next: &mut impl FnMut() -> f64,
    gts: u32,
    trs: u32,
    boundary: &[f64],
) -> SeqData {
    let len = [1, 5, 10, 12][(next() * 4.0) as usize];
    let presence = 0.3 + 0.6 * next();
    let mut frames: Vec<DenseFrame> = (0..len)
        .map(|_| {
            let gt: Vec<u32> = (0..gts).filter(|_| next() < presence).collect();
            let tr: Vec<u32> = (0..trs).filter(|_| next() < presence).collect();
            let sim = (0..gt.len() * tr.len())
                .map(|_| match (next() * 10.0) as u32 {
                    0..=3 => 0.0,
                    4 => boundary[(next() * boundary.len() as f64) as usize],
                    _ => 0.02 + 0.98 * next(),
                })
                .collect();
            (gt, tr, sim)
        })
        .collect();
    relabel(&mut frames, |f| &mut f.0);
    relabel(&mut frames, |f| &mut f.1);
    SeqData::from_frames("random", frames).unwrap()
}

/// TrackEval's CLEAR, line by line on dense matrices.
fn reference_clear(d: &SeqData) -> ClearCounts {
    let mut c = ClearCounts::default();
    if d.num_tracker_dets() == 0 {
        c.false_neg = d.num_gt_dets() as u64;
        c.mostly_lost = d.num_gt_ids as u64;
        return c;
    }
    if d.num_gt_dets() == 0 {
        c.false_pos = d.num_tracker_dets() as u64;
        return c;
    }
    let n = d.num_gt_ids;
    let (mut gt_id_count, mut gt_matched_count, mut gt_frag_count) =
        (vec![0u64; n], vec![0u64; n], vec![0u64; n]);
    let mut prev_tracker_id: Vec<Option<u32>> = vec![None; n];
    let mut prev_timestep_tracker_id: Vec<Option<u32>> = vec![None; n];
    for f in d.frames() {
        let (gt, tr) = (f.gt_ids, f.tracker_ids);
        if gt.is_empty() {
            c.false_pos += tr.len() as u64;
            continue;
        }
        if tr.is_empty() {
            c.false_neg += gt.len() as u64;
            gt.iter().for_each(|&g| gt_id_count[g as usize] += 1);
            continue;
        }
        let nt = tr.len();
        let sim = f.similarity.to_dense();
        let mut score = vec![0.0; gt.len() * nt];
        for (i, &g) in gt.iter().enumerate() {
            for (j, &t) in tr.iter().enumerate() {
                let s = sim[i * nt + j];
                let continued = prev_timestep_tracker_id[g as usize] == Some(t);
                score[i * nt + j] = if s < 0.5 - EPS {
                    0.0
                } else {
                    1000.0 * f64::from(u8::from(continued)) + s
                };
            }
        }
        let pairs: Vec<(usize, usize)> = linear_sum_assignment_max(&score, gt.len(), nt)
            .unwrap()
            .into_iter()
            .filter(|&(i, j)| score[i * nt + j] > EPS)
            .collect();
        for &(i, j) in &pairs {
            if prev_tracker_id[gt[i] as usize].is_some_and(|p| p != tr[j]) {
                c.id_switches += 1;
            }
        }
        gt.iter().for_each(|&g| gt_id_count[g as usize] += 1);
        let not_previously_tracked: Vec<bool> = prev_timestep_tracker_id
            .iter()
            .map(Option::is_none)
            .collect();
        prev_timestep_tracker_id.fill(None);
        for &(i, j) in &pairs {
            let g = gt[i] as usize;
            gt_matched_count[g] += 1;
            prev_tracker_id[g] = Some(tr[j]);
            prev_timestep_tracker_id[g] = Some(tr[j]);
        }
        for g in 0..n {
            if not_previously_tracked[g] && prev_timestep_tracker_id[g].is_some() {
                gt_frag_count[g] += 1;
            }
        }
        let m = pairs.len() as u64;
        c.true_pos += m;
        c.false_neg += gt.len() as u64 - m;
        c.false_pos += nt as u64 - m;
        c.motp_sum += pairs.iter().map(|&(i, j)| sim[i * nt + j]).sum::<f64>();
    }
    let ratios: Vec<f64> = (0..n)
        .filter(|&g| gt_id_count[g] > 0)
        .map(|g| gt_matched_count[g] as f64 / gt_id_count[g] as f64)
        .collect();
    c.mostly_tracked = ratios.iter().filter(|&&r| r > 0.8).count() as u64;
    c.partially_tracked = ratios.iter().filter(|&&r| r >= 0.2).count() as u64 - c.mostly_tracked;
    c.mostly_lost = n as u64 - c.mostly_tracked - c.partially_tracked;
    c.fragmentations = gt_frag_count
        .iter()
        .filter(|&&f| f > 0)
        .map(|f| f - 1)
        .sum();
    c.frames = d.num_timesteps as u64;
    c
}

#[test]
fn clear_and_identity_equal_a_dense_transcription_of_trackeval() {
    let mut next = lcg(0x9e37_79b9_7f4a_7c15);
    let mut seen = ClearCounts::default();
    for case in 0..400 {
        let (gts, trs) = (1 + (next() * 6.0) as u32, 1 + (next() * 8.0) as u32);
        let d = random_sequence(&mut next, gts, trs, &[0.5, 0.5 - EPS]);
        let m = evaluate(&d).unwrap();
        let want = reference_clear(&d);
        let got = m.clear.counts;
        assert!((got.motp_sum - want.motp_sum).abs() < 1e-9, "case {case}");
        assert_eq!(
            got,
            ClearCounts {
                motp_sum: got.motp_sum,
                ..want
            },
            "case {case}"
        );
        // TrackEval returns early for an empty side: the counts, MLR = 1 and no other ratio.
        let early = d.num_gt_dets() == 0 || d.num_tracker_dets() == 0;
        let ratios = match early {
            true => Clear {
                counts: got,
                ml_ratio: 1.0,
                ..Clear::default()
            },
            false => Clear::from_counts(got),
        };
        assert_eq!(m.clear, ratios, "case {case}");
        let idtp = dense_idtp(&d);
        let (num_gt, num_tr) = (d.num_gt_dets() as u64, d.num_tracker_dets() as u64);
        assert_eq!(
            m.identity,
            Identity::from_counts(idtp, num_gt - idtp, num_tr - idtp)
        );
        seen = seen + got;
    }
    // The seeded cases reach every count (none of the comparisons above is vacuous).
    for (name, count) in [
        ("IDSW", seen.id_switches),
        ("Frag", seen.fragmentations),
        ("MT", seen.mostly_tracked),
        ("PT", seen.partially_tracked),
        ("ML", seen.mostly_lost),
    ] {
        assert!(count > 20, "{name} {count}");
    }
}

#[test]
fn clear_ratios_follow_trackeval_formulas() {
    let counts = ClearCounts {
        true_pos: 6,
        false_neg: 2,
        false_pos: 3,
        id_switches: 2,
        mostly_tracked: 1,
        partially_tracked: 2,
        mostly_lost: 1,
        fragmentations: 1,
        frames: 4,
        motp_sum: 4.2,
    };
    let c = Clear::from_counts(counts);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    // 8 gt boxes, 9 tracker boxes, 4 gt tracks.
    assert!(close(c.mota, 1.0 / 8.0), "{}", c.mota);
    assert!(close(c.moda, 3.0 / 8.0), "{}", c.moda);
    assert!(close(c.motp, 0.7), "{}", c.motp);
    assert!(close(c.smota, -0.8 / 8.0), "{}", c.smota);
    assert!(close(c.recall, 0.75), "{}", c.recall);
    assert!(close(c.precision, 6.0 / 9.0), "{}", c.precision);
    assert!(close(c.f1, 6.0 / 8.5), "{}", c.f1);
    assert!(close(c.fp_per_frame, 0.75), "{}", c.fp_per_frame);
    assert!(close(c.motal, (3.0 - 2f64.log10()) / 8.0), "{}", c.motal);
    assert!(close(c.mt_ratio, 0.25) && close(c.pt_ratio, 0.5) && close(c.ml_ratio, 0.25));
    // Without switches MOTAL is MODA (log10 of zero switches counts as zero).
    let none = Clear::from_counts(ClearCounts {
        id_switches: 0,
        ..counts
    });
    assert!(close(none.motal, none.moda) && close(none.mota, none.moda));
    // Combining sums the counts and derives the ratios again.
    let other = ClearCounts {
        true_pos: 2,
        false_neg: 0,
        false_pos: 1,
        id_switches: 0,
        mostly_tracked: 1,
        partially_tracked: 0,
        mostly_lost: 0,
        fragmentations: 0,
        frames: 2,
        motp_sum: 1.8,
    };
    let both = Clear::combine(&[c, Clear::from_counts(other)]);
    assert_eq!(both.counts.true_pos, 8);
    assert!(
        close(both.mota, 2.0 / 10.0) && close(both.motp, 0.75),
        "{both:?}"
    );
    assert!(close(both.fp_per_frame, 4.0 / 6.0) && close(both.mt_ratio, 0.4));
}

#[test]
fn identity_ratios_follow_trackeval_formulas() {
    let id = Identity::from_counts(5, 3, 1);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(
        close(id.idr, 5.0 / 8.0) && close(id.idp, 5.0 / 6.0),
        "{id:?}"
    );
    assert!(close(id.idf1, 5.0 / 7.0), "{id:?}");
    let both = Identity::combine(&[id, Identity::from_counts(1, 0, 3)]);
    assert_eq!((both.idtp, both.idfn, both.idfp), (6, 3, 4));
    assert!(close(both.idf1, 6.0 / 9.5), "{both:?}");
    assert_eq!(Identity::from_counts(0, 0, 0).idf1, 0.0);
}
