//! [`Backend`] for [`GpuBackend`]: host-side gathering, slot assignment and scattering
//! around the kernels of `shaders/` (math of Wojke 2017 DeepSORT, Bewley 2016 SORT and
//! Du 2023 StrongSORT, mirrored from the CPU reference).

use super::blocks::blocked;
use super::exec::{Params, bind, run};
use super::{GpuBackend, idx};
use crate::Result;
use crate::compute::{Backend, BoxPair, UpdateInput, check_ema};
use crate::motion::{Gate, TrackBatch};

impl Backend for GpuBackend {
    fn name(&self) -> String {
        self.ctx.info.name.clone()
    }

    fn predict(&mut self, tracks: &mut TrackBatch) -> Result<()> {
        self.predict_many(std::slice::from_mut(tracks))
    }

    fn predict_many(&mut self, batches: &mut [TrackBatch]) -> Result<()> {
        let largest = batches.iter().map(TrackBatch::len).max().unwrap_or(0);
        if let Some((ctx, k, states)) = self.resident(largest) {
            return Ok(states.predict(ctx, &k, batches)?);
        }
        for b in batches.iter_mut() {
            self.fetch_all(b)?;
        }
        Ok(self.predict_batches(batches)?)
    }

    fn predict_slots(&mut self, tracks: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        self.predict_slot_batches(std::slice::from_mut(tracks), &[slots.to_vec()])
    }

    fn fetch(&mut self, tracks: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        self.fetch_many(std::slice::from_mut(tracks), &[slots.to_vec()])
    }

    fn fetch_many(&mut self, batches: &mut [TrackBatch], slots: &[Vec<usize>]) -> Result<()> {
        crate::compute::check_inputs(batches.len(), slots.len())?;
        let slots: Vec<Vec<usize>> = batches
            .iter()
            .zip(slots)
            .map(|(b, s)| s.iter().copied().filter(|&x| x < b.len()).collect())
            .collect();
        if let Some(states) = self.states.as_mut() {
            states.fetch(&self.ctx, batches, &slots)?;
        }
        Ok(())
    }

    fn gates(
        &mut self,
        tracks: &mut TrackBatch,
        slots: &[usize],
        only_position: bool,
        out: &mut Vec<Option<Gate>>,
    ) -> Result<()> {
        let mut all = Vec::with_capacity(1);
        let one = std::slice::from_mut(tracks);
        self.gate_batches(one, &[slots.to_vec()], only_position, &mut all)?;
        *out = all.pop().unwrap_or_default();
        Ok(())
    }

    fn gates_many(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
        only_position: bool,
        out: &mut Vec<Vec<Option<Gate>>>,
    ) -> Result<()> {
        self.gate_batches(batches, slots, only_position, out)
    }

