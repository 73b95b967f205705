//! Detector tests: Ultralytics-parity numbers on `bus.jpg` with the shared YOLOv8n models, the
//! committed tiny synthetic models (shapes, decoding, errors). The per-stage timings on
//! 1920x1080 MOT17 frames are a benchmark (`cargo bench --bench detect`). The letterbox and
//! NMS unit tests live beside the code (`cargo test --lib detect`).
//!
//! Shared data comes from `$CROWDSORT_SHARED` (default `<CARGO_MANIFEST_DIR>/../shared`) and
//! ONNX Runtime from `scripts/fetch-onnxruntime.sh`; when either is missing a test prints
//! `SKIPPED: ...` and passes, unless `CROWDSORT_STRICT=1`.

mod common;

use std::path::{Path, PathBuf};

use common::{ort_available, shared_path};
use crowdsort::Error;
use crowdsort::detect::{ClassSelector, DetectConfig, Detection, Detector};
use crowdsort::io::{JpegDecoder, load_image_with};

fn tiny(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/models")
        .join(name)
}

fn detect_file(model: &Path, image: &Path, config: &DetectConfig) -> Vec<Detection> {
    detect_file_with(model, image, config, JpegDecoder::default())
}

fn detect_file_with(
    model: &Path,
    image: &Path,
    config: &DetectConfig,
    jpeg: JpegDecoder,
) -> Vec<Detection> {
    let img = load_image_with(image, jpeg).unwrap();
    let mut det = Detector::new(model, config).unwrap();
    det.detect(img.as_raw(), img.width(), img.height()).unwrap()
}

/// Checks `dets` against `(class, score, [x1, y1, x2, y2])`: same count, and each wanted box
/// matched by a distinct detection of its class with IoU > 0.9, a score within `tol` and
/// corners within `px` pixels.
fn assert_matches(dets: &[Detection], want: &[(usize, f32, [f32; 4])], tol: f32, px: f32) {
    let got: Vec<(usize, f32)> = dets.iter().map(|d| (d.class, d.score)).collect();
    assert_eq!(dets.len(), want.len(), "{got:?}");
    let mut used = vec![false; dets.len()];
    for (class, score, xyxy) in want {
        let best = dets
            .iter()
            .enumerate()
            .filter(|(i, d)| !used[*i] && d.class == *class)
            .map(|(i, d)| (i, crowdsort::geometry::iou(d.xyxy(), *xyxy)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, iou)) = best.filter(|(_, iou)| *iou > 0.9) else {
            panic!("no detection of class {class} at {xyxy:?} in {dets:?}");
        };
        used[i] = true;
        assert!(
            (dets[i].score - score).abs() <= tol,
            "{:?} vs {score} (IoU {iou})",
            dets[i]
        );
        let got = dets[i].xyxy();
        let off = (0..4).map(|k| (got[k] - xyxy[k]).abs()).fold(0.0, f32::max);
        assert!(off <= px, "{:?} is {off} px from {xyxy:?}", dets[i]);
    }
    let scores: Vec<f32> = dets.iter().map(|d| d.score).collect();
    assert!(
        scores.windows(2).all(|w| w[0] >= w[1]),
        "not sorted: {scores:?}"
    );
}

/// Ultralytics (cv2.imread, cv2 INTER_LINEAR letterbox, onnxruntime 1.32) on bus.jpg with
/// yolov8n_int8.onnx at conf 0.25, in descending score order.
const BUS_INT8: [(usize, f32, [f32; 4]); 5] = [
    (0, 0.899, [50.5, 397.8, 243.5, 903.4]),
    (0, 0.896, [221.4, 407.7, 342.8, 856.2]),
    (0, 0.890, [671.6, 372.3, 809.8, 879.2]),
    (5, 0.822, [34.4, 230.8, 800.0, 766.4]),
    (0, 0.312, [0.1, 561.7, 55.8, 868.2]),
];

/// The same Ultralytics pipeline fed with the RGB pixels that the `image` crate decodes
/// (zune-jpeg, which differs from cv2's libjpeg-turbo by up to 4 levels in 10% of the
/// values): what `JpegDecoder::Image` must give.
const BUS_INT8_IMAGE_CRATE: [(usize, f32, [f32; 4]); 5] = [
    (0, 0.8947, [221.4, 408.1, 342.6, 857.1]),
    (0, 0.8927, [50.7, 397.5, 243.1, 904.3]),
    (0, 0.8922, [672.0, 374.1, 810.2, 878.6]),
    (5, 0.8339, [33.9, 232.4, 800.1, 766.5]),
    (0, 0.3258, [0.3, 559.8, 55.2, 868.1]),
];

