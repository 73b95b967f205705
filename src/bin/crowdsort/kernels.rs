//! The inputs and timed calls of `crowdsort bench kernels`: one seeded workload per kernel
//! and size `n`, shaped like a tracker frame with `n` tracks (the same kernels and
//! shapes as `benches/kernels.rs`).

use std::time::{Duration, Instant};

use crowdsort::Result;
use crowdsort::compute::Backend;
use crowdsort::compute::workload::{batch, embeddings, tlwh, unit, xyxy};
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
