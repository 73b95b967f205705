//! Reference test of the DeepSORT-family frame loop: the official `deep_sort_app.py` frame
//! (height and score filters, NMS order), `Tracker.predict` / `update` / `_match`, `Track` and
//! `linear_assignment.py` (`min_cost_matching`, `matching_cascade`, `gate_cost_matrix`) of
//! nwojke/deep_sort, with StrongSORT's switches (dyhBUPT/StrongSORT: camera update, NSA, EMA
//! embedding, gating then blending with the Mahalanobis distance, `--woC` global matching)
//! transcribed plainly, one Kalman filter per track. It runs beside [`DeepSort`] and
//! [`StrongSort`] on seeded crowded scenes ([`crate::trackers::test_scene`]) with random
//! settings; every frame's output (ids, boxes, scores, order) and the number of tracks kept must
//! be equal.
//!
//! The numerics are the crate's (the Kalman filter, the dot product, the IoU, the assignment
//! solver); the order the official code computes in is kept, with crowdsort's documented
//! deviations: unmatched tracks and detections are listed in the order of their stage's lists,
//! and embeddings are L2-normalised once on arrival and again as a gallery stores them.

use glam::Mat3;

use super::nms::nms_order;
use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::association::cost::{cosine_distance, ema_blend, l2_normalize};
use crate::geometry::{iou_matrix, tlwh_to_xyxy};
use crate::motion::cmc::{apply_warp, warp_or_identity};
use crate::motion::{MotionModel, TrackBatch, XyahParams};
use crate::synth::rng::Rng;
use crate::trackers::strongsort::{StrongSort, StrongSortConfig};
use crate::trackers::test_scene::{DIM, SceneFrame, same_on_every_path, scene, value};

/// `kalman_filter.chi2inv95[4]`.
const GATE: f32 = 9.4877;
/// `linear_assignment.INFTY_COST`.
const INFTY: f32 = 1e5;

/// The official `Track`.
struct RefTrack {
    kf: TrackBatch,
    id: u64,
    hits: u32,
    time_since_update: u32,
    confirmed: bool,
    deleted: bool,
    /// Every stored embedding (a bank), or the one EMA embedding.
    features: Vec<Vec<f32>>,
    score: f32,
}

/// A detection after the app's filters.
struct Det {
    tlwh: [f32; 4],
    score: f32,
    feature: Vec<f32>,
}

/// `(matches, unmatched tracks, unmatched detections)`.
type Stage = (Vec<(usize, usize)>, Vec<usize>, Vec<usize>);

/// `min_cost_matching` over the `cost` of `rows x cols`.
fn min_cost_matching(max: f32, rows: &[usize], cols: &[usize], cost: Vec<f32>) -> Stage {
    if rows.is_empty() || cols.is_empty() {
        return (Vec::new(), rows.to_vec(), cols.to_vec());
    }
    let limit = f64::from(max);
    let clipped: Vec<f64> = cost
        .iter()
        .map(|&c| {
            if f64::from(c) > limit {
                limit + 1e-5
            } else {
                f64::from(c)
            }
        })
        .collect();
    let pairs = linear_sum_assignment(&clipped, rows.len(), cols.len()).unwrap();
    let kept: Vec<(usize, usize)> = pairs
        .into_iter()
        .filter(|&(r, c)| clipped[r * cols.len() + c] <= limit)
        .collect();
    let u_rows = (0..rows.len()).filter(|r| kept.iter().all(|m| m.0 != *r));
    let u_cols = (0..cols.len()).filter(|c| kept.iter().all(|m| m.1 != *c));
    (
        kept.iter().map(|&(r, c)| (rows[r], cols[c])).collect(),
        u_rows.map(|r| rows[r]).collect(),
        u_cols.map(|c| cols[c]).collect(),
    )
}

/// How often each branch ran, so that the test can assert it reached them all.
#[derive(Debug, Default)]
struct Reached {
    appearance: usize,
    deep_cascade: usize,
    iou: usize,
    suppressed: usize,
    ignored_warps: usize,
    tentative_deleted: usize,
    aged_out: usize,
}

