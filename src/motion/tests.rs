//! The per-track steps of [`MotionModel`] on hand values: measurement conversion, noise (with
//! NSA's confidence clamp), initiation, SORT's area-velocity guard and the xysr padding. The
//! float64 references of whole sequences are in `tests/motion.rs`.

use super::*;

const XYAH: MotionModel = MotionModel::Xyah(XyahParams {
    std_weight_position: 0.05,
    std_weight_velocity: 0.00625,
    nsa: false,
});
const NSA: MotionModel = MotionModel::Xyah(XyahParams {
    std_weight_position: 0.05,
    std_weight_velocity: 0.00625,
    nsa: true,
});

#[test]
fn defaults_are_the_paper_values() {
    let p = XyahParams::default();
    assert_eq!(p.std_weight_position, 1.0 / 20.0);
    assert_eq!(p.std_weight_velocity, 1.0 / 160.0);
    assert!(!p.nsa);
}

#[test]
fn measurements_are_xyah_or_xysr() {
    let b = [10.0, 20.0, 30.0, 60.0];
    assert_eq!(XYAH.measurement(b), [25.0, 50.0, 0.5, 60.0]);
    assert_eq!(MotionModel::Xysr.measurement(b), [25.0, 50.0, 1800.0, 0.5]);
}

#[test]
fn xyah_noise_follows_the_height_and_nsa_scales_it_by_one_minus_the_clamped_confidence() {
    let mean = [0.0, 0.0, 0.5, 80.0, 0.0, 0.0, 0.0, 0.0];
    let full = [16.0, 16.0, 0.010000001, 16.0];
    let close = |a: [f32; 4], b: [f32; 4]| {
        a.iter()
            .zip(&b)
            .all(|(x, y)| (x - y).abs() <= 1e-6 * y.max(1.0))
    };
    assert!(
        close(XYAH.measurement_noise(&mean, 0.9), full),
        "no NSA: confidence unused"
    );
    assert!(close(
        NSA.measurement_noise(&mean, 0.75),
        full.map(|v| v / 16.0)
    ));
    for c in [0.0, -0.5, f32::NAN] {
        assert!(
            close(NSA.measurement_noise(&mean, c), full),
            "confidence {c} counts as 0"
        );
    }
    for c in [1.0, 1.5] {
        assert_eq!(
            NSA.measurement_noise(&mean, c),
            [0.0; 4],
            "confidence {c} counts as 1"
        );
    }
    assert_eq!(MotionModel::Xysr.measurement_noise(&mean, 0.3), XYSR_R_VAR);
}

#[test]
fn initiation_puts_the_measurement_first_and_the_paper_variances_on_the_diagonal() {
    let b = [10.0, 20.0, 30.0, 60.0];
    let (m, c) = XYAH.initiate(b);
    assert_eq!(m, [25.0, 50.0, 0.5, 60.0, 0.0, 0.0, 0.0, 0.0]);
    let std = [6.0, 6.0, 1e-2, 6.0, 3.75, 3.75, 1e-5, 3.75];
    for i in 0..8 {
        for j in 0..8 {
            let want = if i == j { std[i] * std[i] } else { 0.0 };
            assert!(
                (c[i * 8 + j] - want).abs() <= 1e-6 * want.max(1e-9),
                "{i},{j}"
            );
        }
    }
    let (m, c) = MotionModel::Xysr.initiate(b);
    assert_eq!(m, [25.0, 50.0, 1800.0, 0.5, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(c, kalman::diag_from_var(XYSR_P0_VAR));
}

#[test]
fn xyah_predict_adds_height_relative_process_noise() {
    let (mut m, mut c) = ([1.0, 2.0, 0.5, 100.0, 3.0, -1.0, 0.0, 2.0], [0.0; 64]);
    XYAH.predict(&mut m, &mut c);
    assert_eq!(m, [4.0, 1.0, 0.5, 102.0, 3.0, -1.0, 0.0, 2.0]);
    let q = [25.0, 25.0, 1e-4, 25.0, 0.390625, 0.390625, 1e-10, 0.390625];
    for i in 0..8 {
        assert!(
            (c[i * 8 + i] - q[i]).abs() <= 1e-6 * q[i],
            "{i}: {}",
            c[i * 8 + i]
        );
    }
}

#[test]
fn sort_zeroes_an_area_velocity_that_would_leave_no_area() {
    for (s, vs, kept) in [(5.0, -5.0, false), (5.0, -6.0, false), (5.0, -4.0, true)] {
        let (mut m, mut c) = ([0.0, 0.0, s, 1.0, 0.0, 0.0, vs, 0.0], [0.0; 64]);
        MotionModel::Xysr.predict(&mut m, &mut c);
        let want = if kept { s + vs } else { s };
        assert_eq!(
            (m[2], m[6]),
            (want, if kept { vs } else { 0.0 }),
            "s {s}, vs {vs}"
        );
    }
}

#[test]
fn sort_steps_clear_the_padding_dimension() {
    let padded = || {
        let mut c = kalman::diag_from_var(XYSR_P0_VAR);
        for k in 0..8 {
            c[7 * 8 + k] = 3.0;
            c[k * 8 + 7] = 3.0;
        }
        ([25.0, 50.0, 1800.0, 0.5, 0.0, 0.0, 0.0, 7.0], c)
    };
    let is_clear = |m: &[f32; 8], c: &[f32; 64]| {
        m[7] == 0.0 && (0..8).all(|k| c[56 + k] == 0.0 && c[k * 8 + 7] == 0.0)
    };
    let (mut m, mut c) = padded();
    MotionModel::Xysr.predict(&mut m, &mut c);
    assert!(is_clear(&m, &c), "predict: {m:?}");
    let (mut m, mut c) = padded();
    MotionModel::Xysr.update(&mut m, &mut c, [10.0, 20.0, 30.0, 60.0], 0.9);
    assert!(is_clear(&m, &c), "update: {m:?}");
    assert!(m.iter().all(|v| v.is_finite()));
}

#[test]
fn update_moves_the_state_toward_the_measurement() {
    for model in [XYAH, NSA, MotionModel::Xysr] {
        let (mut m, mut c) = model.initiate([10.0, 20.0, 30.0, 60.0]);
        let before = model.tlwh(&m);
        assert!(
            before
                .iter()
                .zip([10.0, 20.0, 30.0, 60.0])
                .all(|(a, b)| (a - b).abs() < 1e-3)
        );
        model.update(&mut m, &mut c, [20.0, 20.0, 30.0, 60.0], 0.5);
        let x = model.tlwh(&m)[0];
        assert!(x > 10.5 && x < 20.0, "{model:?}: {x}");
    }
}
