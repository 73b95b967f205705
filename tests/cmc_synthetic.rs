//! Camera motion recovered from real frames moved by a known warp: a 1280x720 view of an
//! ADL-Rundle-6 frame (1920x1080) is rendered before and after a rotation, translation or
//! scale about the view centre (see `common::pan`), and the estimated warp must agree with the
//! true one at the view corners. The large-pan comparison shows where ECC started from the
//! identity breaks down and phase correlation does not.
//!
//! At StrongSORT's settings (scale 0.1, `INTER_LINEAR`) the downscaled frames alias (2 of
//! every 10 pixels are read per axis) and even a pure shift comes out about 1 px off on this
//! sharp footage, whichever estimator; the accuracy test therefore uses area averaging at
//! scale 0.25, and the pan comparison runs both the StrongSORT and the area settings.

mod common;

use common::pan::{motion, render};
use crowdsort::io::images::load_image;
use crowdsort::motion::cmc::{CameraMotion, CmcConfig, CmcMethod, EccMotion, Resize, corner_error};
use glam::{Mat3, Vec2};

const VIEW: (u32, u32) = (1280, 720);

/// The source frame (RGB8, width, height), or `None` when the shared data is missing.
fn source() -> Option<(Vec<u8>, u32, u32)> {
    let path = common::shared_path("data/frames/ADL-Rundle-6/img1/000001.jpg")?;
    let img = load_image(&path).unwrap();
    let (w, h) = img.dimensions();
    Some((img.into_raw(), w, h))
}

/// Corner error of `method` on the frame pair related by `d` (view pixels, previous to current).
fn recover(src: &(Vec<u8>, u32, u32), d: Mat3, method: CmcMethod, cfg: &CmcConfig) -> f32 {
    let (rgb, w, h) = src;
    let pose0 = Mat3::from_translation(Vec2::new(320.0, 180.0));
    let prev = render(rgb, *w, *h, pose0, VIEW.0, VIEW.1);
    let cur = render(rgb, *w, *h, pose0 * d.inverse(), VIEW.0, VIEW.1);
    let mut cmc = CameraMotion::new(method, cfg).unwrap();
    assert!(cmc.push(&prev, VIEW.0, VIEW.1).unwrap().is_none());
    let warp = cmc.push(&cur, VIEW.0, VIEW.1).unwrap().unwrap();
    corner_error(&warp, &d, VIEW.0 as f32, VIEW.1 as f32)
}

#[test]
fn known_rotations_translations_and_scales_are_recovered() {
    let Some(src) = source() else { return };
    let (cx, cy) = (VIEW.0 as f32 / 2.0, VIEW.1 as f32 / 2.0);
    let deg = std::f32::consts::PI / 180.0;
    let cases = [
        (
            "shift (3.7, -2.2)",
            motion(0.0, 1.0, 3.7, -2.2, cx, cy),
            EccMotion::Euclidean,
        ),
        (
            "shift (-12.4, 6.1)",
            motion(0.0, 1.0, -12.4, 6.1, cx, cy),
            EccMotion::Euclidean,
        ),
        (
            "rotate 0.5 deg",
            motion(0.5 * deg, 1.0, 0.0, 0.0, cx, cy),
            EccMotion::Euclidean,
        ),
        (
            "rotate -1 deg + shift",
            motion(-deg, 1.0, 4.0, 2.5, cx, cy),
            EccMotion::Euclidean,
        ),
        (
            "scale 1.02",
            motion(0.0, 1.02, 0.0, 0.0, cx, cy),
            EccMotion::Affine,
        ),
        (
            "scale 0.985 + rotate",
            motion(0.3 * deg, 0.985, -2.0, 1.0, cx, cy),
            EccMotion::Affine,
        ),
    ];
    for (name, d, motion) in cases {
        let cfg = CmcConfig {
            motion,
            scale: 0.25,
            resize: Resize::Area,
            ..Default::default()
        };
        for method in [CmcMethod::Ecc, CmcMethod::Phase] {
            let err = recover(&src, d, method, &cfg);
            eprintln!("{name:>24} {method:>5} ({motion}): corner error {err:.3} px");
            // Measured: at most 0.088 px (scale 1.02, both methods).
            assert!(err < 0.2, "{name} {method}: {err} px");
        }
    }
}

#[test]
fn large_pans_need_phase_correlation() {
    let Some(src) = source() else { return };
    let (cx, cy) = (VIEW.0 as f32 / 2.0, VIEW.1 as f32 / 2.0);
    let settings = [
        ("strongsort", Resize::Linear, 1.5),
        ("area", Resize::Area, 1.0),
    ];
    for (label, resize, phase_tol) in settings {
        let cfg = CmcConfig {
            resize,
            ..Default::default()
        };
        let mut ecc_lost = Vec::new();
        for shift in [10.0, 20.0, 40.0, 60.0, 90.0, 140.0, 200.0, 300.0] {
            let d = motion(0.0, 1.0, shift, -0.45 * shift, cx, cy);
            let ecc = recover(&src, d, CmcMethod::Ecc, &cfg);
            let phase = recover(&src, d, CmcMethod::Phase, &cfg);
            eprintln!(
                "{label:>10} pan ({shift}, {:.1}) px: ecc {ecc:.3} px, phase {phase:.3} px",
                -0.45 * shift
            );
            // Measured: phase at most 1.14 px (strongsort settings, aliasing) and 0.76 px
            // (area, at 300 px); ECC the same up to 200 px.
            assert!(phase < phase_tol, "{label} phase at {shift} px: {phase} px");
            if ecc > 5.0 {
                ecc_lost.push(shift);
            }
        }
        // Measured: ECC from the identity loses the 300 px pan (30 px at scale 0.1) with
        // both settings, by 525 and 372 px.
        assert!(
            ecc_lost.contains(&300.0),
            "{label}: ECC was expected to lose a 300 px pan (lost {ecc_lost:?})"
        );
    }
}
