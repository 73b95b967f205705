//! Reference test of the preprocessing: a plain dense transcription of TrackEval's
//! `MotChallenge2DBox.get_preprocessed_seq_data` and `_BaseDataset._calculate_box_ious`
//! (`trackeval/datasets/mot_challenge_2d_box.py`, `_base_dataset.py`) is compared with
//! [`prepare_sequence`] on seeded random sequences: every frame's ids and every IoU, bit for bit.
//!
//! The sequences are built to reach each rule: records out of frame order and outside the
//! sequence, zero-marked and non-pedestrian gt, distractors alone and contested (ties and chains
//! longer than the matcher's exhaustive search), degenerate and inverted boxes, a far box that
//! widens the sweep, every benchmark and both splits.

use super::tests::info;
use super::tests_reference::lcg;
use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::io::MotRecord;

const EPS: f64 = f64::EPSILON;

/// One reference frame: raw gt ids, raw tracker ids (after removal) and the dense IoUs.
type RawFrame = (Vec<i64>, Vec<i64>, Vec<f64>);

/// `_calculate_box_ious` on xywh boxes: dense, corners as `x + w`, the epsilon guards as written.
fn dense_ious(gt: &[MotRecord], tr: &[MotRecord]) -> Vec<f64> {
    let corners = |r: &MotRecord| [r.x, r.y, r.x + r.w, r.y + r.h];
    let area = |b: [f64; 4]| (b[2] - b[0]) * (b[3] - b[1]);
    let mut out = Vec::with_capacity(gt.len() * tr.len());
    for g in gt {
        let a = corners(g);
        for t in tr {
            let b = corners(t);
            let inter_w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
            let inter_h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
            let mut inter = inter_w * inter_h;
            let mut union = area(a) + area(b) - inter;
            if area(a) <= EPS || area(b) <= EPS || union <= EPS {
                inter = 0.0;
            }
            if union <= EPS {
                union = 1.0;
            }
            out.push(inter / union);
        }
    }
    out
}

/// TrackEval's per-frame preprocessing of one frame's rows (in file order).
fn reference_frame(gt: &[MotRecord], tr: &[MotRecord], bench: Benchmark) -> RawFrame {
    let sim = dense_ious(gt, tr);
    let mot15 = bench == Benchmark::Mot15;
    let mut distractors = vec![2, 7, 8, 12];
    if bench == Benchmark::Mot20 {
        distractors.push(6);
    }
    let mut remove = vec![false; tr.len()];
    if !mot15 && !gt.is_empty() && !tr.is_empty() {
        let negated: Vec<f64> = sim
            .iter()
            .map(|&s| if s < 0.5 - EPS { -0.0 } else { -s })
            .collect();
        for (r, c) in linear_sum_assignment(&negated, gt.len(), tr.len()).unwrap() {
            let matched = -negated[r * tr.len() + c] > EPS;
            if matched && distractors.contains(&gt[r].class) {
                remove[c] = true;
            }
        }
    }
    let keep: Vec<usize> = (0..gt.len())
        .filter(|&i| (gt[i].conf as i64) != 0 && (mot15 || gt[i].class == 1))
        .collect();
    let cols: Vec<usize> = (0..tr.len()).filter(|&j| !remove[j]).collect();
    let ious = keep
        .iter()
        .flat_map(|&i| {
            cols.iter()
                .map(|&j| sim[i * tr.len() + j])
                .collect::<Vec<_>>()
        })
        .collect();
    let gt_ids = keep.iter().map(|&i| gt[i].id).collect();
    (gt_ids, cols.iter().map(|&j| tr[j].id).collect(), ious)
}

/// The 1-based frames of a sequence of `len` frames that `split` evaluates.
fn frame_numbers(len: u32, split: Split) -> Vec<u32> {
    match split {
        Split::Full => (1..=len).collect(),
        Split::ValHalf => (len / 2 + 2..=len).collect(),
    }
}

/// The records of frame `f`, in file order.
fn rows_of(all: &[MotRecord], f: u32) -> Vec<MotRecord> {
    all.iter().filter(|r| r.frame == f).copied().collect()
}

/// The raw frames of a sequence of `len` frames under `split`, each frame's rows in file order.
fn reference(
    len: u32,
    gt: &[MotRecord],
    tr: &[MotRecord],
    bench: Benchmark,
    split: Split,
) -> Vec<RawFrame> {
    frame_numbers(len, split)
        .into_iter()
        .map(|f| reference_frame(&rows_of(gt, f), &rows_of(tr, f), bench))
        .collect()
}

