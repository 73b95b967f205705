//! Appearance costs and gallery rows of the DeepSORT-family engine on the compute backend:
//! DeepSORT's nearest-neighbour (minimum over the bank) cosine distance of
//! `nn_matching.py` and StrongSORT's cosine distance to the EMA embedding (Du et al. 2023).

use crate::Error;
use crate::Result;
use crate::appearance::{Gallery, GalleryKind};
use crate::compute::SharedBackend;

/// The `dim`-long rows of `data`.
pub(super) fn rows(data: &[f32], dim: usize) -> std::slice::ChunksExact<'_, f32> {
    data.chunks_exact(dim.max(1))
}

/// A track's EMA embedding, or `None` when it has none of length `dim` (never the case: the
/// embedding dimension is fixed per sequence); it then counts as zeros, and the EMA kernel
/// starts it afresh.
pub(super) fn ema_row(g: &Gallery, dim: usize) -> Option<&[f32]> {
    g.samples().next().filter(|s| s.len() == dim)
}

/// The appearance cost `galleries x dets` on the backend: the minimum cosine distance over
/// each bank (DeepSORT), or the cosine distance to each EMA embedding (StrongSORT).
pub(super) fn appearance_cost(
    backend: &SharedBackend,
    kind: GalleryKind,
    galleries: &[&Gallery],
    dets: &[f32],
    dim: usize,
) -> Result<Vec<f32>> {
    let mut out = Vec::new();
    match kind {
        GalleryKind::Bank { .. } => {
            let (mut bank, mut owner) = (Vec::new(), Vec::new());
            for (t, g) in galleries.iter().enumerate() {
                for s in g.samples().filter(|s| s.len() == dim) {
                    bank.extend_from_slice(s);
                    owner.push(u32::try_from(t).map_err(|_| {
                        Error::Invalid(format!("{} tracks exceed u32", galleries.len()))
                    })?);
                }
            }
            backend
                .call(|b| b.cosine_min_bank(dets, &bank, &owner, galleries.len(), dim, &mut out))?;
        }
        GalleryKind::Ema { .. } => {
            let mut g = Vec::with_capacity(galleries.len() * dim);
            for gallery in galleries {
                match ema_row(gallery, dim) {
                    Some(e) => g.extend_from_slice(e),
                    None => g.resize(g.len() + dim, 0.0),
                }
            }
            backend.call(|b| b.cosine_matrix(&g, dets, dim, &mut out))?;
        }
    }
    Ok(out)
}
