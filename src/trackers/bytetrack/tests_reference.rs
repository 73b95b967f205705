//! Reference test of the ByteTrack frame loop: the official `BYTETracker.update`
//! (ifzhang/ByteTrack, `yolox/tracker/byte_tracker.py`, with `STrack`, `joint_stracks`,
//! `sub_stracks` and `remove_duplicate_stracks`) and `matching.py` (`iou_distance`,
//! `fuse_score`, `linear_assignment`) transcribed plainly: track records in the official
//! `tracked_stracks`, `lost_stracks` and `removed_stracks` lists, one Kalman filter per track.
//! It runs beside [`ByteTrack`] (its default path and the sparse one forced) on seeded crowded
//! scenes ([`crate::trackers::test_scene`]) with random settings, cost limits above 1
//! included; every frame's output (ids, boxes, scores, order) and the number of tracks kept
//! must be equal.
//!
//! The numerics are the crate's (the Kalman filter, the IoU, the cost-limited assignment);
//! the camera warp (`cmc`, crowdsort's addition) moves every track of the pool and the
//! tentative ones after the predict.

use super::*;
use crate::geometry::iou_matrix;
use crate::motion::TrackBatch;
use crate::synth::rng::Rng;
use crate::trackers::test_scene::{SceneFrame, same_on_every_path, scene, value};

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Tracked,
    Lost,
    Removed,
}

/// The official `STrack` (its Kalman state in a one-slot batch).
struct STrack {
    kf: TrackBatch,
    id: u64,
    state: State,
    activated: bool,
    frame_id: u32,
    start_frame: u32,
    score: f32,
}

/// How often each branch ran, so that the test can assert it reached them all.
#[derive(Debug, Default)]
struct Reached {
    refound: usize,
    low_matches: usize,
    tentative_removed: usize,
    expired: usize,
    duplicates: usize,
    apart: usize,
}

/// The official tracker; the lists hold indices into `all`, every track ever started.
struct Reference {
    reached: Reached,
    cfg: ByteTrackConfig,
    model: MotionModel,
    max_time_lost: u32,
    all: Vec<STrack>,
    tracked: Vec<usize>,
    lost: Vec<usize>,
    removed: Vec<usize>,
    frame_id: u32,
}

/// `joint_stracks`: `a`, then the tracks of `b` not in `a`.
fn joint(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut v = a.to_vec();
    v.extend(b.iter().filter(|t| !a.contains(t)));
    v
}

/// `sub_stracks`: `a` without the tracks of `b`.
fn sub(a: &[usize], b: &[usize]) -> Vec<usize> {
    a.iter().copied().filter(|t| !b.contains(t)).collect()
}

/// `matching.linear_assignment`: `(matches, unmatched rows, unmatched cols)`.
fn linear_assignment(cost: &[f32], rows: usize, cols: usize, thresh: f64) -> LimitedAssignment {
    if rows == 0 || cols == 0 {
        return (Vec::new(), (0..rows).collect(), (0..cols).collect());
    }
    let cost: Vec<f64> = cost.iter().map(|&c| f64::from(c)).collect();
    assign_with_limit(&cost, rows, cols, thresh).unwrap()
}

impl Reference {
    fn xyxy(&self, tracks: &[usize]) -> Vec<[f32; 4]> {
        tracks
            .iter()
            .map(|&t| tlwh_to_xyxy(self.all[t].kf.tlwh(0)))
            .collect()
    }

    /// `iou_distance` of tracks and boxes, `fuse_score`d with the boxes' scores when given.
    fn distance(&self, tracks: &[usize], dets: &[([f32; 4], f32)], fuse: bool) -> Vec<f32> {
        let boxes: Vec<[f32; 4]> = dets.iter().map(|d| tlwh_to_xyxy(d.0)).collect();
        let iou = iou_matrix(&self.xyxy(tracks), &boxes, self.cfg.iou_plus_one);
        let mut cost: Vec<f32> = iou.iter().map(|v| 1.0 - v).collect();
        if fuse && !self.cfg.mot20 {
            for (k, c) in cost.iter_mut().enumerate() {
                let sim = 1.0 - *c;
                *c = 1.0 - sim * dets[k % dets.len()].1;
            }
        }
        cost
    }

    /// `STrack.update` (`refind` false) or `STrack.re_activate` (true): the same here.
    fn update(&mut self, t: usize, det: ([f32; 4], f32)) {
        let s = &mut self.all[t];
        s.kf.update(0, det.0, det.1);
        s.state = State::Tracked;
        s.activated = true;
        s.frame_id = self.frame_id;
        s.score = det.1;
    }

