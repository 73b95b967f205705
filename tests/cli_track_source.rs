//! End-to-end tests of `crowdsort track --source` (detect with YOLOv8n, track with ByteTrack)
//! on a few MOT17-mini frames: results, JSON lines, annotated frames, scoring with `--eval`,
//! and the error for a bad model path (video sources: `cli_video.rs`). Tests needing the
//! shared data or ONNX Runtime print `SKIPPED: ...` and pass without them, unless
//! `CROWDSORT_STRICT=1`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

/// The int8 model and the MOT17-mini folder, when both are present and ORT is installed.
fn inputs() -> Option<(PathBuf, PathBuf)> {
    let model = common::shared_path("models/yolov8n_int8.onnx")?;
    let mini = common::shared_path("data/MOT17-mini")?;
    common::ort_available().then_some((model, mini))
}

fn track(args: &[&str]) -> Output {
    common::crowdsort_cmd(&["track"])
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn folder_of_frames_gives_results_jsonl_and_annotated_frames() {
    let Some((model, mini)) = inputs() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("clip/img1");
    std::fs::create_dir_all(&frames).unwrap();
    for f in ["000001.jpg", "000002.jpg", "000003.jpg"] {
        std::fs::copy(mini.join("MOT17-09-FRCNN/img1").join(f), frames.join(f)).unwrap();
    }
    let (out, jsonl, saved) = (
        dir.path().join("out"),
        dir.path().join("tracks.jsonl"),
        dir.path().join("annotated"),
    );
    #[rustfmt::skip]
    let res = track(&[
        "--source", s(&frames), "--model", s(&model), "--tracker", "bytetrack",
        "--classes", "person", "--out", s(&out), "--jsonl", s(&jsonl),
        "--save-frames", s(&saved),
    ]);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{stderr}");
    for stage in [
        "decode",
        "letterbox",
        "detect",
        "postprocess",
        "track",
        "write",
    ] {
        assert!(stderr.contains(stage), "{stage} missing from\n{stderr}");
    }

    // No seqinfo.ini: the sequence is named after the folder above img1/.
    let rows = crowdsort::io::read_results(&out.join("clip.txt"), 3).unwrap();
    assert!(
        rows.len() >= 3,
        "expected tracks in 3 crowded frames, got {rows:?}"
    );
    assert!(rows.iter().all(|r| (1..=3).contains(&r.frame) && r.id >= 1));

    let text = std::fs::read_to_string(&jsonl).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], i + 1);
        for t in l["tracks"].as_array().unwrap() {
            for k in ["id", "x", "y", "w", "h", "score"] {
                assert!(t[k].is_number(), "{k} in {t}");
            }
        }
    }
    let tracked: usize = lines
        .iter()
        .map(|l| l["tracks"].as_array().unwrap().len())
        .sum();
    assert_eq!(tracked, rows.len());

    for f in ["000001.jpg", "000002.jpg", "000003.jpg"] {
        let img = image::open(saved.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), (1920, 1080));
    }
}

#[test]
fn mot_sequence_is_named_by_seqinfo_and_scored() {
    let Some((model, mini)) = inputs() else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let img1 = mini.join("MOT17-02-FRCNN/img1");
    #[rustfmt::skip]
    let res = track(&[
        "--source", s(&img1), "--model", s(&model), "--tracker", "bytetrack",
        "--classes", "person", "--out", s(out.path()), "--eval", s(&mini),
    ]);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{stderr}");
    assert!(out.path().join("MOT17-02-FRCNN.txt").is_file());
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        stdout.contains("HOTA") && stdout.contains("MOT17-02-FRCNN"),
        "{stdout}"
    );
}

