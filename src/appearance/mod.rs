//! Appearance: per-track embedding galleries and the appearance cost between tracks and
//! detections, as DeepSORT (Wojke et al. 2017, `deep_sort/nn_matching.py`) and StrongSORT
//! (Du et al. 2023, EMA feature update in `deep_sort/track.py`) keep and compare them, and
//! the [`reid`] models that compute the embeddings from frames.

pub mod gallery;
pub mod reid;

pub use gallery::{Gallery, GalleryKind};

/// Appearance cost matrix, row-major `galleries.len() x detections`: entry `(i, j)` is the
/// cosine distance of gallery `i` to the `j`-th `dim`-long row of `queries`, which must be
/// L2-normalised.
pub fn appearance_cost(galleries: &[&Gallery], queries: &[f32], dim: usize) -> Vec<f32> {
    if dim == 0 {
        return Vec::new();
    }
    galleries
        .iter()
        .flat_map(|g| queries.chunks_exact(dim).map(|q| g.distance(q)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_matrix_is_row_major() {
        let kind = GalleryKind::Bank { budget: None };
        let a = Gallery::new(kind, &[1.0, 0.0]);
        let b = Gallery::new(kind, &[0.0, 2.0]);
        let c = appearance_cost(&[&a, &b], &[1.0, 0.0, 0.0, 1.0, 0.6, 0.8], 2);
        let want = [0.0, 1.0, 0.4, 1.0, 0.0, 0.2];
        for (x, y) in c.iter().zip(want) {
            assert!((x - y).abs() < 1e-6, "{c:?}");
        }
        assert!(appearance_cost(&[&a], &[], 0).is_empty());
    }
}
