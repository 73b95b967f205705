//! GPU pre- and post-processing of YOLOv8 detection, on the device context, pipeline
//! builder and persistent buffers of [`crate::compute::gpu`]: `shaders/letterbox.wgsl` (Ultralytics
//! `LetterBox` with OpenCV `INTER_LINEAR` 8-bit fixed point, twin of
//! [`Letterbox::fill_chw`]) and `shaders/yolo_decode.wgsl` (YOLOv8 head decoding, twin of
//! [`decode_anchor`](decode::decode_anchor)).
//!
//! Both are bit exact with the CPU: the letterbox uploads the CPU's own integer taps and a
//! `v / 255` table, so only integer arithmetic runs on the device; the decode compacts the
//! surviving anchors through an atomic counter, and the host restores the CPU order (score
//! descending, anchor ascending) before the CPU's NMS and `scale_boxes`
//! ([`decode::finish`]). NMS runs in network-input pixels as in Ultralytics, so the boxes
//! are mapped back to the source only after it, on the host (at most `max_det` of them).

use std::sync::{Arc, Mutex};

use super::decode::{self, Candidate, Detection, HeadShape, NmsParams};
use super::letterbox::Letterbox;
use crate::compute::gpu::{
    DeviceFrame, FrameRing, GpuContext, GpuOptions, Resident, le_words, padded, pipeline,
};
use crate::{Error, GpuError, Result};

/// Threads per workgroup side of the letterbox (8 x 8) and of the decode (64).
const LB_SIDE: u32 = 8;
const DECODE_WG: u32 = 64;

/// Words of one candidate as `yolo_decode.wgsl` writes it.
const CAND_WORDS: usize = 8;

/// Uniform block of `letterbox.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct LbParams {
    src_w: u32,
    src_h: u32,
    dst_w: u32,
    dst_h: u32,
    new_w: u32,
    new_h: u32,
    left: u32,
    top: u32,
}

/// Uniform block of `yolo_decode.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct DecodeParams {
    num_anchors: u32,
    num_classes: u32,
    use_mask: u32,
    pad0: u32,
    conf: f32,
    pad: [f32; 3],
}

/// Letterbox and head decoding on a Vulkan device (its own device and pipelines). Device
/// buffers, bind groups and read-back buffers are kept between calls and only re-created when
/// a frame or head needs more room; the resize taps are uploaded again only when the frame
/// geometry changes. The letterbox and the decode have separate state, so one thread can
/// letterbox frame k+1 while another decodes frame k.
pub struct GpuDetect {
    ctx: Arc<GpuContext>,
    /// The frames [`GpuDetect::letterbox_kept`] keeps for later stages on this device.
    ring: Arc<FrameRing>,
    letterbox: wgpu::ComputePipeline,
    decode: wgpu::ComputePipeline,
    lb_state: Mutex<Resident<6>>,
    decode_state: Mutex<Resident<5>>,
}

/// Taps of every output coordinate of an axis, as `vec4<i32>` (`i0, i1, w0, w1`).
fn tap_table(src: u32, dst: u32) -> Vec<[i32; 4]> {
    (0..dst)
        .map(|d| Letterbox::taps(d, src, dst).words())
        .collect()
}

fn poisoned() -> Error {
    GpuError::Validation("detect state poisoned by an earlier panic".into()).into()
}

