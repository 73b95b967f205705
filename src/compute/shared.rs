//! One compute backend shared by many trackers, and the `cpu | gpu | auto` choice of the
//! command line.
//!
//! Design: a [`SharedBackend`] is a cheap, clonable handle (`Arc<Mutex<..>>`) to one boxed
//! `dyn Backend + Send`; every tracker built with a clone of it sends its kernels to the
//! same device (one wgpu device and its pipelines serve all trackers and sequences). The
//! mutex serialises calls, which the single device queue does anyway; `Arc` rather than
//! `Rc` keeps trackers `Send`.
//!
//! Fallback (`auto`): when a call of the primary backend fails with [`Error::Gpu`], the
//! handle prints the reason on stderr, replaces the primary backend by [`CpuBackend`] for
//! every holder of the handle and runs the same call again on the CPU. For this the GPU
//! backend of `auto` keeps the track state in the host's [`crate::motion::TrackBatch`]
//! ([`GpuOptions::host_state`]) and writes its results back only after the whole call
//! succeeded, so the retried call sees unchanged inputs and no track is lost (`gpu` keeps the
//! state on the device, faster, and fails with the device). Non-GPU errors (invalid input)
//! are returned unchanged.

use std::fmt;
use std::str::FromStr;
use std::sync::{Arc, Mutex};

use super::rendezvous::{OwnedCosts, Posted, Rendezvous, Reply, Request};
use super::{Backend, CpuBackend, GpuBackend, GpuOptions, RowCosts, RowKey, RowPair};
use crate::motion::{Gate, TrackBatch};
use crate::{Error, Result};

/// The backend and what happens when it fails.
struct Slot {
    backend: Box<dyn Backend + Send>,
    /// Switch to the CPU on a [`Error::Gpu`] failure (`auto`).
    fallback: bool,
}

/// A clonable handle to one backend shared by many trackers (see the module docs).
#[derive(Clone)]
pub struct SharedBackend {
    slot: Arc<Mutex<Slot>>,
    /// The stream group this handle's batchable calls meet in, and its stream.
    group: Option<(Arc<Rendezvous>, usize)>,
}

impl fmt::Debug for SharedBackend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SharedBackend")
            .field("name", &self.name())
            .finish()
    }
}

impl Default for SharedBackend {
    /// The CPU reference backend.
    fn default() -> Self {
        Self::cpu()
    }
}

impl SharedBackend {
    /// Share `backend`; its errors are returned as they are.
    pub fn new(backend: Box<dyn Backend + Send>) -> Self {
        Self::with_slot(backend, false)
    }

    /// Share `backend`, switching to the CPU (and retrying) when a call fails with
    /// [`Error::Gpu`].
    pub fn with_cpu_fallback(backend: Box<dyn Backend + Send>) -> Self {
        Self::with_slot(backend, true)
    }

    /// The CPU reference backend.
    pub fn cpu() -> Self {
        Self::new(Box::new(CpuBackend))
    }

    fn with_slot(backend: Box<dyn Backend + Send>, fallback: bool) -> Self {
        Self {
            slot: Arc::new(Mutex::new(Slot { backend, fallback })),
            group: None,
        }
    }

    /// `n` handles to this backend whose batchable calls meet at one [`Rendezvous`] (stream
    /// `k` holds handle `k`), and that rendezvous.
    pub(crate) fn grouped(&self, n: usize) -> (Arc<Rendezvous>, Vec<SharedBackend>) {
        let plain = Self {
            slot: self.slot.clone(),
            group: None,
        };
        let meet = Arc::new(Rendezvous::new(plain.clone(), n));
        let handles = (0..n)
            .map(|k| Self {
                group: Some((meet.clone(), k)),
                ..plain.clone()
            })
            .collect();
        (meet, handles)
    }

