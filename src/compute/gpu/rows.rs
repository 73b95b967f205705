//! Appearance rows resident on the device (`shaders/rows.wgsl`, the device side of
//! [`crate::compute::rows`]): each [`RowKey`]'s rows stay in device buffers at stable row
//! ids between frames, so that a frame uploads its detections' embeddings once and its
//! candidate pairs (8 bytes each, or 12 for a span query), reads back only their costs (4
//! bytes each), and blends the matched detections into their rows without any read-back.
//! Rows beyond one storage binding go to further buffers of whole spans (`pages`); the last
//! one grows by doubling, its rows copied over on the device. A key's buffers are dropped with
//! its last clone.

use std::num::NonZeroU64;
use std::sync::{Arc, Weak};

use super::GpuBackend;
use super::context::GpuContext;
use super::devbuf::{DevBuf, check_binding, dispatch, submit_read, write};
use crate::GpuError;
use crate::Result;
use crate::compute::rows::{
    RowBackend, RowCosts, RowFrame, RowKey, RowPair, RowSpan, RowUpdate, check_dim, check_frame,
    check_update,
};

mod costs;
mod pages;

use pages::{ByPage, by_page, clip, page_rows};

/// The `Params` uniform of `rows.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    n: u32,
    dim: u32,
    alpha: f32,
    base: u32,
}

/// One key's rows and the current frame's embeddings.
struct RowStore {
    token: Weak<()>,
    span: usize,
    dim: usize,
    /// Rows started (ids below this hold a row; whole spans).
    started: usize,
    /// Detections of the current frame.
    n_feats: usize,
    /// The rows, [`page_rows`] to a buffer.
    pages: Vec<DevBuf>,
    feats: DevBuf,
    /// The frame's input embeddings and the order the detections take them in.
    input: (DevBuf, DevBuf),
    pairs: DevBuf,
    out: DevBuf,
    /// One `Params` slot per dispatch of a submission.
    u: DevBuf,
}

/// The five entry points of `rows.wgsl` and every key's store.
pub(crate) struct RowStores {
    gather: wgpu::ComputePipeline,
    costs: wgpu::ComputePipeline,
    min_costs: wgpu::ComputePipeline,
    blend: wgpu::ComputePipeline,
    init: wgpu::ComputePipeline,
    list: Vec<RowStore>,
    staging: DevBuf,
}

fn u32s(v: usize) -> Result<u32, GpuError> {
    u32::try_from(v).map_err(|_| GpuError::Limits(format!("{v} appearance rows exceed u32")))
}

/// One dispatch of a submission: its pipeline, its `Params`, and its `rows` binding.
struct Dispatch<'a> {
    pipe: &'a wgpu::ComputePipeline,
    params: Params,
    rows: &'a wgpu::Buffer,
}

/// Writes every dispatch's `Params` into its own slot of `u`, then records the dispatches
/// into `enc`, each with its `rows` and the other buffers `binds` (`(binding, buffer)`,
/// bindings 2 and up).
fn record(
    ctx: &GpuContext,
    u: &mut DevBuf,
    enc: &mut wgpu::CommandEncoder,
    work: &[Dispatch<'_>],
    binds: &[(u32, &wgpu::Buffer)],
) -> Result<(), GpuError> {
    let align = u64::from(ctx.limits.min_uniform_buffer_offset_alignment).max(16);
    let u = u.fit(ctx, work.len() as u64 * align, None)?;
    for (k, d) in work.iter().enumerate() {
        write(ctx, u, k as u64 * align, bytemuck::bytes_of(&d.params));
    }
    for (k, d) in work.iter().enumerate() {
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: u,
                    offset: k as u64 * align,
                    size: NonZeroU64::new(16),
                }),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: d.rows.as_entire_binding(),
            },
        ];
        entries.extend(binds.iter().map(|&(binding, b)| wgpu::BindGroupEntry {
            binding,
            resource: b.as_entire_binding(),
        }));
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &d.pipe.get_bind_group_layout(0),
            entries: &entries,
        });
        dispatch(ctx, enc, d.pipe, &group, u64::from(d.params.n))?;
    }
    Ok(())
}

impl RowStore {
    /// Grows the pages to hold `rows` rows, the old rows copied over by `enc`.
    fn grow(
        &mut self,
        ctx: &GpuContext,
        rows: usize,
        enc: &mut wgpu::CommandEncoder,
    ) -> Result<(), GpuError> {
        let per = page_rows(ctx, self.dim, self.span)?;
        while self.pages.len() < rows.div_ceil(per) {
            self.pages.push(DevBuf::storage("appearance rows"));
        }
        for (p, page) in self.pages.iter_mut().enumerate() {
            let n = (rows - p * per).min(per);
            page.fit(ctx, (n * self.dim * 4) as u64, Some(&mut *enc))?;
        }
        Ok(())
    }
}

