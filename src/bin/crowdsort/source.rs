//! `crowdsort track --source`: detection and tracking from images or video in one pass.
//!
//! Three threads form a pipeline so that decoding and letterboxing frame k+1 overlap the
//! inference of frame k: a reader (decode + preprocess, into a bounded channel), the main
//! thread (inference, postprocessing, tracking) and, when annotating, a writer (drawing,
//! encoding frames, piping to `ffmpeg`). Detection follows `crowdsort::detect` (Ultralytics
//! YOLOv8), its letterbox and head decoding on the GPU with `--detect-backend gpu|auto`;
//! tracks are written as MOTChallenge results like `track --dets`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::compute::SharedBackend;
use crowdsort::detect::{
    ClassSelector, DetectConfig, Detection, Detector, GpuDetect, Letterbox, RgbImage,
};
use crowdsort::eval::Split;
use crowdsort::io::{self, MotRecord, TrackOutput};
use crowdsort::trackers::{self, Detections, FrameInput};

use crate::detect::{self, Backend as DetectBackend, JpegArg};
use crate::eval as eval_cmd;
use crate::frames::{self, FrameReader, SourceInfo};
use crate::outputs::{Annotated, StageTimes, TrackLog, writer_thread};
use crate::track::{TrackArgs, finish};
use crate::{checks, presets, video_out};

/// Detector options of `crowdsort track --source` (flattened into `TrackArgs`).
#[derive(Args, Debug, Clone)]
pub struct SourceArgs {
    /// Detect and track from images or video instead of `--dets`: an image file, a folder of
    /// images in name order (a MOTChallenge `img1/`, `seqinfo.ini` beside it naming the
    /// sequence), a sequence folder with `seqinfo.ini`, or a video file/URL (needs `ffmpeg`).
    /// Several sources are tracked one after the other.
    #[arg(long, value_name = "PATH", num_args = 1..)]
    pub source: Vec<PathBuf>,
    /// Name of the sequence of a single --source: its result is `OUT_DIR/SEQ.txt` and, with
    /// --eval, its ground truth `GT_DIR/SEQ/` (default: `seqinfo.ini`'s name, else the folder's
    /// or file's stem).
    #[arg(long, value_name = "SEQ", requires = "source")]
    pub name: Option<String>,
    /// YOLOv8-family ONNX model for `--source`.
    #[arg(long, value_name = "M.onnx", requires = "source")]
    pub model: Option<PathBuf>,
    /// Detector confidence floor (low, so that ByteTrack-style trackers see the weak boxes).
    #[arg(long, default_value_t = 0.1)]
    pub conf: f32,
    /// IoU threshold of the detector's per-class NMS.
    #[arg(long, default_value_t = 0.7)]
    pub iou: f32,
    /// Comma-separated class names or ids to track (default: all); `person` for MOT data.
    #[arg(long, value_delimiter = ',')]
    pub classes: Option<Vec<String>>,
    /// Network input size for models with a dynamic input size.
    #[arg(long, default_value_t = 640)]
    pub imgsz: u32,
    /// ONNX Runtime intra-op threads (0: ONNX Runtime's default).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Write the tracks as JSON lines here, one `{"frame":N,"tracks":[..]}` per frame.
    #[arg(long, value_name = "F.jsonl")]
    pub jsonl: Option<PathBuf>,
    /// Write annotated frames (boxes, ids, trails) here as `000001.jpg`, ...
    #[arg(long, value_name = "DIR")]
    pub save_frames: Option<PathBuf>,
    /// Write an annotated H.264 video here (needs `ffmpeg`).
    #[arg(long, value_name = "F.mp4")]
    pub save_video: Option<PathBuf>,
    /// Where the detector's letterbox and head decoding run (`--backend` is the tracker's;
    /// `--adapter` picks the Vulkan adapter for both).
    #[arg(long, value_enum, default_value_t = DetectBackend::Cpu)]
    pub detect_backend: DetectBackend,
    /// Which decoder reads JPEG frames (videos are decoded by ffmpeg).
    #[arg(long, value_enum, default_value_t = JpegArg::Libjpeg)]
    pub jpeg_decoder: JpegArg,
}

/// One decoded and letterboxed frame from the reader thread.
struct Prepared {
    img: RgbImage,
    lb: Letterbox,
    input: Vec<f32>,
    decode: Duration,
    preprocess: Duration,
}

