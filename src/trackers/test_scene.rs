//! Seeded crowded scenes for the trackers' reference tests (`ocsort::tests_reference`,
//! `deepsort::tests_reference`): people walking across a small frame, some stopping or turning,
//! crossing each other, missed now and then, with low-score boxes, false positives, empty
//! frames, camera warps and an appearance embedding per box (the person's own, noisy and at a
//! random scale; a random one for a false positive).

use glam::Mat3;

use crate::synth::rng::Rng;
use crate::trackers::{Detections, FrameInput, TrackOutput, Tracker};

/// Length of the scenes' embeddings (one whole block of the dot product's 8 lanes and a
/// remainder).
pub(crate) const DIM: usize = 12;

/// One frame of a scene, detections in an arbitrary order.
pub(crate) struct SceneFrame {
    pub boxes: Vec<[f32; 4]>,
    pub scores: Vec<f32>,
    /// `boxes.len() x DIM`, row-major.
    pub embeddings: Vec<f32>,
    /// The camera's motion into this frame, now and then.
    pub warp: Option<Mat3>,
}

impl SceneFrame {
    /// The tracker input of this frame.
    pub fn input(&self, frame: u32) -> FrameInput<'_> {
        FrameInput {
            frame,
            detections: Detections {
                tlwh: &self.boxes,
                scores: &self.scores,
                embeddings: Some(&self.embeddings),
                embedding_dim: DIM,
            },
            warp: self.warp,
        }
    }
}

struct Walker {
    tlwh: [f32; 4],
    velocity: [f32; 2],
    alive: std::ops::Range<usize>,
    identity: Vec<f32>,
}

fn normals(rng: &mut Rng) -> Vec<f32> {
    (0..DIM).map(|_| rng.normal() as f32).collect()
}

/// Uniform in `[lo, hi)`, or, one time in three, a multiple of 1/16 in `[lo, hi]` (exact in
/// `f32` and `f64`): scores and thresholds drawn this way meet exactly, so that the tests see
/// which side of a threshold an equal score falls on.
pub(crate) fn value(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    if rng.chance(1.0 / 3.0) {
        let (a, b) = ((lo * 16.0).ceil() as usize, (hi * 16.0).floor() as usize);
        (a + rng.below(b - a + 1)) as f64 / 16.0
    } else {
        rng.range(lo, hi)
    }
}

/// A scene of `frames` frames.
pub(crate) fn scene(rng: &mut Rng, frames: usize) -> Vec<SceneFrame> {
    let people = 3 + rng.below(12);
    let mut walkers: Vec<Walker> = (0..people)
        .map(|_| {
            let born = rng.below(frames / 2);
            let dies = born + 10 + rng.below(frames);
            let tlwh = [
                rng.range(0.0, 400.0),
                rng.range(0.0, 200.0),
                rng.range(20.0, 50.0),
                rng.range(50.0, 110.0),
            ];
            Walker {
                tlwh: tlwh.map(|v| v as f32),
                velocity: [rng.range(-6.0, 6.0) as f32, rng.range(-2.0, 2.0) as f32],
                alive: born..dies,
                identity: normals(rng),
            }
        })
        .collect();
    let mut out = Vec::with_capacity(frames);
    for f in 0..frames {
        let (mut boxes, mut scores, mut embs) = (Vec::new(), Vec::new(), Vec::new());
        let seen = rng.chance(0.95);
        for p in &mut walkers {
            if rng.chance(0.04) {
                p.velocity[0] = rng.range(-6.0, 6.0) as f32;
            }
            p.tlwh[0] += p.velocity[0];
            p.tlwh[1] += p.velocity[1];
            if seen && p.alive.contains(&f) && rng.chance(0.85) {
                let mut jitter = |s: f64| rng.range(-s, s) as f32;
                let [x, y, w, h] = p.tlwh;
                boxes.push([
                    x + jitter(2.0),
                    y + jitter(2.0),
                    w * (1.0 + jitter(0.06)),
                    h * (1.0 + jitter(0.06)),
                ]);
                let s = if rng.chance(0.75) {
                    value(rng, 0.5, 1.0)
                } else {
                    value(rng, 0.0, 0.7)
                };
                scores.push(s as f32);
                let scale = rng.range(0.5, 3.0) as f32;
                let noise = normals(rng);
                embs.push(
                    p.identity
                        .iter()
                        .zip(noise)
                        .map(|(i, n)| scale * (i + 0.35 * n))
                        .collect::<Vec<f32>>(),
                );
            }
        }
        while seen && rng.chance(0.3) {
            let (x, y) = (rng.range(0.0, 450.0), rng.range(0.0, 250.0));
            boxes.push([x as f32, y as f32, rng.range(15.0, 60.0) as f32, 70.0]);
            scores.push(rng.range(0.0, 1.0) as f32);
            embs.push(normals(rng));
        }
        // Detector order is arbitrary.
        for i in (1..boxes.len()).rev() {
            let j = rng.below(i + 1);
            boxes.swap(i, j);
            scores.swap(i, j);
            embs.swap(i, j);
        }
        let warp = rng.chance(0.3).then(|| {
            let s = rng.range(0.98, 1.02) as f32;
            let (tx, ty) = (rng.range(-5.0, 5.0) as f32, rng.range(-3.0, 3.0) as f32);
            Mat3::from_cols_array(&[s, 0.0, 0.0, 0.0, s, 0.0, tx, ty, 1.0])
        });
        out.push(SceneFrame {
            boxes,
            scores,
            embeddings: embs.concat(),
            warp,
        });
    }
    out
}

/// Runs frame `f` (numbered `f + 1`) of a scene through each of `trackers` (the association
/// paths under test) and asserts that each reports `want` and holds `held` tracks, `lost` of
/// them lost when given.
pub(crate) fn same_on_every_path<'a>(
    trackers: impl IntoIterator<Item = &'a mut (dyn Tracker + 'static)>,
    (run, f, frame): (u64, usize, &SceneFrame),
    want: &[TrackOutput],
    held: usize,
    lost: Option<usize>,
) {
    for (path, tracker) in trackers.into_iter().enumerate() {
        let got = tracker.update(&frame.input(f as u32 + 1)).unwrap();
        let at = format!("path {path}, run {run} frame {f}");
        assert_eq!(got, want, "{at}");
        let size = tracker.state_size();
        assert_eq!(size.tracks, held, "{at}");
        if let Some(lost) = lost {
            assert_eq!(size.lost, lost, "{at}");
        }
    }
}
