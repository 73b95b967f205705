//! The library's error type: every failure names the file, line or value that caused it.

use std::path::PathBuf;

/// Errors produced by the crowdsort library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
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
}

/// Shorthand for results carrying [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
