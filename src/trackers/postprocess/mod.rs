//! Offline post-processing of whole-sequence tracker results.
pub mod gsi;
