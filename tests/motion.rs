//! Kalman parity tests against float64 reference numbers: DeepSORT's xyah filter, with
//! StrongSORT's NSA, and SORT's xysr filter (with its area-velocity guard) after the same
//! sequence of initiate, predict and {update, predict}, and DeepSORT's gating distances.
//!
//! The references come from `scripts/kalman_reference.py` (numpy, the filters written from
//! their published equations: Wojke 2017, Du 2023, Bewley 2016), which prints the `reference`
//! module below. Each entry is compared on its own: `1e-4` relative (the f32 filters agree to
//! 2.2e-5 at worst, measured), plus an absolute floor in that entry's unit (see [`XYAH_FLOOR`],
//! [`XYSR_FLOOR`]; a covariance entry's floor is the product of its row's and column's), so
//! that a small entry such as the aspect variance (3.9e-4) is held to its own scale.

use crowdsort::geometry::tlwh_to_xyxy;
use crowdsort::motion::{CHI2INV95, MotionModel, TrackBatch, XyahParams};

const INIT: [f32; 4] = [100.0, 200.0, 50.0, 120.0];
const SEQ: [([f32; 4], f32); 2] = [
    ([104.0, 203.0, 52.0, 118.0], 0.9),
    ([109.0, 205.0, 51.0, 121.0], 0.6),
];

/// Reference numbers (float64): the output of `python3 scripts/kalman_reference.py` (numpy
/// 2.4; it reproduces the constants first made outside the repository to 1.7e-15 relative).
#[rustfmt::skip]
mod reference {
    pub const XYAH_MEAN: [f64; 8] = [135.99219754730092, 266.28595816903004, 0.4172625715822057, 120.93699152256588, 2.3825185169972665, 1.5087312485333162, 3.613274181771357e-10, 0.6160952051570734];
    pub const XYAH_COV: [f64; 64] = [114.66043197252246, 0.0, 0.0, 0.0, 39.88343209656287, 0.0, 0.0, 0.0, 0.0, 114.66043197252246, 0.0, 0.0, 0.0, 39.88343209656287, 0.0, 0.0, 0.0, 0.0, 0.0003875656167037623, 0.0, 0.0, 0.0, 5.894686473025585e-10, 0.0, 0.0, 0.0, 0.0, 114.66043197252246, 0.0, 0.0, 0.0, 39.88343209656287, 39.88343209656287, 0.0, 0.0, 0.0, 29.09835477205403, 0.0, 0.0, 0.0, 0.0, 39.88343209656287, 0.0, 0.0, 0.0, 29.09835477205403, 0.0, 0.0, 0.0, 0.0, 5.894686473025585e-10, 0.0, 0.0, 0.0, 3.999999903923068e-10, 0.0, 0.0, 0.0, 0.0, 39.88343209656287, 0.0, 0.0, 0.0, 29.09835477205403];
    pub const XYAH_GATE4: [f64; 2] = [0.015721192260266737, 11.678690849756093];
    pub const XYAH_GATE2: [f64; 2] = [0.009881391769990127, 5.565270319033062];
    pub const NSA_MEAN: [f64; 8] = [137.18463467652305, 267.34010655066015, 0.4316188749463544, 122.08968310835812, 2.9021415263917434, 2.0385187644622316, 6.526287929346043e-09, 1.3172482945882944];
    pub const NSA_COV: [f64; 64] = [68.84576780015283, 0.0, 0.0, 0.0, 24.365359805019068, 0.0, 0.0, 0.0, 0.0, 68.84576780015283, 0.0, 0.0, 0.0, 24.365359805019068, 0.0, 0.0, 0.0, 0.0, 0.00025094434670671766, 0.0, 0.0, 0.0, 5.113206170879915e-10, 0.0, 0.0, 0.0, 0.0, 68.84576780015283, 0.0, 0.0, 0.0, 24.365359805019068, 24.365359805019068, 0.0, 0.0, 0.0, 22.082674909893846, 0.0, 0.0, 0.0, 0.0, 24.365359805019068, 0.0, 0.0, 0.0, 22.082674909893846, 0.0, 0.0, 0.0, 0.0, 5.113206170879915e-10, 0.0, 0.0, 0.0, 3.999999358490844e-10, 0.0, 0.0, 0.0, 0.0, 24.365359805019068, 0.0, 0.0, 0.0, 22.082674909893846];
    pub const XYSR_MEAN: [f64; 7] = [139.14566980644562, 268.55819539199206, 6272.700489400893, 0.42626427850707027, 4.616628183528492, 3.146619228293426, 85.45291956702766];
    pub const XYSR_COV: [f64; 49] = [5.539480509374052, 0.0, 0.0, 0.0, 2.833640821483608, 0.0, 0.0, 0.0, 5.539480509374052, 0.0, 0.0, 0.0, 2.833640821483608, 0.0, 0.0, 0.0, 24.87622163445325, 0.0, 0.0, 0.0, 10.494361283391967, 0.0, 0.0, 0.0, 4.841642228739003, 0.0, 0.0, 0.0, 2.833640821483608, 0.0, 0.0, 0.0, 2.0789537892000767, 0.0, 0.0, 0.0, 2.833640821483608, 0.0, 0.0, 0.0, 2.0789537892000767, 0.0, 0.0, 0.0, 10.494361283391967, 0.0, 0.0, 0.0, 5.497201690287312];
    pub const SHRINK_MEAN: [f64; 7] = [-69.98201899760615, -69.98201899760615, 917.959446421954, 1.0, -19.995886798680957, -19.995886798680957, 0.0];
    pub const SHRINK_COV: [f64; 49] = [44.301909541076384, 0.0, 0.0, 0.0, 9.100502189083837, 0.0, 0.0, 0.0, 44.301909541076384, 0.0, 0.0, 0.0, 9.100502189083837, 0.0, 0.0, 0.0, 140.31770454739086, 0.0, 0.0, 0.0, 26.986266354253903, 0.0, 0.0, 0.0, 7.841642228739003, 0.0, 0.0, 0.0, 9.100502189083837, 0.0, 0.0, 0.0, 2.108953789200076, 0.0, 0.0, 0.0, 9.100502189083837, 0.0, 0.0, 0.0, 2.108953789200076, 0.0, 0.0, 0.0, 26.986266354253903, 0.0, 0.0, 0.0, 5.4975016902873115];
}
use reference::*;

