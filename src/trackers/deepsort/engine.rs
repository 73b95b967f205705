//! The tracking core shared by DeepSORT (Wojke et al. 2017, official `deep_sort/tracker.py`,
//! `track.py` and `deep_sort_app.py`) and StrongSORT (Du et al. 2023, the same files in its
//! repository), which differ only in the switches of [`EngineParams`].
//!
//! Per frame, in the official order: keep detections with `score >= min_confidence` and
//! height `>= min_detection_height`, sorted by the app's non-maximum suppression (best score
//! first); warp every track by the frame's camera motion (StrongSORT ECC); Kalman predict;
//! match confirmed tracks by gated appearance (cascade or global); match unconfirmed tracks
//! and the unmatched confirmed tracks last seen one frame ago by IoU; update matched tracks
//! (Kalman, gallery, confirmation after `n_init` hits); delete missed tentative tracks and
//! tracks missed more than `max_age` times; start a tentative track per unmatched detection.
//! Confirmed tracks updated this frame or the frame before are reported with their Kalman box.
//!
//! The numeric work goes to the shared compute backend ([`SharedBackend`]): Kalman predict of
//! all tracks, Kalman update (NSA) of the matched pairs, and on the dense path the Mahalanobis
//! gating matrix, the cosine distances (minimum over the bank, or against the EMA embedding),
//! the IoU matrix, the L2 normalisation of the detection embeddings and the EMA gallery
//! update. On the sparse path (crowds, and every gated stage in `Auto`) the backend gives each
//! track's gate ([`crate::compute::Backend::gates`]: on a GPU the Cholesky factors of the
//! device-resident state, no covariance fetched), and the candidate costs, the normalisation
//! and the EMA run on the host (`frame`, `super::sparse`), except on a backend that keeps
//! appearance rows (`rows`: the galleries, EMA embeddings or banks, stay on the device, which
//! gives the candidates' cosine distances; a cascade asks once for all its levels). The host
//! keeps the per-track bookkeeping: the ECC warp of each track (StrongSORT, a 3x3 transform
//! per track), gating thresholds and the motion blend on the returned matrices, the
//! assignment and the life cycle.

use super::appearance::appearance_cost;
use super::sparse::{Levels, SparseFrame};
use crate::Result;
use crate::appearance::{Gallery, GalleryKind};
use crate::association::assignment::Solver;
use crate::association::cascade::{global_matching, matching_cascade};
use crate::association::cost::{fuse_motion, gate_cost};
use crate::association::stage::{StageResult, min_cost_matching, min_cost_matching_sparse};
use crate::compute::SharedBackend;
use crate::geometry::tlwh_to_xyxy;
use crate::motion::cmc::warp_or_identity;
use crate::motion::{CHI2INV95, MotionModel, TrackBatch, XyahParams, apply_warp};
use crate::trackers::lifecycle::{Lifecycle, TrackState};
use crate::trackers::phases::{Phase, timed};
use crate::trackers::{AssociationMode, FrameInput, TrackOutput};

mod frame;
pub(super) mod rows;

/// Cost given to pairs outside the Mahalanobis gate (official `INFTY_COST`).
pub(super) const INFTY_COST: f32 = 1e5;

/// The switches and thresholds of one DeepSORT-family tracker.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EngineParams {
    pub min_confidence: f32,
    pub min_detection_height: f32,
    pub nms_max_overlap: f32,
    pub max_cosine_distance: f32,
    pub gallery: GalleryKind,
    pub max_iou_distance: f32,
    pub max_age: u32,
    pub n_init: u32,
    /// NSA Kalman filter (measurement noise scaled by `1 - score`).
    pub nsa: bool,
    /// Appearance/motion blend weight `lambda` of StrongSORT's MC cost; `None`: appearance only.
    pub mc_lambda: Option<f32>,
    /// DeepSORT's matching cascade; `false` is StrongSORT's `--woC` global matching.
    pub cascade: bool,
    /// Apply the frame's camera warp to the tracks (StrongSORT `--ECC`), when given; warps
    /// farther than `max_warp_distance` (Frobenius) from the identity are ignored.
    pub max_warp_distance: Option<f32>,
}

