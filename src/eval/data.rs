//! Per-sequence evaluation data, the equivalent of the `data` dict that TrackEval's datasets
//! hand to its metrics (`trackeval/datasets/_base_dataset.py`): per frame the gt ids, tracker
//! ids (both relabelled to `0..n`) and their IoU matrix, computed once so that every metric and
//! every HOTA alpha reuses it.
//!
//! TrackEval keeps each frame's IoU matrix dense; in a crowd almost all of it is zero (a box
//! overlaps a handful of others), and a 3,000-person sequence would need gigabytes. Here each
//! frame's matrix is stored sparse by rows (CSR): per gt row the columns of its positive
//! entries, ascending, and their values. Every metric treats a zero entry as absent, and the
//! one computation whose rounding depends on where the zeros are (numpy's pairwise row sums in
//! HOTA) keeps the column positions, so the metrics are the dense ones to the last bit.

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
    /// Per gt box, the end of its row's entries, counted from its frame's first entry.
    pub(super) row_ends: Vec<u32>,
    /// Column (tracker index within the frame) of each positive similarity entry.
    pub(super) sim_cols: Vec<u32>,
    /// Value of each positive similarity entry.
    pub(super) sim_vals: Vec<f64>,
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
    /// The frame's IoU matrix (rows: gt, columns: tracker), sparse.
    pub similarity: Sparse<'a>,
}

/// A row-major matrix stored by rows (CSR): only positive entries, columns ascending per row.
#[derive(Debug, Clone, Copy)]
pub struct Sparse<'a> {
    /// Number of columns.
    pub cols: usize,
    /// End of each row's entries (the row count is its length).
    pub row_ends: &'a [u32],
    /// Column of each entry.
    pub col_idx: &'a [u32],
    /// Value of each entry.
    pub values: &'a [f64],
}

impl<'a> Sparse<'a> {
    /// Number of rows.
    pub fn rows(self) -> usize {
        self.row_ends.len()
    }

    /// Entry range of row `i`.
    pub fn row_range(self, i: usize) -> std::ops::Range<usize> {
        let start = if i == 0 { 0 } else { self.row_ends[i - 1] };
        start as usize..self.row_ends[i] as usize
    }

    /// Columns and values of row `i`.
    pub fn row(self, i: usize) -> (&'a [u32], &'a [f64]) {
        let r = self.row_range(i);
        (&self.col_idx[r.clone()], &self.values[r])
    }

    /// Entry `(i, j)`: its value, 0 where none is stored.
    pub fn get(self, i: usize, j: usize) -> f64 {
        let (cols, vals) = self.row(i);
        cols.binary_search(&(j as u32)).map_or(0.0, |k| vals[k])
    }

    /// All entries as `(row, col, value)`, row-major.
    pub fn entries(self) -> impl Iterator<Item = (usize, usize, f64)> + 'a {
        (0..self.rows()).flat_map(move |i| {
            self.row_range(i)
                .map(move |k| (i, self.col_idx[k] as usize, self.values[k]))
        })
    }

    /// The dense row-major matrix.
    pub fn to_dense(self) -> Vec<f64> {
        let mut out = Vec::new();
        self.fill_dense(&mut out);
        out
    }

    /// The dense row-major matrix, into `out` (cleared first; its allocation is reused).
    pub fn fill_dense(self, out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.rows() * self.cols, 0.0);
        for (i, j, v) in self.entries() {
            out[i * self.cols + j] = v;
        }
    }
}

impl SeqData {
    /// Builds data from already preprocessed frames: per frame the (contiguous, `0..n`) gt ids,
    /// tracker ids and their dense row-major IoU matrix. Errors on inconsistent sizes, ids repeated in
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
            data.push_dense_frame(&gt, &tr, &sim);
        }
        data.num_gt_ids = check_ids(name, &data, |f| f.gt_ids, "ground-truth")?;
        data.num_tracker_ids = check_ids(name, &data, |f| f.tracker_ids, "tracker")?;
        Ok(data)
    }

    /// Appends a frame given its dense row-major similarity (zeros dropped).
    fn push_dense_frame(&mut self, gt: &[u32], tr: &[u32], sim: &[f64]) {
        self.gt_ids.extend_from_slice(gt);
        self.tracker_ids.extend_from_slice(tr);
        let base = self.sim_vals.len();
        let nt = tr.len();
        for i in 0..gt.len() {
            let row = &sim[i * nt..(i + 1) * nt];
            for (j, &s) in row.iter().enumerate().filter(|(_, s)| **s > 0.0) {
                self.sim_cols.push(j as u32);
                self.sim_vals.push(s);
            }
            self.row_ends.push((self.sim_vals.len() - base) as u32);
        }
        self.end_frame(self.gt_ids.len(), self.tracker_ids.len());
    }

    /// Closes the frame whose entries were appended last, given the gt and tracker box counts
    /// so far.
    pub(super) fn end_frame(&mut self, gt: usize, tracker: usize) {
        self.num_timesteps += 1;
        self.offsets.push(Offsets {
            gt,
            tracker,
            sim: self.sim_vals.len(),
        });
    }

    /// Frame `t` (0-based), or `None` past the last frame.
    pub fn frame(&self, t: usize) -> Option<Frame<'_>> {
        let (a, b) = (*self.offsets.get(t)?, *self.offsets.get(t + 1)?);
        let tracker_ids = &self.tracker_ids[a.tracker..b.tracker];
        Some(Frame {
            gt_ids: &self.gt_ids[a.gt..b.gt],
            tracker_ids,
            similarity: Sparse {
                cols: tracker_ids.len(),
                row_ends: &self.row_ends[a.gt..b.gt],
                col_idx: &self.sim_cols[a.sim..b.sim],
                values: &self.sim_vals[a.sim..b.sim],
            },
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
