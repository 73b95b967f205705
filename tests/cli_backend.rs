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
    assert!(out.contains("predict_xysr n=16"), "{out}");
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
    assert_eq!(doc["fits"].as_array().unwrap().len(), 8);
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(
        plot.starts_with("<svg") && plot.contains("polyline"),
        "{plot}"
    );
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
