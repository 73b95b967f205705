//! A person re-identification model on ONNX Runtime (`ort`), as the OSNet embedders of
//! StrongSORT (Du et al. 2023) and BoxMOT use it: the crops of a frame's boxes go to the
//! network as one batch, and each output row is L2-normalised.
//!
//! Accepted models have one f32 input `[B, 3, H, W]` (RGB; `B` fixed or dynamic, `H` and `W`
//! fixed) and a first f32 output `[B, D]` with a fixed `D`; the tensor names are read from
//! the model. A dynamic batch takes up to [`ReidConfig::max_batch`] crops per run; a fixed
//! batch `n` is filled `n` at a time (the last run padded). Anything else is an
//! [`Error::Model`] naming the tensor.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ort::session::Session;
use ort::value::TensorRef;
use serde::{Deserialize, Serialize};

use super::crop::{self, IMAGENET_MEAN, IMAGENET_STD, NormTable};
use super::gpu::GpuCrops;
use crate::association::cost::l2_normalize;
use crate::compute::gpu::DeviceFrame;
use crate::detect::ortlib;
use crate::detect::session::{f32_shape, model_err, runtime_err};
use crate::{Error, Result};

/// Settings of a [`ReidModel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReidConfig {
    /// Most crops per ONNX Runtime run for a model with a dynamic batch.
    pub max_batch: usize,
    /// ONNX Runtime intra-op threads (0: ONNX Runtime's default).
    pub intra_threads: usize,
    /// Per-channel mean subtracted after scaling to `0..=1` (RGB).
    pub mean: [f32; 3],
    /// Per-channel standard deviation divided by (RGB).
    pub std: [f32; 3],
}

impl Default for ReidConfig {
    /// Batches of up to 32 crops, torchreid's ImageNet normalisation.
    fn default() -> Self {
        Self {
            max_batch: 32,
            intra_threads: 0,
            mean: IMAGENET_MEAN,
            std: IMAGENET_STD,
        }
    }
}

/// Wall-clock time of the two stages of [`ReidModel::embed_timed`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReidTimes {
    /// Cropping, resizing and normalising into the batch tensor.
    pub crop: Duration,
    /// The ONNX Runtime runs and the L2 normalisation.
    pub inference: Duration,
    /// The crops read the frame the detector kept on the device ([`ReidModel::embed_frame`])
    /// rather than uploading it.
    pub frame_on_device: bool,
}

/// A loaded ReID model.
///
/// ```no_run
/// use crowdsort::appearance::reid::{ReidConfig, ReidModel};
/// # fn main() -> crowdsort::Result<()> {
/// let mut reid = ReidModel::new("osnet_x0_25_msmt17.onnx".as_ref(), &ReidConfig::default())?;
/// let frame = crowdsort::io::images::load_image("frame.jpg".as_ref())?;
/// let boxes = [[100.0, 50.0, 40.0, 110.0]]; // top-left x, y, width, height
/// let emb = reid.embed(frame.as_raw(), frame.width(), frame.height(), &boxes)?;
/// assert_eq!(emb.len(), boxes.len() * reid.dim()); // unit-length rows
/// # Ok(()) }
/// ```
pub struct ReidModel {
    session: Session,
    input_name: String,
    output_name: String,
    width: u32,
    height: u32,
    dim: usize,
    /// `Some(n)` for a model with a fixed batch of `n`.
    fixed_batch: Option<usize>,
    max_batch: usize,
    table: NormTable,
    input: Vec<f32>,
    gpu: Option<Arc<GpuCrops>>,
}

/// `(batch, H, W)` of the input shape `[B, 3, H, W]`; `batch` is `None` when dynamic.
fn check_input(shape: &[i64], name: &str) -> Result<(Option<usize>, u32, u32)> {
    let bad = || {
        model_err(
            name,
            format!("expected shape [B, 3, H, W] with fixed H and W, found {shape:?}"),
        )
    };
    let [b, 3, h @ 1..=4096, w @ 1..=4096] = shape[..] else {
        return Err(bad());
    };
    let batch = match b {
        -1 => None,
        1..=4096 => Some(b as usize),
        _ => return Err(bad()),
    };
    Ok((batch, h as u32, w as u32))
}

