//! Detection recall of a YOLO ONNX model against the (truncated) MOT17-mini ground truth, and
//! per-stage timings per frame.
//!
//! For every `MOT17-*/` sequence of the MOT17-mini folder, detects persons in each `img1/`
//! frame and matches them one-to-one to the pedestrians of `gt/gt.txt` (class 1, consider
//! flag 1) with a maximum-IoU assignment; a ground-truth box counts as found when its match has
//! IoU >= 0.5. Prints recall and precision per sequence and in total.
//!
//! ```text
//! cargo run --release --example detect_recall -- [MODEL.onnx] [MOT17_MINI_DIR] [CONF]
//! ```
//! Defaults: `$CROWDSORT_SHARED/models/yolov8n_int8.onnx`, `$CROWDSORT_SHARED/data/MOT17-mini`
//! (`CROWDSORT_SHARED` defaults to `../shared`), conf 0.25.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crowdsort::association::assignment::linear_sum_assignment_max;
use crowdsort::detect::{ClassSelector, DetectConfig, Detector};
use crowdsort::geometry::iou;
use crowdsort::io::{list_images, load_image};
use crowdsort::io::{read_gt, read_seqinfo};

fn tlwh_to_xyxy(b: [f32; 4]) -> [f32; 4] {
    [b[0], b[1], b[0] + b[2], b[1] + b[3]]
}

/// Number of `gt` boxes matched with IoU >= 0.5 by a one-to-one max-IoU assignment.
fn matched(gt: &[[f32; 4]], dets: &[[f32; 4]]) -> Result<usize> {
    if gt.is_empty() || dets.is_empty() {
        return Ok(0);
    }
    let ious: Vec<f64> = gt
        .iter()
        .flat_map(|g| dets.iter().map(|d| f64::from(iou(*g, *d))))
        .collect();
    let pairs = linear_sum_assignment_max(&ious, gt.len(), dets.len())?;
    Ok(pairs
        .iter()
        .filter(|(r, c)| ious[r * dets.len() + c] >= 0.5)
        .count())
}

fn main() -> Result<()> {
    let shared = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared"));
    let mut args = std::env::args().skip(1);
    let model = args
        .next()
        .map_or_else(|| shared.join("models/yolov8n_int8.onnx"), PathBuf::from);
    let root = args
        .next()
        .map_or_else(|| shared.join("data/MOT17-mini"), PathBuf::from);
    let conf: f32 = args.next().map_or(Ok(0.25), |s| s.parse())?;

    let config = DetectConfig {
        conf,
        classes: Some(vec![ClassSelector::Name("person".into())]),
        ..DetectConfig::default()
    };
    let mut detector = Detector::new(&model, &config)?;
    let mut seqs: Vec<PathBuf> = std::fs::read_dir(&root)
        .with_context(|| format!("reading {}", root.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("seqinfo.ini").is_file())
        .collect();
    seqs.sort();

    println!("model {} conf {conf}", model.display());
    println!(
        "{:<16} {:>9} {:>6} {:>6} {:>6} {:>7} {:>9}",
        "sequence", "size", "frames", "gt", "dets", "recall", "precision"
    );
    let (mut all_gt, mut all_det, mut all_tp) = (0, 0, 0);
    let mut hd_times = [Duration::ZERO; 4];
    let mut hd_frames = 0;
    for seq in &seqs {
        let info = read_seqinfo(&seq.join("seqinfo.ini"))?;
        let gt = read_gt(&seq.join("gt/gt.txt"), info.seq_length)?;
        let (mut n_gt, mut n_det, mut tp) = (0, 0, 0);
        let files = list_images(&seq.join(&info.im_dir))?;
        for (i, file) in files.iter().enumerate() {
            let frame = i as u32 + 1;
            let t = Instant::now();
            let img = load_image(file)?;
            let decode = t.elapsed();
            let (dets, times) = detector.detect_timed(img.as_raw(), img.width(), img.height())?;
            if img.dimensions() == (1920, 1080) {
                hd_frames += 1;
                for (sum, d) in hd_times.iter_mut().zip([
                    decode,
                    times.preprocess,
                    times.inference,
                    times.postprocess,
                ]) {
                    *sum += d;
                }
            }
            let gt_boxes: Vec<[f32; 4]> = gt
                .iter()
                .filter(|r| r.frame == frame && r.class == 1 && r.conf == 1.0)
                .map(|r| tlwh_to_xyxy(r.tlwh().map(|v| v as f32)))
                .collect();
            let det_boxes: Vec<[f32; 4]> = dets.iter().map(|d| d.xyxy()).collect();
            tp += matched(&gt_boxes, &det_boxes)?;
            n_gt += gt_boxes.len();
            n_det += det_boxes.len();
        }
        println!(
            "{:<16} {:>9} {:>6} {:>6} {:>6} {:>7.3} {:>9.3}",
            info.name,
            format!("{}x{}", info.im_width, info.im_height),
            files.len(),
            n_gt,
            n_det,
            tp as f64 / n_gt.max(1) as f64,
            tp as f64 / n_det.max(1) as f64
        );
        (all_gt, all_det, all_tp) = (all_gt + n_gt, all_det + n_det, all_tp + tp);
    }
    println!(
        "{:<16} {:>9} {:>6} {:>6} {:>6} {:>7.3} {:>9.3}",
        "total",
        "",
        "",
        all_gt,
        all_det,
        all_tp as f64 / all_gt.max(1) as f64,
        all_tp as f64 / all_det.max(1) as f64
    );

    let total: f64 = hd_times.iter().map(Duration::as_secs_f64).sum();
    println!("per-stage time per 1920x1080 frame ({hd_frames} frames, 640 input):");
    for (name, d) in ["decode", "preprocess", "inference", "postprocess"]
        .iter()
        .zip(hd_times)
    {
        println!(
            "  {name:<12} {:8.2} ms {:5.1}%",
            d.as_secs_f64() * 1e3 / hd_frames.max(1) as f64,
            100.0 * d.as_secs_f64() / total.max(f64::MIN_POSITIVE)
        );
    }
    Ok(())
}
