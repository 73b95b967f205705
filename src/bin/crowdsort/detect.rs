//! `crowdsort detect`: runs a YOLO ONNX detector (Ultralytics YOLOv8 pre- and post-processing,
//! see `crowdsort::detect`) over an image, a folder of images or a video, prints a summary
//! (boxes per class; every box of a single image) on stdout, writes the boxes as JSON and
//! optionally annotated images (boxes, labels and scores), and prints per-stage timings.

use std::io::Cursor;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use crowdsort::compute::GpuOptions;
use crowdsort::detect::GpuDetect;
use crowdsort::detect::draw::{draw_detections, line_width};
use crowdsort::detect::{ClassSelector, DetectConfig, Detection, Detector};
use crowdsort::io::JpegDecoder;
use serde::Serialize;

use crate::checks;
use crate::frames::{self, FrameList, FrameReader};

/// Where the pre- and post-processing run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The CPU reference implementation.
    Cpu,
    /// WGSL compute kernels on a Vulkan adapter (`CROWDSORT_ADAPTER` picks one by name); an
    /// error without one.
    Gpu,
    /// The GPU when a Vulkan adapter opens, else the CPU.
    Auto,
}

/// Opens the GPU pre/post-processing that `backend` asks for on the adapter whose name
/// contains `adapter` (default: `$CROWDSORT_ADAPTER`, else the best one), saying on stderr
/// where it runs.
pub fn open_gpu(backend: Backend, adapter: Option<&str>) -> Result<Option<Arc<GpuDetect>>> {
    if backend == Backend::Cpu {
        eprintln!("detect pre/post-processing: CPU");
        return Ok(None);
    }
    let opts = GpuOptions {
        adapter_name: adapter.map(str::to_string),
        ..GpuOptions::default()
    };
    match GpuDetect::new(&opts) {
        Ok(g) => {
            let info = g.adapter_info();
            eprintln!(
                "detect pre/post-processing: GPU ({}, {:?})",
                info.name, info.backend
            );
            Ok(Some(Arc::new(g)))
        }
        Err(e) if backend == Backend::Auto => {
            eprintln!("detect pre/post-processing: CPU (GPU unavailable: {e})");
            Ok(None)
        }
        Err(e) => Err(e).context("--backend gpu"),
    }
}

/// The JPEG decoder (`--jpeg-decoder`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum JpegArg {
    /// libjpeg-turbo, bit-exact with OpenCV/Pillow and so with Ultralytics' scores.
    Libjpeg,
    /// The `image` crate's pure-Rust zune-jpeg (up to a few grey levels off libjpeg).
    Image,
}

impl From<JpegArg> for JpegDecoder {
    fn from(arg: JpegArg) -> Self {
        match arg {
            JpegArg::Libjpeg => JpegDecoder::Libjpeg,
            JpegArg::Image => JpegDecoder::Image,
        }
    }
}

/// `detector` with the GPU pre/post-processing `gpu`, if any.
pub fn with_gpu(detector: Detector, gpu: Option<Arc<GpuDetect>>) -> Detector {
    match gpu {
        Some(g) => detector.with_gpu(g),
        None => detector,
    }
}

