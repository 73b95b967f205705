//! GPU / CPU parity of the YOLOv8 pre- and post-processing kernels ([`GpuDetect`]):
//! the letterbox must be bit exact on seeded random frames (1x1 to 1920x1080) and on
//! bus.jpg; the decode must give the same candidates (CPU order after its stable score
//! sort) and the same detections on seeded random heads and through [`Detector`] on bus.jpg
//! with both shared YOLOv8n models. Also runs `crowdsort detect --backend gpu` and checks that
//! `track --source --detect-backend gpu` writes the same tracks as `cpu`.
//!
//! Without a Vulkan adapter, ONNX Runtime or the shared data a test prints `SKIPPED: ...`
//! and passes, unless `CROWDSORT_STRICT=1`.

mod common;

use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

use common::{ort_available, skip};
use crowdsort::compute::GpuOptions;
use crowdsort::detect::GpuDetect;
use crowdsort::detect::decode::{self, HeadShape, NmsParams};
use crowdsort::detect::{DetectConfig, Detector, Letterbox};
use crowdsort::io::load_image;

fn gpu() -> Option<GpuDetect> {
    GpuDetect::new(&GpuOptions::default())
        .map_err(|e| skip(&format!("no Vulkan adapter ({e})")))
        .ok()
}

/// xorshift64* PRNG.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn f(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next() >> 40) as f32 / (1u64 << 24) as f32)
    }
}

/// Letterboxes `rgb` into `dst` x `dst` on both sides and asserts bit equality; returns
/// (CPU, GPU) seconds.
fn letterbox_parity(g: &GpuDetect, rgb: &[u8], w: u32, h: u32, dst: u32) -> (f64, f64) {
    let lb = Letterbox::new(w, h, dst, dst).unwrap();
    let plane = (dst * dst) as usize;
    let mut cpu = vec![0.0; 3 * plane];
    let mut dev = vec![-1.0; 3 * plane];
    let t = Instant::now();
    lb.fill_chw(rgb, &mut cpu).unwrap();
    let tc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    g.letterbox(&lb, rgb, &mut dev).unwrap();
    let tg = t.elapsed().as_secs_f64();
    let bad = cpu
        .iter()
        .zip(&dev)
        .filter(|(a, b)| a.to_bits() != b.to_bits());
    assert_eq!(bad.count(), 0, "letterbox {w}x{h} -> {dst} differs");
    (tc, tg)
}

#[test]
fn letterbox_is_bit_exact() {
    let Some(g) = gpu() else { return };
    let mut rng = Rng(0x5eed);
    // The GPU keeps its buffers and taps between calls: sizes grow, shrink, repeat with new
    // pixels and change destination, so stale state would show.
    #[rustfmt::skip]
    let cases = [
        (1, 1, 640), (3, 5, 640), (17, 640, 640), (641, 479, 640), (1920, 1080, 640),
        (1920, 1080, 640), (641, 479, 320), (1920, 1080, 320), (1920, 1080, 640), (2, 3, 64),
    ];
    for (w, h, dst) in cases {
        let rgb: Vec<u8> = (0..w * h * 3).map(|_| rng.next() as u8).collect();
        let (tc, tg) = letterbox_parity(&g, &rgb, w, h, dst);
        println!(
            "letterbox {w}x{h} -> {dst}: cpu {:.2} ms, gpu {:.2} ms",
            tc * 1e3,
            tg * 1e3
        );
    }
    if let Some(p) = common::shared_path("data/images/bus.jpg") {
        let img = load_image(&p).unwrap();
        letterbox_parity(&g, img.as_raw(), img.width(), img.height(), 640);
    }
}

#[test]
fn letterbox_recovers_after_a_limits_error() {
    // 8 MiB bindings: a 1920x1080 frame (6.2 MB) and a 640x640 input (4.9 MB) fit, a
    // 1024x1024 input (12.6 MB) does not.
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(8 << 20),
        ..GpuOptions::default()
    };
    let g = match GpuDetect::new(&opts) {
        Ok(g) => g,
        Err(e) => return skip(&format!("no Vulkan adapter ({e})")),
    };
    let mut rng = Rng(7);
    let mut frame =
        |w: u32, h: u32| -> Vec<u8> { (0..w * h * 3).map(|_| rng.next() as u8).collect() };
    let small = frame(1920, 1080);
    letterbox_parity(&g, &small, 1920, 1080, 640);
    // The failing call grows the tap buffers (new, empty) before the output buffer fails; the
    // next call with the old geometry must upload its taps again rather than trust its key.
    let lb = Letterbox::new(1920, 1080, 1024, 1024).unwrap();
    let mut out = vec![0.0; 3 * 1024 * 1024];
    let err = g.letterbox(&lb, &small, &mut out).unwrap_err();
    assert!(err.to_string().contains("lb out"), "{err}");
    letterbox_parity(&g, &small, 1920, 1080, 640);
    let other = frame(1000, 700);
    letterbox_parity(&g, &other, 1000, 700, 640);
}

