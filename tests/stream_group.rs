//! `StreamGroup`: many cameras tracked in lockstep. Each stream of a group must give exactly
//! what its tracker gives alone (same rows, ids and bit-equal boxes on the same backend; boxes
//! within 1e-3 px between the CPU and the GPU, the tolerance of `gpu_crowd.rs`), for every
//! tracker, with streams of different sizes (an empty one among them). On the GPU the group's
//! predicts, IoU searches and updates meet: the group makes fewer round trips than its
//! streams alone (counted by the backend; at most half for the IoU trackers).

mod common;

use crowdsort::compute::{GpuBackend, GpuOptions, SharedBackend};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig, SynthFrame};
use crowdsort::trackers::{
    Detections, FrameInput, StreamGroup, TrackOutput, TrackerKind, build, phases,
};

const KINDS: [TrackerKind; 5] = [
    TrackerKind::Sort,
    TrackerKind::ByteTrack,
    TrackerKind::OcSort,
    TrackerKind::DeepSort,
    TrackerKind::StrongSort,
];

/// People per stream: crowds on the sparse path, small scenes on the dense one, and none.
const SIZES: [usize; 5] = [400, 30, 0, 250, 120];
const FRAMES: u32 = 12;
const DIM: usize = 32;

/// Every stream's simulated frames.
fn scenes() -> Vec<Vec<SynthFrame>> {
    SIZES
        .iter()
        .enumerate()
        .map(|(s, &objects)| {
            let cfg = SynthConfig {
                objects,
                frames: FRAMES,
                seed: 40 + s as u64,
                camera: CameraMotion::Shake,
                embedding_dim: DIM,
                ..SynthConfig::default()
            };
            let mut sim = Simulator::new(&cfg).expect("simulator");
            (0..FRAMES)
                .map(|_| sim.next_frame().expect("frame"))
                .collect()
        })
        .collect()
}

fn input(f: &SynthFrame, frame: u32) -> FrameInput<'_> {
    FrameInput {
        frame,
        detections: Detections {
            tlwh: &f.det_tlwh,
            scores: &f.det_scores,
            embeddings: Some(&f.embeddings[..]),
            embedding_dim: DIM,
        },
        warp: Some(f.warp),
    }
}

type Outputs = Vec<Vec<Vec<TrackOutput>>>;

/// `[stream][frame]` outputs of each stream's tracker run alone.
fn alone(kind: TrackerKind, backend: &SharedBackend, scenes: &[Vec<SynthFrame>]) -> Outputs {
    scenes
        .iter()
        .map(|frames| {
            let mut t = build(kind, None, 30.0, backend).expect("tracker");
            (0..FRAMES as usize)
                .map(|f| t.update(&input(&frames[f], f as u32 + 1)).expect("update"))
                .collect()
        })
        .collect()
}

/// The same, with all streams in one group.
fn grouped(kind: TrackerKind, backend: &SharedBackend, scenes: &[Vec<SynthFrame>]) -> Outputs {
    let mut group =
        StreamGroup::new(backend, scenes.len(), |b| build(kind, None, 30.0, b)).expect("group");
    assert_eq!(group.len(), scenes.len());
    let mut out: Outputs = vec![Vec::new(); scenes.len()];
    for f in 0..FRAMES as usize {
        let inputs: Vec<FrameInput<'_>> =
            scenes.iter().map(|s| input(&s[f], f as u32 + 1)).collect();
        for (s, rows) in group
            .update(&inputs)
            .expect("group update")
            .into_iter()
            .enumerate()
        {
            out[s].push(rows);
        }
    }
    out
}

fn compare(what: &str, want: &Outputs, got: &Outputs, tol: f32) -> usize {
    let mut rows = 0;
    for (s, (w, g)) in want.iter().zip(got).enumerate() {
        for (f, (a, b)) in w.iter().zip(g).enumerate() {
            assert_eq!(a.len(), b.len(), "{what}: stream {s} frame {}: rows", f + 1);
            for (x, y) in a.iter().zip(b) {
                assert_eq!(x.id, y.id, "{what}: stream {s} frame {}: ids", f + 1);
                for (p, q) in x.tlwh.iter().zip(&y.tlwh) {
                    assert!(
                        (p - q).abs() <= tol,
                        "{what}: stream {s} frame {}: {:?} vs {:?}",
                        f + 1,
                        x.tlwh,
                        y.tlwh
                    );
                }
            }
            rows += a.len();
        }
    }
    rows
}

#[test]
fn a_group_on_the_cpu_gives_each_stream_its_own_tracks() {
    let scenes = scenes();
    let cpu = SharedBackend::cpu();
    for kind in KINDS {
        let want = alone(kind, &cpu, &scenes);
        let rows = compare(kind.name(), &want, &grouped(kind, &cpu, &scenes), 0.0);
        assert!(rows > 3000, "{}: only {rows} rows", kind.name());
    }
}

#[test]
fn a_group_reports_a_wrong_input_count_and_the_phases_of_its_threads() {
    let cpu = SharedBackend::cpu();
    let mut group =
        StreamGroup::new(&cpu, 2, |b| build(TrackerKind::Sort, None, 30.0, b)).expect("group");
    let err = group.update(&[]).expect_err("no input for two streams");
    assert!(
        err.to_string().contains("0 frame inputs for 2 streams"),
        "{err}"
    );
    let scenes = scenes();
    phases::enable(true);
    let _ = phases::take();
    let inputs = [input(&scenes[0][0], 1), input(&scenes[3][0], 1)];
    group.update(&inputs).expect("update");
    let inputs = [input(&scenes[0][1], 2), input(&scenes[3][1], 2)];
    group.update(&inputs).expect("update");
    let t = phases::take();
    phases::enable(false);
    assert!(t.spent.iter().sum::<std::time::Duration>() > std::time::Duration::ZERO);
}

#[test]
fn a_group_on_the_gpu_equals_the_cpu_in_fewer_round_trips() {
    let gpu = match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => SharedBackend::new(Box::new(g)),
        Err(e) => return common::skip(&format!("no Vulkan adapter ({e})")),
    };
    let scenes = scenes();
    let cpu = SharedBackend::cpu();
    for kind in KINDS {
        let want = alone(kind, &cpu, &scenes);
        gpu.take_transfer_counts();
        let single = alone(kind, &gpu, &scenes);
        let t_alone = gpu.take_transfer_counts().expect("counts");
        let group = grouped(kind, &gpu, &scenes);
        let t_group = gpu.take_transfer_counts().expect("counts");
        compare(
            &format!("{} alone on the GPU", kind.name()),
            &want,
            &single,
            1e-3,
        );
        compare(
            &format!("{} grouped on the GPU", kind.name()),
            &want,
            &group,
            1e-3,
        );
        eprintln!(
            "{}: round trips alone {} grouped {}",
            kind.name(),
            t_alone.readbacks,
            t_group.readbacks
        );
        // The IoU trackers' frame is predict, pair search or matrix, update: all batched.
        // The appearance trackers' gating and cosine calls still go one stream at a time.
        let factor = match kind {
            TrackerKind::DeepSort | TrackerKind::StrongSort => 1.1,
            _ => 2.0,
        };
        assert!(
            t_group.readbacks as f64 * factor <= t_alone.readbacks as f64,
            "{}: {} round trips grouped, {} alone",
            kind.name(),
            t_group.readbacks,
            t_alone.readbacks
        );
    }
}
