//! Agreement of [`CameraMotion`] with the reference `ecc.json` of the shared sequences (what
//! StrongSORT's helper computed with OpenCV `findTransformECC`, euclidean, scale 0.1, 100
//! iterations, eps 1e-5): every frame, measured as the largest corner displacement between
//! our warp and the reference, in full-resolution pixels.

mod common;

use crowdsort::io::images::list_images;
use crowdsort::io::read_seqinfo;
use crowdsort::io::warps::read_warps;
use crowdsort::motion::cmc::{CmcConfig, CmcMethod, corner_error, sequence_warps};

const SEQUENCES: [&str; 3] = ["ADL-Rundle-6", "TUD-Campus", "PETS09-S3MF1"];

/// `(max, mean)` corner error of `method` with `cfg` against the reference over every frame
/// of `seq`.
fn agreement(seq: &str, method: CmcMethod, cfg: &CmcConfig) -> Option<(f32, f32)> {
    let dir = common::shared_path(&format!("data/frames/{seq}"))?;
    let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let reference = read_warps(&dir.join("reference/ecc.json"), seq, info.seq_length).unwrap();
    let files = list_images(&dir.join("img1")).unwrap();
    assert_eq!(files.len(), info.seq_length as usize);
    let ours = sequence_warps(&files, method, cfg, |_| {}).unwrap();
    let (w, h) = (info.im_width as f32, info.im_height as f32);
    let mut errs = Vec::new();
    for (k, (a, b)) in ours.iter().zip(&reference).enumerate() {
        match (a, b) {
            (Some(a), Some(b)) => errs.push(corner_error(a, b, w, h)),
            (None, None) => {}
            _ => panic!("{seq} frame {}: one warp is missing", k + 1),
        }
    }
    let max = errs.iter().copied().fold(0.0, f32::max);
    let mean = errs.iter().sum::<f32>() / errs.len() as f32;
    let refine = if method == CmcMethod::Phase && !cfg.phase_refine {
        " (no refinement)"
    } else {
        ""
    };
    eprintln!(
        "{seq} {method}{refine}: corner error max {max:.4} px, mean {mean:.5} px over {} frames",
        errs.len()
    );
    Some((max, mean))
}

#[test]
fn ecc_matches_the_opencv_reference() {
    for seq in SEQUENCES {
        let Some((max, _)) = agreement(seq, CmcMethod::Ecc, &CmcConfig::default()) else {
            return;
        };
        // Measured: max 0.0003 (ADL-Rundle-6), 0.0001 (TUD-Campus), 0.0005 px (PETS09-S3MF1):
        // float rounding only (sum order, f32 intermediate vectors), every frame converging
        // to the same optimum in the same iterations.
        assert!(max < 0.005, "{seq}: {max} px");
    }
}

#[test]
fn phase_correlation_with_refinement_stays_close_to_the_reference() {
    for seq in SEQUENCES {
        let Some((max, _)) = agreement(seq, CmcMethod::Phase, &CmcConfig::default()) else {
            return;
        };
        // Measured: max 0.045 (ADL-Rundle-6), 0.007 (TUD-Campus), 0.025 px (PETS09-S3MF1):
        // ECC refined from the phase shift lands on the reference's optimum.
        assert!(max < 0.1, "{seq}: {max} px");
    }
}

#[test]
fn phase_correlation_alone_is_a_coarse_translation() {
    let cfg = CmcConfig {
        phase_refine: false,
        ..Default::default()
    };
    for seq in SEQUENCES {
        let Some((max, mean)) = agreement(seq, CmcMethod::Phase, &cfg) else {
            return;
        };
        // Measured: max 18.75 / mean 1.52 (ADL-Rundle-6), 5.65 / 2.10 (TUD-Campus),
        // 3.44 / 1.36 px (PETS09-S3MF1): no rotation, whole-pixel-ish peaks on 0.1 scale
        // frames, and a few frames where the walkers' motion wins the peak.
        assert!(max < 25.0 && mean < 3.0, "{seq}: max {max}, mean {mean} px");
    }
}
