//! StrongSORT and DeepSORT on the GPU backend, whose galleries live there (`compute::rows`:
//! StrongSORT's EMA embeddings, DeepSORT's banks as rings of rows; tested against their CPU
//! reference in `tests/device_rows.rs`): the CPU's tracks (ids equal, boxes within 1e-3 px) on
//! a simulated crowd, also when the association is forced dense mid-run (the rows stay on the
//! device until the tracker holds no track: after a reset, or once its tracks are gone), with
//! banks small enough to wrap and the default one; their frames upload the embeddings and read
//! back the candidates' costs once (a cascade's levels share one call), a dense run's do not;
//! embeddings of a new length mid-run start the rows afresh, as the host's galleries; the
//! streams of a group meet for their row calls (the appearance costs of three streams in one
//! round trip) and track as each alone on the CPU.

mod common;

use crowdsort::compute::{GpuOptions, SharedBackend};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig, SynthFrame};
use crowdsort::trackers::{
    AssociationMode, Detections, FrameInput, StreamGroup, TrackOutput, TrackerKind,
};

use common::gpu_with as gpu;

const DIM: usize = 32;

fn scene(objects: usize, frames: u32) -> Vec<SynthFrame> {
    let cfg = SynthConfig {
        objects,
        frames,
        seed: 9,
        camera: CameraMotion::Shake,
        embedding_dim: DIM,
        ..SynthConfig::default()
    };
    let mut sim = Simulator::new(&cfg).expect("simulator");
    (0..frames)
        .map(|_| sim.next_frame().expect("frame"))
        .collect()
}

/// `a` and `b` have the same rows and ids, boxes within 1e-3 px.
fn same_tracks(what: &str, a: &[Vec<TrackOutput>], b: &[Vec<TrackOutput>]) {
    assert_eq!(a.len(), b.len());
    for (f, (c, g)) in a.iter().zip(b).enumerate() {
        assert_eq!(c.len(), g.len(), "{what}: frame {f}: rows");
        for (x, y) in c.iter().zip(g) {
            assert_eq!(x.id, y.id, "{what}: frame {f}: ids");
            let d = x
                .tlwh
                .iter()
                .zip(&y.tlwh)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f32::max);
            assert!(d <= 1e-3, "{what}: frame {f} id {}: {d} px", x.id);
        }
    }
}

/// The trackers with their galleries on the device: StrongSORT, DeepSORT with a bank of 3
/// (its rings wrap within the scene) and DeepSORT as configured by default (a bank of 100).
const TRACKERS: [(TrackerKind, Option<&str>); 3] = [
    (TrackerKind::StrongSort, None),
    (TrackerKind::DeepSort, Some("nn_budget = 3")),
    (TrackerKind::DeepSort, None),
];

/// A tracker's outputs over `frames` (twice, with a reset between): the first pass in `mode`
/// switched to `switch` after its third frame, the second in `switch` from the start (so a
/// switch to `Dense` takes effect there: it applies when the tracker holds no track); and the
/// up bytes and read-backs of each pass's frames.
fn run(
    (kind, toml): (TrackerKind, Option<&str>),
    backend: &SharedBackend,
    frames: &[SynthFrame],
    (mode, switch): (AssociationMode, AssociationMode),
) -> (Vec<Vec<TrackOutput>>, Vec<(u64, u64)>) {
    let mut t = crowdsort::trackers::build(kind, toml, 30.0, backend).expect("tracker");
    let (mut out, mut traffic) = (Vec::new(), Vec::new());
    for pass in 0..2 {
        t.reset();
        t.set_association(if pass == 0 { mode } else { switch });
        backend.take_transfer_counts();
        for (i, f) in frames.iter().enumerate() {
            if i == 3 {
                t.set_association(switch);
            }
            let input = FrameInput {
                frame: i as u32 + 1,
                detections: Detections {
                    tlwh: &f.det_tlwh,
                    scores: &f.det_scores,
                    embeddings: Some(&f.embeddings[..]),
                    embedding_dim: f.embeddings.len() / f.det_tlwh.len().max(1),
                },
                warp: Some(f.warp),
            };
            let mut rows = t.update(&input).expect("update");
            // The state's size rides along as a last row: the galleries' embeddings count
            // the same on the host and on the device.
            let size = t.state_size();
            rows.push(TrackOutput {
                id: u64::MAX,
                tlwh: [
                    size.tracks as f32,
                    size.lost as f32,
                    size.samples as f32,
                    0.0,
                ],
                score: 0.0,
            });
            out.push(rows);
        }
        let c = backend.take_transfer_counts().unwrap_or_default();
        traffic.push((c.up_bytes, c.readbacks));
    }
    (out, traffic)
}