/// Longest embedding a model may declare (OSNet's is 512, ResNet-50's 2048): bounds what its
/// output shape makes crowdsort allocate.
pub const MAX_DIM: usize = 1 << 16;

/// The embedding length `D` of a model whose declared output shape is `[B, D]` (`B` may be
/// dynamic); errors naming `tensor` unless `1 <= D <= MAX_DIM`.
pub fn embedding_dim(shape: &[i64], tensor: &str) -> Result<usize> {
    match shape[..] {
        [_, d] if d >= 1 && d <= MAX_DIM as i64 => Ok(d as usize),
        _ => Err(model_err(
            tensor,
            format!("expected shape [B, D] with a fixed D in 1..={MAX_DIM}, found {shape:?}"),
        )),
    }
}

/// Checks the output of one run on `rows` crops: shape `[rows, dim]`, `rows * dim` values, all
/// finite; errors name `tensor` (and the row and column of a non-finite value).
pub fn check_embeddings(
    shape: &[i64],
    data: &[f32],
    rows: usize,
    dim: usize,
    tensor: &str,
) -> Result<()> {
    let want = rows.checked_mul(dim);
    if i64::try_from(rows).ok() != shape.first().copied()
        || i64::try_from(dim).ok() != shape.get(1).copied()
        || shape.len() != 2
        || want != Some(data.len())
    {
        return Err(model_err(
            tensor,
            format!(
                "produced shape {shape:?} with {} values, expected [{rows}, {dim}]",
                data.len()
            ),
        ));
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(model_err(
            tensor,
            format!("non-finite value at row {}, column {}", i / dim, i % dim),
        ));
    }
    Ok(())
}

/// L2-normalises each `dim`-long row of `rows` in place, as [`l2_normalize`] does (the same
/// bits) where a row's squared norm is a normal `f32`; a row whose squared norm overflows to
/// infinity (values beyond about 1.8e19) or underflows is first divided by its largest
/// magnitude, so that every non-zero finite row comes out with unit length. Zero rows stay
/// zero.
pub fn normalize_embeddings(rows: &mut [f32], dim: usize) {
    if dim == 0 {
        return;
    }
    for row in rows.chunks_exact_mut(dim) {
        let mut n2 = 0.0f32;
        for v in row.iter() {
            n2 += v * v;
        }
        if !n2.is_normal() {
            let max = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            if max == 0.0 || !max.is_finite() {
                continue;
            }
            for v in row.iter_mut() {
                *v /= max;
            }
        }
        l2_normalize(row, dim);
    }
}

impl ReidModel {
    /// Loads the ONNX model at `path` (ONNX Runtime from [`ortlib::environment`]) and checks
    /// its tensors.
    pub fn new(path: &Path, config: &ReidConfig) -> Result<Self> {
        if config.max_batch == 0 || config.std.iter().any(|s| !s.is_normal()) {
            return Err(Error::Invalid(format!(
                "ReID configuration: max_batch must be >= 1 and std non-zero ({config:?})"
            )));
        }
        if !path.is_file() {
            return Err(Error::Io {
                path: path.to_path_buf(),
                cause: std::io::Error::new(std::io::ErrorKind::NotFound, "model file not found"),
            });
        }
        let env = ortlib::environment()?;
        let what = format!("loading {}", path.display());
        let err = runtime_err(&what);
        let mut builder = Session::builder(&env).map_err(|e| err(e.to_string()))?;
        if config.intra_threads > 0 {
            builder = builder
                .with_intra_threads(config.intra_threads)
                .map_err(|e| err(e.to_string()))?;
        }
        let session = builder
            .commit_from_file(path)
            .map_err(|e| err(e.to_string()))?;
        let [input] = session.inputs() else {
            let n = session.inputs().len();
            return Err(model_err("input", format!("expected one input, found {n}")));
        };
        let input_name = input.name().to_string();
        let (fixed_batch, height, width) =
            check_input(&f32_shape(input, "the image input")?, &input_name)?;
        let output = session
            .outputs()
            .first()
            .ok_or_else(|| model_err("output", "the model has no output"))?;
        let output_name = output.name().to_string();
        let out_shape = f32_shape(output, "the embedding output")?;
        let dim = embedding_dim(&out_shape, &output_name)?;
        Ok(Self {
            session,
            input_name,
            output_name,
            width,
            height,
            dim,
            fixed_batch,
            max_batch: config.max_batch,
            table: NormTable::new(config.mean, config.std),
            input: Vec::new(),
            gpu: None,
        })
    }

