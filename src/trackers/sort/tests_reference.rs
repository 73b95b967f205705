//! Reference test of the SORT frame loop: the official `Sort.update` and `KalmanBoxTracker`
//! (abewley/sort, `sort.py`) transcribed plainly, one Kalman filter per track, run beside
//! [`Sort`] (its default path and the sparse one forced) on seeded crowded scenes
//! ([`crate::trackers::test_scene`]) with random settings, a zero threshold included. Every
//! frame's output (ids, boxes, scores, order) and the number of tracks kept must be equal.
//!
//! [`official_association`], the transcription of `associate_detections_to_trackers` (and of
//! OC-SORT's `associate`, which adds a term to the costs), is shared with
//! `ocsort::tests_reference`. The numerics are the crate's (the Kalman filter, the IoU, the
//! assignment solver); unmatched detections and tracks are listed in ascending order, the
//! documented deviation of [`associate`].

use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::geometry::iou_matrix;
use crate::motion::cmc::apply_warp;
use crate::synth::rng::Rng;
use crate::trackers::test_scene::{SceneFrame, same_on_every_path, scene};

/// What the official association returns, and which way it went.
#[derive(Debug, Default)]
pub(crate) struct Official {
    /// `(detection, track)` pairs kept.
    pub matches: Vec<(usize, usize)>,
    pub unmatched_dets: Vec<usize>,
    pub unmatched_tracks: Vec<usize>,
    /// The pairs above the threshold were one-to-one and taken as they were.
    pub shortcut: bool,
    /// The assignment was solved on `-(iou + extra)`.
    pub solved: bool,
    /// Assigned pairs rejected for an IoU below the threshold.
    pub rejected: usize,
}

/// `associate_detections_to_trackers` over the row-major `dets x tracks` `iou`, with `extra`
/// (OC-SORT's direction term, or nothing) added to the similarity the assignment maximises.
pub(crate) fn official_association(
    iou: &[f32],
    extra: Option<&[f32]>,
    nd: usize,
    nt: usize,
    thr: f32,
) -> Official {
    let mut out = Official::default();
    if nt == 0 {
        out.unmatched_dets = (0..nd).collect();
        return out;
    }
    let above = |k: usize| iou[k] > thr;
    let row_max = (0..nd).map(|d| (0..nt).filter(|&t| above(d * nt + t)).count());
    let col_max = (0..nt).map(|t| (0..nd).filter(|&d| above(d * nt + t)).count());
    let matched: Vec<(usize, usize)> = if nd == 0 {
        Vec::new()
    } else if row_max.max() == Some(1) && col_max.max() == Some(1) {
        out.shortcut = true;
        let pairs = (0..nd).flat_map(|d| (0..nt).map(move |t| (d, t)));
        pairs.filter(|&(d, t)| above(d * nt + t)).collect()
    } else {
        out.solved = true;
        let plus = |k: usize| extra.map_or(0.0, |e| f64::from(e[k]));
        let cost: Vec<f64> = (0..nd * nt)
            .map(|k| -(f64::from(iou[k]) + plus(k)))
            .collect();
        linear_sum_assignment(&cost, nd, nt).unwrap()
    };
    let (kept, low): (Vec<_>, Vec<_>) = matched
        .into_iter()
        .partition(|&(d, t)| iou[d * nt + t] >= thr);
    out.rejected = low.len();
    out.unmatched_dets = (0..nd).filter(|d| kept.iter().all(|m| m.0 != *d)).collect();
    out.unmatched_tracks = (0..nt).filter(|t| kept.iter().all(|m| m.1 != *t)).collect();
    out.matches = kept;
    out
}

/// The official report loop (SORT's, which OC-SORT keeps): walking the tracks backwards, those
/// matched this frame with a long enough hit streak, or any in the first `min_hits` frames.
/// `track` gives a track's `(time_since_update, hit_streak, output)`.
pub(crate) fn reported<T>(
    tracks: &[T],
    frame_count: u32,
    min_hits: u32,
    track: impl Fn(&T) -> (u32, u32, TrackOutput),
) -> Vec<TrackOutput> {
    let shown = |&(since, streak, _): &(u32, u32, TrackOutput)| {
        since < 1 && (streak >= min_hits || frame_count <= min_hits)
    };
    tracks
        .iter()
        .rev()
        .map(track)
        .filter(shown)
        .map(|t| t.2)
        .collect()
}

/// The official `KalmanBoxTracker`.
struct RefTrack {
    kf: TrackBatch,
    id: u64,
    time_since_update: u32,
    hit_streak: u32,
    score: f32,
}