/// Reads and preprocesses every frame of `source` into `tx`, reusing the input buffers sent
/// back on `recycle`.
fn reader_thread(
    mut reader: FrameReader,
    input_size: (u32, u32),
    gpu: Option<Arc<GpuDetect>>,
    tx: SyncSender<Result<Prepared>>,
    recycle: Receiver<Vec<f32>>,
) {
    let (iw, ih) = input_size;
    loop {
        let t0 = Instant::now();
        let img = match reader.next_frame() {
            Ok(Some(img)) => img,
            Ok(None) => return,
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        };
        let t1 = Instant::now();
        let mut input = recycle.try_recv().unwrap_or_default();
        input.resize(3 * iw as usize * ih as usize, 0.0);
        let (w, h) = img.dimensions();
        let lb = Letterbox::new(w, h, iw, ih).and_then(|lb| {
            match &gpu {
                Some(g) => g.letterbox(&lb, img.as_raw(), &mut input)?,
                None => lb.fill_chw(img.as_raw(), &mut input)?,
            }
            Ok(lb)
        });
        let item = lb.map_err(anyhow::Error::from).map(|lb| Prepared {
            img,
            lb,
            input,
            decode: t1 - t0,
            preprocess: t1.elapsed(),
        });
        if tx.send(item).is_err() {
            return;
        }
    }
}

fn detector_config(src: &SourceArgs) -> DetectConfig {
    DetectConfig {
        input_size: src.imgsz,
        conf: src.conf,
        iou: src.iou,
        classes: src.classes.as_ref().map(|c| {
            c.iter()
                .map(|s| ClassSelector::Name(s.trim().to_string()))
                .collect()
        }),
        intra_threads: src.threads,
        ..DetectConfig::default()
    }
}

/// Runs `crowdsort track --source`.
pub fn run(args: &TrackArgs) -> Result<()> {
    let src = &args.input;
    let model = src
        .model
        .as_ref()
        .context("--source needs --model M.onnx")?;
    if args.tracker.uses_embeddings() {
        bail!(
            "{} needs appearance embeddings, which --source does not compute; use sort, \
             bytetrack or ocsort, or --dets with --features-file",
            args.tracker.name()
        );
    }
    if args.features_file.is_some() || args.warps_file.is_some() || args.seqs.is_some() {
        bail!("--features-file, --warps-file and --seqs apply to --dets only");
    }
    let single = [&src.jsonl, &src.save_frames, &src.save_video];
    if src.source.len() > 1 && (single.iter().any(|o| o.is_some()) || src.name.is_some()) {
        bail!("--name, --jsonl, --save-frames and --save-video take a single --source");
    }
    // Everything that can fail is checked before the first frame: configuration, sources,
    // output folders, ground truth, ffmpeg, the model and the GPU.
    let config = crate::track::read_config(args)?;
    checks::tracker_config(args.tracker, config.as_deref(), args.config.as_deref())?;
    let mut sources: Vec<SourceInfo> = src
        .source
        .iter()
        .map(|p| frames::resolve(p))
        .collect::<Result<_>>()?;
    if let (Some(name), [info]) = (&src.name, sources.as_mut_slice()) {
        info.name = name.clone();
    }
    let names: Vec<String> = sources.iter().map(|i| i.name.clone()).collect();
    checks::writable_dir(&args.out, "--out")?;
    if let Some(dir) = &src.save_frames {
        checks::writable_dir(dir, "--save-frames")?;
    }
    if let Some(f) = &src.jsonl {
        checks::writable_file(f, "--jsonl")?;
    }
    if let Some(gt) = &args.eval {
        checks::ground_truth(gt, &names)?;
    }
    if let Some(v) = &src.save_video {
        checks::writable_file(v, "--save-video")?;
        video_out::require_ffmpeg(&format!("--save-video {}", v.display()))?;
    }
    let detector = Detector::new(model, &detector_config(src))
        .with_context(|| format!("loading detector {}", model.display()))?;
    let gpu = detect::open_gpu(src.detect_backend, args.compute.adapter.as_deref())?;
    let mut detector = detect::with_gpu(detector, gpu);
    let backend = args.compute.open()?;
    for info in &sources {
        run_sequence(args, info, config.as_deref(), &mut detector, &backend)
            .with_context(|| format!("sequence {}", info.name))?;
    }
    if let Some(gt) = &args.eval {
        let benchmark = args.benchmark.into();
        let (per_seq, combined) =
            eval_cmd::score(gt, &args.out, &names, benchmark, Split::Full, 0)?;
        eval_cmd::print_tables(&names, &per_seq, &combined);
    }
    Ok(())
}