/// The official tracker with StrongSORT's switches, transcribed.
struct Reference {
    cfg: StrongSortConfig,
    tracks: Vec<RefTrack>,
    next_id: u64,
    reached: Reached,
}

impl Reference {
    /// `gated_metric`: the appearance distance, gated (and blended, with `--MC`).
    fn gated_metric(&self, dets: &[Det], rows: &[usize], cols: &[usize]) -> Vec<f32> {
        let boxes: Vec<[f32; 4]> = cols.iter().map(|&d| dets[d].tlwh).collect();
        let budget = if self.cfg.nn_budget == 0 {
            usize::MAX
        } else {
            self.cfg.nn_budget
        };
        let mut cost = Vec::with_capacity(rows.len() * cols.len());
        for &k in rows {
            let t = &self.tracks[k];
            let samples = &t.features[t.features.len().saturating_sub(budget)..];
            let gating = t.kf.gating_distance(0, &boxes, false);
            for (&d, &g) in cols.iter().zip(&gating) {
                let nearest = samples
                    .iter()
                    .map(|s| cosine_distance(s, &dets[d].feature, DIM)[0])
                    .fold(f32::INFINITY, f32::min);
                let c = if g > GATE { INFTY } else { nearest };
                let l = self.cfg.mc_lambda;
                cost.push(if self.cfg.mc {
                    l * c + (1.0 - l) * g
                } else {
                    c
                });
            }
        }
        cost
    }

    /// `iou_matching.iou_cost`.
    fn iou_cost(&self, dets: &[Det], rows: &[usize], cols: &[usize]) -> Vec<f32> {
        let d: Vec<[f32; 4]> = cols.iter().map(|&j| tlwh_to_xyxy(dets[j].tlwh)).collect();
        let mut cost = Vec::with_capacity(rows.len() * cols.len());
        for &k in rows {
            let t = &self.tracks[k];
            if t.time_since_update > 1 {
                cost.extend(std::iter::repeat_n(INFTY, cols.len()));
                continue;
            }
            let iou = iou_matrix(&[tlwh_to_xyxy(t.kf.tlwh(0))], &d, false);
            cost.extend(iou.iter().map(|v| 1.0 - v));
        }
        cost
    }

    /// `Tracker._match`.
    fn matches(&mut self, dets: &[Det]) -> Stage {
        let all: Vec<usize> = (0..dets.len()).collect();
        let (confirmed, unconfirmed): (Vec<usize>, Vec<usize>) =
            (0..self.tracks.len()).partition(|&k| self.tracks[k].confirmed);
        let max = self.cfg.max_cosine_distance;
        let stage = |rows: &[usize], cols: &[usize]| {
            min_cost_matching(max, rows, cols, self.gated_metric(dets, rows, cols))
        };
        let (matches_a, unmatched_a, u_dets) = if self.cfg.cascade {
            // `matching_cascade`.
            let (mut matches, mut u_dets) = (Vec::new(), all);
            let mut deep = 0;
            for level in 0..self.cfg.max_age {
                if u_dets.is_empty() {
                    break;
                }
                let level_tracks: Vec<usize> = confirmed
                    .iter()
                    .copied()
                    .filter(|&k| self.tracks[k].time_since_update == 1 + level)
                    .collect();
                if level_tracks.is_empty() {
                    continue;
                }
                let (m, _, u) = stage(&level_tracks, &u_dets);
                deep += if level > 0 { m.len() } else { 0 };
                matches.extend(m);
                u_dets = u;
            }
            let unmatched = confirmed
                .iter()
                .copied()
                .filter(|k| matches.iter().all(|m: &(usize, usize)| m.0 != *k))
                .collect();
            self.reached.deep_cascade += deep;
            (matches, unmatched, u_dets)
        } else {
            stage(&confirmed, &all)
        };
        self.reached.appearance += matches_a.len();
        let recent = |k: &usize| self.tracks[*k].time_since_update == 1;
        let candidates: Vec<usize> = unconfirmed
            .into_iter()
            .chain(unmatched_a.iter().copied().filter(recent))
            .collect();
        let cost = self.iou_cost(dets, &candidates, &u_dets);
        let iou_max = self.cfg.max_iou_distance;
        let (matches_b, unmatched_b, u_dets) =
            min_cost_matching(iou_max, &candidates, &u_dets, cost);
        self.reached.iou += matches_b.len();
        let mut unmatched: Vec<usize> = unmatched_a.into_iter().filter(|k| !recent(k)).collect();
        unmatched.extend(unmatched_b);
        let mut matches = matches_a;
        matches.extend(matches_b);
        (matches, unmatched, u_dets)
    }

