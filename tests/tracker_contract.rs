//! One contract suite run over every tracker (as BoxMOT does for its trackers): empty frames,
//! reset, unique ids, determinism, declared stages, bad input, and sane boxes. Inputs are the
//! built-in demo detections, embeddings and warps (assets/demo), so no shared data
//! is needed.

use std::collections::HashSet;
use std::path::PathBuf;

use crowdsort::compute::SharedBackend;
use crowdsort::io::{self, MotRecord};
use crowdsort::trackers::{
    self, Detections, FrameInput, SequenceDetections, Tracker, TrackerKind, run_sequence,
};

fn demo(seq: &str) -> (f64, SequenceDetections) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/demo/gt")
        .join(seq);
    let info = io::read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let recs = io::read_detections(&dir.join("det/det.txt")).unwrap();
    let mut s = SequenceDetections::from_records(&recs, info.seq_length, None).unwrap();
    let npy = io::npy::read_npy_f32(&dir.join("reference/features.npy")).unwrap();
    io::npy::attach_embeddings(&mut s, npy).unwrap();
    s.warps =
        Some(io::warps::read_warps(&dir.join("reference/ecc.json"), seq, info.seq_length).unwrap());
    (info.frame_rate, s)
}

/// Every tracker, with thresholds the demo's 0.3..1.0 scores can reach.
fn all_trackers(fps: f64) -> Vec<Box<dyn Tracker>> {
    TrackerKind::ALL
        .into_iter()
        .map(|k| trackers::build(k, None, fps, &SharedBackend::cpu()).unwrap())
        .collect()
}

fn empty_frame(frame: u32) -> FrameInput<'static> {
    FrameInput {
        frame,
        detections: Detections {
            tlwh: &[],
            scores: &[],
            embeddings: Some(&[]),
            embedding_dim: 16,
        },
        warp: None,
    }
}

#[test]
fn empty_frames_give_no_tracks() {
    for mut t in all_trackers(30.0) {
        for f in 1..=5 {
            let out = t.update(&empty_frame(f)).unwrap();
            assert!(out.is_empty(), "{}", t.name());
        }
    }
}

#[test]
fn ids_are_unique_per_frame_and_boxes_sane() {
    let (fps, seq) = demo("DEMO-02");
    for mut t in all_trackers(fps) {
        let rows = run_sequence(t.as_mut(), &seq).unwrap();
        assert!(!rows.is_empty(), "{} reported nothing", t.name());
        let mut seen = HashSet::new();
        for r in &rows {
            assert!(
                seen.insert((r.frame, r.id)),
                "{}: id {} twice in frame {}",
                t.name(),
                r.id,
                r.frame
            );
            assert!(r.id >= 1);
            assert!(
                r.w > 0.0 && r.h > 0.0 && r.x.is_finite() && r.y.is_finite(),
                "{}: {r:?}",
                t.name()
            );
        }
    }
}

#[test]
fn runs_are_deterministic_and_reset_restarts_ids() {
    let (fps, seq) = demo("DEMO-01");
    for mut t in all_trackers(fps) {
        let a = run_sequence(t.as_mut(), &seq).unwrap();
        // run_sequence resets first: the same tracker object must give identical output.
        let b = run_sequence(t.as_mut(), &seq).unwrap();
        assert_eq!(a, b, "{}", t.name());
        let mut fresh =
            trackers::build(t.name().parse().unwrap(), None, fps, &SharedBackend::cpu()).unwrap();
        let c = run_sequence(fresh.as_mut(), &seq).unwrap();
        assert_eq!(a, c, "{}", t.name());
    }
}

#[test]
fn trackers_follow_the_demo_crowd() {
    // The demo's gt has 24 pedestrians in DEMO-01; every tracker should produce a sensible
    // number of identities (not one per box, not a handful) and score well above chance.
    let (fps, seq) = demo("DEMO-01");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/demo/gt/DEMO-01");
    let info = io::read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let gt = io::read_gt(&dir.join("gt/gt.txt"), info.seq_length).unwrap();
    for mut t in all_trackers(fps) {
        let rows: Vec<MotRecord> = run_sequence(t.as_mut(), &seq).unwrap();
        let ids: HashSet<i64> = rows.iter().map(|r| r.id).collect();
        eprintln!("{}: {} rows, {} ids", t.name(), rows.len(), ids.len());
        assert!(
            ids.len() <= rows.len() / 5,
            "{}: {} ids for {} rows",
            t.name(),
            ids.len(),
            rows.len()
        );
        let data = crowdsort::eval::prepare_sequence(
            &info,
            &gt,
            &rows,
            crowdsort::eval::Benchmark::Mot17,
            crowdsort::eval::Split::Full,
        )
        .unwrap();
        let m = crowdsort::eval::evaluate(&data).unwrap();
        let hota = m
            .summary()
            .into_iter()
            .find(|(k, _)| *k == "HOTA")
            .unwrap()
            .1
            .as_f64();
        eprintln!("{}: HOTA {hota:.2}", t.name());
        assert!(hota > 25.0, "{}: HOTA {hota}", t.name());
    }
}

