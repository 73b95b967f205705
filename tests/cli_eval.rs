//! `crowdsort eval` end to end on the built-in demo data: the JSON it writes equals TrackEval's
//! own output on the same files (`tests/data/demo_trackeval_*.json`, made with
//! `scripts/trackeval_reference.py` and trackeval 1.3.0), the printed tables are exactly
//! `tests/data/demo_eval_MOT17.txt` (a regression pin of the layout, whose every number is
//! TrackEval's value at the printed precision, checked here), and bad input fails cleanly.

mod common;

use std::path::{Path, PathBuf};

use common::crowdsort;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn assert_same(ours: &serde_json::Value, theirs: &serde_json::Value, ctx: &str) {
    let (o, t) = (ours.as_object().unwrap(), theirs.as_object().unwrap());
    assert_eq!(o.len(), t.len(), "{ctx}: field count");
    for (k, tv) in t {
        let ov = &o[k];
        let (a, b) = (ov.as_f64().unwrap(), tv.as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{ctx} {k}: ours {a}, TrackEval {b}"
        );
        assert_eq!(
            ov.is_i64() || ov.is_u64(),
            tv.is_i64() || tv.is_u64(),
            "{ctx} {k}: integer-ness"
        );
    }
}

/// `crowdsort eval` of the built-in demo tracker files against their ground truth, plus `extra`.
fn eval_demo(extra: &[&str]) -> std::process::Output {
    let args = [
        "eval",
        "--gt",
        "assets/demo/gt",
        "--tracker",
        "assets/demo/tracker",
    ];
    crowdsort(&[&args[..], extra].concat())
}

#[test]
fn demo_matches_trackeval_for_mot17_and_mot15_rules() {
    let dir = tempfile::tempdir().unwrap();
    for bench in ["MOT17", "MOT15"] {
        let out = dir.path().join(format!("{bench}.json"));
        let stdout = common::ok(&eval_demo(&[
            "--benchmark",
            bench,
            "--json",
            out.to_str().unwrap(),
        ]));
        assert!(stdout.contains("COMBINED") && stdout.contains("HOTA") && stdout.contains("IDF1"));
        let ours = read_json(&out);
        let theirs = read_json(&root().join(format!("tests/data/demo_trackeval_{bench}.json")));
        assert_same(&ours["combined"], &theirs["combined"], bench);
        for (seq, fields) in theirs["sequences"].as_object().unwrap() {
            assert_same(&ours["sequences"][seq], fields, &format!("{bench} {seq}"));
        }
    }
}

#[test]
fn printed_tables_are_pinned_and_carry_trackevals_values() {
    let stdout = common::ok(&eval_demo(&[]));
    let pinned = std::fs::read_to_string(root().join("tests/data/demo_eval_MOT17.txt")).unwrap();
    assert_eq!(stdout, pinned, "the printed tables changed");
    // Every cell is TrackEval's value at the printed precision: 3 decimals for ratios,
    // integers for counts.
    let theirs = read_json(&root().join("tests/data/demo_trackeval_MOT17.json"));
    let mut checked = 0;
    for block in pinned.split("\n\n").filter(|b| !b.trim().is_empty()) {
        let mut lines = block.lines();
        let header: Vec<&str> = lines.next().unwrap().split_whitespace().skip(1).collect();
        for line in lines {
            let cells: Vec<&str> = line.split_whitespace().collect();
            let fields = match cells[0] {
                "COMBINED" => &theirs["combined"],
                seq => &theirs["sequences"][seq],
            };
            for (key, cell) in header.iter().zip(&cells[1..]) {
                let want = &fields[*key];
                let shown = if want.is_u64() || want.is_i64() {
                    want.to_string()
                } else {
                    format!("{:.3}", want.as_f64().unwrap())
                };
                assert_eq!(*cell, shown, "{} {key}", cells[0]);
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} cells checked");
}

#[test]
fn seqs_flag_selects_and_missing_sequence_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("one.json");
    let o = eval_demo(&["--seqs", "DEMO-02", "--json", out.to_str().unwrap()]);
    assert!(o.status.success());
    let doc = read_json(&out);
    assert_eq!(doc["sequences"].as_object().unwrap().len(), 1);
    let theirs = read_json(&root().join("tests/data/demo_trackeval_MOT17.json"));
    assert_same(
        &doc["combined"],
        &theirs["sequences"]["DEMO-02"],
        "single sequence = its own combined",
    );

    let o = eval_demo(&["--seqs", "NOPE"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("NOPE"));
}

#[test]
fn bad_tracker_rows_name_file_and_line_and_keep_existing_json() {
    let dir = tempfile::tempdir().unwrap();
    let trk = dir.path().join("trk");
    std::fs::create_dir_all(&trk).unwrap();
    let mut text = std::fs::read_to_string(root().join("assets/demo/tracker/DEMO-01.txt")).unwrap();
    text.push_str("5,1,1,1,NaN,1,1,-1,-1,-1\n");
    let bad_line = text.lines().count();
    std::fs::write(trk.join("DEMO-01.txt"), text).unwrap();
    let json = dir.path().join("keep.json");
    std::fs::write(&json, "previous").unwrap();
    let o = crowdsort(&[
        "eval",
        "--gt",
        "assets/demo/gt",
        "--tracker",
        trk.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("DEMO-01.txt:{bad_line}:")), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(std::fs::read_to_string(&json).unwrap(), "previous");
}
