//! [`Backend`] for [`GpuBackend`]: host-side gathering, slot assignment and scattering
//! around the kernels of `shaders/` (math of Wojke 2017 DeepSORT, Bewley 2016 SORT and
//! Du 2023 StrongSORT, mirrored from the CPU reference).

use super::exec::{Params, bind, run};
use super::{GpuBackend, idx, model_code};
use crate::Result;
use crate::compute::{Backend, BoxPair, check_ema, check_matches};
use crate::motion::TrackBatch;

impl Backend for GpuBackend {
    fn name(&self) -> String {
        self.ctx.info.name.clone()
    }

    fn predict(&mut self, tracks: &mut TrackBatch) -> Result<()> {
        Ok(self.predict_batches(std::slice::from_mut(tracks))?)
    }

    fn predict_many(&mut self, batches: &mut [TrackBatch]) -> Result<()> {
        Ok(self.predict_batches(batches)?)
    }

    fn update(
        &mut self,
        tracks: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()> {
        check_matches(tracks.len(), dets_tlwh.len(), matches)?;
        if matches.is_empty() {
            return Ok(());
        }
        let mut means: Vec<[f32; 8]> = matches.iter().map(|m| *tracks.mean(m.0)).collect();
        let mut covs: Vec<[f32; 64]> = matches.iter().map(|m| *tracks.cov(m.0)).collect();
        let model = *tracks.model();
        let meas: Vec<[f32; 4]> = matches
            .iter()
            .map(|m| model.measurement(dets_tlwh[m.1]))
            .collect();
        let conf: Vec<f32> = matches
            .iter()
            .map(|m| det_conf.get(m.1).copied().unwrap_or(0.0))
            .collect();
        let (flag, wp, _, nsa) = model_code(tracks.model());
        self.up(0, &meas)?;
        self.up(1, &conf)?;
        self.up(2, &means)?;
        self.up(3, &covs)?;
        let params = Params {
            flag,
            cols: u32::from(nsa),
            f0: wp,
            ..Default::default()
        };
        let binds = [
            bind(1, 0, 16),
            bind(2, 1, 4),
            bind(3, 2, 32),
            bind(4, 3, 256),
        ];
        run(
            &self.ctx,
            &self.pipes.update,
            &self.bufs,
            params,
            &binds,
            matches.len() as u64,
        )?;
        self.down(2, &mut means)?;
        self.down(3, &mut covs)?;
        for ((&(t, _), m), c) in matches.iter().zip(&means).zip(&covs) {
            *tracks.mean_mut(t) = *m;
            *tracks.cov_mut(t) = *c;
        }
        Ok(())
    }

    fn iou_matrix(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let mut all = Vec::with_capacity(1);
        self.iou_pairs(&[(a_xyxy, b_xyxy)], plus_one, &mut all)?;
        *out = all.pop().unwrap_or_default();
        Ok(())
    }

    fn iou_many(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        Ok(self.iou_pairs(pairs, plus_one, out)?)
    }

    fn gating_matrix(
        &mut self,
        tracks: &TrackBatch,
        track_idx: &[usize],
        dets_tlwh: &[[f32; 4]],
        only_position: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let valid = |i: usize| i < tracks.len();
        let means: Vec<[f32; 8]> = track_idx
            .iter()
            .map(|&i| if valid(i) { *tracks.mean(i) } else { [0.0; 8] })
            .collect();
        let covs: Vec<[f32; 64]> = track_idx
            .iter()
            .map(|&i| if valid(i) { *tracks.cov(i) } else { [0.0; 64] })
            .collect();
        let (model, wp, _, _) = model_code(tracks.model());
        let cols = dets_tlwh.len();
        self.up(0, &means)?;
        self.up(1, &covs)?;
        let meas: Vec<[f32; 4]> = dets_tlwh
            .iter()
            .map(|d| tracks.model().measurement(*d))
            .collect();
        self.up(2, &meas)?;
        let params = Params {
            cols: idx(cols)?,
            flag: model | (u32::from(only_position) << 1),
            f0: wp,
            ..Default::default()
        };
        // One thread per track row: means, covariances and output rows are chunked.
        let rows = track_idx.len();
        out.clear();
        out.resize(rows * cols, 0.0);
        if rows * cols == 0 {
            return Ok(());
        }
        self.bufs.output(&self.ctx, 3, (rows * cols) as u64 * 4)?;
        let row_bytes = cols as u64 * 4;
        let binds = [
            bind(1, 0, 32),
            bind(2, 1, 256),
            bind(3, 2, 0),
            bind(4, 3, row_bytes),
        ];
        run(
            &self.ctx,
            &self.pipes.gating,
            &self.bufs,
            params,
            &binds,
            rows as u64,
        )?;
        self.down(3, out)?;
        for (r, &i) in track_idx.iter().enumerate() {
            if !valid(i) {
                out[r * cols..(r + 1) * cols].fill(f32::INFINITY);
            }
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
        if dim == 0 {
            out.clear();
            return Ok(());
        }
        let (ra, rb) = (a.len() / dim, b.len() / dim);
        self.up(0, &a[..ra * dim])?;
        self.up(1, &b[..rb * dim])?;
        let params = Params {
            cols: idx(rb)?,
            dim: idx(dim)?,
            ..Default::default()
        };
        Ok(self.matrix(
            |p| &p.cosine,
            params,
            &[(1, 0), (2, 1)],
            (3, 2),
            ra * rb,
            out,
        )?)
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
        // CSR of bank rows per track, each track's rows in bank order.
        let mut offsets = vec![0u32; n_tracks + 1];
        for &o in &bank_owner[..n_bank] {
            if let Some(c) = offsets
                .get_mut(o as usize + 1)
                .filter(|_| (o as usize) < n_tracks)
            {
                *c += 1;
            }
        }
        for t in 0..n_tracks {
            offsets[t + 1] += offsets[t];
        }
        let mut fill = offsets.clone();
        let mut rows = vec![0u32; offsets[n_tracks] as usize];
        for (r, &o) in bank_owner[..n_bank].iter().enumerate() {
            if let Some(f) = fill.get_mut(o as usize).filter(|_| (o as usize) < n_tracks) {
                rows[*f as usize] = idx(r)?;
                *f += 1;
            }
        }
        self.up(0, &bank[..n_bank * dim])?;
        self.up(1, &dets[..n_dets * dim])?;
        self.up(3, &offsets)?;
        self.up(4, &rows)?;
        let params = Params {
            cols: idx(n_dets)?,
            dim: idx(dim)?,
            ..Default::default()
        };
        let inputs = [(1, 0), (2, 1), (4, 3), (5, 4)];
        let items = n_tracks * n_dets;
        Ok(self.matrix(|p| &p.min_bank, params, &inputs, (3, 2), items, out)?)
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
