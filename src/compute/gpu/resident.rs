//! Device buffers that persist between calls of one compute pipeline: `N` bindings, a
//! read-back buffer and the bind group over them, re-created only when a call needs more room
//! (the pattern of wgpu's examples: allocate once, `Queue::write_buffer` per frame).

use super::context::GpuContext;
use crate::{GpuError, Result};

/// Buffers bound to bindings `0..N` of one pipeline, a read-back buffer, the bind group over
/// them and the geometry the constant inputs were uploaded for.
pub struct Resident<const N: usize> {
    bufs: [Option<wgpu::Buffer>; N],
    staging: Option<wgpu::Buffer>,
    group: Option<wgpu::BindGroup>,
    /// The geometry the constant inputs were last uploaded for (kept by the caller).
    pub key: Option<[u32; 4]>,
}

impl<const N: usize> Default for Resident<N> {
    fn default() -> Self {
        Self {
            bufs: std::array::from_fn(|_| None),
            staging: None,
            group: None,
            key: None,
        }
    }
}

/// The little-endian 32-bit words of read-back bytes (which need not be aligned).
pub(crate) fn le_words(bytes: &[u8]) -> impl Iterator<Item = u32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Bytes of a buffer for `len` bytes of content: at least 256 (so that empty inputs can be
/// bound), a multiple of 4.
pub fn padded(len: usize) -> u64 {
    len.max(256).next_multiple_of(4) as u64
}

impl<const N: usize> Resident<N> {
    /// Makes `self` hold buffers of at least `sizes[i]` bytes with `usages[i]`, and a read-back
    /// buffer of `staging` bytes. Re-creating any binding drops the bind group and clears
    /// [`key`](Self::key), since the new buffer holds no data yet.
    pub fn fit(
        &mut self,
        ctx: &GpuContext,
        labels: [&str; N],
        sizes: [u64; N],
        usages: [wgpu::BufferUsages; N],
        staging: u64,
    ) -> Result<()> {
        let max = ctx.limits.max_storage_buffer_binding_size;
        for i in 0..N {
            if sizes[i] > max {
                return Err(GpuError::Limits(format!(
                    "{}: {} bytes exceed max_storage_buffer_binding_size {max}",
                    labels[i], sizes[i]
                ))
                .into());
            }
            if self.bufs[i].as_ref().is_none_or(|b| b.size() < sizes[i]) {
                self.bufs[i] = Some(ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(labels[i]),
                    size: sizes[i],
                    usage: usages[i] | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
                self.group = None;
                self.key = None;
            }
        }
        if self.staging.as_ref().is_none_or(|b| b.size() < staging) {
            self.staging = Some(ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("resident read-back"),
                size: staging,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        Ok(())
    }

    /// The buffer of binding `slot`, once [`Self::fit`] made it.
    pub fn buffer(&self, slot: usize) -> Option<&wgpu::Buffer> {
        self.bufs.get(slot)?.as_ref()
    }

    /// Writes `bytes` at the start of binding `slot` (zero-padded to 4 bytes).
    pub fn write(&self, ctx: &GpuContext, slot: usize, bytes: &[u8]) -> Result<()> {
        let buf = self.bufs[slot]
            .as_ref()
            .ok_or_else(|| GpuError::Validation(format!("binding {slot} not allocated")))?;
        let whole = bytes.len() / 4 * 4;
        if whole > 0 {
            ctx.queue.write_buffer(buf, 0, &bytes[..whole]);
        }
        if whole < bytes.len() {
            let mut tail = [0u8; 4];
            tail[..bytes.len() - whole].copy_from_slice(&bytes[whole..]);
            ctx.queue.write_buffer(buf, whole as u64, &tail);
        }
        Ok(())
    }

    /// Dispatches `pipe` over `groups` with these buffers, copies `copies` (binding, bytes;
    /// packed one after the other at 256-byte aligned offsets) into the read-back buffer and
    /// hands the copied ranges, still mapped, to `read`.
    pub fn run<R>(
        &mut self,
        ctx: &GpuContext,
        pipe: &wgpu::ComputePipeline,
        groups: (u32, u32),
        copies: &[(usize, u64)],
        read: impl FnOnce(&[&[u8]]) -> R,
    ) -> Result<R> {
        let dev = &ctx.device;
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        if groups.0 > max || groups.1 > max {
            return Err(GpuError::Limits(format!("dispatch {groups:?} exceeds {max}")).into());
        }
        let bufs: Vec<&wgpu::Buffer> = self.bufs.iter().flatten().collect();
        let staging = self.staging.as_ref();
        let (Some(staging), true) = (staging, bufs.len() == N) else {
            return Err(GpuError::Validation("resident buffers not allocated".into()).into());
        };
        let group = self.group.get_or_insert_with(|| {
            let entries: Vec<wgpu::BindGroupEntry> = bufs
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: b.as_entire_binding(),
                })
                .collect();
            dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &pipe.get_bind_group_layout(0),
                entries: &entries,
            })
        });
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(pipe);
            pass.set_bind_group(0, &*group, &[]);
            pass.dispatch_workgroups(groups.0.max(1), groups.1.max(1), 1);
        }
        let mut ranges = Vec::new();
        let mut offset = 0;
        for &(slot, bytes) in copies {
            let bytes = bytes.next_multiple_of(4).max(4);
            enc.copy_buffer_to_buffer(bufs[slot], 0, staging, offset, Some(bytes));
            ranges.push((offset, bytes));
            offset = (offset + bytes).next_multiple_of(256);
        }
        ctx.submit(enc);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, ..offset.max(4), move |r| {
            // The receiver outlives the poll below; a failed send cannot happen.
            let _ = tx.send(r);
        });
        ctx.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Validation(format!("map callback lost: {e}")))?
            .map_err(|e| GpuError::Validation(format!("map failed: {e}")))?;
        let out = {
            let view = staging
                .get_mapped_range(..offset.max(4))
                .map_err(|e| GpuError::Validation(format!("mapped range: {e}")))?;
            let parts: Vec<&[u8]> = ranges
                .iter()
                .map(|&(o, n)| &view[o as usize..(o + n) as usize])
                .collect();
            read(&parts)
        };
        staging.unmap();
        ctx.check()?;
        Ok(out)
    }
}
