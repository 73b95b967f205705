//! Camera-motion compensation measurably helps tracking: a 1280x720 virtual camera pans over
//! the first 150 frames of ADL-Rundle-6 (up to about 63 px per frame sideways and 24 px
//! vertically), the reference detections, embeddings and ground truth are moved into the
//! view's coordinates, and StrongSORT runs with the warps that [`CameraMotion`] estimates
//! from the rendered frames, without warps, and with the true warps. HOTA is scored with
//! `crowdsort::eval` (MOT15 rules).

mod common;

use crowdsort::eval::{self, Benchmark, Metrics, Split};
use crowdsort::io::images::load_image;
use crowdsort::io::npy::appearance_sequence;
use crowdsort::io::{read_gt, read_seqinfo};
use crowdsort::motion::cmc::{CameraMotion, CmcConfig, CmcMethod};
use crowdsort::trackers::strongsort::{StrongSort, StrongSortConfig};
use crowdsort::trackers::{SequenceDetections, run_sequence};
use glam::{Mat3, Vec2};

const FRAMES: usize = 150;
const VIEW: (u32, u32) = (1280, 720);

/// The view offset (top-left corner in the source frame) of frame `k` (1-based), integral so
/// that every rendered frame is an exact crop.
fn offset(k: usize) -> Vec2 {
    let t = k as f32;
    Vec2::new(
        (320.0 + 300.0 * (t * std::f32::consts::TAU / 30.0).sin()).round(),
        (180.0 + 150.0 * (t * std::f32::consts::TAU / 40.0).sin()).round(),
    )
}

#[test]
fn compensation_improves_strongsort_on_a_panning_camera() {
    let Some(dir) = common::shared_path("data/frames/ADL-Rundle-6") else {
        return;
    };
    let reference = dir.join("reference");
    let mut info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let mut seq = appearance_sequence(
        &info,
        &reference.join("det_yolov8n_int8.txt"),
        &reference.join("osnet_x0_25.npy"),
        None,
    )
    .unwrap();
    let mut gt = read_gt(&dir.join("gt/gt.txt"), info.seq_length).unwrap();
    info.seq_length = FRAMES as u32;
    seq.seq_length = FRAMES as u32;
    seq.frames.truncate(FRAMES);
    for (f, rows) in seq.frames.iter().enumerate() {
        let o = offset(f + 1);
        for &r in rows {
            seq.tlwh[r][0] -= o.x;
            seq.tlwh[r][1] -= o.y;
        }
    }
    gt.retain(|r| r.frame as usize <= FRAMES);
    for r in &mut gt {
        let o = offset(r.frame as usize);
        r.x -= f64::from(o.x);
        r.y -= f64::from(o.y);
    }

    // Warps from the rendered (cropped) frames, and the true ones.
    let mut estimated = Vec::new();
    for method in [CmcMethod::Ecc, CmcMethod::Phase] {
        let mut cmc = CameraMotion::new(method, &CmcConfig::default()).unwrap();
        let mut warps = Vec::with_capacity(FRAMES);
        for k in 1..=FRAMES {
            let img = load_image(&dir.join(format!("img1/{k:06}.jpg"))).unwrap();
            let (w, o) = (img.width() as usize, offset(k));
            let (ox, oy) = (o.x as usize, o.y as usize);
            let mut crop = Vec::with_capacity((VIEW.0 * VIEW.1 * 3) as usize);
            for y in oy..oy + VIEW.1 as usize {
                crop.extend_from_slice(
                    &img.as_raw()[(y * w + ox) * 3..(y * w + ox + VIEW.0 as usize) * 3],
                );
            }
            warps.push(cmc.push(&crop, VIEW.0, VIEW.1).unwrap());
        }
        estimated.push((method.to_string(), warps));
    }
    let truth: Vec<Option<Mat3>> = (1..=FRAMES)
        .map(|k| (k > 1).then(|| Mat3::from_translation(offset(k - 1) - offset(k))))
        .collect();

    let score = |warps: Option<Vec<Option<Mat3>>>| -> f64 {
        let dets = SequenceDetections {
            warps,
            ..seq.clone()
        };
        let mut t = StrongSort::new(&StrongSortConfig::default()).unwrap();
        let rows = run_sequence(&mut t, &dets).unwrap();
        let part =
            eval::prepare_sequence(&info, &gt, &rows, Benchmark::Mot15, Split::Full).unwrap();
        Metrics::combine(&eval::evaluate_all(&[part]).unwrap())
            .field("HOTA")
            .unwrap_or(f64::NAN)
    };
    let without = score(None);
    let oracle = score(Some(truth));
    eprintln!("StrongSORT HOTA on the pan: no CMC {without:.3}, true warps {oracle:.3}");
    for (name, warps) in estimated {
        let with = score(Some(warps));
        eprintln!("StrongSORT HOTA on the pan: {name} {with:.3}");
        // Measured: no CMC 45.280, ECC 50.368, phase 50.368, true warps 50.420; asserted:
        // more than 2 HOTA gained (a regression bound, well under the 5.1 measured).
        assert!(
            with > without + 2.0,
            "{name}: {with:.3} vs {without:.3} without CMC"
        );
    }
}
