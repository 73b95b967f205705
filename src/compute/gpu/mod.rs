//! wgpu backend: every [`Backend`](super::Backend) method as a WGSL compute kernel
//! (`shaders/`), with the structure of the wgpu `hello_compute` example: `context`
//! (instance / adapter / device), `pipelines` (compiled once per device) and
//! `buffers` (persistent, doubling storage), plus `exec` (chunked dispatch) and
//! `backend` (the trait implementation), and `resident` (buffers and a bind group kept
//! between calls of one pipeline). The context, the pipeline builder and the resident buffers
//! are also the building blocks of the crate's other GPU code, which `compute` does not know.
//!
//! Two data flows for the track state:
//!
//! * **On the device** (the default; `state`): each [`TrackBatch`]'s means and covariances
//!   stay in device buffers between frames. A predict reads back only the means (32 bytes a
//!   track), an update gathers, updates and scatters the matched tracks on the device and reads
//!   back their means; the host's removals and moves become a gather on the device, its new
//!   tracks and edits the only uploads. Host code that needs covariances (camera-motion warps,
//!   the appearance trackers' gates, OC-SORT's re-update) asks for them with
//!   [`Backend::fetch`](super::Backend::fetch).
//! * **On the host** ([`GpuOptions::host_state`], what `--backend auto` uses so that a failing
//!   device hands every track to the CPU): each call gathers the rows a kernel needs, uploads
//!   them (predict only the tracks whose bytes changed) and writes the results back.
//!
//! Sparse IoU (`pairs`) runs on the device: a uniform grid built by counting sort, the IoU of
//! candidate pairs only and a compacted pair list, so that a crowd's frame never moves a
//! `tracks x detections` matrix. [`TransferCounts`] counts every byte and round trip.
//!
//! Detections are converted to measurements on the host with the CPU's own
//! `MotionModel::measurement`: computed in WGSL, xysr areas of far-away boxes differed from
//! the CPU by 2e-4 relative on lavapipe (the shader compiler may treat `(x + w) - x` as
//! `w`). The kernels mirror the CPU operation order; results agree to f32 rounding
//! (Vulkan allows a few ULP on `/` and `sqrt` and may contract to FMA).

mod backend;
mod batched;
mod blocks;
mod buffers;
mod context;
mod cosine;
mod devbuf;
mod exec;
mod frames;
mod pairs;
mod pipelines;
mod resident;
mod rows;
mod state;

pub(crate) use context::GpuContext;
pub use context::{GpuOptions, device_label};
pub use devbuf::TransferCounts;
pub use frames::DeviceFrame;
pub(crate) use frames::FrameRing;
pub(crate) use pipelines::pipeline;
pub use pipelines::{
    EMA_WGSL, GATE_FACTOR_WGSL, GATING_WGSL, IOU_PAIRS_WGSL, IOU_WGSL, L2NORM_WGSL, ROWS_WGSL,
};
pub(crate) use resident::{Resident, le_words, padded};

use std::time::Instant;

use super::BoxPair;
use crate::motion::{MotionModel, TrackBatch};
use crate::{GpuError, Result};
use buffers::{Buffers, COVS, MEANS};
use exec::{Params, bind, run};
use pipelines::Pipelines;

/// One batch of a (multi-stream) predict dispatch, as `kalman_predict.wgsl` reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct PredictSeg {
    start: u32,
    end: u32,
    model: u32,
    pad0: u32,
    wp: f32,
    wv: f32,
    pad1: f32,
    pad2: f32,
}

/// One `(a, b)` pair of a segmented IoU dispatch, as `iou.wgsl` reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct IouSeg {
    a_off: u32,
    b_off: u32,
    cols: u32,
    out_off: u32,
}

/// Kernel code of a motion model: `(xysr flag, position weight, velocity weight, nsa)`.
fn model_code(m: &MotionModel) -> (u32, f32, f32, bool) {
    match m {
        MotionModel::Xyah(p) => (0, p.std_weight_position, p.std_weight_velocity, p.nsa),
        MotionModel::Xysr => (1, 0.0, 0.0, false),
    }
}

/// `x` as a shader index, or a typed limit error.
fn idx(x: usize) -> Result<u32, GpuError> {
    u32::try_from(x).map_err(|_| GpuError::Limits(format!("index {x} exceeds u32")))
}

/// Host time spent moving data since the last [`GpuBackend::take_transfer_times`]:
/// `upload` in `write_buffer` (the copy into wgpu's staging memory; the device-side copy
/// runs with the next submit), `readback` in copying the outputs back, which waits for the
/// kernels submitted before it (so it includes their execution: without timestamp queries
/// the kernel time cannot be separated from it). The rest of a call is host gathering,
/// encoding and submission.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransferTimes {
    /// Time in uploads.
    pub upload: std::time::Duration,
    /// Time in read-backs.
    pub readback: std::time::Duration,
}

