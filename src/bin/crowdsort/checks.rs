//! Checks run before the first frame, so that a long run does not fail at its end: output
//! folders that can be written, the ground truth of every sequence that `--eval` will score,
//! and a tracker configuration that builds.

use std::path::Path;

use anyhow::{Context, Result, bail};
use crowdsort::compute::SharedBackend;
use crowdsort::trackers::{self, TrackerKind};

/// Creates `dir` when needed and checks that a file can be created in it (`what` names the
/// option in the error).
pub fn writable_dir(dir: &Path, what: &str) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("{what} {}: exists and is not a folder", dir.display());
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{what} {}: cannot create the folder", dir.display()))?;
    let probe = dir.join(format!(".crowdsort-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .with_context(|| format!("{what} {}: the folder is not writable", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Checks that `file` can be written: its folder exists (or can be made) and is writable, and
/// `file` itself is not a folder.
pub fn writable_file(file: &Path, what: &str) -> Result<()> {
    if file.is_dir() {
        bail!("{what} {}: is a folder, expected a file", file.display());
    }
    let parent = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    writable_dir(parent, what)
}

/// Checks that `gt_dir` holds `<SEQ>/seqinfo.ini` and `<SEQ>/gt/gt.txt` for every sequence,
/// and that each `seqinfo.ini` reads.
pub fn ground_truth(gt_dir: &Path, seqs: &[String]) -> Result<()> {
    for s in seqs {
        let seq = gt_dir.join(s);
        let ini = seq.join("seqinfo.ini");
        crowdsort::io::read_seqinfo(&ini)
            .with_context(|| format!("--eval {}: sequence {s}", gt_dir.display()))?;
        let gt = seq.join("gt").join("gt.txt");
        if !gt.is_file() {
            bail!(
                "--eval {}: sequence {s}: {} not found",
                gt_dir.display(),
                gt.display()
            );
        }
    }
    Ok(())
}

/// Builds the tracker once from `config` (on the CPU), so that a bad key or value is reported
/// before any work.
pub fn tracker_config(kind: TrackerKind, config: Option<&str>, path: Option<&Path>) -> Result<()> {
    trackers::build(kind, config, 30.0, &SharedBackend::cpu()).with_context(|| match path {
        Some(p) => format!("config {}", p.display()),
        None => "tracker configuration".into(),
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_files_that_cannot_be_written_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join("f.txt");
        std::fs::write(&file, "x").unwrap();
        assert!(writable_dir(&tmp.path().join("new/sub"), "--out").is_ok());
        assert!(tmp.path().join("new/sub").is_dir());
        let e = writable_dir(&file, "--out").unwrap_err().to_string();
        assert!(e.contains("exists and is not a folder"), "{e}");
        assert!(writable_dir(&file.join("sub"), "--out").is_err());
        assert!(writable_file(&tmp.path().join("a/b.json"), "--json").is_ok());
        assert!(writable_file(tmp.path(), "--json").is_err());
        assert!(writable_file(&file.join("x.json"), "--json").is_err());
        // No probe file is left behind.
        assert_eq!(
            std::fs::read_dir(tmp.path().join("new/sub"))
                .unwrap()
                .count(),
            0
        );
    }

    #[test]
    fn missing_ground_truth_is_named() {
        let gt = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/gt");
        assert!(ground_truth(&gt, &["DEMO-01".into(), "DEMO-02".into()]).is_ok());
        let e = format!("{:#}", ground_truth(&gt, &["DEMO-03".into()]).unwrap_err());
        assert!(e.contains("DEMO-03") && e.contains("seqinfo.ini"), "{e}");
    }
}
