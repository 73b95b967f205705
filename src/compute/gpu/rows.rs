//! Appearance rows resident on the device (`shaders/rows.wgsl`, the device side of
//! [`crate::compute::rows`]): each [`RowKey`]'s rows stay in a device buffer at stable row
//! ids between frames, so that a frame uploads its detections' embeddings once and its
//! candidate pairs (8 bytes each), reads back only their costs (4 bytes each), and blends the
//! matched detections into their rows without any read-back. The buffer grows by doubling,
//! its rows copied over on the device; it is dropped with the last clone of its key.

use std::sync::{Arc, Weak};

use super::GpuBackend;
use super::context::GpuContext;
use super::devbuf::{DevBuf, bind_group, check_binding, dispatch, submit_read, write};
use crate::GpuError;
use crate::Result;
use crate::compute::rows::{
    RowKey, RowPair, check_dim, check_frame, check_pairs, check_started, check_update,
};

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
    dim: usize,
    /// Rows started (ids below this hold a row).
    started: usize,
    /// Detections of the current frame.
    n_feats: usize,
    rows: DevBuf,
    feats: DevBuf,
    /// The frame's input embeddings and the order the detections take them in.
    input: (DevBuf, DevBuf),
    pairs: DevBuf,
    out: DevBuf,
    /// Uniforms of the gather, the costs, the blend and the init (one per dispatch
    /// of a submission).
    u: [wgpu::Buffer; 4],
}

/// The four entry points of `rows.wgsl` and every key's store.
pub(crate) struct RowStores {
    gather: wgpu::ComputePipeline,
    costs: wgpu::ComputePipeline,
    blend: wgpu::ComputePipeline,
    init: wgpu::ComputePipeline,
    list: Vec<RowStore>,
    staging: DevBuf,
}

fn u32s(v: usize) -> Result<u32, GpuError> {
    u32::try_from(v).map_err(|_| GpuError::Limits(format!("{v} appearance rows exceed u32")))
}

fn pair_words(pairs: &[RowPair]) -> Vec<u32> {
    pairs.iter().flat_map(|&(r, d)| [r, d]).collect()
}

