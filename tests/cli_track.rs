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