#[test]
fn galleries_stay_on_the_gpu_and_the_tracks_are_the_cpus() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let frames = scene(600, 12);
    let n = frames.len() as u64;
    let embed_bytes: u64 = frames.iter().map(|f| f.embeddings.len() as u64 * 4).sum();
    let auto = (AssociationMode::Auto, AssociationMode::Auto);
    // Whether the rows are on the device in each pass.
    let cases = [
        (AssociationMode::Auto, AssociationMode::Auto, [true, true]),
        (
            AssociationMode::Sparse,
            AssociationMode::Dense,
            [true, false],
        ),
        (
            AssociationMode::Dense,
            AssociationMode::Dense,
            [false, false],
        ),
    ];
    for tracker in TRACKERS {
        let (want, _) = run(tracker, &SharedBackend::cpu(), &frames, auto);
        for (mode, switch, on_device) in cases {
            let (got, traffic) = run(tracker, &gpu, &frames, (mode, switch));
            let what = format!("{tracker:?}: {mode:?} then {switch:?}");
            same_tracks(&what, &want, &got);
            for ((up, readbacks), on_device) in traffic.into_iter().zip(on_device) {
                if on_device {
                    // The embeddings went up; predict, gates and update came back each frame, and
                    // the candidates' costs each frame with tracks (the host path reads back 3 a
                    // frame, and moves no embedding).
                    assert!(up >= embed_bytes, "{what}: {up} bytes up");
                    assert!(
                        readbacks > 3 * n && readbacks <= 4 * n,
                        "{what}: {readbacks}"
                    );
                } else {
                    // The dense gating and cosine kernels, several round trips a frame.
                    assert!(readbacks >= 6 * n, "{what}: {readbacks} round trips");
                }
            }
        }
    }
}

#[test]
fn a_new_embedding_length_starts_the_rows_afresh_as_on_the_cpu() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let mut frames = scene(300, 10);
    // From the sixth frame on, 16-d embeddings (each detection's first half).
    for f in frames.iter_mut().skip(5) {
        f.embeddings = f
            .embeddings
            .chunks_exact(DIM)
            .flat_map(|e| e[..16].iter().copied())
            .collect();
    }
    let auto = (AssociationMode::Auto, AssociationMode::Auto);
    // With a cosine gate above 1, a track whose bank has no embedding of the new length must
    // still count as unmatchable by appearance (no distance at all), not as distance 1.
    let wide = (
        TrackerKind::DeepSort,
        Some("nn_budget = 3\nmax_cosine_distance = 1.5"),
    );
    for tracker in TRACKERS.into_iter().chain([wide]) {
        let (want, _) = run(tracker, &SharedBackend::cpu(), &frames, auto);
        let (got, _) = run(tracker, &gpu, &frames, auto);
        same_tracks(&format!("{tracker:?}: 16-d from frame 6"), &want, &got);
    }
}

fn input(s: &[SynthFrame], f: usize) -> FrameInput<'_> {
    FrameInput {
        frame: f as u32 + 1,
        detections: Detections {
            tlwh: &s[f].det_tlwh,
            scores: &s[f].det_scores,
            embeddings: Some(&s[f].embeddings[..]),
            embedding_dim: DIM,
        },
        warp: Some(s[f].warp),
    }
}

