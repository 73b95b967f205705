//! Sparse IoU on the device (`shaders/iou_pairs.wgsl`): the candidate search of
//! [`crate::geometry::BoxGrid`] as a counting sort into a uniform grid, the IoU of candidate
//! pairs only, and compaction into a pair list, so that a frame moves its boxes up and only
//! the pairs with a positive IoU back, as each row's `(j, iou)` (8 bytes a pair, sorted by `j`
//! on the device) beside the row starts (4 bytes a row), never a `rows x cols` matrix. The
//! result equals [`crate::association::cost::iou_pairs`] (same pairs, bit-equal IoU, sorted by
//! row then column).
//!
//! Several independent problems (the streams of [`crate::compute::MultiStream`]) run as
//! segments of the same dispatches, each with its own grid in one shared cell table, so that
//! 64 cameras cost the two submissions of one: the grid, the per-row counts and their prefix
//! sum, then (once the host knows how many pairs there are) the write of the pairs; each
//! reads back what it must.

use super::context::GpuContext;
use super::devbuf::{
    DevBuf, bind_group, check_binding, dispatch, submit_read, submit_read_with, write,
};
use super::le_words;
use crate::GpuError;
use crate::compute::BoxPair;

mod readback;

use readback::decode;

/// The `Grid` uniform of `iou_pairs.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct GridParams {
    n_a: u32,
    n_b: u32,
    n_seg: u32,
    pad: f32,
}

/// One segment's `Seg` of `iou_pairs.wgsl`: its first boxes, first cell and grid.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct SegGrid {
    a_lo: u32,
    b_lo: u32,
    cell_base: u32,
    dim_x: u32,
    dim_y: u32,
    origin: [f32; 2],
    inv: [f32; 2],
    fill: [u32; 3],
}

/// Cells per box allowed before the cell size grows (as in `BoxGrid`).
const MAX_CELLS_PER_BOX: f64 = 4.0;

/// Pipelines and buffers of the device pair search, kept between frames.
pub(crate) struct PairSearch {
    bin_count: wgpu::ComputePipeline,
    bin_fill: wgpu::ComputePipeline,
    pair_count: wgpu::ComputePipeline,
    pair_write: wgpu::ComputePipeline,
    pair_sort: wgpu::ComputePipeline,
    scan: wgpu::ComputePipeline,
    grid_u: wgpu::Buffer,
    scan_cells_u: wgpu::Buffer,
    scan_rows_u: wgpu::Buffer,
    bufs: [DevBuf; 10],
    staging: DevBuf,
}

/// Indices into [`PairSearch::bufs`].
const A: usize = 0;
const B: usize = 1;
const CELL_COUNT: usize = 2;
const CELL_START: usize = 3;
const ITEMS: usize = 4;
const ROW_COUNT: usize = 5;
const ROW_START: usize = 6;
const PAIRS: usize = 7;
const SEGS: usize = 8;
const OVERFLOW: usize = 9;