/// One track. DeepSORT's `Confirmed` is `Confirmed` or `Lost` here (a confirmed track that
/// missed frames), its `time_since_update` is the frames since the last hit.
#[derive(Debug, Clone)]
pub(super) struct Track {
    id: u64,
    pub slot: usize,
    life: Lifecycle,
    score: f32,
    /// The track's gallery on the host; empty while the rows are on the backend
    /// (`Engine::rows`).
    pub gallery: Gallery,
    /// The track's row on the backend (`Engine::rows`; a bank's first row), else [`NO_ROW`].
    pub row: u32,
    /// Embeddings written to the track's rows (a bank's ring position).
    pub written: u32,
}

/// [`Track::row`] of a track without a row on the backend: its gallery is on the host, or its
/// row had another embedding length (it counts as none, cost 1).
pub(super) const NO_ROW: u32 = u32::MAX;

impl Track {
    fn is_confirmed(&self) -> bool {
        matches!(self.life.state(), TrackState::Confirmed | TrackState::Lost)
    }
}

/// The kept detections of one frame, in the app's order.
pub(super) struct FrameDets {
    pub tlwh: Vec<[f32; 4]>,
    scores: Vec<f32>,
    pub features: Vec<f32>,
    pub dim: usize,
    /// The frame takes the sparse path: its appearance costs are computed on the host, so its
    /// embeddings are normalised (and EMA galleries blended) there too, rather than on a
    /// device that would only read them back.
    sparse: bool,
}

/// Tracks, Kalman states and solver of a DeepSORT-family tracker.
#[derive(Debug, Clone)]
pub(crate) struct Engine {
    params: EngineParams,
    tracks: Vec<Track>,
    batch: TrackBatch,
    solver: Solver,
    next_id: u64,
    /// Frames seen since the last reset (the life cycle's clock).
    frame: u32,
    /// Where the numeric kernels run.
    backend: SharedBackend,
    /// Dense or sparse association.
    pub mode: AssociationMode,
    /// Embedding buffers reused from frame to frame (a crowd's embeddings are megabytes:
    /// fresh allocations would be paged in anew every frame).
    scratch: [Vec<f32>; 3],
    /// StrongSORT's EMA embeddings on the backend (`rows`), when it keeps them.
    rows: Option<rows::DeviceRows>,
}

impl Engine {
    /// An empty tracker whose kernels run on `backend`.
    pub fn new(params: EngineParams, backend: SharedBackend) -> Self {
        let batch = TrackBatch::new(Self::model(&params));
        Self {
            params,
            tracks: Vec::new(),
            batch,
            solver: Solver::new(),
            next_id: 1,
            frame: 0,
            backend,
            mode: AssociationMode::Auto,
            scratch: Default::default(),
            rows: None,
        }
    }

    fn model(params: &EngineParams) -> MotionModel {
        MotionModel::Xyah(XyahParams {
            nsa: params.nsa,
            ..XyahParams::default()
        })
    }

