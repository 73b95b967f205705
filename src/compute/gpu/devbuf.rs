//! Small pieces shared by the device-resident kernels (`pairs`, `state`): a storage buffer
//! that grows by doubling, one dispatch over `n` threads in the shaders' 2-D grid, and a
//! submission whose copies into a read-back buffer are mapped and handed back; and the
//! [`Traffic`] counters every GPU path of the backend reports its bytes and round trips to.

use std::sync::atomic::{AtomicU64, Ordering};

use super::context::GpuContext;
use crate::GpuError;

/// Host-device traffic since the last `Backend::take_transfer_counts`: what
/// decides the speed of a GPU path on a real bus (each submission and each wait for a
/// read-back costs a round trip whatever its size).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TransferCounts {
    /// Bytes written into device buffers (`Queue::write_buffer`).
    pub up_bytes: u64,
    /// Bytes copied back to the host.
    pub down_bytes: u64,
    /// Command submissions.
    pub submits: u64,
    /// Waits for a read-back (host-device round trips).
    pub readbacks: u64,
    /// Nanoseconds the host spent blocked in those waits: the device's work (kernels and
    /// copies) as the host sees it.
    pub wait_ns: u64,
    /// Nanoseconds the host spent inside command submissions: a real GPU driver's work, and on
    /// Mesa lavapipe also the device's when it runs the commands within the submission. The
    /// rest of a call's time, outside waits and submissions, is host work.
    pub submit_ns: u64,
    /// Calls answered on the host instead, exactly, because their input exceeded a limit of
    /// the device (one binding's size, the steps a pair search may take per invocation): the
    /// host's time and not the device's went into them.
    pub host_fallbacks: u64,
}

/// Atomic [`TransferCounts`] of one device (kept in its context).
#[derive(Debug, Default)]
pub(crate) struct Traffic([AtomicU64; 7]);

impl Traffic {
    fn add(&self, k: usize, v: u64) {
        self.0[k].fetch_add(v, Ordering::Relaxed);
    }

    /// `bytes` written to the device.
    pub fn up(&self, bytes: u64) {
        self.add(0, bytes);
    }

    /// `bytes` read back after one wait.
    pub fn down(&self, bytes: u64) {
        self.add(1, bytes);
        self.add(3, 1);
    }

    /// One submission.
    pub fn submit(&self) {
        self.add(2, 1);
    }

    /// A wait for the device that blocked the host for `d`.
    pub fn waited(&self, d: std::time::Duration) {
        self.add(4, u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    }

    /// A submission that kept the host for `d`.
    pub fn submitted(&self, d: std::time::Duration) {
        self.add(5, u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    }

    /// A call answered on the host because its input exceeded a device limit.
    pub fn fell_back(&self) {
        self.add(6, 1);
    }

    /// The counts so far, reset to zero.
    pub fn take(&self) -> TransferCounts {
        let t = |k: usize| self.0[k].swap(0, Ordering::Relaxed);
        TransferCounts {
            up_bytes: t(0),
            down_bytes: t(1),
            submits: t(2),
            readbacks: t(3),
            wait_ns: t(4),
            submit_ns: t(5),
            host_fallbacks: t(6),
        }
    }
}

/// A storage buffer reallocated to the next power of two when too small.
pub(crate) struct DevBuf {
    buf: Option<wgpu::Buffer>,
    label: &'static str,
    usage: wgpu::BufferUsages,
}

impl DevBuf {
    /// A storage buffer (also a copy source and destination).
    pub fn storage(label: &'static str) -> Self {
        Self {
            buf: None,
            label,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
        }
    }

    /// A uniform buffer (slots of per-dispatch parameters).
    pub fn uniform(label: &'static str) -> Self {
        Self {
            buf: None,
            label,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        }
    }

    /// A host-mappable read-back buffer.
    pub fn readback(label: &'static str) -> Self {
        Self {
            buf: None,
            label,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        }
    }

    /// At least `bytes` (and 256) bytes; the contents are lost when it grows unless `keep`,
    /// in which case `encoder` copies the old contents over first. A buffer that fits one
    /// storage binding never grows past it (it is bound whole).
    pub fn fit(
        &mut self,
        ctx: &GpuContext,
        bytes: u64,
        keep: Option<&mut wgpu::CommandEncoder>,
    ) -> Result<&wgpu::Buffer, GpuError> {
        let need = bytes.max(256).next_multiple_of(4);
        if need > ctx.limits.max_buffer_size {
            return Err(GpuError::Limits(format!(
                "{} needs {need} bytes, max_buffer_size is {}",
                self.label, ctx.limits.max_buffer_size
            )));
        }
        let cap = self.buf.as_ref().map_or(0, wgpu::Buffer::size);
        if cap < need {
            let bind = ctx.limits.max_storage_buffer_binding_size & !3;
            let mut size = need
                .checked_next_power_of_two()
                .unwrap_or(need)
                .min(ctx.limits.max_buffer_size);
            if need <= bind {
                size = size.min(bind);
            }
            let new = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            });
            if let (Some(enc), Some(old)) = (keep, self.buf.as_ref()) {
                enc.copy_buffer_to_buffer(old, 0, &new, 0, Some(cap));
            }
            self.buf = Some(new);
        }
        self.get()
    }

