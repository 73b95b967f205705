//! Adapters between the trackers and the shared compute backend ([`SharedBackend`]): the
//! IoU (and `1 - IoU`) matrix into a fresh `Vec`, and the Kalman predict of a subset of a
//! batch ([`crate::compute::Backend::predict_slots`]: in place on the CPU, gathered into a
//! temporary batch on a GPU).

use crate::Result;
use crate::compute::SharedBackend;
use crate::motion::TrackBatch;

/// IoU of every `a` box against every `b` box (`xyxy`), row-major, on the backend.
pub(crate) fn iou(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<f32>> {
    backend.iou_matrix(a, b, plus_one)
}

/// `1 - IoU` for every pair, as [`crate::association::cost::iou_cost`] computes it.
pub(crate) fn iou_cost(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<f32>> {
    let mut m = iou(backend, a, b, plus_one)?;
    for v in &mut m {
        *v = 1.0 - *v;
    }
    Ok(m)
}

/// Sparse IoU on the backend: `(i, j, iou)` for the pairs with a positive IoU, sorted (see
/// [`crate::compute::Backend::iou_pairs`]; on a GPU only the pairs come back).
pub(crate) fn iou_pairs(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<(u32, u32, f32)>> {
    backend.iou_pairs(a, b, plus_one)
}

/// The sparse twin of [`iou_cost`] on the backend: `(i, j, 1 - iou)` for the pairs with a
/// positive IoU, as [`crate::association::cost::iou_cost_pairs`] computes it.
pub(crate) fn iou_cost_pairs(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<(u32, u32, f32)>> {
    let mut pairs = iou_pairs(backend, a, b, plus_one)?;
    for p in &mut pairs {
        p.2 = 1.0 - p.2;
    }
    Ok(pairs)
}

/// Brings the state of the tracks `slots` to the host (a no-op unless the backend keeps it on
/// a device), before host code reads their covariances.
pub(crate) fn fetch(
    backend: &SharedBackend,
    batch: &mut TrackBatch,
    slots: &[usize],
) -> Result<()> {
    if slots.is_empty() {
        return Ok(());
    }
    backend.fetch(batch, slots)
}

/// Kalman predict of the tracks in `slots` only (distinct, in range) on the backend.
pub(crate) fn predict_slots(
    backend: &SharedBackend,
    batch: &mut TrackBatch,
    slots: &[usize],
) -> Result<()> {
    backend.predict_slots(batch, slots)
}
