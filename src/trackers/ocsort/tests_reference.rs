//! Reference test of the OC-SORT frame loop: the official `OCSort.update` (`noahcao/OC_SORT`,
//! `ocsort.py`) and its first round `associate` (`association.py`: the `speed_direction_batch`
//! cost; the one-to-one shortcut and `_filter_matches` are SORT's,
//! `sort::tests_reference::official_association`) transcribed plainly, each track being the
//! long-way state of [`Official`], run beside [`OcSort`] on seeded crowded scenes
//! ([`crate::trackers::test_scene`]) with every `asso_func`, with and without BYTE and camera
//! warps. Every frame's output (ids, boxes, scores and their order) and the number of tracks
//! kept and lost must be equal, on the sparse path too where it is exact; where it is not (the
//! direction term), forced sparse must deviate in some frames, and in few.
//!
//! Transcribed with crowdsort's documented deviations: the first round lists its unmatched
//! detections and tracks in ascending order, the BYTE round's lower bound is `low_thresh` (the
//! official 0.1), and a predicted state is dropped unless its scale times ratio is positive and
//! finite (the official code drops a NaN box).

use std::f32::consts::PI;

use glam::Mat3;

use super::tests_oru::Official;
use super::*;
use crate::geometry::{iou_matrix, xysr_to_xyxy};
use crate::motion::cmc::apply_warp;
use crate::synth::rng::Rng;
use crate::trackers::sort::tests_reference::{official_association, reported};
use crate::trackers::test_scene::{same_on_every_path, scene, value};

/// `KalmanBoxTracker`: the official state plus the counters `OCSort.update` reads.
struct RefTrack {
    state: Official,
    id: u64,
    time_since_update: u32,
    hit_streak: u32,
    score: f32,
}

impl RefTrack {
    fn update(&mut self, det: Observation) {
        self.state.observe(det);
        self.time_since_update = 0;
        self.hit_streak += 1;
        self.score = det.score;
    }
}

/// How often each branch ran, so that the test can assert it reached them all.
#[derive(Debug, Default)]
struct Reached {
    shortcut: usize,
    solved: usize,
    rejected: usize,
    byte: usize,
    ocr: usize,
    started: usize,
    deleted: usize,
    warped: usize,
}

/// The official tracker, transcribed.
struct Reference {
    cfg: OcSortConfig,
    tracks: Vec<RefTrack>,
    frame_count: u32,
    next_id: u64,
    reached: Reached,
}

/// `linear_assignment(cost)`.
fn assign(cost: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    linear_sum_assignment(cost, rows, cols).unwrap()
}