    fn update(
        &mut self,
        tracks: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()> {
        let one = [(matches, dets_tlwh, det_conf)];
        self.update_batches(std::slice::from_mut(tracks), &one)
    }

    fn update_many(
        &mut self,
        batches: &mut [TrackBatch],
        inputs: &[UpdateInput<'_>],
    ) -> Result<()> {
        self.update_batches(batches, inputs)
    }

    fn predict_slots_many(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
    ) -> Result<()> {
        self.predict_slot_batches(batches, slots)
    }

    fn iou_matrix(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let mut all = Vec::with_capacity(1);
        Backend::iou_many(self, &[(a_xyxy, b_xyxy)], plus_one, &mut all)?;
        *out = all.pop().unwrap_or_default();
        Ok(())
    }

    fn iou_many(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        let cap = self.rows_per_binding(4);
        let (na, nb) = pairs
            .iter()
            .fold((0, 0), |(x, y), (a, b)| (x + a.len(), y + b.len()));
        if na <= cap && nb <= cap {
            return Ok(self.iou_pairs(pairs, plus_one, out)?);
        }
        // Box sets beyond one binding: each pair on its own, in blocks of boxes.
        out.resize_with(pairs.len(), Vec::new);
        for (&(a, b), o) in pairs.iter().zip(out.iter_mut()) {
            blocked((a.len(), cap), (b.len(), cap), o, |r, c, part| {
                let mut one = Vec::with_capacity(1);
                self.iou_pairs(&[(&a[r], &b[c])], plus_one, &mut one)?;
                *part = one.pop().unwrap_or_default();
                Ok(())
            })?;
        }
        Ok(())
    }

    fn iou_pairs(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<(u32, u32, f32)>,
    ) -> Result<()> {
        let mut all = vec![std::mem::take(out)];
        self.iou_pairs_many(&[(a_xyxy, b_xyxy)], plus_one, &mut all)?;
        *out = all.pop().unwrap_or_default();
        Ok(())
    }

    fn iou_pairs_many(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<(u32, u32, f32)>>,
    ) -> Result<()> {
        if !self.host_pairs {
            match self.device_pairs(pairs, plus_one, out) {
                // Inputs beyond one binding, or a search longer than a device loop may run,
                // are searched on the host rather than refused (and counted).
                Err(crate::GpuError::Limits(_)) => self.ctx.traffic.fell_back(),
                r => return Ok(r?),
            }
        }
        out.clear();
        out.extend(
            pairs
                .iter()
                .map(|&(a, b)| crate::association::cost::iou_pairs(a, b, plus_one)),
        );
        Ok(())
    }

    fn take_transfer_counts(&mut self) -> Option<super::TransferCounts> {
        Some(self.ctx.traffic.take())
    }

    fn gating_matrix(
        &mut self,
        tracks: &TrackBatch,
        track_idx: &[usize],
        dets_tlwh: &[[f32; 4]],
        only_position: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        // Columns a binding holds for a workgroup's 64 output rows (the detections' 16 B
        // each are less).
        let cap = self.rows_per_binding(64);
        if dets_tlwh.len() <= cap {
            return self.gating_whole(tracks, track_idx, dets_tlwh, only_position, out);
        }
        // More detections than one binding holds: blocks of detection columns, each entry
        // computed as in one call.
        let (rows, cols) = (track_idx.len(), dets_tlwh.len());
        blocked((rows, usize::MAX), (cols, cap), out, |r, c, part| {
            self.gating_whole(tracks, &track_idx[r], &dets_tlwh[c], only_position, part)
        })
    }

    fn cosine_matrix(
        &mut self,
        a: &[f32],
        b: &[f32],
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        if dim == 0 {
            out.clear();
            return Ok(());
        }
        let (ra, rb) = (a.len() / dim, b.len() / dim);
        let cap = self.rows_per_binding(dim);
        if ra <= cap && rb <= cap {
            return self.cosine_whole(a, b, dim, out);
        }
        // Blocks of rows that each fit one binding; every entry is computed exactly as in
        // one call, so the result does not depend on the blocking.
        blocked((ra, cap), (rb, cap), out, |r, c, part| {
            let (a, b) = (
                &a[r.start * dim..r.end * dim],
                &b[c.start * dim..c.end * dim],
            );
            self.cosine_whole(a, b, dim, part)
        })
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
        if dim == 0 {
            out.clear();
            return Ok(());
        }
        let n_dets = dets.len() / dim;
        let n_bank = (bank.len() / dim).min(bank_owner.len());
        let cap = self.rows_per_binding(dim);
        if n_bank <= cap && n_dets <= cap {
            return self.min_bank_whole(dets, bank, bank_owner, n_tracks, dim, out);
        }
        // A bank (or detection set) larger than one binding: the minimum over each block of
        // bank rows, then the minimum over the blocks, in bank order (`<`, so NaN never wins,
        // as in one call).
        out.clear();
        out.resize(n_tracks * n_dets, f32::INFINITY);
        let mut part = Vec::new();
        for b0 in (0..n_bank).step_by(cap) {
            let b1 = (b0 + cap).min(n_bank);
            for d0 in (0..n_dets).step_by(cap) {
                let d1 = (d0 + cap).min(n_dets);
                self.min_bank_whole(
                    &dets[d0 * dim..d1 * dim],
                    &bank[b0 * dim..b1 * dim],
                    &bank_owner[b0..b1],
                    n_tracks,
                    dim,
                    &mut part,
                )?;
                let w = d1 - d0;
                for (t, row) in part.chunks_exact(w).enumerate() {
                    let at = t * n_dets + d0;
                    for (o, &v) in out[at..at + w].iter_mut().zip(row) {
                        if v < *o {
                            *o = v;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn l2_normalize(&mut self, rows: &mut [f32], dim: usize) -> Result<()> {
        if dim == 0 {
            return Ok(());
        }
        let n = rows.len() / dim;
        if n == 0 {
            return Ok(());
        }
        let data = &mut rows[..n * dim];
        self.up(0, data)?;
        let params = Params {
            dim: idx(dim)?,
            ..Default::default()
        };
        let binds = [bind(1, 0, dim as u64 * 4)];
        run(
            &self.ctx,
            &self.pipes.l2norm,
            &self.bufs,
            params,
            &binds,
            n as u64,
        )?;
        Ok(self.down(0, data)?)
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
        if dim == 0 || rows.is_empty() {
            return Ok(());
        }
        let mut g: Vec<f32> = rows
            .iter()
            .flat_map(|&r| gallery[r * dim..(r + 1) * dim].iter().copied())
            .collect();
        self.up(0, &g)?;
        self.up(1, &feats[..rows.len() * dim])?;
        let params = Params {
            dim: idx(dim)?,
            f0: alpha,
            ..Default::default()
        };
        let stride = dim as u64 * 4;
        let binds = [bind(1, 0, stride), bind(2, 1, stride)];
        run(
            &self.ctx,
            &self.pipes.ema,
            &self.bufs,
            params,
            &binds,
            rows.len() as u64,
        )?;
        self.down(0, &mut g)?;
        for (&r, src) in rows.iter().zip(g.chunks_exact(dim)) {
            gallery[r * dim..(r + 1) * dim].copy_from_slice(src);
        }
        Ok(())
    }
}
