//! Finding and loading the ONNX Runtime shared library (the `ort` crate's `load-dynamic`
//! mode, `ort::init_from`).
//!
//! The library is PyPI's `onnxruntime==1.32.0` wheel's `libonnxruntime.so.1.32.0`, fetched by
//! `scripts/fetch-onnxruntime.sh` into
//! `${CROWDSORT_CACHE:-$HOME/.cache/crowdsort}/onnxruntime-1.32.0/`. `ORT_DYLIB_PATH`, when
//! set, overrides that location. ONNX Runtime allows one environment per process, so the
//! environment is created once and shared; a missing or unusable library is reported as
//! [`Error::OrtLibrary`], which names the fetch command.

use std::path::PathBuf;
use std::sync::Mutex;

use ort::environment::Environment;

use crate::{Error, Result};

/// The ONNX Runtime version that `scripts/fetch-onnxruntime.sh` installs.
pub const ORT_VERSION: &str = "1.32.0";

/// The process-wide ONNX Runtime environment, once created.
static ENVIRONMENT: Mutex<Option<Environment>> = Mutex::new(None);

/// Where `scripts/fetch-onnxruntime.sh` puts the library:
/// `${CROWDSORT_CACHE:-$HOME/.cache/crowdsort}/onnxruntime-1.32.0/libonnxruntime.so.1.32.0`,
/// or `None` when neither `CROWDSORT_CACHE` nor `HOME` is set.
pub fn cached_library_path() -> Option<PathBuf> {
    let cache = match std::env::var_os("CROWDSORT_CACHE") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => PathBuf::from(std::env::var_os("HOME").filter(|h| !h.is_empty())?)
            .join(".cache/crowdsort"),
    };
    Some(
        cache
            .join(format!("onnxruntime-{ORT_VERSION}"))
            .join(format!("libonnxruntime.so.{ORT_VERSION}")),
    )
}

/// The library that [`environment`] loads: `ORT_DYLIB_PATH` if set and not empty, else
/// [`cached_library_path`].
pub fn library_path() -> Result<PathBuf> {
    match std::env::var_os("ORT_DYLIB_PATH") {
        Some(p) if !p.is_empty() => Ok(PathBuf::from(p)),
        _ => cached_library_path().ok_or_else(|| Error::OrtLibrary {
            path: PathBuf::from("$HOME/.cache/crowdsort"),
            msg: "neither CROWDSORT_CACHE nor HOME is set".into(),
        }),
    }
}

/// The process-wide ONNX Runtime environment, loading the library from [`library_path`] on
/// first use. A failed load can be retried (for example after fetching the library).
pub fn environment() -> Result<Environment> {
    let mut slot = ENVIRONMENT.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(env) = slot.as_ref() {
        return Ok(env.clone());
    }
    let path = library_path()?;
    let env = load(path)?;
    *slot = Some(env.clone());
    Ok(env)
}

/// Loads the library at `path` and builds an environment (first call in the process only).
fn load(path: PathBuf) -> Result<Environment> {
    if !path.is_file() {
        return Err(Error::OrtLibrary {
            path,
            msg: "file not found".into(),
        });
    }
    let fail = |path: &PathBuf, msg: String| Error::OrtLibrary {
        path: path.clone(),
        msg,
    };
    ort::init_from(&path)
        .map_err(|e| fail(&path, e.to_string()))?
        .with_name("crowdsort")
        .with_telemetry(false)
        .build()
        .map_err(|e| fail(&path, format!("could not create the environment: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    // The library unit tests never load a real ONNX Runtime, so these loads are the first in
    // this process and exercise the error paths for real.

    #[test]
    fn missing_library_is_a_typed_error_naming_the_fetch_script() {
        let err = load(PathBuf::from("/nonexistent/libonnxruntime.so")).unwrap_err();
        assert!(matches!(err, Error::OrtLibrary { .. }));
        let msg = err.to_string();
        assert!(msg.contains("/nonexistent/libonnxruntime.so"), "{msg}");
        assert!(msg.contains("scripts/fetch-onnxruntime.sh"), "{msg}");
    }

    #[test]
    fn wrong_library_is_a_typed_error() {
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("libonnxruntime.so");
        std::fs::write(&fake, b"not a shared library").unwrap();
        let err = load(fake).unwrap_err();
        assert!(matches!(err, Error::OrtLibrary { .. }), "{err}");
        assert!(err.to_string().contains("fetch-onnxruntime.sh"), "{err}");
    }

    #[test]
    fn cache_path_layout() {
        let p = cached_library_path().unwrap();
        assert!(
            p.ends_with("onnxruntime-1.32.0/libonnxruntime.so.1.32.0"),
            "{p:?}"
        );
    }
}