/// Absolute floors of the xyah state (x, y, a, h, vx, vy, va, vh): about the f32 resolution
/// of each unit at these magnitudes, 1e-4 px for positions and height, 1e-7 for the aspect
/// w/h, 1e-5 px per frame for velocities and 1e-11 per frame for the aspect's velocity
/// (whose reference value is 3.6e-10).
const XYAH_FLOOR: [f64; 8] = [1e-4, 1e-4, 1e-7, 1e-4, 1e-5, 1e-5, 1e-11, 1e-5];
/// Absolute floors of the padded xysr state (x, y, s, r, vx, vy, vs, pad): 1e-4 px, 1e-2 px²
/// for the area, 1e-7 for the aspect, 1e-5 px and 1e-3 px² per frame; the pad must be 0.
const XYSR_FLOOR: [f64; 8] = [1e-4, 1e-4, 1e-2, 1e-7, 1e-5, 1e-5, 1e-3, 0.0];
/// Floor of the unitless squared Mahalanobis distances (references 0.0099 to 11.7).
const GATE_FLOOR: [f64; 2] = [1e-6, 1e-6];
/// Relative tolerance of every entry (measured worst: 2.2e-5, SORT's area covariance).
const REL: f64 = 1e-4;

/// The first entry of `got` outside `REL * |want| + floor`, with `floors` per state entry
/// for a vector and their products per row and column for a square matrix.
fn mismatch(got: &[f64], want: &[f64], floors: &[f64]) -> Option<usize> {
    assert_eq!(got.len(), want.len(), "length");
    (0..got.len())
        .find(|&k| (got[k] - want[k]).abs() > REL * want[k].abs() + floor(k, want.len(), floors))
}

