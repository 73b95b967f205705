//! The whole-input cosine kernels of [`GpuBackend`] (`shaders/cosine.wgsl`: DeepSORT's
//! cosine distance and nearest-neighbour distance over a feature bank, Wojke 2017) and the
//! row-block size that [`Backend`](crate::compute::Backend)'s methods split larger inputs into.

use super::exec::Params;
use super::{GpuBackend, idx};
use crate::Result;

impl GpuBackend {
    /// Rows of `dim` floats that fit one storage binding (at least 1).
    pub(super) fn rows_per_binding(&self, dim: usize) -> usize {
        let max = self.ctx.limits.max_storage_buffer_binding_size;
        usize::try_from(max / (dim as u64 * 4).max(1))
            .unwrap_or(usize::MAX)
            .max(1)
    }

    /// [`Backend::cosine_matrix`](crate::compute::Backend::cosine_matrix) with both inputs bound whole (`dim > 0`, checked by the
    /// caller).
    pub(super) fn cosine_whole(
        &mut self,
        a: &[f32],
        b: &[f32],
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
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

    /// [`Backend::cosine_min_bank`](crate::compute::Backend::cosine_min_bank) with every input bound whole (`dim > 0`, checked by the
    /// caller).
    pub(super) fn min_bank_whole(
        &mut self,
        dets: &[f32],
        bank: &[f32],
        bank_owner: &[u32],
        n_tracks: usize,
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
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
}
