//! Helpers shared by the integration tests: locating the read-only shared data.

use std::path::PathBuf;

/// Path of `rel` inside the shared data folder (`$CROWDSORT_SHARED`, default
/// `<CARGO_MANIFEST_DIR>/../shared`), or `None` after a loud `SKIPPED` notice when it is absent.
/// With `CROWDSORT_STRICT=1`, absent data panics instead, so that CI cannot silently skip.
pub fn shared_path(rel: &str) -> Option<PathBuf> {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = base.join(rel);
    if path.exists() {
        return Some(path);
    }
    let msg = format!("shared data not found: {}", path.display());
    if std::env::var("CROWDSORT_STRICT").is_ok_and(|v| v == "1") {
        panic!("{msg} (CROWDSORT_STRICT=1)");
    }
    // Written to the stderr handle directly: libtest captures `eprintln!` but not this.
    let note = format!("\n*** SKIPPED: {msg} (set CROWDSORT_SHARED to the shared folder) ***\n");
    let _ = std::io::Write::write_all(&mut std::io::stderr(), note.as_bytes());
    None
}
