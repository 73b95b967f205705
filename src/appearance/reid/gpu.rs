//! GPU ReID crops: `shaders/reid_crop.wgsl`, the WGSL twin of [`crop::fill_batch`], on the
//! device context, pipeline builder and persistent buffers of [`crate::compute::gpu`]. All
//! boxes of a frame are cropped in one dispatch (more only when the batch tensor would exceed
//! the device's storage-binding limit). The kernel gets the CPU's own integer taps and
//! normalisation table, so only integer arithmetic and table look-ups run on the device and
//! the output is bit for bit the CPU's.
//!
//! Made with [`GpuCrops::on_device_of`] a detector's [`GpuDetect`], the crops share its device
//! and read each frame from the ring that [`GpuDetect::letterbox_kept`] filled
//! ([`GpuCrops::crops_from`]): the frame crosses the bus once, for the letterbox.

use std::sync::{Arc, Mutex};

use super::crop::{self, CropRect, NormTable};
use crate::compute::gpu::{
    DeviceFrame, FrameRing, GpuContext, GpuOptions, Resident, le_words, padded, pipeline,
};
use crate::detect::GpuDetect;
use crate::{Error, GpuError, Result};

/// Threads per workgroup (one per output pixel of one box).
const WG: u32 = 64;

/// Uniform block of `reid_crop.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct CropParams {
    src_w: u32,
    out_w: u32,
    out_h: u32,
    boxes: u32,
}

/// ReID crops on a Vulkan device (its own, or a detector's); buffers are kept between frames
/// and re-created only when a frame or batch needs more room.
pub struct GpuCrops {
    ctx: Arc<GpuContext>,
    /// The detector's ring of kept frames, when on its device.
    ring: Option<Arc<FrameRing>>,
    pipe: wgpu::ComputePipeline,
    state: Mutex<Resident<6>>,
}

impl GpuCrops {
    /// Opens a Vulkan adapter chosen by `opts` and builds the pipeline.
    pub fn new(opts: &GpuOptions) -> Result<Self, GpuError> {
        Self::build(Arc::new(GpuContext::new(opts)?), None)
    }

    /// On the device of `detect`, reading the frames its [`GpuDetect::letterbox_kept`] keeps.
    pub fn on_device_of(detect: &GpuDetect) -> Result<Self, GpuError> {
        let ring = Arc::clone(detect.frames());
        Self::build(Arc::clone(ring.context()), Some(ring))
    }

