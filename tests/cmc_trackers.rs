//! Camera-motion compensation for SORT, ByteTrack (BoT-SORT style) and OC-SORT (Deep OC-SORT
//! style, observations included) with `cmc = true` in their configs, off by default: on a
//! simulated crowd filmed by a shaking camera (300 people, 150 frames at 1920x1080,
//! `crowdsort::synth`'s `shake`, its true per-frame warps), moving
//! the predicted boxes by the warp raises HOTA and lowers the identity switches. The off
//! switch leaves the tracks unchanged when the input has no warps, and the CLI accepts
//! `--cmc` for these trackers only with the option on.

mod common;

use crowdsort::compute::SharedBackend;
use crowdsort::eval::Benchmark;
use crowdsort::synth::{CameraMotion, SynthConfig, simulate};
use crowdsort::trackers::{self, SequenceDetections, TrackerKind};

fn run(
    kind: TrackerKind,
    config: Option<&str>,
    dets: &SequenceDetections,
    fps: f64,
) -> Vec<crowdsort::io::MotRecord> {
    let mut t = trackers::build(kind, config, fps, &SharedBackend::cpu()).unwrap();
    trackers::run_sequence(t.as_mut(), dets).unwrap()
}

#[test]
fn compensation_helps_sort_bytetrack_and_ocsort_under_camera_shake() {
    let seq = simulate(&SynthConfig {
        objects: 300,
        frames: 150,
        seed: 5,
        camera: CameraMotion::Shake,
        width: Some(1920),
        height: Some(1080),
        ..Default::default()
    })
    .unwrap();
    let dets = seq.detections();
    assert!(dets.warps.is_some(), "the shaking camera gives warps");
    // Measured (this seed): SORT HOTA 51.089 -> 53.287, IDSW 447 -> 406; ByteTrack HOTA
    // 63.639 -> 65.109, IDSW 171 -> 159; OC-SORT HOTA 51.311 -> 52.427, IDSW 128 -> 49.
    // Asserted: at least +1 HOTA and fewer switches.
    for kind in [
        TrackerKind::Sort,
        TrackerKind::ByteTrack,
        TrackerKind::OcSort,
    ] {
        let score = |config| {
            seq.evaluate(&run(kind, config, &dets, seq.fps), Benchmark::Mot17)
                .unwrap()
        };
        let (off, on) = (score(None), score(Some("cmc = true")));
        let (h0, h1) = (off.field("HOTA").unwrap(), on.field("HOTA").unwrap());
        let (s0, s1) = (off.field("IDSW").unwrap(), on.field("IDSW").unwrap());
        eprintln!(
            "{}: HOTA {h0:.3} -> {h1:.3}, IDSW {s0} -> {s1}",
            kind.name()
        );
        assert!(h1 > h0 + 1.0, "{}: HOTA {h0:.3} -> {h1:.3}", kind.name());
        assert!(s1 < s0, "{}: IDSW {s0} -> {s1}", kind.name());
        // Without warps in the input the option changes nothing.
        let still = SequenceDetections {
            warps: None,
            ..dets.clone()
        };
        assert_eq!(
            run(kind, None, &still, seq.fps),
            run(kind, Some("cmc = true"), &still, seq.fps),
            "{}",
            kind.name()
        );
    }
}

#[test]
fn cli_takes_cmc_only_when_the_tracker_compensates() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seqs");
    let d = dir.to_str().unwrap();
    let o = common::crowdsort(&[
        "synth",
        "--objects",
        "5",
        "--frames",
        "3",
        "--name",
        "S",
        "--out",
        d,
    ]);
    common::ok(&o);
    let out = tmp.path().join("out");
    for tracker in ["sort", "bytetrack", "ocsort", "deepsort"] {
        let o = common::crowdsort(&[
            "track",
            "--dets",
            d,
            "--tracker",
            tracker,
            "--cmc",
            "ecc",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success(),
            "{tracker}: --cmc without compensation must fail"
        );
        if tracker != "deepsort" {
            assert!(err.contains("cmc = true"), "{tracker}: {err}");
        }
    }
    use TrackerKind::*;
    assert!(Sort.compensates_camera_motion(Some("cmc = true")));
    assert!(ByteTrack.compensates_camera_motion(Some("cmc = true")));
    assert!(OcSort.compensates_camera_motion(Some("cmc = true")));
    assert!(!Sort.compensates_camera_motion(None) && !ByteTrack.compensates_camera_motion(None));
    assert!(!OcSort.compensates_camera_motion(None) && !DeepSort.compensates_camera_motion(None));
    assert!(StrongSort.compensates_camera_motion(None));
    assert!(!StrongSort.compensates_camera_motion(Some("ecc = false")));
}
