//! Criterion benchmarks of the compute kernels (predict, IoU, gating, cosine) at 100,
//! 1,000 and 10,000 tracks against 200 detections, on the CPU reference and on the
//! Vulkan backend (labelled `lavapipe` when the adapter is Mesa llvmpipe). GPU times
//! include the per-call upload and read-back. `predict` starts every iteration from a
//! fresh copy of the batch (full state upload); `predict_resident` predicts the same
//! batch again and again, so the GPU uploads nothing and only reads back.

use std::time::Duration;

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use crowdsort::compute::workload::{tlwh, unit, xyxy};
use crowdsort::compute::{Backend, CpuBackend, GpuBackend, GpuOptions, device_label};
use crowdsort::motion::{MotionModel, TrackBatch};

/// Detections per frame in every benchmark.
const DETS: usize = 200;
/// Embedding length for the cosine benchmark.
const DIM: usize = 128;

fn backends() -> Vec<(String, Box<dyn Backend>)> {
    let mut v: Vec<(String, Box<dyn Backend>)> = vec![("cpu".to_string(), Box::new(CpuBackend))];
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => v.push((device_label(g.adapter_info()), Box::new(g))),
        Err(e) => println!("SKIPPED GPU benchmarks: {e}"),
    }
    v
}

fn kernels(c: &mut Criterion) {
    let mut backends = backends();
    let mut g = c.benchmark_group("kernels");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    let dets: Vec<[f32; 4]> = (0..DETS).map(|k| tlwh(k + 77_777)).collect();
    let dets_xyxy: Vec<[f32; 4]> = (0..DETS).map(|k| xyxy(k + 77_777)).collect();
    let det_feats: Vec<f32> = (0..DETS * DIM).map(|k| unit(k + 5) - 0.5).collect();
    for n in [100, 1000, 10_000] {
        let mut batch = TrackBatch::new(MotionModel::Xyah(Default::default()));
        for k in 0..n {
            batch.push(tlwh(k));
        }
        let boxes: Vec<[f32; 4]> = (0..n).map(xyxy).collect();
        let idx: Vec<usize> = (0..n).collect();
        let feats: Vec<f32> = (0..n * DIM).map(|k| unit(k + 9) - 0.5).collect();
        for (label, be) in backends.iter_mut() {
            let id = |k: &str| BenchmarkId::new(format!("{k}/{label}"), n);
            g.bench_function(id("predict"), |b| {
                b.iter_batched_ref(
                    || batch.clone(),
                    |t| be.predict(t).expect("predict"),
                    BatchSize::LargeInput,
                )
            });
            let mut resident = batch.clone();
            g.bench_function(id("predict_resident"), |b| {
                b.iter(|| be.predict(&mut resident).expect("predict"))
            });
            let mut out = Vec::new();
            g.bench_function(id("iou"), |b| {
                b.iter(|| {
                    be.iou_matrix(&boxes, &dets_xyxy, false, &mut out)
                        .expect("iou")
                })
            });
            g.bench_function(id("gating"), |b| {
                b.iter(|| {
                    be.gating_matrix(&batch, &idx, &dets, false, &mut out)
                        .expect("gating")
                })
            });
            g.bench_function(id("cosine"), |b| {
                b.iter(|| {
                    be.cosine_matrix(&feats, &det_feats, DIM, &mut out)
                        .expect("cosine")
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
