//! Compute backends: the batched numeric kernels of the trackers behind one object-safe
//! [`Backend`] trait, run either on the CPU ([`CpuBackend`], the reference, wrapping
//! [`crate::motion`], [`crate::geometry::iou_matrix`] and [`crate::association`]) or as WGSL
//! compute shaders on wgpu ([`GpuBackend`], structured like the wgpu `hello_compute`
//! example: context, cached pipelines, persistent buffers).
//!
//! Every method works on all tracks (or all pairs) at once. Matrices are row-major
//! `f32`, written into a caller-owned `Vec` so that it can be reused across frames.
//! Both backends validate their inputs the same way, so a call that fails on one fails on
//! the other with the same [`Error::Invalid`].
//!
//! [`MultiStream`] advances several independent track batches (one per camera / sequence)
//! with a single predict dispatch and a single IoU dispatch on the GPU.
//!
//! [`SharedBackend`] is the handle the trackers hold: one backend (one GPU device) shared by
//! any number of trackers, with the optional fallback to the CPU of `--backend auto`.
//!
//! [`workload`] makes the seeded inputs that the benchmarks feed to both backends.

pub mod cpu;
pub mod gpu;
mod multi;
mod rendezvous;
pub mod rows;
mod shared;
pub mod workload;

pub use cpu::{CpuBackend, cosine_min_bank, ema_update};
pub use gpu::{GpuBackend, GpuOptions, TransferCounts, TransferTimes, device_label};
pub use multi::MultiStream;
pub(crate) use rendezvous::Rendezvous;
pub use rows::{HostRows, RowBackend, RowCosts, RowFrame, RowKey, RowPair, RowSpan, RowUpdate};
pub use shared::{BackendChoice, SharedBackend, open_backend};

use crate::motion::{Gate, TrackBatch};
use crate::{Error, Result};

/// One `(a, b)` pair of `xyxy` box lists for [`Backend::iou_many`].
pub type BoxPair<'a> = (&'a [[f32; 4]], &'a [[f32; 4]]);

/// One batch's part of [`Backend::update_many`]: its `(slot, detection)` matches, the
/// detections' `tlwh` boxes and their confidences.
pub type UpdateInput<'a> = (&'a [(usize, usize)], &'a [[f32; 4]], &'a [f32]);

/// Batched tracker kernels; object-safe (`Box<dyn Backend>`).
///
/// Shapes follow the CPU reference functions: trailing partial embedding rows are ignored
/// and `dim == 0` yields empty outputs. Index arguments are validated: an out-of-range
/// or duplicated index is an [`Error::Invalid`] on every backend.
pub trait Backend: RowBackend {
    /// `"cpu"`, or the GPU adapter's name.
    fn name(&self) -> String;

    /// Kalman predict of every track (xyah or xysr according to `tracks.model()`).
    fn predict(&mut self, tracks: &mut TrackBatch) -> Result<()>;

    /// Kalman predict of several independent batches. The CPU loops; the GPU runs one
    /// dispatch over the concatenated batches.
    fn predict_many(&mut self, batches: &mut [TrackBatch]) -> Result<()> {
        for b in batches.iter_mut() {
            self.predict(b)?;
        }
        Ok(())
    }

    /// Kalman predict of the tracks in `slots` only (distinct, in range). The default
    /// gathers them into a temporary batch, predicts it with [`Backend::predict`] and
    /// scatters the result back; the CPU predicts in place.
    fn predict_slots(&mut self, tracks: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        check_distinct(slots.iter().copied(), tracks.len(), "track")?;
        let mut sub = TrackBatch::new(*tracks.model());
        for &s in slots {
            let k = sub.push([0.0, 0.0, 1.0, 1.0]);
            sub.set_state(k, *tracks.mean(s), *tracks.cov(s));
        }
        self.predict(&mut sub)?;
        self.fetch(&mut sub, &(0..slots.len()).collect::<Vec<_>>())?;
        for (k, &s) in slots.iter().enumerate() {
            tracks.set_state(s, *sub.mean(k), *sub.cov(k));
        }
        Ok(())
    }

    /// Makes the host's copy of the tracks `slots` current (their covariances, see
    /// [`TrackBatch::cov_on_host`]) before host code reads them. A no-op on the CPU and on a GPU
    /// backend that keeps the state on the host; out-of-range slots are ignored.
    fn fetch(&mut self, _tracks: &mut TrackBatch, _slots: &[usize]) -> Result<()> {
        Ok(())
    }

    /// [`Backend::fetch`] of several batches (`slots[k]` of batch `k`); one submission on the
    /// resident GPU state.
    fn fetch_many(&mut self, batches: &mut [TrackBatch], slots: &[Vec<usize>]) -> Result<()> {
        check_inputs(batches.len(), slots.len())?;
        for (b, s) in batches.iter_mut().zip(slots) {
            self.fetch(b, s)?;
        }
        Ok(())
    }

