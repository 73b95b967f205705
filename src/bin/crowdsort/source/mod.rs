//! `crowdsort track --source`: detection, appearance and tracking from images or video in one
//! pass: YOLOv8 detection (`crowdsort::detect`, letterbox and head decoding on the GPU with
//! `--detect-backend gpu|auto`), ReID embeddings for the trackers that use appearance
//! (`crowdsort::appearance::reid`, crops on the same device), then the tracker; tracks are
//! written as MOTChallenge results like `track --dets`. The threads are in [`pipeline`] and
//! [`threads`], the replayable inputs of `--features-out` in [`features`], the frames kept for
//! `--resume` in [`replay`].

mod features;
mod pipeline;
mod replay;
mod threads;

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::appearance::reid::{GpuCrops, ReidConfig, ReidModel};
use crowdsort::detect::GpuDetect;
use crowdsort::detect::{ClassSelector, DetectConfig, Detector};
use crowdsort::eval::Split;
use crowdsort::motion::cmc::CmcMethod;

use crate::detect::{self, Backend as DetectBackend, JpegArg};
use crate::eval as eval_cmd;
use crate::frames::{self, SourceInfo};
use crate::interrupt::Stop;
use crate::resume::Progress;
use crate::track::TrackArgs;
use crate::{checks, video_out};
use pipeline::{Models, Outcome, Resume};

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
    /// Person re-identification ONNX model (one `[B, 3, H, W]` input, one `[B, D]` output,
    /// e.g. OSNet) for the trackers that use appearance (deepsort, strongsort). Crops run
    /// where --detect-backend says.
    #[arg(long, value_name = "R.onnx", requires = "source")]
    pub reid: Option<PathBuf>,
    /// Most crops per ReID inference run (models with a dynamic batch).
    #[arg(long, value_name = "N", default_value_t = 32)]
    pub reid_batch: usize,
    /// Also write what the tracker was given, `DIR/<SEQ>/{det.txt, osnet.npy, ecc.json,
    /// seqinfo.ini}` (embeddings and warps when the run has them), so that `track --dets DIR
    /// --det-file det.txt --features-file osnet.npy --warps-file ecc.json` replays the run
    /// without the models or frames.
    #[arg(long, value_name = "DIR", requires = "source")]
    pub features_out: Option<PathBuf>,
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
    match (&src.reid, args.tracker.uses_embeddings()) {
        (None, true) => bail!(
            "{} needs appearance embeddings: pass a ReID model with --reid (e.g. \
             osnet_x0_25_msmt17.onnx), or use sort, bytetrack or ocsort",
            args.tracker.name()
        ),
        (Some(_), false) => bail!(
            "{} does not use appearance, so --reid would be ignored: drop --reid, or use \
             deepsort or strongsort",
            args.tracker.name()
        ),
        _ => {}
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
    // StrongSORT's paper setting: ECC from the frames (and for trackers configured with cmc).
    let cmc = crate::track::cmc_method(args, config.as_deref(), CmcMethod::Ecc)?;
    let mut sources: Vec<SourceInfo> = src
        .source
        .iter()
        .map(|p| frames::resolve(p))
        .collect::<Result<_>>()?;
    if let (Some(name), [info]) = (&src.name, sources.as_mut_slice()) {
        info.name = name.clone();
    }
    let names: Vec<String> = sources.iter().map(|i| i.name.clone()).collect();
    for (name, path) in names.iter().zip(&src.source) {
        crowdsort::io::names::check_plain_name(name, "sequence name")
            .with_context(|| format!("--source {} (name it with --name)", path.display()))?;
    }
    checks::writable_dir(&args.out, "--out")?;
    if let Some(dir) = &src.save_frames {
        checks::writable_dir(dir, "--save-frames")?;
    }
    if let Some(dir) = &src.features_out {
        checks::writable_dir(dir, "--features-out")?;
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
    let crops_gpu = gpu.as_deref().map(open_crops).transpose()?;
    let mut detector = detect::with_gpu(detector, gpu);
    let mut reid = src
        .reid
        .as_ref()
        .map(|path| {
            let config = ReidConfig {
                max_batch: src.reid_batch,
                intra_threads: src.threads,
                ..ReidConfig::default()
            };
            let model = ReidModel::new(path, &config)
                .with_context(|| format!("loading ReID model {}", path.display()))?;
            Ok::<_, anyhow::Error>(match &crops_gpu {
                Some(g) => model.with_gpu(g.clone()),
                None => model,
            })
        })
        .transpose()?;
    let backend = args.compute.open()?;
    let mut progress = Progress::start(args, sources.len())?;
    progress.report_kept(&names);
    let stop = Stop::install()?;
    let todo: Vec<&SourceInfo> = sources
        .iter()
        .filter(|i| !progress.is_complete(&i.name))
        .collect();
    for info in todo {
        let models = Models {
            detector: &mut detector,
            reid: reid.as_mut(),
            backend: &backend,
            cmc,
        };
        let dir = progress.partial_dir();
        let resume = Resume {
            stop: &stop,
            dir: &dir,
            stopped_at: progress.stopped_at(&info.name),
        };
        match pipeline::run_sequence(args, info, config.as_deref(), models, resume)
            .with_context(|| format!("sequence {}", info.name))?
        {
            Outcome::Done => progress.complete(&info.name)?,
            Outcome::Stopped { frames, signal } => {
                return Err(progress.stop(&info.name, frames, info.frames, signal)?);
            }
        }
    }
    progress.finish();
    if let Some(gt) = &args.eval {
        let benchmark = args.benchmark.into();
        let (per_seq, combined) =
            eval_cmd::score(gt, &args.out, &names, benchmark, Split::Full, 0)?;
        eval_cmd::print_tables(&names, &per_seq, &combined);
    }
    Ok(())
}

/// The GPU of the ReID crops: the detector's device, reading the frames its letterbox kept.
fn open_crops(gpu: &GpuDetect) -> Result<Arc<GpuCrops>> {
    Ok(Arc::new(
        GpuCrops::on_device_of(gpu).context("ReID crops on the GPU (--detect-backend)")?,
    ))
}
