//! `crowdsort track --dets` and `crowdsort bench trackers` end to end on the built-in demo
//! (assets/demo): every tracker writes MOTChallenge files that `eval` reads back, options and
//! bad input behave as documented, and the bench JSON has its documented shape.

mod common;

use std::path::PathBuf;

use common::{crowdsort, ok};

const APPEARANCE: [&str; 4] = [
    "--features-file",
    "reference/features.npy",
    "--warps-file",
    "reference/ecc.json",
];

#[test]
fn every_tracker_writes_results_that_eval_scores() {
    let dir = tempfile::tempdir().unwrap();
    for tracker in ["sort", "deepsort", "bytetrack", "ocsort", "strongsort"] {
        let out = dir.path().join(tracker);
        let mut args = vec![
            "track",
            "--dets",
            "assets/demo/gt",
            "--tracker",
            tracker,
            "--out",
            out.to_str().unwrap(),
            "--eval",
            "assets/demo/gt",
        ];
        args.extend(APPEARANCE);
        let stdout = ok(&crowdsort(&args));
        assert!(
            stdout.contains("COMBINED") && stdout.contains("HOTA"),
            "{tracker}: {stdout}"
        );
        for seq in ["DEMO-01", "DEMO-02"] {
            let rows = crowdsort::io::read_results(&out.join(format!("{seq}.txt")), 150).unwrap();
            assert!(!rows.is_empty(), "{tracker} {seq}");
        }
    }
}

#[test]
fn post_processing_adds_rows_and_filters_remove_them() {
    let dir = tempfile::tempdir().unwrap();
    let count = |post: &str, extra: &[&str]| {
        let out = dir.path().join(format!("{post}{}", extra.len()));
        let mut args = vec![
            "track",
            "--dets",
            "assets/demo/gt",
            "--seqs",
            "DEMO-01",
            "--tracker",
            "bytetrack",
            "--post",
            post,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        ok(&crowdsort(&args));
        crowdsort::io::read_results(&out.join("DEMO-01.txt"), 150)
            .unwrap()
            .len()
    };
    let plain = count("none", &[]);
    assert!(count("linear", &[]) > plain);
    assert!(count("gsi", &[]) > plain);
    assert!(count("none", &["--min-box-area", "12000"]) < plain);
    assert!(count("none", &["--max-aspect", "0.3"]) < plain);
}

#[test]
fn config_file_is_applied_and_unknown_keys_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    let run = |text: &str| {
        std::fs::write(&cfg, text).unwrap();
        crowdsort(&[
            "track",
            "--dets",
            "assets/demo/gt",
            "--seqs",
            "DEMO-01",
            "--tracker",
            "sort",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ])
    };
    ok(&run("min_hits = 1\nmax_age = 5\n"));
    let o = run("min_hitz = 1\n");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("min_hitz") && err.contains("c.toml"), "{err}");
}

