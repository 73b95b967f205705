//! Tests of the per-track observation state: the OCM lookup against the official one, and
//! the observations kept.

use std::collections::BTreeMap;

use super::*;
use crate::motion::MotionModel;

/// The official `k_previous_obs` over every observation the track ever made, by age.
fn official(all: &BTreeMap<u32, Observation>, age: u32, delta_t: u32) -> Option<Observation> {
    (1..=delta_t)
        .rev()
        .filter_map(|dt| age.checked_sub(dt))
        .find_map(|a| all.get(&a).copied())
        .or_else(|| all.values().next_back().copied())
}

#[test]
fn previous_observation_is_the_official_lookup() {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 33) as f32 / (1u64 << 31) as f32
    };
    let mut checked = [0usize; 2];
    for delta_t in [1, 2, 3, 5, 8] {
        for run in 0..30 {
            let first = [100.0, 50.0, 20.0, 40.0];
            let mut batch = TrackBatch::new(MotionModel::Xysr);
            batch.push(first);
            let mut t = OcTrack::new(
                1,
                Observation {
                    tlwh: first,
                    score: 0.9,
                },
                delta_t,
            );
            let mut all = BTreeMap::new();
            // Runs differ in how often the track is seen (10% to 97% of its frames).
            let seen = 0.1 + 0.03 * run as f32;
            for f in 0..60 {
                t.predict();
                batch.predict(0);
                let want = official(&all, t.age, delta_t);
                assert_eq!(
                    t.previous_observation(),
                    want,
                    "delta_t {delta_t} run {run} frame {f}"
                );
                checked[usize::from(want.is_some())] += 1;
                if next() < seen {
                    let tlwh = [100.0 + f as f32 + next(), 50.0, 20.0, 40.0 + next()];
                    let o = Observation {
                        tlwh,
                        score: next(),
                    };
                    t.observe(&mut batch, 0, o);
                    all.insert(t.age, o);
                } else {
                    t.miss(&batch, 0);
                }
                assert!(
                    t.observations() <= delta_t as usize + 1,
                    "only the recent are kept"
                );
            }
        }
    }
    assert!(checked[0] > 0 && checked[1] > 1000, "{checked:?}");
}

/// The observations kept, as the tracker's `state_size` counts them: none before the
/// first, then every one within `delta_t` frames, the newest always.
#[test]
fn observations_kept_are_those_the_lookup_can_read() {
    let first = [100.0, 50.0, 20.0, 40.0];
    let mut batch = TrackBatch::new(MotionModel::Xysr);
    batch.push(first);
    let det = Observation {
        tlwh: first,
        score: 0.9,
    };
    let mut t = OcTrack::new(1, det, 3);
    let mut kept = Vec::new();
    for f in 0..8 {
        t.predict();
        batch.predict(0);
        if f < 3 || f == 7 {
            t.observe(&mut batch, 0, det);
        } else {
            t.miss(&batch, 0);
        }
        kept.push(t.observations());
    }
    // Ages 1, 2, 3 observed; at age 8 only the new one is within 3 frames.
    assert_eq!(kept, [1, 2, 3, 3, 3, 3, 3, 1]);
}