#[test]
fn every_tracker_declares_its_stages() {
    for t in all_trackers(30.0) {
        let stages = t.stages();
        assert!(!stages.is_empty(), "{}", t.name());
        for s in stages {
            assert!(!s.name.is_empty() && !s.cost.is_empty(), "{}", t.name());
            assert!(s.threshold.is_finite(), "{}: {}", t.name(), s.name);
        }
    }
}

#[test]
fn bad_detections_are_errors_not_panics() {
    let boxes = [[10.0, 10.0, f32::NAN, 20.0]];
    let scores = [0.9];
    let emb = [1.0f32; 16];
    for mut t in all_trackers(30.0) {
        let input = FrameInput {
            frame: 1,
            detections: Detections {
                tlwh: &boxes,
                scores: &scores,
                embeddings: Some(&emb),
                embedding_dim: 16,
            },
            warp: None,
        };
        assert!(t.update(&input).is_err(), "{} accepted a NaN box", t.name());
    }
}

/// A frame holding the given boxes, each with score 0.95 and its own fixed embedding.
fn frame_with<'a>(
    frame: u32,
    boxes: &'a [[f32; 4]],
    scores: &'a [f32],
    emb: &'a [f32],
) -> FrameInput<'a> {
    FrameInput {
        frame,
        detections: Detections {
            tlwh: boxes,
            scores,
            embeddings: Some(emb),
            embedding_dim: 16,
        },
        warp: None,
    }
}

fn unit_embedding(k: usize) -> Vec<f32> {
    let mut e = vec![0.0f32; 16];
    e[k % 16] = 1.0;
    e
}

#[test]
fn one_box_moving_steadily_keeps_one_id() {
    let emb = unit_embedding(3);
    for mut t in all_trackers(30.0) {
        let mut ids = HashSet::new();
        for f in 1..=40u32 {
            let b = [[100.0 + 4.0 * f as f32, 200.0, 50.0, 120.0]];
            for o in t.update(&frame_with(f, &b, &[0.95], &emb)).unwrap() {
                ids.insert(o.id);
            }
        }
        assert_eq!(ids.len(), 1, "{}: ids {ids:?}", t.name());
    }
}

#[test]
fn non_consecutive_frame_numbers_are_accepted() {
    let emb = unit_embedding(5);
    for mut t in all_trackers(30.0) {
        let mut reported = 0;
        for (k, f) in [1u32, 2, 3, 7, 8, 20, 21, 22, 23].into_iter().enumerate() {
            let b = [[300.0 + 2.0 * k as f32, 100.0, 40.0, 100.0]];
            reported += t.update(&frame_with(f, &b, &[0.95], &emb)).unwrap().len();
        }
        assert!(reported > 0, "{}", t.name());
    }
}

#[test]
fn ids_are_never_reused_after_a_track_ends() {
    let (ea, eb) = (unit_embedding(1), unit_embedding(9));
    for mut t in all_trackers(30.0) {
        let mut first = HashSet::new();
        for f in 1..=20u32 {
            let b = [[100.0 + 3.0 * f as f32, 100.0, 50.0, 120.0]];
            first.extend(
                t.update(&frame_with(f, &b, &[0.95], &ea))
                    .unwrap()
                    .iter()
                    .map(|o| o.id),
            );
        }
        for f in 21..=120u32 {
            t.update(&empty_frame(f)).unwrap();
        }
        let mut second = HashSet::new();
        for f in 121..=140u32 {
            let b = [[900.0 - 3.0 * f as f32, 400.0, 60.0, 140.0]];
            second.extend(
                t.update(&frame_with(f, &b, &[0.95], &eb))
                    .unwrap()
                    .iter()
                    .map(|o| o.id),
            );
        }
        assert!(!first.is_empty() && !second.is_empty(), "{}", t.name());
        assert!(
            first.is_disjoint(&second),
            "{}: {first:?} reused in {second:?}",
            t.name()
        );
    }
}

#[test]
fn negative_boxes_and_mismatched_lengths_are_rejected() {
    let emb = unit_embedding(0);
    for mut t in all_trackers(30.0) {
        let neg = [[10.0, 10.0, -5.0, 20.0]];
        let e = t
            .update(&frame_with(1, &neg, &[0.9], &emb))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("detection 0") && e.contains("frame 1"),
            "{}: {e}",
            t.name()
        );
        let ok = [[10.0, 10.0, 5.0, 20.0]];
        assert!(
            t.update(&frame_with(2, &ok, &[0.9, 0.8], &emb)).is_err(),
            "{}",
            t.name()
        );
    }
}
