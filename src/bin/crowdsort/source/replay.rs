//! Resuming a stopped `track --source` sequence without detecting its first frames again:
//! while a sequence runs, what the tracker is given is also written (as `--features-out`
//! writes it, shortest round-trip numbers and raw `f32` embeddings) to
//! `OUT_DIR/.crowdsort-resume/<SEQ>/`, kept only when a signal stops the run. `--resume`
//! reads it back and feeds those frames to a fresh tracker, bit for bit what the detector
//! gave, then detection goes on from the next frame.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use crowdsort::io::SequenceDetections;
use crowdsort::io::warps::Warp;
use crowdsort::motion::cmc::CmcMethod;

use super::features::{DET_FILE, FEATURES_FILE, WARPS_FILE};

/// The kept inputs of the frames a stopped run tracked.
pub struct Replay {
    seq: SequenceDetections,
    size: (u32, u32),
}

/// One kept frame, as the tracking loop takes it.
pub struct Frame<'a> {
    /// Image size.
    pub size: (u32, u32),
    /// Detection boxes.
    pub tlwh: &'a [[f32; 4]],
    /// Detection scores.
    pub scores: &'a [f32],
    /// Embedding rows (empty without ReID).
    pub emb: &'a [f32],
    /// The camera warp from the previous frame.
    pub warp: Option<Warp>,
}

impl Replay {
    /// The kept frames of sequence `name` in `dir` when they are the `frames` the run stopped
    /// after; `None` (with a note) when they are missing, so that they are detected again.
    pub fn load(dir: &Path, name: &str, frames: u32) -> Result<Option<Replay>> {
        let seq_dir = dir.join(name);
        if !seq_dir.join("seqinfo.ini").is_file() {
            eprintln!(
                "{name}: no kept detections in {}; detecting from frame 1",
                seq_dir.display()
            );
            return Ok(None);
        }
        let beside = |f: &str| {
            let p = PathBuf::from(f);
            seq_dir.join(&p).is_file().then_some(p)
        };
        let (features, warps) = (beside(FEATURES_FILE), beside(WARPS_FILE));
        let (info, seq) = crate::track::load_sequence(
            &seq_dir,
            Path::new(DET_FILE),
            features.as_deref(),
            warps.as_deref(),
            CmcMethod::None,
            None,
        )
        .with_context(|| format!("--resume: the kept detections of {name}"))?;
        if info.seq_length != frames {
            eprintln!(
                "{name}: the kept detections hold {} frames, the run stopped after {frames}; \
                 detecting from frame 1",
                info.seq_length
            );
            return Ok(None);
        }
        let size = (info.im_width, info.im_height);
        Ok(Some(Replay { seq, size }))
    }

    /// The number of kept frames.
    pub fn frames(&self) -> u32 {
        self.seq.frames.len() as u32
    }

    /// Calls `f(frame, inputs)` for every kept frame in order.
    pub fn for_each(&self, mut f: impl FnMut(u32, Frame<'_>) -> Result<()>) -> Result<()> {
        let dim = self.seq.embedding_dim;
        let (mut tlwh, mut scores, mut emb) = (Vec::new(), Vec::new(), Vec::new());
        for (k, rows) in self.seq.frames.iter().enumerate() {
            tlwh.clear();
            scores.clear();
            emb.clear();
            for &i in rows {
                tlwh.push(self.seq.tlwh[i]);
                scores.push(self.seq.scores[i]);
                if let Some(e) = &self.seq.embeddings {
                    emb.extend_from_slice(&e[i * dim..(i + 1) * dim]);
                }
            }
            let frame = Frame {
                size: self.size,
                tlwh: &tlwh,
                scores: &scores,
                emb: &emb,
                warp: self.seq.warps.as_ref().and_then(|w| w[k]),
            };
            f(k as u32 + 1, frame)?;
        }
        Ok(())
    }
}
