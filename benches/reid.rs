//! Criterion benchmarks of ReID: the crops of 32 person-sized boxes in a 1920x1080 frame into
//! the [32, 3, 256, 128] batch tensor (`crop::fill_batch` against `shaders/reid_crop.wgsl`;
//! GPU times include the frame upload and read-back and are labelled `lavapipe` on Mesa's
//! software Vulkan), and OSNet x0.25 inference at batch sizes 1, 8 and 32 (ONNX Runtime on the
//! CPU; needs `../shared/models/osnet_x0_25_msmt17.onnx` or `CROWDSORT_SHARED`, and the
//! library from `scripts/fetch-onnxruntime.sh`). Criterion reports time per batch; divide by
//! the batch size for per box. Run with `cargo bench --bench reid`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use crowdsort::appearance::reid::crop::{self, NormTable};
use crowdsort::appearance::reid::{GpuCrops, ReidConfig, ReidModel};
use crowdsort::compute::workload::unit;
use crowdsort::compute::{GpuOptions, device_label};

const W: u32 = 1920;
const H: u32 = 1080;

/// A 1920x1080 RGB frame of gradients plus noise.
fn frame() -> Vec<u8> {
    (0..(W * H * 3) as usize)
        .map(|i| ((i / 3 % 1920 / 8 + i / 5760 / 8) as f32 + 40.0 * unit(i)) as u8)
        .collect()
}

/// `n` person-sized boxes (40-160 px wide, 2.5x as tall) spread over the frame.
fn boxes(n: usize) -> Vec<[f32; 4]> {
    (0..n)
        .map(|i| {
            let w = 40.0 + 120.0 * unit(4 * i);
            let x = (W as f32 - w) * unit(4 * i + 1);
            let y = (H as f32 - 2.5 * w) * unit(4 * i + 2);
            [x, y, w, 2.5 * w]
        })
        .collect()
}

fn crops(c: &mut Criterion) {
    let rgb = frame();
    let b = boxes(32);
    let table = NormTable::default();
    let mut out = Vec::new();
    let mut g = c.benchmark_group("reid_crops_32_boxes_1920x1080");
    g.measurement_time(Duration::from_secs(4)).sample_size(20);
    g.bench_function("cpu", |bench| {
        bench.iter(|| crop::fill_batch(&rgb, (W, H), &b, (128, 256), &table, &mut out).unwrap())
    });
    match GpuCrops::new(&GpuOptions::default()) {
        Ok(gpu) => {
            let label = device_label(gpu.adapter_info());
            g.bench_function(label, |bench| {
                bench.iter(|| {
                    gpu.crops(&rgb, (W, H), &b, (128, 256), &table, &mut out)
                        .unwrap()
                })
            });
        }
        Err(e) => println!("SKIPPED GPU crops: {e}"),
    }
    g.finish();
}

fn model_path() -> Option<PathBuf> {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = base.join("models/osnet_x0_25_msmt17.onnx");
    path.is_file().then_some(path)
}

fn inference(c: &mut Criterion) {
    let Some(path) = model_path() else {
        println!("SKIPPED ReID inference: no osnet_x0_25_msmt17.onnx (set CROWDSORT_SHARED)");
        return;
    };
    let mut model = match ReidModel::new(&path, &ReidConfig::default()) {
        Ok(m) => m,
        Err(e) => {
            println!("SKIPPED ReID inference: {e}");
            return;
        }
    };
    let rgb = frame();
    let table = NormTable::default();
    let mut g = c.benchmark_group("osnet_x0_25_inference");
    g.measurement_time(Duration::from_secs(6)).sample_size(10);
    for n in [1, 8, 32] {
        let mut input = Vec::new();
        crop::fill_batch(&rgb, (W, H), &boxes(n), (128, 256), &table, &mut input).unwrap();
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |bench, &n| {
            bench.iter(|| model.infer(&input, n).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, crops, inference);
criterion_main!(benches);
