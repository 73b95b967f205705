//! Inputs larger than one storage binding: [`blocked`] computes a matrix as blocks of rows
//! and columns that each fit, and the whole-input gating kernel (`shaders/gating.wgsl`,
//! DeepSORT's squared Mahalanobis distance, Wojke 2017) that the backend splits that way.

use std::ops::Range;

use super::exec::{Params, bind, run};
use super::{GpuBackend, idx, model_code};
use crate::Result;
use crate::motion::TrackBatch;

/// Fills the row-major `rows x cols` matrix `out` from blocks of at most `row_cap` rows and
/// `col_cap` columns; `part(rows, cols, buf)` writes one block, row-major, into `buf`. Each
/// entry is computed by one kernel call as in an unsplit one, so the result does not depend
/// on the blocking.
pub(super) fn blocked(
    (rows, row_cap): (usize, usize),
    (cols, col_cap): (usize, usize),
    out: &mut Vec<f32>,
    mut part: impl FnMut(Range<usize>, Range<usize>, &mut Vec<f32>) -> Result<()>,
) -> Result<()> {
    out.clear();
    out.resize(rows * cols, 0.0);
    let mut buf = Vec::new();
    let (row_cap, col_cap) = (row_cap.max(1), col_cap.max(1));
    for r0 in (0..rows).step_by(row_cap) {
        let r1 = (r0 + row_cap).min(rows);
        for c0 in (0..cols).step_by(col_cap) {
            let c1 = (c0 + col_cap).min(cols);
            part(r0..r1, c0..c1, &mut buf)?;
            for (i, row) in buf.chunks_exact(c1 - c0).enumerate() {
                let at = (r0 + i) * cols + c0;
                out[at..at + row.len()].copy_from_slice(row);
            }
        }
    }
    Ok(())
}

impl GpuBackend {
    /// [`Backend::gating_matrix`](crate::compute::Backend::gating_matrix) with the detections
    /// bound whole (track rows are chunked by the dispatch).
    pub(super) fn gating_whole(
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
}