    fn update(&mut self, frame: &SceneFrame) -> Vec<TrackOutput> {
        let cfg = self.cfg.clone();
        // The app: `create_detections` (height), `min_confidence`, then NMS's order.
        let kept: Vec<usize> = (0..frame.boxes.len())
            .filter(|&i| frame.boxes[i][3] >= cfg.min_detection_height)
            .filter(|&i| frame.scores[i] >= cfg.min_confidence)
            .collect();
        let boxes: Vec<[f32; 4]> = kept.iter().map(|&i| frame.boxes[i]).collect();
        let scores: Vec<f32> = kept.iter().map(|&i| frame.scores[i]).collect();
        let dets: Vec<Det> = nms_order(&boxes, &scores, cfg.nms_max_overlap)
            .into_iter()
            .map(|o| {
                let i = kept[o];
                let mut feature = frame.embeddings[i * DIM..(i + 1) * DIM].to_vec();
                l2_normalize(&mut feature, DIM);
                Det {
                    tlwh: boxes[o],
                    score: scores[o],
                    feature,
                }
            })
            .collect();
        self.reached.suppressed += kept.len() - dets.len();
        // `tracker.camera_update`, then `tracker.predict`.
        for t in &mut self.tracks {
            if let (true, Some(w)) = (cfg.ecc, frame.warp) {
                let w = warp_or_identity(&w, cfg.max_warp_distance);
                self.reached.ignored_warps += usize::from(w == Mat3::IDENTITY);
                apply_warp(&mut t.kf, 0, &w);
            }
            t.kf.predict(0);
            t.time_since_update += 1;
        }
        let (matches, unmatched_tracks, unmatched_dets) = self.matches(&dets);
        let stored = |d: &Det| {
            let mut f = d.feature.clone();
            l2_normalize(&mut f, DIM);
            f
        };
        for (k, d) in matches {
            let (t, det) = (&mut self.tracks[k], &dets[d]);
            t.kf.update(0, det.tlwh, det.score);
            if cfg.ema {
                ema_blend(&mut t.features[0], &stored(det), cfg.ema_alpha);
            } else {
                t.features.push(stored(det));
            }
            t.hits += 1;
            t.time_since_update = 0;
            t.confirmed |= t.hits >= cfg.n_init;
            t.score = det.score;
        }
        for k in unmatched_tracks {
            let t = &mut self.tracks[k];
            t.deleted = !t.confirmed || t.time_since_update > cfg.max_age;
            self.reached.tentative_deleted += usize::from(!t.confirmed);
            self.reached.aged_out += usize::from(t.confirmed && t.deleted);
        }
        for d in unmatched_dets {
            let mut kf = TrackBatch::new(MotionModel::Xyah(XyahParams {
                nsa: cfg.nsa,
                ..XyahParams::default()
            }));
            kf.push(dets[d].tlwh);
            self.tracks.push(RefTrack {
                kf,
                id: self.next_id,
                hits: 1,
                time_since_update: 0,
                confirmed: false,
                deleted: false,
                features: vec![stored(&dets[d])],
                score: dets[d].score,
            });
            self.next_id += 1;
        }
        self.tracks.retain(|t| !t.deleted);
        self.tracks
            .iter()
            .filter(|t| t.confirmed && t.time_since_update <= 1)
            .map(|t| TrackOutput {
                id: t.id,
                tlwh: t.kf.tlwh(0),
                score: t.score,
            })
            .collect()
    }
}

