//! The command line's compute backends: `bench kernels` with tiny sizes writes JSON of the
//! documented shape and an SVG plot; `--backend auto` says which backend it chose;
//! `--backend gpu` with an adapter name that matches nothing fails with a typed error.

mod common;

use common::{crowdsort, ok};

#[test]
fn bench_kernels_writes_json_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("k.json");
    let svg = dir.path().join("k.svg");
    let out = ok(&crowdsort(&[
        "bench",
        "kernels",
        "--backend",
        "cpu",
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
        "--plot",
        svg.to_str().unwrap(),
    ]));
    // The devices once, above an aligned table with one row per kernel, size and backend.
    assert_eq!(out.matches("devices:").count(), 1, "{out}");
    let lines: Vec<&str> = out.lines().collect();
    let header = lines.iter().find(|l| l.starts_with("kernel")).unwrap();
    let row = lines
        .iter()
        .find(|l| {
            l.split_whitespace()
                .take(3)
                .eq(["predict_xysr", "16", "cpu"])
        })
        .unwrap_or_else(|| panic!("{out}"));
    let end = |l: &str, word: &str| l.find(word).map(|i| i + word.len());
    assert_eq!(end(header, "backend"), end(row, "cpu"), "{header}\n{row}");
    assert!(!out.contains("(cpu)"), "{out}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let results = doc["results"].as_array().unwrap();
    assert_eq!(results.len(), 8 * 2);
    for r in results {
        for key in ["kernel", "backend", "device", "n", "calls", "us_per_call"] {
            assert!(!r[key].is_null(), "{key} in {r}");
        }
        assert_eq!(r["backend"], "cpu");
        assert!(r["upload_us"].is_null() && r["wait_readback_us"].is_null());
        assert!(r["us_per_call"].as_f64().unwrap() >= 0.0);
    }
    assert!(doc["adapter"].is_null());
    let fits = doc["fits"].as_array().unwrap();
    assert_eq!(fits.len(), 8);
    for f in fits {
        // Least squares over both sizes: never a negative coefficient, always a residual.
        assert!(f["overhead_us"].as_f64().unwrap() >= 0.0, "{f}");
        assert!(f["per_item_us"].as_f64().unwrap() >= 0.0, "{f}");
        assert!(f["rms_relative_residual"].as_f64().unwrap() >= 0.0, "{f}");
    }
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg"), "{plot}");
    // One panel (bold title) and one CPU line per kernel.
    assert_eq!(plot.matches("font-weight=\"bold\"").count(), 8);
    assert_eq!(plot.matches("<polyline").count(), 8);
}

#[test]
fn unknown_kernel_names_fail_before_any_work_and_list_the_names() {
    let o = crowdsort(&[
        "bench",
        "kernels",
        "--kernels",
        "iou,nope",
        "--backend",
        "gpu",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("invalid value 'nope'"), "{err}");
    assert!(err.contains("predict_xyah, predict_xysr, update, gating, iou, cosine, min_bank, ema"));
    assert!(
        !err.contains("GPU adapter"),
        "the adapter was opened: {err}"
    );
    let help =
        String::from_utf8_lossy(&crowdsort(&["bench", "kernels", "--help"]).stdout).into_owned();
    assert!(
        help.contains("predict_xyah, predict_xysr, update, gating"),
        "{help}"
    );
}

/// With `XDG_RUNTIME_DIR` unset, empty or relative, a GPU run must not print Mesa's
/// `error: XDG_RUNTIME_DIR is invalid or not set in the environment.`
#[test]
fn no_xdg_runtime_dir_error_from_vulkan() {
    let args = [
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
    ];
    for value in [None, Some(""), Some("relative/dir")] {
        let mut cmd = common::crowdsort_cmd(&args);
        match value {
            None => cmd.env_remove("XDG_RUNTIME_DIR"),
            Some(v) => cmd.env("XDG_RUNTIME_DIR", v),
        };
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if !o.status.success() && err.contains("no Vulkan adapter") {
            common::skip("no Vulkan adapter (apt install mesa-vulkan-drivers)");
            return;
        }
        assert!(o.status.success(), "{err}");
        assert!(err.contains("GPU adapter"), "{err}");
        assert!(!err.contains("XDG_RUNTIME_DIR"), "{value:?}: {err}");
    }
}

#[test]
fn auto_says_which_backend_and_gpu_without_adapter_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("auto");
    let o = crowdsort(&[
        "track",
        "--dets",
        "assets/demo/gt",
        "--tracker",
        "sort",
        "--backend",
        "auto",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("compute backend: "), "{err}");
    let o = crowdsort(&[
        "track",
        "--dets",
        "assets/demo/gt",
        "--tracker",
        "sort",
        "--backend",
        "gpu",
        "--adapter",
        "no-such-adapter-xyz",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no adapter"), "{err}");
}
