//! A deterministic crowd simulator with ground truth, for benchmarking and scoring trackers at
//! scale (thousands to 100,000 people per frame).
//!
//! From a [`SynthConfig`] (and its seed alone) the [`Simulator`] produces, frame by frame:
//! people of varying height walking in groups, in crossing flows, wandering or lingering at
//! density hot spots, entering and leaving at the borders (the population stays constant);
//! MOTChallenge ground truth with the visibility of every box (the fraction not covered by
//! boxes nearer the camera, found through a spatial grid: [`occlusion`]); an optional camera
//! motion (one global warp per frame in StrongSORT's `ecc.json` convention); a detector model
//! (jitter, misses and scores that depend on occlusion, false positives); and optional
//! appearance embeddings. [`simulate`] collects a whole [`SynthSequence`], which converts to
//! tracker input ([`SynthSequence::detections`]), to ground-truth records and to a
//! MOTChallenge folder ([`mod@write`], optionally with rendered frames: [`render`]).
//!
//! Scene size: without an explicit `width` and `height` the scene is 1920x1080 up to 300
//! people and grows by `sqrt(objects / 300)` per side above that, so the density is the same
//! for every `objects`. `objects` is the mean number of people whose box overlaps the image
//! (the ground-truth boxes per frame).
//!
//! Determinism: everything follows from `seed` through independent SplitMix64 streams; the
//! same configuration gives bit-identical frames from the same build (however many threads
//! the occlusion and embedding steps use). Cost per frame is linear in `objects` (the spatial
//! grid never tests all pairs) and [`Simulator`] holds only the current state, so sequences of
//! any length stream in constant memory.
//!
//! ```
//! use crowdsort::synth::{SynthConfig, simulate};
//! let seq = simulate(&SynthConfig { objects: 50, frames: 5, seed: 7, ..Default::default() })?;
//! assert_eq!(seq.name, "synth-n50-s7");
//! assert_eq!(seq.frames.len(), 5);
//! # Ok::<(), crowdsort::Error>(())
//! ```

mod camera;
pub mod config;
mod crowd;
mod detector;
mod knobs;
pub mod occlusion;
pub mod render;
pub(crate) mod rng;
mod simulator;
pub mod write;

pub use config::{CameraMotion, CrowdConfig, DetectorConfig, SynthConfig};
pub use simulator::Simulator;
pub use write::MotWriter;

use crate::Result;
use crate::eval::{Benchmark, Metrics, Split};
use crate::io::{MotRecord, SeqInfo};
use crate::trackers::{Detections, FrameInput, SequenceDetections};

/// One ground-truth box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtBox {
    /// Person id (1-based, never reused: a person entering gets a new id).
    pub id: u64,
    /// Box `[x, y, w, h]` in image pixels (it may extend past the image border).
    pub tlwh: [f32; 4],
    /// Fraction of the box inside the image and not covered by nearer boxes, in `[0, 1]`.
    pub visibility: f32,
}

/// Everything the simulator produces for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthFrame {
    /// 1-based frame number.
    pub frame: u32,
    /// Ground truth: every person whose box overlaps the image, by ascending id.
    pub gt: Vec<GtBox>,
    /// Detection boxes `[x, y, w, h]`, by descending score.
    pub det_tlwh: Vec<[f32; 4]>,
    /// Detection scores.
    pub det_scores: Vec<f32>,
    /// The id of the person each detection belongs to (0 for a false positive).
    pub det_ids: Vec<u64>,
    /// Embeddings: `det_tlwh.len()` rows of the embedding dimension, empty when it is 0.
    pub embeddings: Vec<f32>,
    /// Camera warp from frame `frame - 1` to this one (identity for frame 1 and a fixed camera).
    pub warp: glam::Mat3,
}

/// A whole simulated sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSequence {
    /// Sequence name (folder name when written).
    pub name: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Frames per second.
    pub fps: f64,
    /// Embedding length (0: none).
    pub embedding_dim: usize,
    /// The camera motion used (decides whether [`SynthSequence::detections`] carries warps).
    pub camera: CameraMotion,
    /// Frames `1..=n` in order.
    pub frames: Vec<SynthFrame>,
}

impl SynthFrame {
    /// The frame as a tracker's input (borrowing the detections), for feeding a tracker while
    /// streaming: `embedding_dim` as configured (0: no embeddings), `warp` when the camera moves.
    pub fn tracker_input(&self, embedding_dim: usize, warp: bool) -> FrameInput<'_> {
        FrameInput {
            frame: self.frame,
            detections: Detections {
                tlwh: &self.det_tlwh,
                scores: &self.det_scores,
                embeddings: (embedding_dim > 0).then_some(self.embeddings.as_slice()),
                embedding_dim,
            },
            warp: (warp && self.frame > 1).then_some(self.warp),
        }
    }
}

