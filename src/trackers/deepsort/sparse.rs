//! The sparse path of the DeepSORT-family engine (see [`crate::association::sparse`]): the
//! costs of a stage are computed only for the pairs that can pass it, found through one grid
//! over the frame's detections.
//!
//! * Appearance stage: a detection can pass the Mahalanobis gate (`chi2inv95(4)`) only if its
//!   centre lies in the axis-aligned box [`Gate::bounds`] gives around the track's projected
//!   centre, so the grid is queried with that box, widened by the track's own uncertainty;
//!   the gating distance, the cosine distance (minimum over the bank, or against the EMA
//!   embedding) and StrongSORT's motion blend are then computed per candidate with the
//!   operations of the dense path, and pairs above `max_distance` dropped.
//! * IoU stage: only overlapping pairs (a pair without overlap costs 1, above any
//!   `max_iou_distance < 1`).
//!
//! Each track's candidates and costs depend on that track alone, so a crowd's rows are
//! computed over the cores in contiguous chunks and their pairs concatenated in row order:
//! the same pairs, bit for bit, on any thread count.

use super::appearance::ema_row;
use super::engine::rows::DeviceRows;
use super::engine::{EngineParams, FrameDets, INFTY_COST, Track};
use crate::appearance::GalleryKind;
use crate::association::cost::{dot, fused_motion, gated, within_gate};
use crate::association::sparse::{Entry, SparseCosts};
use crate::compute::SharedBackend;
use crate::geometry::{BoxGrid, iou, tlwh_to_xyxy};
use crate::motion::{CHI2INV95, Gate, TrackBatch};
use crate::{Error, Result};

/// Rows (tracks) of a stage below which its costs are computed on the calling thread: a
/// thread costs about as much as a few hundred tracks' candidate costs.
const PARALLEL_MIN_ROWS: usize = 512;

/// A grid over one frame's detections and the column positions of the current stage.
pub(super) struct SparseFrame {
    xyxy: Vec<[f32; 4]>,
    grid: BoxGrid,
    /// Position of each detection in the current stage's column list (`u32::MAX`: absent).
    col_pos: Vec<u32>,
}

impl SparseFrame {
    pub fn new(dets: &FrameDets) -> Self {
        let xyxy: Vec<[f32; 4]> = dets.tlwh.iter().map(|&b| tlwh_to_xyxy(b)).collect();
        Self {
            grid: BoxGrid::new(&xyxy),
            col_pos: vec![u32::MAX; xyxy.len()],
            xyxy,
        }
    }

    fn set_cols(&mut self, cols: &[usize]) {
        self.col_pos.fill(u32::MAX);
        for (j, &c) in cols.iter().enumerate() {
            self.col_pos[c] = j as u32;
        }
    }

    /// The appearance stage's costs of the tracks `rows` against the detections `cols`, as
    /// positions in those lists: the pairs within the gate whose (blended) cost is at most
    /// `p.max_cosine_distance`. `gates[k]` is track `k`'s gate ([`Backend::gates`]).
    ///
    /// [`Backend::gates`]: crate::compute::Backend::gates
    pub fn gated(
        &mut self,
        p: &EngineParams,
        (tracks, batch): (&[Track], &TrackBatch),
        gates: &[Option<Gate>],
        dets: &FrameDets,
        rows: &[usize],
        cols: &[usize],
    ) -> SparseCosts {
        self.set_cols(cols);
        let limit = f64::from(p.max_cosine_distance);
        let this = &*self;
        let entries = by_rows(rows, |r, k, found, out| {
            let gallery = &tracks[k].gallery;
            let ema =
                matches!(p.gallery, GalleryKind::Ema { .. }).then(|| ema_row(gallery, dets.dim));
            this.within_gate(gates.get(k), batch, dets, cols, found, |j, d, g| {
                let feat = &dets.features[d * dets.dim..(d + 1) * dets.dim];
                let app = match ema {
                    // A missing EMA row counts as zeros, as on the dense path: `1 - 0`.
                    Some(None) => 1.0,
                    Some(Some(e)) => 1.0 - dot(e, feat),
                    None => gallery.samples().filter(|s| s.len() == dets.dim).fold(
                        f32::INFINITY,
                        |m, s| {
                            let v = 1.0 - dot(s, feat);
                            if v < m { v } else { m }
                        },
                    ),
                };
                let cost = blended(p, app, g);
                if f64::from(cost) <= limit {
                    out.push(Entry {
                        row: r as u32,
                        col: j,
                        cost: f64::from(cost),
                    });
                }
            });
        });
        SparseCosts {
            rows: rows.len(),
            cols: cols.len(),
            entries,
        }
    }

