//! One contract suite run over every tracker (as BoxMOT does for its trackers): empty frames,
//! reset, unique ids, determinism, declared stages, bad input, and sane boxes. Inputs are the
//! built-in demo detections, embeddings and warps (assets/demo), so no shared data
//! is needed.

use std::collections::HashSet;
use std::path::PathBuf;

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
        .map(|k| trackers::build(k, None, fps).unwrap())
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
        let mut fresh = trackers::build(t.name().parse().unwrap(), None, fps).unwrap();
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
