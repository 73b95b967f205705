//! Dispatch of one kernel over `items` work items, split into chunks so that no strided
//! binding exceeds `max_storage_buffer_binding_size` and no dispatch exceeds
//! `max_compute_workgroups_per_dimension` (2-D grid of 64-thread workgroups; the shaders
//! flatten it as `gid.x + gid.y * num_workgroups.x * 64`). Each chunk binds its window of
//! every strided slot (offsets are multiples of 64 items, hence of the 256-byte storage
//! offset alignment for 4-byte strides) and passes its first item in `Params::base`.

use std::num::NonZeroU64;

use super::buffers::Buffers;
use super::context::GpuContext;
use crate::GpuError;

/// Threads per workgroup in every shader.
const WORKGROUP: u64 = 64;

/// The uniform block shared by all shaders (field meaning per shader, see `shaders/`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Params {
    /// Items in this chunk (set by [`run`]).
    pub n: u32,
    /// Columns of the output matrix, or a kernel flag.
    pub cols: u32,
    /// First item of this chunk (set by [`run`]).
    pub base: u32,
    /// Kernel flags (model, `plus_one`, `only_position`).
    pub flag: u32,
    /// First float parameter (position weight, EMA alpha).
    pub f0: f32,
    /// Second float parameter (reserved by the layout, zero).
    pub f1: f32,
    /// Embedding length.
    pub dim: u32,
    /// Number of segments (MultiStream).
    pub nseg: u32,
}

/// One storage binding: `binding` in the shader, buffer slot, bytes per item (`0`: the
/// whole uploaded slot, not chunked).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bind {
    /// Shader binding number.
    pub binding: u32,
    /// Buffer slot (see [`Buffers::slot`]).
    pub slot: usize,
    /// Bytes per work item, or `0` for a whole-buffer binding.
    pub stride: u64,
}

/// `Bind` shorthand.
pub(crate) const fn bind(binding: u32, slot: usize, stride: u64) -> Bind {
    Bind {
        binding,
        slot,
        stride,
    }
}

/// Run `pipe` over `items` work items with `binds`; submits without waiting.
pub(crate) fn run(
    ctx: &GpuContext,
    pipe: &wgpu::ComputePipeline,
    bufs: &Buffers,
    mut params: Params,
    binds: &[Bind],
    items: u64,
) -> Result<(), GpuError> {
    if items == 0 {
        return Ok(());
    }
    if items > u64::from(u32::MAX) {
        return Err(GpuError::Limits(format!(
            "{items} work items exceed u32 indexing"
        )));
    }
    let max_bind = ctx.limits.max_storage_buffer_binding_size;
    let max_dim = u64::from(ctx.limits.max_compute_workgroups_per_dimension);
    let mut chunk = max_dim * max_dim * WORKGROUP;
    for b in binds {
        let len = bufs.slot(b.slot)?.len;
        if b.stride == 0 && len > max_bind {
            return Err(GpuError::Limits(format!(
                "input of {len} bytes exceeds max_storage_buffer_binding_size {max_bind}"
            )));
        }
        if let Some(c) = max_bind.checked_div(b.stride) {
            chunk = chunk.min(c);
        }
    }
    chunk = chunk / WORKGROUP * WORKGROUP;
    if chunk == 0 {
        return Err(GpuError::Limits(format!(
            "one work item exceeds max_storage_buffer_binding_size {max_bind}"
        )));
    }
    let layout = pipe.get_bind_group_layout(0);
    let mut start = 0u64;
    while start < items {
        let len = chunk.min(items - start);
        params.n = len as u32;
        params.base = start as u32;
        super::devbuf::write(ctx, &bufs.uniform, 0, bytemuck::bytes_of(&params));
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: bufs.uniform.as_entire_binding(),
        }];
        for b in binds {
            let slot = bufs.slot(b.slot)?;
            let (offset, size) = if b.stride == 0 {
                (0, slot.len.max(16))
            } else {
                (start * b.stride, len * b.stride)
            };
            entries.push(wgpu::BindGroupEntry {
                binding: b.binding,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: slot.get()?,
                    offset,
                    size: NonZeroU64::new(size.div_ceil(4) * 4),
                }),
            });
        }
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &layout,
            entries: &entries,
        });
        let groups = len.div_ceil(WORKGROUP);
        let x = groups.min(max_dim);
        let y = groups.div_ceil(x);
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(pipe);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(x as u32, y as u32, 1);
        }
        ctx.submit(enc);
        ctx.traffic.submit();
        start += len;
    }
    ctx.check()
}
