//! The reader and detector threads of `crowdsort track --source` ([`super::pipeline`] runs
//! them): the reader decodes, letterboxes and measures camera motion, the detector runs ONNX
//! Runtime, head decoding and NMS; frames travel through bounded channels.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use crowdsort::compute::gpu::DeviceFrame;
use crowdsort::detect::{Detection, Detector, GpuDetect, Letterbox, RgbImage};
use crowdsort::io::warps::Warp;
use crowdsort::motion::cmc::CameraMotion;

use crate::frames::FrameReader;
use crate::outputs::StageTimes;

/// One decoded and letterboxed frame from the reader thread.
pub struct Prepared {
    img: RgbImage,
    lb: Letterbox,
    input: Vec<f32>,
    /// The frame as the GPU letterbox kept it on the device, for the ReID crops.
    kept: Option<DeviceFrame>,
    warp: Option<Warp>,
    decode: Duration,
    preprocess: Duration,
    cmc: Duration,
}

/// One frame with its detections, from the detector thread.
pub struct Detected {
    /// The decoded frame.
    pub img: RgbImage,
    /// The frame on the device, when the GPU letterbox kept it there for the ReID crops.
    pub kept: Option<DeviceFrame>,
    /// Its detections.
    pub dets: Vec<Detection>,
    /// The camera warp from the previous frame.
    pub warp: Option<Warp>,
    /// Time spent on it per stage.
    pub times: StageTimes,
}

/// Reads and preprocesses every frame of `source` into `tx` (letterbox, and the camera motion
/// from the previous frame when `cmc` is given), reusing the input buffers sent back on
/// `recycle`. With `gpu` the letterbox runs there, and with `keep` it keeps each frame on the
/// device for the ReID crops.
pub fn reader_thread(
    mut reader: FrameReader,
    input_size: (u32, u32),
    (gpu, keep): (Option<Arc<GpuDetect>>, bool),
    mut cmc: Option<CameraMotion>,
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
        let mut kept = None;
        let lb = Letterbox::new(w, h, iw, ih).and_then(|lb| {
            match &gpu {
                Some(g) if keep => kept = Some(g.letterbox_kept(&lb, img.as_raw(), &mut input)?),
                Some(g) => g.letterbox(&lb, img.as_raw(), &mut input)?,
                None => lb.fill_chw(img.as_raw(), &mut input)?,
            }
            Ok(lb)
        });
        let t2 = Instant::now();
        let warp = match &mut cmc {
            Some(c) => c.push(img.as_raw(), w, h).map_err(anyhow::Error::from),
            None => Ok(None),
        };
        let item = lb
            .map_err(anyhow::Error::from)
            .and_then(|lb| Ok((lb, warp?)))
            .map(|(lb, warp)| Prepared {
                img,
                lb,
                input,
                kept,
                warp,
                decode: t1 - t0,
                preprocess: t2 - t1,
                cmc: if cmc.is_some() {
                    t2.elapsed()
                } else {
                    Duration::ZERO
                },
            });
        if tx.send(item).is_err() {
            return;
        }
    }
}

/// Passes over the `done` frames a resumed run has tracked already; the camera motion, when
/// there is one, sees the last of them, against which the next frame's motion is measured.
pub fn skip_done(
    reader: &mut FrameReader,
    done: u32,
    camera: Option<CameraMotion>,
) -> Result<Option<CameraMotion>> {
    match camera {
        Some(mut camera) if done > 0 => {
            reader.skip(done as usize - 1)?;
            if let Some(img) = reader.next_frame()? {
                let (w, h) = img.dimensions();
                camera.push(img.as_raw(), w, h)?;
            }
            Ok(Some(camera))
        }
        camera => {
            reader.skip(done as usize)?;
            Ok(camera)
        }
    }
}

/// Runs the detector on every prepared frame of `rx` (frames `first + 1, ..`) into `tx`,
/// sending the input buffers back on `recycle`. Stops at the first error (sent on) or when
/// the receiver is gone.
pub fn detector_thread(
    detector: &mut Detector,
    first: u32,
    rx: Receiver<Result<Prepared>>,
    recycle: SyncSender<Vec<f32>>,
    tx: SyncSender<Result<Detected>>,
) {
    for (k, item) in rx.into_iter().enumerate() {
        let result = item.and_then(|p| {
            let (dets, t) = detector
                .detect_prepared(&p.input, &p.lb)
                .with_context(|| format!("frame {}", first as usize + k + 1))?;
            let _ = recycle.try_send(p.input);
            let times = StageTimes {
                decode: p.decode,
                preprocess: p.preprocess,
                cmc: p.cmc,
                inference: t.inference,
                postprocess: t.postprocess,
                ..StageTimes::default()
            };
            Ok(Detected {
                img: p.img,
                kept: p.kept,
                dets,
                warp: p.warp,
                times,
            })
        });
        let failed = result.is_err();
        if tx.send(result).is_err() || failed {
            return;
        }
    }
}