/// Random settings; DeepSORT's runs keep only the switches it has.
fn settings(rng: &mut Rng, deepsort: bool) -> StrongSortConfig {
    let mut cfg = StrongSortConfig {
        min_confidence: value(rng, 0.2, 0.6) as f32,
        min_detection_height: [0.0, 60.0][rng.below(2)],
        nms_max_overlap: [1.0, 0.7, 0.4][rng.below(3)],
        max_cosine_distance: rng.range(0.1, 0.6) as f32,
        ema: rng.chance(0.5),
        ema_alpha: rng.range(0.5, 0.95) as f32,
        nn_budget: [0, 1, 3, 100][rng.below(4)],
        nsa: rng.chance(0.5),
        mc: rng.chance(0.5),
        mc_lambda: rng.range(0.5, 1.0) as f32,
        cascade: rng.chance(0.5),
        ecc: rng.chance(0.7),
        max_warp_distance: [100.0, 3.0][rng.below(2)],
        // At 1 and above the IoU stage matches boxes that do not overlap (dense path only).
        max_iou_distance: [rng.range(0.5, 0.9) as f32, 1.0, 1.25][rng.below(5).saturating_sub(2)],
        max_age: [1, 2, 5, 30][rng.below(4)],
        n_init: 1 + rng.below(3) as u32,
    };
    if deepsort {
        (cfg.ema, cfg.nsa, cfg.mc, cfg.cascade, cfg.ecc) = (false, false, false, true, false);
    }
    cfg
}

#[test]
fn the_frame_loop_equals_the_official_tracker() {
    let (mut reported, mut tracks, mut ids) = (0, 0, 0);
    let mut reached = Reached::default();
    for run in 0..160u64 {
        let mut rng = Rng::new(0xdee9, 0, run);
        let deepsort = run % 3 == 0;
        let cfg = settings(&mut rng, deepsort);
        let make = |mode: AssociationMode| -> Box<dyn Tracker> {
            let mut t: Box<dyn Tracker> = if deepsort {
                Box::new(
                    DeepSort::new(&DeepSortConfig {
                        min_confidence: cfg.min_confidence,
                        min_detection_height: cfg.min_detection_height,
                        nms_max_overlap: cfg.nms_max_overlap,
                        max_cosine_distance: cfg.max_cosine_distance,
                        nn_budget: cfg.nn_budget,
                        max_iou_distance: cfg.max_iou_distance,
                        max_age: cfg.max_age,
                        n_init: cfg.n_init,
                    })
                    .unwrap(),
                )
            } else {
                Box::new(StrongSort::new(&cfg).unwrap())
            };
            t.set_association(mode);
            t
        };
        // On the CPU `Auto` takes the sparse path (host gates and costs); `Dense` runs the
        // backend's matrices.
        let mut trackers = [make(AssociationMode::Auto), make(AssociationMode::Dense)];
        let mut reference = Reference {
            cfg,
            tracks: Vec::new(),
            next_id: 1,
            reached: Reached::default(),
        };
        for (f, frame) in scene(&mut rng, 60).iter().enumerate() {
            let want = reference.update(frame);
            let paths = trackers.iter_mut().map(|t| t.as_mut());
            let held = reference.tracks.len();
            let lost = reference.tracks.iter().filter(|t| t.time_since_update > 0);
            let lost = Some(lost.count());
            same_on_every_path(paths, (run, f, frame), &want, held, lost);
            reported += want.len();
            tracks += reference.tracks.len();
        }
        ids += reference.next_id as usize - 1;
        let (r, all) = (&reference.reached, &mut reached);
        all.appearance += r.appearance;
        all.deep_cascade += r.deep_cascade;
        all.iou += r.iou;
        all.suppressed += r.suppressed;
        all.ignored_warps += r.ignored_warps;
        all.tentative_deleted += r.tentative_deleted;
        all.aged_out += r.aged_out;
    }
    assert!(
        reported > 10_000 && tracks > 20_000 && ids > 3_000,
        "{reported} {tracks} {ids}"
    );
    let r = reached;
    assert!(
        r.appearance > 5_000 && r.deep_cascade > 1_000 && r.iou > 2_000,
        "{r:?}"
    );
    assert!(r.suppressed > 150 && r.ignored_warps > 500, "{r:?}");
    assert!(r.tentative_deleted > 1_500 && r.aged_out > 700, "{r:?}");
}