/// Simulates `cfg` and keeps only what a tracker needs (detections, embeddings, warps), frame
/// by frame, without the ground truth: [`SynthSequence::detections`] at a fraction of the
/// memory.
pub fn simulate_detections(cfg: &SynthConfig) -> Result<SequenceDetections> {
    let mut sim = Simulator::new(cfg)?;
    let mut seq = SequenceDetections {
        seq_length: cfg.frames,
        embedding_dim: cfg.embedding_dim,
        embeddings: (cfg.embedding_dim > 0).then(Vec::new),
        warps: (cfg.camera != CameraMotion::None).then(Vec::new),
        ..Default::default()
    };
    while let Some(f) = sim.next_frame() {
        let start = seq.tlwh.len();
        seq.frames.push((start..start + f.det_tlwh.len()).collect());
        seq.tlwh.extend_from_slice(&f.det_tlwh);
        seq.scores.extend_from_slice(&f.det_scores);
        if let Some(e) = &mut seq.embeddings {
            e.extend_from_slice(&f.embeddings);
        }
        if let Some(w) = &mut seq.warps {
            w.push((f.frame > 1).then_some(f.warp));
        }
    }
    Ok(seq)
}

/// The default sequence name, from the object count and the seed: `synth-n{objects}-s{seed}`.
pub fn default_name(cfg: &SynthConfig) -> String {
    format!("synth-n{}-s{}", cfg.objects, cfg.seed)
}

/// Simulates every frame of `cfg` and keeps them (use [`Simulator`] to stream instead).
pub fn simulate(cfg: &SynthConfig) -> Result<SynthSequence> {
    let mut sim = Simulator::new(cfg)?;
    let mut frames = Vec::with_capacity(cfg.frames.min(10_000) as usize);
    while let Some(f) = sim.next_frame() {
        frames.push(f);
    }
    Ok(SynthSequence {
        name: default_name(cfg),
        width: sim.width(),
        height: sim.height(),
        fps: cfg.fps,
        embedding_dim: cfg.embedding_dim,
        camera: cfg.camera,
        frames,
    })
}

impl SynthSequence {
    /// The sequence's `seqinfo.ini` contents.
    pub fn seqinfo(&self) -> SeqInfo {
        SeqInfo {
            name: self.name.clone(),
            im_dir: "img1".into(),
            frame_rate: self.fps,
            seq_length: self.frames.len() as u32,
            im_width: self.width,
            im_height: self.height,
            im_ext: ".jpg".into(),
        }
    }

    /// The detections as [`crate::trackers::run_sequence`] takes them, with the embeddings
    /// when `embedding_dim > 0` and the warps (frames 2 on) when the camera moves.
    pub fn detections(&self) -> SequenceDetections {
        let total: usize = self.frames.iter().map(|f| f.det_tlwh.len()).sum();
        let mut seq = SequenceDetections {
            seq_length: self.frames.len() as u32,
            frames: Vec::with_capacity(self.frames.len()),
            tlwh: Vec::with_capacity(total),
            scores: Vec::with_capacity(total),
            embeddings: None,
            embedding_dim: 0,
            warps: None,
        };
        for f in &self.frames {
            let start = seq.tlwh.len();
            seq.frames.push((start..start + f.det_tlwh.len()).collect());
            seq.tlwh.extend_from_slice(&f.det_tlwh);
            seq.scores.extend_from_slice(&f.det_scores);
        }
        if self.embedding_dim > 0 {
            let mut e = Vec::with_capacity(total * self.embedding_dim);
            for f in &self.frames {
                e.extend_from_slice(&f.embeddings);
            }
            seq.embeddings = Some(e);
            seq.embedding_dim = self.embedding_dim;
        }
        if self.camera != CameraMotion::None {
            seq.warps = Some(
                self.frames
                    .iter()
                    .map(|f| (f.frame > 1).then_some(f.warp))
                    .collect(),
            );
        }
        seq
    }

    /// The ground truth as MOTChallenge records `frame,id,x,y,w,h,1,1,visibility`.
    pub fn gt_records(&self) -> Vec<MotRecord> {
        self.frames
            .iter()
            .flat_map(|f| f.gt.iter().map(move |g| gt_record(f.frame, g)))
            .collect()
    }

    /// Scores tracker results (MOTChallenge rows of this sequence) against the ground truth
    /// under `benchmark`'s rules.
    pub fn evaluate(&self, results: &[MotRecord], benchmark: Benchmark) -> Result<Metrics> {
        let data = crate::eval::prepare_sequence(
            &self.seqinfo(),
            &self.gt_records(),
            results,
            benchmark,
            Split::Full,
        )?;
        crate::eval::evaluate(&data)
    }

    /// Writes the sequence as a MOTChallenge folder `out/<name>/` (see [`MotWriter`]) and
    /// returns that folder.
    pub fn write_mot(&self, out: &std::path::Path) -> Result<std::path::PathBuf> {
        let mut w = MotWriter::create(
            out,
            &self.name,
            self.width,
            self.height,
            self.fps,
            self.embedding_dim,
        )?;
        for f in &self.frames {
            w.push(f)?;
        }
        w.finish()
    }
}

/// One ground-truth box as a MOTChallenge record of frame `frame`.
pub fn gt_record(frame: u32, g: &GtBox) -> MotRecord {
    MotRecord {
        frame,
        id: g.id as i64,
        x: g.tlwh[0] as f64,
        y: g.tlwh[1] as f64,
        w: g.tlwh[2] as f64,
        h: g.tlwh[3] as f64,
        conf: 1.0,
        class: 1,
        visibility: g.visibility as f64,
    }
}
