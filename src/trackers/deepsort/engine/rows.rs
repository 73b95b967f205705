//! The appearance galleries on the compute backend ([`crate::compute::rows`]): on a backend
//! that keeps appearance rows (the device-resident GPU backend) every track's gallery lives
//! there, StrongSORT's EMA embedding as a row of its own and DeepSORT's bank of its last
//! `budget` embeddings as a span of `budget` rows written as a ring, so that a frame uploads
//! its detections' embeddings once, reads back only its candidate pairs' cosine distances
//! (the smallest over the bank's filled rows) and writes the matched detections into their
//! rows on the device. The placement is chosen whenever the tracker holds no track (at the
//! start and after a reset): rows on the backend for an EMA gallery or a bounded bank on such
//! a backend unless the association is forced dense. The streams of a `StreamGroup` meet for
//! their row calls too, one submission (and for the costs one round trip) for all. The tracks
//! are the same either way: the kernels repeat the host's arithmetic (`shaders/rows.wgsl`,
//! bit-equal on lavapipe).

use super::{Engine, NO_ROW, Track};
use crate::Result;
use crate::appearance::GalleryKind;
use crate::compute::{RowCosts, RowKey, RowPair, RowSpan, SharedBackend};
use crate::trackers::AssociationMode;

/// Banks above this budget stay on the host (a span must fit one device buffer).
const MAX_DEVICE_BANK: usize = 1024;

/// A tracker's rows on the backend: their key (one span a track: 1 row for an EMA
/// embedding, `budget` for a bank), the gallery kind, the span ids free for reuse and the
/// rows' embedding length (0: none yet).
#[derive(Debug)]
pub(in crate::trackers::deepsort) struct DeviceRows {
    key: RowKey,
    kind: GalleryKind,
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
        Self::new(self.kind)
    }
}

/// The span a gallery of `kind` takes on the backend, when it can go there.
fn span_of(kind: GalleryKind) -> Option<usize> {
    match kind {
        GalleryKind::Ema { .. } => Some(1),
        GalleryKind::Bank { budget: Some(b) } if b <= MAX_DEVICE_BANK => Some(b.max(1)),
        GalleryKind::Bank { .. } => None,
    }
}

impl DeviceRows {
    fn new(kind: GalleryKind) -> Self {
        Self {
            key: RowKey::banks(span_of(kind).unwrap_or(1)),
            kind,
            free: Vec::new(),
            next: 0,
            dim: 0,
        }
    }

    /// Rows per track.
    pub fn span(&self) -> usize {
        self.key.span()
    }

    /// The first row of a new track's span (a freed one first, else a new one).
    fn take(&mut self) -> u32 {
        let id = self.free.pop().unwrap_or_else(|| {
            self.next += 1;
            self.next - 1
        });
        id.saturating_mul(self.span() as u32)
    }

    /// The embeddings a track's span holds (its ring's filled rows).
    pub fn filled(&self, t: &Track) -> u32 {
        t.written.min(self.span() as u32)
    }

    /// A track's query `(first row, rows)`, `None` without a row.
    pub fn query(&self, t: &Track) -> Option<(u32, u32)> {
        (t.row != NO_ROW).then(|| (t.row, self.filled(t)))
    }

    /// The cosine distances of the span queries `(first row, rows, detection)` (the
    /// smallest over each bank's rows; an EMA embedding's span is its one row, so it goes as
    /// a plain pair) in their order; returns how many queries there were.
    pub fn costs(
        &self,
        backend: &SharedBackend,
        queries: impl Iterator<Item = RowSpan>,
        out: &mut Vec<f32>,
    ) -> Result<usize> {
        if matches!(self.kind, GalleryKind::Ema { .. }) {
            let pairs: Vec<RowPair> = queries.map(|(r, _, d)| (r, d)).collect();
            backend.rows_costs(&self.key, RowCosts::Pairs(&pairs), out)?;
            return Ok(pairs.len());
        }
        let spans: Vec<RowSpan> = queries.collect();
        backend.rows_costs(&self.key, RowCosts::Spans(&spans), out)?;
        Ok(spans.len())
    }

    /// The appearance cost of a track without a row (of this embedding length): `1 - 0` for
    /// an EMA embedding counted as zeros, none for an empty bank.
    pub fn missing(&self) -> f32 {
        match self.kind {
            GalleryKind::Ema { .. } => 1.0,
            GalleryKind::Bank { .. } => f32::INFINITY,
        }
    }