    /// Crops on `gpu` from now on (the same floats as the CPU crops).
    pub fn with_gpu(mut self, gpu: Arc<GpuCrops>) -> Self {
        self.gpu = Some(gpu);
        self
    }

    /// The crop size `(W, H)` the network takes.
    pub fn input_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Length `D` of an embedding.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Crops per ONNX Runtime run.
    pub fn batch(&self) -> usize {
        self.fixed_batch.unwrap_or(self.max_batch)
    }

    /// The L2-normalised embeddings (`boxes.len() x dim`, row-major) of boxes `tlwh` in a
    /// tightly packed RGB8 frame of `width x height`. No box, no work.
    pub fn embed(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
        boxes: &[[f32; 4]],
    ) -> Result<Vec<f32>> {
        self.embed_timed(rgb, width, height, boxes).map(|(e, _)| e)
    }

    /// [`ReidModel::embed`], also returning the time spent cropping and in inference.
    pub fn embed_timed(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
        boxes: &[[f32; 4]],
    ) -> Result<(Vec<f32>, ReidTimes)> {
        self.embed_frame(None, rgb, (width, height), boxes)
    }

    /// [`ReidModel::embed_timed`] of a frame that may also be on the device: with GPU crops
    /// on the detector's device ([`GpuCrops::on_device_of`]), `frame` is read there and `rgb`
    /// (the host's copy) is uploaded only if the device no longer holds it.
    pub fn embed_frame(
        &mut self,
        frame: Option<&DeviceFrame>,
        rgb: &[u8],
        (width, height): (u32, u32),
        boxes: &[[f32; 4]],
    ) -> Result<(Vec<f32>, ReidTimes)> {
        if boxes.is_empty() {
            return Ok((Vec::new(), ReidTimes::default()));
        }
        let t0 = Instant::now();
        let mut input = std::mem::take(&mut self.input);
        let size = (self.width, self.height);
        let wh = (width, height);
        let mut frame_on_device = false;
        let filled = match (&self.gpu, frame) {
            (Some(g), Some(f)) => g
                .crops_from(f, rgb, wh, boxes, (size, &self.table), &mut input)
                .map(|used| frame_on_device = used),
            (Some(g), None) => g.crops(rgb, wh, boxes, size, &self.table, &mut input),
            (None, _) => crop::fill_batch(rgb, wh, boxes, size, &self.table, &mut input),
        };
        let t1 = Instant::now();
        let result = filled.and_then(|()| self.infer(&input, boxes.len()));
        self.input = input;
        let times = ReidTimes {
            crop: t1 - t0,
            inference: t1.elapsed(),
            frame_on_device,
        };
        Ok((result?, times))
    }

