//! The threads of `crowdsort track --source`, so that each stage overlaps the others: a
//! reader (decode, letterbox, camera motion) and a detector (ONNX Runtime, head decoding, NMS),
//! both in [`super::threads`], and the calling thread (ReID crops and embeddings, tracking,
//! results), with a writer for annotated output.
//! Frames travel through bounded channels, so ReID of frame k runs while the detector works
//! on frame k+1 and memory stays bounded.

use std::path::Path;
use std::sync::mpsc::sync_channel;
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crowdsort::appearance::reid::ReidModel;
use crowdsort::compute::SharedBackend;
use crowdsort::compute::gpu::DeviceFrame;
use crowdsort::detect::{Detection, Detector, RgbImage};
use crowdsort::io::{self, MotRecord, TrackOutput};
use crowdsort::motion::cmc::{CameraMotion, CmcConfig, CmcMethod};
use crowdsort::trackers::{self, Detections, EmbedFilter, FrameInput, Tracker};

use super::features::FeaturesOut;
use super::replay::{Frame, Replay};
use super::threads::{detector_thread, reader_thread, skip_done};
use crate::frames::{self, FrameReader, SourceInfo};
use crate::interrupt::{Signal, Stop};
use crate::outputs::{Annotated, StageTimes, TrackLog, writer_thread};
use crate::presets;
use crate::track::{TrackArgs, finish};

/// The models and devices one `track --source` run shares across its sequences.
pub struct Models<'a> {
    /// The detector.
    pub detector: &'a mut Detector,
    /// The ReID model, for trackers that use appearance.
    pub reid: Option<&'a mut ReidModel>,
    /// The tracker's compute backend.
    pub backend: &'a SharedBackend,
    /// The camera-motion method.
    pub cmc: CmcMethod,
}

/// Embeddings of one frame: a `n x dim` matrix with a row for every detection, computed for
/// those `filter` keeps (the others stay zero, as the tracker drops them unread).
fn embed(
    reid: &mut ReidModel,
    (img, kept): (&RgbImage, Option<&DeviceFrame>),
    tlwh: &[[f32; 4]],
    scores: &[f32],
    filter: Option<EmbedFilter>,
    out: &mut Vec<f32>,
    times: &mut StageTimes,
) -> Result<()> {
    let dim = reid.dim();
    let keep: Vec<usize> = (0..tlwh.len())
        .filter(|&i| filter.is_none_or(|f| f.wants(tlwh[i], scores[i])))
        .collect();
    let boxes: Vec<[f32; 4]> = keep.iter().map(|&i| tlwh[i]).collect();
    let (w, h) = img.dimensions();
    let (emb, t) = reid.embed_frame(kept, img.as_raw(), (w, h), &boxes)?;
    times.crops += t.crop;
    if kept.is_some() && !boxes.is_empty() {
        times.kept_frames.0 += 1;
        times.kept_frames.1 += u32::from(t.frame_on_device);
    }
    times.reid += t.inference;
    out.clear();
    out.resize(tlwh.len() * dim, 0.0);
    for (row, &i) in emb.chunks_exact(dim).zip(&keep) {
        out[i * dim..(i + 1) * dim].copy_from_slice(row);
    }
    Ok(())
}

/// What a sequence's frames go to: the tracker, its results and the records of its inputs.
struct Sink {
    tracker: Box<dyn Tracker>,
    dim: usize,
    features: Option<FeaturesOut>,
    kept: Option<FeaturesOut>,
    log: TrackLog,
    rows: Vec<MotRecord>,
    all_scores: Vec<f32>,
    tracking: Duration,
}

impl Sink {
    /// Records frame `frame`'s inputs and tracks it; returns the tracks reported.
    fn track(&mut self, frame: u32, f: Frame<'_>) -> Result<Vec<TrackOutput>> {
        self.all_scores.extend_from_slice(f.scores);
        for out in [&mut self.features, &mut self.kept].into_iter().flatten() {
            out.push(frame, f.size, f.tlwh, f.scores, f.emb, f.warp)?;
        }
        let t = Instant::now();
        let input = FrameInput {
            frame,
            detections: Detections {
                tlwh: f.tlwh,
                scores: f.scores,
                embeddings: (self.dim > 0).then_some(f.emb),
                embedding_dim: self.dim,
            },
            warp: f.warp,
        };
        let tracks: Vec<TrackOutput> = self
            .tracker
            .update(&input)
            .with_context(|| format!("frame {frame}"))?
            .into_iter()
            .filter(|t| t.tlwh.iter().all(|v| v.is_finite()) && t.tlwh[2] > 0.0 && t.tlwh[3] > 0.0)
            .collect();
        self.tracking += t.elapsed();
        self.rows.extend(tracks.iter().map(|t| t.record(frame)));
        self.log.push(frame, &tracks);
        Ok(tracks)
    }
}

