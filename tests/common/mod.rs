//! Helpers shared by the integration tests: locating the read-only shared data, skipping
//! loudly (or failing, with `CROWDSORT_STRICT=1`) when data, ONNX Runtime or a program is
//! missing, and running the `crowdsort` binary. Each test binary uses a different subset, hence
//! the `dead_code` allowance.
#![allow(dead_code)]

pub mod pan;
pub mod rows;

use std::path::PathBuf;
use std::process::{Command, Output};

/// Whether `CROWDSORT_STRICT=1` (CI): a missing prerequisite fails instead of skipping.
pub fn strict() -> bool {
    std::env::var("CROWDSORT_STRICT").is_ok_and(|v| v == "1")
}

/// Prints a loud `SKIPPED` notice, or panics in strict mode.
pub fn skip(msg: &str) {
    assert!(!strict(), "{msg} (CROWDSORT_STRICT=1)");
    // Written to the stderr handle directly: libtest captures `eprintln!` but not this.
    let note = format!("\n*** SKIPPED: {msg} ***\n");
    let _ = std::io::Write::write_all(&mut std::io::stderr(), note.as_bytes());
}

/// Path of `rel` inside the shared data folder (`$CROWDSORT_SHARED`, default
/// `<CARGO_MANIFEST_DIR>/../shared`), or `None` after a `SKIPPED` notice when it is absent.
pub fn shared_path(rel: &str) -> Option<PathBuf> {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = base.join(rel);
    if path.exists() {
        return Some(path);
    }
    skip(&format!(
        "shared data not found: {} (set CROWDSORT_SHARED to the shared folder)",
        path.display()
    ));
    None
}

/// Whether the ONNX Runtime library is installed (else a `SKIPPED` notice naming the path).
pub fn ort_available() -> bool {
    match crowdsort::detect::ortlib::library_path() {
        Ok(p) if p.is_file() => true,
        Ok(p) => {
            skip(&format!(
                "ONNX Runtime library not found at {} (run scripts/fetch-onnxruntime.sh)",
                p.display()
            ));
            false
        }
        Err(e) => {
            skip(&e.to_string());
            false
        }
    }
}

/// The `crowdsort` binary with `args`, run from the repository root.
pub fn crowdsort_cmd(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_crowdsort"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    cmd
}

/// Runs `crowdsort args` from the repository root and returns its output.
pub fn crowdsort(args: &[&str]) -> Output {
    crowdsort_cmd(args).output().expect("run crowdsort")
}

/// The stdout of a run that must have succeeded (else its stderr is the panic message).
pub fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The Vulkan backend opened with `opts`, or `None` after `SKIPPED: no Vulkan adapter` (a
/// failure with `CROWDSORT_STRICT=1`).
pub fn gpu_with(opts: &crowdsort::compute::GpuOptions) -> Option<crowdsort::compute::GpuBackend> {
    match crowdsort::compute::GpuBackend::new(opts) {
        Ok(g) => Some(g),
        Err(e) => {
            skip(&format!("no Vulkan adapter ({e})"));
            None
        }
    }
}