    /// Frees the span of a removed track (if it has one).
    pub fn release(&mut self, row: u32) {
        if row != NO_ROW {
            self.free.push(row / self.span() as u32);
        }
    }
}

impl Engine {
    /// At a frame with no tracks, chooses where the galleries live from now on (see the
    /// module docs).
    pub(super) fn place_rows(&mut self) -> Result<()> {
        if !self.tracks.is_empty() {
            return Ok(());
        }
        let kind = self.params.gallery;
        let on = span_of(kind).is_some()
            && self.mode != AssociationMode::Dense
            && self.backend.call(|b| Ok(b.device_rows()))?;
        match (on, self.rows.is_some()) {
            (true, false) => self.rows = Some(DeviceRows::new(kind)),
            (false, true) => self.rows = None,
            _ => {}
        }
        Ok(())
    }

    /// Gives the backend the frame's input embeddings and the order the kept detections
    /// take them in (gathered and normalised there). Embeddings of a new length start the
    /// rows afresh, as the host's galleries do: a track's row of the old length counts as
    /// none ([`NO_ROW`]) until its next match starts a new one.
    pub(super) fn rows_frame(&mut self, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        let Some(r) = self.rows.as_mut() else {
            return Ok(());
        };
        if !order.is_empty() && dim != r.dim {
            if r.dim != 0 {
                *r = DeviceRows::new(r.kind);
                self.tracks.iter_mut().for_each(|t| t.row = NO_ROW);
            }
            r.dim = dim;
        }
        self.backend.rows_frame(&r.key, feats, dim, order)
    }

    /// Writes the matched detections into their tracks' rows (blended into the EMA
    /// embedding, or into the bank's next ring row; a track without a row starts a new span
    /// from its detection) and gives each unmatched detection a new span (its track's),
    /// returned in the order of `unmatched`.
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
        let (span, ema) = (r.span() as u32, matches!(r.kind, GalleryKind::Ema { .. }));
        for &(k, d) in matches {
            let t = &mut self.tracks[k];
            if t.row == NO_ROW {
                t.row = r.take();
                t.written = 0;
            }
            match (ema, t.written) {
                (true, w) if w > 0 => blend.push((t.row, det(d))),
                (_, w) => init.push((t.row + w % span, det(d))),
            }
            t.written = t.written.saturating_add(1);
        }
        let new: Vec<u32> = unmatched.iter().map(|_| r.take()).collect();
        init.extend(new.iter().zip(unmatched).map(|(&row, &d)| (row, det(d))));
        let alpha = match r.kind {
            GalleryKind::Ema { alpha } => alpha,
            GalleryKind::Bank { .. } => 0.0,
        };
        self.backend.rows_update(&r.key, (&blend, &init), alpha)?;
        Ok(new)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_banks_and_ema_embeddings_go_to_the_device_with_their_spans() {
        let bank = |budget| GalleryKind::Bank { budget };
        assert_eq!(span_of(GalleryKind::Ema { alpha: 0.9 }), Some(1));
        assert_eq!(span_of(bank(Some(100))), Some(100));
        assert_eq!(
            span_of(bank(Some(0))),
            Some(1),
            "a budget of 0 keeps one, as the host"
        );
        assert_eq!(span_of(bank(Some(MAX_DEVICE_BANK))), Some(MAX_DEVICE_BANK));
        assert_eq!(span_of(bank(Some(MAX_DEVICE_BANK + 1))), None);
        assert_eq!(
            span_of(bank(None)),
            None,
            "unbounded banks stay on the host"
        );
    }

    #[test]
    fn freed_spans_are_taken_again_before_new_ones() {
        let mut r = DeviceRows::new(GalleryKind::Bank { budget: Some(4) });
        assert_eq!(r.span(), 4);
        let (a, b) = (r.take(), r.take());
        assert_eq!((a, b), (0, 4), "spans start at multiples of the budget");
        r.release(a);
        r.release(NO_ROW);
        assert_eq!(r.take(), 0, "a removed track's span is reused");
        assert_eq!(r.take(), 8, "no row released: nothing else to reuse");
        let mut ema = DeviceRows::new(GalleryKind::Ema { alpha: 0.9 });
        let rows: Vec<u32> = (0..3).map(|_| ema.take()).collect();
        assert_eq!(rows, [0, 1, 2]);
        ema.release(1);
        assert_eq!(ema.take(), 1);
    }
}
