//! `crowdsort bench density`: each crowd size is simulated in the same fixed scene, its ground
//! truth must score 100 HOTA against itself, and every tracker is scored on it. The JSON holds
//! the same HOTA as the library computes in-process for the same seed (to 1e-12 relative:
//! serde_json's default float parser may be one ULP off), the table prints it at 2 decimals, HOTA falls as the density rises,
//! and the plot has one line per tracker.

mod common;

use common::{crowdsort, ok};
use crowdsort::compute::SharedBackend;
use crowdsort::eval::Benchmark;
use crowdsort::synth::{CameraMotion, SynthConfig, simulate};
use crowdsort::trackers::{self, TrackerKind};

#[test]
fn bench_density_scores_each_density_as_the_library_does() {
    let dir = tempfile::tempdir().unwrap();
    let (json, plot) = (dir.path().join("d.json"), dir.path().join("d.svg"));
    #[rustfmt::skip]
    let out = ok(&crowdsort(&[
        "bench", "density", "--objects", "40,400", "--frames", "30", "--tracker", "sort,bytetrack",
        "--embedding-dim", "0", "--json", json.to_str().unwrap(), "--plot", plot.to_str().unwrap(),
    ]));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["scene"], serde_json::json!([1920, 1080]));
    let results = doc["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    let hota = |tracker: &str, objects: u64| -> f64 {
        let r = results
            .iter()
            .find(|r| r["tracker"] == tracker && r["objects"] == objects)
            .unwrap_or_else(|| panic!("{tracker} {objects}: {doc}"));
        r["hota"].as_f64().unwrap()
    };
    for tracker in ["sort", "bytetrack"] {
        assert!(
            hota(tracker, 400) < hota(tracker, 40) - 5.0,
            "{tracker}: HOTA must fall with density: {doc}"
        );
    }
    // The same crowd and tracker in-process.
    let cfg = SynthConfig {
        objects: 400,
        frames: 30,
        seed: 0,
        width: Some(1920),
        height: Some(1080),
        camera: CameraMotion::None,
        embedding_dim: 0,
        ..SynthConfig::default()
    };
    let seq = simulate(&cfg).unwrap();
    let mut t =
        trackers::build(TrackerKind::ByteTrack, None, seq.fps, &SharedBackend::cpu()).unwrap();
    let res = trackers::run_sequence(t.as_mut(), &seq.detections()).unwrap();
    let want = seq.evaluate(&res, Benchmark::Mot17).unwrap();
    let (got, want_hota) = (hota("bytetrack", 400), want.field("HOTA").unwrap());
    assert!(
        (got - want_hota).abs() <= 1e-12 * want_hota,
        "{got} vs {want_hota}"
    );
    // IDSW is a count, written as an integer (as `eval --json` writes it).
    let r400 = results
        .iter()
        .find(|r| r["tracker"] == "bytetrack" && r["objects"] == 400)
        .unwrap();
    assert_eq!(
        r400["idsw"].as_u64(),
        Some(want.field("IDSW").unwrap() as u64),
        "{r400}"
    );
    let people = results.iter().find(|r| r["objects"] == 400).unwrap()["people"]
        .as_f64()
        .unwrap();
    let row = out
        .lines()
        .find(|l| l.starts_with(&format!("bytetrack {people:.0} ")))
        .unwrap_or_else(|| panic!("{out}"));
    let printed = format!("{:.2}", want.field("HOTA").unwrap());
    assert_eq!(
        row.split_whitespace().nth(2),
        Some(printed.as_str()),
        "{row}"
    );
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 2, "{svg}");
    assert!(svg.contains("HOTA against crowd density"));
}