    /// As [`SparseFrame::gated`], with each track's gallery on the compute backend
    /// (`Track::row`, [`DeviceRows`]): the pairs within the gate are collected first, the
    /// backend gives their cosine distances in one call ([`RowBackend::rows_costs`], or
    /// [`RowBackend::rows_min_costs`] over a bank), then the blend and the threshold are
    /// applied as there.
    ///
    /// [`RowBackend::rows_costs`]: crate::compute::RowBackend::rows_costs
    /// [`RowBackend::rows_min_costs`]: crate::compute::RowBackend::rows_min_costs
    pub fn gated_with(
        &mut self,
        p: &EngineParams,
        (tracks, batch): (&[Track], &TrackBatch),
        gates: &[Option<Gate>],
        dets: &FrameDets,
        (rows, cols): (&[usize], &[usize]),
        (device, backend): (&DeviceRows, &SharedBackend),
    ) -> Result<SparseCosts> {
        self.set_cols(cols);
        let this = &*self;
        // The gating distance rides in `cost` until the appearance is known.
        let within = by_rows(rows, |r, k, found, out| {
            this.within_gate(gates.get(k), batch, dets, cols, found, |j, _, g| {
                out.push(Entry {
                    row: r as u32,
                    col: j,
                    cost: f64::from(g),
                });
            });
        });
        let query = |e: &Entry| device.query(&tracks[rows[e.row as usize]]);
        let queries = within
            .iter()
            .filter_map(|e| query(e).map(|(r, n)| (r, n, cols[e.col as usize] as u32)));
        let mut costs = Vec::new();
        let asked = device.costs(backend, queries, &mut costs)?;
        if costs.len() != asked {
            return Err(Error::Invalid(format!(
                "appearance rows: {} costs for {asked} pairs",
                costs.len()
            )));
        }
        let mut costs = costs.into_iter();
        let limit = f64::from(p.max_cosine_distance);
        let entries = within
            .into_iter()
            .filter_map(|e| {
                // A track without a row (of this embedding length) has no embedding of it.
                let app = match query(&e) {
                    None => device.missing(),
                    Some(_) => costs.next()?,
                };
                let cost = f64::from(blended(p, app, e.cost as f32));
                (cost <= limit).then_some(Entry { cost, ..e })
            })
            .collect();
        Ok(SparseCosts {
            rows: rows.len(),
            cols: cols.len(),
            entries,
        })
    }

    /// `f(j, d, g)` for each detection `d = cols[j]` within the Mahalanobis gate of a track
    /// (`gate`; none without one), `g` its gating distance, in ascending `j`.
    fn within_gate(
        &self,
        gate: Option<&Option<Gate>>,
        batch: &TrackBatch,
        dets: &FrameDets,
        cols: &[usize],
        found: &mut Vec<u32>,
        mut f: impl FnMut(u32, usize, f32),
    ) {
        let Some(gate) = gate.copied().flatten() else {
            return;
        };
        let threshold = CHI2INV95[3];
        let rect = gate.bounds(threshold).map(|[rx, ry]| {
            let [cx, cy] = gate.centre();
            [cx - rx, cy - ry, cx + rx, cy + ry]
        });
        self.candidates(rect, cols, found);
        for &j in found.iter() {
            let d = cols[j as usize];
            let g = gate.distance(batch.model(), dets.tlwh[d]);
            // A pair outside the gate costs `INFTY_COST` whatever its appearance.
            if within_gate(g, threshold) {
                f(j, d, g);
            }
        }
    }

    /// The IoU stage's costs `1 - IoU` of the tracks `rows` against the detections `cols`,
    /// the pairs at most `max_distance` (below 1) only.
    pub fn iou(
        &mut self,
        (tracks, batch): (&[Track], &TrackBatch),
        rows: &[usize],
        cols: &[usize],
        max_distance: f32,
    ) -> SparseCosts {
        self.set_cols(cols);
        let this = &*self;
        let entries = by_rows(rows, |r, k, found, out| {
            let t = tlwh_to_xyxy(batch.tlwh(tracks[k].slot));
            this.candidates(Some(t), cols, found);
            for &j in found.iter() {
                let cost = 1.0 - iou(t, this.xyxy[cols[j as usize]]);
                if cost <= max_distance {
                    out.push(Entry {
                        row: r as u32,
                        col: j,
                        cost: f64::from(cost),
                    });
                }
            }
        });
        SparseCosts {
            rows: rows.len(),
            cols: cols.len(),
            entries,
        }
    }

