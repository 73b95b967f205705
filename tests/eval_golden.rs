//! Reproduces TrackEval's own outputs (shared `data/golden`) to 1e-6 relative, for every column
//! of the detailed CSV (per sequence and COMBINED) and every field of the summary.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use common::shared_path;
use crowdsort::eval::{
    Benchmark, Metrics, SUMMARY_FIELDS, SeqFiles, Split, evaluate_all, load_sequences,
};

/// Rows of a TrackEval detailed CSV: sequence (or `COMBINED`) -> column -> value.
fn read_detailed(path: &Path) -> Vec<(String, HashMap<String, f64>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{}", path.display());
            let row = header[1..].iter().zip(&cells[1..]);
            (
                cells[0].to_string(),
                row.map(|(h, c)| (h.to_string(), c.parse().unwrap()))
                    .collect(),
            )
        })
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-12
}

/// Evaluates `seqs` (name, files) and compares with the golden files in `dir`.
fn check(dir: &Path, seqs: &[(String, SeqFiles)], bench: Benchmark) {
    let files: Vec<SeqFiles> = seqs.iter().map(|s| s.1.clone()).collect();
    let data = load_sequences(&files, bench, Split::Full).unwrap();
    let per_seq = evaluate_all(&data).unwrap();
    let combined = Metrics::combine(&per_seq);
    let mut ours: HashMap<String, &Metrics> =
        seqs.iter().map(|s| s.0.clone()).zip(&per_seq).collect();
    ours.insert("COMBINED".into(), &combined);

    let golden = read_detailed(&dir.join("trackeval_official_12c8791_detailed.csv"));
    assert_eq!(golden.len(), seqs.len() + 1);
    let mut bad = Vec::new();
    let mut compared = 0;
    for (seq, row) in &golden {
        let detailed: HashMap<String, f64> = ours[seq]
            .detailed()
            .into_iter()
            .map(|(k, v)| (k, v.as_f64()))
            .collect();
        assert_eq!(detailed.len(), row.len(), "{seq}: column count");
        for (field, &want) in row {
            let got = *detailed
                .get(field)
                .unwrap_or_else(|| panic!("{seq}: missing field {field}"));
            compared += 1;
            if !close(got, want, 1e-6) {
                bad.push(format!("{seq} {field}: ours {got} TrackEval {want}"));
            }
        }
    }
    // The summary file: combined values printed to 5 significant digits.
    let text = std::fs::read_to_string(dir.join("trackeval_official_12c8791_summary.txt")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let values: Vec<f64> = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(names, SUMMARY_FIELDS);
    for ((name, want), (field, got)) in names.iter().zip(&values).zip(combined.summary()) {
        assert_eq!(*name, field);
        if !close(got.as_f64(), *want, 1e-4) {
            bad.push(format!(
                "summary {field}: ours {} TrackEval {want}",
                got.as_f64()
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "{} of {compared} values differ:\n{}",
        bad.len(),
        bad.join("\n")
    );
    eprintln!(
        "{}: {compared} detailed values and {} summary fields match",
        dir.display(),
        values.len()
    );
}

/// The input files of sequence directory `seq` with tracker file `tracker`.
fn files(seq: &Path, tracker: PathBuf) -> SeqFiles {
    SeqFiles {
        seqinfo: seq.join("seqinfo.ini"),
        gt: seq.join("gt/gt.txt"),
        tracker,
    }
}

#[test]
fn tud_reference_mot15() {
    let (Some(gt), Some(dir)) = (
        shared_path("data/golden/gt/MOT15"),
        shared_path("data/golden/trackers/tud_reference"),
    ) else {
        return;
    };
    let seqs: Vec<_> = ["TUD-Campus", "TUD-Stadtmitte"]
        .iter()
        .map(|s| {
            (
                s.to_string(),
                files(&gt.join(s), dir.join(format!("{s}.txt"))),
            )
        })
        .collect();
    check(&dir, &seqs, Benchmark::Mot15);
}

#[test]
fn det_uniqueid_frcnn_mot17() {
    let (Some(gt), Some(dir)) = (
        shared_path("data/MOT17"),
        shared_path("data/golden/trackers/det_uniqueid_FRCNN"),
    ) else {
        return;
    };
    let seqs: Vec<_> = ["02", "04", "05", "09", "10", "11", "13"]
        .iter()
        .map(|n| {
            let name = format!("MOT17-{n}-FRCNN");
            let tracker = dir.join("data").join(format!("{name}.txt"));
            (name.clone(), files(&gt.join(&name), tracker))
        })
        .collect();
    check(&dir, &seqs, Benchmark::Mot17);
}
