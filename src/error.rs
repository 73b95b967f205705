//! The library's error type: every failure names the file, line or value that caused it.

use std::path::PathBuf;

/// Errors produced by the crowdsort library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be opened, read or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error (part of the message, so not repeated as a source).
        cause: std::io::Error,
    },
    /// A malformed line in an input file.
    #[error("{}:{line}: {msg}", path.display())]
    Parse {
        /// The file concerned.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        msg: String,
    },
    /// Input that is well-formed but not acceptable (missing sequence, inconsistent data, ...).
    #[error("{0}")]
    Invalid(String),
    /// A model whose inputs, outputs or metadata do not have the expected form.
    #[error("model tensor '{tensor}': {msg}")]
    Model {
        /// The tensor (or metadata key) concerned.
        tensor: String,
        /// What is wrong with it.
        msg: String,
    },
    /// The ONNX Runtime shared library is missing or unusable.
    #[error(
        "ONNX Runtime library {}: {msg}; fetch it with `scripts/fetch-onnxruntime.sh` \
         (or point ORT_DYLIB_PATH at a libonnxruntime.so >= 1.24)",
        path.display()
    )]
    OrtLibrary {
        /// The library path that was tried.
        path: PathBuf,
        /// Why it could not be used.
        msg: String,
    },
    /// A failure inside an inference runtime (session creation, a run, output extraction).
    #[error("runtime: {0}")]
    Runtime(String),
    /// An image that could not be decoded or encoded.
    #[error("{}: {msg}", path.display())]
    Image {
        /// The image file concerned.
        path: PathBuf,
        /// The decoder's or encoder's message.
        msg: String,
    },
    /// A GPU compute backend failure (see [`GpuError`]); part of the message, so not
    /// repeated as a source (`{:#}` would print it twice).
    #[error("gpu: {0}")]
    Gpu(GpuError),
}

impl From<GpuError> for Error {
    fn from(e: GpuError) -> Self {
        Self::Gpu(e)
    }
}

/// Failures of the wgpu compute backend ([`crate::compute::GpuBackend`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GpuError {
    /// No adapter of the requested backend (Vulkan) matched.
    #[error("no adapter: {0}")]
    NoAdapter(String),
    /// The device could not be created or was lost.
    #[error("device lost: {0}")]
    DeviceLost(String),
    /// An allocation failed on the device.
    #[error("out of memory: {0}")]
    OutOfMemory(String),
    /// A shader or pipeline failed to compile or validate.
    #[error("shader: {0}")]
    Shader(String),
    /// Any other wgpu validation or internal error, or a failed read-back.
    #[error("{0}")]
    Validation(String),
    /// The work does not fit the device limits even after chunking.
    #[error("exceeds device limits: {0}")]
    Limits(String),
}

/// Shorthand for results carrying [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