/// Detects and tracks one sequence and writes its outputs.
fn run_sequence(
    args: &TrackArgs,
    info: &SourceInfo,
    config: Option<&str>,
    detector: &mut Detector,
    backend: &SharedBackend,
) -> Result<()> {
    let src = &args.input;
    let start = Instant::now();
    let mut tracker = trackers::build(args.tracker, config, info.frame_rate, backend)
        .context("tracker configuration")?;
    let reader = FrameReader::open(&info.list, src.jpeg_decoder.into())?;
    let (tx, rx) = sync_channel(2);
    let (recycle_tx, recycle_rx) = sync_channel(4);
    let input_size = detector.input_size();
    let gpu = detector.gpu().cloned();
    let reader = thread::spawn(move || reader_thread(reader, input_size, gpu, tx, recycle_rx));
    let annotate = src.save_frames.is_some() || src.save_video.is_some();
    let (draw_tx, draw_rx) = sync_channel::<Annotated>(4);
    let writer = annotate.then(|| {
        let (frames_dir, video) = (src.save_frames.clone(), src.save_video.clone());
        let rate = info.frame_rate;
        thread::spawn(move || writer_thread(draw_rx, frames_dir, video, rate))
    });

    let bar = frames::progress_bar(info);
    let mut times = StageTimes::default();
    let mut log = TrackLog::new(src.jsonl.is_some());
    let mut rows: Vec<MotRecord> = Vec::new();
    let (mut tlwh, mut scores) = (Vec::new(), Vec::new());
    let mut frame = 0u32;
    let mut all_scores: Vec<f32> = Vec::new();
    let mut drawing = annotate;
    for item in rx {
        let p = item?;
        frame += 1;
        times.decode += p.decode;
        times.preprocess += p.preprocess;
        let (dets, t) = detector
            .detect_prepared(&p.input, &p.lb)
            .with_context(|| format!("frame {frame}"))?;
        let _ = recycle_tx.try_send(p.input);
        times.inference += t.inference;
        times.postprocess += t.postprocess;
        let t0 = Instant::now();
        tlwh.clear();
        scores.clear();
        let keep =
            |d: &&Detection| d.w > 0.0 && d.h > 0.0 && args.min_score.is_none_or(|m| d.score >= m);
        for d in dets.iter().filter(keep) {
            tlwh.push(d.tlwh());
            scores.push(d.score);
        }
        all_scores.extend_from_slice(&scores);
        let input = FrameInput {
            frame,
            detections: Detections {
                tlwh: &tlwh,
                scores: &scores,
                embeddings: None,
                embedding_dim: 0,
            },
            warp: None,
        };
        let tracks: Vec<TrackOutput> = tracker
            .update(&input)?
            .into_iter()
            .filter(|t| t.tlwh.iter().all(|v| v.is_finite()) && t.tlwh[2] > 0.0 && t.tlwh[3] > 0.0)
            .collect();
        times.tracking += t0.elapsed();
        let t1 = Instant::now();
        rows.extend(tracks.iter().map(|t| t.record(frame)));
        log.push(frame, &tracks);
        // A failed writer stops taking frames; tracking goes on and its error is reported
        // after the results are written.
        if drawing {
            drawing = draw_tx
                .send(Annotated {
                    frame,
                    img: p.img,
                    tracks,
                })
                .is_ok();
        }
        times.writing += t1.elapsed();
        bar.inc(1);
    }
    drop(draw_tx);
    bar.finish_and_clear();
    if reader.join().is_err() {
        bail!("the frame reader thread panicked");
    }
    let drawn = writer.map(|w| {
        w.join()
            .map_err(|_| anyhow::anyhow!("the writer thread panicked"))?
    });
    if frame == 0 {
        bail!("no frames decoded");
    }
    let t = Instant::now();
    let rows = finish(rows, args)?;
    let out = args.out.join(format!("{}.txt", info.name));
    io::write_results(&out, &rows)?;
    if let Some(path) = &src.jsonl {
        log.write(path)?;
    }
    times.writing += t.elapsed();
    if let Some(spent) = drawn {
        times.writing += spent.with_context(|| {
            format!(
                "annotated output failed (the tracks are in {})",
                out.display()
            )
        })?;
    }
    eprintln!("{}", crate::track::summary(&info.name, frame, &rows, &out));
    let hint = presets::hint(args.tracker, config, args.config.as_deref(), &all_scores);
    if let Some(h) = hint {
        eprintln!("{h}");
    }
    times.print(frame, start.elapsed());
    Ok(())
}
