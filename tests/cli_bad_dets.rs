//! `crowdsort track --dets` on bad detection folders: each error names the file and line (or
//! the missing file) and its real cause — a sequence folder without `seqinfo.ini`, a row in a
//! frame past `seqLength`, a value that parses as f64 but overflows f32, NaN — and empty
//! detection files are a warning, or an error when no sequence has any detection; names read
//! from input files (or `--name`) that are not plain file names are refused.

mod common;

use std::path::Path;

use common::crowdsort;

/// `dir/SEQ/det/det.txt` with `det`, and a `seqinfo.ini` of 10 frames unless `seqinfo` is false.
fn sequence(dir: &Path, name: &str, det: &str, seqinfo: bool) {
    let seq = dir.join(name);
    std::fs::create_dir_all(seq.join("det")).unwrap();
    std::fs::write(seq.join("det/det.txt"), det).unwrap();
    if seqinfo {
        let ini = format!(
            "[Sequence]\nname={name}\nframeRate=10\nseqLength=10\nimWidth=640\nimHeight=480\n"
        );
        std::fs::write(seq.join("seqinfo.ini"), ini).unwrap();
    }
}

/// The stderr of a `crowdsort track ARGS --tracker sort --out OUT` run that must fail.
fn track_fails(args: &[&str], out: &Path) -> String {
    let mut all = vec!["track"];
    all.extend(args);
    all.extend(["--tracker", "sort", "--out", out.to_str().unwrap()]);
    let o = crowdsort(&all);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "expected a failure, got\n{stderr}");
    stderr
}

/// The stderr of a `track --dets dir` run that must fail.
fn fails(dir: &Path) -> String {
    track_fails(&["--dets", dir.to_str().unwrap()], &dir.join("out"))
}

const GOOD: &str = "1,-1,10,20,30,60,0.9\n2,-1,11,21,30,60,0.8\n";

#[test]
fn a_sequence_folder_without_seqinfo_is_named() {
    let dir = tempfile::tempdir().unwrap();
    sequence(dir.path(), "SEQ-A", GOOD, false);
    let e = fails(dir.path());
    assert!(e.contains("SEQ-A") && e.contains("no seqinfo.ini"), "{e}");
}

#[test]
fn a_row_past_the_sequence_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    sequence(
        dir.path(),
        "SEQ-B",
        &format!("{GOOD}9999,-1,1,1,5,5,0.5\n"),
        true,
    );
    let e = fails(dir.path());
    assert!(
        e.contains("SEQ-B/det/det.txt") && e.contains("det.txt:3:"),
        "{e}"
    );
    assert!(e.contains("frame 9999") && e.contains("1..=10"), "{e}");
}

#[test]
fn values_that_overflow_f32_or_are_nan_name_file_line_and_column() {
    for (row, column) in [
        ("1,-1,1e308,1,5,5,0.5", "column 3"),
        ("1,-1,1,1,5,nan,0.5", "column 6"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        sequence(dir.path(), "SEQ-C", &format!("{GOOD}{row}\n"), true);
        let e = fails(dir.path());
        assert!(
            e.contains("SEQ-C/det/det.txt") && e.contains("det.txt:3:"),
            "{row}: {e}"
        );
        assert!(e.contains(column), "{row}: {e}");
    }
}

#[test]
fn empty_detection_files_warn_and_all_empty_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    sequence(dir.path(), "SEQ-D", "", true);
    let e = fails(dir.path());
    assert!(e.contains("no detections in any sequence"), "{e}");
    assert!(e.contains("SEQ-D/det/det.txt holds no detections"), "{e}");

    // One empty sequence beside a good one: a warning, and the good one is tracked.
    sequence(dir.path(), "SEQ-E", GOOD, true);
    let out = dir.path().join("out");
    let o = crowdsort(&[
        "track",
        "--dets",
        dir.path().to_str().unwrap(),
        "--tracker",
        "sort",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("SEQ-D"),
        "{stderr}"
    );
    assert!(out.join("SEQ-E.txt").is_file() && out.join("SEQ-D.txt").is_file());
}

#[test]
fn names_from_input_files_cannot_point_outside_the_output_folder() {
    // A seqinfo.ini naming its sequence "../escaped": with --dets and with --source.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("in/SEQ-F");
    std::fs::create_dir_all(seq.join("det")).unwrap();
    std::fs::create_dir_all(seq.join("img1")).unwrap();
    std::fs::write(seq.join("det/det.txt"), GOOD).unwrap();
    let ini = "[Sequence]\nname=../escaped\nframeRate=10\nseqLength=10\n";
    std::fs::write(seq.join("seqinfo.ini"), ini).unwrap();
    image::RgbImage::new(8, 8)
        .save(seq.join("img1/000001.jpg"))
        .unwrap();
    let e = fails(&dir.path().join("in"));
    assert!(
        e.contains("seqinfo.ini:2:") && e.contains("not a plain name"),
        "{e}"
    );
    let out = dir.path().join("out");
    let src = seq.to_str().unwrap();
    let e = track_fails(&["--source", src, "--model", "m.onnx"], &out);
    assert!(e.contains("not a plain name"), "{e}");
    // --name with a separator is refused too.
    let img1 = seq.join("img1");
    let args = [
        "--source",
        img1.to_str().unwrap(),
        "--name",
        "a/b",
        "--model",
        "m.onnx",
    ];
    let e = track_fails(&args, &out);
    assert!(e.contains("path separator"), "{e}");
    assert!(!dir.path().join("escaped.txt").exists() && !dir.path().join("a").exists());
}
