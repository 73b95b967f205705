//! Unit tests of the evaluation: MotChallenge2DBox preprocessing, splits, IoU, and each metric
//! on hand-made sequences.

use super::matching::tests::scipy_positive;
use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::io::{MotRecord, SeqInfo};

pub(super) fn info(len: u32) -> SeqInfo {
    SeqInfo {
        name: "SEQ".into(),
        im_dir: "img1".into(),
        frame_rate: 30.0,
        seq_length: len,
        im_width: 1920,
        im_height: 1080,
        im_ext: ".jpg".into(),
    }
}

/// A record `frame, id, x, y, w, h, conf, class`.
pub(super) fn rec(frame: u32, id: i64, x: f64, w: f64, conf: f64, class: i64) -> MotRecord {
    MotRecord {
        frame,
        id,
        x,
        y: 0.0,
        w,
        h: 10.0,
        conf,
        class,
        visibility: -1.0,
    }
}

fn prep(gt: &[MotRecord], tr: &[MotRecord], bench: Benchmark) -> Result<SeqData> {
    prepare_sequence(&info(3), gt, tr, bench, Split::Full)
}

#[test]
fn benchmark_names() {
    assert_eq!("mot17".parse::<Benchmark>().unwrap(), Benchmark::Mot17);
    assert_eq!("MOT20".parse::<Benchmark>().unwrap(), Benchmark::Mot20);
    assert_eq!("Mot15".parse::<Benchmark>().unwrap(), Benchmark::Mot15);
    assert_eq!("mot16".parse::<Benchmark>().unwrap(), Benchmark::Mot16);
    assert!("MOT18".parse::<Benchmark>().is_err());
}

#[test]
fn alphas_match_numpy_arange() {
    let a = alphas();
    assert_eq!(a[0], 0.05);
    assert_eq!(a[1], 0.1);
    assert_eq!(a[18], 0.05 + 18.0 * 0.05);
    let labels: Vec<u32> = a.iter().map(|x| (100.0 * x) as u32).collect();
    assert_eq!(labels, (1..=19).map(|k| 5 * k).collect::<Vec<_>>());
}

#[test]
fn iou_and_relabelling() {
    // gt ids 7 and 3 -> 1 and 0; the tracker box overlaps gt 7 by half its width.
    let gt = [
        rec(1, 7, 0.0, 10.0, 1.0, 1),
        rec(1, 3, 100.0, 10.0, 1.0, 1),
        rec(2, 3, 0.0, 0.0, 1.0, 1),
    ];
    let tr = [
        rec(1, 42, 5.0, 10.0, 1.0, -1),
        rec(2, 42, 0.0, 10.0, 1.0, -1),
    ];
    let d = prep(&gt, &tr, Benchmark::Mot15).unwrap();
    assert_eq!(
        (d.num_timesteps, d.num_gt_ids, d.num_tracker_ids),
        (3, 2, 1)
    );
    let f = d.frame(0).unwrap();
    assert_eq!((f.gt_ids, f.tracker_ids), (&[1, 0][..], &[0][..]));
    assert_eq!(f.similarity.to_dense(), [50.0 / 150.0, 0.0]);
    assert_eq!(f.similarity.values.len(), 1);
    // A zero-area gt box has IoU 0 with everything.
    assert_eq!(d.frame(1).unwrap().similarity.to_dense(), [0.0]);
    assert_eq!(
        d.frame(2).unwrap().gt_ids.len() + d.frame(2).unwrap().tracker_ids.len(),
        0
    );
}

#[test]
fn distractor_and_zero_marked_preprocessing() {
    // Frame 1: a static person (class 7) and a zero-marked pedestrian; frame 2: a non-MOT
    // vehicle (class 6), a distractor only in MOT20.
    let gt = [
        rec(1, 1, 0.0, 10.0, 1.0, 7),
        rec(1, 2, 50.0, 10.0, 0.0, 1),
        rec(2, 3, 0.0, 10.0, 1.0, 6),
    ];
    let tr = [
        rec(1, 1, 0.0, 10.0, 1.0, 1),
        rec(1, 2, 50.0, 10.0, 1.0, 1),
        rec(2, 1, 1.0, 10.0, 1.0, 1),
    ];
    let d = prep(&gt, &tr, Benchmark::Mot17).unwrap();
    // The box on the static person is removed; the one on the zero-marked gt stays (an FP).
    assert_eq!(
        (
            d.frame(0).unwrap().gt_ids.len(),
            d.frame(0).unwrap().tracker_ids.len()
        ),
        (0, 1)
    );
    assert_eq!(d.frame(1).unwrap().tracker_ids.len(), 1);
    let d = prep(&gt, &tr, Benchmark::Mot20).unwrap();
    assert_eq!(d.frame(1).unwrap().tracker_ids.len(), 0);
    // MOT15: no class filtering, no distractor removal; only zero-marked gt dropped.
    let d = prep(&gt, &tr, Benchmark::Mot15).unwrap();
    assert_eq!(
        (
            d.frame(0).unwrap().gt_ids.len(),
            d.frame(0).unwrap().tracker_ids.len()
        ),
        (1, 2)
    );
    // A zero-marked column of 0.9 truncates to 0, as in TrackEval.
    let d = prep(&[rec(1, 1, 0.0, 10.0, 0.9, 1)], &[], Benchmark::Mot17).unwrap();
    assert_eq!(d.num_gt_dets(), 0);
}

