//! ECC against `cv2.findTransformECC` on synthetic float images (`scripts/ecc_reference.py`).

use super::*;

/// A smooth 64x48 pattern moved by `(dx, dy)` (content at `p` shows at `p + d`).
fn pattern(dx: f32, dy: f32, angle: f32) -> GreyImage {
    let (c, s) = (angle.cos(), angle.sin());
    let f = |x: f32, y: f32| {
        // Inverse motion about (32, 24): rotate back by `angle`, then unshift.
        let (u, v) = (x - dx - 32.0, y - dy - 24.0);
        let (u, v) = (c * u + s * v + 32.0, -s * u + c * v + 24.0);
        128.0 + 50.0 * (0.21 * u).sin() * (0.17 * v).cos() + 30.0 * (0.05 * (u + 2.0 * v)).sin()
    };
    GreyImage {
        width: 64,
        height: 48,
        pixels: (0..48)
            .flat_map(|y| (0..64).map(move |x| f(x as f32, y as f32)))
            .collect(),
    }
}

const CRITERIA: EccCriteria = EccCriteria {
    max_iterations: 100,
    eps: 1e-7,
};

/// Rows of `warp`'s 2x3 matrix.
fn rows(warp: &Affine2) -> [f32; 6] {
    let (m, t) = (warp.matrix2, warp.translation);
    [m.x_axis.x, m.y_axis.x, t.x, m.x_axis.y, m.y_axis.y, t.y]
}

/// Stops after 3 iterations whatever the correlation does (OpenCV's `COUNT` alone).
const THREE: EccCriteria = EccCriteria {
    max_iterations: 3,
    eps: 0.0,
};

/// `cv2.findTransformECC(template, input, eye(2, 3), MOTION_*, criteria, None, 1)` on the
/// same float images: the correlation it returns and the 2x3 warp, row-major
/// (`scripts/ecc_reference.py`, OpenCV 5.1.0). Warps within 1e-4, correlations within
/// 1e-6 (OpenCV sums in other orders).
fn assert_like_opencv(
    input: &GreyImage,
    motion: EccMotion,
    criteria: EccCriteria,
    (rho, want): (f64, [f32; 6]),
) -> EccOutcome {
    let tmpl = pattern(0.0, 0.0, 0.0);
    let mut prepared = EccInput::default();
    prepared.prepare(input);
    let o = find_transform_ecc(&tmpl, &prepared, Affine2::IDENTITY, motion, criteria).unwrap();
    let got = rows(&o.warp);
    assert!(
        got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-4),
        "{motion}: {got:?} vs OpenCV {want:?}"
    );
    assert!(
        (o.rho - rho).abs() < 1e-6,
        "{motion}: rho {} vs OpenCV {rho}",
        o.rho
    );
    o
}

#[test]
fn recovers_a_shift_with_every_model_like_opencv() {
    let input = pattern(1.3, -0.8, 0.0);
    let cases = [
        (
            EccMotion::Translation,
            (0.9860483, [1.0, 0.0, 1.303821, 0.0, 1.0, -0.7965543]),
            (0.9861129, [1.0, 0.0, 1.303857, 0.0, 1.0, -0.7964315]),
        ),
        (
            EccMotion::Euclidean,
            (
                0.9860550,
                [1.0, -1.568941e-5, 1.30419, 1.568941e-5, 1.0, -0.7970526],
            ),
            (
                0.9860789,
                [1.0, -2.094554e-5, 1.30432, 2.094554e-5, 1.0, -0.7970661],
            ),
        ),
        (
            EccMotion::Affine,
            (
                0.9874113,
                [
                    0.9996082,
                    -0.0006726969,
                    1.331377,
                    -0.0007166837,
                    1.001286,
                    -0.806677,
                ],
            ),
            (
                0.9882730,
                [
                    0.9996189,
                    -0.0006553883,
                    1.330651,
                    -0.0007117899,
                    1.00126,
                    -0.8058771,
                ],
            ),
        ),
    ];
    for (motion, converged, three) in cases {
        let o = assert_like_opencv(&input, motion, CRITERIA, converged);
        assert!(o.iterations > 3 && o.iterations < 100, "{motion}: {o:?}");
        let o = assert_like_opencv(&input, motion, THREE, three);
        assert_eq!(o.iterations, 3, "{motion}");
    }
}