/// The same pipeline with yolov8n_fp32.onnx.
const BUS_FP32: [(usize, f32, [f32; 4]); 5] = [
    (0, 0.907, [671.8, 375.2, 809.7, 878.9]),
    (0, 0.901, [221.4, 407.8, 343.1, 857.0]),
    (0, 0.900, [50.5, 396.6, 243.5, 904.4]),
    (5, 0.832, [33.9, 230.2, 799.8, 769.9]),
    (0, 0.374, [0.0, 550.0, 56.8, 871.4]),
];

/// Detections on bus.jpg decoded by `jpeg` must match `want` within `tol` in score and `px`
/// pixels.
fn bus_case(model: &str, jpeg: JpegDecoder, want: &[(usize, f32, [f32; 4])], tol: f32, px: f32) {
    let (Some(model), Some(bus)) = (
        shared_path(&format!("models/{model}")),
        shared_path("data/images/bus.jpg"),
    ) else {
        return;
    };
    if !ort_available() {
        return;
    }
    let dets = detect_file_with(&model, &bus, &DetectConfig::default(), jpeg);
    for d in &dets {
        eprintln!(
            "{model:?}: class {} score {:.4} xyxy {:?}",
            d.class,
            d.score,
            d.xyxy()
        );
    }
    assert_matches(&dets, want, tol, px);
}

#[test]
fn bus_int8_matches_ultralytics() {
    // libjpeg-turbo decoding gives cv2's pixels, so the scores agree to the reference's
    // rounding; an antialiased resize would give 0.391 for the 4th person.
    // The references are rounded to 0.001 and 0.1 px.
    bus_case(
        "yolov8n_int8.onnx",
        JpegDecoder::Libjpeg,
        &BUS_INT8,
        0.001,
        0.1,
    );
    // zune-jpeg alone moves the scores by up to 0.014 (bus 0.834, 4th person 0.326). These
    // corners were rounded from centre and size, hence the looser 0.3 px.
    bus_case(
        "yolov8n_int8.onnx",
        JpegDecoder::Image,
        &BUS_INT8_IMAGE_CRATE,
        0.001,
        0.3,
    );
}

#[test]
fn bus_fp32_matches_ultralytics() {
    bus_case(
        "yolov8n_fp32.onnx",
        JpegDecoder::Libjpeg,
        &BUS_FP32,
        0.001,
        0.1,
    );
}

/// FNV-1a 64 of a byte slice.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn libjpeg_decoding_is_bit_exact_with_opencv() {
    // cv2.imread(path)[:, :, ::-1] (opencv-python 4.x, libjpeg-turbo): FNV-1a 64 and sum of
    // the RGB bytes.
    let cases = [
        (
            "data/images/bus.jpg",
            (810, 1080),
            0x06a1_e636_02d5_a5aa,
            307_315_449,
        ),
        (
            "data/images/zidane.jpg",
            (1280, 720),
            0x6f84_42d9_936f_e550,
            164_926_471,
        ),
    ];
    for (rel, size, hash, sum) in cases {
        let Some(path) = shared_path(rel) else {
            return;
        };
        let img = load_image_with(&path, JpegDecoder::Libjpeg).unwrap();
        assert_eq!(img.dimensions(), size, "{rel}");
        let total: u64 = img.as_raw().iter().map(|&v| u64::from(v)).sum();
        assert_eq!(total, sum, "{rel}: pixel sum");
        assert_eq!(fnv1a(img.as_raw()), hash, "{rel}: pixel hash");
    }
}

#[test]
fn bus_person_filter_and_names() {
    let (Some(model), Some(bus)) = (
        shared_path("models/yolov8n_int8.onnx"),
        shared_path("data/images/bus.jpg"),
    ) else {
        return;
    };
    if !ort_available() {
        return;
    }
    let config = DetectConfig {
        classes: Some(vec![ClassSelector::Name("person".into())]),
        ..Default::default()
    };
    let det = Detector::new(&model, &config).unwrap();
    assert_eq!(det.names().len(), 80);
    assert_eq!(
        (det.names()[0].as_str(), det.names()[5].as_str()),
        ("person", "bus")
    );
    assert_eq!(det.input_size(), (640, 640));
    let dets = detect_file(&model, &bus, &config);
    assert_eq!(dets.len(), 4);
    assert!(dets.iter().all(|d| d.class == 0));
}