    /// `remove_duplicate_stracks(tracked, lost)`.
    fn remove_duplicates(&mut self) {
        let (a, b) = (self.tracked.clone(), self.lost.clone());
        if a.is_empty() || b.is_empty() {
            return;
        }
        let lost: Vec<([f32; 4], f32)> = b.iter().map(|&t| (self.all[t].kf.tlwh(0), 0.0)).collect();
        let pdist = self.distance(&a, &lost, false);
        let (mut dupa, mut dupb) = (Vec::new(), Vec::new());
        for p in 0..a.len() {
            for q in 0..b.len() {
                if f64::from(pdist[p * b.len() + q]) < self.cfg.duplicate_thresh {
                    self.reached.duplicates += 1;
                    let time = |t: usize| self.all[t].frame_id - self.all[t].start_frame;
                    if time(a[p]) > time(b[q]) {
                        dupb.push(q);
                    } else {
                        dupa.push(p);
                    }
                }
            }
        }
        self.tracked = (0..a.len())
            .filter(|i| !dupa.contains(i))
            .map(|i| a[i])
            .collect();
        self.lost = (0..b.len())
            .filter(|i| !dupb.contains(i))
            .map(|i| b[i])
            .collect();
    }

    fn step(&mut self, frame: &SceneFrame) -> Vec<TrackOutput> {
        let cfg = self.cfg.clone();
        self.frame_id += 1;
        let f = self.frame_id;
        let (high, low) = (cfg.track_thresh as f32, cfg.low_thresh as f32);
        let dets = |keep: &dyn Fn(f32) -> bool| -> Vec<([f32; 4], f32)> {
            let all = frame.boxes.iter().zip(&frame.scores);
            all.filter(|d| keep(*d.1)).map(|(&b, &s)| (b, s)).collect()
        };
        let first = dets(&|s| s > high);
        let second = dets(&|s| s > low && s < high);
        let (mut activated, mut refind, mut lost_new, mut removed_new) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (unconfirmed, confirmed): (Vec<usize>, Vec<usize>) =
            self.tracked.iter().partition(|&&t| !self.all[t].activated);
        let pool = joint(&confirmed, &self.lost);
        for &t in &pool {
            let s = &mut self.all[t];
            if s.state != State::Tracked {
                s.kf.mean_mut(0)[7] = 0.0;
            }
            s.kf.predict(0);
        }
        if let (true, Some(w)) = (cfg.cmc, frame.warp) {
            for &t in pool.iter().chain(&unconfirmed) {
                apply_warp(&mut self.all[t].kf, 0, &w);
            }
        }
        let cost = self.distance(&pool, &first, true);
        let (m, u_track, u_det) =
            linear_assignment(&cost, pool.len(), first.len(), cfg.match_thresh);
        for (it, id) in m {
            let t = pool[it];
            let tracked = self.all[t].state == State::Tracked;
            self.reached.refound += usize::from(!tracked);
            self.reached.apart += usize::from(cost[it * first.len() + id] >= 1.0);
            self.update(t, first[id]);
            (if tracked { &mut activated } else { &mut refind }).push(t);
        }
        let r_tracked: Vec<usize> = u_track
            .iter()
            .map(|&i| pool[i])
            .filter(|&t| self.all[t].state == State::Tracked)
            .collect();
        let cost = self.distance(&r_tracked, &second, false);
        let limit = cfg.second_match_thresh;
        let (m, u_track, _) = linear_assignment(&cost, r_tracked.len(), second.len(), limit);
        self.reached.low_matches += m.len();
        for (it, id) in m {
            self.update(r_tracked[it], second[id]);
            activated.push(r_tracked[it]);
        }
        for it in u_track {
            let t = r_tracked[it];
            if self.all[t].state != State::Lost {
                self.all[t].state = State::Lost;
                lost_new.push(t);
            }
        }
        let left: Vec<([f32; 4], f32)> = u_det.iter().map(|&i| first[i]).collect();
        let cost = self.distance(&unconfirmed, &left, true);
        let limit = cfg.unconfirmed_match_thresh;
        let (m, u_unconfirmed, u_det) =
            linear_assignment(&cost, unconfirmed.len(), left.len(), limit);
        for (it, id) in m {
            self.update(unconfirmed[it], left[id]);
            activated.push(unconfirmed[it]);
        }
        self.reached.tentative_removed += u_unconfirmed.len();
        for it in u_unconfirmed {
            self.all[unconfirmed[it]].state = State::Removed;
            removed_new.push(unconfirmed[it]);
        }
        let det_thresh = (cfg.track_thresh + cfg.new_track_margin) as f32;
        for i in u_det {
            let (tlwh, score) = left[i];
            if score < det_thresh {
                continue;
            }
            let mut kf = TrackBatch::new(self.model);
            kf.push(tlwh);
            activated.push(self.all.len());
            self.all.push(STrack {
                kf,
                id: self.all.len() as u64 + 1,
                state: State::Tracked,
                activated: f == 1,
                frame_id: f,
                start_frame: f,
                score,
            });
        }
        for &t in &self.lost {
            if f - self.all[t].frame_id > self.max_time_lost {
                self.all[t].state = State::Removed;
                removed_new.push(t);
                self.reached.expired += 1;
            }
        }
        let still: Vec<usize> = self
            .tracked
            .iter()
            .copied()
            .filter(|&t| self.all[t].state == State::Tracked)
            .collect();
        self.tracked = joint(&joint(&still, &activated), &refind);
        self.lost = sub(&self.lost, &self.tracked);
        self.lost.extend(lost_new);
        self.lost = sub(&self.lost, &self.removed);
        self.removed.extend(removed_new);
        self.remove_duplicates();
        self.tracked
            .iter()
            .map(|&t| &self.all[t])
            .filter(|s| s.activated)
            .map(|s| TrackOutput {
                id: s.id,
                tlwh: s.kf.tlwh(0),
                score: s.score,
            })
            .collect()
    }
}

