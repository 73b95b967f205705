//! Persistent device buffers: a fixed set of storage slots that live as long as the
//! backend and grow by doubling (never shrink), one read-back staging buffer and one
//! uniform buffer. Each call uploads only its own inputs (gathered rows for update,
//! gating and EMA) and reads back only its outputs. Structure after the wgpu
//! `hello_compute` example (storage + `MAP_READ` staging + `copy_buffer_to_buffer`).

use super::context::GpuContext;
use crate::GpuError;

/// Number of storage slots: 5 scratch slots (the most any kernel binds) and the two
/// resident track-state slots [`MEANS`] and [`COVS`].
pub(crate) const SLOTS: usize = 7;

/// Resident slot of the track means (predict only; its content mirrors the shadow).
pub(crate) const MEANS: usize = 5;

/// Resident slot of the track covariances (predict only).
pub(crate) const COVS: usize = 6;

/// Unchanged items tolerated inside one coalesced upload run.
const GAP: usize = 8;

/// Smallest allocation, so that even empty inputs can be bound.
const MIN_BYTES: u64 = 256;

/// A buffer that is reallocated to the next power of two when too small.
pub(crate) struct GrowBuffer {
    buf: Option<wgpu::Buffer>,
    /// Bytes written by the last upload (what a whole-buffer binding covers).
    pub len: u64,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GrowBuffer {
    /// An unallocated buffer with `usage`.
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            buf: None,
            len: 0,
            usage,
            label,
        }
    }

    /// Make sure at least `bytes` are allocated; returns the buffer.
    pub fn reserve(&mut self, ctx: &GpuContext, bytes: u64) -> Result<&wgpu::Buffer, GpuError> {
        let need = bytes.max(MIN_BYTES);
        if need > ctx.limits.max_buffer_size {
            return Err(GpuError::Limits(format!(
                "{} needs {need} bytes, max_buffer_size is {}",
                self.label, ctx.limits.max_buffer_size
            )));
        }
        let cap = self.buf.as_ref().map_or(0, |b| b.size());
        if cap < need {
            let size = need
                .checked_next_power_of_two()
                .unwrap_or(need)
                .min(ctx.limits.max_buffer_size)
                .max(cap.saturating_mul(2).min(ctx.limits.max_buffer_size));
            self.buf = Some(ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buf
            .as_ref()
            .ok_or_else(|| GpuError::Validation(format!("{} not allocated", self.label)))
    }

    /// The allocated buffer (after [`GrowBuffer::reserve`]).
    pub fn get(&self) -> Result<&wgpu::Buffer, GpuError> {
        self.buf
            .as_ref()
            .ok_or_else(|| GpuError::Validation(format!("{} not allocated", self.label)))
    }
}

/// The backend's persistent buffers.
pub(crate) struct Buffers {
    /// Storage slots, bound by the kernels as inputs and outputs.
    slots: Vec<GrowBuffer>,
    staging: GrowBuffer,
    /// Per-dispatch parameters (one `Params` block).
    pub uniform: wgpu::Buffer,
}

impl Buffers {
    /// Allocate the uniform buffer; storage is allocated on first use.
    pub fn new(ctx: &GpuContext) -> Self {
        let storage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC;
        const LABELS: [&str; SLOTS] =
            ["slot0", "slot1", "slot2", "slot3", "slot4", "means", "covs"];
        Self {
            slots: LABELS.iter().map(|l| GrowBuffer::new(l, storage)).collect(),
            staging: GrowBuffer::new(
                "staging",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            uniform: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("params"),
                size: std::mem::size_of::<super::exec::Params>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }

    /// Slot `slot`, or a typed error for a bad index.
    pub fn slot(&self, slot: usize) -> Result<&GrowBuffer, GpuError> {
        self.slots
            .get(slot)
            .ok_or_else(|| GpuError::Validation(format!("no buffer slot {slot}")))
    }

    /// Upload `data` into slot `slot` (growing it); empty data only reserves.
    pub fn upload(&mut self, ctx: &GpuContext, slot: usize, data: &[u8]) -> Result<(), GpuError> {
        let s = slot_mut(&mut self.slots, slot)?;
        let buf = s.reserve(ctx, data.len() as u64)?;
        super::devbuf::write(ctx, buf, 0, data);
        s.len = data.len() as u64;
        Ok(())
    }

    /// Resident upload: write only the `item`-byte items of `data` that differ from
    /// `shadow` (what the slot holds now), coalescing nearby runs; everything when the
    /// length differs or the buffer had to grow. Returns the bytes written.
    pub fn upload_changed(
        &mut self,
        ctx: &GpuContext,
        slot: usize,
        data: &[u8],
        item: usize,
        shadow: &[u8],
    ) -> Result<u64, GpuError> {
        let s = slot_mut(&mut self.slots, slot)?;
        let before = s.buf.as_ref().map_or(0, |b| b.size());
        s.len = data.len() as u64;
        let buf = s.reserve(ctx, data.len() as u64)?;
        if item == 0 || shadow.len() != data.len() || buf.size() != before {
            super::devbuf::write(ctx, buf, 0, data);
            return Ok(data.len() as u64);
        }
        let n = data.len() / item;
        let same = |i: usize| data[i * item..(i + 1) * item] == shadow[i * item..(i + 1) * item];
        let (mut written, mut i) = (0u64, 0usize);
        while i < n {
            if same(i) {
                i += 1;
                continue;
            }
            // Extend the run while another changed item follows within GAP items.
            let (start, mut end) = (i, i + 1);
            while let Some(k) = (end..(end + GAP).min(n)).find(|&k| !same(k)) {
                end = k + 1;
            }
            let bytes = &data[start * item..end * item];
            super::devbuf::write(ctx, buf, (start * item) as u64, bytes);
            written += bytes.len() as u64;
            i = end;
        }
        Ok(written)
    }

    /// Reserve `bytes` of output in slot `slot` (contents undefined until a kernel writes).
    pub fn output(&mut self, ctx: &GpuContext, slot: usize, bytes: u64) -> Result<(), GpuError> {
        let s = slot_mut(&mut self.slots, slot)?;
        s.reserve(ctx, bytes)?;
        s.len = bytes;
        Ok(())
    }

    /// Copy the first `dst.len()` bytes of slot `slot` back to the host (waits).
    pub fn read(&mut self, ctx: &GpuContext, slot: usize, dst: &mut [u8]) -> Result<(), GpuError> {
        let bytes = dst.len() as u64;
        if bytes == 0 {
            return ctx.check();
        }
        let src = slot_mut(&mut self.slots, slot)?.get()?;
        let staging = self.staging.reserve(ctx, bytes)?;
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("read"),
            });
        enc.copy_buffer_to_buffer(src, 0, staging, 0, Some(bytes));
        ctx.submit(enc);
        ctx.traffic.submit();
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
            // The receiver outlives the poll below; a failed send cannot happen.
            let _ = tx.send(r);
        });
        ctx.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Validation(format!("map callback lost: {e}")))?
            .map_err(|e| GpuError::Validation(format!("map failed: {e}")))?;
        {
            let view = staging
                .get_mapped_range(0..bytes)
                .map_err(|e| GpuError::Validation(format!("mapped range: {e}")))?;
            dst.copy_from_slice(&view);
        }
        staging.unmap();
        ctx.traffic.down(bytes);
        ctx.check()
    }
}

/// Slot `slot`, or a typed error for a bad index.
fn slot_mut(slots: &mut [GrowBuffer], slot: usize) -> Result<&mut GrowBuffer, GpuError> {
    slots
        .get_mut(slot)
        .ok_or_else(|| GpuError::Validation(format!("no buffer slot {slot}")))
}