impl GpuDetect {
    /// Open a Vulkan adapter chosen by `opts` and build both pipelines.
    pub fn new(opts: &GpuOptions) -> Result<Self, GpuError> {
        let ctx = GpuContext::new(opts)?;
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let letterbox = pipeline(
            &ctx.device,
            "letterbox",
            include_str!("../../shaders/letterbox.wgsl"),
            "main",
        );
        let decode = pipeline(
            &ctx.device,
            "yolo_decode",
            include_str!("../../shaders/yolo_decode.wgsl"),
            "main",
        );
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(e.to_string()));
        }
        let ctx = Arc::new(ctx);
        Ok(Self {
            ring: FrameRing::new(Arc::clone(&ctx)),
            ctx,
            letterbox,
            decode,
            lb_state: Mutex::default(),
            decode_state: Mutex::default(),
        })
    }

    /// The adapter's description (name, backend, device type).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.ctx.info
    }

    /// The ring of frames that [`Self::letterbox_kept`] keeps on this device.
    pub(crate) fn frames(&self) -> &Arc<FrameRing> {
        &self.ring
    }

    /// GPU twin of [`Letterbox::fill_chw`]: letterboxes the RGB8 image `rgb` into `out`
    /// (CHW, `3 * dst_h * dst_w` floats), bit for bit the CPU result.
    pub fn letterbox(&self, lb: &Letterbox, rgb: &[u8], out: &mut [f32]) -> Result<()> {
        self.letterbox_inner(lb, rgb, out, false).map(|_| ())
    }

    /// [`Self::letterbox`], keeping the uploaded frame on the device (a device-side copy into
    /// a ring of recent frames) for the ReID crops of a `GpuCrops` on this device
    /// (`GpuCrops::on_device_of`), which then read it there instead of uploading it again.
    pub fn letterbox_kept(
        &self,
        lb: &Letterbox,
        rgb: &[u8],
        out: &mut [f32],
    ) -> Result<DeviceFrame> {
        self.letterbox_inner(lb, rgb, out, true)?
            .ok_or_else(|| GpuError::Validation("letterbox kept no frame".into()).into())
    }

    fn letterbox_inner(
        &self,
        lb: &Letterbox,
        rgb: &[u8],
        out: &mut [f32],
        keep: bool,
    ) -> Result<Option<DeviceFrame>> {
        let src_len = lb.src_w as usize * lb.src_h as usize * 3;
        let plane = lb.dst_w as usize * lb.dst_h as usize;
        if rgb.len() != src_len || out.len() != 3 * plane {
            return Err(Error::Invalid(format!(
                "gpu letterbox: buffers of {} and {} values, expected {src_len} and {}",
                rgb.len(),
                out.len(),
                3 * plane
            )));
        }
        let params = LbParams {
            src_w: lb.src_w,
            src_h: lb.src_h,
            dst_w: lb.dst_w,
            dst_h: lb.dst_h,
            new_w: lb.new_w,
            new_h: lb.new_h,
            left: lb.left,
            top: lb.top,
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let out_bytes = std::mem::size_of_val(out);
        let mut res = self.lb_state.lock().map_err(|_| poisoned())?;
        res.fit(
            &self.ctx,
            [
                "lb params",
                "lb rgb",
                "lb x taps",
                "lb y taps",
                "lb lut",
                "lb out",
            ],
            [
                padded(std::mem::size_of::<LbParams>()),
                padded(rgb.len()),
                padded(lb.new_w as usize * 16),
                padded(lb.new_h as usize * 16),
                padded(256 * 4),
                padded(out_bytes),
            ],
            [
                wgpu::BufferUsages::UNIFORM,
                storage | wgpu::BufferUsages::COPY_SRC,
                storage,
                storage,
                storage,
                storage | wgpu::BufferUsages::COPY_SRC,
            ],
            padded(out_bytes),
        )?;
        let key = [lb.src_w, lb.src_h, lb.new_w, lb.new_h];
        if res.key != Some(key) {
            // New buffers or new geometry: upload the constant inputs again.
            let lut: Vec<f32> = (0..=255u8).map(|v| f32::from(v) / 255.0).collect();
            let xt = tap_table(lb.src_w, lb.new_w);
            res.write(&self.ctx, 2, bytemuck::cast_slice(&xt))?;
            let yt = tap_table(lb.src_h, lb.new_h);
            res.write(&self.ctx, 3, bytemuck::cast_slice(&yt))?;
            res.write(&self.ctx, 4, bytemuck::cast_slice(&lut))?;
            res.key = Some(key);
        }
        // Padding offsets can change with the same resize (another destination size).
        res.write(&self.ctx, 0, bytemuck::bytes_of(&params))?;
        res.write(&self.ctx, 1, rgb)?;
        let groups = (lb.dst_w.div_ceil(LB_SIDE), lb.dst_h.div_ceil(LB_SIDE));
        let copies = [(5, out_bytes as u64)];
        res.run(&self.ctx, &self.letterbox, groups, &copies, |parts| {
            for (o, w) in out.iter_mut().zip(le_words(parts[0])) {
                *o = f32::from_bits(w);
            }
        })?;
        if !keep {
            return Ok(None);
        }
        let src = res
            .buffer(1)
            .ok_or_else(|| GpuError::Validation("letterbox frame buffer missing".into()))?;
        Ok(Some(self.ring.keep(src, rgb.len() as u64)?))
    }

    /// GPU twin of [`decode::decode_candidates`]: the same candidates, sorted by score
    /// descending then anchor ascending (the order the CPU's stable sort in [`decode::nms`]
    /// gives them).
    pub fn candidates(
        &self,
        out: &[f32],
        head: HeadShape,
        conf: f32,
        class_mask: Option<&[bool]>,
    ) -> Result<Vec<Candidate>> {
        head.check(out)?;
        let n = u32::try_from(head.num_anchors)
            .map_err(|_| GpuError::Limits(format!("{} anchors", head.num_anchors)))?;
        let params = DecodeParams {
            num_anchors: n,
            num_classes: head.num_classes as u32,
            use_mask: u32::from(class_mask.is_some()),
            pad0: 0,
            conf,
            pad: [0.0; 3],
        };
        let mask: Vec<u32> = (0..head.num_classes)
            .map(|c| u32::from(class_mask.is_none_or(|m| m.get(c).copied().unwrap_or(false))))
            .collect();
        let storage = wgpu::BufferUsages::STORAGE;
        let rw = storage | wgpu::BufferUsages::COPY_SRC;
        let cand_bytes = head.num_anchors * CAND_WORDS * 4;
        let mut res = self.decode_state.lock().map_err(|_| poisoned())?;
        res.fit(
            &self.ctx,
            [
                "decode params",
                "decode head",
                "decode mask",
                "decode count",
                "decode cands",
            ],
            [
                padded(std::mem::size_of::<DecodeParams>()),
                padded(std::mem::size_of_val(out)),
                padded(mask.len() * 4),
                padded(4),
                padded(cand_bytes),
            ],
            [wgpu::BufferUsages::UNIFORM, storage, storage, rw, rw],
            256 + padded(cand_bytes),
        )?;
        res.write(&self.ctx, 0, bytemuck::bytes_of(&params))?;
        res.write(&self.ctx, 1, bytemuck::cast_slice(out))?;
        res.write(&self.ctx, 2, bytemuck::cast_slice(&mask))?;
        res.write(&self.ctx, 3, &[0; 4])?;
        let wgs = n.div_ceil(DECODE_WG);
        let max = self.ctx.limits.max_compute_workgroups_per_dimension.max(1);
        let groups = (wgs.min(max), wgs.div_ceil(max));
        let copies = [(3, 4), (4, cand_bytes as u64)];
        let mut rows = res.run(&self.ctx, &self.decode, groups, &copies, |parts| {
            let count = (le_words(parts[0]).next().unwrap_or(0) as usize).min(head.num_anchors);
            let used = (count * CAND_WORDS * 4).min(parts[1].len());
            let words: Vec<u32> = le_words(&parts[1][..used]).collect();
            words
                .chunks_exact(CAND_WORDS)
                .map(|w| {
                    let f = |i: usize| f32::from_bits(w[i]);
                    let cand = Candidate {
                        xyxy: [f(0), f(1), f(2), f(3)],
                        score: f(4),
                        class: w[5] as usize,
                    };
                    (w[6], cand)
                })
                .collect::<Vec<(u32, Candidate)>>()
        })?;
        rows.sort_by(|a, b| b.1.score.total_cmp(&a.1.score).then(a.0.cmp(&b.0)));
        Ok(rows.into_iter().map(|(_, c)| c).collect())
    }

    /// GPU twin of [`decode::postprocess`]: GPU decode, then the CPU NMS and box mapping.
    pub fn postprocess(
        &self,
        out: &[f32],
        head: HeadShape,
        letterbox: &Letterbox,
        params: NmsParams,
        class_mask: Option<&[bool]>,
    ) -> Result<Vec<Detection>> {
        let cands = self.candidates(out, head, params.conf, class_mask)?;
        Ok(decode::finish(cands, letterbox, params))
    }
}
