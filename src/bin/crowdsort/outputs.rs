//! Outputs of `crowdsort track --source` besides the MOTChallenge results: the JSON-lines
//! track log, the annotation writer thread (frames as JPEG and/or an `ffmpeg` video, drawn by
//! `crowdsort::detect::annotate`) and the per-stage timing report.

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crowdsort::detect::RgbImage;
use crowdsort::detect::annotate::TrackPainter;
use crowdsort::trackers::TrackOutput;
use serde::Serialize;

use crate::video_out::VideoWriter;

/// Centres kept per track for the drawn trails.
const TRAIL_LEN: usize = 30;

/// A frame and its tracks, sent to the writer thread.
pub struct Annotated {
    /// 1-based frame number.
    pub frame: u32,
    /// The decoded frame.
    pub img: RgbImage,
    /// The tracks reported for it.
    pub tracks: Vec<TrackOutput>,
}

/// Accumulated wall time per stage over a sequence.
#[derive(Default)]
pub struct StageTimes {
    /// Image decoding (reader thread).
    pub decode: Duration,
    /// Letterbox to the input tensor (reader thread).
    pub preprocess: Duration,
    /// ONNX Runtime.
    pub inference: Duration,
    /// Head decoding and NMS.
    pub postprocess: Duration,
    /// ReID crops into the batch tensor.
    pub crops: Duration,
    /// ReID inference and normalisation.
    pub reid: Duration,
    /// Camera-motion estimation.
    pub cmc: Duration,
    /// The tracker's update.
    pub tracking: Duration,
    /// Results, JSON lines, drawing and encoding (partly on the writer thread).
    pub writing: Duration,
    /// Frames whose ReID crops ran on the GPU from a frame the letterbox kept there, and how
    /// many of them read it on the device (the others uploaded it again).
    pub kept_frames: (u32, u32),
}

impl StageTimes {
    /// Adds the times of `other` to these.
    pub fn add(&mut self, other: &StageTimes) {
        self.decode += other.decode;
        self.preprocess += other.preprocess;
        self.inference += other.inference;
        self.postprocess += other.postprocess;
        self.crops += other.crops;
        self.reid += other.reid;
        self.cmc += other.cmc;
        self.tracking += other.tracking;
        self.writing += other.writing;
        self.kept_frames.0 += other.kept_frames.0;
        self.kept_frames.1 += other.kept_frames.1;
    }

    /// Prints mean ms/frame and share per stage (the ReID and camera-motion stages only when
    /// they ran), then the end-to-end rate against the model-bound rate
    /// `1000 / (detector inference ms + ReID ms)`.
    pub fn print(&self, frames: u32, wall: Duration) {
        let stages = [
            ("decode", self.decode, true),
            ("letterbox", self.preprocess, true),
            ("detect", self.inference, true),
            ("postprocess", self.postprocess, true),
            ("cmc", self.cmc, !self.cmc.is_zero()),
            ("reid crops", self.crops, !self.crops.is_zero()),
            ("reid", self.reid, !self.reid.is_zero()),
            ("track", self.tracking, true),
            ("write", self.writing, true),
        ];
        let n = f64::from(frames.max(1));
        let total: f64 = stages.iter().map(|(_, d, _)| d.as_secs_f64()).sum();
        eprintln!("per-stage time (mean over {frames} frames; stages overlap across threads):");
        for (name, d, shown) in stages {
            if !shown {
                continue;
            }
            let share = if total > 0.0 {
                100.0 * d.as_secs_f64() / total
            } else {
                0.0
            };
            eprintln!(
                "  {name:<12} {:9.2} ms/frame  {share:5.1}%",
                d.as_secs_f64() * 1e3 / n
            );
        }
        let (kept, read) = self.kept_frames;
        if kept > 0 {
            eprintln!(
                "reid crops: {read} of {kept} frames read on the device (the letterbox's upload)"
            );
        }
        let fps = n / wall.as_secs_f64().max(1e-9);
        let model_ms = (self.inference + self.reid).as_secs_f64() * 1e3 / n;
        let bound = 1000.0 / model_ms.max(1e-9);
        let what = if self.reid.is_zero() {
            "the inference bound"
        } else {
            "the model bound (detect + ReID)"
        };
        eprintln!(
            "end to end: {fps:.2} FPS ({:.1}% of {what} {bound:.2} FPS)",
            100.0 * fps / bound
        );
    }
}

#[derive(Serialize)]
struct JsonTrack {
    id: u64,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    score: f32,
}

#[derive(Serialize)]
struct JsonFrame {
    frame: u32,
    tracks: Vec<JsonTrack>,
}

/// The `--jsonl` log: one JSON object per frame, kept in memory and written atomically.
pub struct TrackLog {
    text: Option<String>,
}

impl TrackLog {
    /// A log that records frames when `enabled`.
    pub fn new(enabled: bool) -> Self {
        Self {
            text: enabled.then(String::new),
        }
    }

    /// Appends the line of `frame`.
    pub fn push(&mut self, frame: u32, tracks: &[TrackOutput]) {
        let Some(text) = &mut self.text else {
            return;
        };
        let line = JsonFrame {
            frame,
            tracks: tracks
                .iter()
                .map(|t| JsonTrack {
                    id: t.id,
                    x: t.tlwh[0],
                    y: t.tlwh[1],
                    w: t.tlwh[2],
                    h: t.tlwh[3],
                    score: t.score,
                })
                .collect(),
        };
        // Serialising plain numbers and vectors cannot fail.
        if let Ok(s) = serde_json::to_string(&line) {
            text.push_str(&s);
            text.push('\n');
        }
    }

    /// Writes the log to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = self.text.as_deref().unwrap_or_default();
        crowdsort::io::write_atomic(path, text.as_bytes())?;
        Ok(())
    }
}

/// Draws every received frame and writes it to `frames_dir` (`%06d.jpg`) and/or into an
/// `ffmpeg` video at `video`; returns the time spent.
pub fn writer_thread(
    rx: Receiver<Annotated>,
    frames_dir: Option<PathBuf>,
    video: Option<PathBuf>,
    frame_rate: f64,
) -> Result<Duration> {
    let mut spent = Duration::ZERO;
    if let Some(dir) = &frames_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut painter = TrackPainter::new(TRAIL_LEN);
    let mut encoder: Option<VideoWriter> = None;
    for mut a in rx {
        let t = Instant::now();
        painter.draw(&mut a.img, a.frame, &a.tracks);
        if let Some(dir) = &frames_dir {
            let out = dir.join(format!("{:06}.jpg", a.frame));
            let mut bytes = Cursor::new(Vec::new());
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
                .encode_image(&a.img)
                .with_context(|| format!("encoding {}", out.display()))?;
            crowdsort::io::write_atomic(&out, bytes.get_ref())?;
        }
        if let Some(path) = &video
            && encoder.is_none()
        {
            let (w, h) = a.img.dimensions();
            encoder = Some(VideoWriter::start(path, w, h, frame_rate)?);
        }
        if let Some(enc) = &mut encoder {
            enc.write(&a.img)?;
        }
        spent += t.elapsed();
    }
    if let Some(enc) = encoder {
        let t = Instant::now();
        enc.finish()?;
        spent += t.elapsed();
    }
    Ok(spent)
}
