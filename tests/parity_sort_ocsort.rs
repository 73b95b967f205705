//! Parity of SORT (Bewley 2016, `abewley/sort`) and OC-SORT (Cao 2023, `noahcao/OC_SORT`) with
//! the official implementations: every frame of the MOT17 train sequences is fed with the public
//! detections in file order, and the combined TrackEval metrics (benchmark MOT17, full split)
//! must match the official trackers' figures to the precision they are printed with, and
//! crowdsort's own figures are pinned (see [`Target`]).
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

/// Expected combined metrics: `(field, value, tolerance)`. The official trackers' figures
/// come from running their code (see `scripts/`) and scoring it with official TrackEval,
/// printed with 3 decimals (2 for the MOT15 reference): a tolerance of 0.0015 (0.006) allows
/// the rounding of both sides and nothing more. Regression pins (crowdsort's own figures as
/// the README prints them, 3 decimals, counts exact) are named `PIN_*`.
type Target = [(&'static str, f64, f64)];

/// The official figure's tolerance at 3 and 2 printed decimals.
const OFFICIAL3: f64 = 0.0015;
const OFFICIAL2: f64 = 0.006;
/// Tolerance of a regression pin printed with 3 decimals.
const PIN3: f64 = 0.0005;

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
    for &(field, want, tol) in t {
        let got = summary[field];
        assert!(
            (got - want).abs() <= tol,
            "{field}: {got:.4}, expected {want} ± {tol}"
        );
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

/// crowdsort's SORT on the 7 MOT17 FRCNN sequences, scored from its unrounded Kalman boxes
/// (the README's table scores the 3-decimal result files: 44.671 / 48.543 / 50.625, FP 1548,
/// FN 55544).
const PIN_SORT_FRCNN: &Target = &[
    ("HOTA", 44.672, PIN3),
    ("DetA", 44.230, PIN3),
    ("AssA", 45.369, PIN3),
    ("MOTA", 48.541, PIN3),
    ("IDF1", 50.624, PIN3),
    ("IDSW", 693.0, 0.0),
    ("CLR_FP", 1549.0, 0.0),
    ("CLR_FN", 55545.0, 0.0),
];

/// crowdsort's OC-SORT on the 7 MOT17 FRCNN sequences (README parity table).
const PIN_OCSORT_FRCNN: &Target = &[
    ("HOTA", 47.020, PIN3),
    ("DetA", 43.573, PIN3),
    ("AssA", 50.916, PIN3),
    ("MOTA", 47.983, PIN3),
    ("IDF1", 54.496, PIN3),
    ("IDSW", 436.0, 0.0),
    ("CLR_FP", 771.0, 0.0),
    ("CLR_FN", 57206.0, 0.0),
];

#[test]
fn sort_mot17_frcnn() {
    let official: &Target = &[
        ("HOTA", 44.671, OFFICIAL3),
        ("MOTA", 48.542, OFFICIAL3),
        ("IDF1", 50.625, OFFICIAL3),
    ];
    run_mot17(&mut sort(), "FRCNN", &[official, PIN_SORT_FRCNN].concat());
}

#[test]
fn sort_mot17_dpm() {
    let t: &Target = &[("HOTA", 26.205, OFFICIAL3)];
    run_mot17(&mut sort(), "DPM", t);
}

#[test]
fn ocsort_mot17_frcnn() {
    let official: &Target = &[
        ("HOTA", 47.020, OFFICIAL3),
        ("MOTA", 47.983, OFFICIAL3),
        ("IDF1", 54.496, OFFICIAL3),
    ];
    run_mot17(
        &mut ocsort(0.6),
        "FRCNN",
        &[official, PIN_OCSORT_FRCNN].concat(),
    );
}

#[test]
fn ocsort_mot17_dpm() {
    let t: &Target = &[("HOTA", 23.429, OFFICIAL3)];
    run_mot17(&mut ocsort(0.6), "DPM", t);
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
    let t: &Target = &[("HOTA", 42.51, OFFICIAL2), ("IDF1", 56.24, OFFICIAL2)];
    let s = score(
        &mut ocsort(0.5),
        &dirs,
        "reference/det_yolov8n_int8.txt",
        Benchmark::Mot15,
    );
    check(&s, t);
}
