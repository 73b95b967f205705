//! `crowdsort track --source` when a frame fails mid-run: a truncated JPEG in the middle of a
//! folder of TUD-Campus frames stops the run with an error that names the frame and the file,
//! and the results of every frame before it are written (the same rows as a run over those
//! frames alone). Needs the shared frames, the YOLOv8n model and ONNX Runtime (`SKIPPED: ...`
//! without them, a failure with `CROWDSORT_STRICT=1`).
//!
//! The same holds when ONNX Runtime itself fails on a frame: `assets/models/tiny_fails_dark.onnx`
//! (written by `scripts/make_tiny_onnx.py`) ends in a Reshape whose target shape is computed
//! from the input and is invalid for a dark frame, so ONNX Runtime's run errors on exactly the
//! frame the test makes dark. Needs only ONNX Runtime.

mod common;

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_truncated_frame_stops_the_run_and_keeps_the_results_before_it() {
    let (Some(model), Some(frames)) = (
        common::shared_path("models/yolov8n_fp32.onnx"),
        common::shared_path("data/frames/TUD-Campus/img1"),
    ) else {
        return;
    };
    if !common::ort_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (bad, good) = (tmp.path().join("bad"), tmp.path().join("good"));
    for dir in [&bad, &good] {
        std::fs::create_dir_all(dir).unwrap();
    }
    for i in 1..=6 {
        let name = format!("{i:06}.jpg");
        let bytes = std::fs::read(frames.join(&name)).unwrap();
        if i == 4 {
            std::fs::write(bad.join(&name), &bytes[..3000]).unwrap();
        } else {
            std::fs::write(bad.join(&name), &bytes).unwrap();
        }
        if i < 4 {
            std::fs::write(good.join(&name), &bytes).unwrap();
        }
    }
    let run = |src: &Path, out: &Path| {
        common::crowdsort_cmd(&["track"])
            .args([
                "--source",
                s(src),
                "--model",
                s(&model),
                "--tracker",
                "bytetrack",
            ])
            .args(["--out", s(out)])
            .output()
            .unwrap()
    };
    let (out_bad, out_good) = (tmp.path().join("out-bad"), tmp.path().join("out-good"));
    let o = run(&bad, &out_bad);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a truncated frame must fail the run");
    assert!(
        err.contains("stopped after frame 3")
            && err.contains("frame 4")
            && err.contains("000004.jpg")
            && err.contains("truncated"),
        "the error names the frame, the file and the cause: {err}"
    );
    let o = run(&good, &out_good);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let partial = std::fs::read_to_string(out_bad.join("bad.txt")).unwrap();
    let whole = std::fs::read_to_string(out_good.join("good.txt")).unwrap();
    assert!(!whole.is_empty());
    assert_eq!(
        partial, whole,
        "the results of frames 1-3 are written as a run over them alone"
    );
}

#[test]
fn onnx_runtime_failing_on_a_frame_stops_the_run_and_keeps_the_results_before_it() {
    if !common::ort_available() {
        return;
    }
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tiny_fails_dark.onnx");
    let tmp = tempfile::tempdir().unwrap();
    let (bad, good) = (tmp.path().join("bad"), tmp.path().join("good"));
    for dir in [&bad, &good] {
        std::fs::create_dir_all(dir).unwrap();
    }
    // Mid-grey frames (input mean 0.59) give the model's constant detections; frame 5 is black
    // (mean 0), which the model's Reshape cannot take.
    for i in 1..=8 {
        let grey = if i == 5 { 0 } else { 150 };
        let img = image::RgbImage::from_pixel(64, 64, image::Rgb([grey; 3]));
        img.save(bad.join(format!("{i:06}.png"))).unwrap();
        if i < 5 {
            img.save(good.join(format!("{i:06}.png"))).unwrap();
        }
    }
    let run = |src: &Path, out: &Path| {
        common::crowdsort_cmd(&["track", "--tracker", "sort"])
            .args(["--source", s(src), "--model", s(&model), "--out", s(out)])
            .output()
            .unwrap()
    };
    let (out_bad, out_good) = (tmp.path().join("out-bad"), tmp.path().join("out-good"));
    let o = run(&bad, &out_bad);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "an ONNX Runtime failure must fail the run"
    );
    assert!(
        err.contains("stopped after frame 4") && err.contains("frame 5") && err.contains("Gather"),
        "the error names the frame and ONNX Runtime's cause: {err}"
    );
    assert_eq!(err.matches("panicked").count(), 0, "{err}");
    let o = run(&good, &out_good);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let partial = std::fs::read_to_string(out_bad.join("bad.txt")).unwrap();
    let whole = std::fs::read_to_string(out_good.join("good.txt")).unwrap();
    // The model's constant head gives 5 boxes above the default confidence on a grey frame.
    assert_eq!(
        whole.lines().count(),
        4 * 5,
        "5 boxes tracked in frames 1-4: {whole}"
    );
    assert_eq!(
        partial, whole,
        "frames 1-4 are written as a run over them alone"
    );
}