impl RowStores {
    /// Compile the kernels.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let src = super::pipelines::ROWS_WGSL;
        let [gather, costs, blend, init] = super::pipelines::scoped(&ctx.device, || {
            ["gather", "costs", "blend", "init"]
                .map(|e| super::pipeline(&ctx.device, "appearance rows", src, e))
        })?;
        Ok(Self {
            gather,
            costs,
            blend,
            init,
            list: Vec::new(),
            staging: DevBuf::readback("appearance rows read-back"),
        })
    }

    /// The store of `key` (created when new; stores of dropped keys are removed).
    fn store(&mut self, ctx: &GpuContext, key: &RowKey) -> usize {
        self.list.retain(|s| s.token.strong_count() > 0);
        let at = Arc::as_ptr(&key.token);
        if let Some(k) = self
            .list
            .iter()
            .position(|s| std::ptr::eq(s.token.as_ptr(), at))
        {
            return k;
        }
        let uniform = || {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("appearance rows params"),
                size: std::mem::size_of::<Params>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        self.list.push(RowStore {
            token: Arc::downgrade(&key.token),
            dim: 0,
            started: 0,
            n_feats: 0,
            rows: DevBuf::storage("appearance rows"),
            feats: DevBuf::storage("detection embeddings"),
            input: (
                DevBuf::storage("input embeddings"),
                DevBuf::storage("detection order"),
            ),
            pairs: DevBuf::storage("appearance pairs"),
            out: DevBuf::storage("appearance costs"),
            u: [uniform(), uniform(), uniform(), uniform()],
        });
        self.list.len() - 1
    }

    /// Uploads the frame's input embeddings and the detections' order, and gathers and
    /// normalises the detections' rows on the device (one submission, no read-back).
    pub fn frame(
        &mut self,
        ctx: &GpuContext,
        key: &RowKey,
        (feats, dim): (&[f32], usize),
        order: &[u32],
    ) -> Result<()> {
        let n = check_frame(feats, dim, order)?;
        let k = self.store(ctx, key);
        let st = &mut self.list[k];
        // Until this frame's embeddings are in, no pair can name a detection.
        st.n_feats = 0;
        if n == 0 {
            return Ok(());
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
        let params = Params {
            n: u32s(n)?,
            dim: u32s(dim)?,
            ..Default::default()
        };
        write(ctx, &st.u[0], 0, bytemuck::bytes_of(&params));
        let group = bind_group(
            ctx,
            &self.gather,
            &[
                (0, &st.u[0]),
                (1, st.feats.get()?),
                (2, st.input.0.get()?),
                (3, st.input.1.get()?),
            ],
        );
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        dispatch(ctx, &mut enc, &self.gather, &group, n as u64)?;
        submit_read(ctx, enc, &mut self.staging, &[])?;
        st.n_feats = n;
        Ok(())
    }

    /// `1 - row . detection` of each pair, into `out`: one round trip, or one per block of
    /// pairs when they exceed one storage binding (nothing without pairs).
    pub fn costs(
        &mut self,
        ctx: &GpuContext,
        key: &RowKey,
        pairs: &[RowPair],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        out.clear();
        let k = self.store(ctx, key);
        let st = &self.list[k];
        let end = check_pairs(pairs, st.n_feats)?;
        check_started(end, st.started)?;
        let block = (ctx.limits.max_storage_buffer_binding_size / 8).max(1) as usize;
        for part in pairs.chunks(block) {
            self.costs_block(ctx, k, part, out)?;
        }
        Ok(())
    }

    /// The costs of `pairs` (within one binding) of store `k`, appended to `out`.
    fn costs_block(
        &mut self,
        ctx: &GpuContext,
        k: usize,
        pairs: &[RowPair],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let st = &mut self.list[k];
        let n = pairs.len() as u64;
        st.pairs.fit(ctx, n * 8, None)?;
        st.out.fit(ctx, n * 4, None)?;
        write(
            ctx,
            st.pairs.get()?,
            0,
            bytemuck::cast_slice(&pair_words(pairs)),
        );
        let params = Params {
            n: u32s(pairs.len())?,
            dim: u32s(st.dim)?,
            ..Default::default()
        };
        write(ctx, &st.u[1], 0, bytemuck::bytes_of(&params));
        let group = bind_group(
            ctx,
            &self.costs,
            &[
                (0, &st.u[1]),
                (1, st.rows.get()?),
                (2, st.feats.get()?),
                (3, st.pairs.get()?),
                (4, st.out.get()?),
            ],
        );
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        dispatch(ctx, &mut enc, &self.costs, &group, n)?;
        let got = submit_read(ctx, enc, &mut self.staging, &[(st.out.get()?, 0, n * 4)])?;
        let bytes = got.first().map_or(&[][..], Vec::as_slice);
        out.extend(
            bytes
                .chunks_exact(4)
                .take(pairs.len())
                .map(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]])),
        );
        Ok(())
    }

    /// Blends the `blend` pairs' detections into their rows and starts the `init` pairs'
    /// rows (one submission, no read-back).
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        key: &RowKey,
        (blend, init): (&[RowPair], &[RowPair]),
        alpha: f32,
    ) -> Result<()> {
        let k = self.store(ctx, key);
        let st = &mut self.list[k];
        let started = check_update((blend, init), st.n_feats, st.started)?;
        if blend.is_empty() && init.is_empty() {
            return Ok(());
        }
        let both: Vec<RowPair> = blend.iter().chain(init).copied().collect();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let bytes = (started * st.dim * 4) as u64;
        check_binding(ctx, "appearance rows", bytes)?;
        st.rows.fit(ctx, bytes, Some(&mut enc))?;
        st.started = started;
        let n = both.len() as u64;
        check_binding(ctx, "appearance pairs", n * 8)?;
        st.pairs.fit(ctx, n * 8, None)?;
        write(
            ctx,
            st.pairs.get()?,
            0,
            bytemuck::cast_slice(&pair_words(&both)),
        );
        for (i, (pipe, count, base)) in [
            (&self.blend, blend.len(), 0),
            (&self.init, init.len(), blend.len()),
        ]
        .into_iter()
        .enumerate()
        {
            let params = Params {
                n: u32s(count)?,
                dim: u32s(st.dim)?,
                alpha,
                base: u32s(base)?,
            };
            let u = &st.u[2 + i];
            write(ctx, u, 0, bytemuck::bytes_of(&params));
            let group = bind_group(
                ctx,
                pipe,
                &[
                    (0, u),
                    (1, st.rows.get()?),
                    (2, st.feats.get()?),
                    (3, st.pairs.get()?),
                ],
            );
            dispatch(ctx, &mut enc, pipe, &group, count as u64)?;
        }
        submit_read(ctx, enc, &mut self.staging, &[])?;
        Ok(())
    }
}

impl GpuBackend {
    /// The row stores (compiled on first use), or an error with the host-state option.
    pub(super) fn row_stores(&mut self) -> Result<(&GpuContext, &mut RowStores)> {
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