#[test]
fn appearance_trackers_need_features_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = crowdsort(&[
        "track",
        "--dets",
        "assets/demo/gt",
        "--tracker",
        "strongsort",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--features-file"));

    // A det file with a NaN row: the error names file and line; nothing panics.
    let seq = dir.path().join("dets/S1");
    std::fs::create_dir_all(seq.join("det")).unwrap();
    std::fs::copy(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/demo/gt/DEMO-01/seqinfo.ini"),
        seq.join("seqinfo.ini"),
    )
    .unwrap();
    std::fs::write(
        seq.join("det/det.txt"),
        "1,-1,10,10,20,40,0.9\n2,-1,10,nan,20,40,0.9\n",
    )
    .unwrap();
    let o = crowdsort(&[
        "track",
        "--dets",
        dir.path().join("dets").to_str().unwrap(),
        "--tracker",
        "sort",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("det.txt:2:") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn bench_trackers_writes_the_documented_json() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("b.json");
    let stdout = ok(&crowdsort(&[
        "bench",
        "trackers",
        "--dets",
        "assets/demo/gt",
        "--seqs",
        "DEMO-01",
        "--tracker",
        "sort,strongsort",
        "--repeat",
        "1",
        "--json",
        json.to_str().unwrap(),
    ]));
    assert!(stdout.contains("sort") && stdout.contains("fps"));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for name in ["sort", "strongsort"] {
        let t = &doc["trackers"][name];
        assert_eq!(t["frames"], 150);
        assert!(t["fps"].as_f64().unwrap() > 0.0 && t["seconds"].as_f64().unwrap() > 0.0);
        assert!(t["detections"].as_u64().unwrap() > 1000);
    }
}

#[test]
fn one_of_dets_or_source_is_required_and_the_usage_shows_both_forms() {
    let forms = [
        "Usage: crowdsort track --dets DET_DIR --tracker TRACKER --out OUT_DIR [OPTIONS]",
        "       crowdsort track --source PATH.. --model M.onnx --tracker TRACKER --out OUT_DIR",
    ];
    let o = crowdsort(&["track", "--tracker", "sort", "--out", "x"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("<--dets <DET_DIR>|--source <PATH>...>"),
        "{err}"
    );
    let o = crowdsort(&[
        "track",
        "--dets",
        "a",
        "--source",
        "b",
        "--tracker",
        "sort",
        "--out",
        "x",
    ]);
    let conflict = String::from_utf8_lossy(&o.stderr);
    assert!(
        conflict.contains("'--dets <DET_DIR>' cannot be used with '--source <PATH>...'"),
        "{conflict}"
    );
    for text in [&err, &conflict] {
        for form in forms {
            assert!(text.contains(form), "{form:?} missing from\n{text}");
        }
    }
}

#[test]
fn summary_counts_result_rows_and_track_ids() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    #[rustfmt::skip]
    let o = crowdsort(&[
        "track", "--dets", "assets/demo/gt", "--seqs", "DEMO-01", "--tracker", "sort",
        "--out", out.to_str().unwrap(),
    ]);
    ok(&o);
    let rows = crowdsort::io::read_results(&out.join("DEMO-01.txt"), 150).unwrap();
    let mut ids: Vec<i64> = rows.iter().map(|r| r.id).collect();
    ids.sort_unstable();
    ids.dedup();
    assert!(rows.len() > ids.len() && ids.len() > 1);
    let want = format!(
        "DEMO-01: 150 frames, {} result rows, {} track ids -> {}",
        rows.len(),
        ids.len(),
        out.join("DEMO-01.txt").display()
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&want), "{want:?} not in\n{err}");
}

#[test]
fn bad_outputs_and_missing_ground_truth_fail_before_tracking() {
    let dir = tempfile::tempdir().unwrap();
    let (out, empty_gt, file) = (
        dir.path().join("out"),
        dir.path().join("gt"),
        dir.path().join("a-file"),
    );
    std::fs::create_dir_all(&empty_gt).unwrap();
    std::fs::write(&file, "x").unwrap();
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "track",
            "--dets",
            "assets/demo/gt",
            "--tracker",
            "bytetrack",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = crowdsort(&args);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = run(&out, &["--eval", empty_gt.to_str().unwrap()]);
    assert!(
        err.contains("--eval") && err.contains("DEMO-01") && err.contains("seqinfo.ini"),
        "{err}"
    );
    // Nothing was tracked: no result file, no summary line.
    assert!(
        !out.join("DEMO-01.txt").exists() && !err.contains("frames,"),
        "{err}"
    );
    let err = run(&file, &[]);
    assert!(
        err.contains("--out") && err.contains("not a folder"),
        "{err}"
    );
    let err = run(&out, &["--config", "assets/configs/ocsort_yolov8.toml"]);
    assert!(
        err.contains("det_thresh") && !out.join("DEMO-01.txt").exists(),
        "{err}"
    );
}

#[test]
fn bench_trackers_says_when_embeddings_are_random() {
    #[rustfmt::skip]
    let out = ok(&crowdsort(&[
        "bench", "trackers", "--dets", "assets/demo/gt", "--seqs", "DEMO-01", "--repeat", "1",
        "--tracker", "sort,deepsort",
    ]));
    let row = |name: &str| {
        out.lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{out}"))
            .split_whitespace()
            .skip(5)
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(row("sort "), "-");
    assert_eq!(row("deepsort"), "random 512-d");
    assert!(out.contains("random: seeded random unit vectors"), "{out}");
    #[rustfmt::skip]
    let out = ok(&crowdsort(&[
        "bench", "trackers", "--dets", "assets/demo/gt", "--seqs", "DEMO-01", "--repeat", "1",
        "--tracker", "deepsort", "--features-file", "reference/features.npy",
    ]));
    assert!(
        out.lines()
            .any(|l| l.starts_with("deepsort") && l.ends_with("file")),
        "{out}"
    );
    assert!(!out.contains("random"), "{out}");
}

#[test]
fn help_lists_values_presets_and_no_doc_links() {
    let help = ok(&crowdsort(&["track", "--help"]));
    assert!(!help.contains("[`"), "rustdoc link in help");
    for v in ["MOT15", "MOT16", "MOT17", "MOT20"] {
        assert!(help.contains(&format!("- {v}:")), "{v}");
    }
    assert!(help.contains(
        "- deepsort:   boxes, scores and appearance embeddings (--features-file or --reid)"
    ));
    assert!(help.contains("- sort:       boxes and scores"));
    for t in ["sort", "deepsort", "bytetrack", "ocsort", "strongsort"] {
        assert!(
            help.contains(&format!("assets/configs/{t}_yolov8.toml")),
            "{t}"
        );
    }
    let top = ok(&crowdsort(&["--help"]));
    assert!(
        top.contains("an image, a folder of images or a video"),
        "{top}"
    );
}