#[test]
fn tiny_model_decodes_through_the_whole_pipeline() {
    if !ort_available() {
        return;
    }
    let mut det = Detector::new(&tiny("tiny_yolo.onnx"), &DetectConfig::default()).unwrap();
    assert_eq!(det.input_size(), (64, 64)); // the model's fixed size wins over input_size
    assert_eq!(det.names(), ["cat", "dog's"]);

    // A white 64x64 image: no letterbox change, the input mean (1.0) is anchor 0's score, so
    // anchor 0 beats the 0.9 box of anchor 1 (IoU 0.90) and suppresses it.
    let white = vec![255u8; 64 * 64 * 3];
    let dets = det.detect(&white, 64, 64).unwrap();
    assert_matches(
        &dets,
        &[
            (0, 1.0, [22.0, 22.0, 42.0, 42.0]),
            (1, 0.8, [23.0, 22.0, 43.0, 42.0]),
            (0, 0.6, [52.0, 0.0, 64.0, 12.0]), // clipped at the right and top
            (0, 0.3, [6.0, 6.0, 14.0, 14.0]),
        ],
        1e-5,
        1e-4,
    );

    // A black 128x96 image: gain 0.5, 8 grey rows above and below; mean 28.5/255 < conf.
    let black = vec![0u8; 128 * 96 * 3];
    let dets = det.detect(&black, 128, 96).unwrap();
    assert_matches(
        &dets,
        &[
            (0, 0.9, [46.0, 28.0, 86.0, 68.0]),
            (1, 0.8, [46.0, 28.0, 86.0, 68.0]), // same box, other class: kept
            (0, 0.6, [104.0, 0.0, 128.0, 8.0]),
            (0, 0.3, [12.0, 0.0, 28.0, 12.0]),
        ],
        1e-5,
        1e-4,
    );
    assert!(det.detect(&black, 128, 95).is_err()); // buffer size mismatch

    let dogs = DetectConfig {
        classes: Some(vec![ClassSelector::Name("dog's".into())]),
        conf: 0.1,
        ..Default::default()
    };
    let mut det = Detector::new(&tiny("tiny_yolo.onnx"), &dogs).unwrap();
    let dets = det.detect(&black, 128, 96).unwrap();
    let got: Vec<(usize, f32)> = dets.iter().map(|d| (d.class, d.score)).collect();
    assert_eq!(got, [(1, 0.8), (1, 0.2)]);
}

#[test]
fn dynamic_input_size_comes_from_the_config() {
    if !ort_available() {
        return;
    }
    let config = DetectConfig {
        input_size: 96,
        ..Default::default()
    };
    let mut det = Detector::new(&tiny("tiny_dynamic.onnx"), &config).unwrap();
    assert_eq!(det.input_size(), (96, 96));
    // 192x96 image: gain 0.5 and 24 grey rows above, so anchor 1's letterbox box
    // (23, 22)-(43, 42) maps to (46, 0)-(86, 36) after clipping.
    let dets = det.detect(&vec![0u8; 192 * 96 * 3], 192, 96).unwrap();
    assert_eq!((dets[0].class, dets[0].score), (0, 0.9));
    assert_eq!(dets[0].tlwh(), [46.0, 0.0, 40.0, 36.0]);
}

/// The error of loading `model` with the default config.
fn load_error(model: &Path, config: &DetectConfig) -> Error {
    match Detector::new(model, config) {
        Ok(_) => panic!("{} loaded", model.display()),
        Err(e) => e,
    }
}

#[test]
fn tiny_model_interface_errors_name_the_tensor() {
    if !ort_available() {
        return;
    }
    let cfg = DetectConfig::default();
    let cases = [
        ("tiny_bad_input_name.onnx", "input", "named 'images'"),
        ("tiny_bad_input_rank.onnx", "images", "[1, 3, 64]"),
        ("tiny_bad_output.onnx", "output0", "[1, 4, 6]"),
    ];
    for (file, tensor_want, msg_want) in cases {
        let err = load_error(&tiny(file), &cfg);
        eprintln!("{file}: {err}");
        match &err {
            Error::Model { tensor, msg } => {
                assert_eq!(tensor, tensor_want, "{err}");
                assert!(msg.contains(msg_want), "{err}");
            }
            other => panic!("{file}: expected a model error, got {other}"),
        }
    }
    let missing = load_error(&tiny("no_such_model.onnx"), &cfg);
    assert!(matches!(missing, Error::Io { .. }), "{missing}");
    let not_onnx = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(not_onnx.path(), b"garbage").unwrap();
    let garbage = load_error(not_onnx.path(), &cfg);
    assert!(matches!(garbage, Error::Runtime(_)), "{garbage}");
    let unknown_class = DetectConfig {
        classes: Some(vec![ClassSelector::Name("person".into())]),
        ..Default::default()
    };
    let err = load_error(&tiny("tiny_yolo.onnx"), &unknown_class);
    assert!(err.to_string().contains("unknown class 'person'"), "{err}");
    let bad_conf = DetectConfig {
        conf: 2.0,
        ..Default::default()
    };
    assert!(matches!(
        load_error(&tiny("tiny_yolo.onnx"), &bad_conf),
        Error::Invalid(_)
    ));
}
