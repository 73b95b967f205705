//! Reference test of an OC-SORT track's observation state: a plain transcription of the
//! official `KalmanBoxTracker.update` and `KalmanFilterNew.update` / `freeze` / `unfreeze`
//! (`noahcao/OC_SORT`, `ocsort.py` and `kalmanfilter.py`), with the whole measurement history
//! kept as a list of `Option`s and every observation kept by age, is run beside [`OcTrack`] on
//! seeded sequences of hits, misses and camera warps. After every frame the Kalman state must be
//! bit-equal, and so must the OCM velocity, the `k_previous_obs` observation and the output box.

use std::collections::BTreeMap;

use glam::Mat3;

use super::observations::{Observation, OcTrack};
use crate::geometry::{tlwh_to_xysr, xysr_to_tlwh};
use crate::motion::cmc::warp_tlwh;
use crate::motion::kalman::{CovUpdate, correct};
use crate::motion::{MotionModel, TrackBatch, XYSR_R_VAR};

/// `history_obs`: one entry per update call, `None` for a miss.
type History = Vec<Option<[f32; 4]>>;

/// The official per-track state, kept the long way (also the tracks of the tracker reference,
/// `tests_reference`).
pub(super) struct Official {
    /// The track's own one-slot Kalman filter.
    pub batch: TrackBatch,
    delta_t: u32,
    /// Predicts so far.
    pub age: u32,
    history: History,
    observed: bool,
    /// `attr_saved`: the state and the history at the first miss.
    saved: Option<([f32; 8], [f32; 64], History)>,
    /// `last_observation`, `None` for the placeholder.
    pub last: Option<Observation>,
    observations: BTreeMap<u32, Observation>,
    /// The OCM direction `[dy, dx]`.
    pub velocity: [f32; 2],
}

/// `x1 + y1 + x2 + y2 + score >= 0`, the official test of a real last observation.
pub(super) fn counts(o: &Observation) -> bool {
    let [x, y, w, h] = o.tlwh;
    x + y + (x + w) + (y + h) + o.score >= 0.0
}

impl Official {
    /// A track whose filter starts at `first`, before its first predict.
    pub fn new(first: [f32; 4], delta_t: u32) -> Self {
        let mut batch = TrackBatch::new(MotionModel::Xysr);
        batch.push(first);
        Self {
            batch,
            delta_t,
            age: 0,
            history: Vec::new(),
            observed: false,
            saved: None,
            last: None,
            observations: BTreeMap::new(),
            velocity: [0.0, 0.0],
        }
    }

    /// The reported box: the last observation if it counts, else the Kalman box.
    pub fn output(&self) -> [f32; 4] {
        match self.last.filter(counts) {
            Some(o) => o.tlwh,
            None => self.batch.tlwh(0),
        }
    }

    /// `k_previous_obs`.
    pub fn previous(&self) -> Option<Observation> {
        (0..self.delta_t)
            .map(|i| self.delta_t - i)
            .filter_map(|dt| self.age.checked_sub(dt))
            .find_map(|a| self.observations.get(&a).copied())
            .or(self.last)
    }

    /// `update(None)`.
    pub fn miss(&mut self) {
        self.history.push(None);
        if self.observed {
            let (mean, cov) = (*self.batch.mean(0), *self.batch.cov(0));
            self.saved = Some((mean, cov, self.history.clone()));
        }
        self.observed = false;
    }

    /// `KalmanBoxTracker.update(det)`'s observation bookkeeping and filter update.
    pub fn observe(&mut self, det: Observation) {
        if let Some(last) = self.last.filter(counts) {
            let from = self.previous().unwrap_or(last);
            let centre = |o: &Observation| {
                let [x, y, w, h] = o.tlwh;
                ((x + (x + w)) / 2.0, (y + (y + h)) / 2.0)
            };
            let ((x0, y0), (x1, y1)) = (centre(&from), centre(&det));
            let norm = ((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0)).sqrt() + 1e-6;
            self.velocity = [(y1 - y0) / norm, (x1 - x0) / norm];
        }
        self.last = Some(det);
        self.observations.insert(self.age, det);
        self.history.push(Some(tlwh_to_xysr(det.tlwh)));
        if !self.observed
            && let Some((mean, cov, saved_history)) = self.saved.take()
        {
            self.unfreeze(mean, cov, saved_history);
        }
        self.observed = true;
        self.batch.update(0, det.tlwh, det.score);
    }