/// The official `Sort`.
struct Reference {
    cfg: SortConfig,
    tracks: Vec<RefTrack>,
    frame_count: u32,
    next_id: u64,
    /// Frames solved, taken by the shortcut, and pairs rejected.
    reached: [usize; 3],
}

impl Reference {
    fn step(&mut self, frame: &SceneFrame) -> Vec<TrackOutput> {
        let cfg = self.cfg.clone();
        self.frame_count += 1;
        for t in &mut self.tracks {
            t.kf.predict(0);
            if let (true, Some(w)) = (cfg.cmc, frame.warp) {
                apply_warp(&mut t.kf, 0, &w);
            }
            if t.time_since_update > 0 {
                t.hit_streak = 0;
            }
            t.time_since_update += 1;
        }
        self.tracks.retain(|t| state_is_valid(t.kf.mean(0)));
        let dets: Vec<[f32; 4]> = frame.boxes.iter().map(|&b| tlwh_to_xyxy(b)).collect();
        let trks: Vec<[f32; 4]> = self
            .tracks
            .iter()
            .map(|t| {
                let m = t.kf.mean(0);
                xysr_to_xyxy([m[0], m[1], m[2], m[3]])
            })
            .collect();
        let iou = iou_matrix(&dets, &trks, false);
        let a = official_association(&iou, None, dets.len(), trks.len(), cfg.iou_threshold);
        self.reached[0] += usize::from(a.solved);
        self.reached[1] += usize::from(a.shortcut);
        self.reached[2] += a.rejected;
        for &(d, t) in &a.matches {
            let t = &mut self.tracks[t];
            t.kf.update(0, frame.boxes[d], frame.scores[d]);
            t.time_since_update = 0;
            t.hit_streak += 1;
            t.score = frame.scores[d];
        }
        for &d in &a.unmatched_dets {
            let mut kf = TrackBatch::new(MotionModel::Xysr);
            kf.push(frame.boxes[d]);
            self.tracks.push(RefTrack {
                kf,
                id: self.next_id,
                time_since_update: 0,
                hit_streak: 0,
                score: frame.scores[d],
            });
            self.next_id += 1;
        }
        let out = reported(&self.tracks, self.frame_count, cfg.min_hits, |t| {
            let o = TrackOutput {
                id: t.id,
                tlwh: t.kf.tlwh(0),
                score: t.score,
            };
            (t.time_since_update, t.hit_streak, o)
        });
        self.tracks.retain(|t| t.time_since_update <= cfg.max_age);
        out
    }
}

#[test]
fn the_frame_loop_equals_the_official_update() {
    let (mut reported, mut held, mut reached) = (0, 0, [0; 3]);
    for run in 0..200u64 {
        let mut rng = Rng::new(0x5027, 0, run);
        let cfg = SortConfig {
            max_age: [1, 2, 5][rng.below(3)],
            min_hits: rng.below(4) as u32,
            // A zero threshold keeps pairs that do not overlap: the sparse path steps aside.
            iou_threshold: if run % 7 == 0 {
                0.0
            } else {
                rng.range(0.1, 0.5) as f32
            },
            cmc: rng.chance(0.5),
        };
        let make = |mode: AssociationMode| {
            let mut t = Sort::new(cfg.clone()).unwrap();
            t.set_association(mode);
            t
        };
        let mut trackers = [make(AssociationMode::Auto), make(AssociationMode::Sparse)];
        let mut reference = Reference {
            cfg,
            tracks: Vec::new(),
            frame_count: 0,
            next_id: 1,
            reached: [0; 3],
        };
        for (f, frame) in scene(&mut rng, 60).iter().enumerate() {
            let want = reference.step(frame);
            let paths = trackers.iter_mut().map(|t| t as &mut dyn Tracker);
            let kept = reference.tracks.len();
            let lost = reference.tracks.iter().filter(|t| t.time_since_update > 0);
            let lost = Some(lost.count());
            same_on_every_path(paths, (run, f, frame), &want, kept, lost);
            reported += want.len();
            held += kept;
        }
        for (all, r) in reached.iter_mut().zip(reference.reached) {
            *all += r;
        }
    }
    assert!(reported > 10_000 && held > 20_000, "{reported} {held}");
    let [solved, shortcut, rejected] = reached;
    assert!(
        solved > 1_000 && shortcut > 1_000 && rejected > 300,
        "{reached:?}"
    );
}