    /// Kalman predict of every track of `batch` ([`Backend::predict`]); in a stream group,
    /// together with the other streams' predicts.
    pub fn predict(&self, batch: &mut TrackBatch) -> Result<()> {
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.predict(batch));
        };
        meet_batch(meet, *stream, batch, Request::Predict, batch_reply)
    }

    /// Kalman predict of the tracks `slots` of `batch` ([`Backend::predict_slots`]); in a
    /// stream group, together with the other streams' calls.
    pub fn predict_slots(&self, batch: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.predict_slots(batch, slots));
        };
        let request = |b| Request::PredictSlots(b, slots.to_vec());
        meet_batch(meet, *stream, batch, request, batch_reply)
    }

    /// Sparse IoU pairs of `a` against `b` ([`Backend::iou_pairs`]); in a stream group,
    /// searched together with the other streams' (one device pair search).
    pub fn iou_pairs(
        &self,
        a: &[[f32; 4]],
        b: &[[f32; 4]],
        plus_one: bool,
    ) -> Result<Vec<(u32, u32, f32)>> {
        let Some((meet, stream)) = &self.group else {
            let mut out = Vec::new();
            self.call(|k| k.iou_pairs(a, b, plus_one, &mut out))?;
            return Ok(out);
        };
        match meet.call(*stream, Request::Pairs(a.to_vec(), b.to_vec(), plus_one)) {
            Reply::Pairs(r) => r,
            _ => Err(mismatch()),
        }
    }

    /// Brings the covariances of the tracks `slots` of `batch` to the host
    /// ([`Backend::fetch`]; nothing to do without a slot); in a stream group, together with
    /// the other streams' fetches.
    pub fn fetch(&self, batch: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        if slots.is_empty() {
            return Ok(());
        }
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.fetch(batch, slots));
        };
        meet_batch(
            meet,
            *stream,
            batch,
            |b| Request::Fetch(b, slots.to_vec()),
            batch_reply,
        )
    }

    /// The gates of the tracks `slots` of `batch` ([`Backend::gates`]); in a stream group,
    /// computed together with the other streams' (one submission on the device).
    pub fn gates(
        &self,
        batch: &mut TrackBatch,
        slots: &[usize],
        only_position: bool,
    ) -> Result<Vec<Option<Gate>>> {
        let Some((meet, stream)) = &self.group else {
            let mut out = Vec::new();
            self.call(|b| b.gates(batch, slots, only_position, &mut out))?;
            return Ok(out);
        };
        let request = |b| Request::Gates(b, slots.to_vec(), only_position);
        meet_batch(meet, *stream, batch, request, |r| match r {
            Reply::Gates(back, r) => Some((back, r)),
            _ => None,
        })
    }

    /// IoU matrix of `a` against `b`, row-major ([`Backend::iou_matrix`]); in a stream group,
    /// computed together with the other streams' (one dispatch).
    pub fn iou_matrix(&self, a: &[[f32; 4]], b: &[[f32; 4]], plus_one: bool) -> Result<Vec<f32>> {
        let Some((meet, stream)) = &self.group else {
            let mut out = Vec::new();
            self.call(|k| k.iou_matrix(a, b, plus_one, &mut out))?;
            return Ok(out);
        };
        match meet.call(*stream, Request::Matrix(a.to_vec(), b.to_vec(), plus_one)) {
            Reply::Matrix(r) => r,
            _ => Err(mismatch()),
        }
    }

    /// Gives the backend a frame's detection embeddings for `key`'s rows
    /// ([`super::RowBackend::rows_frame`]); in a stream group, posted to run with the other
    /// streams' next batched calls (an error comes back with the stream's frame result).
    pub fn rows_frame(&self, key: &RowKey, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.rows_frame(key, feats, dim, order));
        };
        let call = Posted::RowsFrame(key.clone(), feats.to_vec(), dim, order.to_vec());
        meet.post(*stream, call);
        Ok(())
    }

    /// The costs of `key`'s candidates ([`super::RowBackend::rows_costs`] of pairs,
    /// [`super::RowBackend::rows_min_costs`] of span queries) into `out`; in a stream group, in one
    /// round trip with the other streams'.
    pub fn rows_costs(&self, key: &RowKey, c: RowCosts<'_>, out: &mut Vec<f32>) -> Result<()> {
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.rows_costs_of(key, c, out));
        };
        let owned = match c {
            RowCosts::Pairs(p) => OwnedCosts::Pairs(p.to_vec()),
            RowCosts::Spans(s) => OwnedCosts::Spans(s.to_vec()),
        };
        match meet.call(*stream, Request::RowsCosts(key.clone(), owned)) {
            Reply::Costs(r) => {
                *out = r?;
                Ok(())
            }
            _ => Err(mismatch()),
        }
    }

    /// Blends and starts `key`'s rows ([`super::RowBackend::rows_update`]); in a stream group,
    /// posted, to run with the other streams' at the latest when the frame ends.
    pub fn rows_update(
        &self,
        key: &RowKey,
        (blend, init): (&[RowPair], &[RowPair]),
        alpha: f32,
    ) -> Result<()> {
        let Some((meet, stream)) = &self.group else {
            return self.call(|b| b.rows_update(key, blend, init, alpha));
        };
        let call = Posted::RowsUpdate(key.clone(), blend.to_vec(), init.to_vec(), alpha);
        meet.post(*stream, call);
        Ok(())
    }

    /// The name of the backend in use now (`"cpu"` or the adapter's name).
    pub fn name(&self) -> String {
        match self.slot.lock() {
            Ok(s) => s.backend.name(),
            Err(_) => "poisoned".to_string(),
        }
    }

    /// True when the backend in use now is the CPU reference.
    pub fn is_cpu(&self) -> bool {
        self.name() == "cpu"
    }

    /// The transfer counts of the backend in use since the last call (`None` on the CPU).
    pub fn take_transfer_counts(&self) -> Option<super::TransferCounts> {
        self.slot.lock().ok()?.backend.take_transfer_counts()
    }

    /// Kalman update of the `(slot, detection)` pairs `matches` on the backend
    /// ([`Backend::update`]). A track whose state came out non-finite is re-initiated from its
    /// detection ([`TrackBatch::reset_non_finite`]) with a warning on stderr, instead of
    /// carrying NaN into the next frame's costs.
    pub fn update(
        &self,
        batch: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()> {
        match &self.group {
            None => self.call(|b| b.update(batch, matches, dets_tlwh, det_conf))?,
            Some((meet, stream)) => {
                let owned = (matches.to_vec(), dets_tlwh.to_vec(), det_conf.to_vec());
                let request = |b| Request::Update(b, owned);
                meet_batch(meet, *stream, batch, request, batch_reply)?;
            }
        }
        let reset = batch.reset_non_finite(matches, dets_tlwh);
        if reset > 0 {
            eprintln!(
                "crowdsort: warning: the Kalman state of {reset} track(s) became non-finite \
                 (a degenerate covariance); re-initiated from their detections"
            );
        }
        Ok(())
    }

    /// Run `f` on the backend (see the module docs for the fallback).
    pub fn call<T>(&self, mut f: impl FnMut(&mut dyn Backend) -> Result<T>) -> Result<T> {
        let mut s = self
            .slot
            .lock()
            .map_err(|_| Error::Invalid("compute backend lock poisoned".to_string()))?;
        match f(s.backend.as_mut()) {
            Err(Error::Gpu(e)) if s.fallback => {
                eprintln!(
                    "crowdsort: GPU backend {} failed ({e}); continuing on the CPU backend",
                    s.backend.name()
                );
                s.backend = Box::new(CpuBackend);
                s.fallback = false;
                f(s.backend.as_mut())
            }
            r => r,
        }
    }
}