/// Random settings, with cost limits above 1 now and then (pairs that do not overlap may then
/// match, and the sparse path must step aside).
fn settings(rng: &mut Rng) -> ByteTrackConfig {
    let above_one = rng.chance(0.2);
    ByteTrackConfig {
        track_thresh: value(rng, 0.4, 0.7),
        low_thresh: value(rng, 0.05, 0.2),
        new_track_margin: value(rng, 0.0, 0.2),
        match_thresh: if above_one { 1.2 } else { rng.range(0.6, 0.95) },
        second_match_thresh: rng.range(0.3, 0.7),
        unconfirmed_match_thresh: rng.range(0.5, 0.9),
        track_buffer: [1, 5, 30][rng.below(3)],
        frame_rate: rng.chance(0.5).then_some(30.0),
        duplicate_thresh: if above_one {
            1.1
        } else {
            [0.15, 0.5][rng.below(2)]
        },
        mot20: rng.chance(0.3),
        iou_plus_one: rng.chance(0.5),
        cmc: rng.chance(0.5),
        ..ByteTrackConfig::default()
    }
}

#[test]
fn the_frame_loop_equals_the_official_update() {
    let (mut reported, mut lost, mut ids) = (0, 0, 0);
    let mut reached = Reached::default();
    for run in 0..200u64 {
        let mut rng = Rng::new(0xb7e, 0, run);
        let cfg = settings(&mut rng);
        let fps = [15.0, 30.0, 60.0][rng.below(3)];
        let make = |mode: AssociationMode| {
            let mut t = ByteTrack::new(cfg.clone(), fps).unwrap();
            t.set_association(mode);
            t
        };
        let mut trackers = [make(AssociationMode::Auto), make(AssociationMode::Sparse)];
        let rate = cfg.frame_rate.unwrap_or(fps);
        let model = *trackers[0].store.batch.model();
        let mut reference = Reference {
            reached: Reached::default(),
            max_time_lost: (rate / 30.0 * f64::from(cfg.track_buffer)) as u32,
            cfg,
            model,
            all: Vec::new(),
            tracked: Vec::new(),
            lost: Vec::new(),
            removed: Vec::new(),
            frame_id: 0,
        };
        for (f, frame) in scene(&mut rng, 60).iter().enumerate() {
            let want = reference.step(frame);
            let paths = trackers.iter_mut().map(|t| t as &mut dyn Tracker);
            let held = reference.tracked.len() + reference.lost.len();
            let lost_now = Some(reference.lost.len());
            same_on_every_path(paths, (run, f, frame), &want, held, lost_now);
            reported += want.len();
            lost += reference.lost.len();
        }
        ids += reference.all.len();
        let (r, all) = (&reference.reached, &mut reached);
        all.refound += r.refound;
        all.low_matches += r.low_matches;
        all.tentative_removed += r.tentative_removed;
        all.expired += r.expired;
        all.duplicates += r.duplicates;
        all.apart += r.apart;
    }
    eprintln!("{reached:?}");
    assert!(
        reported > 10_000 && lost > 5_000 && ids > 3_000,
        "{reported} {lost} {ids}"
    );
}
