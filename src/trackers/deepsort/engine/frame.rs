//! The detection side of a DeepSORT-family frame: the detections the official app passes to
//! its tracker (score and height filters, in its non-maximum suppression order) with their
//! embeddings L2-normalised, the galleries' update with the matched embeddings (appended to
//! DeepSORT's bank, or blended into StrongSORT's EMA embedding), the new tracks started from
//! the unmatched detections, and the deleted tracks dropped. On the sparse path the
//! appearance costs are computed on the host, so the normalisation and the EMA run there too,
//! row by row into each gallery (a crowd's galleries over the cores); with the galleries on the
//! backend (`super::rows`) the embeddings go there as they came and the host keeps none.

use super::super::appearance::{ema_row, rows};
use super::super::nms::nms_order;
use super::{Engine, FrameDets, NO_ROW, Track};
use crate::appearance::{Gallery, GalleryKind};
use crate::association::cost::l2_normalize;
use crate::association::sparse::StageCost;
use crate::compute::{Backend, CpuBackend};
use crate::trackers::FrameInput;
use crate::trackers::lifecycle::{Lifecycle, TrackState};
use crate::{Error, Result};

/// Matched tracks below which the sparse path's gallery updates stay on the calling thread.
const PARALLEL_MIN_MATCHES: usize = 512;

/// Detections below which their embeddings are gathered (and normalised) on the calling
/// thread.
const PARALLEL_MIN_ROWS: usize = 2048;

impl Engine {
    /// Checks the frame and keeps the detections the official app passes to its tracker.
    pub(super) fn select(&mut self, input: &FrameInput<'_>) -> Result<FrameDets> {
        let d = &input.detections;
        d.validate(input.frame)?;
        let dim = d.embedding_dim;
        let emb = match d.embeddings {
            Some(e) if dim > 0 && e.len() == d.len() * dim => e,
            _ if d.is_empty() => &[],
            _ => {
                return Err(Error::Invalid(format!(
                    "frame {}: appearance trackers need one embedding per detection \
                     ({} detections, embedding dim {dim})",
                    input.frame,
                    d.len()
                )));
            }
        };
        let p = &self.params;
        let kept: Vec<usize> = (0..d.len())
            .filter(|&i| d.scores[i] >= p.min_confidence && d.tlwh[i][3] >= p.min_detection_height)
            .collect();
        let boxes: Vec<[f32; 4]> = kept.iter().map(|&i| d.tlwh[i]).collect();
        let scores: Vec<f32> = kept.iter().map(|&i| d.scores[i]).collect();
        let order = nms_order(&boxes, &scores, p.nms_max_overlap);
        let mut features = std::mem::take(&mut self.scratch[0]);
        // Rows on the backend need the sparse path (the dense one reads host galleries); the
        // embeddings go up as they came, gathered into this order and normalised there, and
        // the host keeps none.
        let sparse = self.rows.is_some()
            || self
                .mode
                .sparse(self.tracks.len(), order.len(), StageCost::Gated);
        if self.rows.is_some() {
            features.clear();
            let taken: Vec<u32> = order.iter().map(|&o| kept[o] as u32).collect();
            self.rows_frame(emb, dim, &taken)?;
        } else {
            let taken: Vec<usize> = order.iter().map(|&o| kept[o]).collect();
            self.gather_normalised(emb, dim, &taken, sparse, &mut features)?;
        }
        Ok(FrameDets {
            tlwh: order.iter().map(|&o| boxes[o]).collect(),
            scores: order.iter().map(|&o| scores[o]).collect(),
            features,
            dim,
            sparse,
        })
    }

    /// `f` on the backend, or on the CPU reference for a frame on the sparse path (see
    /// [`FrameDets`]).
    fn appearance_call(
        &self,
        sparse: bool,
        mut f: impl FnMut(&mut dyn Backend) -> Result<()>,
    ) -> Result<()> {
        if sparse {
            f(&mut CpuBackend)
        } else {
            self.backend.call(f)
        }
    }

    /// The embeddings of detections `ds`, L2-normalised again as each gallery stores them
    /// (the official `Track` normalises every feature it keeps).
    pub(super) fn gathered(
        &self,
        dets: &FrameDets,
        ds: &[usize],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.gather_normalised(&dets.features, dets.dim, ds, dets.sparse, out)
    }

    /// `out` = the `dim`-long rows `taken` of `src`, L2-normalised: on the host on the sparse
    /// path (as the CPU backend does, over the cores in chunks of rows), else by the backend.
    fn gather_normalised(
        &self,
        src: &[f32],
        dim: usize,
        taken: &[usize],
        sparse: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        // Every row is written below: the buffer keeps earlier values instead of being zeroed.
        out.resize(taken.len() * dim, 0.0);
        crate::parallel::for_each_rows_mut(out, dim, PARALLEL_MIN_ROWS, |first, chunk| {
            // `dim` is 0 only when there is no row.
            for (row, &t) in chunk.chunks_exact_mut(dim.max(1)).zip(&taken[first..]) {
                row.copy_from_slice(&src[t * dim..(t + 1) * dim]);
            }
            if sparse {
                l2_normalize(chunk, dim);
            }
        });
        if sparse {
            Ok(())
        } else {
            self.backend.call(|b| b.l2_normalize(out, dim))
        }
    }

