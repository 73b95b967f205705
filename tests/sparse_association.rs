//! The sparse association path (grid candidates, per-component solves) gives exactly the
//! tracks of the dense path: every tracker, on many seeded random scenes from sparse to
//! crowded (walkers of varied sizes crossing each other, misses, false positives, scores over
//! the whole range so every stage of ByteTrack and OC-SORT runs, identity embeddings with
//! noise for the appearance trackers, camera shake for StrongSORT), compared frame by frame:
//! same ids, bit-identical boxes and scores.
//!
//! The same holds on the real MOT17 FRCNN sequences (SORT, ByteTrack, OC-SORT) and on the three
//! MOT15 sequences with the reference yolov8n detections, OSNet embeddings and ECC warps
//! (DeepSORT, StrongSORT), where the default `Auto` mode takes the dense path for small frames.
//!
//! OC-SORT runs with `inertia = 0` here: its first round's direction term is added to pairs
//! without overlap on the dense path only (the documented deviation of the sparse path), so
//! the two agree exactly when the term is off; the BYTE and OCR rounds are exact either way.

mod common;

use crowdsort::compute::SharedBackend;
use crowdsort::io::npy::appearance_sequence;
use crowdsort::io::{self, read_detections, read_seqinfo};
use crowdsort::trackers::{
    AssociationMode, Detections, FrameInput, SequenceDetections, TrackOutput, TrackerKind, build,
    run_sequence,
};

/// xorshift64* in `[0, 1)`.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// One frame of a scene: boxes, scores, embeddings (`DIM` each) and an optional warp.
struct Frame {
    tlwh: Vec<[f32; 4]>,
    scores: Vec<f32>,
    emb: Vec<f32>,
    warp: Option<glam::Mat3>,
}

const DIM: usize = 16;

fn scene(seed: u64, frames: usize) -> Vec<Frame> {
    let mut r = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let n = 20 + (r.next() * 380.0) as usize;
    // From roomy to crowded: boxes cover 5% to 60% of the scene.
    let coverage = 0.05 + 0.55 * r.next();
    let side = ((n as f32 * 40.0 * 80.0) / coverage).sqrt();
    let (w, h) = (side * 1.6, side / 1.6);
    struct Person {
        b: [f32; 4],
        v: [f32; 2],
        id: Vec<f32>,
    }
    let mut people: Vec<Person> = (0..n)
        .map(|_| {
            let (bw, bh) = (15.0 + r.next() * 35.0, 30.0 + r.next() * 90.0);
            let id: Vec<f32> = (0..DIM).map(|_| r.next() - 0.5).collect();
            Person {
                b: [r.next() * w, r.next() * h, bw, bh],
                v: [(r.next() - 0.5) * 8.0, (r.next() - 0.5) * 4.0],
                id,
            }
        })
        .collect();
    let shake = seed.is_multiple_of(3);
    (0..frames)
        .map(|_| {
            let mut f = Frame {
                tlwh: Vec::new(),
                scores: Vec::new(),
                emb: Vec::new(),
                warp: None,
            };
            for p in &mut people {
                p.b[0] = (p.b[0] + p.v[0]).rem_euclid(w);
                p.b[1] = (p.b[1] + p.v[1]).rem_euclid(h);
                if r.next() < 0.1 {
                    continue;
                }
                let j = 0.03 * p.b[3];
                f.tlwh.push([
                    p.b[0] + (r.next() - 0.5) * j,
                    p.b[1] + (r.next() - 0.5) * j,
                    p.b[2] * (1.0 + (r.next() - 0.5) * 0.05),
                    p.b[3] * (1.0 + (r.next() - 0.5) * 0.05),
                ]);
                f.scores.push(0.05 + 0.95 * r.next());
                f.emb
                    .extend(p.id.iter().map(|v| v + (r.next() - 0.5) * 0.3));
            }
            for _ in 0..n / 20 {
                f.tlwh.push([
                    r.next() * w,
                    r.next() * h,
                    20.0 + r.next() * 30.0,
                    40.0 + r.next() * 60.0,
                ]);
                f.scores.push(0.05 + 0.6 * r.next());
                f.emb.extend((0..DIM).map(|_| r.next() - 0.5));
            }
            if shake {
                let (a, tx, ty) = (
                    (r.next() - 0.5) * 0.004,
                    (r.next() - 0.5) * 6.0,
                    (r.next() - 0.5) * 6.0,
                );
                f.warp = Some(io::warps::warp_from_rows([
                    [1.0, -a, tx],
                    [a, 1.0, ty],
                    [0.0, 0.0, 1.0],
                ]));
            }
            f
        })
        .collect()
}

