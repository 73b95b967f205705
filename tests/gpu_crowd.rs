//! Every tracker on simulated crowds (`crowdsort::synth`, constant density, 1,000 and 10,000
//! people a frame, camera shake with the simulator's warps given to the trackers, which
//! StrongSORT applies, 64-d identity embeddings for the appearance trackers) on the CPU and on the
//! GPU backend with its device-resident state and device pair search: the same rows in the same
//! order with the same ids, boxes within 1e-3 px (the tolerance of `backend_trackers.rs`: the
//! GPU's IoU may differ from the CPU's by an ULP). Also checks that at this scale the GPU path
//! reads back no matrix, no covariance and no embedding: under 200 bytes a person a frame.

mod common;

use crowdsort::compute::{GpuBackend, GpuOptions, SharedBackend};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig};
use crowdsort::trackers::{Detections, FrameInput, TrackOutput, TrackerKind, build};

fn gpu() -> Option<SharedBackend> {
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => Some(SharedBackend::new(Box::new(g))),
        Err(e) => {
            common::skip(&format!("no Vulkan adapter ({e})"));
            None
        }
    }
}

/// The outputs of `kind` over `frames` simulated frames of `objects` people, per frame.
fn run(
    kind: TrackerKind,
    backend: &SharedBackend,
    objects: usize,
    frames: u32,
) -> Vec<Vec<TrackOutput>> {
    let appearance = matches!(kind, TrackerKind::DeepSort | TrackerKind::StrongSort);
    let dim = if appearance { 64 } else { 0 };
    let cfg = SynthConfig {
        objects,
        frames,
        seed: 21,
        camera: CameraMotion::Shake,
        embedding_dim: dim,
        ..SynthConfig::default()
    };
    let mut sim = Simulator::new(&cfg).expect("simulator");
    let mut tracker = build(kind, None, cfg.fps, backend).expect("tracker");
    let mut out = Vec::new();
    for f in 1..=frames {
        let frame = sim.next_frame().expect("frame");
        let input = FrameInput {
            frame: f,
            detections: Detections {
                tlwh: &frame.det_tlwh,
                scores: &frame.det_scores,
                embeddings: (dim > 0).then_some(&frame.embeddings[..]),
                embedding_dim: dim,
            },
            warp: Some(frame.warp),
        };
        out.push(tracker.update(&input).expect("update"));
    }
    out
}

fn compare(what: &str, cpu: &[Vec<TrackOutput>], gpu: &[Vec<TrackOutput>]) -> usize {
    let mut rows = 0;
    for (f, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        assert_eq!(c.len(), g.len(), "{what}: frame {}: rows", f + 1);
        for (a, b) in c.iter().zip(g) {
            assert_eq!(a.id, b.id, "{what}: frame {}: ids", f + 1);
            for (x, y) in a.tlwh.iter().zip(&b.tlwh) {
                assert!(
                    (x - y).abs() <= 1e-3,
                    "{what}: frame {}: id {}: {:?} vs {:?}",
                    f + 1,
                    a.id,
                    a.tlwh,
                    b.tlwh
                );
            }
        }
        rows += c.len();
    }
    rows
}

const KINDS: [TrackerKind; 5] = [
    TrackerKind::Sort,
    TrackerKind::ByteTrack,
    TrackerKind::OcSort,
    TrackerKind::DeepSort,
    TrackerKind::StrongSort,
];

#[test]
fn gpu_equals_cpu_on_a_simulated_crowd_of_1000() {
    let Some(gpu) = gpu() else { return };
    let cpu = SharedBackend::cpu();
    for kind in KINDS {
        let (c, g) = (run(kind, &cpu, 1000, 20), run(kind, &gpu, 1000, 20));
        let rows = compare(&format!("{} 1000", kind.name()), &c, &g);
        assert!(rows > 5000, "{}: only {rows} rows", kind.name());
    }
}

#[test]
fn gpu_equals_cpu_on_a_simulated_crowd_of_10000() {
    let Some(gpu) = gpu() else { return };
    let cpu = SharedBackend::cpu();
    for kind in KINDS {
        gpu.take_transfer_counts();
        let frames = 6;
        let g = run(kind, &gpu, 10_000, frames);
        let t = gpu.take_transfer_counts().expect("GPU counts");
        let c = run(kind, &cpu, 10_000, frames);
        let rows = compare(&format!("{} 10000", kind.name()), &c, &g);
        assert!(rows > 10_000, "{}: only {rows} rows", kind.name());
        // A dense 10,000 x 10,000 IoU matrix alone would be 400 MB a frame, the covariances
        // 2.5 MB, and the appearance trackers' embeddings 2.5 MB each way: what comes back is
        // means, pairs, gate factors and StrongSORT's candidates' cosine distances (under 200
        // bytes a person).
        let per_frame = t.down_bytes / u64::from(frames);
        assert!(
            per_frame < 2_000_000,
            "{}: {per_frame} bytes read back a frame",
            kind.name()
        );
    }
}
