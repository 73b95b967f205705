//! The fuzzing corpus and every crash the fuzzers found, as a stable regression test: each
//! file of `fuzz/corpus/<target>/` and `fuzz/regressions/<target>/` goes through the same
//! harness function the libFuzzer target runs (`fuzz/harness.rs`), which must not panic (it
//! asserts the library's promises about accepted input; bad input must be an `Err`).

#[path = "../fuzz/harness.rs"]
mod harness;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// A harness function: one fuzz input in, a panic on a bug.
type Harness = fn(&[u8]);

/// Every fuzz target with its harness.
const TARGETS: [(&str, Harness); 8] = [
    ("mot_lines", harness::mot_lines),
    ("seqinfo", harness::seqinfo),
    ("tracker_config", harness::tracker_config),
    ("npy", harness::npy),
    ("warps_json", harness::warps_json),
    ("images", harness::images),
    ("yolo_decode", harness::yolo_decode),
    ("reid_output", harness::reid_output),
];

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    out.sort();
    out
}

fn run(kind: &str, require: bool) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(kind);
    let mut failures = Vec::new();
    for (target, body) in TARGETS {
        let inputs = files(&root.join(target));
        assert!(
            !require || !inputs.is_empty(),
            "no {kind} files for fuzz target {target}"
        );
        for path in inputs {
            let data = std::fs::read(&path).unwrap();
            if catch_unwind(AssertUnwindSafe(|| body(&data))).is_err() {
                failures.push(path.display().to_string());
            }
        }
    }
    assert!(failures.is_empty(), "harness panicked on {failures:?}");
}

#[test]
fn corpus_runs_clean() {
    run("corpus", true);
}

#[test]
fn regressions_run_clean() {
    run("regressions", false);
}
