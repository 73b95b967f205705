//! StrongSORT on the GPU backend, whose EMA embeddings live there (`compute::rows`, tested
//! against their CPU reference in `tests/device_rows.rs`): the CPU's tracks (ids equal, boxes
//! within 1e-3 px) on a simulated crowd, also when the association is forced dense mid-run
//! (the rows stay on the device until the tracker holds no track) and after a reset; its
//! frames upload the embeddings and read back the candidates' costs, a dense run's do not;
//! embeddings of a new length mid-run start the rows afresh, as the host's galleries; in a
//! stream group (whose row calls are not batched) the rows stay on the host.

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

/// StrongSORT's outputs over `frames` (twice, with a reset between), switched to `switch`
/// after the third frame of each pass, and the up bytes and read-backs of each pass's
/// frames.
fn strongsort(
    backend: &SharedBackend,
    frames: &[SynthFrame],
    mode: AssociationMode,
    switch: AssociationMode,
) -> (Vec<Vec<TrackOutput>>, Vec<(u64, u64)>) {
    let mut t =
        crowdsort::trackers::build(TrackerKind::StrongSort, None, 30.0, backend).expect("tracker");
    let (mut out, mut traffic) = (Vec::new(), Vec::new());
    for _pass in 0..2 {
        t.reset();
        t.set_association(mode);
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
            out.push(t.update(&input).expect("update"));
        }
        let c = backend.take_transfer_counts().unwrap_or_default();
        traffic.push((c.up_bytes, c.readbacks));
    }
    (out, traffic)
}

#[test]
fn strongsort_keeps_its_embeddings_on_the_gpu_and_tracks_as_on_the_cpu() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let frames = scene(600, 12);
    let n = frames.len() as u64;
    let embed_bytes: u64 = frames.iter().map(|f| f.embeddings.len() as u64 * 4).sum();
    let (want, _) = strongsort(
        &SharedBackend::cpu(),
        &frames,
        AssociationMode::Auto,
        AssociationMode::Auto,
    );
    let cases = [
        (AssociationMode::Auto, AssociationMode::Auto, true),
        (AssociationMode::Sparse, AssociationMode::Dense, true),
        (AssociationMode::Dense, AssociationMode::Dense, false),
    ];
    for (mode, switch, on_device) in cases {
        let (got, traffic) = strongsort(&gpu, &frames, mode, switch);
        let what = format!("{mode:?} then {switch:?}");
        same_tracks(&what, &want, &got);
        for (up, readbacks) in traffic {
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
    let auto = AssociationMode::Auto;
    let (want, _) = strongsort(&SharedBackend::cpu(), &frames, auto, auto);
    let (got, _) = strongsort(&gpu, &frames, auto, auto);
    same_tracks("16-d from frame 6", &want, &got);
}

#[test]
fn streams_of_a_group_keep_their_rows_on_the_host() {
    let Some(g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let gpu = SharedBackend::new(Box::new(g));
    let scenes: Vec<Vec<SynthFrame>> = (0..3).map(|_| scene(200, 6)).collect();
    let mut group = StreamGroup::new(&gpu, scenes.len(), |b| {
        crowdsort::trackers::build(TrackerKind::StrongSort, None, 30.0, b)
    })
    .expect("group");
    gpu.take_transfer_counts();
    let mut embed_bytes = 0u64;
    for f in 0..6 {
        let inputs: Vec<FrameInput<'_>> = scenes
            .iter()
            .map(|s| {
                embed_bytes += s[f].embeddings.len() as u64 * 4;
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
            })
            .collect();
        group.update(&inputs).expect("group update");
    }
    let c = gpu.take_transfer_counts().expect("counts");
    // Predict, gates and update for all streams at once; no embedding went up.
    assert!(c.readbacks <= 3 * 6, "{} round trips", c.readbacks);
    assert!(c.up_bytes < embed_bytes, "{} bytes up", c.up_bytes);
}
