//! crowdsort: multi-object tracking for crowded scenes.
//!
//! The crate is organised along the data flow of a tracking-by-detection pipeline:
//! [`io`] reads and writes MOTChallenge files, [`geometry`] converts and overlaps boxes,
//! [`motion`] runs the batched Kalman filters, [`association`] holds the cost builders and
//! the shared assignment solver, [`compute`] runs the batched kernels on the CPU or on
//! wgpu, [`eval`] scores tracker output exactly as TrackEval does, [`detect`] runs YOLO
//! detectors through ONNX Runtime, and [`synth`] simulates dense crowds with ground truth,
//! detections, embeddings and camera motion for benchmarks at scale.

pub mod appearance;
pub mod association;
pub mod compute;
pub mod detect;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod io;
pub mod motion;
pub mod parallel;
pub mod synth;
pub mod trackers;

pub use error::{Error, GpuError, Result};
