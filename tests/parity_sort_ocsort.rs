//! Parity of SORT (Bewley 2016, `abewley/sort`) and OC-SORT (Cao 2023, `noahcao/OC_SORT`) with
//! the official implementations: every frame of the MOT17 train sequences is fed with the public
//! detections in file order, and the combined TrackEval metrics (benchmark MOT17, full split)
//! must match the official trackers' figures (HOTA within 0.3, MOTA and IDF1 within 0.5).
//! OC-SORT is also checked on three MOT15-style sequences with a reference yolov8n detector.

mod common;

use std::collections::HashMap;
use std::path::Path;

use crowdsort::eval::{Benchmark, Metrics, Split, evaluate_all, prepare_sequence};
use crowdsort::io::{read_detections, read_gt, read_seqinfo};
use crowdsort::trackers::ocsort::{OcSort, OcSortConfig};
use crowdsort::trackers::sort::{Sort, SortConfig};
use crowdsort::trackers::{SequenceDetections, Tracker, run_sequence};

const MOT17: [&str; 7] = ["02", "04", "05", "09", "10", "11", "13"];

/// Expected combined metrics (percent); `None` where no reference figure exists.
struct Target {
    hota: f64,
    mota: Option<f64>,
    idf1: Option<f64>,
}

/// Runs `tracker` on each sequence folder (`det` relative to it) and returns the combined
/// TrackEval summary, printed for the record.
fn score(
    tracker: &mut dyn Tracker,
    seqs: &[&Path],
    det: &str,
    bench: Benchmark,
) -> HashMap<&'static str, f64> {
    let data: Vec<_> = seqs
        .iter()
        .map(|dir| {
            let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
            let dets = read_detections(&dir.join(det)).unwrap();
            let seq = SequenceDetections::from_records(&dets, info.seq_length, None).unwrap();
            let rows = run_sequence(tracker, &seq).unwrap();
            let gt = read_gt(&dir.join("gt/gt.txt"), info.seq_length).unwrap();
            prepare_sequence(&info, &gt, &rows, bench, Split::Full).unwrap()
        })
        .collect();
    let combined = Metrics::combine(&evaluate_all(&data).unwrap());
    let summary: HashMap<_, _> = combined
        .summary()
        .into_iter()
        .map(|(k, v)| (k, v.as_f64()))
        .collect();
    let fields = [
        "HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "CLR_FP", "CLR_FN",
    ];
    let line: Vec<String> = fields
        .iter()
        .map(|f| format!("{f} {:.3}", summary[f]))
        .collect();
    let first = seqs.first().and_then(|p| p.file_name()).unwrap_or_default();
    eprintln!(
        "{} on {first:?}.. ({det}): {}",
        tracker.name(),
        line.join(" ")
    );
    summary
}

fn check(summary: &HashMap<&'static str, f64>, t: &Target) {
    let close = |field: &str, want: f64, tol: f64| {
        let got = summary[field];
        assert!(
            (got - want).abs() <= tol,
            "{field}: {got:.3}, expected {want} ± {tol}"
        );
    };
    close("HOTA", t.hota, 0.3);
    if let Some(m) = t.mota {
        close("MOTA", m, 0.5);
    }
    if let Some(i) = t.idf1 {
        close("IDF1", i, 0.5);
    }
}

/// The MOT17 folders of one detector, or `None` (skipped) without the shared data.
fn mot17(detector: &str) -> Option<Vec<std::path::PathBuf>> {
    let root = common::shared_path("data/MOT17")?;
    Some(
        MOT17
            .iter()
            .map(|s| root.join(format!("MOT17-{s}-{detector}")))
            .collect(),
    )
}

fn run_mot17(tracker: &mut dyn Tracker, detector: &str, t: &Target) {
    let Some(dirs) = mot17(detector) else { return };
    let dirs: Vec<&Path> = dirs.iter().map(|p| p.as_path()).collect();
    check(&score(tracker, &dirs, "det/det.txt", Benchmark::Mot17), t);
}

fn sort() -> Sort {
    Sort::new(SortConfig::default()).unwrap()
}

fn ocsort(det_thresh: f32) -> OcSort {
    OcSort::new(OcSortConfig {
        det_thresh,
        ..OcSortConfig::default()
    })
    .unwrap()
}

#[test]
fn sort_mot17_frcnn() {
    let t = Target {
        hota: 44.671,
        mota: Some(48.542),
        idf1: Some(50.625),
    };
    run_mot17(&mut sort(), "FRCNN", &t);
}

#[test]
fn sort_mot17_dpm() {
    let t = Target {
        hota: 26.205,
        mota: None,
        idf1: None,
    };
    run_mot17(&mut sort(), "DPM", &t);
}

#[test]
fn ocsort_mot17_frcnn() {
    let t = Target {
        hota: 47.020,
        mota: Some(47.983),
        idf1: Some(54.496),
    };
    run_mot17(&mut ocsort(0.6), "FRCNN", &t);
}

#[test]
fn ocsort_mot17_dpm() {
    let t = Target {
        hota: 23.429,
        mota: None,
        idf1: None,
    };
    run_mot17(&mut ocsort(0.6), "DPM", &t);
}

#[test]
fn ocsort_mot15_yolov8n() {
    let Some(root) = common::shared_path("data/frames") else {
        return;
    };
    let dirs: Vec<_> = ["ADL-Rundle-6", "TUD-Campus", "PETS09-S3MF1"]
        .iter()
        .map(|s| root.join(s))
        .collect();
    let dirs: Vec<&Path> = dirs.iter().map(|p| p.as_path()).collect();
    let t = Target {
        hota: 42.51,
        mota: None,
        idf1: Some(56.24),
    };
    let s = score(
        &mut ocsort(0.5),
        &dirs,
        "reference/det_yolov8n_int8.txt",
        Benchmark::Mot15,
    );
    check(&s, &t);
}