    /// Runs the network on `n` crops already in `[n, 3, H, W]` layout in `input` and returns
    /// their L2-normalised embeddings.
    pub fn infer(&mut self, input: &[f32], n: usize) -> Result<Vec<f32>> {
        let per = 3 * self.width as usize * self.height as usize;
        if input.len() != n * per {
            return Err(model_err(
                &self.input_name,
                format!(
                    "batch of {} values, expected {n} x 3 x {} x {}",
                    input.len(),
                    self.height,
                    self.width
                ),
            ));
        }
        let mut out = Vec::with_capacity(n * self.dim);
        let step = self.batch();
        let mut padded = Vec::new();
        for start in (0..n).step_by(step) {
            let count = step.min(n - start);
            let mut chunk = &input[start * per..(start + count) * per];
            let rows = self.fixed_batch.unwrap_or(count);
            if rows > count {
                padded.clear();
                padded.extend_from_slice(chunk);
                padded.resize(rows * per, 0.0);
                chunk = &padded;
            }
            self.run(chunk, rows, count, &mut out)?;
        }
        normalize_embeddings(&mut out, self.dim);
        Ok(out)
    }

    /// One ONNX Runtime run on `rows` crops, appending the first `keep` output rows.
    fn run(&mut self, chunk: &[f32], rows: usize, keep: usize, out: &mut Vec<f32>) -> Result<()> {
        let shape = [rows, 3, self.height as usize, self.width as usize];
        let tensor = TensorRef::from_array_view((shape, chunk))
            .map_err(|e| Error::Runtime(format!("ReID input tensor: {e}")))?;
        let outputs = self
            .session
            .run(ort::inputs![self.input_name.as_str() => tensor])
            .map_err(|e| Error::Runtime(format!("ReID inference: {e}")))?;
        let value = outputs
            .get(&self.output_name)
            .ok_or_else(|| model_err(&self.output_name, "missing from the run's outputs"))?;
        let (got, data) = value
            .try_extract_tensor::<f32>()
            .map_err(|e| model_err(&self.output_name, e.to_string()))?;
        check_embeddings(&got[..], data, rows, self.dim, &self.output_name)?;
        out.extend_from_slice(&data[..keep * self.dim]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_of_any_finite_scale_come_out_unit_length() {
        let mut rows = vec![3.0, 4.0, 1e20, -1e20, 1e-30, 0.0, 0.0, 0.0];
        normalize_embeddings(&mut rows, 2);
        let mut plain = vec![3.0, 4.0];
        l2_normalize(&mut plain, 2);
        assert_eq!(rows[..2], plain[..]);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            (rows[2] - h).abs() < 1e-6 && (rows[3] + h).abs() < 1e-6,
            "{rows:?}"
        );
        assert_eq!(rows[4..], [1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn output_checks_name_the_tensor() {
        assert_eq!(embedding_dim(&[-1, 512], "emb").unwrap(), 512);
        for bad in [&[-1, -1][..], &[-1, 0], &[1, 1 << 40], &[512]] {
            let e = embedding_dim(bad, "emb").unwrap_err().to_string();
            assert!(e.contains("'emb'") && e.contains("[B, D]"), "{e}");
        }
        assert!(check_embeddings(&[2, 2], &[0.0; 4], 2, 2, "emb").is_ok());
        for (shape, data) in [
            (&[2, 2][..], &[0.0; 3][..]),
            (&[2, 3], &[0.0; 4]),
            (&[4], &[0.0; 4]),
        ] {
            assert!(check_embeddings(shape, data, 2, 2, "emb").is_err());
        }
        let e = check_embeddings(&[2, 2], &[0.0, 0.0, 0.0, f32::NAN], 2, 2, "emb").unwrap_err();
        assert!(e.to_string().contains("row 1, column 1"), "{e}");
    }

    #[test]
    fn input_shapes() {
        assert_eq!(
            check_input(&[-1, 3, 256, 128], "images").unwrap(),
            (None, 256, 128)
        );
        assert_eq!(
            check_input(&[1, 3, 64, 32], "x").unwrap(),
            (Some(1), 64, 32)
        );
        for bad in [
            &[-1, 3, -1, 128][..],
            &[-1, 1, 256, 128],
            &[-1, 3, 256],
            &[0, 3, 256, 128],
        ] {
            let e = check_input(bad, "images").unwrap_err().to_string();
            assert!(e.contains("images") && e.contains("[B, 3, H, W]"), "{e}");
        }
    }
}
