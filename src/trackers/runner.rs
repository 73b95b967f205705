//! Drives a [`Tracker`] over a whole sequence of MOTChallenge detections: groups the rows by
//! frame (keeping file order inside a frame), feeds every frame `1..=seq_length` (empty ones
//! too) and collects the outputs as MOTChallenge result rows.

use std::ops::ControlFlow;

use super::{Detections, FrameInput, Tracker};
use crate::Result;
use crate::io::MotRecord;
pub use crate::io::SequenceDetections;

// The type lives in `io` (below the trackers); the synthetic embeddings stay with the runner.
impl SequenceDetections {
    /// Attaches seeded pseudo-random unit embeddings of length `dim` to every detection row
    /// (uniform coordinates, normalised; the simulator's SplitMix64): the same work for an
    /// appearance tracker as real embeddings, for benchmarks and tests without a ReID model.
    pub fn set_synthetic_embeddings(&mut self, dim: usize, seed: u64) {
        let mut rng = crate::synth::rng::Rng::new(seed, 0, 0);
        let mut data: Vec<f32> = (0..self.tlwh.len() * dim)
            .map(|_| rng.range(-0.5, 0.5) as f32)
            .collect();
        crate::association::cost::l2_normalize(&mut data, dim);
        self.embeddings = Some(data);
        self.embedding_dim = dim;
    }
}

/// Runs `tracker` over every frame of `seq` (after a reset) and returns MOTChallenge rows.
pub fn run_sequence(tracker: &mut dyn Tracker, seq: &SequenceDetections) -> Result<Vec<MotRecord>> {
    run_sequence_with(tracker, seq, &mut |_| {})
}

/// As [`run_sequence`], calling `on_frame(frame)` after each frame (for progress reporting).
/// Tracks whose box is not finite or has no area are not reported.
pub fn run_sequence_with(
    tracker: &mut dyn Tracker,
    seq: &SequenceDetections,
    on_frame: &mut dyn FnMut(u32),
) -> Result<Vec<MotRecord>> {
    let (rows, _) = run_sequence_until(tracker, seq, &mut |f| {
        on_frame(f);
        ControlFlow::Continue(())
    })?;
    Ok(rows)
}

/// As [`run_sequence_with`], stopping after the first frame for which `on_frame` returns
/// [`ControlFlow::Break`] (a stop request): returns the rows of the frames run and how many
/// frames that was (`seq.frames.len()` when it ran to the end).
pub fn run_sequence_until(
    tracker: &mut dyn Tracker,
    seq: &SequenceDetections,
    on_frame: &mut dyn FnMut(u32) -> ControlFlow<()>,
) -> Result<(Vec<MotRecord>, u32)> {
    tracker.reset();
    let mut out = Vec::new();
    let (mut boxes, mut scores, mut emb) = (Vec::new(), Vec::new(), Vec::new());
    for (f, rows) in seq.frames.iter().enumerate() {
        let dim = seq.embedding_dim;
        let detections = match contiguous(rows) {
            // Rows in one run (a det file sorted by frame): the frame is a view of the sequence.
            Some(r) => Detections {
                tlwh: &seq.tlwh[r.clone()],
                scores: &seq.scores[r.clone()],
                embeddings: seq
                    .embeddings
                    .as_ref()
                    .map(|e| &e[r.start * dim..r.end * dim]),
                embedding_dim: dim,
            },
            None => {
                boxes.clear();
                scores.clear();
                emb.clear();
                for &i in rows {
                    boxes.push(seq.tlwh[i]);
                    scores.push(seq.scores[i]);
                    if let Some(e) = &seq.embeddings {
                        emb.extend_from_slice(&e[i * dim..(i + 1) * dim]);
                    }
                }
                Detections {
                    tlwh: &boxes,
                    scores: &scores,
                    embeddings: seq.embeddings.as_ref().map(|_| emb.as_slice()),
                    embedding_dim: dim,
                }
            }
        };
        let input = FrameInput {
            frame: f as u32 + 1,
            detections,
            warp: seq.warps.as_ref().and_then(|w| w[f]),
        };
        for t in tracker.update(&input)? {
            let [_, _, w, h] = t.tlwh;
            if !(t.tlwh.iter().all(|v| v.is_finite()) && w > 0.0 && h > 0.0) {
                continue;
            }
            out.push(MotRecord {
                frame: input.frame,
                id: t.id as i64,
                x: t.tlwh[0] as f64,
                y: t.tlwh[1] as f64,
                w: t.tlwh[2] as f64,
                h: t.tlwh[3] as f64,
                conf: t.score as f64,
                class: -1,
                visibility: -1.0,
            });
        }
        if on_frame(input.frame).is_break() {
            return Ok((out, input.frame));
        }
    }
    Ok((out, seq.frames.len() as u32))
}

/// The row range `rows` covers when it is one ascending run of consecutive rows.
fn contiguous(rows: &[usize]) -> Option<std::ops::Range<usize>> {
    let start = *rows.first().unwrap_or(&0);
    let consecutive = rows.iter().enumerate().all(|(k, &r)| r == start + k);
    consecutive.then(|| start..start + rows.len())
}

#[cfg(test)]
mod tests;