/// The wgpu compute backend (Vulkan only; Mesa lavapipe works).
pub struct GpuBackend {
    ctx: GpuContext,
    pipes: Pipelines,
    bufs: Buffers,
    /// Bytes of the means and covariances the resident slots hold (empty: unknown).
    shadow: (Vec<u8>, Vec<u8>),
    /// Track-state bytes uploaded by the last predict.
    uploaded: u64,
    /// Transfer times accumulated since the last take.
    transfers: TransferTimes,
    /// The device pair search, built on first use.
    pairs: Option<pairs::PairSearch>,
    /// Device-resident track states (`None`: [`GpuOptions::host_state`]).
    states: Option<state::States>,
    /// [`GpuOptions::host_pairs`].
    host_pairs: bool,
    /// Device-resident appearance rows, built on first use (never with
    /// [`GpuOptions::host_state`]).
    rows: Option<rows::RowStores>,
}

impl GpuBackend {
    /// Open an adapter chosen by `opts`, create the device and compile every pipeline.
    /// Without a Vulkan adapter this is [`GpuError::NoAdapter`].
    pub fn new(opts: &GpuOptions) -> Result<Self> {
        let ctx = GpuContext::new(opts)?;
        let pipes = Pipelines::new(&ctx.device)?;
        let bufs = Buffers::new(&ctx);
        let states = match opts.host_state {
            true => None,
            false => Some(state::States::new(&ctx)?),
        };
        Ok(Self {
            ctx,
            pipes,
            bufs,
            shadow: Default::default(),
            uploaded: 0,
            transfers: TransferTimes::default(),
            pairs: None,
            states,
            host_pairs: opts.host_pairs,
            rows: None,
        })
    }

