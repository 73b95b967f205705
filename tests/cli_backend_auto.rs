//! The command line's backend choice when no adapter opens, and `bench kernels --json` on the
//! GPU: `--backend auto` with an adapter name that matches nothing (`--adapter` or
//! `$CROWDSORT_ADAPTER`) says it falls back and writes byte-identical result files to
//! `--backend cpu` for every tracker; `--backend gpu` then fails with one error line naming
//! the adapter and writes nothing; the GPU rows of `bench kernels --json` have their GPU-only
//! fields (upload, submit, wait+read-back) present, finite, non-negative and summing to the
//! call's time, and the GPU fits exist.

mod common;

use std::path::Path;

use common::{crowdsort_cmd, ok};

const NO_SUCH: &str = "no-such-adapter-xyz";

/// `track` on the built-in demo with `tracker`, the backend arguments `backend` and the
/// environment `env`; returns the run's output.
fn track(tracker: &str, out: &Path, backend: &[&str], env: Option<&str>) -> std::process::Output {
    let mut args = vec![
        "track",
        "--dets",
        "assets/demo/gt",
        "--tracker",
        tracker,
        "--features-file",
        "reference/features.npy",
        "--warps-file",
        "reference/ecc.json",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(backend);
    let mut cmd = crowdsort_cmd(&args);
    match env {
        Some(v) => cmd.env("CROWDSORT_ADAPTER", v),
        None => cmd.env_remove("CROWDSORT_ADAPTER"),
    };
    cmd.output().unwrap()
}

#[test]
fn auto_without_an_adapter_falls_back_to_identical_cpu_results() {
    let dir = tempfile::tempdir().unwrap();
    for tracker in ["sort", "deepsort", "bytetrack", "ocsort", "strongsort"] {
        let cpu = dir.path().join(format!("{tracker}-cpu"));
        ok(&track(tracker, &cpu, &["--backend", "cpu"], None));
        let by_flag = (
            &["--backend", "auto", "--adapter", NO_SUCH][..],
            None,
            "--adapter",
        );
        let by_env = (
            &["--backend", "auto"][..],
            Some(NO_SUCH),
            "$CROWDSORT_ADAPTER",
        );
        for (args, env, how) in [by_flag, by_env] {
            let auto = dir.path().join(format!("{tracker}-auto-{}", env.is_some()));
            let o = track(tracker, &auto, args, env);
            ok(&o);
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                err.contains(&format!(
                    "backend auto: no usable GPU (gpu: no adapter: no Vulkan adapter named like \"{NO_SUCH}\"); using the CPU"
                )),
                "{tracker} {how}: {err}"
            );
            assert!(
                err.contains("compute backend: cpu"),
                "{tracker} {how}: {err}"
            );
            for seq in ["DEMO-01.txt", "DEMO-02.txt"] {
                let want = std::fs::read(cpu.join(seq)).unwrap();
                let got = std::fs::read(auto.join(seq)).unwrap();
                assert!(!want.is_empty(), "{tracker} {seq}");
                // The fallback is the CPU reference itself: byte-equal, asserted exactly.
                assert!(got == want, "{tracker} {how} {seq}: auto differs from cpu");
            }
        }
    }
}

#[test]
fn gpu_without_an_adapter_fails_with_one_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let by_flag = (&["--backend", "gpu", "--adapter", NO_SUCH][..], None);
    let by_env = (&["--backend", "gpu"][..], Some(NO_SUCH));
    for (i, (args, env)) in [by_flag, by_env].into_iter().enumerate() {
        let out = dir.path().join(format!("gpu{i}"));
        let o = track("sort", &out, args, env);
        assert!(!o.status.success(), "{args:?} {env:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
        // One line, the adapter named once (the cause is not repeated as a source).
        assert_eq!(
            errors,
            [format!(
                "error: gpu: no adapter: no Vulkan adapter named like \"{NO_SUCH}\""
            )],
            "{err}"
        );
        assert!(!err.contains("using the CPU"), "{err}");
        assert!(
            !out.join("DEMO-01.txt").exists(),
            "a result file was written"
        );
    }
}

/// Whether a Vulkan adapter opens here (else a SKIPPED notice).
fn vulkan() -> bool {
    let o = crowdsort_cmd(&[
        "bench",
        "kernels",
        "--backend",
        "gpu",
        "--kernels",
        "iou",
        "--tracks",
        "4",
        "--min-time",
        "0",
    ])
    .output()
    .unwrap();
    if o.status.success() {
        return true;
    }
    common::skip(&format!(
        "no Vulkan adapter (apt install mesa-vulkan-drivers): {}",
        String::from_utf8_lossy(&o.stderr).trim()
    ));
    false
}

#[test]
fn bench_kernels_json_has_sane_gpu_fields() {
    if !vulkan() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("k.json");
    ok(&crowdsort_cmd(&[
        "bench",
        "kernels",
        "--backend",
        "cpu,gpu",
        "--tracks",
        "8,16",
        "--dets",
        "5",
        "--dim",
        "4",
        "--min-time",
        "0",
        "--json",
        json.to_str().unwrap(),
    ])
    .output()
    .unwrap());
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let adapter = doc["adapter"].as_str().expect("adapter named");
    assert!(!adapter.is_empty());
    assert_eq!(doc["dets"], 5);
    assert_eq!(doc["dim"], 4);
    let results = doc["results"].as_array().unwrap();
    // 8 kernels x 2 sizes x 2 backends.
    assert_eq!(results.len(), 8 * 2 * 2);
    let gpu: Vec<_> = results.iter().filter(|r| r["backend"] == "gpu").collect();
    assert_eq!(gpu.len(), 16);
    for r in gpu {
        assert_eq!(r["device"], adapter, "{r}");
        assert!(r["calls"].as_u64().unwrap() >= 1, "{r}");
        let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
        let (total, up, sub, rb) = (
            f("us_per_call"),
            f("upload_us"),
            f("submit_us"),
            f("wait_readback_us"),
        );
        for v in [total, up, sub, rb] {
            assert!(v.is_finite() && v >= 0.0, "{r}");
        }
        assert!(total > 0.0, "a GPU call takes time: {r}");
        // Upload and read-back are shares of the call's time, submit the rest: they sum to
        // it (1e-9 relative: float rounding of the JSON's microseconds).
        assert!(up + rb <= total * (1.0 + 1e-9), "{r}");
        assert!((up + sub + rb - total).abs() <= 1e-9 * total, "{r}");
    }
    for r in results.iter().filter(|r| r["backend"] == "cpu") {
        assert_eq!(r["device"], "cpu");
        assert!(r["upload_us"].is_null() && r["submit_us"].is_null(), "{r}");
        assert!(r["wait_readback_us"].is_null(), "{r}");
    }
    let fits = doc["fits"].as_array().unwrap();
    // One fit per kernel and backend over the two sizes.
    assert_eq!(fits.len(), 16);
    for f in fits.iter().filter(|f| f["backend"] == "gpu") {
        for k in ["overhead_us", "per_item_us", "rms_relative_residual"] {
            let v = f[k].as_f64().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{k} in {f}");
        }
    }
}
