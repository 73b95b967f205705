//! Per-track appearance galleries.
//!
//! * [`GalleryKind::Bank`]: DeepSORT's `NearestNeighborDistanceMetric("cosine", ..., budget)`
//!   (Wojke et al. 2017): the track keeps the last `budget` embeddings it was associated with,
//!   and its distance to a detection is the smallest cosine distance to any of them. An
//!   embedding of another length than the bank's starts the bank afresh.
//! * [`GalleryKind::Ema`]: StrongSORT's EMA update (Du et al. 2023): one embedding,
//!   `e = alpha * e + (1 - alpha) * new` followed by L2 normalisation.
//!
//! All stored embeddings are L2-normalised; the cosine distance is `1 - dot`.

use std::collections::VecDeque;

use crate::association::cost::{ema_blend, l2_normalize};

/// How a track's gallery accumulates embeddings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GalleryKind {
    /// Keep the most recent `budget` embeddings (`None`: keep all); distance = minimum.
    Bank {
        /// Maximum number of embeddings kept (DeepSORT `nn_budget`).
        budget: Option<usize>,
    },
    /// One exponentially smoothed embedding with momentum `alpha` (StrongSORT: 0.9).
    Ema {
        /// Weight of the previous embedding.
        alpha: f32,
    },
}

/// The appearance memory of one track.
#[derive(Debug, Clone, PartialEq)]
pub struct Gallery {
    kind: GalleryKind,
    samples: VecDeque<Vec<f32>>,
}

fn normalized(feature: &[f32]) -> Vec<f32> {
    let mut v = feature.to_vec();
    l2_normalize(&mut v, feature.len());
    v
}

impl Gallery {
    /// A gallery holding the (normalised) embedding of the detection that started the track.
    pub fn new(kind: GalleryKind, feature: &[f32]) -> Self {
        Self::from_normalized(kind, normalized(feature))
    }

    /// A gallery holding `feature`, which the caller has already L2-normalised (e.g. on a
    /// compute backend).
    pub fn from_normalized(kind: GalleryKind, feature: Vec<f32>) -> Self {
        Self {
            kind,
            samples: VecDeque::from([feature]),
        }
    }

    /// Adds the embedding of a newly associated detection.
    pub fn add(&mut self, feature: &[f32]) {
        self.push_normalized(normalized(feature));
    }

    /// As [`Gallery::add`] for an embedding the caller has already L2-normalised.
    pub fn push_normalized(&mut self, new: Vec<f32>) {
        match self.kind {
            GalleryKind::Bank { budget } => {
                if self.samples.front().is_some_and(|s| s.len() != new.len()) {
                    self.samples.clear();
                }
                self.samples.push_back(new);
                if let Some(b) = budget {
                    while self.samples.len() > b.max(1) {
                        self.samples.pop_front();
                    }
                }
            }
            GalleryKind::Ema { alpha } => match self.samples.back_mut() {
                Some(e) if e.len() == new.len() => ema_blend(e, &new, alpha),
                _ => self.samples = VecDeque::from([new]),
            },
        }
    }

    /// As [`Gallery::push_normalized`] for a borrowed row, allocating nothing once the
    /// gallery is full: a full bank reuses the buffer of the embedding it drops, and an EMA
    /// embedding of the row's length is blended in place. An EMA embedding of another length
    /// restarts from zeros, as the backend's EMA update treats it (so the sparse and dense
    /// paths keep the same bits).
    pub fn push_normalized_row(&mut self, new: &[f32]) {
        match self.kind {
            GalleryKind::Bank { budget: Some(b) }
                if self.samples.len() >= b.max(1)
                    && self.samples.front().is_some_and(|s| s.len() == new.len()) =>
            {
                if let Some(mut oldest) = self.samples.pop_front() {
                    oldest.clear();
                    oldest.extend_from_slice(new);
                    self.push_normalized(oldest);
                }
            }
            GalleryKind::Ema { alpha } => match self.samples.back_mut() {
                Some(e) if e.len() == new.len() => ema_blend(e, new, alpha),
                _ => {
                    let mut e = vec![0.0; new.len()];
                    ema_blend(&mut e, new, alpha);
                    self.samples = VecDeque::from([e]);
                }
            },
            GalleryKind::Bank { .. } => self.push_normalized(new.to_vec()),
        }
    }

