//! The inputs and timed calls of `crowdsort bench kernels`: one seeded workload per kernel
//! and size `n`, shaped like a tracker frame with `n` tracks (the same kernels and
//! shapes as `benches/kernels.rs`).

use std::time::{Duration, Instant};

use crowdsort::Result;
use crowdsort::compute::Backend;
use crowdsort::motion::{MotionModel, TrackBatch};

/// Kernel names, in table order.
pub const KERNELS: [&str; 8] = [
    "predict_xyah",
    "predict_xysr",
    "update",
    "gating",
    "iou",
    "cosine",
    "min_bank",
    "ema",
];

/// Bank rows per track in `min_bank` (so `n` bank rows belong to `n / BANK` tracks).
pub const BANK: usize = 4;

/// Deterministic pseudo-random value in `[0, 1)` from an index.
fn unit(k: usize) -> f32 {
    let x = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    ((x >> 40) as f32) / (1u64 << 24) as f32
}

fn tlwh(k: usize) -> [f32; 4] {
    [
        1900.0 * unit(4 * k),
        1000.0 * unit(4 * k + 1),
        10.0 + 200.0 * unit(4 * k + 2),
        20.0 + 300.0 * unit(4 * k + 3),
    ]
}

fn xyxy(k: usize) -> [f32; 4] {
    let t = tlwh(k);
    [t[0], t[1], t[0] + t[2], t[1] + t[3]]
}

/// `rows` unit-norm embeddings of length `dim`, seeded by `seed`.
fn embeddings(rows: usize, dim: usize, seed: usize) -> Vec<f32> {
    let mut v: Vec<f32> = (0..rows * dim)
        .map(|k| unit(k + seed * 7919) - 0.5)
        .collect();
    crowdsort::association::cost::l2_normalize(&mut v, dim);
    v
}

fn batch(model: MotionModel, n: usize) -> TrackBatch {
    let mut b = TrackBatch::new(model);
    for k in 0..n {
        b.push(tlwh(k));
    }
    b.predict_all();
    b
}

/// The inputs of one kernel at one size.
pub struct Workload {
    kernel: &'static str,
    batch: TrackBatch,
    dets_tlwh: Vec<[f32; 4]>,
    tracks_xyxy: Vec<[f32; 4]>,
    dets_xyxy: Vec<[f32; 4]>,
    matches: Vec<(usize, usize)>,
    conf: Vec<f32>,
    idx: Vec<usize>,
    lhs: Vec<f32>,
    dets_emb: Vec<f32>,
    owners: Vec<u32>,
    dim: usize,
    out: Vec<f32>,
}

impl Workload {
    /// Kernel `kernel` with `n` tracks (or gallery / bank rows) against `dets` detections
    /// of embedding length `dim`; `None` for an unknown kernel name.
    pub fn new(kernel: &str, n: usize, dets: usize, dim: usize) -> Option<Self> {
        let kernel = KERNELS.into_iter().find(|k| *k == kernel)?;
        let model = if kernel == "predict_xysr" {
            MotionModel::Xysr
        } else {
            MotionModel::Xyah(Default::default())
        };
        let needs_batch = matches!(
            kernel,
            "predict_xyah" | "predict_xysr" | "update" | "gating"
        );
        let n_dets = if kernel == "update" { n } else { dets };
        let lhs_rows = if matches!(kernel, "cosine" | "min_bank" | "ema") {
            n
        } else {
            0
        };
        Some(Self {
            kernel,
            batch: batch(model, if needs_batch { n } else { 0 }),
            dets_tlwh: (0..n_dets).map(|k| tlwh(k + 17)).collect(),
            tracks_xyxy: (0..if kernel == "iou" { n } else { 0 }).map(xyxy).collect(),
            dets_xyxy: (0..dets).map(|k| xyxy(k + 17)).collect(),
            matches: (0..if kernel == "update" { n } else { 0 })
                .map(|k| (k, k))
                .collect(),
            conf: (0..n_dets).map(unit).collect(),
            idx: (0..if matches!(kernel, "gating" | "ema") {
                n
            } else {
                0
            })
                .collect(),
            lhs: embeddings(lhs_rows, dim, 1),
            dets_emb: embeddings(if kernel == "ema" { n } else { dets }, dim, 2),
            owners: (0..lhs_rows).map(|r| (r / BANK) as u32).collect(),
            dim,
            out: Vec::new(),
        })
    }

    /// One call of the kernel on `b`; returns the time of the call alone (state-changing
    /// kernels start from a fresh copy of their inputs, made before the clock starts, so
    /// every call uploads the whole state).
    pub fn call(&mut self, b: &mut dyn Backend) -> Result<Duration> {
        let dim = self.dim;
        let mut fresh = self.batch.clone();
        let mut gallery = self.lhs.clone();
        let t = Instant::now();
        match self.kernel {
            "predict_xyah" | "predict_xysr" => b.predict(&mut fresh)?,
            "update" => b.update(&mut fresh, &self.matches, &self.dets_tlwh, &self.conf)?,
            "gating" => {
                b.gating_matrix(&fresh, &self.idx, &self.dets_tlwh, false, &mut self.out)?
            }
            "iou" => b.iou_matrix(&self.tracks_xyxy, &self.dets_xyxy, false, &mut self.out)?,
            "cosine" => b.cosine_matrix(&self.lhs, &self.dets_emb, dim, &mut self.out)?,
            "min_bank" => {
                let tracks = self.owners.last().map_or(0, |&o| o as usize + 1);
                b.cosine_min_bank(
                    &self.dets_emb,
                    &self.lhs,
                    &self.owners,
                    tracks,
                    dim,
                    &mut self.out,
                )?
            }
            _ => b.ema_update(&mut gallery, &self.idx, &self.dets_emb, dim, 0.9)?,
        }
        Ok(t.elapsed())
    }
}