#[test]
fn bad_model_path_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("frame.png");
    image::RgbImage::new(32, 24).save(&img).unwrap();
    let model = dir.path().join("missing.onnx");
    #[rustfmt::skip]
    let res = track(&[
        "--source", s(&img), "--model", s(&model), "--tracker", "sort", "--out", s(dir.path()),
    ]);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success());
    assert!(
        stderr.contains("missing.onnx") && stderr.contains("not found"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn dets_or_source_is_required() {
    let dir = tempfile::tempdir().unwrap();
    let res = track(&["--tracker", "sort", "--out", s(dir.path())]);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success());
    assert!(stderr.contains("--dets"), "{stderr}");
}

/// A clip folder of `n` MOT17-09 frames (1920x1080) in a temporary folder.
fn clip(mini: &Path, n: usize) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("clip/img1");
    std::fs::create_dir_all(&frames).unwrap();
    for i in 1..=n {
        let f = format!("{i:06}.jpg");
        std::fs::copy(mini.join("MOT17-09-FRCNN/img1").join(&f), frames.join(&f)).unwrap();
    }
    dir
}

#[test]
fn missing_ground_truth_fails_before_the_first_frame() {
    // No model is needed to find out: the check comes before the model is loaded.
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("clip/img1");
    std::fs::create_dir_all(&frames).unwrap();
    image::RgbImage::new(8, 8)
        .save(frames.join("000001.png"))
        .unwrap();
    let (out, gt) = (dir.path().join("out"), dir.path().join("gt"));
    std::fs::create_dir_all(gt.join("clip")).unwrap();
    #[rustfmt::skip]
    let res = track(&[
        "--source", s(&frames), "--model", "no-such-model.onnx", "--tracker", "sort",
        "--out", s(&out), "--eval", s(&gt), "--name", "NAMED",
    ]);
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success());
    // `--name` names the ground-truth folder too.
    assert!(
        err.contains("sequence NAMED") && err.contains("NAMED/seqinfo.ini"),
        "{err}"
    );
    assert!(
        !err.contains("no-such-model") && !out.join("NAMED.txt").exists(),
        "{err}"
    );
    #[rustfmt::skip]
    let res = track(&[
        "--source", s(&frames), s(&frames), "--model", "m.onnx", "--tracker", "sort",
        "--out", s(&out), "--name", "X",
    ]);
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(
        err.contains("--name, --jsonl, --save-frames and --save-video take a single --source"),
        "{err}"
    );
}

#[test]
fn name_and_hint_when_thresholds_drop_most_detections() {
    let Some((model, mini)) = inputs() else {
        return;
    };
    let dir = clip(&mini, 3);
    let (frames, out) = (dir.path().join("clip/img1"), dir.path().join("out"));
    let run = |extra: &[&str]| {
        #[rustfmt::skip]
        let mut args = vec![
            "--source", s(&frames), "--model", s(&model), "--tracker", "ocsort",
            "--classes", "person", "--out", s(&out), "--name", "MY-SEQ",
        ];
        args.extend(extra);
        let res = track(&args);
        let err = String::from_utf8_lossy(&res.stderr).into_owned();
        assert!(res.status.success(), "{err}");
        err
    };
    let err = run(&[]);
    let hint = err
        .lines()
        .find(|l| l.starts_with("hint: "))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        hint.contains("detections score below ocsort's det_thresh = 0.6 and are not associated")
            && hint.ends_with("try --config assets/configs/ocsort_yolov8.toml"),
        "{hint}"
    );
    let pct: f64 = hint["hint: ".len()..]
        .split('%')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(pct > 50.0 && pct <= 100.0, "{hint}");
    let default_rows = crowdsort::io::read_results(&out.join("MY-SEQ.txt"), 3).unwrap();
    // The preset keeps most of them: no hint, and more people tracked.
    let err = run(&["--config", "assets/configs/ocsort_yolov8.toml"]);
    assert!(!err.contains("hint:"), "{err}");
    let preset_rows = crowdsort::io::read_results(&out.join("MY-SEQ.txt"), 3).unwrap();
    assert!(
        preset_rows.len() > default_rows.len(),
        "{} vs {}",
        preset_rows.len(),
        default_rows.len()
    );
}
