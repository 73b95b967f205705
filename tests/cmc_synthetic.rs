//! Camera motion recovered from real frames moved by a known warp: a 1280x720 view of an
//! ADL-Rundle-6 frame (1920x1080) is rendered before and after a rotation, translation or
//! scale about the view centre (see `common::pan`), and the estimated warp must agree with the
//! true one to under 0.5 px at the view corners. The large-pan comparison shows where ECC
//! started from the identity breaks down and phase correlation does not.

mod common;

use common::pan::{motion, render};
use crowdsort::io::images::load_image;
use crowdsort::motion::cmc::{CameraMotion, CmcConfig, CmcMethod, EccMotion, corner_error};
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
fn recover(src: &(Vec<u8>, u32, u32), d: Mat3, method: CmcMethod, motion_model: EccMotion) -> f32 {
    let (rgb, w, h) = src;
    let pose0 = Mat3::from_translation(Vec2::new(320.0, 180.0));
    let prev = render(rgb, *w, *h, pose0, VIEW.0, VIEW.1);
    let cur = render(rgb, *w, *h, pose0 * d.inverse(), VIEW.0, VIEW.1);
    let cfg = CmcConfig {
        motion: motion_model,
        ..Default::default()
    };
    let mut cmc = CameraMotion::new(method, &cfg).unwrap();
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
    for (name, d, model) in cases {
        for method in [CmcMethod::Ecc, CmcMethod::Phase] {
            let err = recover(&src, d, method, model);
            eprintln!("{name:>24} {method:>5} ({model}): corner error {err:.3} px");
            // Measured: TODO
            assert!(err < 0.5, "{name} {method}: {err} px");
        }
    }
}

#[test]
fn large_pans_need_phase_correlation() {
    let Some(src) = source() else { return };
    let (cx, cy) = (VIEW.0 as f32 / 2.0, VIEW.1 as f32 / 2.0);
    let mut ecc_worst = 0.0f32;
    for shift in [10.0, 20.0, 40.0, 60.0, 90.0, 140.0] {
        let d = motion(0.0, 1.0, shift, -0.45 * shift, cx, cy);
        let ecc = recover(&src, d, CmcMethod::Ecc, EccMotion::Euclidean);
        let phase = recover(&src, d, CmcMethod::Phase, EccMotion::Euclidean);
        eprintln!(
            "pan ({shift}, {:.1}) px: ecc {ecc:.3} px, phase {phase:.3} px",
            -0.45 * shift
        );
        // Measured: TODO
        assert!(phase < 0.5, "phase at {shift} px: {phase} px");
        ecc_worst = ecc_worst.max(ecc);
    }
    assert!(
        ecc_worst > 5.0,
        "ECC from the identity was expected to lose a large pan"
    );
}