    /// The positions in `cols` of the detections whose box meets `rect` (`None`: all of
    /// `cols`), ascending, into `found`.
    fn candidates(&self, rect: Option<[f32; 4]>, cols: &[usize], found: &mut Vec<u32>) {
        found.clear();
        match rect {
            Some(r) => {
                self.grid.query(&r, 1.0, found);
                found.retain_mut(|d| {
                    *d = self.col_pos[*d as usize];
                    *d != u32::MAX
                });
                found.sort_unstable();
            }
            None => found.extend(0..cols.len() as u32),
        }
    }
}

/// The costs of the tracks `full_rows` against every detection (columns = detection
/// indices), indexed once a frame so that each level of a matching cascade takes its own
/// ([`Levels::level`]) without going over the whole frame's tracks and pairs again.
pub(super) struct Levels<'a> {
    full: &'a SparseCosts,
    /// Position in `full_rows` of each track index (`u32::MAX`: not there).
    pos: Vec<u32>,
    /// Where each full row's entries start (they come sorted by row).
    start: Vec<u32>,
}

impl<'a> Levels<'a> {
    /// Indexes `full`, whose rows are the tracks `full_rows`.
    pub(super) fn new(full: &'a SparseCosts, full_rows: &[usize]) -> Self {
        let tracks = full_rows.iter().max().map_or(0, |&k| k + 1);
        let mut pos = vec![u32::MAX; tracks];
        for (i, &k) in full_rows.iter().enumerate() {
            pos[k] = i as u32;
        }
        Self {
            full,
            pos,
            start: full.row_starts(),
        }
    }

    /// The costs of the tracks `rows` against the detections `cols`: the entries
    /// [`SparseFrame::gated_with`] would give for `rows` and `cols`, in its order (each pair's
    /// cost depends on that pair alone), so that a matching cascade computes its costs once
    /// for all levels.
    pub(super) fn level(&self, rows: &[usize], cols: &[usize]) -> SparseCosts {
        let mut col_of = vec![u32::MAX; self.full.cols];
        for (j, &d) in cols.iter().enumerate() {
            col_of[d] = j as u32;
        }
        let mut entries = Vec::new();
        for (r, &k) in rows.iter().enumerate() {
            let Some(&i) = self.pos.get(k).filter(|&&i| i != u32::MAX) else {
                continue;
            };
            let from = entries.len();
            let (a, b) = (self.start[i as usize], self.start[i as usize + 1]);
            let own = &self.full.entries[a as usize..b as usize];
            entries.extend(own.iter().filter_map(|e| {
                let col = *col_of.get(e.col as usize)?;
                (col != u32::MAX).then_some(Entry {
                    row: r as u32,
                    col,
                    cost: e.cost,
                })
            }));
            entries[from..].sort_unstable_by_key(|e| e.col);
        }
        SparseCosts {
            rows: rows.len(),
            cols: cols.len(),
            entries,
        }
    }
}

/// The stage's cost of a pair within the gate from its appearance cost `app` and gating
/// distance `g`: StrongSORT's motion blend, or DeepSORT's gated appearance.
fn blended(p: &EngineParams, app: f32, g: f32) -> f32 {
    let threshold = CHI2INV95[3];
    match p.mc_lambda {
        Some(l) => fused_motion(app, g, l, threshold, INFTY_COST),
        None => gated(app, g, threshold, INFTY_COST),
    }
}

/// The entries `row(r, rows[r], found, out)` pushes for every row position `r`, in row
/// order: over the cores in contiguous chunks of rows when there are enough (each chunk with
/// its own candidate scratch `found`), the chunks' entries concatenated, so that they are the
/// same, sorted by `(row, col)`, on any thread count.
fn by_rows(
    rows: &[usize],
    row: impl Fn(usize, usize, &mut Vec<u32>, &mut Vec<Entry>) + Sync,
) -> Vec<Entry> {
    crate::parallel::flat_map_chunks(rows, PARALLEL_MIN_ROWS, |start, chunk| {
        let (mut found, mut out) = (Vec::new(), Vec::new());
        for (i, &k) in chunk.iter().enumerate() {
            row(start + i, k, &mut found, &mut out);
        }
        out
    })
}