impl RowStores {
    /// Compile the kernels.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let src = super::pipelines::ROWS_WGSL;
        let [gather, costs, min_costs, blend, init] =
            super::pipelines::scoped(&ctx.device, || {
                ["gather", "costs", "min_costs", "blend", "init"]
                    .map(|e| super::pipeline(&ctx.device, "appearance rows", src, e))
            })?;
        Ok(Self {
            gather,
            costs,
            min_costs,
            blend,
            init,
            list: Vec::new(),
            staging: DevBuf::readback("appearance rows read-back"),
        })
    }

    /// The stores of `keys` (created when new; stores of dropped keys are removed first, so
    /// the positions hold for the call), and whether they are distinct.
    fn stores<'k>(&mut self, keys: impl Iterator<Item = &'k RowKey>) -> (Vec<usize>, bool) {
        self.list.retain(|s| s.token.strong_count() > 0);
        let ks: Vec<usize> = keys.map(|key| self.store(key)).collect();
        let mut seen = ks.clone();
        seen.sort_unstable();
        seen.dedup();
        let distinct = seen.len() == ks.len();
        (ks, distinct)
    }

    fn store(&mut self, key: &RowKey) -> usize {
        let at = Arc::as_ptr(&key.token);
        if let Some(k) = self
            .list
            .iter()
            .position(|s| std::ptr::eq(s.token.as_ptr(), at))
        {
            return k;
        }
        self.list.push(RowStore {
            token: Arc::downgrade(&key.token),
            span: key.span(),
            dim: 0,
            started: 0,
            n_feats: 0,
            pages: Vec::new(),
            feats: DevBuf::storage("detection embeddings"),
            input: (
                DevBuf::storage("input embeddings"),
                DevBuf::storage("detection order"),
            ),
            pairs: DevBuf::storage("appearance pairs"),
            out: DevBuf::storage("appearance costs"),
            u: DevBuf::uniform("appearance rows params"),
        });
        self.list.len() - 1
    }

    /// Uploads each key's input embeddings and detection order, and gathers and normalises
    /// the detections' rows on the device: one submission for all keys, no read-back (a key
    /// given twice: one call after the other).
    pub fn frame_many(&mut self, ctx: &GpuContext, frames: &[RowFrame<'_>]) -> Result<()> {
        let (ks, distinct) = self.stores(frames.iter().map(|f| f.0));
        if !distinct && frames.len() > 1 {
            return frames.iter().try_for_each(|f| self.frame_many(ctx, &[*f]));
        }
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let mut taken = Vec::new();
        for (&k, &(_, feats, dim, order)) in ks.iter().zip(frames) {
            let n = check_frame(feats, dim, order)?;
            let st = &mut self.list[k];
            // Until this frame's embeddings are in, no pair can name a detection.
            st.n_feats = 0;
            if n == 0 {
                continue;
            }
            check_dim(dim, st.dim, st.started)?;
            st.dim = dim;
            let bytes = std::mem::size_of_val(feats) as u64;
            let kept = (n * dim * 4) as u64;
            check_binding(ctx, "input embeddings", bytes)?;
            check_binding(ctx, "detection embeddings", kept)?;
            st.feats.fit(ctx, kept, None)?;
            let input = st.input.0.fit(ctx, bytes, None)?;
            write(ctx, input, 0, bytemuck::cast_slice(feats));
            let idx = st.input.1.fit(ctx, n as u64 * 4, None)?;
            write(ctx, idx, 0, bytemuck::cast_slice(order));
            let work = [Dispatch {
                pipe: &self.gather,
                params: Params {
                    n: u32s(n)?,
                    dim: u32s(dim)?,
                    ..Default::default()
                },
                rows: st.feats.get()?,
            }];
            let binds = [(2, st.input.0.get()?), (3, st.input.1.get()?)];
            record(ctx, &mut st.u, &mut enc, &work, &binds)?;
            taken.push((k, n));
        }
        if taken.is_empty() {
            return Ok(());
        }
        submit_read(ctx, enc, &mut self.staging, &[])?;
        for (k, n) in taken {
            self.list[k].n_feats = n;
        }
        Ok(())
    }

    /// Blends each update's `blend` pairs' detections into their rows and starts its `init`
    /// pairs' rows: one submission for all keys of one dispatch per page and list (one per
    /// block of pairs beyond one binding), no read-back.
    pub fn update_many(&mut self, ctx: &GpuContext, updates: &[RowUpdate<'_>]) -> Result<()> {
        let (ks, distinct) = self.stores(updates.iter().map(|u| u.0));
        if !distinct && updates.len() > 1 {
            return updates
                .iter()
                .try_for_each(|u| self.update_many(ctx, &[*u]));
        }
        // Every update checked before any runs; then the pairs by page, blends first.
        let mut jobs = Vec::new();
        for (&k, &(_, blend, init, alpha)) in ks.iter().zip(updates) {
            let st = &self.list[k];
            let started = check_update((blend, init), st.n_feats, (st.started, st.span))?;
            if blend.is_empty() && init.is_empty() {
                continue;
            }
            let per = page_rows(ctx, st.dim, st.span)?;
            let [b, i] = [blend, init].map(|l| {
                let items: Vec<[u32; 2]> = l.iter().map(|&(r, d)| [r, d]).collect();
                by_page(&items, per)
            });
            let shifted = i.runs.iter().map(|&(p, s, n)| (p, s + blend.len(), n));
            let runs = [b.runs.clone(), shifted.collect()];
            let words: Vec<u32> = b.words.into_iter().chain(i.words).collect();
            jobs.push((k, started, words, runs, alpha));
        }
        let block = (ctx.limits.max_storage_buffer_binding_size / 8).max(1) as usize;
        let rounds = jobs.iter().map(|j| (j.2.len() / 2).div_ceil(block)).max();
        for r in 0..rounds.unwrap_or(0) {
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            for (k, started, words, runs, alpha) in &jobs {
                let st = &mut self.list[*k];
                if r == 0 {
                    st.grow(ctx, *started, &mut enc)?;
                    st.started = *started;
                }
                let (lo, hi) = (r * block, ((r + 1) * block).min(words.len() / 2));
                if lo >= hi {
                    continue;
                }
                st.pairs.fit(ctx, (hi - lo) as u64 * 8, None)?;
                let part = &words[lo * 2..hi * 2];
                write(ctx, st.pairs.get()?, 0, bytemuck::cast_slice(part));
                let mut work = Vec::new();
                for (pipe, runs) in [(&self.blend, &runs[0]), (&self.init, &runs[1])] {
                    for (page, base, len) in clip(runs, lo, hi) {
                        work.push(Dispatch {
                            pipe,
                            params: Params {
                                n: u32s(len)?,
                                dim: u32s(st.dim)?,
                                alpha: *alpha,
                                base: u32s(base)?,
                            },
                            rows: st.pages[page].get()?,
                        });
                    }
                }
                let binds = [(2, st.feats.get()?), (3, st.pairs.get()?)];
                record(ctx, &mut st.u, &mut enc, &work, &binds)?;
            }
            submit_read(ctx, enc, &mut self.staging, &[])?;
        }
        Ok(())
    }
}

impl GpuBackend {
    /// The row stores (compiled on first use), or an error with the host-state option.
    fn row_stores(&mut self) -> Result<(&GpuContext, &mut RowStores)> {
        if self.states.is_none() {
            return Err(crate::Error::Invalid(
                "appearance rows need the device-resident GPU backend (not host_state)".into(),
            ));
        }
        let rows = match self.rows.take() {
            Some(r) => r,
            None => RowStores::new(&self.ctx)?,
        };
        Ok((&self.ctx, self.rows.insert(rows)))
    }
}

impl RowBackend for GpuBackend {
    fn device_rows(&self) -> bool {
        self.states.is_some()
    }

    fn rows_frame(&mut self, key: &RowKey, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        self.rows_frame_many(&[(key, feats, dim, order)])
    }

    fn rows_costs(&mut self, key: &RowKey, pairs: &[RowPair], out: &mut Vec<f32>) -> Result<()> {
        let (ctx, rows) = self.row_stores()?;
        rows.costs_one(ctx, (key, RowCosts::Pairs(pairs)), out)
    }

    fn rows_min_costs(
        &mut self,
        key: &RowKey,
        spans: &[RowSpan],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let (ctx, rows) = self.row_stores()?;
        rows.costs_one(ctx, (key, RowCosts::Spans(spans)), out)
    }

    fn rows_update(
        &mut self,
        key: &RowKey,
        blend: &[RowPair],
        init: &[RowPair],
        alpha: f32,
    ) -> Result<()> {
        self.rows_update_many(&[(key, blend, init, alpha)])
    }

    fn rows_frame_many(&mut self, frames: &[RowFrame<'_>]) -> Result<()> {
        let (ctx, rows) = self.row_stores()?;
        rows.frame_many(ctx, frames)
    }

    fn rows_costs_many(
        &mut self,
        calls: &[(&RowKey, RowCosts<'_>)],
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        let (ctx, rows) = self.row_stores()?;
        rows.costs_many(ctx, calls, out)
    }

    fn rows_update_many(&mut self, updates: &[RowUpdate<'_>]) -> Result<()> {
        let (ctx, rows) = self.row_stores()?;
        rows.update_many(ctx, updates)
    }
}