/// How a sequence ended.
pub enum Outcome {
    /// Every frame was tracked.
    Done,
    /// A signal stopped it after `frames` frames.
    Stopped {
        /// Frames tracked.
        frames: u32,
        /// The signal.
        signal: Signal,
    },
}

/// Where a sequence's run may stop and what it resumes from.
pub struct Resume<'a> {
    /// The stop request.
    pub stop: &'a Stop,
    /// Where the inputs of the frames done are kept when the run stops (and read back).
    pub dir: &'a Path,
    /// The frames an earlier run tracked before it stopped in this sequence.
    pub stopped_at: Option<u32>,
}

/// Detects, describes and tracks one sequence and writes its outputs; after a stop request,
/// the outputs of the frames tracked so far.
pub fn run_sequence(
    args: &TrackArgs,
    info: &SourceInfo,
    config: Option<&str>,
    models: Models<'_>,
    resume: Resume<'_>,
) -> Result<Outcome> {
    let src = &args.input;
    let start = Instant::now();
    let Models {
        detector,
        mut reid,
        backend,
        cmc,
    } = models;
    let camera = match cmc {
        CmcMethod::None => None,
        m => Some(CameraMotion::new(m, &CmcConfig::default())?),
    };
    let tracker = trackers::build(args.tracker, config, info.frame_rate, backend)
        .context("tracker configuration")?;
    let filter = tracker.appearance();
    let annotate = src.save_frames.is_some() || src.save_video.is_some();
    // Annotated output needs every frame drawn, so those runs detect again from frame 1.
    let replay = match resume.stopped_at {
        Some(k) if !annotate => Replay::load(resume.dir, &info.name, k)?,
        _ => None,
    };
    let dim = reid.as_ref().map_or(0, |r| r.dim());
    let mut sink = Sink {
        tracker,
        dim,
        features: src
            .features_out
            .as_ref()
            .map(|dir| FeaturesOut::new(dir, info, dim))
            .transpose()?,
        kept: (!annotate)
            .then(|| FeaturesOut::new(resume.dir, info, dim))
            .transpose()?,
        log: TrackLog::new(src.jsonl.is_some()),
        rows: Vec::new(),
        all_scores: Vec::new(),
        tracking: Duration::ZERO,
    };
    let bar = frames::progress_bar(info);
    let mut frame = 0u32;
    if let Some(r) = &replay {
        r.for_each(|f, inputs| {
            sink.track(f, inputs)?;
            bar.inc(1);
            Ok(())
        })?;
        frame = r.frames();
        eprintln!(
            "{}: frames 1-{frame} tracked from the kept detections; detecting from frame {}",
            info.name,
            frame + 1
        );
    }
    let mut reader = FrameReader::open(&info.list, src.jpeg_decoder.into())?;
    let mut times = StageTimes::default();
    let (mut tlwh, mut scores, mut emb) = (Vec::new(), Vec::new(), Vec::new());
    let mut stopped = None;
    // A failure on a frame (decoding, detection, ReID, tracking) ends the loop; the results of
    // the frames before it are written, then the error is returned.
    let mut failed: Option<anyhow::Error> = None;
    let drawn = thread::scope(|s| -> Result<Option<Result<Duration>>> {
        let (tx, rx) = sync_channel(2);
        let (recycle_tx, recycle_rx) = sync_channel(4);
        let (det_tx, det_rx) = sync_channel(2);
        let input_size = detector.input_size();
        let gpu = detector.gpu().cloned();
        // ReID crops run on the detector's device (`--detect-backend`) and read the frames
        // the letterbox kept there.
        let keep = gpu.is_some() && reid.is_some();
        let first = frame;
        s.spawn(move || match skip_done(&mut reader, first, camera) {
            Ok(camera) => reader_thread(reader, input_size, (gpu, keep), camera, tx, recycle_rx),
            Err(e) => {
                let _ = tx.send(Err(e));
            }
        });
        s.spawn(move || detector_thread(detector, first, rx, recycle_tx, det_tx));
        let (draw_tx, draw_rx) = sync_channel::<Annotated>(4);
        let writer = annotate.then(|| {
            let (frames_dir, video) = (src.save_frames.clone(), src.save_video.clone());
            let rate = info.frame_rate;
            s.spawn(move || writer_thread(draw_rx, frames_dir, video, rate))
        });
        let mut drawing = annotate;
        for item in det_rx {
            let d = match item {
                Ok(d) => d,
                Err(e) => {
                    failed = Some(e.context(format!("frame {}", frame + 1)));
                    break;
                }
            };
            frame += 1;
            times.add(&d.times);
            tlwh.clear();
            scores.clear();
            let keep = |d: &&Detection| {
                d.w > 0.0 && d.h > 0.0 && args.min_score.is_none_or(|m| d.score >= m)
            };
            for det in d.dets.iter().filter(keep) {
                tlwh.push(det.tlwh());
                scores.push(det.score);
            }
            if let Some(r) = reid.as_deref_mut()
                && let Err(e) = embed(
                    r,
                    (&d.img, d.kept.as_ref()),
                    &tlwh,
                    &scores,
                    filter,
                    &mut emb,
                    &mut times,
                )
            {
                failed = Some(e.context(format!("frame {frame}: ReID")));
                frame -= 1;
                break;
            }
            let inputs = Frame {
                size: d.img.dimensions(),
                tlwh: &tlwh,
                scores: &scores,
                emb: &emb,
                warp: d.warp,
            };
            let tracks = match sink.track(frame, inputs) {
                Ok(t) => t,
                Err(e) => {
                    failed = Some(e.context(format!("frame {frame}: tracking")));
                    frame -= 1;
                    break;
                }
            };
            // A failed writer stops taking frames; tracking goes on and its error is
            // reported after the results are written.
            let t = Instant::now();
            if drawing {
                let img = d.img;
                drawing = draw_tx.send(Annotated { frame, img, tracks }).is_ok();
            }
            times.writing += t.elapsed();
            bar.inc(1);
            let last = info.frames.is_some_and(|n| u64::from(frame) >= n);
            if let Some(signal) = resume.stop.signal().filter(|_| !last) {
                // Dropping the receiver ends the detector and reader threads.
                stopped = Some(signal);
                break;
            }
        }
        drop(draw_tx);
        bar.finish_and_clear();
        writer
            .map(|w| {
                w.join()
                    .map_err(|_| anyhow::anyhow!("the writer thread panicked"))
            })
            .transpose()
    })?;
    if frame == 0 {
        return Err(failed.unwrap_or_else(|| anyhow::anyhow!("no frames decoded")));
    }
    times.tracking = sink.tracking;
    let t = Instant::now();
    let rows = finish(std::mem::take(&mut sink.rows), args)?;
    let out = args.out.join(format!("{}.txt", info.name));
    io::write_results(&out, &rows)?;
    if let Some(path) = &src.jsonl {
        sink.log.write(path)?;
    }
    if let Some(f) = sink.features {
        let dir = f.finish()?;
        eprintln!(
            "{}: detections and embeddings -> {}",
            info.name,
            dir.display()
        );
    }
    if let (Some(kept), Some(_)) = (sink.kept, stopped) {
        kept.finish()?;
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
    if let Some(e) = failed {
        return Err(e.context(format!(
            "stopped after frame {frame}; the results of frames 1-{frame} are in {}",
            out.display()
        )));
    }
    if let Some(signal) = stopped {
        return Ok(Outcome::Stopped {
            frames: frame,
            signal,
        });
    }
    eprintln!("{}", crate::track::summary(&info.name, frame, &rows, &out));
    let hint = presets::hint(
        args.tracker,
        config,
        args.config.as_deref(),
        &sink.all_scores,
    );
    if let Some(h) = hint {
        eprintln!("{h}");
    }
    times.print(frame, start.elapsed());
    Ok(Outcome::Done)
}