#[test]
fn invalid_input_is_an_error() {
    let ped = rec(1, 1, 0.0, 10.0, 1.0, 1);
    let tr = rec(1, 1, 0.0, 10.0, 1.0, 1);
    assert!(prep(&[ped], &[rec(1, 1, 0.0, 10.0, 1.0, 2)], Benchmark::Mot15).is_err());
    let odd = rec(1, 2, 40.0, 10.0, 1.0, 14);
    assert!(prep(&[ped, odd], &[tr], Benchmark::Mot17).is_err());
    // Only checked where the frame has tracker boxes; never for MOT15.
    assert!(prep(&[ped, odd], &[], Benchmark::Mot17).is_ok());
    assert!(prep(&[ped, odd], &[tr], Benchmark::Mot15).is_ok());
    assert!(prep(&[ped, ped], &[tr], Benchmark::Mot17).is_err());
    assert!(prep(&[ped], &[tr, tr], Benchmark::Mot17).is_err());
    assert!(SeqData::from_frames("x", [(vec![0], vec![0], vec![1.5])]).is_err());
    assert!(SeqData::from_frames("x", [(vec![1], vec![0], vec![0.5])]).is_err());
}

#[test]
fn val_half_split() {
    // N = 10: frames 7..=10 kept, renumbered 1..=4.
    let gt: Vec<MotRecord> = (1..=10).map(|f| rec(f, 1, 0.0, 10.0, 1.0, 1)).collect();
    let tr: Vec<MotRecord> = (6..=10)
        .map(|f| rec(f, f as i64, 0.0, 10.0, 1.0, 1))
        .collect();
    let d = prepare_sequence(&info(10), &gt, &tr, Benchmark::Mot17, Split::ValHalf).unwrap();
    assert_eq!(
        (d.num_timesteps, d.num_gt_dets(), d.num_tracker_dets()),
        (4, 4, 4)
    );
    let m = evaluate(&d).unwrap();
    assert_eq!((m.clear.counts.id_switches, m.clear.counts.frames), (3, 4));
}

#[test]
fn clear_counts_switches_and_fragments() {
    // One gt track over 5 frames: tracked by id 0, missed, tracked by id 1, then 1 again, then 0.
    let frames = [Some(0), None, Some(1), Some(1), Some(0)].map(|t: Option<u32>| match t {
        Some(t) => (vec![0], vec![t], vec![0.8]),
        None => (vec![0], vec![], vec![]),
    });
    let d = SeqData::from_frames("x", frames).unwrap();
    let m = evaluate(&d).unwrap();
    let c = m.clear.counts;
    assert_eq!(
        (c.true_pos, c.false_neg, c.false_pos, c.id_switches),
        (4, 1, 0, 2)
    );
    // Tracked in exactly 80% of its frames: partially, not mostly, tracked.
    assert_eq!(
        (
            c.mostly_tracked,
            c.partially_tracked,
            c.fragmentations,
            c.frames
        ),
        (0, 1, 0, 5)
    );
    assert!((m.clear.mota - 2.0 / 5.0).abs() < 1e-15);
    assert!((m.clear.motp - 0.8).abs() < 1e-15);
    assert_eq!(
        (m.identity.idtp, m.identity.idfn, m.identity.idfp),
        (2, 3, 2)
    );
    // A frame below IoU 0.5 interrupts the track: one fragmentation.
    let d =
        SeqData::from_frames("x", [0.9, 0.3, 0.9].map(|s| (vec![0], vec![0], vec![s]))).unwrap();
    let c = evaluate(&d).unwrap().clear.counts;
    assert_eq!((c.true_pos, c.fragmentations, c.id_switches), (2, 1, 0));
}

