//! ByteTrack parity with the official ifzhang/ByteTrack on public detections, scored with
//! crate::eval (TrackEval-exact). The reference figures come from the official tracker fed every
//! frame, detections in file order. The official MOT17 evaluator builds `BYTETracker(args)`
//! without a frame rate, i.e. with 30 fps for every sequence; that is the reference setting
//! ([`FrameRate::Official30`]). Constructing the tracker with seqinfo's rate changes the lost-track
//! buffer of MOT17-05 (14 fps) and MOT17-13 (25 fps) and is checked against the same figures
//! with the looser parity tolerance.

mod common;

use common::shared_path;
use crowdsort::eval::{Benchmark, Metrics, Split, evaluate_all, prepare_sequence};
use crowdsort::io::{read_detections, read_gt, read_seqinfo};
use crowdsort::trackers::bytetrack::{ByteTrack, ByteTrackConfig};
use crowdsort::trackers::{SequenceDetections, run_sequence};

const MOT17: [&str; 7] = ["02", "04", "05", "09", "10", "11", "13"];
const MOT15: [&str; 3] = ["ADL-Rundle-6", "TUD-Campus", "PETS09-S3MF1"];

/// Which frame rate the tracker is constructed with.
#[derive(Clone, Copy, Debug)]
enum FrameRate {
    /// 30 fps everywhere, as the official evaluator does.
    Official30,
    /// `frameRate` from seqinfo.ini.
    SeqInfo,
}

/// Tracks every sequence folder in `seqs` with detections `det` (relative to the folder) and
/// returns the combined metrics.
fn track_and_score(
    seqs: &[std::path::PathBuf],
    det: &str,
    config: &ByteTrackConfig,
    fps: FrameRate,
    benchmark: Benchmark,
) -> Metrics {
    let data: Vec<_> = seqs
        .iter()
        .map(|dir| {
            let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
            let dets = read_detections(&dir.join(det)).unwrap();
            let seq = SequenceDetections::from_records(&dets, info.seq_length, None).unwrap();
            let rate = match fps {
                FrameRate::Official30 => 30.0,
                FrameRate::SeqInfo => info.frame_rate,
            };
            let mut tracker = ByteTrack::new(config.clone(), rate).unwrap();
            let rows = run_sequence(&mut tracker, &seq).unwrap();
            let gt = read_gt(&dir.join("gt/gt.txt"), info.seq_length).unwrap();
            prepare_sequence(&info, &gt, &rows, benchmark, Split::Full).unwrap()
        })
        .collect();
    Metrics::combine(&evaluate_all(&data).unwrap())
}

/// Prints the headline figures and asserts each `(name, target, tolerance)`.
fn check(label: &str, m: &Metrics, targets: &[(&str, f64, f64)]) {
    let names = [
        "HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "CLR_FP", "CLR_FN",
    ];
    let line: Vec<String> = names
        .iter()
        .map(|n| format!("{n} {:.3}", m.field(n).unwrap()))
        .collect();
    eprintln!("{label}: {}", line.join(" "));
    for &(name, target, tol) in targets {
        let v = m.field(name).unwrap();
        assert!(
            (v - target).abs() <= tol,
            "{label}: {name} {v:.3}, target {target} ± {tol}"
        );
    }
}

/// Tracks the seven MOT17 train sequences with `det` ("FRCNN" or "DPM") public detections and
/// the default configuration; `None` when the shared data is absent.
fn mot17(det: &str, fps: FrameRate) -> Option<Metrics> {
    let root = shared_path("data/MOT17")?;
    let dirs: Vec<_> = MOT17
        .iter()
        .map(|s| root.join(format!("MOT17-{s}-{det}")))
        .collect();
    let c = ByteTrackConfig::default();
    Some(track_and_score(
        &dirs,
        "det/det.txt",
        &c,
        fps,
        Benchmark::Mot17,
    ))
}

#[test]
fn mot17_frcnn_matches_official() {
    let Some(m) = mot17("FRCNN", FrameRate::Official30) else {
        return;
    };
    // Official ByteTrack (30 fps, the MOT17 evaluation's setting) scored by TrackEval gives
    // HOTA 47.275, MOTA 49.503, IDF1 54.962 (3 decimals: within 0.0015). The other fields
    // are regression pins of crowdsort's own output (README parity table).
    let at_30 = [
        ("HOTA", 47.275, 0.0015),
        ("MOTA", 49.503, 0.0015),
        ("IDF1", 54.962, 0.0015),
        ("DetA", 44.243, 0.0005),
        ("AssA", 50.749, 0.0005),
        ("IDSW", 541.0, 0.0),
        ("CLR_FP", 1584.0, 0.0),
        ("CLR_FN", 54582.0, 0.0),
    ];
    check("MOT17 FRCNN, 30 fps", &m, &at_30);
    let Some(m) = mot17("FRCNN", FrameRate::SeqInfo) else {
        return;
    };
    // With the sequences' own frame rates (the default): regression pins (README table).
    let seqinfo = [
        ("HOTA", 47.307, 0.0005),
        ("DetA", 44.246, 0.0005),
        ("AssA", 50.813, 0.0005),
        ("MOTA", 49.502, 0.0005),
        ("IDF1", 54.992, 0.0005),
        ("IDSW", 541.0, 0.0),
        ("CLR_FP", 1572.0, 0.0),
        ("CLR_FN", 54595.0, 0.0),
    ];
    check("MOT17 FRCNN, seqinfo fps", &m, &seqinfo);
}

#[test]
fn mot17_dpm_matches_official() {
    if let Some(m) = mot17("DPM", FrameRate::Official30) {
        check("MOT17 DPM, 30 fps", &m, &[("HOTA", 28.365, 0.0015)]);
    }
    // Regression pin: the sequences' own frame rates (README).
    if let Some(m) = mot17("DPM", FrameRate::SeqInfo) {
        check("MOT17 DPM, seqinfo fps", &m, &[("HOTA", 28.313, 0.0005)]);
    }
}

#[test]
fn mot15_yolov8_matches_official() {
    let Some(root) = shared_path("data/frames") else {
        return;
    };
    let dirs: Vec<_> = MOT15.iter().map(|s| root.join(s)).collect();
    let c = ByteTrackConfig {
        track_thresh: 0.6,
        match_thresh: 0.8,
        ..Default::default()
    };
    let det = "reference/det_yolov8n_int8.txt";
    for fps in [FrameRate::Official30, FrameRate::SeqInfo] {
        let m = track_and_score(&dirs, det, &c, fps, Benchmark::Mot15);
        let targets = [("HOTA", 48.12, 0.005), ("IDF1", 63.94, 0.005)];
        check(&format!("MOT15 yolov8n, {fps:?}"), &m, &targets);
    }
}