    /// Makes `feature` (already L2-normalised) the gallery's only embedding, reusing the
    /// stored buffer when it has the same length (StrongSORT's EMA row after its update).
    pub fn set_single(&mut self, kind: GalleryKind, feature: &[f32]) {
        self.kind = kind;
        let single = self.samples.len() == 1;
        match self.samples.front_mut() {
            Some(e) if single && e.len() == feature.len() => e.copy_from_slice(feature),
            _ => self.samples = VecDeque::from([feature.to_vec()]),
        }
    }

    /// Smallest cosine distance `1 - dot` between the stored embeddings and `query` (which
    /// must be L2-normalised); `f32::INFINITY` when no stored embedding has its length.
    pub fn distance(&self, query: &[f32]) -> f32 {
        self.samples
            .iter()
            .filter(|s| s.len() == query.len())
            .map(|s| 1.0 - s.iter().zip(query).map(|(a, b)| a * b).sum::<f32>())
            .fold(f32::INFINITY, f32::min)
    }

    /// Number of stored embeddings.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when nothing is stored (never the case for a gallery built with [`Gallery::new`]).
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The stored embeddings, oldest first.
    pub fn samples(&self) -> impl Iterator<Item = &[f32]> {
        self.samples.iter().map(Vec::as_slice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bank_keeps_the_last_budget_samples_and_takes_the_minimum() {
        let mut g = Gallery::new(GalleryKind::Bank { budget: Some(2) }, &[1.0, 0.0]);
        g.add(&[0.0, 3.0]);
        assert!(g.distance(&[1.0, 0.0]).abs() < 1e-6);
        g.add(&[0.0, -1.0]);
        assert_eq!(g.len(), 2);
        // The first sample has been evicted: the best match is now orthogonal.
        assert!((g.distance(&[1.0, 0.0]) - 1.0).abs() < 1e-6);
        assert!(g.distance(&[0.0, 1.0]).abs() < 1e-6);
        assert_eq!(g.samples().next().unwrap(), &[0.0, 1.0]);
        let mut all = Gallery::new(GalleryKind::Bank { budget: None }, &[1.0, 0.0]);
        for _ in 0..150 {
            all.add(&[0.0, 1.0]);
        }
        assert_eq!(all.len(), 151);
        // An embedding of a new length starts the bank afresh.
        all.add(&[0.0, 1.0, 0.0]);
        assert_eq!(all.len(), 1);
        assert!(all.distance(&[0.0, 1.0, 0.0]).abs() < 1e-6);
        assert_eq!(all.distance(&[0.0, 1.0]), f32::INFINITY);
        let mut full = Gallery::new(GalleryKind::Bank { budget: Some(2) }, &[1.0, 0.0]);
        full.add(&[0.0, 1.0]);
        full.push_normalized_row(&[1.0, 0.0, 0.0]);
        assert_eq!(full.len(), 1);
    }

    #[test]
    fn ema_blends_and_renormalises() {
        let mut g = Gallery::new(GalleryKind::Ema { alpha: 0.9 }, &[2.0, 0.0]);
        g.add(&[0.0, 5.0]);
        assert_eq!(g.len(), 1);
        let e = g.samples().next().unwrap();
        let n = (0.81f32 + 0.01).sqrt();
        assert!((e[0] - 0.9 / n).abs() < 1e-6 && (e[1] - 0.1 / n).abs() < 1e-6);
        assert!((e.iter().map(|v| v * v).sum::<f32>() - 1.0).abs() < 1e-6);
        assert!((g.distance(&[1.0, 0.0]) - (1.0 - 0.9 / n)).abs() < 1e-6);
    }

    #[test]
    fn pushing_a_borrowed_row_equals_pushing_an_owned_one() {
        let rows: Vec<Vec<f32>> = (0..7)
            .map(|k| normalized(&[k as f32 - 3.0, 1.5, (k * k) as f32 * 0.1]))
            .collect();
        let kinds = [
            GalleryKind::Bank { budget: Some(3) },
            GalleryKind::Bank { budget: Some(0) },
            GalleryKind::Bank { budget: None },
            GalleryKind::Ema { alpha: 0.9 },
        ];
        for kind in kinds {
            let mut owned = Gallery::from_normalized(kind, rows[0].clone());
            let mut borrowed = owned.clone();
            for (k, r) in rows.iter().enumerate().skip(1) {
                owned.push_normalized(r.clone());
                borrowed.push_normalized_row(r);
                assert_eq!(borrowed, owned, "{kind:?} after {k} rows");
            }
        }
        assert_eq!(
            Gallery::from_normalized(kinds[0], rows[0].clone()).len(),
            1,
            "a new bank holds its first row"
        );
        // An EMA embedding of another length restarts from zeros, as the backend's EMA does
        // (for some rows that differs in the last bits from taking the row as it is).
        let mut copies = 0;
        for r in &rows {
            let mut g = Gallery::from_normalized(GalleryKind::Ema { alpha: 0.9 }, vec![1.0, 0.0]);
            g.push_normalized_row(r);
            let mut want = vec![0.0; 3];
            crate::compute::cpu::ema_update(&mut want, &[0], r, 3, 0.9);
            assert_eq!(g.samples().collect::<Vec<_>>(), [want.as_slice()]);
            copies += usize::from(want == *r);
        }
        assert!(copies < rows.len(), "a restart is not a copy of the row");
    }

    #[test]
    fn an_ema_of_another_length_restarts_from_the_new_embedding() {
        let mut g = Gallery::new(GalleryKind::Ema { alpha: 0.9 }, &[1.0, 0.0]);
        g.add(&[0.0, 3.0, 4.0]);
        let want = normalized(&[0.0, 3.0, 4.0]);
        assert_eq!(g.samples().collect::<Vec<_>>(), [want.as_slice()]);
    }

    #[test]
    fn full_galleries_reuse_their_buffers() {
        // A full bank takes a borrowed row into the buffer of the sample it drops.
        let bank = GalleryKind::Bank { budget: Some(2) };
        let mut g = Gallery::from_normalized(bank, vec![1.0, 0.0]);
        g.push_normalized(vec![0.0, 1.0]);
        let oldest = g.samples().next().unwrap().as_ptr();
        g.push_normalized_row(&[0.6, 0.8]);
        let now: Vec<&[f32]> = g.samples().collect();
        assert_eq!(now, [[0.0, 1.0].as_slice(), &[0.6, 0.8]]);
        assert_eq!(
            now[1].as_ptr(),
            oldest,
            "the dropped sample's buffer is reused"
        );

        // `set_single` writes into a lone embedding of the same length, takes the new kind,
        // and replaces an embedding of another length or several embeddings.
        let mut g = Gallery::from_normalized(GalleryKind::Ema { alpha: 0.9 }, vec![1.0, 0.0]);
        let buffer = g.samples().next().unwrap().as_ptr();
        let half = GalleryKind::Ema { alpha: 0.5 };
        g.set_single(half, &[0.6, 0.8]);
        assert_eq!(g.samples().collect::<Vec<_>>(), [[0.6, 0.8].as_slice()]);
        assert_eq!(g.samples().next().unwrap().as_ptr(), buffer);
        assert_eq!(g.kind, half);
        g.set_single(half, &[0.0, 0.6, 0.8]);
        assert_eq!(
            g.samples().collect::<Vec<_>>(),
            [[0.0, 0.6, 0.8].as_slice()]
        );
        let all = GalleryKind::Bank { budget: None };
        let mut g = Gallery::from_normalized(all, vec![1.0, 0.0]);
        g.push_normalized(vec![0.0, 1.0]);
        g.push_normalized(vec![0.6, 0.8]);
        g.set_single(all, &[0.8, 0.6]);
        assert_eq!(g.samples().collect::<Vec<_>>(), [[0.8, 0.6].as_slice()]);
    }

    #[test]
    fn mismatched_lengths_are_never_close() {
        let g = Gallery::new(GalleryKind::Ema { alpha: 0.9 }, &[1.0, 0.0]);
        assert_eq!(g.distance(&[1.0, 0.0, 0.0]), f32::INFINITY);
        assert!(!g.is_empty());
    }
}
