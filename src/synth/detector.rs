//! The detector model: each person in view is found with a probability that falls with
//! occlusion (a logistic in visibility), with a box jittered in proportion to its size and a
//! YOLO-like score (high for visible people, lower when occluded); false positives (partial
//! boxes on people and stray boxes) get mostly low scores. Detections come out sorted by score,
//! as after NMS. Optional appearance embeddings: a unit identity vector per person (sharing a
//! common direction, so different people are somewhat alike) plus noise growing with occlusion,
//! L2-normalised; false positives get random unit vectors.

use super::GtBox;
use super::config::DetectorConfig;
use super::rng::{Rng, stream};

/// The detections of one frame.
#[derive(Debug, Clone, Default)]
pub(crate) struct FrameDetections {
    pub tlwh: Vec<[f32; 4]>,
    pub scores: Vec<f32>,
    pub ids: Vec<u64>,
    pub embeddings: Vec<f32>,
}

/// Detector state: the configuration and the cached identity vectors (one per person slot).
#[derive(Debug, Clone)]
pub(crate) struct Detector {
    cfg: DetectorConfig,
    seed: u64,
    dim: usize,
    /// Height range of false positives anywhere in the image.
    heights: (f64, f64),
    aspect: f64,
    common: Vec<f32>,
    identity: Vec<f32>,
    owner: Vec<u64>,
}

fn normalize(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        let inv = 1.0 / n;
        v.iter_mut().for_each(|x| *x *= inv);
    }
}

fn random_unit(rng: &mut Rng, out: &mut [f32]) {
    for x in out.iter_mut() {
        *x = rng.fast_normal();
    }
    normalize(out);
}

impl Detector {
    pub fn new(
        cfg: &DetectorConfig,
        seed: u64,
        dim: usize,
        heights: (f32, f32),
        aspect: f32,
    ) -> Self {
        let mut common = vec![0.0; dim];
        random_unit(&mut Rng::new(seed, stream::IDENTITY, u64::MAX), &mut common);
        Self {
            cfg: cfg.clone(),
            seed,
            dim,
            heights: (heights.0 as f64, heights.1 as f64),
            aspect: aspect as f64,
            common,
            identity: Vec::new(),
            owner: Vec::new(),
        }
    }

    /// Makes the identity vector of person `id` in slot `slot` when the slot has another owner.
    fn ensure_identity(&mut self, slot: usize, id: u64) {
        let dim = self.dim;
        if self.owner.len() <= slot {
            self.owner.resize(slot + 1, 0);
            self.identity.resize((slot + 1) * dim, 0.0);
        }
        let row = &mut self.identity[slot * dim..(slot + 1) * dim];
        if self.owner[slot] != id {
            self.owner[slot] = id;
            random_unit(&mut Rng::new(self.seed, stream::IDENTITY, id), row);
            let sim = self.cfg.embedding_similarity.clamp(0.0, 0.99);
            let (a, b) = (sim.sqrt(), (1.0 - sim).sqrt());
            for (x, c) in row.iter_mut().zip(&self.common) {
                *x = a * c + b * *x;
            }
            normalize(row);
        }
    }