/// Arguments of `crowdsort detect`.
#[derive(Args, Debug)]
pub struct DetectArgs {
    /// An image file, a folder of .jpg/.png images processed in name order (e.g. a
    /// MOTChallenge `img1/`), or a video file/URL (decoded by `ffmpeg`).
    #[arg(long, value_name = "PATH")]
    pub source: PathBuf,
    /// YOLOv8-family ONNX model (input `images` [1,3,H,W], output [1,4+C,N]).
    #[arg(long, value_name = "M.onnx")]
    pub model: PathBuf,
    /// Confidence threshold (keep boxes scoring above it).
    #[arg(long, default_value_t = 0.25)]
    pub conf: f32,
    /// IoU threshold of the per-class NMS.
    #[arg(long, default_value_t = 0.7)]
    pub iou: f32,
    /// Comma-separated class names or ids to keep (default: all), e.g. `person,car`.
    #[arg(long, value_delimiter = ',')]
    pub classes: Option<Vec<String>>,
    /// Maximum detections per image.
    #[arg(long, default_value_t = 300)]
    pub max_det: usize,
    /// Network input size for models with a dynamic input size.
    #[arg(long, default_value_t = 640)]
    pub imgsz: u32,
    /// ONNX Runtime intra-op threads (0: ONNX Runtime's default).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Where pre- and post-processing run (default cpu: faster than a software Vulkan device).
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub backend: Backend,
    /// Case-insensitive substring of the Vulkan adapter's name for `--backend gpu|auto`
    /// (e.g. llvmpipe); default: `$CROWDSORT_ADAPTER`, else the best device type.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Which decoder reads JPEG frames.
    #[arg(long, value_enum, default_value_t = JpegArg::Libjpeg)]
    pub jpeg_decoder: JpegArg,
    /// Write `[{"frame": 1, "boxes": [{"x", "y", "w", "h", "score", "class", "label"}]}]` here.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Write annotated copies of the images here (box outlines in one colour per class with
    /// class name and score; line width and text scaled with the image).
    #[arg(long, value_name = "DIR")]
    pub save: Option<PathBuf>,
}

#[derive(Serialize)]
struct JsonBox<'a> {
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    score: f32,
    class: usize,
    label: &'a str,
}

#[derive(Serialize)]
struct JsonFrame<'a> {
    frame: usize,
    boxes: Vec<JsonBox<'a>>,
}

/// Accumulated time per stage over all frames.
#[derive(Default)]
struct Timings {
    decode: Duration,
    preprocess: Duration,
    inference: Duration,
    postprocess: Duration,
}

impl Timings {
    fn print(&self, frames: usize) {
        let stages = [
            ("decode", self.decode),
            ("preprocess", self.preprocess),
            ("inference", self.inference),
            ("postprocess", self.postprocess),
        ];
        let total: f64 = stages.iter().map(|(_, d)| d.as_secs_f64()).sum();
        eprintln!("per-stage time (mean over {frames} frames):");
        for (name, d) in stages {
            let ms = d.as_secs_f64() * 1e3 / frames.max(1) as f64;
            let share = if total > 0.0 {
                100.0 * d.as_secs_f64() / total
            } else {
                0.0
            };
            eprintln!("  {name:<12} {ms:9.2} ms/frame  {share:5.1}%");
        }
    }
}

/// Runs `crowdsort detect`.
pub fn run(args: &DetectArgs) -> Result<()> {
    // Cheap checks first: the source, the output paths; then the model and the GPU.
    let info = frames::resolve(&args.source)?;
    if let Some(dir) = &args.save {
        checks::writable_dir(dir, "--save")?;
    }
    if let Some(path) = &args.json {
        checks::writable_file(path, "--json")?;
    }
    let config = DetectConfig {
        input_size: args.imgsz,
        conf: args.conf,
        iou: args.iou,
        classes: args.classes.as_ref().map(|c| {
            c.iter()
                .map(|s| ClassSelector::Name(s.trim().to_string()))
                .collect()
        }),
        max_det: args.max_det,
        intra_threads: args.threads,
        ..DetectConfig::default()
    };
    let detector = Detector::new(&args.model, &config)?;
    let gpu = open_gpu(args.backend, args.adapter.as_deref())?;
    let mut detector = with_gpu(detector, gpu);
    let files = match &info.list {
        FrameList::Images(files) => Some(files.clone()),
        FrameList::Video { .. } => None,
    };
    let mut reader = FrameReader::open(&info.list, args.jpeg_decoder.into())?;
    let names = detector.names().to_vec();
    let bar = frames::progress_bar(&info);

    let mut timings = Timings::default();
    let mut frames = Vec::new();
    loop {
        let t = Instant::now();
        let Some(mut img) = reader.next_frame()? else {
            break;
        };
        timings.decode += t.elapsed();
        let i = frames.len();
        // Images keep their file name; video frames are numbered from 000001.jpg.
        let file = files.as_ref().map_or_else(
            || PathBuf::from(format!("{:06}.jpg", i + 1)),
            |f| f[i].clone(),
        );
        let (w, h) = img.dimensions();
        let (dets, times) = detector
            .detect_timed(img.as_raw(), w, h)
            .with_context(|| format!("detecting in {}", file.display()))?;
        timings.preprocess += times.preprocess;
        timings.inference += times.inference;
        timings.postprocess += times.postprocess;
        if let Some(dir) = &args.save {
            save_annotated(&mut img, &dets, &names, dir, &file)?;
        }
        frames.push(JsonFrame {
            frame: i + 1,
            boxes: dets.iter().map(|d| json_box(d, &names)).collect(),
        });
        bar.inc(1);
    }
    bar.finish_and_clear();

    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&frames)?;
        crowdsort::io::write_atomic(path, text.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &args.save {
        eprintln!(
            "wrote {} annotated frame(s) to {}",
            frames.len(),
            dir.display()
        );
    }
    print!("{}", summary(&frames));
    timings.print(frames.len());
    Ok(())
}

