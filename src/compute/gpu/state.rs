//! Device-resident track state: each [`TrackBatch`]'s means and covariances live in device
//! buffers between frames, so that a frame moves only what changed. Per call:
//!
//! * **sync** (in the call's own submission): slots the host moved (`TrackBatch::retain`,
//!   `swap_remove`) are gathered on the device (`shaders/state_copy.wgsl`), slots the host wrote
//!   (new tracks, host edits) are uploaded (packed and scattered on the device when they lie in
//!   many separate runs), nothing else;
//! * **predict**: all tracks in place (the `kalman_predict.wgsl` kernel on the device
//!   buffers), only the means come back (32 bytes a track instead of 288);
//! * **update**: the matched tracks are gathered, updated (`kalman_update.wgsl`) and scattered
//!   back in one submission; only their means come back;
//! * **fetch**: the covariances of chosen tracks come back for host code that needs them
//!   (camera-motion warps, host gating, OC-SORT's re-update).
//!
//! The host's [`TrackBatch`] records which slots' covariances are newer on the device
//! (`Residency`), so that reading one without a fetch is caught in debug builds. Several
//! batches (MultiStream, several trackers on one device) each keep their own buffers, found by
//! the batch's token and dropped when the batch is.

use std::sync::{Arc, Weak};

use super::context::GpuContext;
use super::devbuf::{DevBuf, bind_group, check_binding, dispatch, submit_read, write};
use super::exec::Params;
use super::{PredictSeg, model_code};
use crate::GpuError;
use crate::motion::{HOST, MotionModel, TrackBatch};

mod slots;

pub(crate) use slots::MatchInput;

/// Host-written slots in more runs than this go up packed and are scattered on the device.
const PACK_RUNS: usize = 8;

/// One batch's device buffers and per-dispatch uniforms.
struct DeviceState {
    token: Weak<()>,
    means: DevBuf,
    covs: DevBuf,
    alt: (DevBuf, DevBuf),
    idx: DevBuf,
    segs: DevBuf,
    u_sync: wgpu::Buffer,
    u_kernel: wgpu::Buffer,
    /// Host-edited means (and their slots) scattered in after a sync's gather.
    patch: (DevBuf, DevBuf),
    u_patch: wgpu::Buffer,
    /// Host-written whole states (slots, means, covariances) packed into one upload and
    /// scattered in, when they lie in more than [`PACK_RUNS`] runs; and their uniform.
    upload: [DevBuf; 3],
    u_upload: wgpu::Buffer,
    /// Work buffers of the slot calls (`slots.rs`): index list, gathered means and
    /// covariances, measurements, confidences; and their copy uniform.
    work: [DevBuf; 5],
    u_copy: wgpu::Buffer,
}

/// The kernels a call runs (pipelines of the backend).
pub(crate) struct Kernels<'a> {
    /// `kalman_predict.wgsl`.
    pub predict: &'a wgpu::ComputePipeline,
    /// `kalman_update.wgsl`.
    pub update: &'a wgpu::ComputePipeline,
    /// `gate_factor.wgsl`.
    pub gate: &'a wgpu::ComputePipeline,
}

/// Every resident batch of one device, and the copy kernels.
pub(crate) struct States {
    gather: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    scatter_means: wgpu::ComputePipeline,
    list: Vec<DeviceState>,
    staging: DevBuf,
}

