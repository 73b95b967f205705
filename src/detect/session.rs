//! YOLOv8-family detector on ONNX Runtime (`ort`): model checks, letterbox, inference and
//! post-processing, following Ultralytics YOLOv8's ONNX predictor.
//!
//! Accepted models have one `images` input, f32 `[1, 3, H, W]` (batch and size may be
//! dynamic; a fixed size is used as is, a dynamic one takes `input_size` from the config), and
//! a first output f32 `[1, 4 + C, N]` with a fixed `4 + C > 4`: the YOLOv8/YOLO11/YOLOv5u
//! detection head. Anything else is an [`Error::Model`] naming the tensor.
//!
//! With [`Detector::with_gpu`], the letterbox and the head decoding run as WGSL kernels
//! ([`GpuDetect`], bit exact with the CPU path); NMS stays on the host.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{Outlet, TensorElementType, TensorRef};

use super::config::{DetectConfig, GraphOptimization, class_names};
use super::decode::{Detection, HeadShape, NmsParams, postprocess};
use super::gpu::GpuDetect;
use super::letterbox::Letterbox;
use super::ortlib;
use crate::{Error, Result};

/// Name of the image input of Ultralytics exports.
pub const INPUT_NAME: &str = "images";

/// Wall-clock time of each stage of one [`Detector::detect_timed`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Letterbox and conversion to the CHW f32 input.
    pub preprocess: Duration,
    /// The ONNX Runtime run, output extraction included.
    pub inference: Duration,
    /// Decode, NMS and mapping back to image pixels.
    pub postprocess: Duration,
}

/// A loaded YOLO detector.
pub struct Detector {
    session: Session,
    output_name: String,
    input_w: u32,
    input_h: u32,
    num_classes: usize,
    names: Vec<String>,
    class_mask: Option<Vec<bool>>,
    params: NmsParams,
    input: Vec<f32>,
    gpu: Option<Arc<GpuDetect>>,
}

pub(crate) fn model_err(tensor: &str, msg: impl Into<String>) -> Error {
    Error::Model {
        tensor: tensor.into(),
        msg: msg.into(),
    }
}

pub(crate) fn runtime_err(what: &str) -> impl Fn(String) -> Error + '_ {
    move |e| Error::Runtime(format!("{what}: {e}"))
}

/// The f32 tensor shape of `outlet`, or an error naming it.
pub(crate) fn f32_shape(outlet: &Outlet, role: &str) -> Result<Vec<i64>> {
    let dtype = outlet.dtype();
    match (dtype.tensor_type(), dtype.tensor_shape()) {
        (Some(TensorElementType::Float32), Some(shape)) => Ok(shape.to_vec()),
        _ => Err(model_err(
            outlet.name(),
            format!("{role} must be an f32 tensor, found {dtype}"),
        )),
    }
}

/// Network input size `(W, H)` from the input's shape `[1, 3, H, W]`.
fn check_input(outlet: &Outlet, config: &DetectConfig) -> Result<(u32, u32)> {
    if outlet.name() != INPUT_NAME {
        return Err(model_err(
            outlet.name(),
            format!("the image input must be named '{INPUT_NAME}'"),
        ));
    }
    let shape = f32_shape(outlet, "the image input")?;
    let bad = || {
        model_err(
            INPUT_NAME,
            format!("expected shape [1, 3, H, W] (-1 for dynamic), found {shape:?}"),
        )
    };
    let [batch, channels, h, w] = shape[..] else {
        return Err(bad());
    };
    if !matches!(batch, 1 | -1) || channels != 3 {
        return Err(bad());
    }
    let dim = |d: i64| match d {
        -1 => Ok(config.input_size),
        1..=8192 => Ok(d as u32),
        _ => Err(bad()),
    };
    Ok((dim(w)?, dim(h)?))
}

/// Number of classes from the output's shape `[1, 4 + C, N]` ([`HeadShape::classes_of`]).
fn check_output(outlet: &Outlet) -> Result<usize> {
    HeadShape::classes_of(&f32_shape(outlet, "the detection output")?, outlet.name())
}