/// Moves `batch` into the request `make` builds, waits at the rendezvous and puts the batch
/// that comes back in its place; `open` takes the batch and the result out of the reply
/// (`None`: not the reply asked for).
fn meet_batch<T>(
    meet: &Rendezvous,
    stream: usize,
    batch: &mut TrackBatch,
    make: impl FnOnce(TrackBatch) -> Request,
    open: impl FnOnce(Reply) -> Option<(TrackBatch, Result<T>)>,
) -> Result<T> {
    let owned = std::mem::replace(batch, TrackBatch::new(*batch.model()));
    let (back, r) = open(meet.call(stream, make(owned))).ok_or_else(mismatch)?;
    *batch = back;
    r
}

/// [`meet_batch`]'s `open` for the calls that give back only their batch.
fn batch_reply(r: Reply) -> Option<(TrackBatch, Result<()>)> {
    match r {
        Reply::Batch(back, r) => Some((back, r)),
        _ => None,
    }
}

/// The error for a reply that is not the one asked for: the batched call panicked
/// (`Reply::Failed`), or (a bug) a reply of another kind.
pub(super) fn mismatch() -> Error {
    Error::Invalid(
        "stream group: a batched backend call failed (panicked); this frame is lost".into(),
    )
}

/// Which backend the command line asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// The CPU reference.
    #[default]
    Cpu,
    /// The Vulkan backend; failing without an adapter.
    Gpu,
    /// The Vulkan backend when an adapter opens, else the CPU; falls back to the CPU if a
    /// GPU call fails later.
    Auto,
}

impl FromStr for BackendChoice {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "cpu" => Ok(Self::Cpu),
            "gpu" => Ok(Self::Gpu),
            "auto" => Ok(Self::Auto),
            _ => Err(Error::Invalid(format!(
                "unknown backend {s:?} (expected cpu, gpu or auto)"
            ))),
        }
    }
}

/// Open the backend `choice` asks for (`adapter`: case-insensitive adapter-name substring)
/// and say on stderr which one was chosen. `Gpu` without a usable adapter is an
/// [`Error::Gpu`]; `Auto` then falls back to the CPU with a message. `Gpu` keeps the track
/// state on the device between frames; `Auto` keeps it on the host
/// ([`GpuOptions::host_state`]) so that a device that fails mid-run hands every track over
/// to the CPU.
pub fn open_backend(choice: BackendChoice, adapter: Option<&str>) -> Result<SharedBackend> {
    let opts = GpuOptions {
        adapter_name: adapter.map(str::to_string),
        host_state: choice == BackendChoice::Auto,
        ..Default::default()
    };
    let shared = match choice {
        BackendChoice::Cpu => SharedBackend::cpu(),
        BackendChoice::Gpu => SharedBackend::new(Box::new(GpuBackend::new(&opts)?)),
        BackendChoice::Auto => match GpuBackend::new(&opts) {
            Ok(g) => SharedBackend::with_cpu_fallback(Box::new(g)),
            Err(e) => {
                eprintln!("crowdsort: backend auto: no usable GPU ({e}); using the CPU");
                SharedBackend::cpu()
            }
        },
    };
    eprintln!("crowdsort: compute backend: {}", shared.name());
    Ok(shared)
}
