//! A private `XDG_RUNTIME_DIR` for runs that open Vulkan. Mesa's Vulkan loader connects to
//! Wayland while enumerating adapters, and libwayland prints `error: XDG_RUNTIME_DIR is
//! invalid or not set in the environment.` when the variable is unset or not an absolute path,
//! which reads like a failure of crowdsort. When it is unset or does not name a folder, it is
//! pointed at a fresh folder of our own (mode 0700) that is removed when the run ends.

use std::path::{Path, PathBuf};

/// The folder made for this run, removed on drop.
pub struct RuntimeDir(PathBuf);

impl Drop for RuntimeDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Whether `value` is a usable `XDG_RUNTIME_DIR`: an absolute path to an existing folder.
pub fn is_valid(value: Option<&str>) -> bool {
    value.is_some_and(|v| Path::new(v).is_absolute() && Path::new(v).is_dir())
}

/// Sets `XDG_RUNTIME_DIR` to a private temporary folder when the current value is not valid.
///
/// # Safety
/// Changes the process environment: call it before any other thread is started.
pub unsafe fn ensure() -> Option<RuntimeDir> {
    let current = std::env::var("XDG_RUNTIME_DIR").ok();
    if is_valid(current.as_deref()) {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("crowdsort-runtime-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut builder = std::fs::DirBuilder::new();
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
    builder.create(&dir).ok()?;
    // SAFETY: the caller guarantees that no other thread reads or writes the environment.
    unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    Some(RuntimeDir(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_absolute_existing_folders_are_valid() {
        let tmp = std::env::temp_dir();
        assert!(is_valid(tmp.to_str()));
        assert!(!is_valid(None));
        assert!(!is_valid(Some("")));
        assert!(!is_valid(Some("relative/dir")));
        assert!(!is_valid(tmp.join("crowdsort-no-such-dir").to_str()));
    }
}
