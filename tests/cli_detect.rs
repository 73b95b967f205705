//! End-to-end tests of `crowdsort detect` on the committed tiny model: JSON output, annotated
//! images, the GPU-backend error without an adapter and the missing-library error (in a fresh
//! process, so the ONNX Runtime load really fails). Tests that need ONNX Runtime print
//! `SKIPPED: ...` and pass when it is not installed (`scripts/fetch-onnxruntime.sh`), unless
//! `CROWDSORT_STRICT=1`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::ort_available;

fn tiny_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tiny_yolo.onnx")
}

fn crowdsort(args: &[&str]) -> Command {
    let mut cmd = common::crowdsort_cmd(&["detect"]);
    cmd.args(args);
    cmd
}

#[test]
fn json_and_annotated_images_for_a_folder() {
    if !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("img1");
    std::fs::create_dir(&frames).unwrap();
    for name in ["000002.png", "000001.png"] {
        image::RgbImage::new(128, 96)
            .save(frames.join(name))
            .unwrap();
    }
    let json = dir.path().join("out/dets.json");
    let save = dir.path().join("annotated");
    let model = tiny_model();
    let out = crowdsort(&[
        "--source",
        frames.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--classes",
        "cat",
        "--json",
        json.to_str().unwrap(),
        "--save",
        save.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("inference") && stderr.contains("ms/frame"),
        "{stderr}"
    );
    // A summary on stdout, and a `wrote` line per output on stderr.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("2 frame(s), 6 boxes (3.00 per frame)\n"),
        "{stdout}"
    );
    assert!(stdout.contains("per class: cat: 6"), "{stdout}");
    assert!(
        stderr.contains(&format!("wrote {}", json.display())),
        "{stderr}"
    );
    let wrote_save = format!("wrote 2 annotated frame(s) to {}", save.display());
    assert!(stderr.contains(&wrote_save), "{stderr}");

    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let frames_json = v.as_array().unwrap();
    assert_eq!(frames_json.len(), 2);
    assert_eq!(frames_json[1]["frame"], 2);
    let boxes = frames_json[0]["boxes"].as_array().unwrap();
    assert_eq!(boxes.len(), 3); // the "dog's" box is filtered out
    let b = &boxes[0];
    assert_eq!(
        (b["class"].as_u64(), b["label"].as_str()),
        (Some(0), Some("cat"))
    );
    let xywh = ["x", "y", "w", "h"].map(|k| b[k].as_f64().unwrap());
    assert_eq!(xywh, [46.0, 28.0, 40.0, 40.0]);
    assert!((b["score"].as_f64().unwrap() - 0.9).abs() < 1e-6);

    let annotated = image::open(save.join("000001.png")).unwrap().to_rgb8();
    assert_eq!(annotated.dimensions(), (128, 96));
    assert_ne!(annotated.get_pixel(46, 40).0, [0, 0, 0]); // left edge of the first box
    assert_eq!(annotated.get_pixel(60, 50).0, [0, 0, 0]); // its inside is untouched
}

#[test]
fn missing_library_gives_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("a.png");
    image::RgbImage::new(8, 8).save(&img).unwrap();
    let out = crowdsort(&[
        "--source",
        img.to_str().unwrap(),
        "--model",
        tiny_model().to_str().unwrap(),
    ])
    .env("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so")
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("/nonexistent/libonnxruntime.so"),
        "{stderr}"
    );
    assert!(stderr.contains("scripts/fetch-onnxruntime.sh"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn gpu_backend_without_adapter_is_an_error() {
    let model = tiny_model();
    let model = model.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("a.png");
    image::RgbImage::new(8, 8).save(&img).unwrap();
    let img = img.to_str().unwrap();
    let out = crowdsort(&["--source", img, "--model", model, "--backend", "gpu"])
        .env("CROWDSORT_ADAPTER", "no-such-adapter")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("--backend gpu"), "{stderr}");
    assert!(stderr.contains("no-such-adapter"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