/// The absolute floor of entry `k` of a vector (`len` = state size) or a square matrix.
fn floor(k: usize, len: usize, floors: &[f64]) -> f64 {
    let n = floors.len();
    match len {
        l if l == n => floors[k],
        l if l == n * n => floors[k / n] * floors[k % n],
        l => panic!("{l} entries for a state of {n}"),
    }
}

fn assert_close(got: &[f32], want: &[f64], floors: &[f64], what: &str) {
    let got: Vec<f64> = got.iter().map(|&v| f64::from(v)).collect();
    if let Some(k) = mismatch(&got, want, floors) {
        panic!("{what}[{k}]: got {}, want {} (rel {REL})", got[k], want[k]);
    }
}

/// The comparison is tight enough to see every reference entry: zeroing any one nonzero
/// entry fails (the aspect variance 3.9e-4 and the aspect velocity 3.6e-10 included), so
/// does moving it by 1e-3 relative wherever that is over twice its floor (every entry but
/// the aspect velocity), and the reference passes against itself.
#[test]
fn tolerance_sees_every_nonzero_entry() {
    let (xysr_m, xysr_c) = pad7(&XYSR_MEAN, &XYSR_COV);
    let (shrink_m, shrink_c) = pad7(&SHRINK_MEAN, &SHRINK_COV);
    let cases: [(&str, &[f64], &[f64]); 10] = [
        ("xyah mean", &XYAH_MEAN, &XYAH_FLOOR),
        ("xyah cov", &XYAH_COV, &XYAH_FLOOR),
        ("gate4", &XYAH_GATE4, &GATE_FLOOR),
        ("gate2", &XYAH_GATE2, &GATE_FLOOR),
        ("nsa mean", &NSA_MEAN, &XYAH_FLOOR),
        ("nsa cov", &NSA_COV, &XYAH_FLOOR),
        ("xysr mean", &xysr_m, &XYSR_FLOOR),
        ("xysr cov", &xysr_c, &XYSR_FLOOR),
        ("shrink mean", &shrink_m, &XYSR_FLOOR),
        ("shrink cov", &shrink_c, &XYSR_FLOOR),
    ];
    for (what, want, floors) in cases {
        assert_eq!(mismatch(want, want, floors), None, "{what}");
        for k in (0..want.len()).filter(|&k| want[k] != 0.0) {
            let moved = want[k] * (1.0 + 1e-3);
            let above = 1e-3 * want[k].abs() > 2.0 * floor(k, want.len(), floors);
            for changed in [Some(0.0), above.then_some(moved)].into_iter().flatten() {
                let mut got = want.to_vec();
                got[k] = changed;
                assert_eq!(
                    mismatch(&got, want, floors),
                    Some(k),
                    "{what}[{k}] = {changed}"
                );
            }
        }
    }
    // The example: the aspect variance, xyah cov[2][2].
    assert!((XYAH_COV[2 * 8 + 2] - 3.8757e-4).abs() < 1e-8);
}

/// Embed a 7-dim reference (SORT) into the padded 8-dim layout.
fn pad7(mean: &[f64; 7], cov: &[f64; 49]) -> ([f64; 8], [f64; 64]) {
    let mut m = [0.0; 8];
    m[..7].copy_from_slice(mean);
    let mut c = [0.0; 64];
    for i in 0..7 {
        for j in 0..7 {
            c[i * 8 + j] = cov[i * 7 + j];
        }
    }
    (m, c)
}

fn run(model: MotionModel, seq: &[([f32; 4], f32)]) -> TrackBatch {
    let mut b = TrackBatch::new(model);
    let i = b.push(INIT);
    b.predict(i);
    for &(t, c) in seq {
        b.update(i, t, c);
        b.predict(i);
    }
    b
}

#[test]
fn xyah_matches_reference() {
    let b = run(MotionModel::Xyah(XyahParams::default()), &SEQ);
    assert_close(b.mean(0), &XYAH_MEAN, &XYAH_FLOOR, "mean");
    assert_close(b.cov(0), &XYAH_COV, &XYAH_FLOOR, "cov");
}