    /// The tracker's settings.
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// Forgets every track and restarts ids at 1.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.batch = TrackBatch::new(Self::model(&self.params));
        self.next_id = 1;
        self.frame = 0;
        self.rows = None;
    }

    /// The tracks held, those not matched in the last frame, and the embeddings in their
    /// galleries.
    pub fn state_size(&self) -> crate::trackers::StateSize {
        crate::trackers::StateSize {
            tracks: self.tracks.len(),
            lost: self
                .tracks
                .iter()
                .filter(|t| t.life.frames_since_update(self.frame) > 0)
                .count(),
            // A track whose gallery is on the backend counts the embeddings its rows hold (a
            // track whose rows had another embedding length, those it held, as the host's
            // gallery keeps them until its next match).
            samples: self
                .tracks
                .iter()
                .map(|t| match &self.rows {
                    Some(r) => r.filled(t) as usize,
                    None => t.gallery.len(),
                })
                .sum(),
        }
    }

    /// Advances by one frame.
    pub fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<TrackOutput>> {
        self.place_rows()?;
        let dets = self.select(input)?;
        timed(Phase::Predict, || {
            if let (Some(max), Some(warp)) = (self.params.max_warp_distance, input.warp) {
                // The warp moves the means alone (a device-resident covariance stays there;
                // the edited means go up with the next call).
                let warp = warp_or_identity(&warp, max);
                for t in &self.tracks {
                    apply_warp(&mut self.batch, t.slot, &warp);
                }
            }
            self.backend.predict(&mut self.batch)?;
            if dets.sparse {
                return Ok(());
            }
            // The dense gating kernel reads the host's covariances (the sparse path asks the
            // backend for the gates alone).
            let slots: Vec<usize> = self.tracks.iter().map(|t| t.slot).collect();
            self.backend.fetch(&mut self.batch, &slots)
        })?;
        self.frame += 1;
        let assoc = timed(Phase::Assign, || self.associate(&dets))?;
        let pairs: Vec<(usize, usize)> = assoc
            .matches
            .iter()
            .map(|&(k, d)| (self.tracks[k].slot, d))
            .collect();
        timed(Phase::Update, || {
            self.backend
                .update(&mut self.batch, &pairs, &dets.tlwh, &dets.scores)?;
            self.update_galleries(&dets, &assoc.matches)
        })?;
        let new_rows = timed(Phase::Update, || {
            self.rows_update(&assoc.matches, &assoc.unmatched_detections)
        })?;
        let (frame, p) = (self.frame, &self.params);
        for &(k, d) in &assoc.matches {
            let t = &mut self.tracks[k];
            t.score = dets.scores[d];
            t.life.hit(frame, p.n_init);
        }
        for k in assoc.unmatched_tracks {
            let life = &mut self.tracks[k].life;
            life.miss(frame);
            life.expire(frame, p.max_age);
        }
        self.start_tracks(&dets, &assoc.unmatched_detections, &new_rows)?;
        self.scratch[0] = dets.features;
        self.remove_deleted();
        Ok(self
            .tracks
            .iter()
            .filter(|t| t.is_confirmed() && t.life.frames_since_update(frame) <= 1)
            .map(|t| TrackOutput {
                id: t.id,
                tlwh: self.batch.tlwh(t.slot),
                score: t.score,
            })
            .collect())
    }

    /// Appearance stage for confirmed tracks, then the IoU stage; indices are positions in
    /// `tracks` and in `dets`. Dense matrices or, on the sparse path, candidate pairs
    /// ([`SparseFrame`]) feed the same stages.
    fn associate(&mut self, dets: &FrameDets) -> Result<StageResult> {
        let sparse = dets.sparse;
        let Self {
            params: p,
            tracks,
            batch,
            solver,
            frame,
            backend,
            rows: device_rows,
            ..
        } = self;
        let age = |k: usize| tracks[k].life.frames_since_update(*frame);
        let (confirmed, unconfirmed): (Vec<usize>, Vec<usize>) =
            (0..tracks.len()).partition(|&k| tracks[k].is_confirmed());
        let all_dets: Vec<usize> = (0..dets.tlwh.len()).collect();
        let mut grid = sparse.then(|| SparseFrame::new(dets));
        let mut gates = Vec::new();
        if sparse {
            let slots: Vec<usize> = tracks.iter().map(|t| t.slot).collect();
            gates = timed(Phase::Costs, || backend.gates(batch, &slots, false))?;
        }
        let gated = |rows: &[usize], cols: &[usize]| -> Result<Vec<f32>> {
            let feats: Vec<f32> = cols
                .iter()
                .flat_map(|&d| &dets.features[d * dets.dim..(d + 1) * dets.dim])
                .copied()
                .collect();
            let galleries: Vec<&Gallery> = rows.iter().map(|&k| &tracks[k].gallery).collect();
            let mut cost = appearance_cost(backend, p.gallery, &galleries, &feats, dets.dim)?;
            let boxes: Vec<[f32; 4]> = cols.iter().map(|&d| dets.tlwh[d]).collect();
            let slots: Vec<usize> = rows.iter().map(|&k| tracks[k].slot).collect();
            let mut gating = Vec::new();
            backend.call(|b| b.gating_matrix(batch, &slots, &boxes, false, &mut gating))?;
            let n = cols.len();
            for (row, g) in cost.chunks_mut(n.max(1)).zip(gating.chunks(n.max(1))) {
                match p.mc_lambda {
                    Some(l) => fuse_motion(row, g, l, CHI2INV95[3], INFTY_COST),
                    None => gate_cost(row, n, 0, g, CHI2INV95[3], INFTY_COST),
                }
            }
            Ok(cost)
        };
        let state = (&tracks[..], &*batch);
        // With the galleries on the backend a cascade's costs come in one call for all its
        // levels (one round trip), each level taking its own.
        let full = match (grid.as_mut(), device_rows.as_ref()) {
            (Some(g), Some(r)) if p.cascade => Some(timed(Phase::Costs, || {
                g.gated_with(
                    p,
                    state,
                    &gates,
                    dets,
                    (&confirmed, &all_dets),
                    (r, backend),
                )
            })?),
            _ => None,
        };
        let levels = full.as_ref().map(|f| Levels::new(f, &confirmed));
        let mut stage = |rows: &[usize], cols: &[usize]| match grid.as_mut() {
            Some(g) => {
                let costs = timed(Phase::Costs, || match (&levels, device_rows.as_ref()) {
                    (Some(l), _) => Ok(l.level(rows, cols)),
                    (None, Some(r)) => {
                        g.gated_with(p, state, &gates, dets, (rows, cols), (r, backend))
                    }
                    (None, None) => Ok(g.gated(p, state, &gates, dets, rows, cols)),
                })?;
                min_cost_matching_sparse(solver, rows, cols, p.max_cosine_distance, costs)
            }
            None => {
                let costs = |r: &[usize], c: &[usize]| timed(Phase::Costs, || gated(r, c));
                min_cost_matching(solver, rows, cols, p.max_cosine_distance, costs)
            }
        };
        let a = if p.cascade {
            matching_cascade(p.max_age, &confirmed, age, &all_dets, &mut stage)?
        } else {
            global_matching(&confirmed, &all_dets, &mut stage)?
        };
        let (recent, old): (Vec<usize>, Vec<usize>) =
            a.unmatched_tracks.iter().partition(|&&k| age(k) == 1);
        let candidates: Vec<usize> = unconfirmed.into_iter().chain(recent).collect();
        // The official IoU cost gives tracks missed for more than a frame `INFTY_COST`; no
        // candidate is one (a tentative track is removed at its first miss), so none is masked.
        debug_assert!(candidates.iter().all(|&k| age(k) == 1));
        let b = match grid.as_mut().filter(|_| p.max_iou_distance < 1.0) {
            Some(g) => {
                let cols = &a.unmatched_detections;
                let costs = timed(Phase::Costs, || {
                    g.iou(state, &candidates, cols, p.max_iou_distance)
                });
                min_cost_matching_sparse(solver, &candidates, cols, p.max_iou_distance, costs)?
            }
            None => {
                let iou = |rows: &[usize], cols: &[usize]| -> Result<Vec<f32>> {
                    let t: Vec<[f32; 4]> = rows
                        .iter()
                        .map(|&k| tlwh_to_xyxy(batch.tlwh(tracks[k].slot)))
                        .collect();
                    let d: Vec<[f32; 4]> =
                        cols.iter().map(|&j| tlwh_to_xyxy(dets.tlwh[j])).collect();
                    let mut cost = backend.iou_matrix(&t, &d, false)?;
                    for v in &mut cost {
                        *v = 1.0 - *v;
                    }
                    Ok(cost)
                };
                let cols = &a.unmatched_detections;
                let costs = |r: &[usize], c: &[usize]| timed(Phase::Costs, || iou(r, c));
                min_cost_matching(solver, &candidates, cols, p.max_iou_distance, costs)?
            }
        };
        let mut matches = a.matches;
        matches.extend(b.matches);
        let mut unmatched = old;
        unmatched.extend(b.unmatched_tracks);
        Ok(StageResult {
            matches,
            unmatched_tracks: unmatched,
            unmatched_detections: b.unmatched_detections,
        })
    }
}