/// The stdout summary: frames and boxes, boxes per class, and every box of a single frame.
fn summary(frames: &[JsonFrame<'_>]) -> String {
    let boxes: Vec<&JsonBox<'_>> = frames.iter().flat_map(|f| &f.boxes).collect();
    let mut s = format!(
        "{} frame(s), {} boxes ({:.2} per frame)\n",
        frames.len(),
        boxes.len(),
        boxes.len() as f64 / frames.len().max(1) as f64
    );
    let mut classes: Vec<(usize, &str, usize)> = Vec::new();
    for b in &boxes {
        match classes.iter_mut().find(|c| c.0 == b.class) {
            Some(c) => c.2 += 1,
            None => classes.push((b.class, b.label, 1)),
        }
    }
    classes.sort_by_key(|c| (std::cmp::Reverse(c.2), c.0));
    if !classes.is_empty() {
        let per: Vec<String> = classes
            .iter()
            .map(|(id, label, n)| match label {
                &"" => format!("class {id}: {n}"),
                l => format!("{l}: {n}"),
            })
            .collect();
        s += &format!("per class: {}\n", per.join(", "));
    }
    if let [one] = frames {
        for b in &one.boxes {
            s += &format!(
                "  {:<14} {:.3}  x {:.1} y {:.1} w {:.1} h {:.1}\n",
                b.label, b.score, b.x, b.y, b.w, b.h
            );
        }
    }
    s
}

fn json_box<'a>(d: &Detection, names: &'a [String]) -> JsonBox<'a> {
    JsonBox {
        x: d.x,
        y: d.y,
        w: d.w,
        h: d.h,
        score: d.score,
        class: d.class,
        label: names.get(d.class).map_or("", String::as_str),
    }
}

/// Draws `dets` on `img` and writes it to `dir` under the source's file name (atomically, in
/// the source's format).
fn save_annotated(
    img: &mut image::RgbImage,
    dets: &[Detection],
    names: &[String],
    dir: &std::path::Path,
    source: &std::path::Path,
) -> Result<()> {
    let (w, h) = img.dimensions();
    draw_detections(img, dets, names, line_width(w, h));
    let name = source
        .file_name()
        .context("image path without a file name")?;
    let out = dir.join(name);
    let format = image::ImageFormat::from_path(&out)
        .with_context(|| format!("unknown image format for {}", out.display()))?;
    let mut bytes = Cursor::new(Vec::new());
    img.write_to(&mut bytes, format)
        .with_context(|| format!("encoding {}", out.display()))?;
    crowdsort::io::write_atomic(&out, bytes.get_ref())?;
    Ok(())
}
