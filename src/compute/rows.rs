//! Appearance rows kept by a backend between frames: one `dim`-long, L2-normalised embedding
//! per track at a stable row id (StrongSORT's EMA embedding, Du et al. 2023), so that a
//! crowd's galleries stay on the device and only the candidate pairs' costs cross the bus
//! ([`RowBackend::rows_costs`]). [`RowKey`] names one tracker's set of rows;
//! [`HostRows`] is the CPU reference of the calls (`shaders/rows.wgsl` mirrors it operation
//! for operation). Per frame a tracker gives the detections' embeddings once
//! ([`RowBackend::rows_frame`]), asks for the costs of its candidate pairs, then
//! blends the matched detections into their rows and starts the new tracks' rows
//! ([`RowBackend::rows_update`]).
//!
//! A key may group its rows in spans of consecutive ids ([`RowKey::banks`]): one span per
//! track holds DeepSORT's bank of its last `budget` embeddings (Wojke et al. 2017) as a ring
//! the tracker writes with [`RowBackend::rows_update`]'s new rows, and
//! [`RowBackend::rows_min_costs`] gives the smallest cosine distance over a
//! span's filled rows.

use std::sync::Arc;

use super::check_distinct;
use crate::association::cost::{dot, ema_blend, l2_normalize};
use crate::{Error, Result};

/// One tracker's rows on a backend: the backend keeps them while a clone of the key lives.
#[derive(Debug, Clone)]
pub struct RowKey {
    pub(crate) token: Arc<()>,
    pub(crate) span: usize,
}

impl Default for RowKey {
    fn default() -> Self {
        Self::new()
    }
}

impl RowKey {
    /// A key of its own (an empty set of rows), one row per track.
    pub fn new() -> Self {
        Self::banks(1)
    }

    /// A key of its own whose rows come in spans of `span` consecutive ids (at least 1), span
    /// `s` holding rows `s * span .. (s + 1) * span`: the store grows by whole spans (rows not
    /// yet written are zeros) and a span never straddles the device's buffers.
    pub fn banks(span: usize) -> Self {
        Self {
            token: Arc::new(()),
            span: span.max(1),
        }
    }

    /// Rows per span.
    pub fn span(&self) -> usize {
        self.span
    }
}

/// `(row id, detection index)` pairs of the row calls.
pub type RowPair = (u32, u32);

/// `(first row, rows, detection index)` of [`RowBackend::rows_min_costs`]: the
/// rows `first .. first + rows`, within one span.
pub type RowSpan = (u32, u32, u32);

/// The error of a `rows_*` call on a backend without appearance rows.
fn no_rows() -> Error {
    Error::Invalid(
        "this compute backend keeps no appearance rows (the device-resident GPU backend does)"
            .into(),
    )
}

/// The candidates of a [`RowBackend::rows_costs_many`] call: pairs (one row each,
/// [`RowBackend::rows_costs`]) or span queries ([`RowBackend::rows_min_costs`]).
#[derive(Debug, Clone, Copy)]
pub enum RowCosts<'a> {
    /// `(row, detection)` pairs.
    Pairs(&'a [RowPair]),
    /// `(first row, rows, detection)` queries.
    Spans(&'a [RowSpan]),
}

/// One key's frame of a [`RowBackend::rows_frame_many`] call: the key, the input embeddings,
/// their length and the order the detections take them in.
pub type RowFrame<'a> = (&'a RowKey, &'a [f32], usize, &'a [u32]);

/// One key's update of a [`RowBackend::rows_update_many`] call: the key, the blended pairs,
/// the started pairs and the EMA weight.
pub type RowUpdate<'a> = (&'a RowKey, &'a [RowPair], &'a [RowPair], f32);

/// The appearance-row calls of a compute backend (a supertrait of
/// [`crate::compute::Backend`]): kept between frames by the device-resident GPU backend,
/// an [`Error::Invalid`] elsewhere (the defaults). The `_many` calls run several keys' calls
/// at once (the streams of a `StreamGroup`): each key gets what its own call would give; the
/// GPU runs them in one submission (one round trip for the costs).
pub trait RowBackend {
    /// Whether this backend keeps appearance rows between frames.
    fn device_rows(&self) -> bool {
        false
    }

    /// Takes the frame's detections for the rows of `key`: detection `t` is the input
    /// embedding `order[t]` of `feats` (`dim`-long rows), L2-normalised on the backend
    /// ([`HostRows::frame`]).
    fn rows_frame(&mut self, key: &RowKey, feats: &[f32], dim: usize, order: &[u32]) -> Result<()> {
        let _ = (key, feats, dim, order);
        Err(no_rows())
    }

    /// `1 - row . detection` of each `(row, detection)` pair of `key`'s rows and the frame's
    /// detections ([`HostRows::costs`]).
    fn rows_costs(&mut self, key: &RowKey, pairs: &[RowPair], out: &mut Vec<f32>) -> Result<()> {
        let _ = (key, pairs, out);
        Err(no_rows())
    }

    /// The smallest `1 - row . detection` over each `(first row, rows, detection)` query's
    /// rows, within one span of `key` ([`HostRows::min_costs`]: a DeepSORT bank's distance).
    fn rows_min_costs(
        &mut self,
        key: &RowKey,
        spans: &[RowSpan],
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let _ = (key, spans, out);
        Err(no_rows())
    }

    /// Blends the `blend` pairs' detections into their rows (EMA with `alpha`) and starts the
    /// `init` pairs' rows ([`HostRows::update`]).
    fn rows_update(
        &mut self,
        key: &RowKey,
        blend: &[RowPair],
        init: &[RowPair],
        alpha: f32,
    ) -> Result<()> {
        let _ = (key, blend, init, alpha);
        Err(no_rows())
    }

