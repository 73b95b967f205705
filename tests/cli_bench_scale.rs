//! `crowdsort bench scale`: the JSON contract of the crowd-scale issue (fields, one result per
//! tracker/backend/size, phases that add up to at most the frame time, transfers only on a
//! device, with the host's waits for it and its submissions inside the frame time and their
//! host share plotted),
//! `--density`, and `--streams`: three streams tracked as a `StreamGroup` report exactly the rows of
//! the three single-stream runs of their seeds (the group changes no output), without a phase
//! split, and on the GPU in fewer round trips per frame than the three streams alone.

mod common;

use common::{crowdsort, ok};
use serde_json::Value;

fn scale(dir: &std::path::Path, name: &str, extra: &[&str]) -> Value {
    let json = dir.join(format!("{name}.json"));
    let mut args = vec![
        "bench",
        "scale",
        "--objects",
        "100",
        "--tracker",
        "sort,bytetrack",
        "--frames",
        "6",
        "--json",
    ];
    args.push(json.to_str().unwrap());
    args.extend_from_slice(extra);
    ok(&crowdsort(&args));
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

fn result<'a>(doc: &'a Value, tracker: &str, backend: &str) -> &'a Value {
    doc["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["tracker"] == tracker && r["backend"] == backend)
        .unwrap_or_else(|| panic!("no {tracker}/{backend} in {doc}"))
}

#[test]
fn bench_scale_json_and_streams_that_change_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let one = scale(dir.path(), "one", &["--seed", "4"]);
    assert_eq!(one["results"].as_array().unwrap().len(), 2);
    for t in ["sort", "bytetrack"] {
        let r = result(&one, t, "cpu");
        assert_eq!(r["objects"], 100);
        assert_eq!(r["streams"], 1);
        assert_eq!(r["frames"], 3, "6 frames less the 3 warm-up ones");
        let (fps, ms) = (
            r["fps"].as_f64().unwrap(),
            r["ms_per_frame"].as_f64().unwrap(),
        );
        assert!((fps * ms - 1000.0).abs() < 1e-6 * 1000.0, "{r}");
        let ph = &r["phases_ms"];
        let sum: f64 = ["predict", "costs", "assign", "update", "other"]
            .iter()
            .map(|k| ph[k].as_f64().unwrap_or_else(|| panic!("phase {k}: {r}")))
            .sum();
        assert!(sum <= ms * (1.0 + 1e-9), "phases {sum} > frame {ms}: {r}");
        assert!(r["transfers_per_frame"].is_null(), "{r}");
        assert!(r["rows"].as_u64().unwrap() > 100, "{r}");
    }
    // Three streams with seeds 4, 5, 6: exactly the rows of three one-stream runs.
    let group = scale(dir.path(), "group", &["--seed", "4", "--streams", "3"]);
    let others = [
        one.clone(),
        scale(dir.path(), "five", &["--seed", "5"]),
        scale(dir.path(), "six", &["--seed", "6"]),
    ];
    for t in ["sort", "bytetrack"] {
        let g = result(&group, t, "cpu");
        assert_eq!(g["streams"], 3);
        assert!(g["phases_ms"].is_null(), "no phase split with streams: {g}");
        let alone: u64 = others
            .iter()
            .map(|d| result(d, t, "cpu")["rows"].as_u64().unwrap())
            .sum();
        assert_eq!(g["rows"].as_u64().unwrap(), alone, "{t}: rows of the group");
    }
    // `--density` packs the same crowd into a smaller scene: other rows, and the JSON says
    // so. A density that is not positive is refused by name.
    let dense = scale(dir.path(), "dense", &["--seed", "4", "--density", "4"]);
    for t in ["sort", "bytetrack"] {
        let (d, r) = (result(&dense, t, "cpu"), result(&one, t, "cpu"));
        let density = |v: &Value| v["density"].as_f64();
        assert_eq!((density(d), density(r)), (Some(4.0), Some(1.0)), "{t}");
        assert_ne!(
            d["rows"], r["rows"],
            "{t}: the denser scene gave the same rows"
        );
    }
    let bad = crowdsort(&["bench", "scale", "--objects", "100", "--density", "0"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("--density"), "{err}");
    let adapter = crowdsort::compute::GpuBackend::new(&Default::default()).map(drop);
    if let Err(e) = adapter {
        return common::skip(&format!("no Vulkan adapter ({e})"));
    }
    let gpu = ["--seed", "4", "--backend", "gpu"];
    let single = scale(dir.path(), "gpu-one", &gpu);
    // The host-share plot: a line per tracker for the GPU backend, the CPU as its unit.
    let host_plot = dir.path().join("host.svg");
    let mut both = vec!["--seed", "4", "--backend", "cpu,gpu", "--host-plot"];
    both.push(host_plot.to_str().unwrap());
    scale(dir.path(), "cpu-gpu", &both);
    let svg = std::fs::read_to_string(&host_plot).expect("host plot");
    for t in ["sort", "bytetrack"] {
        assert!(
            svg.contains(&format!(">{t} gpu<")),
            "{t}: no host-share line"
        );
        assert!(
            !svg.contains(&format!(">{t} cpu<")),
            "{t}: the CPU is the unit"
        );
    }
    let mut three = gpu.to_vec();
    three.extend(["--streams", "3"]);
    let grouped = scale(dir.path(), "gpu-group", &three);
    for t in ["sort", "bytetrack"] {
        let (s, g) = (result(&single, t, "gpu"), result(&grouped, t, "gpu"));
        assert_eq!(s["rows"], result(&one, t, "cpu")["rows"], "{t}: GPU rows");
        assert_eq!(
            g["rows"],
            result(&group, t, "cpu")["rows"],
            "{t}: GPU group rows"
        );
        // One stream's waits for the device and its submissions happen inside its timed
        // frames, one after the other.
        let wait = |r: &Value| r["transfers_per_frame"]["wait_ms"].as_f64().unwrap();
        let submit = |r: &Value| r["transfers_per_frame"]["submit_ms"].as_f64().unwrap();
        let ms = s["ms_per_frame"].as_f64().unwrap();
        assert!(
            wait(s) > 0.0 && submit(s) > 0.0 && wait(s) + submit(s) <= ms,
            "{t}: waited and submitted of {ms} ms: {s}"
        );
        assert!(
            wait(g) > 0.0 && submit(g) > 0.0,
            "{t}: the group's waits: {g}"
        );
        // A simulated crowd never exceeds the device's limits: nothing falls back to the host.
        let fell_back = |r: &Value| r["transfers_per_frame"]["host_fallbacks"].as_f64();
        assert_eq!(fell_back(s), Some(0.0), "{t}: host fallbacks: {s}");
        assert_eq!(
            fell_back(g),
            Some(0.0),
            "{t}: the group's host fallbacks: {g}"
        );
        let trips = |r: &Value| r["transfers_per_frame"]["readbacks"].as_f64().unwrap();
        assert!(
            trips(g) < 2.0 * trips(s),
            "{t}: {} round trips a frame for 3 streams, {} for one",
            trips(g),
            trips(s)
        );
    }
}