impl Detector {
    /// Loads the ONNX model at `model` (ONNX Runtime from [`ortlib::environment`]) and checks
    /// its interface and the config.
    pub fn new(model: &Path, config: &DetectConfig) -> Result<Self> {
        config.validate()?;
        if !model.is_file() {
            return Err(Error::Io {
                path: model.to_path_buf(),
                cause: std::io::Error::new(std::io::ErrorKind::NotFound, "model file not found"),
            });
        }
        let env = ortlib::environment()?;
        let level = match config.graph_optimization {
            GraphOptimization::Disable => GraphOptimizationLevel::Disable,
            GraphOptimization::Basic => GraphOptimizationLevel::Level1,
            GraphOptimization::Extended => GraphOptimizationLevel::Level2,
            GraphOptimization::All => GraphOptimizationLevel::All,
        };
        let what = format!("loading {}", model.display());
        let err = runtime_err(&what);
        let mut builder = Session::builder(&env)
            .map_err(|e| err(e.to_string()))?
            .with_optimization_level(level)
            .map_err(|e| err(e.to_string()))?;
        if config.intra_threads > 0 {
            builder = builder
                .with_intra_threads(config.intra_threads)
                .map_err(|e| err(e.to_string()))?;
        }
        let session = builder
            .commit_from_file(model)
            .map_err(|e| err(e.to_string()))?;

        let [input] = session.inputs() else {
            return Err(model_err(
                INPUT_NAME,
                format!(
                    "expected exactly one input, found {}",
                    session.inputs().len()
                ),
            ));
        };
        let (input_w, input_h) = check_input(input, config)?;
        let output = session
            .outputs()
            .first()
            .ok_or_else(|| model_err("output0", "the model has no output"))?;
        let num_classes = check_output(output)?;
        let output_name = output.name().to_string();
        let meta = session.metadata().map_err(|e| err(e.to_string()))?;
        let names = class_names(meta.custom("names").as_deref(), num_classes)?;
        drop(meta);
        let class_mask = config.class_mask(&names)?;
        Ok(Self {
            session,
            output_name,
            input_w,
            input_h,
            num_classes,
            names,
            class_mask,
            params: NmsParams {
                conf: config.conf,
                iou: config.iou,
                max_det: config.max_det,
            },
            input: vec![0.0; 3 * input_w as usize * input_h as usize],
            gpu: None,
        })
    }

    /// Runs the letterbox and the head decoding on `gpu` from now on (same results). The
    /// handle can be shared, e.g. with a thread that letterboxes frames ahead.
    pub fn with_gpu(mut self, gpu: Arc<GpuDetect>) -> Self {
        self.gpu = Some(gpu);
        self
    }

    /// The device pre/post-processing runs on, if not the CPU.
    pub fn gpu(&self) -> Option<&Arc<GpuDetect>> {
        self.gpu.as_ref()
    }

    /// Class names, indexed by [`Detection::class`].
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Network input size `(width, height)`.
    pub fn input_size(&self) -> (u32, u32) {
        (self.input_w, self.input_h)
    }

    /// Detects objects in a tightly packed RGB8 image (`width * height * 3` bytes).
    pub fn detect(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Vec<Detection>> {
        self.detect_timed(rgb, width, height).map(|(d, _)| d)
    }

    /// [`Detector::detect`], also returning the time spent in each stage.
    pub fn detect_timed(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(Vec<Detection>, StageTimes)> {
        let t0 = Instant::now();
        let mut input = std::mem::take(&mut self.input);
        let prepared = self.prepare(rgb, width, height, &mut input);
        let preprocess = t0.elapsed();
        let result = prepared.and_then(|lb| self.detect_prepared(&input, &lb));
        self.input = input;
        let (dets, mut times) = result?;
        times.preprocess = preprocess;
        Ok((dets, times))
    }

    /// The preprocessing stage on its own (so that it can run on another thread): letterboxes
    /// a tightly packed RGB8 image into `input` (resized to `3 * W * H` of the network input),
    /// returning the letterbox for [`Detector::detect_prepared`].
    pub fn prepare(
        &self,
        rgb: &[u8],
        width: u32,
        height: u32,
        input: &mut Vec<f32>,
    ) -> Result<Letterbox> {
        let lb = Letterbox::new(width, height, self.input_w, self.input_h)?;
        input.resize(3 * self.input_w as usize * self.input_h as usize, 0.0);
        match &self.gpu {
            Some(g) => g.letterbox(&lb, rgb, input)?,
            None => lb.fill_chw(rgb, input)?,
        }
        Ok(lb)
    }

    /// Inference and postprocessing of an input filled by [`Detector::prepare`] with letterbox
    /// `lb`; the returned times have a zero `preprocess`.
    pub fn detect_prepared(
        &mut self,
        input: &[f32],
        lb: &Letterbox,
    ) -> Result<(Vec<Detection>, StageTimes)> {
        let t1 = Instant::now();
        let shape = [1, 3, self.input_h as usize, self.input_w as usize];
        if input.len() != shape.iter().product::<usize>() {
            return Err(model_err(
                INPUT_NAME,
                format!("input has {} values, expected {shape:?}", input.len()),
            ));
        }
        let tensor = TensorRef::from_array_view((shape, input))
            .map_err(|e| Error::Runtime(format!("input tensor: {e}")))?;
        let outputs = self
            .session
            .run(ort::inputs![INPUT_NAME => tensor])
            .map_err(|e| Error::Runtime(format!("inference: {e}")))?;
        let value = outputs
            .get(&self.output_name)
            .ok_or_else(|| model_err(&self.output_name, "missing from the run's outputs"))?;
        let (out_shape, data) = value
            .try_extract_tensor::<f32>()
            .map_err(|e| model_err(&self.output_name, e.to_string()))?;
        let head = HeadShape::of_output(&out_shape[..], self.num_classes, &self.output_name)?;
        let t2 = Instant::now();

        let mask = self.class_mask.as_deref();
        let dets = match &self.gpu {
            Some(g) => g.postprocess(data, head, lb, self.params, mask)?,
            None => postprocess(data, head, lb, self.params, mask)?,
        };
        let times = StageTimes {
            preprocess: Duration::ZERO,
            inference: t2 - t1,
            postprocess: t2.elapsed(),
        };
        Ok((dets, times))
    }
}
