//! Results do not depend on the thread count (`crate::parallel`): every tracker on a simulated
//! crowd large enough for the chunked loops to split (thousands of tracks: Kalman predict and
//! update, the candidate search, DeepSORT's and StrongSORT's gated costs, OC-SORT's
//! first-round costs, the component solves) writes byte-identical result files with `CROWDSORT_THREADS=1` and `=3`.

mod common;

use std::path::Path;

/// Tracks `seq` with `tracker` on `threads` threads and returns the result file's text.
fn track(seq: &Path, tracker: &str, threads: &str, out: &Path) -> String {
    let mut args = vec![
        "track",
        "--dets",
        seq.to_str().unwrap(),
        "--tracker",
        tracker,
    ];
    if matches!(tracker, "deepsort" | "strongsort") {
        args.extend(["--features-file", "det/embeddings.npy"]);
    }
    if tracker == "strongsort" {
        args.extend(["--warps-file", "ecc.json"]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    let o = common::crowdsort_cmd(&args)
        .env("CROWDSORT_THREADS", threads)
        .output()
        .expect("run crowdsort");
    common::ok(&o);
    std::fs::read_to_string(out.join("crowd.txt")).expect("result file")
}

#[test]
fn every_tracker_writes_the_same_rows_on_one_and_three_threads() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::ok(&common::crowdsort(&[
        "synth",
        "--objects",
        "2500",
        "--frames",
        "10",
        "--seed",
        "7",
        "--width",
        "5600",
        "--height",
        "3150",
        "--camera",
        "shake",
        "--embeddings",
        "16",
        "--name",
        "crowd",
        "--out",
        data.to_str().unwrap(),
    ]));
    for tracker in ["sort", "bytetrack", "ocsort", "deepsort", "strongsort"] {
        let runs: Vec<String> = ["1", "3"]
            .iter()
            .map(|t| {
                track(
                    &data,
                    tracker,
                    t,
                    &dir.path().join(format!("{tracker}-{t}")),
                )
            })
            .collect();
        // Enough tracks that the chunked loops with thresholds up to 1,024 split (OC-SORT's
        // observations and first-round costs, the candidate search, the gated costs, the
        // component solves).
        let last = runs[0].lines().filter(|l| l.starts_with("10,")).count();
        assert!(last > 1000, "{tracker}: only {last} rows in the last frame");
        assert!(runs[0] == runs[1], "{tracker}: 1 and 3 threads differ");
    }
}