    /// Starts a tentative track per unmatched detection `unmatched[i]`, with the backend's row
    /// `new_rows[i]` when the rows are there, else a gallery of its embedding (normalised
    /// again).
    pub(super) fn start_tracks(
        &mut self,
        dets: &FrameDets,
        unmatched: &[usize],
        new_rows: &[u32],
    ) -> Result<()> {
        let mut new_feats = std::mem::take(&mut self.scratch[1]);
        if self.rows.is_none() {
            self.gathered(dets, unmatched, &mut new_feats)?;
        }
        let (frame, kind) = (self.frame, self.params.gallery);
        let mut feats = rows(&new_feats, dets.dim);
        for (i, &d) in unmatched.iter().enumerate() {
            let slot = self.batch.push(dets.tlwh[d]);
            let (gallery, row) = match new_rows.get(i) {
                Some(&row) => (Gallery::from_normalized(kind, Vec::new()), row),
                None => {
                    let f = feats.next().unwrap_or_default().to_vec();
                    (Gallery::from_normalized(kind, f), NO_ROW)
                }
            };
            self.tracks.push(Track {
                id: self.next_id,
                slot,
                life: Lifecycle::new(frame, false),
                score: dets.scores[d],
                gallery,
                row,
                written: u32::from(row != NO_ROW),
            });
            self.next_id += 1;
        }
        self.scratch[1] = new_feats;
        Ok(())
    }

    /// Adds the matched detections' embeddings to their tracks' galleries: appended to the
    /// bank, or blended into the EMA embedding by the backend's EMA kernel.
    pub(super) fn update_galleries(
        &mut self,
        dets: &FrameDets,
        matches: &[(usize, usize)],
    ) -> Result<()> {
        let [_, mut feats, mut g] = std::mem::take(&mut self.scratch);
        let result = self.update_galleries_with(dets, matches, &mut feats, &mut g);
        self.scratch[1] = feats;
        self.scratch[2] = g;
        result
    }

    fn update_galleries_with(
        &mut self,
        dets: &FrameDets,
        matches: &[(usize, usize)],
        feats: &mut Vec<f32>,
        g: &mut Vec<f32>,
    ) -> Result<()> {
        let dim = dets.dim;
        if self.rows.is_some() {
            // Blended on the backend, with the new tracks' rows (`Engine::rows_update`).
            return Ok(());
        }
        if dets.sparse {
            // On the host each matched row is normalised again and goes into its gallery in
            // place (the same arithmetic as the batched calls below, without their copies);
            // a crowd's over the cores in chunks of tracks (each gallery changes by its own
            // row alone).
            let row = |d: usize| &dets.features[d * dim..(d + 1) * dim];
            g.clear();
            g.resize(dim, 0.0);
            if matches.len() < PARALLEL_MIN_MATCHES {
                for &(k, d) in matches {
                    push_row(&mut self.tracks[k], row(d), g);
                }
                return Ok(());
            }
            let mut det_of = vec![usize::MAX; self.tracks.len()];
            for &(k, d) in matches {
                det_of[k] = d;
            }
            let mut matched: Vec<(&mut Track, usize)> = self
                .tracks
                .iter_mut()
                .zip(det_of)
                .filter(|m| m.1 != usize::MAX)
                .collect();
            crate::parallel::for_each_chunk_mut(&mut matched, PARALLEL_MIN_MATCHES, |_, chunk| {
                let mut g = vec![0.0; dim];
                for (t, d) in chunk {
                    push_row(t, row(*d), &mut g);
                }
            });
            return Ok(());
        }
        let ds: Vec<usize> = matches.iter().map(|m| m.1).collect();
        self.gathered(dets, &ds, feats)?;
        match self.params.gallery {
            GalleryKind::Bank { .. } => {
                for (&(k, _), f) in matches.iter().zip(rows(feats, dim)) {
                    self.tracks[k].gallery.push_normalized(f.to_vec());
                }
            }
            kind @ GalleryKind::Ema { alpha } => {
                g.clear();
                for &(k, _) in matches {
                    match ema_row(&self.tracks[k].gallery, dim) {
                        Some(e) => g.extend_from_slice(e),
                        None => g.resize(g.len() + dim, 0.0),
                    }
                }
                let idx: Vec<usize> = (0..matches.len()).collect();
                self.appearance_call(dets.sparse, |b| b.ema_update(g, &idx, feats, dim, alpha))?;
                for (&(k, _), e) in matches.iter().zip(rows(g, dim)) {
                    self.tracks[k].gallery.set_single(kind, e);
                }
            }
        }
        Ok(())
    }

    /// Drops deleted tracks, keeping the order of the others and their Kalman slots in sync
    /// (a removed slot is filled by the batch's last one, as `swap_remove` does).
    pub(super) fn remove_deleted(&mut self) {
        let mut owner: Vec<usize> = vec![usize::MAX; self.batch.len()];
        for (k, t) in self.tracks.iter().enumerate() {
            owner[t.slot] = k;
        }
        for k in 0..self.tracks.len() {
            if self.tracks[k].life.state() != TrackState::Removed {
                continue;
            }
            let (slot, last) = (self.tracks[k].slot, self.batch.len() - 1);
            self.batch.swap_remove(slot);
            self.tracks[k].slot = usize::MAX;
            if let Some(rows) = self.rows.as_mut() {
                rows.release(self.tracks[k].row);
            }
            if slot != last {
                // Every slot below the batch's length has an owner: the last one moved.
                let moved = owner[last];
                self.tracks[moved].slot = slot;
                owner[slot] = moved;
            }
            owner[last] = usize::MAX;
        }
        self.tracks
            .retain(|t| t.life.state() != TrackState::Removed);
    }
}

/// Normalises `feat` (through the scratch `g`, as long) and adds it to `track`'s gallery.
fn push_row(track: &mut Track, feat: &[f32], g: &mut [f32]) {
    g.copy_from_slice(feat);
    l2_normalize(g, g.len());
    track.gallery.push_normalized_row(g);
}
