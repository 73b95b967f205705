//! The IoU costs the trackers take from the shared compute backend ([`SharedBackend`]):
//! `1 - IoU`, as a matrix and for the candidate pairs. The IoU itself, predicts, updates and
//! fetches are [`SharedBackend`]'s own methods (which a stream group batches).

use crate::Result;
use crate::compute::SharedBackend;

/// `1 - IoU` for every pair, as [`crate::association::cost::iou_cost`] computes it.
pub(crate) fn iou_cost(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<f32>> {
    let mut m = backend.iou_matrix(a, b, plus_one)?;
    for v in &mut m {
        *v = 1.0 - *v;
    }
    Ok(m)
}

/// The sparse twin of [`iou_cost`] on the backend: `(i, j, 1 - iou)` for the pairs with a
/// positive IoU, as [`crate::association::cost::iou_cost_pairs`] computes it.
pub(crate) fn iou_cost_pairs(
    backend: &SharedBackend,
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    plus_one: bool,
) -> Result<Vec<(u32, u32, f32)>> {
    let mut pairs = backend.iou_pairs(a, b, plus_one)?;
    for p in &mut pairs {
        p.2 = 1.0 - p.2;
    }
    Ok(pairs)
}