#[test]
fn streams_of_a_group_meet_for_their_rows_and_track_as_alone_on_the_cpu() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let scenes: Vec<Vec<SynthFrame>> = (0..3).map(|k| scene(150 + 50 * k, 6)).collect();
    for (kind, toml) in TRACKERS {
        let mut group = StreamGroup::new(&gpu, scenes.len(), |b| {
            crowdsort::trackers::build(kind, toml, 30.0, b)
        })
        .expect("group");
        let cpu = SharedBackend::cpu();
        let mut alone: Vec<_> = scenes
            .iter()
            .map(|_| crowdsort::trackers::build(kind, toml, 30.0, &cpu).expect("tracker"))
            .collect();
        gpu.take_transfer_counts();
        let mut embed_bytes = 0u64;
        for f in 0..6 {
            let inputs: Vec<FrameInput<'_>> = scenes.iter().map(|s| input(s, f)).collect();
            embed_bytes += scenes
                .iter()
                .map(|s| s[f].embeddings.len() as u64 * 4)
                .sum::<u64>();
            let got = group.update(&inputs).expect("group update");
            for (k, (t, i)) in alone.iter_mut().zip(&inputs).enumerate() {
                let want = t.update(i).expect("update");
                let what = format!("{kind:?} {toml:?} stream {k}");
                same_tracks(&what, &[want], &got[k..k + 1]);
            }
        }
        let c = gpu.take_transfer_counts().expect("counts");
        // Predict, gates, the appearance costs and update for all streams at once, the
        // embeddings up.
        assert!(
            c.readbacks <= 4 * 6,
            "{kind:?}: {} round trips",
            c.readbacks
        );
        assert!(
            c.up_bytes >= embed_bytes,
            "{kind:?}: {} bytes up",
            c.up_bytes
        );
    }
}

/// StrongSORT's outputs on `backend`: frames `s` in `Sparse`, then switched to `Dense` and
/// given empty frames until it holds no track (its rows leave the device there), then `s`
/// again.
fn dense_once_empty(backend: &SharedBackend, s: &[SynthFrame]) -> Vec<Vec<TrackOutput>> {
    let mut t =
        crowdsort::trackers::build(TrackerKind::StrongSort, None, 30.0, backend).expect("tracker");
    t.set_association(AssociationMode::Sparse);
    let (mut out, mut frame) = (Vec::new(), 0u32);
    let mut step = |t: &mut Box<dyn crowdsort::trackers::Tracker>, f: Option<&SynthFrame>| {
        frame += 1;
        let (tlwh, scores, emb) = f.map_or((&[][..], &[][..], &[][..]), |f| {
            (&f.det_tlwh[..], &f.det_scores[..], &f.embeddings[..])
        });
        let detections = Detections {
            tlwh,
            scores,
            embeddings: Some(emb),
            embedding_dim: DIM,
        };
        t.update(&FrameInput {
            frame,
            detections,
            warp: None,
        })
        .expect("update")
    };
    for f in s {
        out.push(step(&mut t, Some(f)));
    }
    t.set_association(AssociationMode::Dense);
    for _ in 0..1000 {
        if t.state_size().tracks == 0 {
            break;
        }
        out.push(step(&mut t, None));
    }
    assert_eq!(t.state_size().tracks, 0, "the tracks never went");
    for f in s {
        out.push(step(&mut t, Some(f)));
    }
    out
}

#[test]
fn a_switch_to_dense_once_the_tracker_is_empty_keeps_the_cpus_tracks() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let frames = scene(300, 8);
    let want = dense_once_empty(&SharedBackend::cpu(), &frames);
    let got = dense_once_empty(&gpu, &frames);
    same_tracks("StrongSORT: dense once empty", &want, &got);
}
