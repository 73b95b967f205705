//! Seeded synthetic workloads for the benchmarks (`benches/`, `crowdsort bench kernels`):
//! boxes scattered over a 1920x1080 frame, unit-norm embeddings and predicted track batches,
//! all derived from a fixed integer hash so that every run and every backend sees the same
//! inputs.

use crate::motion::{MotionModel, TrackBatch};

/// Deterministic pseudo-random value in `[0, 1)` from an index (a multiplicative hash).
pub fn unit(k: usize) -> f32 {
    let x = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    ((x >> 40) as f32) / (1u64 << 24) as f32
}

/// Box `k` as `[x, y, w, h]`: top-left inside 1900x1000, 10-210 px wide, 20-320 px tall.
pub fn tlwh(k: usize) -> [f32; 4] {
    [
        1900.0 * unit(4 * k),
        1000.0 * unit(4 * k + 1),
        10.0 + 200.0 * unit(4 * k + 2),
        20.0 + 300.0 * unit(4 * k + 3),
    ]
}

/// Box `k` of [`tlwh`] as `[x1, y1, x2, y2]`.
pub fn xyxy(k: usize) -> [f32; 4] {
    let t = tlwh(k);
    [t[0], t[1], t[0] + t[2], t[1] + t[3]]
}

/// `rows` unit-norm embeddings of length `dim`, seeded by `seed`.
pub fn embeddings(rows: usize, dim: usize, seed: usize) -> Vec<f32> {
    let mut v: Vec<f32> = (0..rows * dim)
        .map(|k| unit(k + seed * 7919) - 0.5)
        .collect();
    crate::association::cost::l2_normalize(&mut v, dim);
    v
}

/// `n` tracks started from boxes `0..n` of [`tlwh`] and predicted once.
pub fn batch(model: MotionModel, n: usize) -> TrackBatch {
    let mut b = TrackBatch::new(model);
    for k in 0..n {
        b.push(tlwh(k));
    }
    b.predict_all();
    b
}
