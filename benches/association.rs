//! Criterion benchmarks of the sparse association stages on the CPU, on simulated crowds of
//! 10,000 and 100,000 people (`crowdsort::synth`, default scene, no camera motion) and of
//! 20,000 and 100,000 at three times the default density (`x3-`, where one component holds
//! much of the crowd): the candidate search with its IoU (`candidates`: the grid over one frame's
//! detections, queried with the next frame's), the connected components of those candidates
//! (`components`) and the whole solve of every component (`solve`: components, then over the
//! cores trivial ones matched directly and the others on their pairs), with SORT's costs
//! `-IoU`. These are the host's share of a tracker's frame at crowd scale on every backend
//! but the candidate search, which a GPU runs on the device.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use crowdsort::association::assignment::Solver;
use crowdsort::association::cost::iou_pairs;
use crowdsort::association::sparse::{Components, Entry, SparseCosts};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig};

/// `xyxy` boxes of two consecutive simulated frames of `objects` people, `density` times as
/// many a pixel as the simulator's default scene holds.
fn frames(objects: usize, density: f64) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let mut cfg = SynthConfig {
        objects,
        frames: 2,
        camera: CameraMotion::None,
        ..SynthConfig::default()
    };
    cfg.pack(density).expect("a positive density");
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
    // Three times the default density, where the overlap graph percolates: one component
    // holds most of the crowd.
    let sizes = [
        ("", 10_000, 1.0),
        ("", 100_000, 1.0),
        ("x3-", 20_000, 3.0),
        ("x3-", 100_000, 3.0),
    ];
    for (name, n, density) in sizes {
        let (dets, tracks) = frames(n, density);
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
        let id = |what: &str| BenchmarkId::new(format!("{name}{what}"), n);
        g.bench_function(id("candidates"), |b| {
            b.iter(|| iou_pairs(&dets, &tracks, false))
        });
        g.bench_function(id("components"), |b| {
            b.iter(|| Components::of(&costs).len())
        });
        let mut solver = Solver::new();
        g.bench_function(id("solve"), |b| {
            b.iter(|| costs.solve_components_at(0.0, &mut solver).expect("solve"))
        });
    }
    g.finish();
}

criterion_group!(benches, association);
criterion_main!(benches);
