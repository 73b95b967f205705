//! Object detection with YOLOv8-family ONNX models through ONNX Runtime.
//!
//! The CPU code here is the reference for later WGSL twins and reproduces Ultralytics YOLOv8:
//! [`letterbox`] (OpenCV `INTER_LINEAR` resize, grey 114 padding), [`decode`] (head decoding,
//! per-class NMS, mapping back to image pixels), [`session`] (model checks and the ONNX
//! Runtime run), [`ortlib`] (finding the ONNX Runtime library), [`config`] (settings and class
//! names), [`draw`] (boxes with class label and score for annotated images), [`annotate`]
//! (tracks: ids, colours, trails) and [`paint`] (their rectangles and bitmap font). [`gpu`] is the WGSL twin of the letterbox and the head decoding, on the device
//! context of [`crate::compute::gpu`]. Frames are read by [`crate::io::images`].

pub mod annotate;
pub mod config;
pub mod decode;
pub mod draw;
pub mod gpu;
pub mod letterbox;
pub mod ortlib;
pub mod paint;
pub mod session;

pub use config::{ClassSelector, DetectConfig, GraphOptimization};
pub use decode::Detection;
pub use gpu::GpuDetect;
pub use image::RgbImage;
pub use letterbox::Letterbox;
pub use session::{Detector, StageTimes};
