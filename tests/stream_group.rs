//! `StreamGroup`: many cameras tracked in lockstep. Each stream of a group must give exactly
//! what its tracker gives alone (same rows, ids and bit-equal boxes on the same backend; boxes
//! within 1e-3 px between the CPU and the GPU, the tolerance of `gpu_crowd.rs`), for every
//! tracker, with streams of different sizes (an empty one among them). On the GPU the group's
//! predicts, IoU searches and updates meet: the group makes fewer round trips than its
//! streams alone (counted by the backend; at most half for the IoU trackers). A CPU backend
//! under a device's name makes the group meet on any machine: one batched predict a frame,
//! and a batched call that panics fails the frame with an error instead of hanging.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use crowdsort::Result;
use crowdsort::compute::{Backend, CpuBackend, GpuBackend, GpuOptions, SharedBackend};
use crowdsort::motion::TrackBatch;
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
        // A frame is predict, pair search or matrix (the IoU trackers) or gates (the
        // appearance trackers, which take the sparse path in a group), and update: all
        // batched, so five streams cost at most half the round trips of five alone.
        assert!(
            t_group.readbacks as f64 * 2.0 <= t_alone.readbacks as f64,
            "{}: {} round trips grouped, {} alone",
            kind.name(),
            t_group.readbacks,
            t_alone.readbacks
        );
    }
}

/// The CPU reference under a device's name, so that a group meets at its rendezvous on any
/// machine; counts its batched predicts and panics in the one numbered `panic_at`.
struct Meeting {
    predicts: Arc<AtomicUsize>,
    panic_at: Option<usize>,
}

impl crowdsort::compute::RowBackend for Meeting {}

impl Backend for Meeting {
    fn name(&self) -> String {
        "meeting test device".into()
    }
    fn predict(&mut self, t: &mut TrackBatch) -> Result<()> {
        CpuBackend.predict(t)
    }
    fn predict_many(&mut self, batches: &mut [TrackBatch]) -> Result<()> {
        let k = self.predicts.fetch_add(1, Ordering::SeqCst) + 1;
        assert!(self.panic_at != Some(k), "injected backend panic");
        CpuBackend.predict_many(batches)
    }
    fn update(
        &mut self,
        t: &mut TrackBatch,
        m: &[(usize, usize)],
        d: &[[f32; 4]],
        c: &[f32],
    ) -> Result<()> {
        CpuBackend.update(t, m, d, c)
    }
    fn iou_matrix(
        &mut self,
        a: &[[f32; 4]],
        b: &[[f32; 4]],
        p: bool,
        o: &mut Vec<f32>,
    ) -> Result<()> {
        CpuBackend.iou_matrix(a, b, p, o)
    }
    fn gating_matrix(
        &mut self,
        t: &TrackBatch,
        i: &[usize],
        d: &[[f32; 4]],
        p: bool,
        o: &mut Vec<f32>,
    ) -> Result<()> {
        CpuBackend.gating_matrix(t, i, d, p, o)
    }
    fn cosine_matrix(&mut self, a: &[f32], b: &[f32], d: usize, o: &mut Vec<f32>) -> Result<()> {
        CpuBackend.cosine_matrix(a, b, d, o)
    }
    fn cosine_min_bank(
        &mut self,
        d: &[f32],
        b: &[f32],
        w: &[u32],
        n: usize,
        dim: usize,
        o: &mut Vec<f32>,
    ) -> Result<()> {
        CpuBackend.cosine_min_bank(d, b, w, n, dim, o)
    }
    fn l2_normalize(&mut self, r: &mut [f32], d: usize) -> Result<()> {
        CpuBackend.l2_normalize(r, d)
    }
    fn ema_update(
        &mut self,
        g: &mut [f32],
        r: &[usize],
        f: &[f32],
        d: usize,
        a: f32,
    ) -> Result<()> {
        CpuBackend.ema_update(g, r, f, d, a)
    }
}

fn meeting(panic_at: Option<usize>) -> (SharedBackend, Arc<AtomicUsize>) {
    let predicts = Arc::new(AtomicUsize::new(0));
    let b = Meeting {
        predicts: predicts.clone(),
        panic_at,
    };
    (SharedBackend::new(Box::new(b)), predicts)
}

#[test]
fn streams_meet_once_per_call_and_keep_their_tracks_on_any_machine() {
    // Without a GPU too: a device-named backend makes the group meet; each frame's predicts
    // of all five streams are one batched call, and every stream's rows are its own, exactly.
    let scenes = scenes();
    let cpu = SharedBackend::cpu();
    for kind in [
        TrackerKind::Sort,
        TrackerKind::OcSort,
        TrackerKind::DeepSort,
    ] {
        let want = alone(kind, &cpu, &scenes);
        let (device, predicts) = meeting(None);
        let got = grouped(kind, &device, &scenes);
        compare(kind.name(), &want, &got, 0.0);
        assert_eq!(
            predicts.load(Ordering::SeqCst),
            FRAMES as usize,
            "{}: one batched predict a frame for {} streams",
            kind.name(),
            scenes.len()
        );
    }
}

#[test]
fn a_panicking_batched_call_fails_the_frame_instead_of_hanging() {
    let scenes = scenes();
    let (device, _) = meeting(Some(3));
    let mut group = StreamGroup::new(&device, scenes.len(), |b| {
        build(TrackerKind::Sort, None, 30.0, b)
    })
    .expect("group");
    let frame = |f: usize| -> Vec<FrameInput<'_>> {
        scenes.iter().map(|s| input(&s[f], f as u32 + 1)).collect()
    };
    group.update(&frame(0)).expect("frame 1");
    group.update(&frame(1)).expect("frame 2");
    // The third batched predict panics: every stream's frame fails with an error, and the
    // group returns (this test would hang otherwise).
    let err = group.update(&frame(2)).expect_err("frame 3 fails");
    assert!(err.to_string().contains("stream group"), "{err}");
    // The backend is gone (its lock poisoned): later frames fail too, still without hanging.
    assert!(group.update(&frame(3)).is_err());
}