#[test]
fn xyah_gating_matches_reference() {
    let b = run(MotionModel::Xyah(XyahParams::default()), &SEQ);
    let dets = [[110.0, 207.0, 50.0, 120.0], [130.0, 200.0, 60.0, 100.0]];
    let g4 = b.gating_distance(0, &dets, false);
    let g2 = b.gating_distance(0, &dets, true);
    assert_close(&g4, &XYAH_GATE4, &GATE_FLOOR, "gate4");
    assert_close(&g2, &XYAH_GATE2, &GATE_FLOOR, "gate2");
    assert!(g4[0] < CHI2INV95[3] && g4[1] > CHI2INV95[3]);
}

#[test]
fn nsa_matches_reference() {
    let params = XyahParams {
        nsa: true,
        ..XyahParams::default()
    };
    let b = run(MotionModel::Xyah(params), &SEQ);
    assert_close(b.mean(0), &NSA_MEAN, &XYAH_FLOOR, "mean");
    assert_close(b.cov(0), &NSA_COV, &XYAH_FLOOR, "cov");
}

#[test]
fn xysr_matches_filterpy() {
    let b = run(MotionModel::Xysr, &SEQ);
    let (m, c) = pad7(&XYSR_MEAN, &XYSR_COV);
    assert_close(b.mean(0), &m, &XYSR_FLOOR, "mean");
    assert_close(b.cov(0), &c, &XYSR_FLOOR, "cov");
}

#[test]
fn xysr_area_velocity_guard_matches_filterpy() {
    let mut b = TrackBatch::new(MotionModel::Xysr);
    b.push([0.0, 0.0, 100.0, 100.0]);
    b.predict_all();
    for t in [[0.0, 0.0, 60.0, 60.0], [0.0, 0.0, 20.0, 20.0]] {
        b.update(0, t, 1.0);
        b.predict_all();
    }
    for _ in 0..3 {
        b.predict_all();
    }
    let (m, c) = pad7(&SHRINK_MEAN, &SHRINK_COV);
    assert_close(b.mean(0), &m, &XYSR_FLOOR, "mean");
    assert_close(b.cov(0), &c, &XYSR_FLOOR, "cov");
    assert!(b.tlwh(0).iter().all(|v| v.is_finite()));
}

#[test]
fn predict_all_equals_per_track_predict_and_swap_remove_moves_last() {
    for model in [MotionModel::Xyah(XyahParams::default()), MotionModel::Xysr] {
        let boxes = [INIT, [10.0, 10.0, 20.0, 40.0], [300.0, 50.0, 30.0, 90.0]];
        let mut all = TrackBatch::new(model);
        let mut one = TrackBatch::new(model);
        for t in boxes {
            all.push(t);
            one.push(t);
        }
        all.predict_all();
        for i in 0..one.len() {
            one.predict(i);
        }
        assert_eq!(all.means(), one.means());
        assert_eq!(all.covs(), one.covs());
        let last = *all.mean(2);
        all.swap_remove(0);
        assert_eq!(all.len(), 2);
        assert_eq!(*all.mean(0), last);
        all.swap_remove(9);
        assert_eq!(all.len(), 2);
    }
}

#[test]
fn tracks_follow_a_moving_box_without_nan() {
    for model in [MotionModel::Xyah(XyahParams::default()), MotionModel::Xysr] {
        let mut b = TrackBatch::new(model);
        b.push([0.0, 0.0, 40.0, 80.0]);
        for k in 1..30 {
            b.predict_all();
            b.update(0, [3.0 * k as f32, 0.0, 40.0, 80.0], 0.8);
        }
        b.predict_all();
        let t = b.tlwh(0);
        assert!((t[0] - 90.0).abs() < 1.0, "{model:?}: {t:?}");
        let xy = tlwh_to_xyxy(t);
        assert!((xy[2] - 130.0).abs() < 1.0);
    }
}