#[test]
fn the_first_stop_test_is_opencvs() {
    // OpenCV starts from rho = -1 and a previous rho of -eps: an eps above 0.5 runs no
    // iteration (rho -1, the initial warp), 0.4 stops after the second.
    let input = pattern(1.3, -0.8, 0.0);
    let with = |eps| EccCriteria {
        max_iterations: 100,
        eps,
    };
    let id = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let o = assert_like_opencv(&input, EccMotion::Euclidean, with(0.75), (-1.0, id));
    assert_eq!(o.iterations, 0);
    let want = [1.0, 1.3796723e-5, 1.3030885, -1.3796723e-5, 1.0, -0.7990483];
    let o = assert_like_opencv(&input, EccMotion::Euclidean, with(0.4), (0.9834773, want));
    assert_eq!(o.iterations, 2);
}

#[test]
fn rotation_lands_where_opencv_does() {
    // A local optimum short of the true 0.02 rad on this periodic pattern, as OpenCV's.
    let input = pattern(0.0, 0.0, 0.02);
    let want = [
        0.9998954,
        -0.01446181,
        0.3419048,
        0.01446181,
        0.9998954,
        -0.5131343,
    ];
    assert_like_opencv(&input, EccMotion::Euclidean, CRITERIA, (0.9705130, want));
    let three = [
        0.9998263,
        -0.01863974,
        0.4814826,
        0.01863974,
        0.9998263,
        -0.6285666,
    ];
    assert_like_opencv(&input, EccMotion::Euclidean, THREE, (0.9753833, three));
}

#[test]
fn an_inverted_image_fails_as_in_opencv() {
    // OpenCV raises StsNoConv on the first iteration for every model: the correlation would
    // be minimised.
    let mut input = EccInput::default();
    let inverted = pattern(1.3, -0.8, 0.0);
    input.prepare(&GreyImage {
        pixels: inverted.pixels.iter().map(|v| 255.0 - v).collect(),
        ..inverted
    });
    let tmpl = pattern(0.0, 0.0, 0.0);
    for (_, motion) in EccMotion::NAMES {
        let e = find_transform_ecc(&tmpl, &input, Affine2::IDENTITY, motion, CRITERIA);
        assert!(
            matches!(e, Err(EccError::NotConverged { iteration: 1, reason }) if reason.contains("minimised")),
            "{motion}: {e:?}"
        );
    }
}

#[test]
fn flat_or_empty_images_fail() {
    let flat = GreyImage {
        width: 16,
        height: 16,
        pixels: vec![9.0; 256],
    };
    let mut input = EccInput::default();
    input.prepare(&flat);
    let e = find_transform_ecc(
        &flat,
        &input,
        Affine2::IDENTITY,
        EccMotion::Euclidean,
        CRITERIA,
    );
    assert!(
        matches!(e, Err(EccError::NotConverged { iteration: 1, .. })),
        "{e:?}"
    );
    let nan = Affine2::from_translation(Vec2::new(f32::NAN, 0.0));
    let e = find_transform_ecc(&flat, &input, nan, EccMotion::Affine, CRITERIA);
    assert!(matches!(e, Err(EccError::Input(_))), "{e:?}");
    let e = find_transform_ecc(
        &GreyImage::default(),
        &input,
        Affine2::IDENTITY,
        EccMotion::Affine,
        CRITERIA,
    );
    assert!(matches!(e, Err(EccError::Input(_))), "{e:?}");
    // An input never prepared, and one prepared from an empty frame.
    let mut empty = EccInput::default();
    for k in 0..2 {
        let e = find_transform_ecc(
            &flat,
            &empty,
            Affine2::IDENTITY,
            EccMotion::Affine,
            CRITERIA,
        );
        assert!(matches!(e, Err(EccError::Input(_))), "{k}: {e:?}");
        empty.prepare(&GreyImage::default());
    }
}

#[test]
fn names_and_inverse() {
    for (name, m) in EccMotion::NAMES {
        assert_eq!(name.parse::<EccMotion>().unwrap(), m);
        assert_eq!(m.to_string(), name);
    }
    assert!("homography".parse::<EccMotion>().is_err());
    let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.0], [0.5, 0.0, 2.0]];
    let inv = invert(&a);
    let prod = glam::Mat3::from_cols_array_2d(&a) * glam::Mat3::from_cols_array_2d(&inv);
    assert!(prod.abs_diff_eq(glam::Mat3::IDENTITY, 1e-6), "{prod:?}");
    assert_eq!(invert(&[[1.0, 2.0], [2.0, 4.0]]), [[0.0; 2]; 2]);
}
