//! Criterion benchmarks of the sparse association stages on the CPU, on simulated crowds of
//! 10,000 and 100,000 people (`crowdsort::synth`, default scene, no camera motion): the
//! candidate search with its IoU (`candidates`: the grid over one frame's detections,
//! queried with the next frame's), the connected components of those candidates
//! (`components`) and the whole solve of every component (`solve`: components, then over
//! the cores trivial ones matched directly and the others with the shared solver), with SORT's costs
//! `-IoU`. These are the host's share of a tracker's frame at crowd scale on every backend
//! but the candidate search, which a GPU runs on the device.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use crowdsort::association::assignment::Solver;
use crowdsort::association::cost::iou_pairs;
use crowdsort::association::sparse::{Components, Entry, SparseCosts};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig};

/// `xyxy` boxes of two consecutive simulated frames of `objects` people.
fn frames(objects: usize) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let cfg = SynthConfig {
        objects,
        frames: 2,
        camera: CameraMotion::None,
        ..SynthConfig::default()
    };
    let mut sim = Simulator::new(&cfg).expect("simulator");
    let mut boxes = || -> Vec<[f32; 4]> {
        let f = sim.next_frame().expect("a frame");
        f.det_tlwh
            .iter()
            .map(|b| [b[0], b[1], b[0] + b[2], b[1] + b[3]])
            .collect()
    };
    let first = boxes();
    (boxes(), first)
}

fn association(c: &mut Criterion) {
    let mut g = c.benchmark_group("association");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for n in [10_000, 100_000] {
        let (dets, tracks) = frames(n);
        let pairs = iou_pairs(&dets, &tracks, false);
        let mut costs = SparseCosts::new(dets.len(), tracks.len());
        costs.entries = pairs
            .iter()
            .map(|&(row, col, v)| Entry {
                row,
                col,
                cost: -f64::from(v),
            })
            .collect();
        g.bench_function(BenchmarkId::new("candidates", n), |b| {
            b.iter(|| iou_pairs(&dets, &tracks, false))
        });
        g.bench_function(BenchmarkId::new("components", n), |b| {
            b.iter(|| Components::of(&costs).len())
        });
        let mut solver = Solver::new();
        g.bench_function(BenchmarkId::new("solve", n), |b| {
            b.iter(|| costs.solve_components_at(0.0, &mut solver).expect("solve"))
        });
    }
    g.finish();
}

criterion_group!(benches, association);
criterion_main!(benches);
