//! Frames kept on the device: a ring of the last few RGB8 frames that the letterbox uploaded
//! (`crate::detect::GpuDetect::letterbox_kept`), so that a later stage on the same device
//! (the ReID crops of `crate::appearance::reid::GpuCrops`) reads a frame there instead of
//! uploading it a second time. A [`DeviceFrame`] names one ring slot and the upload it holds;
//! once the ring has moved on and reused the slot, the handle is stale and its user uploads
//! the host's copy instead, so correctness never depends on how far the threads have got.

use std::sync::{Arc, Mutex};

use super::GpuContext;
use crate::GpuError;

/// Frames the ring holds: more than `track --source` has between its letterbox and its ReID
/// (reader, two channel places, detector, two more, tracker: 7).
const SLOTS: usize = 10;

/// The ring's buffers and which upload each slot holds.
#[derive(Default)]
struct Ring {
    bufs: Vec<Option<(wgpu::Buffer, u64)>>,
    serial: Vec<u64>,
    next: usize,
    uploads: u64,
}

/// The ring of recent frames of one device (see the module docs).
pub(crate) struct FrameRing {
    ctx: Arc<GpuContext>,
    ring: Mutex<Ring>,
}

/// A frame on the device: a slot of the detector's ring of kept frames and the upload it held
/// when the handle was made. Cheap to clone and to send between threads.
#[derive(Clone)]
pub struct DeviceFrame {
    ring: Arc<FrameRing>,
    slot: usize,
    serial: u64,
    bytes: u64,
}

impl std::fmt::Debug for DeviceFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceFrame")
            .field("slot", &self.slot)
            .field("serial", &self.serial)
            .field("bytes", &self.bytes)
            .finish()
    }
}

impl DeviceFrame {
    /// Size of the frame in bytes.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

/// Bytes copied for a frame of `bytes`: buffer copies move whole 4-byte words.
fn copy_len(bytes: u64) -> u64 {
    bytes.next_multiple_of(4).max(4)
}

fn poisoned() -> GpuError {
    GpuError::Validation("frame ring poisoned by an earlier panic".into())
}

impl FrameRing {
    /// An empty ring on `ctx`.
    pub(crate) fn new(ctx: Arc<GpuContext>) -> Arc<Self> {
        let ring = Ring {
            bufs: (0..SLOTS).map(|_| None).collect(),
            serial: vec![0; SLOTS],
            ..Ring::default()
        };
        Arc::new(Self {
            ctx,
            ring: Mutex::new(ring),
        })
    }

    /// The device the ring lives on.
    pub(crate) fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    /// Copies the first `bytes` bytes of `src` (a buffer of this device holding a frame just
    /// written) into the next slot, on the device, and returns its handle.
    pub(crate) fn keep(
        self: &Arc<Self>,
        src: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<DeviceFrame, GpuError> {
        let mut ring = self.ring.lock().map_err(|_| poisoned())?;
        let slot = ring.next;
        ring.next = (slot + 1) % SLOTS;
        let len = copy_len(bytes);
        if ring.bufs[slot].as_ref().is_none_or(|(_, cap)| *cap < len) {
            let buf = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("kept frame"),
                size: len,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            ring.bufs[slot] = Some((buf, len));
        }
        ring.uploads += 1;
        let serial = ring.uploads;
        ring.serial[slot] = serial;
        let (dst, _) = ring.bufs[slot].as_ref().expect("slot buffer created above");
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(src, 0, dst, 0, len);
        self.ctx.submit(enc);
        self.ctx.check()?;
        Ok(DeviceFrame {
            ring: Arc::clone(self),
            slot,
            serial,
            bytes,
        })
    }

    /// Copies `frame` into `dst` (a buffer of this device) in one submission made under the
    /// ring's lock, so no later upload can overwrite it first. `Ok(false)`: the frame is not
    /// from this ring, or its slot holds a later frame by now (nothing is copied).
    pub(crate) fn copy_out(
        &self,
        frame: &DeviceFrame,
        dst: &wgpu::Buffer,
    ) -> Result<bool, GpuError> {
        if !std::ptr::eq(Arc::as_ptr(&frame.ring), self) {
            return Ok(false);
        }
        let ring = self.ring.lock().map_err(|_| poisoned())?;
        let Some((src, _)) = ring.bufs[frame.slot].as_ref() else {
            return Ok(false);
        };
        if ring.serial[frame.slot] != frame.serial {
            return Ok(false);
        }
        let len = copy_len(frame.bytes);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(src, 0, dst, 0, len);
        self.ctx.submit(enc);
        self.ctx.check()?;
        Ok(true)
    }
}