#[test]
fn degenerate_detections_never_produce_nan() {
    for model in [
        MotionModel::Xyah(XyahParams::default()),
        MotionModel::Xyah(XyahParams {
            nsa: true,
            ..XyahParams::default()
        }),
        MotionModel::Xysr,
    ] {
        let mut b = TrackBatch::new(model);
        b.push([5.0, 5.0, 0.0, 0.0]);
        b.push([5.0, 5.0, 10.0, 10.0]);
        for _ in 0..3 {
            b.predict_all();
            b.update(0, [5.0, 5.0, 0.0, 0.0], 1.0);
            b.update(1, [f32::NAN, 5.0, -3.0, 0.0], 2.0);
            b.update(1, [5.0, 5.0, 0.0, 0.0], 1.0);
        }
        for i in 0..2 {
            assert!(
                b.mean(i).iter().chain(b.cov(i)).all(|v| !v.is_nan()),
                "{model:?}"
            );
            assert!(b.tlwh(i).iter().all(|v| !v.is_nan()));
            let g = b.gating_distance(i, &[[5.0, 5.0, 0.0, 0.0]], false);
            assert!(!g[0].is_nan());
        }
        b.update(7, INIT, 0.5);
        b.predict(7);
        assert_eq!(b.tlwh(7), [0.0; 4]);
    }
}

mod prop {
    use super::*;
    use proptest::prelude::*;

    fn arb_tlwh() -> impl Strategy<Value = [f32; 4]> {
        (-50f32..500.0, -50f32..500.0, -2f32..200.0, -2f32..300.0)
            .prop_map(|(x, y, w, h)| [x, y, w, h])
    }

    proptest! {
        #[test]
        fn random_sequences_never_produce_nan(
            init in arb_tlwh(),
            dets in proptest::collection::vec((arb_tlwh(), -0.5f32..1.5), 1..12),
            nsa in any::<bool>(),
            sort in any::<bool>(),
        ) {
            let model = if sort {
                MotionModel::Xysr
            } else {
                MotionModel::Xyah(XyahParams { nsa, ..XyahParams::default() })
            };
            let mut b = TrackBatch::new(model);
            b.push(init);
            for (t, c) in dets {
                b.predict_all();
                b.update(0, t, c);
                let g = b.gating_distance(0, &[t], false);
                prop_assert!(!g[0].is_nan());
            }
            prop_assert!(b.mean(0).iter().chain(b.cov(0)).all(|v| !v.is_nan()));
            prop_assert!(b.tlwh(0).iter().all(|v| !v.is_nan()));
            if sort {
                prop_assert_eq!(b.mean(0)[7], 0.0);
                prop_assert!((0..8).all(|k| b.cov(0)[56 + k] == 0.0 && b.cov(0)[k * 8 + 7] == 0.0));
            }
        }
    }
}

/// The batched, multi-threaded predict of a subset and update of many pairs give exactly the
/// per-track results (large enough batches to be split across threads).
#[test]
fn batched_subset_predict_and_update_equal_per_track_calls() {
    for model in [
        MotionModel::Xyah(XyahParams {
            nsa: true,
            ..XyahParams::default()
        }),
        MotionModel::Xysr,
    ] {
        let mut a = TrackBatch::new(model);
        for k in 0..9000 {
            let f = k as f32;
            a.push([
                f * 0.7 % 900.0,
                f * 1.3 % 700.0,
                10.0 + f % 40.0,
                30.0 + f % 90.0,
            ]);
        }
        let mut b = a.clone();
        let slots: Vec<usize> = (0..a.len()).filter(|s| s % 3 != 1).collect();
        a.predict_slots(&slots);
        for &s in &slots {
            b.predict(s);
        }
        assert_eq!(a.means(), b.means());
        assert_eq!(a.covs(), b.covs());
        let dets: Vec<[f32; 4]> = (0..a.len())
            .map(|s| {
                let t = b.tlwh(s);
                [t[0] + 1.5, t[1] - 0.5, t[2] * 1.02, t[3] * 0.98]
            })
            .collect();
        let conf: Vec<f32> = (0..dets.len())
            .map(|d| 0.3 + (d % 7) as f32 * 0.1)
            .collect();
        // Every other track, matched to a detection further down the list.
        let matches: Vec<(usize, usize)> = (0..a.len())
            .step_by(2)
            .map(|s| (s, (s + 7) % dets.len()))
            .collect();
        a.update_many(&matches, &dets, &conf);
        for &(s, d) in &matches {
            b.update(s, dets[d], conf[d]);
        }
        assert_eq!(a.means(), b.means());
        assert_eq!(a.covs(), b.covs());
    }
}