#[test]
fn dense_frames_keep_their_name_and_drop_zeros() {
    let d = SeqData::from_frames("seq", [(vec![0, 1], vec![0], vec![0.0, 0.4])]).unwrap();
    assert_eq!(d.name, "seq");
    let sim = d.frame(0).unwrap().similarity;
    assert_eq!(
        (sim.values, sim.col_idx, sim.row_ends),
        (&[0.4][..], &[0][..], &[0, 1][..])
    );
}

#[test]
fn empty_sides_follow_trackeval() {
    let d = SeqData::from_frames("x", [(vec![0], vec![], vec![])]).unwrap();
    let m = evaluate(&d).unwrap();
    assert_eq!(
        (
            m.clear.counts.false_neg,
            m.clear.counts.mostly_lost,
            m.clear.counts.frames
        ),
        (1, 1, 0)
    );
    assert_eq!(
        (m.clear.ml_ratio, m.hota.loc_a0(), m.hota.hota0()),
        (1.0, 1.0, 0.0)
    );
    assert_eq!(m.hota.fn_, [1.0; NUM_ALPHAS]);
    let d = SeqData::from_frames("x", [(vec![], vec![0], vec![])]).unwrap();
    let m = evaluate(&d).unwrap();
    assert_eq!(
        (m.clear.counts.false_pos, m.clear.mota, m.identity.idfp),
        (1, 0.0, 1)
    );
}

/// TrackEval's dense `(G + T)^2` identity assignment, for comparison with the sparse one.
pub(super) fn dense_idtp(d: &SeqData) -> u64 {
    let (g, t) = (d.num_gt_ids, d.num_tracker_ids);
    let mut pm = vec![0.0; g * t];
    let (mut gc, mut tc) = (vec![0.0; g], vec![0.0; t]);
    for f in d.frames() {
        for (i, &gi) in f.gt_ids.iter().enumerate() {
            for (j, &tj) in f.tracker_ids.iter().enumerate() {
                pm[gi as usize * t + tj as usize] +=
                    f64::from(u8::from(f.similarity.get(i, j) >= 0.5));
            }
        }
        f.gt_ids.iter().for_each(|&i| gc[i as usize] += 1.0);
        f.tracker_ids.iter().for_each(|&j| tc[j as usize] += 1.0);
    }
    let n = g + t;
    let mut cost = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..n {
            cost[r * n + c] = match (r < g, c < t) {
                (true, true) => gc[r] + tc[c] - 2.0 * pm[r * t + c],
                (true, false) => {
                    if c - t == r {
                        gc[r]
                    } else {
                        1e10
                    }
                }
                (false, true) => {
                    if r - g == c {
                        tc[c]
                    } else {
                        1e10
                    }
                }
                (false, false) => 0.0,
            };
        }
    }
    let fn_total: f64 = linear_sum_assignment(&cost, n, n)
        .unwrap()
        .iter()
        .map(|&(r, c)| {
            if r < g {
                if c < t { gc[r] - pm[r * t + c] } else { gc[r] }
            } else {
                0.0
            }
        })
        .sum();
    (gc.iter().sum::<f64>() - fn_total) as u64
}

#[test]
fn sparse_identity_equals_dense() {
    let mut state = 1u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    };
    for _ in 0..50 {
        let mut gt = Vec::new();
        let mut tr = Vec::new();
        for f in 1..=6 {
            for id in 0..5 {
                if next() < 0.8 {
                    gt.push(rec(f, id, 30.0 * id as f64, 10.0, 1.0, 1));
                }
                if next() < 0.8 {
                    let x = 30.0 * (next() * 5.0).floor() + 6.0 * next();
                    tr.push(rec(
                        f,
                        (next() * 7.0) as i64 + 10 * i64::from(id == 0),
                        x,
                        10.0,
                        1.0,
                        1,
                    ));
                }
            }
        }
        tr.sort_by_key(|r| (r.frame, r.id));
        tr.dedup_by_key(|r| (r.frame, r.id));
        let d = prepare_sequence(&info(6), &gt, &tr, Benchmark::Mot17, Split::Full).unwrap();
        assert_eq!(evaluate(&d).unwrap().identity.idtp, dense_idtp(&d));
    }
}

#[test]
fn matcher_shortcut_keeps_scipy_positive_pairs() {
    let mut state = 9u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut matcher = matching::Matcher::default();
    for case in 0..2000 {
        let (rows, cols) = (1 + (next() * 7.0) as usize, 1 + (next() * 7.0) as usize);
        let density = [0.05, 0.15, 0.4][case % 3];
        let score: Vec<f64> = (0..rows * cols)
            .map(|_| if next() < density { 0.5 + next() } else { 0.0 })
            .collect();
        let out = matcher.solve_dense(&score, rows, cols);
        assert_eq!(out, scipy_positive(&score, rows, cols), "case {case}");
    }
}