/// A random head: boxes around the input, scores mostly low with some above `conf`.
fn random_head(rng: &mut Rng, head: HeadShape) -> Vec<f32> {
    let n = head.num_anchors;
    let mut out = vec![0.0; head.len()];
    for a in 0..n {
        out[a] = rng.f(-20.0, 660.0);
        out[n + a] = rng.f(-20.0, 660.0);
        out[2 * n + a] = rng.f(0.0, 200.0);
        out[3 * n + a] = rng.f(0.0, 300.0);
        for c in 0..head.num_classes {
            let s = rng.f(0.0, 1.0);
            out[(4 + c) * n + a] = if rng.next().is_multiple_of(50) {
                s
            } else {
                s * 0.3
            };
        }
    }
    out
}

#[test]
fn decode_matches_cpu_exactly() {
    let Some(g) = gpu() else { return };
    let mut rng = Rng(42);
    let lb = Letterbox::new(1920, 1080, 640, 640).unwrap();
    let params = NmsParams {
        conf: 0.25,
        iou: 0.7,
        max_det: 300,
    };
    for (classes, anchors) in [(80, 8400), (1, 100), (3, 1), (2, 20_000), (80, 0)] {
        let head = HeadShape {
            num_classes: classes,
            num_anchors: anchors,
        };
        let mut out = random_head(&mut rng, head);
        if anchors > 3 {
            // Ties between classes and with the threshold, and non-finite values.
            out[4 * anchors] = 0.9;
            if classes > 1 {
                out[5 * anchors] = 0.9;
            }
            out[anchors + 1] = f32::NAN;
            out[4 * anchors + 2] = f32::NAN;
            out[4 * anchors + 3] = 0.25;
        }
        let mask: Vec<bool> = (0..classes).map(|c| c % 3 != 1).collect();
        for m in [None, Some(&mask[..])] {
            let t = Instant::now();
            let mut want = decode::decode_candidates(&out, head, params.conf, m).unwrap();
            want.sort_by(|a, b| b.score.total_cmp(&a.score));
            let cpu_dets = decode::finish(want.clone(), &lb, params);
            let tc = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let got = g.candidates(&out, head, params.conf, m).unwrap();
            let gpu_dets = g.postprocess(&out, head, &lb, params, m).unwrap();
            let tg = t.elapsed().as_secs_f64() / 2.0;
            assert_eq!(got, want, "{classes} classes x {anchors} anchors");
            assert_eq!(gpu_dets, cpu_dets);
            println!(
                "decode {classes}x{anchors}: {} candidates, {} detections; cpu {:.2} ms, gpu {:.2} ms",
                want.len(),
                cpu_dets.len(),
                tc * 1e3,
                tg * 1e3
            );
        }
    }
}

#[test]
fn detector_on_bus_is_identical() {
    if !ort_available() {
        return;
    }
    let Some(image) = common::shared_path("data/images/bus.jpg") else {
        return;
    };
    let img = load_image(&image).unwrap();
    for model in ["yolov8n_int8.onnx", "yolov8n_fp32.onnx"] {
        let Some(path) = common::shared_path(&format!("models/{model}")) else {
            return;
        };
        let Some(g) = gpu() else { return };
        let config = DetectConfig::default();
        let mut cpu = Detector::new(&path, &config).unwrap();
        let mut dev = Detector::new(&path, &config).unwrap().with_gpu(Arc::new(g));
        let (w, h) = (img.width(), img.height());
        let want = cpu.detect(img.as_raw(), w, h).unwrap();
        let got = dev.detect(img.as_raw(), w, h).unwrap();
        assert!(!want.is_empty());
        assert_eq!(got, want, "{model}");
    }
}

#[test]
fn cli_detect_backend_gpu_runs() {
    if !ort_available() {
        return;
    }
    let Some(image) = common::shared_path("data/images/bus.jpg") else {
        return;
    };
    if gpu().is_none() {
        return;
    }
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/models/tiny_yolo.onnx");
    let out = Command::new(env!("CARGO_BIN_EXE_crowdsort"))
        .args(["detect", "--model", model, "--backend", "gpu", "--source"])
        .arg(&image)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("GPU"), "{stderr}");
}

#[test]
fn track_source_detect_backend_gpu_matches_cpu() {
    if !ort_available() || gpu().is_none() {
        return;
    }
    let (Some(image), Some(model)) = (
        common::shared_path("data/images/bus.jpg"),
        common::shared_path("models/yolov8n_int8.onnx"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut results = Vec::new();
    for backend in ["cpu", "gpu"] {
        let out = dir.path().join(backend);
        let jsonl = dir.path().join(format!("{backend}.jsonl"));
        let res = Command::new(env!("CARGO_BIN_EXE_crowdsort"))
            .args(["track", "--tracker", "sort", "--detect-backend", backend])
            .arg("--source")
            .arg(&image)
            .arg("--model")
            .arg(&model)
            .arg("--out")
            .arg(&out)
            .arg("--jsonl")
            .arg(&jsonl)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert!(res.status.success(), "{stderr}");
        results.push(std::fs::read_to_string(&jsonl).unwrap());
    }
    assert_eq!(results[0], results[1]);
}
