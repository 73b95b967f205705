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
}

/// Shorthand for results carrying [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
