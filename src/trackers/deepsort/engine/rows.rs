//! StrongSORT's EMA embeddings on the compute backend ([`crate::compute::rows`]): on a
//! backend that keeps appearance rows (the device-resident GPU backend) every track's EMA
//! embedding lives there at a row id of its own, so that a frame uploads its detections'
//! embeddings once, reads back only its candidate pairs' cosine distances and blends the
//! matched detections into their rows on the device. The placement is chosen whenever the
//! tracker holds no track (at the start and after a reset): rows on the backend for an EMA
//! gallery on such a backend unless the association is forced dense or the tracker is a stream
//! of a `StreamGroup` (whose other calls meet in one round trip for all streams; the row calls
//! are not batched yet); DeepSORT's banks stay on the host. The tracks are the same either way: the kernels repeat the host's arithmetic
//! (`shaders/rows.wgsl`, bit-equal on lavapipe).

use super::{Engine, NO_ROW};
use crate::Result;
use crate::appearance::GalleryKind;
use crate::compute::{RowKey, RowPair, SharedBackend};
use crate::trackers::AssociationMode;

/// A tracker's rows on the backend: their key, the EMA weight, the row ids free for reuse and
/// the rows' embedding length (0: none yet).
#[derive(Debug)]
pub(in crate::trackers::deepsort) struct DeviceRows {
    key: RowKey,
    alpha: f32,
    free: Vec<u32>,
    next: u32,
    dim: usize,
}

impl Clone for DeviceRows {
    /// Rows of a key of its own: the backend's rows cannot be copied, so a tracker is cloned
    /// with them only while it holds no track.
    fn clone(&self) -> Self {
        debug_assert!(
            self.free.len() == self.next as usize,
            "cloning a tracker whose appearance rows are on the device"
        );
        Self::new(self.alpha)
    }
}

impl DeviceRows {
    fn new(alpha: f32) -> Self {
        Self {
            key: RowKey::new(),
            alpha,
            free: Vec::new(),
            next: 0,
            dim: 0,
        }
    }

    /// A row id for a new track (a freed one first, else a new one).
    fn take(&mut self) -> u32 {
        self.free.pop().unwrap_or_else(|| {
            self.next += 1;
            self.next - 1
        })
    }

    /// The cosine distances of `(row, detection)` pairs, from the rows on `backend`.
    pub fn costs(
        &self,
        backend: &SharedBackend,
        pairs: &[RowPair],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        backend.call(|b| b.rows_costs(&self.key, pairs, out))
    }

    /// Frees the row of a removed track (if it has one).
    pub fn release(&mut self, row: u32) {
        if row != NO_ROW {
            self.free.push(row);
        }
    }
}

impl Engine {
    /// At a frame with no tracks, chooses where the EMA embeddings live from now on (see the
    /// module docs).
    pub(super) fn place_rows(&mut self) -> Result<()> {
        if !self.tracks.is_empty() {
            return Ok(());
        }
        let GalleryKind::Ema { alpha } = self.params.gallery else {
            self.rows = None;
            return Ok(());
        };
        // In a stream group each stream's row calls would be a round trip of its own (they are
        // not batched at the rendezvous), more than the host's costs at a camera's crowd size.
        let on = self.mode != AssociationMode::Dense
            && !self.backend.is_grouped()
            && self.backend.call(|b| Ok(b.device_rows()))?;
        match (on, self.rows.is_some()) {
            (true, false) => self.rows = Some(DeviceRows::new(alpha)),
            (false, true) => self.rows = None,
            _ => {}
        }
        Ok(())
    }

    /// Gives the backend the frame's input embeddings and the order the kept detections
    /// take them in (gathered and normalised there). Embeddings of a new length start the
    /// rows afresh, as the host's galleries do: a track's row of the old length counts as
    /// none ([`NO_ROW`]: cost 1) until its next match starts a new one.
    pub(super) fn rows_frame(&mut self, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        let Some(r) = self.rows.as_mut() else {
            return Ok(());
        };
        if !order.is_empty() && dim != r.dim {
            if r.dim != 0 {
                *r = DeviceRows::new(r.alpha);
                self.tracks.iter_mut().for_each(|t| t.row = NO_ROW);
            }
            r.dim = dim;
        }
        let key = &r.key;
        self.backend.call(|b| b.rows_frame(key, feats, dim, order))
    }

    /// Blends the matched detections into their tracks' rows (a track without one starts a
    /// new row from its detection) and gives each unmatched detection a new row (its
    /// track's), returned in the order of `unmatched`.
    pub(super) fn rows_update(
        &mut self,
        matches: &[(usize, usize)],
        unmatched: &[usize],
    ) -> Result<Vec<u32>> {
        let Some(r) = self.rows.as_mut() else {
            return Ok(Vec::new());
        };
        // A detection index beyond u32 becomes one the backend reports as out of range.
        let det = |d: usize| u32::try_from(d).unwrap_or(u32::MAX);
        let (mut blend, mut init) = (Vec::new(), Vec::new());
        for &(k, d) in matches {
            let t = &mut self.tracks[k];
            if t.row == NO_ROW {
                t.row = r.take();
                init.push((t.row, det(d)));
            } else {
                blend.push((t.row, det(d)));
            }
        }
        let new: Vec<u32> = unmatched.iter().map(|_| r.take()).collect();
        init.extend(new.iter().zip(unmatched).map(|(&row, &d)| (row, det(d))));
        let (key, alpha) = (&r.key, r.alpha);
        self.backend
            .call(|b| b.rows_update(key, &blend, &init, alpha))?;
        Ok(new)
    }
}
