//! Per-sequence evaluation data, the equivalent of the `data` dict that TrackEval's datasets
//! hand to its metrics (`trackeval/datasets/_base_dataset.py`): per frame the gt ids, tracker
//! ids (both relabelled to `0..n`) and their IoU matrix, stored flat and computed once so that
//! every metric and every HOTA alpha reuses it.

use crate::{Error, Result};

/// One sequence, preprocessed and ready for the metrics (TrackEval's per-sequence `data`).
#[derive(Debug, Clone, Default)]
pub struct SeqData {
    /// Sequence name.
    pub name: String,
    /// Number of frames (timesteps), including frames without any box.
    pub num_timesteps: usize,
    /// Number of distinct ground-truth ids; ids are `0..num_gt_ids`.
    pub num_gt_ids: usize,
    /// Number of distinct tracker ids; ids are `0..num_tracker_ids`.
    pub num_tracker_ids: usize,
    /// Start offsets of each frame in the flat arrays, plus a final end entry.
    pub(super) offsets: Vec<Offsets>,
    pub(super) gt_ids: Vec<u32>,
    pub(super) tracker_ids: Vec<u32>,
    pub(super) similarity: Vec<f64>,
}

#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Offsets {
    pub(super) gt: usize,
    pub(super) tracker: usize,
    pub(super) sim: usize,
}

/// One frame of a [`SeqData`].
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Ground-truth ids present in the frame.
    pub gt_ids: &'a [u32],
    /// Tracker ids present in the frame.
    pub tracker_ids: &'a [u32],
    /// Row-major `gt_ids.len() x tracker_ids.len()` IoU matrix.
    pub similarity: &'a [f64],
}

impl SeqData {
    /// Builds data from already preprocessed frames: per frame the (contiguous, `0..n`) gt ids,
    /// tracker ids and their row-major IoU matrix. Errors on inconsistent sizes, ids repeated in
    /// a frame, ids not contiguous, or similarities outside `[0, 1]`.
    pub fn from_frames(
        name: &str,
        frames: impl IntoIterator<Item = (Vec<u32>, Vec<u32>, Vec<f64>)>,
    ) -> Result<Self> {
        let mut data = SeqData {
            name: name.to_string(),
            ..Default::default()
        };
        data.offsets.push(Offsets::default());
        for (t, (gt, tr, sim)) in frames.into_iter().enumerate() {
            if sim.len() != gt.len() * tr.len() || sim.iter().any(|s| !(0.0..=1.0).contains(s)) {
                return Err(Error::Invalid(format!(
                    "{name}: frame {}: similarity must be {}x{} values in [0, 1]",
                    t + 1,
                    gt.len(),
                    tr.len()
                )));
            }
            data.push_frame(&gt, &tr, &sim);
        }
        data.num_gt_ids = check_ids(name, &data, |f| f.gt_ids, "ground-truth")?;
        data.num_tracker_ids = check_ids(name, &data, |f| f.tracker_ids, "tracker")?;
        Ok(data)
    }

    fn push_frame(&mut self, gt: &[u32], tr: &[u32], sim: &[f64]) {
        self.gt_ids.extend_from_slice(gt);
        self.tracker_ids.extend_from_slice(tr);
        self.similarity.extend_from_slice(sim);
        self.num_timesteps += 1;
        self.offsets.push(Offsets {
            gt: self.gt_ids.len(),
            tracker: self.tracker_ids.len(),
            sim: self.similarity.len(),
        });
    }

    /// Frame `t` (0-based), or `None` past the last frame.
    pub fn frame(&self, t: usize) -> Option<Frame<'_>> {
        let (a, b) = (*self.offsets.get(t)?, *self.offsets.get(t + 1)?);
        Some(Frame {
            gt_ids: &self.gt_ids[a.gt..b.gt],
            tracker_ids: &self.tracker_ids[a.tracker..b.tracker],
            similarity: &self.similarity[a.sim..b.sim],
        })
    }

    /// All frames in order.
    pub fn frames(&self) -> impl Iterator<Item = Frame<'_>> + '_ {
        (0..self.num_timesteps).filter_map(|t| self.frame(t))
    }

    /// Total number of ground-truth boxes.
    pub fn num_gt_dets(&self) -> usize {
        self.gt_ids.len()
    }

    /// Total number of tracker boxes.
    pub fn num_tracker_dets(&self) -> usize {
        self.tracker_ids.len()
    }
}

/// Checks per-frame uniqueness and contiguity of one side's ids; returns the id count.
fn check_ids(
    name: &str,
    data: &SeqData,
    side: for<'a> fn(&Frame<'a>) -> &'a [u32],
    what: &str,
) -> Result<usize> {
    let mut seen = Vec::new();
    let mut scratch = Vec::new();
    for (t, frame) in data.frames().enumerate() {
        scratch.clear();
        scratch.extend_from_slice(side(&frame));
        scratch.sort_unstable();
        if let Some(w) = scratch.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::Invalid(format!(
                "{name}: frame {}: {what} id {} appears more than once",
                t + 1,
                w[0]
            )));
        }
        for &id in &scratch {
            let id = id as usize;
            if id >= seen.len() {
                seen.resize(id + 1, false);
            }
            seen[id] = true;
        }
    }
    if seen.iter().any(|s| !s) {
        return Err(Error::Invalid(format!(
            "{name}: {what} ids are not contiguous from 0"
        )));
    }
    Ok(seen.len())
}
