//! Trackers of the SORT family, each a short composition of the shared motion, appearance and
//! association parts. Every tracker implements [`Tracker`] and declares its association stages.
//!
//! The trackers' numeric work (Kalman predict and update, IoU, gating, cosine distances,
//! L2 normalisation, EMA) runs on the [`crate::compute::SharedBackend`] given to [`build`] (or
//! to each tracker's `with_backend`; `new` uses the CPU reference); the host keeps the
//! assignment and the bookkeeping. What stays on the host is listed in each tracker's docs.

pub use crate::association::sparse::AssociationMode;
use crate::{Error, Result};

pub mod bytetrack;
pub mod deepsort;
pub mod filter;
pub mod group;
mod kernels;
pub mod lifecycle;
pub mod ocsort;
pub mod phases;
pub mod postprocess;
pub mod registry;
pub mod runner;
pub mod sort;
pub mod strongsort;
#[cfg(test)]
pub(crate) mod test_scene;

pub use crate::io::TrackOutput;
pub use group::StreamGroup;
pub use registry::{TrackerKind, build, parameters_help};
pub use runner::{SequenceDetections, run_sequence, run_sequence_until, run_sequence_with};

/// The detections of one frame, as a tracker receives them.
#[derive(Debug, Clone, Copy)]
pub struct Detections<'a> {
    /// Boxes as `[x, y, w, h]` in pixels.
    pub tlwh: &'a [[f32; 4]],
    /// Detection scores (any finite number; DPM margins may be negative).
    pub scores: &'a [f32],
    /// Appearance embeddings, `tlwh.len()` rows of `embedding_dim` values, when available.
    pub embeddings: Option<&'a [f32]>,
    /// Length of one embedding row (0 when there are none).
    pub embedding_dim: usize,
}

impl Detections<'_> {
    /// Number of detections.
    pub fn len(&self) -> usize {
        self.tlwh.len()
    }

    /// True when the frame has no detections.
    pub fn is_empty(&self) -> bool {
        self.tlwh.is_empty()
    }

    /// Errors (naming frame and detection) unless every detection has a score, a finite box
    /// with positive width and height, a finite score and, when embeddings are given, a full
    /// embedding row. Every tracker calls this before touching its state.
    pub fn validate(&self, frame: u32) -> Result<()> {
        let err = |msg: String| Err(Error::Invalid(format!("frame {frame}: {msg}")));
        if self.scores.len() != self.tlwh.len() {
            return err(format!(
                "{} boxes but {} scores",
                self.tlwh.len(),
                self.scores.len()
            ));
        }
        for (i, (b, s)) in self.tlwh.iter().zip(self.scores).enumerate() {
            if !(b.iter().all(|v| v.is_finite()) && b[2] > 0.0 && b[3] > 0.0 && s.is_finite()) {
                return err(format!(
                    "detection {i} is invalid (box {b:?}, score {s}): boxes need finite \
                     coordinates and positive width and height"
                ));
            }
        }
        if let Some(e) = self.embeddings
            && e.len() != self.tlwh.len() * self.embedding_dim
        {
            return err(format!(
                "{} embedding values for {} detections of dimension {}",
                e.len(),
                self.tlwh.len(),
                self.embedding_dim
            ));
        }
        Ok(())
    }

    /// The embedding of detection `i`, when embeddings are present.
    pub fn embedding(&self, i: usize) -> Option<&[f32]> {
        self.embeddings
            .map(|e| &e[i * self.embedding_dim..(i + 1) * self.embedding_dim])
    }
}

/// Everything a tracker gets for one frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// 1-based frame number.
    pub frame: u32,
    /// The frame's detections.
    pub detections: Detections<'a>,
    /// Camera-motion warp from the previous frame to this one (3x3, StrongSORT's convention),
    /// when camera-motion compensation is in use.
    pub warp: Option<glam::Mat3>,
}

/// What a tracker matches against what in one association stage, in the order it runs them.
#[derive(Debug, Clone, PartialEq)]
pub struct StageSpec {
    /// Short name, e.g. "high-score IoU".
    pub name: &'static str,
    /// Which tracks take part, e.g. "confirmed + lost".
    pub tracks: &'static str,
    /// Which detections take part, e.g. "score >= track_thresh".
    pub detections: &'static str,
    /// The cost, e.g. "1 - IoU fused with score".
    pub cost: &'static str,
    /// Cost above which a pair is never matched.
    pub threshold: f32,
}

/// What a tracker holds between frames, for checking that it stays bounded over long streams
/// (`crowdsort bench soak`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StateSize {
    /// Tracks held, in any state.
    pub tracks: usize,
    /// Of those, tracks not matched in the last frame (kept for re-identification).
    pub lost: usize,
    /// Samples kept per track, summed: appearance embeddings (DeepSORT's banks, StrongSORT's
    /// EMA) or OC-SORT's observation history; 0 for trackers that keep none.
    pub samples: usize,
}

/// A multi-object tracker that consumes one frame at a time (`Send`, so that the streams of a
/// [`StreamGroup`] run on threads of their own).
pub trait Tracker: Send {
    /// The tracker's name, e.g. "bytetrack".
    fn name(&self) -> &'static str;
    /// The association stages the tracker runs each frame, in order.
    fn stages(&self) -> Vec<StageSpec>;
    /// Advances by one frame and returns the tracks to report for it.
    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>>;
    /// Forgets every track and restarts ids at 1.
    fn reset(&mut self);
    /// What the tracker holds now.
    fn state_size(&self) -> StateSize;
    /// Chooses the association path (dense matrices or sparse candidate pairs; the tracks
    /// are the same). The default is [`AssociationMode::Auto`].
    fn set_association(&mut self, mode: AssociationMode);
    /// Which detections the tracker reads an appearance embedding of, so that a pipeline
    /// computes only those (`None`: the tracker uses no appearance).
    fn appearance(&self) -> Option<EmbedFilter> {
        None
    }
}

/// The detections a tracker reads embeddings of: those it keeps (DeepSORT's and StrongSORT's
/// `min_confidence` and `min_detection_height`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmbedFilter {
    /// Lowest score kept.
    pub min_score: f32,
    /// Lowest box height kept, in pixels.
    pub min_height: f32,
}

impl EmbedFilter {
    /// Whether the detection with box `tlwh` and `score` is kept (and needs an embedding).
    pub fn wants(&self, tlwh: [f32; 4], score: f32) -> bool {
        score >= self.min_score && tlwh[3] >= self.min_height
    }
}

#[cfg(test)]
mod tests;