fn uniform(ctx: &GpuContext, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("resident params"),
        size: bytes,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn u32s(v: usize) -> Result<u32, GpuError> {
    u32::try_from(v).map_err(|_| GpuError::Limits(format!("{v} tracks exceed u32")))
}

/// The one segment of a predict over `n` tracks of `model`.
fn predict_seg(model: &MotionModel, n: usize) -> Result<PredictSeg, GpuError> {
    let (model, wp, wv, _) = model_code(model);
    Ok(PredictSeg {
        start: 0,
        end: u32s(n)?,
        model,
        wp,
        wv,
        ..Default::default()
    })
}

impl States {
    /// Compile the copy kernels.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let src = include_str!("../../../shaders/state_copy.wgsl");
        let [gather, scatter, scatter_means] = super::pipelines::scoped(&ctx.device, || {
            ["gather", "scatter", "scatter_means"]
                .map(|e| super::pipeline(&ctx.device, "state copy", src, e))
        })?;
        Ok(Self {
            gather,
            scatter,
            scatter_means,
            list: Vec::new(),
            staging: DevBuf::readback("resident read-back"),
        })
    }

    /// Whether `n` tracks fit one binding (else the backend uses its host path).
    pub fn fits(ctx: &GpuContext, n: usize) -> bool {
        (n as u64).saturating_mul(256) <= ctx.limits.max_storage_buffer_binding_size
            && u32::try_from(n).is_ok()
    }

    /// The state of `batch` (created when new; entries of dropped batches are removed).
    fn state(&mut self, ctx: &GpuContext, batch: &mut TrackBatch) -> Result<usize, GpuError> {
        self.list.retain(|s| s.token.strong_count() > 0);
        let (res, _, _) = batch.resident_parts();
        if let Some(k) = self
            .list
            .iter()
            .position(|s| std::ptr::eq(s.token.as_ptr(), Arc::as_ptr(&res.token)))
        {
            return Ok(k);
        }
        if res.stale.contains(&true) {
            return Err(GpuError::Validation(
                "track state is on another device".to_string(),
            ));
        }
        res.origin.fill(HOST);
        self.list.push(DeviceState {
            token: Arc::downgrade(&res.token),
            means: DevBuf::storage("resident means"),
            covs: DevBuf::storage("resident covariances"),
            alt: (
                DevBuf::storage("resident means"),
                DevBuf::storage("resident covariances"),
            ),
            idx: DevBuf::storage("resident origins"),
            segs: DevBuf::storage("resident segment"),
            u_sync: uniform(ctx, 16),
            u_kernel: uniform(ctx, std::mem::size_of::<Params>() as u64),
            patch: (
                DevBuf::storage("patched slots"),
                DevBuf::storage("patched means"),
            ),
            u_patch: uniform(ctx, 16),
            upload: [
                DevBuf::storage("uploaded slots"),
                DevBuf::storage("uploaded means"),
                DevBuf::storage("uploaded covariances"),
            ],
            u_upload: uniform(ctx, 16),
            work: [
                DevBuf::storage("resident index"),
                DevBuf::storage("gathered means"),
                DevBuf::storage("gathered covariances"),
                DevBuf::storage("measurements"),
                DevBuf::storage("confidences"),
            ],
            u_copy: uniform(ctx, 16),
        });
        Ok(self.list.len() - 1)
    }

    /// Records into `enc` what makes the device copy of `batch` current (see the module docs).
    fn sync(
        &mut self,
        ctx: &GpuContext,
        k: usize,
        batch: &mut TrackBatch,
        enc: &mut wgpu::CommandEncoder,
    ) -> Result<(), GpuError> {
        let (res, means, covs) = batch.resident_parts();
        let n = means.len();
        check_binding(ctx, "resident covariances", n as u64 * 256)?;
        let st = &mut self.list[k];
        let moved = res
            .origin
            .iter()
            .enumerate()
            .any(|(i, &o)| o != HOST && o as usize != i);
        if moved {
            st.alt.0.fit(ctx, n as u64 * 32, None)?;
            st.alt.1.fit(ctx, n as u64 * 256, None)?;
            st.idx.fit(ctx, n as u64 * 4, None)?;
            write(ctx, st.idx.get()?, 0, bytemuck::cast_slice(&res.origin));
            write(
                ctx,
                &st.u_sync,
                0,
                bytemuck::cast_slice(&[u32s(n)?, 0, 0, 0]),
            );
            let group = bind_group(
                ctx,
                &self.gather,
                &[
                    (0, &st.u_sync),
                    (1, st.idx.get()?),
                    (2, st.means.get()?),
                    (3, st.covs.get()?),
                    (4, st.alt.0.get()?),
                    (5, st.alt.1.get()?),
                ],
            );
            dispatch(ctx, enc, &self.gather, &group, n as u64)?;
            std::mem::swap(&mut st.means, &mut st.alt.0);
            std::mem::swap(&mut st.covs, &mut st.alt.1);
        } else {
            // Growing keeps the contents: that copy is submitted before this call's uploads.
            let mut grow = ctx.device.create_command_encoder(&Default::default());
            let size = |b: &DevBuf| b.get().map_or(0, wgpu::Buffer::size);
            let old = (size(&st.means), size(&st.covs));
            st.means.fit(ctx, n as u64 * 32, Some(&mut grow))?;
            st.covs.fit(ctx, n as u64 * 256, Some(&mut grow))?;
            let grew =
                (old.0 > 0 && size(&st.means) != old.0) || (old.1 > 0 && size(&st.covs) != old.1);
            if grew {
                ctx.submit(grow);
                ctx.traffic.submit();
            }
        }
        let mut runs = Vec::new();
        let mut i = 0;
        while i < n {
            if res.origin[i] != HOST {
                i += 1;
                continue;
            }
            let s = i;
            while i < n && res.origin[i] == HOST {
                i += 1;
            }
            runs.push(s..i);
        }
        if runs.len() > PACK_RUNS {
            self.scatter_runs(ctx, k, &runs, (means, covs), enc)?;
        } else {
            let st = &self.list[k];
            for r in runs {
                let (m, c) = (&means[r.clone()], &covs[r.clone()]);
                write(
                    ctx,
                    st.means.get()?,
                    r.start as u64 * 32,
                    bytemuck::cast_slice(m),
                );
                write(
                    ctx,
                    st.covs.get()?,
                    r.start as u64 * 256,
                    bytemuck::cast_slice(c),
                );
            }
        }
        let st = &mut self.list[k];
        for (i, o) in res.origin.iter_mut().enumerate() {
            *o = i as u32;
        }
        let patched: Vec<u32> = (0..n)
            .filter(|&i| res.patched[i])
            .map(|i| i as u32)
            .collect();
        if !patched.is_empty() {
            let m = patched.len() as u64;
            let rows: Vec<[f32; 8]> = patched.iter().map(|&i| means[i as usize]).collect();
            st.patch.0.fit(ctx, m * 4, None)?;
            st.patch.1.fit(ctx, m * 32, None)?;
            write(ctx, st.patch.0.get()?, 0, bytemuck::cast_slice(&patched));
            write(ctx, st.patch.1.get()?, 0, bytemuck::cast_slice(&rows));
            write(
                ctx,
                &st.u_patch,
                0,
                bytemuck::cast_slice(&[u32s(patched.len())?, 0, 0, 0]),
            );
            let group = bind_group(
                ctx,
                &self.scatter_means,
                &[
                    (0, &st.u_patch),
                    (1, st.patch.0.get()?),
                    (2, st.patch.1.get()?),
                    (4, st.means.get()?),
                ],
            );
            dispatch(ctx, enc, &self.scatter_means, &group, m)?;
            res.patched.fill(false);
        }
        Ok(())
    }

    /// Uploads the host-written states of `runs` (slot ranges) packed, three writes in all,
    /// and records their scatter into batch `k`'s buffers (`state_copy.wgsl`, `scatter`):
    /// each `write_buffer` call stages its own buffer, which thousands of scattered slots
    /// (OC-SORT's re-updated tracks) would pay one by one.
    fn scatter_runs(
        &mut self,
        ctx: &GpuContext,
        k: usize,
        runs: &[std::ops::Range<usize>],
        (means, covs): (&[[f32; 8]], &[[f32; 64]]),
        enc: &mut wgpu::CommandEncoder,
    ) -> Result<(), GpuError> {
        let slots: Vec<u32> = runs
            .iter()
            .flat_map(|r| r.start as u32..r.end as u32)
            .collect();
        let m: Vec<[f32; 8]> = runs
            .iter()
            .flat_map(|r| &means[r.clone()])
            .copied()
            .collect();
        let c: Vec<[f32; 64]> = runs
            .iter()
            .flat_map(|r| &covs[r.clone()])
            .copied()
            .collect();
        let len = slots.len() as u64;
        let st = &mut self.list[k];
        for (buf, bytes) in st.upload.iter_mut().zip([len * 4, len * 32, len * 256]) {
            buf.fit(ctx, bytes, None)?;
        }
        let [to, tm, tc] = &st.upload;
        write(ctx, to.get()?, 0, bytemuck::cast_slice(&slots));
        write(ctx, tm.get()?, 0, bytemuck::cast_slice(&m));
        write(ctx, tc.get()?, 0, bytemuck::cast_slice(&c));
        let params = [u32s(slots.len())?, 0, 0, 0];
        write(ctx, &st.u_upload, 0, bytemuck::cast_slice(&params));
        let group = bind_group(
            ctx,
            &self.scatter,
            &[
                (0, &st.u_upload),
                (1, to.get()?),
                (2, tm.get()?),
                (3, tc.get()?),
                (4, st.means.get()?),
                (5, st.covs.get()?),
            ],
        );
        dispatch(ctx, enc, &self.scatter, &group, len)
    }

    /// Kalman predict of every track of every batch, one submission; only means come back.
    pub fn predict(
        &mut self,
        ctx: &GpuContext,
        kernels: &Kernels<'_>,
        batches: &mut [TrackBatch],
    ) -> Result<(), GpuError> {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let mut ks = Vec::with_capacity(batches.len());
        for b in batches.iter_mut() {
            let k = self.state(ctx, b)?;
            self.sync(ctx, k, b, &mut enc)?;
            let n = b.len();
            let st = &mut self.list[k];
            let seg = predict_seg(b.model(), n)?;
            st.segs.fit(ctx, 32, None)?;
            write(ctx, st.segs.get()?, 0, bytemuck::bytes_of(&seg));
            let params = Params {
                n: u32s(n)?,
                nseg: 1,
                ..Default::default()
            };
            write(ctx, &st.u_kernel, 0, bytemuck::bytes_of(&params));
            if n > 0 {
                let group = bind_group(
                    ctx,
                    kernels.predict,
                    &[
                        (0, &st.u_kernel),
                        (1, st.segs.get()?),
                        (2, st.means.get()?),
                        (3, st.covs.get()?),
                    ],
                );
                dispatch(ctx, &mut enc, kernels.predict, &group, n as u64)?;
            }
            ks.push(k);
        }
        let copies: Vec<(&wgpu::Buffer, u64, u64)> = ks
            .iter()
            .zip(batches.iter())
            .filter(|(_, b)| !b.is_empty())
            .map(|(&k, b)| Ok((self.list[k].means.get()?, 0, b.len() as u64 * 32)))
            .collect::<Result<_, GpuError>>()?;
        let got = submit_read(ctx, enc, &mut self.staging, &copies)?;
        for (b, bytes) in batches.iter_mut().filter(|b| !b.is_empty()).zip(&got) {
            let (res, means, _) = b.resident_parts();
            let len = means.len() * 32;
            bytemuck::cast_slice_mut::<[f32; 8], u8>(means).copy_from_slice(&bytes[..len]);
            res.stale.fill(true);
        }
        Ok(())
    }
}