    /// The Mahalanobis gates ([`TrackBatch::gate`]) of the tracks `slots` into `out`, `None`
    /// for a slot out of range. The default makes the host's covariances current
    /// ([`Backend::fetch`]) and builds the gates there; a GPU backend that keeps the state on
    /// the device computes their Cholesky factors there (`shaders/gate_factor.wgsl`) and reads
    /// back only those, 40 bytes a track instead of a covariance's 256 (the factors then carry
    /// the device's rounding of square roots and divisions, as its gating kernel does).
    fn gates(
        &mut self,
        tracks: &mut TrackBatch,
        slots: &[usize],
        only_position: bool,
        out: &mut Vec<Option<Gate>>,
    ) -> Result<()> {
        let valid: Vec<usize> = slots
            .iter()
            .copied()
            .filter(|&s| s < tracks.len())
            .collect();
        self.fetch(tracks, &valid)?;
        host_gates(tracks, slots, only_position, out);
        Ok(())
    }

    /// [`Backend::gates`] of several batches (`slots[k]` of batch `k`): `out[k]` holds batch
    /// `k`'s gates. The resident GPU state computes them all in one submission.
    fn gates_many(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
        only_position: bool,
        out: &mut Vec<Vec<Option<Gate>>>,
    ) -> Result<()> {
        check_inputs(batches.len(), slots.len())?;
        out.resize_with(batches.len(), Vec::new);
        for ((b, s), o) in batches.iter_mut().zip(slots).zip(out.iter_mut()) {
            self.gates(b, s, only_position, o)?;
        }
        Ok(())
    }

