//! The plain value types that flow between the layers: a sequence's detections grouped by
//! frame (what a tracker is fed, built from MOTChallenge rows) and one reported track (what a
//! tracker returns per frame). They live here, below `trackers`, so that readers ([`super::npy`])
//! and drawing (`detect::annotate`) need nothing from the trackers.

use super::MotRecord;
use crate::{Error, Result};

/// Detections of a sequence, grouped by frame, with optional embeddings and warps.
#[derive(Debug, Clone, Default)]
pub struct SequenceDetections {
    /// Number of frames (`seqLength`).
    pub seq_length: u32,
    /// Per frame (index `frame - 1`): indices into the detection rows, in file order.
    pub frames: Vec<Vec<usize>>,
    /// Boxes `[x, y, w, h]` per detection row.
    pub tlwh: Vec<[f32; 4]>,
    /// Score per detection row.
    pub scores: Vec<f32>,
    /// Embeddings, one row of `embedding_dim` per detection row, when available.
    pub embeddings: Option<Vec<f32>>,
    /// Embedding length (0 without embeddings).
    pub embedding_dim: usize,
    /// Per frame (index `frame - 1`): the camera warp from the previous frame, when available.
    pub warps: Option<Vec<Option<glam::Mat3>>>,
}

impl SequenceDetections {
    /// Groups detection rows by frame; rows scoring below `min_score` are dropped. Errors when a
    /// row lies outside `1..=seq_length`.
    pub fn from_records(
        records: &[MotRecord],
        seq_length: u32,
        min_score: Option<f32>,
    ) -> Result<Self> {
        let mut frames = vec![Vec::new(); seq_length as usize];
        let mut tlwh = Vec::with_capacity(records.len());
        let mut scores = Vec::with_capacity(records.len());
        for (row, r) in records.iter().enumerate() {
            if r.frame == 0 || r.frame > seq_length {
                return Err(Error::Invalid(format!(
                    "detection row {} is in frame {}, outside the sequence (1..={seq_length})",
                    row + 1,
                    r.frame
                )));
            }
            let s = r.conf as f32;
            if min_score.is_some_and(|m| s < m) {
                continue;
            }
            frames[r.frame as usize - 1].push(tlwh.len());
            tlwh.push([r.x as f32, r.y as f32, r.w as f32, r.h as f32]);
            scores.push(s);
        }
        Ok(Self {
            seq_length,
            frames,
            tlwh,
            scores,
            embeddings: None,
            embedding_dim: 0,
            warps: None,
        })
    }

    /// Stops feeding detections scoring below `min_score` to the tracker (the rows, and any
    /// embeddings attached to them, stay in place).
    pub fn drop_below(&mut self, min_score: f32) {
        let scores = &self.scores;
        for rows in &mut self.frames {
            rows.retain(|&i| scores[i] >= min_score);
        }
    }
}

/// One track reported for a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOutput {
    /// Track id, unique within a tracker's lifetime (since the last reset), starting at 1.
    pub id: u64,
    /// Box as `[x, y, w, h]`.
    pub tlwh: [f32; 4],
    /// Score of the detection last associated with the track.
    pub score: f32,
}

impl TrackOutput {
    /// The MOTChallenge result row of this track in `frame` (`frame,id,x,y,w,h,score,-1,-1,-1`).
    pub fn record(&self, frame: u32) -> MotRecord {
        MotRecord {
            frame,
            id: self.id as i64,
            x: f64::from(self.tlwh[0]),
            y: f64::from(self.tlwh[1]),
            w: f64::from(self.tlwh[2]),
            h: f64::from(self.tlwh[3]),
            conf: f64::from(self.score),
            class: -1,
            visibility: -1.0,
        }
    }
}