    /// The buffer (after [`DevBuf::fit`]).
    pub fn get(&self) -> Result<&wgpu::Buffer, GpuError> {
        self.buf
            .as_ref()
            .ok_or_else(|| GpuError::Validation(format!("{} not allocated", self.label)))
    }
}

/// Checks that `binding` of `bytes` fits one storage binding.
pub(crate) fn check_binding(ctx: &GpuContext, what: &str, bytes: u64) -> Result<(), GpuError> {
    let max = ctx.limits.max_storage_buffer_binding_size;
    if bytes > max {
        return Err(GpuError::Limits(format!(
            "{what}: {bytes} bytes exceed max_storage_buffer_binding_size {max}"
        )));
    }
    Ok(())
}

/// Records one dispatch of `pipe` over `n` threads (64 per workgroup, the 2-D grid the shaders
/// flatten as `gid.x + gid.y * num_workgroups.x * 64`).
pub(crate) fn dispatch(
    ctx: &GpuContext,
    enc: &mut wgpu::CommandEncoder,
    pipe: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    n: u64,
) -> Result<(), GpuError> {
    if n == 0 {
        return Ok(());
    }
    let max = u64::from(ctx.limits.max_compute_workgroups_per_dimension);
    let groups = n.div_ceil(64);
    let x = groups.min(max);
    let y = groups.div_ceil(x);
    if y > max {
        return Err(GpuError::Limits(format!(
            "{n} threads exceed the dispatch grid"
        )));
    }
    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
    pass.set_pipeline(pipe);
    pass.set_bind_group(0, group, &[]);
    pass.dispatch_workgroups(x as u32, y as u32, 1);
    Ok(())
}

/// A bind group of `pipe`'s layout over `(binding, buffer)` pairs (whole buffers).
pub(crate) fn bind_group(
    ctx: &GpuContext,
    pipe: &wgpu::ComputePipeline,
    entries: &[(u32, &wgpu::Buffer)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = entries
        .iter()
        .map(|&(binding, b)| wgpu::BindGroupEntry {
            binding,
            resource: b.as_entire_binding(),
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipe.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// Writes `data` into `buf` at `offset` and counts it.
pub(crate) fn write(ctx: &GpuContext, buf: &wgpu::Buffer, offset: u64, data: &[u8]) {
    if !data.is_empty() {
        ctx.queue.write_buffer(buf, offset, data);
        ctx.traffic.up(data.len() as u64);
    }
}

/// Submits `enc` after copying `copies` (`(source, offset, bytes)`) into `staging` one after
/// the other at 256-byte aligned offsets, waits, and returns the copied bytes (counted).
/// Without copies it only submits.
pub(crate) fn submit_read(
    ctx: &GpuContext,
    enc: wgpu::CommandEncoder,
    staging: &mut DevBuf,
    copies: &[(&wgpu::Buffer, u64, u64)],
) -> Result<Vec<Vec<u8>>, GpuError> {
    submit_read_with(ctx, enc, staging, copies, |views| {
        views.iter().map(|v| v.to_vec()).collect()
    })
}

/// [`submit_read`] that hands `read` the copied bytes in place, while `staging` is mapped
/// (one slice per copy, a multiple of 4 bytes long), instead of copying them out.
pub(crate) fn submit_read_with<R>(
    ctx: &GpuContext,
    mut enc: wgpu::CommandEncoder,
    staging: &mut DevBuf,
    copies: &[(&wgpu::Buffer, u64, u64)],
    read: impl FnOnce(&[&[u8]]) -> R,
) -> Result<R, GpuError> {
    ctx.traffic.submit();
    if copies.is_empty() {
        ctx.submit(enc);
        return ctx.check().map(|()| read(&[]));
    }
    let mut ranges = Vec::with_capacity(copies.len());
    let mut end = 0u64;
    for &(_, _, bytes) in copies {
        let bytes = bytes.next_multiple_of(4);
        ranges.push((end, bytes));
        end = (end + bytes).next_multiple_of(256);
    }
    let staging = staging.fit(ctx, end, None)?;
    for (&(src, off, _), &(at, bytes)) in copies.iter().zip(&ranges) {
        if bytes > 0 {
            enc.copy_buffer_to_buffer(src, off, staging, at, Some(bytes));
        }
    }
    ctx.submit(enc);
    let end = end.max(4);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, ..end, move |r| {
        // The receiver outlives the poll below; a failed send cannot happen.
        let _ = tx.send(r);
    });
    ctx.wait()?;
    rx.recv()
        .map_err(|e| GpuError::Validation(format!("map callback lost: {e}")))?
        .map_err(|e| GpuError::Validation(format!("map failed: {e}")))?;
    let out = {
        let view = staging
            .get_mapped_range(..end)
            .map_err(|e| GpuError::Validation(format!("mapped range: {e}")))?;
        let views: Vec<&[u8]> = ranges
            .iter()
            .map(|&(at, bytes)| &view[at as usize..(at + bytes) as usize])
            .collect();
        read(&views)
    };
    staging.unmap();
    ctx.traffic.down(ranges.iter().map(|r| r.1).sum::<u64>());
    ctx.check()?;
    Ok(out)
}
