//! CPU reference backend: [`Backend`] over the existing CPU functions of
//! [`crate::motion`] (Kalman filters of Wojke 2017 DeepSORT / Bewley 2016 SORT),
//! [`crate::geometry::iou_matrix`] and [`crate::association`], plus the two reference
//! kernels that have no other home yet: DeepSORT's nearest-neighbour cosine distance over a
//! per-track feature bank and StrongSORT's (Du 2023) EMA gallery update.

use super::{Backend, check_distinct, check_ema, check_matches};
use crate::Result;
use crate::association::cost::{cosine_distance, dot, ema_blend, l2_normalize};
use crate::geometry::iou_matrix;
use crate::motion::TrackBatch;

/// The reference backend; stateless.
#[derive(Clone, Copy, Debug, Default)]
pub struct CpuBackend;

/// DeepSORT `_nn_cosine_distance`: `out[t * n_dets + j] = min_r (1 - bank_r . det_j)` over
/// bank rows owned by track `t`, in bank order (`f32::INFINITY` without rows; NaN
/// distances never win). Owners `>= n_tracks` are ignored.
pub fn cosine_min_bank(
    dets: &[f32],
    bank: &[f32],
    bank_owner: &[u32],
    n_tracks: usize,
    dim: usize,
) -> Vec<f32> {
    if dim == 0 {
        return Vec::new();
    }
    let n_dets = dets.len() / dim;
    let mut out = vec![f32::INFINITY; n_tracks * n_dets];
    for (row, &owner) in bank.chunks_exact(dim).zip(bank_owner) {
        let t = owner as usize;
        if t >= n_tracks {
            continue;
        }
        let outs = &mut out[t * n_dets..(t + 1) * n_dets];
        for (o, det) in outs.iter_mut().zip(dets.chunks_exact(dim)) {
            let v = 1.0 - dot(row, det);
            if v < *o {
                *o = v;
            }
        }
    }
    out
}

/// StrongSORT EMA: gallery row `rows[k]` becomes `alpha * g + (1 - alpha) * feats[k]`
/// and is then L2-normalised ([`l2_normalize`]). Rows beyond the gallery, or without a
/// feature row, are skipped; validate with the backend methods for typed errors.
pub fn ema_update(gallery: &mut [f32], rows: &[usize], feats: &[f32], dim: usize, alpha: f32) {
    if dim == 0 {
        return;
    }
    for (&r, f) in rows.iter().zip(feats.chunks_exact(dim)) {
        if let Some(g) = gallery.get_mut(r * dim..(r + 1) * dim) {
            ema_blend(g, f, alpha);
        }
    }
}

/// The CPU reference keeps no appearance rows (the trackers keep their galleries).
impl super::RowBackend for CpuBackend {}

impl Backend for CpuBackend {
    fn name(&self) -> String {
        "cpu".to_string()
    }

    fn predict(&mut self, tracks: &mut TrackBatch) -> Result<()> {
        tracks.predict_all();
        Ok(())
    }

    fn predict_slots(&mut self, tracks: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        check_distinct(slots.iter().copied(), tracks.len(), "track")?;
        tracks.predict_slots(slots);
        Ok(())
    }

    fn update(
        &mut self,
        tracks: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()> {
        check_matches(tracks.len(), dets_tlwh.len(), matches)?;
        tracks.update_many(matches, dets_tlwh, det_conf);
        Ok(())
    }

    fn iou_matrix(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        *out = iou_matrix(a_xyxy, b_xyxy, plus_one);
        Ok(())
    }

    fn gating_matrix(
        &mut self,
        tracks: &TrackBatch,
        track_idx: &[usize],
        dets_tlwh: &[[f32; 4]],
        only_position: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        out.clear();
        for &i in track_idx {
            out.extend(tracks.gating_distance(i, dets_tlwh, only_position));
        }
        Ok(())
    }

    fn cosine_matrix(
        &mut self,
        a: &[f32],
        b: &[f32],
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        *out = cosine_distance(a, b, dim);
        Ok(())
    }

    fn cosine_min_bank(
        &mut self,
        dets: &[f32],
        bank: &[f32],
        bank_owner: &[u32],
        n_tracks: usize,
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        *out = cosine_min_bank(dets, bank, bank_owner, n_tracks, dim);
        Ok(())
    }

    fn l2_normalize(&mut self, rows: &mut [f32], dim: usize) -> Result<()> {
        l2_normalize(rows, dim);
        Ok(())
    }

    fn ema_update(
        &mut self,
        gallery: &mut [f32],
        rows: &[usize],
        feats: &[f32],
        dim: usize,
        alpha: f32,
    ) -> Result<()> {
        check_ema(gallery.len(), rows, feats.len(), dim)?;
        ema_update(gallery, rows, feats, dim, alpha);
        Ok(())
    }
}
