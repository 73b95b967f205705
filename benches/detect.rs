//! Criterion benchmarks of the detector's pre- and post-processing on a 1920x1080 frame at
//! 640x640 input: the letterbox (`Letterbox::fill_chw` against `shaders/letterbox.wgsl`) and
//! the head decoding + NMS of a seeded [84, 8400] YOLOv8 head (`decode::postprocess` against
//! `shaders/yolo_decode.wgsl` + host NMS). GPU times include upload and read-back and are
//! labelled `lavapipe` when the adapter is Mesa's software Vulkan. The `jpeg_1920x1080` group
//! times decoding a JPEG of that frame with libjpeg-turbo and with the `image` crate. The
//! `mot17_02_full_hd` group (with the shared data and ONNX Runtime) times the whole detector
//! (yolov8n int8) on the 1920x1080 MOT17-mini frames of MOT17-02, after printing the share
//! of each stage (decode, preprocess, inference, postprocess) over one pass. Run with
//! `cargo bench --bench detect` (add `--features jpeg-simd` for libjpeg-turbo's SIMD).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use crowdsort::compute::workload::unit;
use crowdsort::compute::{GpuOptions, device_label};
use crowdsort::detect::Letterbox;
use crowdsort::detect::decode::{self, HeadShape, NmsParams};
use crowdsort::detect::{DetectConfig, Detector, GpuDetect, ortlib};
use crowdsort::io::images::decode_image;
use crowdsort::io::{JpegDecoder, list_images, load_image};

/// A 1920x1080 RGB frame of smooth gradients plus noise.
fn frame() -> Vec<u8> {
    (0..1920 * 1080 * 3)
        .map(|i| ((i / 3 % 1920 / 8 + i / 5760 / 8) as f32 + 40.0 * unit(i)) as u8)
        .collect()
}

/// A YOLOv8 head with about 1 in 50 anchors above a 0.25 confidence.
fn head(shape: HeadShape) -> Vec<f32> {
    let n = shape.num_anchors;
    let mut out = vec![0.0; shape.len()];
    for a in 0..n {
        out[a] = 640.0 * unit(8 * a);
        out[n + a] = 640.0 * unit(8 * a + 1);
        out[2 * n + a] = 10.0 + 150.0 * unit(8 * a + 2);
        out[3 * n + a] = 20.0 + 250.0 * unit(8 * a + 3);
        let hot = unit(8 * a + 4) < 0.02;
        for c in 0..shape.num_classes {
            let s = unit(97 * a + c + 5);
            out[(4 + c) * n + a] = if hot { s } else { 0.2 * s };
        }
    }
    out
}

fn detect(c: &mut Criterion) {
    let gpu = match GpuDetect::new(&GpuOptions::default()) {
        Ok(g) => Some((device_label(g.adapter_info()), g)),
        Err(e) => {
            println!("SKIPPED GPU benchmarks: {e}");
            None
        }
    };
    let rgb = frame();
    let lb = Letterbox::new(1920, 1080, 640, 640).expect("letterbox geometry");
    let mut input = vec![0.0f32; 3 * 640 * 640];
    let shape = HeadShape {
        num_classes: 80,
        num_anchors: 8400,
    };
    let out = head(shape);
    let params = NmsParams {
        conf: 0.25,
        iou: 0.7,
        max_det: 300,
    };

    let mut g = c.benchmark_group("detect_1920x1080_to_640");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("letterbox/cpu", |b| {
        b.iter(|| lb.fill_chw(&rgb, &mut input).expect("cpu letterbox"))
    });
    g.bench_function("decode_nms/cpu", |b| {
        b.iter(|| decode::postprocess(&out, shape, &lb, params, None).expect("cpu decode"))
    });
    if let Some((label, gd)) = &gpu {
        g.bench_function(format!("letterbox/{label}"), |b| {
            b.iter(|| gd.letterbox(&lb, &rgb, &mut input).expect("gpu letterbox"))
        });
        g.bench_function(format!("decode_nms/{label}"), |b| {
            b.iter(|| {
                gd.postprocess(&out, shape, &lb, params, None)
                    .expect("gpu decode")
            })
        });
    }
    g.finish();

    let img = image::RgbImage::from_raw(1920, 1080, rgb).expect("frame size");
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&img)
        .expect("encode");
    let mut g = c.benchmark_group("jpeg_1920x1080");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, dec) in [
        ("libjpeg", JpegDecoder::Libjpeg),
        ("image", JpegDecoder::Image),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| decode_image(&jpeg, dec).expect("decode"))
        });
    }
    g.finish();
}

/// `rel` inside the shared data folder (`$CROWDSORT_SHARED`, default `../shared`), if there.
fn shared(rel: &str) -> Option<PathBuf> {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = base.join(rel);
    path.exists().then_some(path)
}

/// The detector on full-HD frames: per-stage shares over one pass, then criterion times.
fn full_hd_frames(c: &mut Criterion) {
    let (Some(model), Some(img1)) = (
        shared("models/yolov8n_int8.onnx"),
        shared("data/MOT17-mini/MOT17-02-FRCNN/img1"),
    ) else {
        eprintln!(
            "\n*** SKIPPED full-HD detector bench: no shared data (set CROWDSORT_SHARED) ***\n"
        );
        return;
    };
    if !ortlib::library_path().is_ok_and(|p| p.is_file()) {
        eprintln!(
            "\n*** SKIPPED full-HD detector bench: no ONNX Runtime (scripts/fetch-onnxruntime.sh) ***\n"
        );
        return;
    }
    let mut det = Detector::new(&model, &DetectConfig::default()).expect("detector");
    let files = list_images(&img1).expect("frames");
    let mut sums = [Duration::ZERO; 4];
    let mut frames = Vec::new();
    for f in &files {
        let t = Instant::now();
        let img = load_image(f).expect("frame");
        sums[0] += t.elapsed();
        let (w, h) = img.dimensions();
        let (_, times) = det.detect_timed(img.as_raw(), w, h).expect("detect");
        sums[1] += times.preprocess;
        sums[2] += times.inference;
        sums[3] += times.postprocess;
        frames.push(img);
    }
    let total: f64 = sums.iter().map(Duration::as_secs_f64).sum();
    println!(
        "per-stage time, 1920x1080 -> 640, {} frames (MOT17-02):",
        files.len()
    );
    for (name, d) in ["decode", "preprocess", "inference", "postprocess"]
        .iter()
        .zip(sums)
    {
        println!(
            "  {name:<12} {:8.2} ms/frame {:5.1}%",
            d.as_secs_f64() * 1e3 / files.len() as f64,
            100.0 * d.as_secs_f64() / total
        );
    }
    let mut g = c.benchmark_group("mot17_02_full_hd");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let mut k = 0;
    g.bench_function("decode_jpeg", |b| {
        b.iter(|| {
            k = (k + 1) % files.len();
            load_image(&files[k]).expect("frame")
        })
    });
    g.bench_function("detect", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            let img = &frames[k];
            det.detect(img.as_raw(), img.width(), img.height())
                .expect("detect")
        })
    });
    g.finish();
}

criterion_group!(benches, detect, full_hd_frames);
criterion_main!(benches);