/// numpy's `setdiff1d`: sorted, unique.
fn without(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut v: Vec<usize> = a.iter().copied().filter(|x| !b.contains(x)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// numpy's `max() > threshold` (a NaN maximum compares false).
fn max_above(sim: &[f32], threshold: f32) -> bool {
    !sim.iter().any(|v| v.is_nan()) && sim.iter().any(|&v| v > threshold)
}

impl Reference {
    /// `associate`: `(matches, unmatched dets, unmatched tracks)`, the unmatched ascending.
    fn associate(
        &mut self,
        dets: &[[f32; 4]],
        scores: &[f32],
        trks: &[[f32; 4]],
    ) -> (Vec<(usize, usize)>, Vec<usize>, Vec<usize>) {
        let (nd, nt) = (dets.len(), trks.len());
        let iou = iou_matrix(dets, trks, false);
        let mut angle = vec![0.0f32; nd * nt];
        for (t, trk) in self.tracks.iter().enumerate() {
            // `k_previous_obs`, the placeholder `[-1] * 5` without observations.
            let prev = trk.state.previous().map_or([-1.0; 5], |o| {
                let b = o.xyxy();
                [b[0], b[1], b[2], b[3], o.score]
            });
            let valid = if prev[4] < 0.0 { 0.0 } else { 1.0 };
            let [vy, vx] = trk.state.velocity;
            for d in 0..nd {
                let c = dets[d];
                let dx = (c[0] + c[2]) / 2.0 - (prev[0] + prev[2]) / 2.0;
                let dy = (c[1] + c[3]) / 2.0 - (prev[1] + prev[3]) / 2.0;
                let norm = (dx * dx + dy * dy).sqrt() + 1e-6;
                let cos = (vx * dx / norm + vy * dy / norm).clamp(-1.0, 1.0);
                let diff = (PI / 2.0 - cos.acos().abs()) / PI;
                angle[d * nt + t] = valid * diff * self.cfg.inertia * scores[d];
            }
        }
        let a = official_association(&iou, Some(&angle), nd, nt, self.cfg.iou_threshold);
        self.reached.shortcut += usize::from(a.shortcut);
        self.reached.solved += usize::from(a.solved);
        self.reached.rejected += a.rejected;
        (a.matches, a.unmatched_dets, a.unmatched_tracks)
    }

    fn update(
        &mut self,
        tlwh: &[[f32; 4]],
        scores: &[f32],
        warp: Option<Mat3>,
    ) -> Vec<TrackOutput> {
        let cfg = self.cfg.clone();
        self.frame_count += 1;
        let obs = |i: usize| Observation {
            tlwh: tlwh[i],
            score: scores[i],
        };
        let n = tlwh.len();
        let high: Vec<usize> = (0..n).filter(|&i| scores[i] > cfg.det_thresh).collect();
        let low: Vec<usize> = (0..n)
            .filter(|&i| scores[i] > cfg.low_thresh && scores[i] < cfg.det_thresh)
            .collect();
        for t in &mut self.tracks {
            t.state.batch.predict(0);
            t.state.age += 1;
            if t.time_since_update > 0 {
                t.hit_streak = 0;
            }
            t.time_since_update += 1;
            if let (true, Some(m)) = (cfg.cmc, warp) {
                apply_warp(&mut t.state.batch, 0, &m);
                t.state.warp(&m);
                self.reached.warped += 1;
            }
        }
        self.tracks
            .retain(|t| state_is_valid(t.state.batch.mean(0)));
        let trks: Vec<[f32; 4]> = self
            .tracks
            .iter()
            .map(|t| {
                let m = t.state.batch.mean(0);
                xysr_to_xyxy([m[0], m[1], m[2], m[3]])
            })
            .collect();
        let last_boxes: Vec<[f32; 4]> = self
            .tracks
            .iter()
            .map(|t| t.state.last.map_or([-1.0; 4], |o| o.xyxy()))
            .collect();

        let dets: Vec<[f32; 4]> = high.iter().map(|&i| tlwh_to_xyxy(tlwh[i])).collect();
        let det_scores: Vec<f32> = high.iter().map(|&i| scores[i]).collect();
        let (matched, mut u_dets, mut u_trks) = self.associate(&dets, &det_scores, &trks);
        for (d, t) in matched {
            self.tracks[t].update(obs(high[d]));
        }
        let thr = cfg.iou_threshold;
        if cfg.use_byte && !low.is_empty() && !u_trks.is_empty() {
            let second: Vec<[f32; 4]> = low.iter().map(|&i| tlwh_to_xyxy(tlwh[i])).collect();
            let boxes: Vec<[f32; 4]> = u_trks.iter().map(|&t| trks[t]).collect();
            let sim = cfg.asso_func.matrix(&second, &boxes);
            if max_above(&sim, thr) {
                let cost: Vec<f64> = sim.iter().map(|&v| -f64::from(v)).collect();
                let mut done = Vec::new();
                for (d, j) in assign(&cost, second.len(), boxes.len()) {
                    if sim[d * boxes.len() + j] < thr {
                        continue;
                    }
                    self.tracks[u_trks[j]].update(obs(low[d]));
                    done.push(u_trks[j]);
                    self.reached.byte += 1;
                }
                u_trks = without(&u_trks, &done);
            }
        }
        if !u_dets.is_empty() && !u_trks.is_empty() {
            let left: Vec<[f32; 4]> = u_dets.iter().map(|&d| dets[d]).collect();
            let boxes: Vec<[f32; 4]> = u_trks.iter().map(|&t| last_boxes[t]).collect();
            let sim = cfg.asso_func.matrix(&left, &boxes);
            if max_above(&sim, thr) {
                let cost: Vec<f64> = sim.iter().map(|&v| -f64::from(v)).collect();
                let (mut done_d, mut done_t) = (Vec::new(), Vec::new());
                for (i, j) in assign(&cost, left.len(), boxes.len()) {
                    if sim[i * boxes.len() + j] < thr {
                        continue;
                    }
                    self.tracks[u_trks[j]].update(obs(high[u_dets[i]]));
                    done_d.push(u_dets[i]);
                    done_t.push(u_trks[j]);
                    self.reached.ocr += 1;
                }
                u_dets = without(&u_dets, &done_d);
                u_trks = without(&u_trks, &done_t);
            }
        }
        for &t in &u_trks {
            self.tracks[t].state.miss();
        }
        for &d in &u_dets {
            let i = high[d];
            self.tracks.push(RefTrack {
                state: Official::new(tlwh[i], cfg.delta_t),
                id: self.next_id,
                time_since_update: 0,
                hit_streak: 0,
                score: scores[i],
            });
            self.next_id += 1;
            self.reached.started += 1;
        }
        let out = reported(&self.tracks, self.frame_count, cfg.min_hits, |t| {
            let o = TrackOutput {
                id: t.id,
                tlwh: t.state.output(),
                score: t.score,
            };
            (t.time_since_update, t.hit_streak, o)
        });
        let before = self.tracks.len();
        self.tracks.retain(|t| t.time_since_update <= cfg.max_age);
        self.reached.deleted += before - self.tracks.len();
        out
    }
}

#[test]
fn the_frame_loop_equals_the_official_update() {
    let funcs = AssoFunc::ALL;
    let mut reached = Reached::default();
    let (mut reported, mut hidden, mut deviations, mut frames) = (0, 0, 0, 0);
    for run in 0..200u64 {
        let mut rng = Rng::new(0x0c50, 0, run);
        let cfg = OcSortConfig {
            det_thresh: value(&mut rng, 0.4, 0.7) as f32,
            low_thresh: value(&mut rng, 0.05, 0.2) as f32,
            max_age: [1, 3, 10, 30][rng.below(4)],
            min_hits: rng.below(4) as u32,
            // A zero threshold accepts pairs that do not overlap: the sparse path may not.
            iou_threshold: if run % 7 == 0 {
                0.0
            } else {
                rng.range(0.1, 0.5) as f32
            },
            delta_t: 1 + rng.below(4) as u32,
            inertia: if run % 3 == 0 {
                0.0
            } else {
                rng.range(0.0, 0.4) as f32
            },
            asso_func: funcs[run as usize % funcs.len()],
            use_byte: run % 2 == 0,
            cmc: run % 4 < 2,
        };
        let make = |mode: AssociationMode| {
            let mut t = OcSort::new(cfg.clone()).unwrap();
            t.set_association(mode);
            t
        };
        // Without the direction term, the sparse path is exact wherever it is taken (IoU
        // rounds with a positive threshold): forced everywhere, it must still give the same.
        // With the term, it counts on overlapping pairs only (the documented deviation).
        let mut trackers = vec![make(AssociationMode::Auto)];
        let mut deviating = make(AssociationMode::Sparse);
        let exact = cfg.inertia == 0.0;
        if exact {
            trackers.push(make(AssociationMode::Sparse));
        }
        let mut reference = Reference {
            cfg,
            tracks: Vec::new(),
            frame_count: 0,
            next_id: 1,
            reached: Reached::default(),
        };
        for (f, frame) in scene(&mut rng, 60).iter().enumerate() {
            let want = reference.update(&frame.boxes, &frame.scores, frame.warp);
            let paths = trackers.iter_mut().map(|t| t as &mut dyn Tracker);
            let held = reference.tracks.len();
            let lost = reference.tracks.iter().filter(|t| t.time_since_update > 0);
            same_on_every_path(paths, (run, f, frame), &want, held, Some(lost.count()));
            let sparse = deviating.update(&frame.input(f as u32 + 1)).unwrap();
            if !exact {
                deviations += usize::from(sparse != want);
                frames += 1;
            }
            reported += want.len();
            hidden += held - want.len();
        }
        let r = &reference.reached;
        reached.shortcut += r.shortcut;
        reached.solved += r.solved;
        reached.rejected += r.rejected;
        reached.byte += r.byte;
        reached.ocr += r.ocr;
        reached.started += r.started;
        reached.deleted += r.deleted;
        reached.warped += r.warped;
    }
    let r = reached;
    assert!(r.shortcut > 1000 && r.solved > 1000, "{r:?}");
    assert!(r.rejected > 100 && r.byte > 300 && r.ocr > 300, "{r:?}");
    assert!(r.deleted > 1000 && r.warped > 1000, "{r:?}");
    assert!(reported > 10_000 && hidden > 10_000, "{reported} {hidden}");
    // The deviation is real and rare: 34 of 7,980 frames (all in runs whose later rounds use
    // another similarity than IoU).
    assert!(
        deviations > 0 && deviations * 50 < frames,
        "{deviations} of {frames}"
    );
}
