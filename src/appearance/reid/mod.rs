//! Person re-identification embeddings from frames, as StrongSORT (Du et al. 2023) and
//! DeepSORT (Wojke et al. 2017) feed their galleries: [`crop`] cuts and normalises each box
//! into the network's input (CPU reference), [`gpu`] does the same in one WGSL dispatch per
//! frame, and [`model`] runs an OSNet-style ONNX model on the batch through ONNX Runtime and
//! L2-normalises its rows.

pub mod crop;
pub mod gpu;
pub mod model;

pub use crop::{CropRect, IMAGENET_MEAN, IMAGENET_STD, NormTable};
pub use gpu::GpuCrops;
pub use model::{ReidConfig, ReidModel, ReidTimes};