    /// Detects the people of frame `frame` (`slots[i]` is the slot of `gt[i]`).
    pub fn detect(
        &mut self,
        frame: u32,
        gt: &[GtBox],
        slots: &[usize],
        [width, height]: [u32; 2],
        out: &mut FrameDetections,
    ) {
        let c = self.cfg.clone();
        let mut rng = Rng::new(self.seed, stream::DETECTOR, u64::from(frame));
        // (box, score, gt index or usize::MAX for a false positive)
        let mut found: Vec<([f32; 4], f32, usize)> = Vec::with_capacity(gt.len() + 16);
        let j = c.jitter as f64;
        for (i, g) in gt.iter().enumerate() {
            let vis = g.visibility as f64;
            let p = c.recall as f64
                / (1.0 + (-(vis - c.miss_visibility as f64) / c.miss_softness as f64).exp());
            if !rng.chance(p) {
                continue;
            }
            let [x, y, w, h] = g.tlwh.map(f64::from);
            let cx = x + w / 2.0 + j * w * rng.normal();
            let cy = y + h / 2.0 + j * h * rng.normal();
            let bw = w * (j * rng.normal()).exp();
            let bh = h * (j * rng.normal()).exp();
            let mean = (c.score_occluded as f64
                + (c.score_visible - c.score_occluded) as f64 * vis.powf(0.7))
            .clamp(0.01, 0.99);
            let logit = (mean / (1.0 - mean)).ln() + c.score_std as f64 * rng.normal();
            let score = (1.0 / (1.0 + (-logit).exp())).clamp(0.01, 0.99);
            found.push((
                [
                    (cx - bw / 2.0) as f32,
                    (cy - bh / 2.0) as f32,
                    bw as f32,
                    bh as f32,
                ],
                score as f32,
                i,
            ));
        }
        let n_fp = rng.poisson(c.false_positives as f64 * gt.len() as f64);
        for _ in 0..n_fp {
            let on_person = !gt.is_empty() && rng.chance(0.5);
            let (cx, cy, bw, bh) = if on_person {
                let [x, y, w, h] = gt[rng.below(gt.len())].tlwh.map(f64::from);
                let bh = h * rng.range(0.4, 0.8);
                let bw = w * rng.range(0.6, 1.3);
                (
                    x + w / 2.0 + w * rng.range(-0.6, 0.6),
                    y + bh / 2.0 + h * rng.range(0.0, 0.4),
                    bw,
                    bh,
                )
            } else {
                let bh = rng.range(self.heights.0, self.heights.1);
                let bw = bh * self.aspect * rng.range(0.7, 1.4);
                (
                    rng.range(0.0, width as f64),
                    rng.range(0.0, height as f64),
                    bw,
                    bh,
                )
            };
            let score = 0.1 + 0.6 * rng.uniform().powi(3);
            found.push((
                [
                    (cx - bw / 2.0) as f32,
                    (cy - bh / 2.0) as f32,
                    bw as f32,
                    bh as f32,
                ],
                score as f32,
                usize::MAX,
            ));
        }
        found.retain(|d| d.1 >= c.min_score);
        found.sort_by(|a, b| b.1.total_cmp(&a.1));
        out.tlwh.clear();
        out.scores.clear();
        out.ids.clear();
        out.embeddings.clear();
        out.tlwh.extend(found.iter().map(|d| d.0));
        out.scores.extend(found.iter().map(|d| d.1));
        out.ids.extend(
            found
                .iter()
                .map(|d| if d.2 == usize::MAX { 0 } else { gt[d.2].id }),
        );
        if self.dim == 0 {
            return;
        }
        let dim = self.dim;
        for d in found.iter().filter(|d| d.2 != usize::MAX) {
            self.ensure_identity(slots[d.2], gt[d.2].id);
        }
        out.embeddings.resize(found.len() * dim, 0.0);
        // Each row draws from its own stream, so rows can be made on several threads and the
        // result does not depend on how they are split.
        let (seed, identity) = (self.seed, &self.identity);
        let make_rows = |first: usize, rows: &mut [f32]| {
            for (r, row) in rows.chunks_exact_mut(dim).enumerate() {
                let k = first + r;
                let mut rng =
                    Rng::new(seed, stream::EMBEDDING, (u64::from(frame) << 32) | k as u64);
                let d = &found[k];
                if d.2 == usize::MAX {
                    random_unit(&mut rng, row);
                    continue;
                }
                let vis = gt[d.2].visibility;
                let sigma = (c.embedding_noise + c.embedding_occlusion_noise * (1.0 - vis))
                    / (dim as f32).sqrt();
                let slot = slots[d.2];
                let ident = &identity[slot * dim..(slot + 1) * dim];
                for (x, base) in row.iter_mut().zip(ident) {
                    *x = base + sigma * rng.fast_normal();
                }
                normalize(row);
            }
        };
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8);
        // At least 64k values per thread.
        let per = found.len().div_ceil(threads).max(65_536 / dim).max(1);
        if found.len() <= per {
            make_rows(0, &mut out.embeddings);
            return;
        }
        std::thread::scope(|scope| {
            for (t, rows) in out.embeddings.chunks_mut(per * dim).enumerate() {
                let make_rows = &make_rows;
                scope.spawn(move || make_rows(t * per, rows));
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identities_share_the_configured_similarity() {
        let cfg = DetectorConfig::default();
        let mut d = Detector::new(&cfg, 4, 64, (40.0, 120.0), 0.41);
        let mut dots = Vec::new();
        for id in 1..200u64 {
            d.ensure_identity(0, id);
            let a = d.identity[..64].to_vec();
            d.ensure_identity(1, id + 1000);
            let b = &d.identity[64..128];
            dots.push(a.iter().zip(b).map(|(x, y)| x * y).sum::<f32>());
        }
        let mean = dots.iter().sum::<f32>() / dots.len() as f32;
        assert!((mean - cfg.embedding_similarity).abs() < 0.05, "{mean}");
    }
}