/// The uniform grid over the finite `b` boxes' spans `[lo, hi + pad]`: `(params, cells)`, with
/// the mean box extent as cell size, enlarged while there would be more than
/// [`MAX_CELLS_PER_BOX`] cells per box (and 64). `None` without a finite box.
fn grid_params(b: &[[f32; 4]], pad: f32) -> Option<(SegGrid, u64)> {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    let (mut sum, mut n) = ([0f64; 2], 0usize);
    for r in b.iter().filter(|r| r.iter().all(|v| v.is_finite())) {
        for axis in 0..2 {
            let (p, q) = (r[axis].min(r[axis + 2]), r[axis].max(r[axis + 2]) + pad);
            lo[axis] = lo[axis].min(p);
            hi[axis] = hi[axis].max(q);
            sum[axis] += f64::from(q) - f64::from(p);
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let extent = [
        f64::from(hi[0]) - f64::from(lo[0]),
        f64::from(hi[1]) - f64::from(lo[1]),
    ];
    let mut cell = [(sum[0] / n as f64).max(1.0), (sum[1] / n as f64).max(1.0)];
    let budget = (MAX_CELLS_PER_BOX * n as f64).max(64.0);
    let dims = |c: [f64; 2]| {
        [
            (extent[0] / c[0]).floor() + 1.0,
            (extent[1] / c[1]).floor() + 1.0,
        ]
    };
    while dims(cell)[0] * dims(cell)[1] > budget {
        cell = [cell[0] * 1.5, cell[1] * 1.5];
    }
    let d = dims(cell);
    let p = SegGrid {
        dim_x: d[0] as u32,
        dim_y: d[1] as u32,
        origin: lo,
        inv: [(1.0 / cell[0]) as f32, (1.0 / cell[1]) as f32],
        ..Default::default()
    };
    Some((p, u64::from(p.dim_x) * u64::from(p.dim_y)))
}

/// An upper bound of the grid entries of the finite `b` boxes (one cell of slack per axis for
/// rounding on the device).
fn items_bound(b: &[[f32; 4]], g: &SegGrid, pad: f32, cells: u64) -> u64 {
    let span = |p: f32, q: f32, o: f32, inv: f32, dims: u32| {
        let a = ((p.min(q) - o) * inv).floor().max(0.0);
        let z = ((p.max(q) + pad - o) * inv).floor().min(dims as f32 - 1.0);
        ((z - a).max(0.0) as u64 + 2).min(u64::from(dims))
    };
    let total: u64 = b
        .iter()
        .filter(|r| r.iter().all(|v| v.is_finite()))
        .map(|r| {
            span(r[0], r[2], g.origin[0], g.inv[0], g.dim_x)
                * span(r[1], r[3], g.origin[1], g.inv[1], g.dim_y)
        })
        .sum();
    total.min(cells.saturating_mul(b.len() as u64))
}

impl PairSearch {
    /// Compile the six entry points of `iou_pairs.wgsl`.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let src = super::pipelines::IOU_PAIRS_WGSL;
        let pipe = |e: &str| super::pipeline(&ctx.device, "iou_pairs", src, e);
        let [bin_count, bin_fill, pair_count, pair_write, pair_sort, scan] =
            super::pipelines::scoped(&ctx.device, || {
                [
                    "bin_count",
                    "bin_fill",
                    "pair_count",
                    "pair_write",
                    "pair_sort",
                    "scan",
                ]
                .map(pipe)
            })?;
        let uniform = |bytes: u64| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("iou_pairs params"),
                size: bytes,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Ok(Self {
            bin_count,
            bin_fill,
            pair_count,
            pair_write,
            pair_sort,
            scan,
            grid_u: uniform(std::mem::size_of::<GridParams>() as u64),
            scan_cells_u: uniform(16),
            scan_rows_u: uniform(16),
            bufs: [
                DevBuf::storage("pairs a"),
                DevBuf::storage("pairs b"),
                DevBuf::storage("cell counts"),
                DevBuf::storage("cell starts"),
                DevBuf::storage("cell items"),
                DevBuf::storage("row counts"),
                DevBuf::storage("row starts"),
                DevBuf::storage("pairs"),
                DevBuf::storage("pair segments"),
                DevBuf::storage("pair search overflow"),
            ],
            staging: DevBuf::readback("pairs read-back"),
        })
    }

    /// For each problem `k` of `sets`, every pair of its finite boxes `(a_i, b_j)` with
    /// `IoU > 0` (`plus_one`: the cython_bbox convention), `(i, j, iou)` in the problem's own
    /// indices, sorted by `i` then `j`, into `out[k]`; all problems in the same submissions.
    pub fn run_many(
        &mut self,
        ctx: &GpuContext,
        sets: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<(u32, u32, f32)>>,
    ) -> Result<(), GpuError> {
        out.resize_with(sets.len(), Vec::new);
        out.iter_mut().for_each(Vec::clear);
        let pad = if plus_one { 1.0 } else { 0.0 };
        let limit = |what: &str, n: u64| {
            u32::try_from(n).map_err(|_| GpuError::Limits(format!("{n} {what} exceed u32")))
        };
        let (mut segs, mut a_all, mut b_all) = (Vec::new(), Vec::new(), Vec::new());
        let (mut cells, mut items) = (0u64, 0u64);
        for &(a, b) in sets {
            let mut seg = SegGrid::default();
            if let Some((g, n)) = (!a.is_empty()).then(|| grid_params(b, pad)).flatten() {
                items += items_bound(b, &g, pad, n);
                seg = g;
                seg.cell_base = limit("grid cells", cells)?;
                cells += n;
            }
            seg.a_lo = limit("boxes", a_all.len() as u64)?;
            seg.b_lo = limit("boxes", b_all.len() as u64)?;
            segs.push(seg);
            a_all.extend_from_slice(a);
            b_all.extend_from_slice(b);
        }
        if cells == 0 {
            return Ok(());
        }
        let rows = limit("boxes", a_all.len() as u64)?;
        let g = GridParams {
            n_a: rows,
            n_b: limit("boxes", b_all.len() as u64)?,
            n_seg: limit("segments", segs.len() as u64)?,
            pad,
        };
        let sizes = [
            a_all.len() as u64 * 16,
            b_all.len() as u64 * 16,
            cells * 4,
            (cells + 1) * 4,
            items.max(1) * 4,
            a_all.len() as u64 * 4,
            (a_all.len() as u64 + 1) * 4,
            16,
            segs.len() as u64 * 48,
            4,
        ];
        let names = [
            "rows",
            "columns",
            "cells",
            "cells",
            "cell items",
            "rows",
            "rows",
            "pairs",
            "segments",
            "overflow",
        ];
        for (s, name) in sizes.iter().zip(names) {
            check_binding(ctx, name, *s)?;
        }
        for (buf, &s) in self.bufs.iter_mut().zip(&sizes) {
            buf.fit(ctx, s, None)?;
        }
        write(ctx, self.bufs[A].get()?, 0, bytemuck::cast_slice(&a_all));
        write(ctx, self.bufs[B].get()?, 0, bytemuck::cast_slice(&b_all));
        write(ctx, self.bufs[SEGS].get()?, 0, bytemuck::cast_slice(&segs));
        write(ctx, &self.grid_u, 0, bytemuck::bytes_of(&g));
        let cells32 = limit("grid cells", cells)?;
        write(
            ctx,
            &self.scan_cells_u,
            0,
            bytemuck::cast_slice(&[cells32, 0, 0, 0]),
        );
        write(
            ctx,
            &self.scan_rows_u,
            0,
            bytemuck::cast_slice(&[rows, 0, 0, 0]),
        );

        let total = self.count(ctx, cells, (u64::from(rows), b_all.len() as u64))?;
        if total == 0 {
            return Ok(());
        }
        check_binding(ctx, "pairs", total * 8)?;
        self.bufs[PAIRS].fit(ctx, total * 8, None)?;
        self.write_pairs(ctx, u64::from(rows), total, |starts, pairs| {
            decode(&segs, starts, pairs, out);
        })
    }

    /// The first submission: grid, row counts, row starts; returns the number of pairs.
    fn count(
        &mut self,
        ctx: &GpuContext,
        cells: u64,
        (rows, nb): (u64, u64),
    ) -> Result<u64, GpuError> {
        let buf = |k: usize| self.bufs[k].get();
        let (a, b) = (buf(A)?, buf(B)?);
        let (cc, cs, it) = (buf(CELL_COUNT)?, buf(CELL_START)?, buf(ITEMS)?);
        let (rc, rs, pr) = (buf(ROW_COUNT)?, buf(ROW_START)?, buf(PAIRS)?);
        let (g, sg, of) = (&self.grid_u, buf(SEGS)?, buf(OVERFLOW)?);
        let bin_count = bind_group(
            ctx,
            &self.bin_count,
            &[(0, g), (2, b), (3, cc), (5, it), (12, sg), (13, of)],
        );
        let scan_cells = bind_group(
            ctx,
            &self.scan,
            &[(9, &self.scan_cells_u), (10, cc), (11, cs)],
        );
        let bin_fill = bind_group(
            ctx,
            &self.bin_fill,
            &[(0, g), (2, b), (3, cc), (5, it), (12, sg), (13, of)],
        );
        let pair_count = bind_group(
            ctx,
            &self.pair_count,
            &[
                (0, g),
                (1, a),
                (2, b),
                (4, cs),
                (5, it),
                (6, rc),
                (7, rs),
                (8, pr),
                (12, sg),
                (13, of),
            ],
        );
        let scan_rows = bind_group(
            ctx,
            &self.scan,
            &[(9, &self.scan_rows_u), (10, rc), (11, rs)],
        );
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.clear_buffer(cc, 0, Some(cells * 4));
        enc.clear_buffer(of, 0, Some(4));
        dispatch(ctx, &mut enc, &self.bin_count, &bin_count, nb)?;
        dispatch_scan(&mut enc, &self.scan, &scan_cells);
        // The cell starts become the fill cursors.
        enc.copy_buffer_to_buffer(cs, 0, cc, 0, Some(cells * 4));
        dispatch(ctx, &mut enc, &self.bin_fill, &bin_fill, nb)?;
        dispatch(ctx, &mut enc, &self.pair_count, &pair_count, rows)?;
        dispatch_scan(&mut enc, &self.scan, &scan_rows);
        let got = submit_read(
            ctx,
            enc,
            &mut self.staging,
            &[(rs, rows * 4, 4), (of, 0, 4)],
        )?;
        let word = |k: usize| got.get(k).and_then(|w| le_words(w).next()).unwrap_or(0);
        if word(1) != 0 {
            return Err(GpuError::Limits(
                "a box's candidate search exceeds the device's steps per invocation".into(),
            ));
        }
        Ok(u64::from(word(0)))
    }

    /// The second submission: write the `total` pairs, and hand `read` the row starts and the
    /// pairs as they come back (`rows + 1` and `2 * total` little-endian words).
    fn write_pairs(
        &mut self,
        ctx: &GpuContext,
        rows: u64,
        total: u64,
        read: impl FnOnce(&[u8], &[u8]),
    ) -> Result<(), GpuError> {
        let buf = |k: usize| self.bufs[k].get();
        let group = bind_group(
            ctx,
            &self.pair_write,
            &[
                (0, &self.grid_u),
                (1, buf(A)?),
                (2, buf(B)?),
                (4, buf(CELL_START)?),
                (5, buf(ITEMS)?),
                (7, buf(ROW_START)?),
                (8, buf(PAIRS)?),
                (12, buf(SEGS)?),
                (13, buf(OVERFLOW)?),
            ],
        );
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        dispatch(ctx, &mut enc, &self.pair_write, &group, rows)?;
        let sort = bind_group(
            ctx,
            &self.pair_sort,
            &[(0, &self.grid_u), (7, buf(ROW_START)?), (8, buf(PAIRS)?)],
        );
        dispatch(ctx, &mut enc, &self.pair_sort, &sort, rows)?;
        let (starts, pairs) = (self.bufs[ROW_START].get()?, self.bufs[PAIRS].get()?);
        let copies = [(starts, 0, (rows + 1) * 4), (pairs, 0, total * 8)];
        submit_read_with(ctx, enc, &mut self.staging, &copies, |views| match views {
            [starts, pairs] => {
                read(starts, pairs);
                Ok(())
            }
            _ => Err(GpuError::Validation(
                "pairs read-back: two ranges expected".into(),
            )),
        })?
    }
}

/// One 256-thread workgroup of the prefix sum.
fn dispatch_scan(
    enc: &mut wgpu::CommandEncoder,
    pipe: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
) {
    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
    pass.set_pipeline(pipe);
    pass.set_bind_group(0, group, &[]);
    pass.dispatch_workgroups(1, 1, 1);
}