    fn build(ctx: Arc<GpuContext>, ring: Option<Arc<FrameRing>>) -> Result<Self, GpuError> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let src = include_str!("../../../shaders/reid_crop.wgsl");
        let pipe = pipeline(&ctx.device, "reid_crop", src, "main");
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(e.to_string()));
        }
        Ok(Self {
            ctx,
            ring,
            pipe,
            state: Mutex::default(),
        })
    }

    /// The adapter's description (name, backend, device type).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.ctx.info
    }

    /// GPU twin of [`crop::fill_batch`]: the `[boxes, 3, H, W]` batch tensor of the crops of
    /// `boxes` (tlwh) in the RGB8 frame `rgb` of `size`, written into `out`.
    pub fn crops(
        &self,
        rgb: &[u8],
        size: (u32, u32),
        boxes: &[[f32; 4]],
        out_size: (u32, u32),
        table: &NormTable,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.crops_inner(None, rgb, size, boxes, (out_size, table), out)
    }

    /// [`Self::crops`] of a frame the detector kept on this device: read there (a device-side
    /// copy, nothing uploaded) while its ring slot still holds it, else uploaded from `rgb`,
    /// the host's copy of the same frame. Returns whether the device's copy was used.
    pub fn crops_from(
        &self,
        frame: &DeviceFrame,
        rgb: &[u8],
        size: (u32, u32),
        boxes: &[[f32; 4]],
        (out_size, table): ((u32, u32), &NormTable),
        out: &mut Vec<f32>,
    ) -> Result<bool> {
        let mut used = false;
        self.crops_inner(
            Some((frame, &mut used)),
            rgb,
            size,
            boxes,
            (out_size, table),
            out,
        )?;
        Ok(used)
    }

    fn crops_inner(
        &self,
        frame: Option<(&DeviceFrame, &mut bool)>,
        rgb: &[u8],
        size: (u32, u32),
        boxes: &[[f32; 4]],
        (out_size, table): ((u32, u32), &NormTable),
        out: &mut Vec<f32>,
    ) -> Result<()> {
        crop::check_frame(rgb, size.0, size.1)?;
        let rects = boxes
            .iter()
            .map(|&b| CropRect::new(b, size.0, size.1))
            .collect::<Result<Vec<_>>>()?;
        let per_box = 3 * out_size.0 as usize * out_size.1 as usize;
        out.resize(per_box * boxes.len(), 0.0);
        if boxes.is_empty() {
            return Ok(());
        }
        let limit = self.ctx.limits.max_storage_buffer_binding_size as usize;
        let groups_max = self.ctx.limits.max_compute_workgroups_per_dimension as usize;
        let chunk = (limit / (per_box * 4)).min(groups_max).max(1);
        let mut state = self.state.lock().map_err(|_| {
            Error::from(GpuError::Validation(
                "crop state poisoned by an earlier panic".into(),
            ))
        })?;
        // Buffers for the largest (first) dispatch; the frame and table go up once per call.
        self.fit(
            &mut state,
            rgb.len(),
            chunk.min(rects.len()) * per_box,
            out_size,
        )?;
        let flat: Vec<f32> = table.0.iter().flatten().copied().collect();
        let on_device = match (frame, &self.ring, state.buffer(1)) {
            (Some((f, used)), Some(ring), Some(dst)) if f.bytes() == rgb.len() as u64 => {
                *used = ring.copy_out(f, dst)?;
                *used
            }
            _ => false,
        };
        if !on_device {
            state.write(&self.ctx, 1, rgb)?;
        }
        state.write(&self.ctx, 4, bytemuck::cast_slice(&flat))?;
        for (rects, dst) in rects.chunks(chunk).zip(out.chunks_mut(chunk * per_box)) {
            self.run(&mut state, size.0, rects, out_size, dst)?;
        }
        Ok(())
    }

    /// Makes `res` hold a frame of `rgb_len` bytes and the taps and output of `values` output
    /// floats (whole crops of `out_w x out_h`).
    fn fit(
        &self,
        res: &mut Resident<6>,
        rgb_len: usize,
        values: usize,
        (out_w, out_h): (u32, u32),
    ) -> Result<()> {
        let boxes = values / (3 * out_w as usize * out_h as usize);
        let out_bytes = values * 4;
        let storage = wgpu::BufferUsages::STORAGE;
        res.fit(
            &self.ctx,
            [
                "crop params",
                "crop rgb",
                "crop x taps",
                "crop y taps",
                "crop norm",
                "crop out",
            ],
            [
                padded(std::mem::size_of::<CropParams>()),
                padded(rgb_len),
                padded(boxes * out_w as usize * 16),
                padded(boxes * out_h as usize * 16),
                padded(768 * 4),
                padded(out_bytes),
            ],
            [
                wgpu::BufferUsages::UNIFORM,
                storage,
                storage,
                storage,
                storage,
                storage | wgpu::BufferUsages::COPY_SRC,
            ],
            padded(out_bytes),
        )
    }

    /// One dispatch over `rects` (at most the boxes `res` was fitted for), into `out`.
    fn run(
        &self,
        res: &mut Resident<6>,
        src_w: u32,
        rects: &[CropRect],
        (out_w, out_h): (u32, u32),
        out: &mut [f32],
    ) -> Result<()> {
        let xt: Vec<[i32; 4]> = rects
            .iter()
            .flat_map(|r| (0..out_w).map(move |d| r.x_tap(d, out_w).words()))
            .collect();
        let yt: Vec<[i32; 4]> = rects
            .iter()
            .flat_map(|r| (0..out_h).map(move |d| r.y_tap(d, out_h).words()))
            .collect();
        let params = CropParams {
            src_w,
            out_w,
            out_h,
            boxes: rects.len() as u32,
        };
        res.write(&self.ctx, 0, bytemuck::bytes_of(&params))?;
        res.write(&self.ctx, 2, bytemuck::cast_slice(&xt))?;
        res.write(&self.ctx, 3, bytemuck::cast_slice(&yt))?;
        let groups = ((out_w * out_h).div_ceil(WG), rects.len() as u32);
        let bytes = std::mem::size_of_val(out) as u64;
        res.run(&self.ctx, &self.pipe, groups, &[(5, bytes)], |parts| {
            for (o, w) in out.iter_mut().zip(le_words(parts[0])) {
                *o = f32::from_bits(w);
            }
        })
    }
}
