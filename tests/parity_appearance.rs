//! Parity of the appearance trackers with the official code on the shared reference inputs
//! (yolov8n detections, OSNet x0.25 embeddings and ECC warps of three MOT15 sequences,
//! scored combined with benchmark MOT15): StrongSORT (dyhBUPT/StrongSORT with
//! `--BoT --ECC --NSA --EMA --MC --woC`) reaches 46.38 HOTA / 63.30 IDF1, and 50.35 / 67.49
//! after GSI (interval 20, tau 10). DeepSORT (nwojke/deep_sort settings) has no target and is
//! only checked to run.

mod common;

use std::path::{Path, PathBuf};

use crowdsort::eval::{self, Benchmark, Metrics, Split};
use crowdsort::io::npy::appearance_sequence;
use crowdsort::io::{MotRecord, SeqInfo, read_gt, read_seqinfo};
use crowdsort::trackers::deepsort::{DeepSort, DeepSortConfig};
use crowdsort::trackers::postprocess::gsi::{GsiConfig, gsi};
use crowdsort::trackers::strongsort::{StrongSort, StrongSortConfig};
use crowdsort::trackers::{SequenceDetections, Tracker, run_sequence};

const SEQUENCES: [&str; 3] = ["ADL-Rundle-6", "TUD-Campus", "PETS09-S3MF1"];

/// The shared data folder (`CROWDSORT_SHARED`, default `../shared`), or `None` after a
/// `SKIPPED` notice (a failure with `CROWDSORT_STRICT=1`) when its reference inputs are absent.
fn shared() -> Option<PathBuf> {
    let probe = common::shared_path("data/frames/TUD-Campus/reference/osnet_x0_25.npy")?;
    // <root>/data/frames/TUD-Campus/reference/osnet_x0_25.npy
    Some(probe.ancestors().nth(5)?.to_path_buf())
}

struct Sequence {
    info: SeqInfo,
    dets: SequenceDetections,
    gt: Vec<MotRecord>,
}

/// Detections (every row, unfiltered), embeddings and warps of one reference sequence.
fn load(root: &Path, name: &str) -> Sequence {
    let dir = root.join("data/frames").join(name);
    let reference = dir.join("reference");
    let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let dets = appearance_sequence(
        &info,
        &reference.join("det_yolov8n_int8.txt"),
        &reference.join("osnet_x0_25.npy"),
        Some(&reference.join("ecc.json")),
    )
    .unwrap();
    let gt = read_gt(&dir.join("gt/gt.txt"), info.seq_length).unwrap();
    Sequence { info, dets, gt }
}

/// The official apps write boxes with two decimals; GSI and TrackEval read those files.
fn round2(rows: &mut [MotRecord]) {
    for r in rows {
        for v in [&mut r.x, &mut r.y, &mut r.w, &mut r.h] {
            *v = (*v * 100.0).round() / 100.0;
        }
    }
}

/// Runs `tracker` on every sequence (then GSI when given) and scores them combined.
fn score(root: &Path, tracker: &mut dyn Tracker, post: Option<&GsiConfig>) -> Metrics {
    let parts: Vec<eval::SeqData> = SEQUENCES
        .iter()
        .map(|name| {
            let seq = load(root, name);
            let mut rows = run_sequence(tracker, &seq.dets).unwrap();
            round2(&mut rows);
            if let Some(cfg) = post {
                rows = gsi(&rows, cfg).unwrap();
                round2(&mut rows);
            }
            eval::prepare_sequence(&seq.info, &seq.gt, &rows, Benchmark::Mot15, Split::Full)
                .unwrap()
        })
        .collect();
    let m = Metrics::combine(&eval::evaluate_all(&parts).unwrap());
    let fields: Vec<String> = m
        .summary()
        .into_iter()
        .filter(|(k, _)| ["HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW"].contains(k))
        .map(|(k, v)| format!("{k} {:.3}", v.as_f64()))
        .collect();
    eprintln!(
        "{}{}: {}",
        tracker.name(),
        if post.is_some() { "+GSI" } else { "" },
        fields.join(", ")
    );
    m
}

/// Asserts every `(field, want, tolerance)` of `targets`.
fn check(what: &str, m: &Metrics, targets: &[(&str, f64, f64)]) {
    for &(name, want, tol) in targets {
        let got = m.field(name).unwrap_or(f64::NAN);
        assert!(
            (got - want).abs() <= tol,
            "{what} {name}: {got:.4}, expected {want} ± {tol}"
        );
    }
}

/// The official StrongSORT figures are printed with 2 decimals (within 0.006); the
/// 3-decimal ones are regression pins of crowdsort's own output, scored from the tracker's
/// unrounded boxes (the README's figures come from the 3-decimal result files `track`
/// writes, which can differ in the last digit).
#[test]
fn strongsort_matches_official_hota() {
    let Some(root) = shared() else {
        return;
    };
    let mut t = StrongSort::new(&StrongSortConfig::default()).unwrap();
    let m = score(&root, &mut t, None);
    check(
        "StrongSORT",
        &m,
        &[("HOTA", 46.38, 0.006), ("IDF1", 63.30, 0.006)],
    );
    check(
        "StrongSORT pin",
        &m,
        &[("HOTA", 46.377, 0.0005), ("IDF1", 63.303, 0.0005)],
    );
}

#[test]
fn strongsort_gsi_matches_official_hota() {
    let Some(root) = shared() else {
        return;
    };
    let mut t = StrongSort::new(&StrongSortConfig::default()).unwrap();
    let m = score(&root, &mut t, Some(&GsiConfig::default()));
    check(
        "StrongSORT++",
        &m,
        &[("HOTA", 50.35, 0.006), ("IDF1", 67.49, 0.006)],
    );
    check(
        "StrongSORT++ pin",
        &m,
        &[("HOTA", 50.354, 0.0005), ("IDF1", 67.485, 0.0005)],
    );
}

/// No official DeepSORT run on these inputs exists here: crowdsort's own figures (README
/// table) are regression pins.
#[test]
fn deepsort_runs_on_reference_inputs() {
    let Some(root) = shared() else {
        return;
    };
    let mut t = DeepSort::new(&DeepSortConfig::default()).unwrap();
    let m = score(&root, &mut t, None);
    check(
        "DeepSORT pin",
        &m,
        &[("HOTA", 28.953, 0.0005), ("IDF1", 36.972, 0.0005)],
    );
    assert!(m.count.ids > 0);
}