    fn unfreeze(&mut self, mean: [f32; 8], cov: [f32; 64], saved_history: History) {
        let new_history = std::mem::replace(&mut self.history, saved_history);
        self.batch.set_state(0, mean, cov);
        self.history.pop();
        let real: Vec<usize> = (0..new_history.len())
            .filter(|&i| new_history[i].is_some())
            .collect();
        let (i1, i2) = (real[real.len() - 2], real[real.len() - 1]);
        let ([x1, y1, s1, r1], [x2, y2, s2, r2]) =
            (new_history[i1].unwrap(), new_history[i2].unwrap());
        let (w1, h1, w2, h2) = (
            (s1 * r1).sqrt(),
            (s1 / r1).sqrt(),
            (s2 * r2).sqrt(),
            (s2 / r2).sqrt(),
        );
        let gap = (i2 - i1) as f32;
        let (dx, dy, dw, dh) = (
            (x2 - x1) / gap,
            (y2 - y1) / gap,
            (w2 - w1) / gap,
            (h2 - h1) / gap,
        );
        for i in 0..i2 - i1 {
            let k = (i + 1) as f32;
            let (w, h) = (w1 + k * dw, h1 + k * dh);
            let z = [x1 + k * dx, y1 + k * dy, w * h, w / h];
            self.history.push(Some(z));
            let (mut mean, mut cov) = (*self.batch.mean(0), *self.batch.cov(0));
            if correct(&mut mean, &mut cov, z, XYSR_R_VAR, CovUpdate::Joseph) {
                self.batch.set_state(0, mean, cov);
            }
            if i + 1 != i2 - i1 {
                self.batch.predict(0);
            }
        }
    }

    /// Deep OC-SORT's camera correction of what the track keeps beside its filter.
    pub fn warp(&mut self, m: &Mat3) {
        let tlwh = |b: [f32; 4]| warp_tlwh(m, b).unwrap_or(b);
        for o in self.last.iter_mut().chain(self.observations.values_mut()) {
            o.tlwh = tlwh(o.tlwh);
        }
        let xysr = |z: [f32; 4]| tlwh_to_xysr(tlwh(xysr_to_tlwh(z)));
        for z in self.history.iter_mut().flatten() {
            *z = xysr(*z);
        }
        if let Some((mean, _, _)) = &mut self.saved {
            let w = xysr([mean[0], mean[1], mean[2], mean[3]]);
            mean[..4].copy_from_slice(&w);
        }
    }
}

#[test]
fn observation_state_equals_the_official_bookkeeping() {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let (mut replays, mut long_gaps, mut warped_frozen, mut not_counted) = (0, 0, 0, 0);
    for run in 0..120 {
        let delta_t = [1, 2, 3, 5][run % 4];
        let first = [100.0, 50.0, 20.0, 40.0];
        let mut official = Official::new(first, delta_t);
        let mut batch = official.batch.clone();
        let det0 = Observation {
            tlwh: first,
            score: 0.9,
        };
        let mut track = OcTrack::new(1, det0, delta_t);
        let seen = 0.15 + 0.007 * run as f32;
        let mut gap = 0;
        for f in 0..50 {
            track.predict();
            batch.predict(0);
            official.batch.predict(0);
            official.age += 1;
            if next() < 0.1 {
                let s = 0.97 + 0.06 * next();
                let m = Mat3::from_cols_array(&[
                    s,
                    0.0,
                    0.0,
                    0.0,
                    s,
                    0.0,
                    8.0 * next() - 4.0,
                    3.0,
                    1.0,
                ]);
                warped_frozen += usize::from(official.saved.is_some());
                track.warp(&m);
                official.warp(&m);
            }
            if next() < seen {
                // Now and then a box far left, whose corners and score sum below zero.
                let x = if next() < 0.08 {
                    -300.0
                } else {
                    100.0 + 3.0 * f as f32
                };
                let tlwh = [
                    x + next(),
                    50.0 + next(),
                    20.0 + next(),
                    40.0 + 2.0 * next(),
                ];
                let det = Observation {
                    tlwh,
                    score: next(),
                };
                replays += usize::from(official.saved.is_some() && gap > 0);
                long_gaps += usize::from(gap > delta_t);
                not_counted += usize::from(!counts(&det));
                track.observe(&mut batch, 0, det);
                batch.update(0, det.tlwh, det.score);
                official.observe(det);
                gap = 0;
            } else {
                assert_eq!(
                    track.freezes_on_miss(),
                    official.observed,
                    "run {run} frame {f}"
                );
                track.miss(&batch, 0);
                official.miss();
                gap += 1;
            }
            let at = format!("run {run} frame {f}");
            assert_eq!(batch.mean(0), official.batch.mean(0), "{at}");
            assert_eq!(batch.cov(0), official.batch.cov(0), "{at}");
            assert_eq!(track.velocity(), official.velocity, "{at}");
            assert_eq!(track.previous_observation(), official.previous(), "{at}");
            assert_eq!(track.output_tlwh(&batch, 0), official.output(), "{at}");
        }
    }
    assert!(replays > 500 && long_gaps > 120, "{replays} {long_gaps}");
    assert!(
        warped_frozen > 120 && not_counted > 120,
        "{warped_frozen} {not_counted}"
    );
}