/// Position of each raw id among the sorted distinct ids of all frames (TrackEval's relabelling).
fn relabelled(frames: &[RawFrame], side: fn(&RawFrame) -> &Vec<i64>) -> (Vec<Vec<u32>>, usize) {
    let mut used: Vec<i64> = frames.iter().flat_map(|f| side(f).clone()).collect();
    used.sort_unstable();
    used.dedup();
    let ids = frames
        .iter()
        .map(|f| {
            side(f)
                .iter()
                .map(|id| used.binary_search(id).unwrap() as u32)
                .collect()
        })
        .collect();
    (ids, used.len())
}

/// A seeded box record: clustered positions on a coarse grid (so that overlaps, exact ties and
/// chains of IoUs at least 0.5 are common), with degenerate, inverted, wide and far boxes mixed in.
fn random_box(next: &mut impl FnMut() -> f64, frame: u32, id: i64, chain: bool) -> MotRecord {
    let pick = |v: f64, options: &[f64]| options[(v * options.len() as f64) as usize];
    let (x, w) = if chain {
        // Width 10 at steps of 2: neighbours overlap by 0.67, two steps apart by 0.43.
        (2.0 * (next() * 24.0).floor(), 10.0)
    } else {
        let cluster = 40.0 * (next() * 4.0).floor();
        let jitter = pick(next(), &[0.0, 0.0, 1.0, 2.5, 4.0, 7.0]);
        let w = pick(
            next(),
            &[10.0, 10.0, 10.0, 12.0, 20.0, 30.0, 0.0, -4.0, 1e-9],
        );
        (cluster + jitter, w)
    };
    let x = if next() < 0.02 { 1.0e6 + x } else { x };
    let h = pick(next(), &[10.0, 10.0, 10.0, 11.0, 0.0, -3.0, 1e-8]);
    let y = pick(next(), &[0.0, 0.0, 1.0, -2.0]);
    let conf = pick(next(), &[1.0, 1.0, 1.0, 0.0, 0.4, -0.7, 2.0, -1.0]);
    MotRecord {
        frame,
        id,
        x,
        y,
        w: if x > 1.0e5 { 200.0 } else { w },
        h,
        conf,
        class: 1,
        visibility: -1.0,
    }
}

/// A seeded sequence of `len` frames (records for frames `0..=len + 1`, shuffled).
fn random_sequence<F: FnMut() -> f64>(next: &mut F, len: u32) -> (Vec<MotRecord>, Vec<MotRecord>) {
    let (mut gt, mut tr) = (Vec::new(), Vec::new());
    let gt_pool = [
        -3i64, 0, 1, 2, 3, 4, 5, 7, 9, 11, 12, 20, 30, 40, 55, 70, 90, 1000,
    ];
    let tr_pool: Vec<i64> = (0..30).map(|k| 3 * k - 10).collect();
    for frame in 0..=len + 1 {
        let chain = next() < 0.15;
        let presence = 0.2 + 0.7 * next();
        // Some frames lie wholly left of 0, far out (where the sweep's relative margin
        // counts), or shrunk below one pixel (where its absolute margin would not do).
        let (offset, scale) = [
            (0.0, 1.0),
            (0.0, 1.0),
            (0.0, 1.0),
            (-500.0, 1.0),
            (1e11, 1.0),
        ]
        .get((next() * 6.0) as usize)
        .copied()
        .unwrap_or((0.0, 0.02));
        let random_box = |next: &mut F, frame, id, chain| {
            let r = random_box(next, frame, id, chain);
            MotRecord {
                x: offset + scale * r.x,
                y: scale * r.y,
                w: scale * r.w,
                h: scale * r.h,
                ..r
            }
        };
        for &id in &gt_pool {
            if next() >= presence {
                continue;
            }
            let mut r = random_box(next, frame, id, chain);
            let class = [1, 1, 1, 1, 2, 7, 8, 12, 6, 3, 13];
            r.class = class[(next() * class.len() as f64) as usize];
            gt.push(r);
        }
        for &id in &tr_pool {
            if next() >= presence {
                continue;
            }
            let mut r = random_box(next, frame, id, chain);
            r.class = [1, 1, -1, 0][(next() * 4.0) as usize];
            tr.push(r);
        }
    }
    for rows in [&mut gt, &mut tr] {
        // Fisher-Yates: frames interleave in file order, as nothing in the format forbids.
        for i in (1..rows.len()).rev() {
            rows.swap(i, (next() * (i + 1) as f64) as usize);
        }
    }
    (gt, tr)
}