    /// The adapter in use (name, backend, device type).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.ctx.info
    }

    /// Bytes of track state (means and covariances) the last predict uploaded: only the
    /// tracks whose state differs from what the device already holds go up.
    pub fn predict_upload_bytes(&self) -> u64 {
        self.uploaded
    }

    /// The upload and read-back times accumulated since the last call (then reset).
    pub fn take_transfer_times(&mut self) -> TransferTimes {
        std::mem::take(&mut self.transfers)
    }

    /// Sparse IoU of several independent problems on the device, in one pair search (see
    /// [`pairs`]).
    fn device_pairs(
        &mut self,
        sets: &[crate::compute::BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<(u32, u32, f32)>>,
    ) -> Result<(), GpuError> {
        if self.pairs.is_none() {
            self.pairs = Some(pairs::PairSearch::new(&self.ctx)?);
        }
        match self.pairs.as_mut() {
            Some(search) => search.run_many(&self.ctx, sets, plus_one, out),
            None => Ok(()),
        }
    }

    /// The resident states and the kernels they run, when the state is kept on the device
    /// and `n` tracks fit one binding.
    fn resident(
        &mut self,
        n: usize,
    ) -> Option<(&GpuContext, state::Kernels<'_>, &mut state::States)> {
        let states = self.states.as_mut()?;
        state::States::fits(&self.ctx, n).then_some((
            &self.ctx,
            state::Kernels {
                predict: &self.pipes.predict,
                update: &self.pipes.update,
                gate: &self.pipes.gate_factor,
            },
            states,
        ))
    }

    /// Brings every slot of `batch` to the host (before a host-path call).
    fn fetch_all(&mut self, batch: &mut TrackBatch) -> Result<(), GpuError> {
        if let Some(states) = self.states.as_mut() {
            let all: Vec<usize> = (0..batch.len()).collect();
            states.fetch(&self.ctx, std::slice::from_mut(batch), &[all])?;
        }
        Ok(())
    }

    /// Upload `data` into slot `slot`.
    fn up<T: bytemuck::Pod>(&mut self, slot: usize, data: &[T]) -> Result<(), GpuError> {
        let t = Instant::now();
        let r = self
            .bufs
            .upload(&self.ctx, slot, bytemuck::cast_slice(data));
        self.transfers.upload += t.elapsed();
        r
    }

    /// Read slot `slot` back into `dst`.
    fn down<T: bytemuck::Pod>(&mut self, slot: usize, dst: &mut [T]) -> Result<(), GpuError> {
        let t = Instant::now();
        let r = self
            .bufs
            .read(&self.ctx, slot, bytemuck::cast_slice_mut(dst));
        self.transfers.readback += t.elapsed();
        r
    }

    /// Run a matrix kernel whose output (`items` floats) is slot `out_slot`, binding `out_binding`.
    fn matrix(
        &mut self,
        pipe: fn(&Pipelines) -> &wgpu::ComputePipeline,
        params: Params,
        inputs: &[(u32, usize)],
        (out_binding, out_slot): (u32, usize),
        items: usize,
        out: &mut Vec<f32>,
    ) -> Result<(), GpuError> {
        out.clear();
        out.resize(items, 0.0);
        if items == 0 {
            return Ok(());
        }
        self.bufs.output(&self.ctx, out_slot, items as u64 * 4)?;
        let mut binds: Vec<_> = inputs.iter().map(|&(b, s)| bind(b, s, 0)).collect();
        binds.push(bind(out_binding, out_slot, 4));
        run(
            &self.ctx,
            pipe(&self.pipes),
            &self.bufs,
            params,
            &binds,
            items as u64,
        )?;
        self.down(out_slot, out)
    }

    /// Predict of the concatenated batches in one dispatch.
    fn predict_batches(&mut self, batches: &mut [TrackBatch]) -> Result<(), GpuError> {
        let total: usize = batches.iter().map(TrackBatch::len).sum();
        self.uploaded = 0;
        if total == 0 {
            return Ok(());
        }
        let mut segs = Vec::with_capacity(batches.len());
        let mut means = Vec::with_capacity(total);
        let mut covs = Vec::with_capacity(total);
        for b in batches.iter() {
            let (model, wp, wv, _) = model_code(b.model());
            let start = idx(means.len())?;
            means.extend_from_slice(b.means());
            covs.extend_from_slice(b.covs());
            segs.push(PredictSeg {
                start,
                end: idx(means.len())?,
                model,
                wp,
                wv,
                ..Default::default()
            });
        }
        self.up(0, &segs)?;
        let shadow = std::mem::take(&mut self.shadow);
        let t = Instant::now();
        let mut sent = self.bufs.upload_changed(
            &self.ctx,
            MEANS,
            bytemuck::cast_slice(&means),
            32,
            &shadow.0,
        )?;
        sent += self.bufs.upload_changed(
            &self.ctx,
            COVS,
            bytemuck::cast_slice(&covs),
            256,
            &shadow.1,
        )?;
        self.uploaded = sent;
        self.transfers.upload += t.elapsed();
        let params = Params {
            nseg: idx(segs.len())?,
            ..Default::default()
        };
        let binds = [bind(1, 0, 0), bind(2, MEANS, 32), bind(3, COVS, 256)];
        run(
            &self.ctx,
            &self.pipes.predict,
            &self.bufs,
            params,
            &binds,
            total as u64,
        )?;
        self.down(MEANS, &mut means)?;
        self.down(COVS, &mut covs)?;
        // The device now holds exactly the predicted state: remember it.
        let (mut sm, mut sc) = shadow;
        sm.clear();
        sm.extend_from_slice(bytemuck::cast_slice(&means));
        sc.clear();
        sc.extend_from_slice(bytemuck::cast_slice(&covs));
        self.shadow = (sm, sc);
        let mut off = 0;
        for b in batches.iter_mut() {
            let (m, c) = b.state_mut();
            m.copy_from_slice(&means[off..off + m.len()]);
            c.copy_from_slice(&covs[off..off + c.len()]);
            off += m.len();
        }
        Ok(())
    }

    /// Segmented IoU of all non-empty pairs in one dispatch.
    fn iou_pairs(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<f32>>,
    ) -> Result<(), GpuError> {
        let (mut segs, mut a_all, mut b_all) = (Vec::new(), Vec::new(), Vec::new());
        let mut total = 0usize;
        for &(a, b) in pairs {
            if !a.is_empty() && !b.is_empty() {
                segs.push(IouSeg {
                    a_off: idx(a_all.len())?,
                    b_off: idx(b_all.len())?,
                    cols: idx(b.len())?,
                    out_off: idx(total)?,
                });
                a_all.extend_from_slice(a);
                b_all.extend_from_slice(b);
                total += a.len() * b.len();
            }
        }
        let mut flat = Vec::new();
        if total > 0 {
            self.up(0, &segs)?;
            self.up(1, &a_all)?;
            self.up(2, &b_all)?;
            let params = Params {
                flag: u32::from(plus_one),
                nseg: idx(segs.len())?,
                ..Default::default()
            };
            self.matrix(
                |p| &p.iou,
                params,
                &[(1, 0), (2, 1), (3, 2)],
                (4, 3),
                total,
                &mut flat,
            )?;
        }
        out.resize_with(pairs.len(), Vec::new);
        let mut off = 0;
        for (&(a, b), o) in pairs.iter().zip(out.iter_mut()) {
            let n = a.len() * b.len();
            o.clear();
            o.extend_from_slice(&flat[off..off + n]);
            off += n;
        }
        Ok(())
    }
}
