//! Property tests of the evaluation metrics on random tracks: a perfect tracker scores 100,
//! every ratio stays in range, counts are consistent, and relabelling ids changes nothing.

use crowdsort::eval::{Benchmark, Metrics, Split, evaluate, prepare_sequence};
use crowdsort::io::{MotRecord, SeqInfo};
use proptest::prelude::*;

const FRAMES: u32 = 6;

fn info() -> SeqInfo {
    SeqInfo {
        name: "PROP".into(),
        im_dir: "img1".into(),
        frame_rate: 30.0,
        seq_length: FRAMES,
        im_width: 1920,
        im_height: 1080,
        im_ext: ".jpg".into(),
    }
}

fn record(frame: u32, id: i64, b: (f64, f64, f64, f64)) -> MotRecord {
    let (x, y, w, h) = b;
    MotRecord {
        frame,
        id,
        x,
        y,
        w,
        h,
        conf: 1.0,
        class: 1,
        visibility: 1.0,
    }
}

/// Up to 5 ids over `FRAMES` frames, each present or not in each frame. With `separate`, each
/// id keeps to its own 200-pixel column so that boxes of different ids never overlap.
fn tracks(separate: bool) -> impl Strategy<Value = Vec<MotRecord>> {
    let cell = (
        any::<bool>(),
        0.0..60.0f64,
        0.0..400.0f64,
        5.0..100.0f64,
        5.0..150.0f64,
    );
    prop::collection::vec(prop::collection::vec(cell, FRAMES as usize), 1..=5).prop_map(
        move |ids| {
            let mut out = Vec::new();
            for (id, cells) in ids.iter().enumerate() {
                for (f, &(present, dx, y, w, h)) in cells.iter().enumerate() {
                    let x = if separate {
                        200.0 * id as f64 + dx
                    } else {
                        3.0 * dx
                    };
                    if present {
                        out.push(record(f as u32 + 1, id as i64 + 1, (x, y, w, h)));
                    }
                }
            }
            out
        },
    )
}

fn eval(gt: &[MotRecord], tr: &[MotRecord]) -> Metrics {
    let data = prepare_sequence(&info(), gt, tr, Benchmark::Mot17, Split::Full).unwrap();
    evaluate(&data).unwrap()
}

proptest! {
    #[test]
    fn perfect_tracker_scores_100(gt in tracks(true)) {
        prop_assume!(!gt.is_empty());
        let m = eval(&gt, &gt);
        for name in ["HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA", "OWTA",
            "HOTA(0)", "LocA(0)", "HOTALocA(0)", "MOTA", "MOTP", "MODA", "CLR_Re", "CLR_Pr",
            "MTR", "sMOTA", "IDF1", "IDR", "IDP"] {
            let v = m.field(name).unwrap();
            prop_assert!((v - 100.0).abs() < 1e-9, "{} = {}", name, v);
        }
        // (Frag may be non-zero: TrackEval counts a gap in the gt track as a fragmentation.)
        for name in ["CLR_FN", "CLR_FP", "IDSW", "IDFN", "IDFP", "PT", "ML"] {
            prop_assert_eq!(m.field(name).unwrap(), 0.0, "{}", name);
        }
    }

    #[test]
    fn ratios_in_range_and_counts_consistent(gt in tracks(false), tr in tracks(false)) {
        let m = eval(&gt, &tr);
        for (name, v) in m.summary() {
            let v = v.as_f64();
            prop_assert!(v.is_finite(), "{} = {}", name, v);
            match name {
                "MOTA" | "MODA" | "sMOTA" => prop_assert!(v <= 100.0 + 1e-9, "{} = {}", name, v),
                "CLR_TP" | "CLR_FN" | "CLR_FP" | "IDSW" | "MT" | "PT" | "ML" | "Frag" | "IDTP"
                | "IDFN" | "IDFP" | "Dets" | "GT_Dets" | "IDs" | "GT_IDs" => prop_assert!(v >= 0.0),
                _ => prop_assert!((0.0..=100.0 + 1e-9).contains(&v), "{} = {}", name, v),
            }
        }
        let f = |n| m.field(n).unwrap();
        prop_assert_eq!(f("CLR_TP") + f("CLR_FN"), f("GT_Dets"));
        prop_assert_eq!(f("CLR_TP") + f("CLR_FP"), f("Dets"));
        prop_assert_eq!(f("IDTP") + f("IDFN"), f("GT_Dets"));
        prop_assert_eq!(f("IDTP") + f("IDFP"), f("Dets"));
        prop_assert_eq!(f("MT") + f("PT") + f("ML"), f("GT_IDs"));
        prop_assert_eq!(f("Dets"), tr.len() as f64);
    }

    #[test]
    fn relabelling_ids_changes_nothing(
        gt in tracks(false),
        tr in tracks(false),
        perm in Just((1..=5i64).collect::<Vec<_>>()).prop_shuffle(),
        offset in 0i64..10_000,
    ) {
        let base = eval(&gt, &tr);
        let relabel = |rows: &[MotRecord]| -> Vec<MotRecord> {
            rows.iter().map(|r| MotRecord { id: perm[(r.id - 1) as usize] + offset, ..*r }).collect()
        };
        for m in [eval(&gt, &relabel(&tr)), eval(&relabel(&gt), &tr)] {
            for ((name, a), (_, b)) in base.detailed().into_iter().zip(m.detailed()) {
                let (a, b) = (a.as_f64(), b.as_f64());
                prop_assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{}: {} vs {}", name, a, b);
            }
        }
    }
}