#[test]
fn preprocessing_equals_a_dense_transcription_of_trackeval() {
    let mut next = lcg(0x005e_ed0f_9e57);
    let benches = [
        Benchmark::Mot15,
        Benchmark::Mot16,
        Benchmark::Mot17,
        Benchmark::Mot20,
    ];
    let (mut removed, mut contested, mut dropped_gt, mut mot20_only) = (0, 0, 0, 0);
    for case in 0..400 {
        let len = [1, 2, 3, 6, 9][case % 5];
        let bench = benches[(case / 5) % 4];
        let split = if case % 3 == 0 {
            Split::ValHalf
        } else {
            Split::Full
        };
        let (gt, tr) = random_sequence(&mut next, len);
        let got = prepare_sequence(&info(len), &gt, &tr, bench, split).unwrap();
        let want = reference(len, &gt, &tr, bench, split);
        let (gt_ids, num_gt) = relabelled(&want, |f| &f.0);
        let (tr_ids, num_tr) = relabelled(&want, |f| &f.1);
        let at = format!("case {case} ({bench:?}, {split:?}, {len} frames)");
        assert_eq!(got.num_timesteps, want.len(), "{at}");
        assert_eq!(
            (got.num_gt_ids, got.num_tracker_ids),
            (num_gt, num_tr),
            "{at}"
        );
        assert_eq!(got.frame(want.len()).map(|f| f.gt_ids.len()), None, "{at}");
        for (t, (raw, frame)) in want.iter().zip(got.frames()).enumerate() {
            assert_eq!(frame.gt_ids, gt_ids[t], "{at} frame {t}");
            assert_eq!(frame.tracker_ids, tr_ids[t], "{at} frame {t}");
            assert_eq!(frame.similarity.rows(), raw.0.len(), "{at} frame {t}");
            // `==` on f64: bit-equal, except that 0 and -0 are both "no overlap".
            assert!(frame.similarity.to_dense() == raw.2, "{at} frame {t}");
            // Only positive IoUs are stored (the sparse form's invariant).
            assert!(frame.similarity.values.iter().all(|&v| v > 0.0), "{at}");
        }
        // Counts of what the cases reach, from the reference alone.
        for (f, raw) in frame_numbers(len, split).into_iter().zip(&want) {
            let (g, t) = (rows_of(&gt, f), rows_of(&tr, f));
            let kept = &raw.1;
            removed += t.len() - kept.len();
            dropped_gt += g.len() - raw.0.len();
            let sim = dense_ious(&g, &t);
            let positive = |i: usize| {
                (0..t.len())
                    .filter(|&j| sim[i * t.len() + j] >= 0.5)
                    .count()
            };
            let distractor = |c: i64| [2, 7, 8, 12].contains(&c);
            if (0..g.len()).any(|i| distractor(g[i].class) && positive(i) > 1) {
                contested += usize::from(bench != Benchmark::Mot15);
            }
            if bench == Benchmark::Mot20 {
                let (_, as_mot17, _) = reference_frame(&g, &t, Benchmark::Mot17);
                mot20_only += usize::from(as_mot17.len() != kept.len());
            }
        }
    }
    assert!(removed > 400 && contested > 100, "{removed} {contested}");
    assert!(
        dropped_gt > 4000 && mot20_only > 20,
        "{dropped_gt} {mot20_only}"
    );
}

#[test]
fn an_iou_of_exactly_half_minus_eps_still_matches_a_distractor() {
    // gt [0, 1] x [0, 1] and a box of width 0.5 - eps inside it: inter 0.5 - eps, union
    // (1 + (0.5 - eps)) - (0.5 - eps) = 1 exactly, so the IoU is 0.5 - eps, which TrackEval's
    // cut (`< 0.5 - eps` to 0) keeps. Against a distractor the box is removed; the pedestrian
    // keeps its box.
    let unit = |id, w, class| MotRecord {
        frame: 1,
        id,
        x: 0.0,
        y: 0.0,
        w,
        h: 1.0,
        conf: 1.0,
        class,
        visibility: -1.0,
    };
    let tr = [unit(1, 0.5 - EPS, 1)];
    for (class, kept) in [(8, 0), (1, 1)] {
        let gt = [unit(1, 1.0, class)];
        assert_eq!(dense_ious(&gt, &tr), [0.5 - EPS]);
        assert_eq!(reference_frame(&gt, &tr, Benchmark::Mot17).1.len(), kept);
        let d = prepare_sequence(&info(1), &gt, &tr, Benchmark::Mot17, Split::Full).unwrap();
        assert_eq!(d.frame(0).unwrap().tracker_ids.len(), kept, "class {class}");
    }
}
