//! Appearance rows kept by a backend between frames: one `dim`-long, L2-normalised embedding
//! per track at a stable row id (StrongSORT's EMA embedding, Du et al. 2023), so that a
//! crowd's galleries stay on the device and only the candidate pairs' costs cross the bus
//! ([`crate::compute::Backend::rows_costs`]). [`RowKey`] names one tracker's set of rows;
//! [`HostRows`] is the CPU reference of the calls (`shaders/rows.wgsl` mirrors it operation
//! for operation). Per frame a tracker gives the detections' embeddings once
//! ([`crate::compute::Backend::rows_frame`]), asks for the costs of its candidate pairs, then
//! blends the matched detections into their rows and starts the new tracks' rows
//! ([`crate::compute::Backend::rows_update`]).

use std::sync::Arc;

use super::check_distinct;
use crate::association::cost::{dot, ema_blend, l2_normalize};
use crate::{Error, Result};

/// One tracker's rows on a backend: the backend keeps them while a clone of the key lives.
#[derive(Debug, Clone, Default)]
pub struct RowKey {
    pub(crate) token: Arc<()>,
}

impl RowKey {
    /// A key of its own (an empty set of rows).
    pub fn new() -> Self {
        Self::default()
    }
}

/// `(row id, detection index)` pairs of the row calls.
pub type RowPair = (u32, u32);

/// The error of a `rows_*` call on a backend without appearance rows.
pub(crate) fn no_rows(name: &str) -> Error {
    Error::Invalid(format!("compute backend {name} keeps no appearance rows"))
}

/// Checks a frame's embeddings (none, or whole rows of `dim` > 0) and the input rows `order`
/// names; returns the number of detections (`order.len()`).
pub(crate) fn check_frame(feats: &[f32], dim: usize, order: &[u32]) -> Result<usize> {
    if order.is_empty() {
        return Ok(0);
    }
    if dim == 0 || !feats.len().is_multiple_of(dim) {
        return Err(Error::Invalid(format!(
            "appearance rows: {} values are not whole embeddings of dim {dim}",
            feats.len()
        )));
    }
    let n = feats.len() / dim;
    if let Some(&o) = order.iter().find(|&&o| o as usize >= n) {
        return Err(Error::Invalid(format!(
            "appearance rows: embedding {o} of {n}"
        )));
    }
    Ok(order.len())
}

/// Checks that every pair names a detection below `n_dets`; returns the largest row id plus
/// one.
pub(crate) fn check_pairs(pairs: &[RowPair], n_dets: usize) -> Result<usize> {
    let mut end = 0usize;
    for &(r, d) in pairs {
        if d as usize >= n_dets {
            return Err(Error::Invalid(format!(
                "appearance rows: detection {d} of {n_dets}"
            )));
        }
        end = end.max(r as usize + 1);
    }
    Ok(end)
}

/// Checks an update of a store holding `started` rows against `n_dets` detections: every
/// detection in range, no row id twice, every blended row started, and the store grown by at
/// most the rows the update starts (so that a row id cannot ask for an unbounded store);
/// returns the rows started after it.
pub(crate) fn check_update(
    (blend, init): (&[RowPair], &[RowPair]),
    n_dets: usize,
    started: usize,
) -> Result<usize> {
    check_started(check_pairs(blend, n_dets)?, started)?;
    let end = check_pairs(init, n_dets)?;
    if end > started + init.len() {
        return Err(Error::Invalid(format!(
            "appearance rows: row {} would leave rows unstarted ({started} started, {} new)",
            end - 1,
            init.len()
        )));
    }
    // Every id is now below `started + init.len()`, so the check's bitmap is bounded by the
    // store and the update, never by a bad id.
    let ids = blend.iter().chain(init).map(|p| p.0 as usize);
    check_distinct(ids, started + init.len(), "appearance rows: row")?;
    Ok(started.max(end))
}

/// Checks that a frame's embedding length `dim` is the rows' (`have`) once `started` rows
/// exist.
pub(crate) fn check_dim(dim: usize, have: usize, started: usize) -> Result<()> {
    if dim != have && started > 0 {
        return Err(Error::Invalid(format!(
            "appearance rows: embedding dim {dim}, the rows have {have}"
        )));
    }
    Ok(())
}

/// Checks that the row ids below `end` lie within the `started` rows a store holds.
pub(crate) fn check_started(end: usize, started: usize) -> Result<()> {
    if end > started {
        return Err(Error::Invalid(format!(
            "appearance rows: row {} was never started ({started} rows)",
            end - 1
        )));
    }
    Ok(())
}

/// The CPU reference of a backend's rows: the row store and the current frame's normalised
/// detection embeddings.
#[derive(Debug, Clone, Default)]
pub struct HostRows {
    dim: usize,
    rows: Vec<f32>,
    feats: Vec<f32>,
}

impl HostRows {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes the frame's detections: detection `t` is the input embedding `order[t]` of
    /// `feats` (`dim`-long rows), L2-normalised. The first frame fixes `dim`; another is an
    /// error while rows exist.
    pub fn frame(&mut self, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        self.feats.clear();
        if check_frame(feats, dim, order)? == 0 {
            return Ok(());
        }
        check_dim(dim, self.dim, self.started())?;
        self.dim = dim;
        for &o in order {
            self.feats
                .extend_from_slice(&feats[o as usize * dim..(o as usize + 1) * dim]);
        }
        l2_normalize(&mut self.feats, dim);
        Ok(())
    }

    fn started(&self) -> usize {
        self.rows.len() / self.dim.max(1)
    }

    /// `1 - row . detection` for each pair, into `out`; every row id must have been started
    /// ([`HostRows::update`]).
    pub fn costs(&self, pairs: &[RowPair], out: &mut Vec<f32>) -> Result<()> {
        let end = check_pairs(pairs, self.feats.len() / self.dim.max(1))?;
        check_started(end, self.started())?;
        let dim = self.dim;
        out.clear();
        out.extend(pairs.iter().map(|&(r, d)| {
            let (r, d) = (r as usize, d as usize);
            1.0 - dot(
                &self.rows[r * dim..(r + 1) * dim],
                &self.feats[d * dim..(d + 1) * dim],
            )
        }));
        Ok(())
    }

    /// Blends each `blend` pair's detection into its row (EMA with `alpha`, then
    /// normalised) and sets each `init` pair's row to its detection normalised again; row
    /// ids are distinct within and across the two lists, blended rows started, and the store
    /// grows by at most the rows `init` starts.
    pub fn update(&mut self, blend: &[RowPair], init: &[RowPair], alpha: f32) -> Result<()> {
        let n_dets = self.feats.len() / self.dim.max(1);
        let end = check_update((blend, init), n_dets, self.started())?;
        let dim = self.dim;
        if self.rows.len() < end * dim {
            self.rows.resize(end * dim, 0.0);
        }
        for &(r, d) in blend {
            let f = &self.feats[d as usize * dim..(d as usize + 1) * dim];
            ema_blend(
                &mut self.rows[r as usize * dim..(r as usize + 1) * dim],
                f,
                alpha,
            );
        }
        for &(r, d) in init {
            let row = &mut self.rows[r as usize * dim..(r as usize + 1) * dim];
            row.copy_from_slice(&self.feats[d as usize * dim..(d as usize + 1) * dim]);
            l2_normalize(row, dim);
        }
        Ok(())
    }
}