    /// Kalman update of the matched `(track, detection)` pairs with `tlwh` detections.
    /// `det_conf[d]` is the detection confidence used by NSA (StrongSORT); a missing
    /// entry (e.g. an empty slice) counts as `0`. Track indices must be distinct.
    fn update(
        &mut self,
        tracks: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()>;

    /// IoU of every `a` box against every `b` box (`xyxy`), row-major `a x b`, into `out`.
    fn iou_matrix(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<f32>,
    ) -> Result<()>;

    /// IoU matrices of several independent `(a, b)` pairs; `out[k]` is pair `k`'s matrix.
    /// The GPU runs them all in one dispatch.
    fn iou_many(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        out.resize_with(pairs.len(), Vec::new);
        for (&(a, b), o) in pairs.iter().zip(out.iter_mut()) {
            self.iou_matrix(a, b, plus_one, o)?;
        }
        Ok(())
    }

    /// Sparse IoU: every pair of finite boxes `(a_i, b_j)` with `IoU > 0`, as `(i, j, iou)`
    /// sorted by `i` then `j`, exactly [`crate::association::cost::iou_pairs`]. The CPU
    /// searches a [`crate::geometry::BoxGrid`]; the GPU builds the grid on the device and
    /// reads back only the pairs.
    fn iou_pairs(
        &mut self,
        a_xyxy: &[[f32; 4]],
        b_xyxy: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<(u32, u32, f32)>,
    ) -> Result<()> {
        *out = crate::association::cost::iou_pairs(a_xyxy, b_xyxy, plus_one);
        Ok(())
    }

    /// [`Backend::update`] of several batches: `inputs[k]` is batch `k`'s matches,
    /// detection boxes and confidences. The resident GPU state runs them in one submission.
    fn update_many(
        &mut self,
        batches: &mut [TrackBatch],
        inputs: &[UpdateInput<'_>],
    ) -> Result<()> {
        check_inputs(batches.len(), inputs.len())?;
        for (b, &(matches, dets, conf)) in batches.iter_mut().zip(inputs) {
            self.update(b, matches, dets, conf)?;
        }
        Ok(())
    }

    /// [`Backend::predict_slots`] of several batches (`slots[k]` in batch `k`); one
    /// submission on the resident GPU state.
    fn predict_slots_many(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
    ) -> Result<()> {
        check_inputs(batches.len(), slots.len())?;
        for (b, s) in batches.iter_mut().zip(slots) {
            self.predict_slots(b, s)?;
        }
        Ok(())
    }

    /// [`Backend::iou_pairs`] of several independent `(a, b)` problems (the streams of a
    /// [`MultiStream`]): `out[k]` is problem `k`'s pairs in its own indices. The GPU searches
    /// them all in the same submissions, each on its own grid.
    fn iou_pairs_many(
        &mut self,
        pairs: &[BoxPair<'_>],
        plus_one: bool,
        out: &mut Vec<Vec<(u32, u32, f32)>>,
    ) -> Result<()> {
        out.resize_with(pairs.len(), Vec::new);
        for (&(a, b), o) in pairs.iter().zip(out.iter_mut()) {
            self.iou_pairs(a, b, plus_one, o)?;
        }
        Ok(())
    }

    /// Squared Mahalanobis distances `track_idx x dets` (see
    /// [`TrackBatch::gating_distance`]); an out-of-range track index gives a row of
    /// `f32::INFINITY`.
    fn gating_matrix(
        &mut self,
        tracks: &TrackBatch,
        track_idx: &[usize],
        dets_tlwh: &[[f32; 4]],
        only_position: bool,
        out: &mut Vec<f32>,
    ) -> Result<()>;

    /// Cosine distances `1 - a_i . b_j` between `dim`-long rows, row-major.
    fn cosine_matrix(&mut self, a: &[f32], b: &[f32], dim: usize, out: &mut Vec<f32>)
    -> Result<()>;

    /// DeepSORT nearest-neighbour cosine distance: `out[t * n_dets + j]` is the minimum of
    /// `1 - bank_r . det_j` over the bank rows `r` with `bank_owner[r] == t`
    /// (`f32::INFINITY` for a track without rows). Owners `>= n_tracks` are ignored.
    fn cosine_min_bank(
        &mut self,
        dets: &[f32],
        bank: &[f32],
        bank_owner: &[u32],
        n_tracks: usize,
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()>;

    /// The bytes moved between host and device and the round trips made since the last call
    /// (then reset); `None` on the CPU.
    fn take_transfer_counts(&mut self) -> Option<TransferCounts> {
        None
    }

    /// L2-normalise every `dim`-long row in place (zero rows unchanged).
    fn l2_normalize(&mut self, rows: &mut [f32], dim: usize) -> Result<()>;

    /// StrongSORT EMA: for each `k`, gallery row `rows[k]` becomes
    /// `alpha * g + (1 - alpha) * feats[k]`, then L2-normalised. Rows must be distinct.
    fn ema_update(
        &mut self,
        gallery: &mut [f32],
        rows: &[usize],
        feats: &[f32],
        dim: usize,
        alpha: f32,
    ) -> Result<()>;
}

/// The gates of the tracks `slots` from the host's copy of their state (see
/// [`Backend::gates`]), `None` for a slot out of range.
pub(crate) fn host_gates(
    tracks: &TrackBatch,
    slots: &[usize],
    only_position: bool,
    out: &mut Vec<Option<Gate>>,
) {
    out.clear();
    out.extend(slots.iter().map(|&s| tracks.gate(s, only_position)));
}

/// Check that a batched call has one input per batch.
pub(crate) fn check_inputs(batches: usize, inputs: usize) -> Result<()> {
    match batches == inputs {
        true => Ok(()),
        false => Err(Error::Invalid(format!(
            "{inputs} inputs for {batches} track batches"
        ))),
    }
}

/// Check that `idx` values are `< len` and pairwise distinct (`what` names them).
pub(crate) fn check_distinct(
    idx: impl Iterator<Item = usize>,
    len: usize,
    what: &str,
) -> Result<()> {
    let mut seen = vec![false; len];
    for i in idx {
        match seen.get_mut(i) {
            None => {
                return Err(Error::Invalid(format!(
                    "{what} index {i} out of range 0..{len}"
                )));
            }
            Some(true) => return Err(Error::Invalid(format!("{what} index {i} given twice"))),
            Some(s) => *s = true,
        }
    }
    Ok(())
}

/// Validate update matches: tracks in range and distinct, detections in range.
pub(crate) fn check_matches(
    n_tracks: usize,
    n_dets: usize,
    matches: &[(usize, usize)],
) -> Result<()> {
    check_distinct(matches.iter().map(|m| m.0), n_tracks, "track")?;
    match matches.iter().find(|m| m.1 >= n_dets) {
        Some(m) => Err(Error::Invalid(format!(
            "detection index {} out of range 0..{n_dets}",
            m.1
        ))),
        None => Ok(()),
    }
}

/// Validate EMA arguments: distinct in-range rows and one feature row per entry.
pub(crate) fn check_ema(
    gallery_len: usize,
    rows: &[usize],
    feats_len: usize,
    dim: usize,
) -> Result<()> {
    if dim == 0 {
        return Ok(());
    }
    check_distinct(rows.iter().copied(), gallery_len / dim, "gallery row")?;
    if feats_len / dim < rows.len() {
        return Err(Error::Invalid(format!(
            "{} feature rows for {} gallery rows",
            feats_len / dim,
            rows.len()
        )));
    }
    Ok(())
}