fn run(
    kind: TrackerKind,
    config: &str,
    mode: AssociationMode,
    frames: &[Frame],
) -> Vec<Vec<TrackOutput>> {
    let mut t = build(kind, Some(config), 30.0, &SharedBackend::cpu()).unwrap();
    t.set_association(mode);
    frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let input = FrameInput {
                frame: k as u32 + 1,
                detections: Detections {
                    tlwh: &f.tlwh,
                    scores: &f.scores,
                    embeddings: Some(&f.emb),
                    embedding_dim: DIM,
                },
                warp: f.warp,
            };
            t.update(&input).unwrap()
        })
        .collect()
}

fn check(kind: TrackerKind, config: &str) {
    let mut reported = 0;
    for seed in 0..24 {
        let frames = scene(seed, 40);
        let dense = run(kind, config, AssociationMode::Dense, &frames);
        let sparse = run(kind, config, AssociationMode::Sparse, &frames);
        for (k, (d, s)) in dense.iter().zip(&sparse).enumerate() {
            assert_eq!(d, s, "{kind:?} seed {seed} frame {}", k + 1);
            reported += d.len();
        }
    }
    // The scenes really are tracked (a test on empty outputs would prove nothing).
    assert!(reported > 20_000, "{kind:?}: only {reported} rows reported");
}

#[test]
fn sort_sparse_equals_dense() {
    check(TrackerKind::Sort, "");
}

#[test]
fn bytetrack_sparse_equals_dense() {
    check(TrackerKind::ByteTrack, "");
}

#[test]
fn ocsort_sparse_equals_dense() {
    check(
        TrackerKind::OcSort,
        "inertia = 0.0\nuse_byte = true\ndet_thresh = 0.4",
    );
}

#[test]
fn deepsort_sparse_equals_dense() {
    check(
        TrackerKind::DeepSort,
        "min_confidence = 0.3\nmax_cosine_distance = 0.3",
    );
}

#[test]
fn strongsort_sparse_equals_dense() {
    check(TrackerKind::StrongSort, "min_confidence = 0.3");
}

/// Dense and sparse result rows of `kind` on one sequence must be identical.
fn same_on(
    kind: TrackerKind,
    config: &str,
    seq: &SequenceDetections,
    fps: f64,
    name: &str,
) -> usize {
    let mut rows = Vec::new();
    for mode in [AssociationMode::Dense, AssociationMode::Sparse] {
        let mut t = build(kind, Some(config), fps, &SharedBackend::cpu()).unwrap();
        t.set_association(mode);
        rows.push(run_sequence(t.as_mut(), seq).unwrap());
    }
    assert_eq!(rows[0], rows[1], "{kind:?} on {name}");
    rows[0].len()
}

#[test]
fn sparse_equals_dense_on_mot17_and_mot15() {
    let (Some(mot17), Some(frames)) = (
        common::shared_path("data/MOT17"),
        common::shared_path("data/frames"),
    ) else {
        return;
    };
    let mut rows = 0;
    for s in ["02", "04", "05", "09", "10", "11", "13"] {
        let dir = mot17.join(format!("MOT17-{s}-FRCNN"));
        let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
        let dets = read_detections(&dir.join("det/det.txt")).unwrap();
        let seq = SequenceDetections::from_records(&dets, info.seq_length, None).unwrap();
        for (kind, config) in [
            (TrackerKind::Sort, ""),
            (TrackerKind::ByteTrack, ""),
            (TrackerKind::OcSort, "inertia = 0.0"),
        ] {
            rows += same_on(kind, config, &seq, info.frame_rate, &info.name);
        }
    }
    for s in ["ADL-Rundle-6", "TUD-Campus", "PETS09-S3MF1"] {
        let dir = frames.join(s);
        let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
        let r = dir.join("reference");
        let seq = appearance_sequence(
            &info,
            &r.join("det_yolov8n_int8.txt"),
            &r.join("osnet_x0_25.npy"),
            Some(&r.join("ecc.json")),
        )
        .unwrap();
        for kind in [TrackerKind::DeepSort, TrackerKind::StrongSort] {
            rows += same_on(kind, "", &seq, info.frame_rate, s);
        }
    }
    assert!(rows > 100_000, "only {rows} rows");
}