    /// The costs of one key's candidates: [`RowBackend::rows_costs`] of pairs,
    /// [`RowBackend::rows_min_costs`] of span queries.
    fn rows_costs_of(&mut self, key: &RowKey, c: RowCosts<'_>, out: &mut Vec<f32>) -> Result<()> {
        match c {
            RowCosts::Pairs(p) => self.rows_costs(key, p, out),
            RowCosts::Spans(s) => self.rows_min_costs(key, s, out),
        }
    }

    /// [`RowBackend::rows_frame`] of several keys.
    fn rows_frame_many(&mut self, frames: &[RowFrame<'_>]) -> Result<()> {
        for &(key, feats, dim, order) in frames {
            self.rows_frame(key, feats, dim, order)?;
        }
        Ok(())
    }

    /// The costs of several keys' candidates, `out[k]` those of `calls[k]`.
    fn rows_costs_many(
        &mut self,
        calls: &[(&RowKey, RowCosts<'_>)],
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        out.resize_with(calls.len(), Vec::new);
        for (&(key, c), o) in calls.iter().zip(out.iter_mut()) {
            self.rows_costs_of(key, c, o)?;
        }
        Ok(())
    }

    /// [`RowBackend::rows_update`] of several keys.
    fn rows_update_many(&mut self, updates: &[RowUpdate<'_>]) -> Result<()> {
        for &(key, blend, init, alpha) in updates {
            self.rows_update(key, blend, init, alpha)?;
        }
        Ok(())
    }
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

/// Checks span queries against `n_dets` detections and a store of `started` rows in spans of
/// `span`: every detection in range, every query within one span of started rows.
pub(crate) fn check_spans(
    spans: &[RowSpan],
    n_dets: usize,
    span: usize,
    started: usize,
) -> Result<()> {
    for &(r, n, d) in spans {
        if d as usize >= n_dets {
            return Err(Error::Invalid(format!(
                "appearance rows: detection {d} of {n_dets}"
            )));
        }
        let (r, n) = (r as usize, n as usize);
        if r % span + n > span {
            return Err(Error::Invalid(format!(
                "appearance rows: rows {r}..{} leave their span of {span}",
                r + n
            )));
        }
        // A query names its first row, which must be started even when it reads none.
        check_started(r + n.max(1), started)?;
    }
    Ok(())
}

/// Checks an update of a store holding `started` rows (whole spans of `span`) against
/// `n_dets` detections: every detection in range, no row id twice, every blended row started,
/// and the store grown by at most a span per row the update starts (so that a row id cannot
/// ask for an unbounded store); returns the rows started after it (whole spans).
pub(crate) fn check_update(
    (blend, init): (&[RowPair], &[RowPair]),
    n_dets: usize,
    (started, span): (usize, usize),
) -> Result<usize> {
    check_started(check_pairs(blend, n_dets)?, started)?;
    let end = check_pairs(init, n_dets)?;
    let limit = started + init.len() * span;
    if end > limit {
        return Err(Error::Invalid(format!(
            "appearance rows: row {} would leave rows unstarted ({started} started, {} new)",
            end - 1,
            init.len()
        )));
    }
    // Every id is now below `limit`, so the check's bitmap is bounded by the store and the
    // update, never by a bad id.
    let ids = blend.iter().chain(init).map(|p| p.0 as usize);
    check_distinct(ids, limit, "appearance rows: row")?;
    Ok(started.max(end.next_multiple_of(span)))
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
#[derive(Debug, Clone)]
pub struct HostRows {
    dim: usize,
    span: usize,
    rows: Vec<f32>,
    feats: Vec<f32>,
}

impl Default for HostRows {
    fn default() -> Self {
        Self::new()
    }
}

impl HostRows {
    /// An empty store of one row per track ([`RowKey::new`]).
    pub fn new() -> Self {
        Self::banks(1)
    }

    /// An empty store whose rows come in spans of `span` ([`RowKey::banks`]).
    pub fn banks(span: usize) -> Self {
        Self {
            dim: 0,
            span: span.max(1),
            rows: Vec::new(),
            feats: Vec::new(),
        }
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

    /// The smallest `1 - row . detection` over each span query's rows (`f32::INFINITY` over
    /// none; `<`, so a NaN never wins), into `out`, as a DeepSORT bank's distance
    /// ([`crate::appearance::Gallery::distance`]).
    pub fn min_costs(&self, spans: &[RowSpan], out: &mut Vec<f32>) -> Result<()> {
        let n_dets = self.feats.len() / self.dim.max(1);
        check_spans(spans, n_dets, self.span, self.started())?;
        let dim = self.dim;
        out.clear();
        out.extend(spans.iter().map(|&(r, n, d)| {
            let f = &self.feats[d as usize * dim..(d as usize + 1) * dim];
            (r as usize..(r + n) as usize).fold(f32::INFINITY, |m, r| {
                let v = 1.0 - dot(&self.rows[r * dim..(r + 1) * dim], f);
                if v < m { v } else { m }
            })
        }));
        Ok(())
    }

    /// Blends each `blend` pair's detection into its row (EMA with `alpha`, then
    /// normalised) and sets each `init` pair's row to its detection normalised again; row
    /// ids are distinct within and across the two lists, blended rows started, and the store
    /// grows by at most a span per row `init` starts.
    pub fn update(&mut self, blend: &[RowPair], init: &[RowPair], alpha: f32) -> Result<()> {
        let n_dets = self.feats.len() / self.dim.max(1);
        let end = check_update((blend, init), n_dets, (self.started(), self.span))?;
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
