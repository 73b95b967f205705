//! `crowdsort track --resume`: the progress file of a run, `OUT_DIR/.crowdsort-resume.json`,
//! written before the first sequence and after each one (atomically), removed when the run
//! ends. It holds the options that decide the results, the sequences whose result file is
//! complete and, after a signal, the sequence and frame where the run stopped. `--resume`
//! refuses a run whose options differ, keeps the complete sequences as they are and tracks the
//! others from their first frame: the trackers are deterministic, so the files equal those of
//! an uninterrupted run. With `--source`, the detections (and embeddings, warps) of the frames
//! done are kept in `OUT_DIR/.crowdsort-resume/<SEQ>/` so that they are not detected again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::backend::BackendArgs;
use crate::interrupt::{Interrupted, Signal};
use crate::source::SourceArgs;
use crate::track::TrackArgs;

/// The progress file inside `OUT_DIR`.
pub const PROGRESS_FILE: &str = ".crowdsort-resume.json";
/// The folder inside `OUT_DIR` with the detections of a stopped `--source` sequence.
pub const PARTIAL_DIR: &str = ".crowdsort-resume";

/// Where a run stopped.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
struct Stopped {
    sequence: String,
    frames: u32,
    signal: String,
}

/// The content of the progress file.
#[derive(Serialize, Deserialize, Debug)]
struct Saved {
    crowdsort: String,
    options: BTreeMap<String, String>,
    complete: Vec<String>,
    stopped: Option<Stopped>,
}

/// The progress of one `track` run over its sequences.
pub struct Progress {
    out: PathBuf,
    saved: Saved,
    sequences: usize,
}

impl Progress {
    /// Starts the progress of a run over `sequences` names: with `--resume`, reads the file the
    /// interrupted run left (its options must be this run's), else starts afresh, removing
    /// what an earlier run left for resuming. The file is written when a sequence ends.
    pub fn start(args: &TrackArgs, sequences: usize) -> Result<Progress> {
        let options = options(args)?;
        let path = args.out.join(PROGRESS_FILE);
        let saved = if args.resume {
            let text = std::fs::read_to_string(&path).with_context(|| {
                format!(
                    "--resume: {} has no interrupted run to resume ({} not found); run \
                     without --resume",
                    args.out.display(),
                    PROGRESS_FILE
                )
            })?;
            let saved: Saved = serde_json::from_str(&text)
                .with_context(|| format!("--resume: reading {}", path.display()))?;
            check_same(&saved.options, &options, &args.out)?;
            saved
        } else {
            // A fresh run: what an earlier run kept for resuming no longer applies.
            let _ = std::fs::remove_file(&path);
            let _ = std::fs::remove_dir_all(args.out.join(PARTIAL_DIR));
            Saved {
                crowdsort: env!("CARGO_PKG_VERSION").into(),
                options,
                complete: Vec::new(),
                stopped: None,
            }
        };
        Ok(Progress {
            out: args.out.clone(),
            saved,
            sequences,
        })
    }

    /// Whether `seq`'s result file is complete and is kept (a resumed run skips it).
    pub fn is_complete(&self, seq: &str) -> bool {
        self.saved.complete.iter().any(|s| s == seq) && self.result(seq).is_file()
    }

    /// The frames of `seq` done before the run stopped, when it stopped in `seq`.
    pub fn stopped_at(&self, seq: &str) -> Option<u32> {
        let s = self.saved.stopped.as_ref()?;
        (s.sequence == seq).then_some(s.frames)
    }

    /// The result file of `seq`.
    pub fn result(&self, seq: &str) -> PathBuf {
        self.out.join(format!("{seq}.txt"))
    }

    /// Where the detections of `seq`'s frames done are kept when a `--source` run stops.
    pub fn partial_dir(&self) -> PathBuf {
        self.out.join(PARTIAL_DIR)
    }

    /// Says on stderr which sequences a resumed run keeps.
    pub fn report_kept(&self, names: &[String]) {
        let kept: Vec<&str> = names
            .iter()
            .filter(|n| self.is_complete(n))
            .map(String::as_str)
            .collect();
        if !kept.is_empty() {
            eprintln!(
                "resuming: {} of {} sequences complete, kept as they are: {}",
                kept.len(),
                names.len(),
                kept.join(", ")
            );
        }
    }

    /// Records that `seq`'s result file is complete.
    pub fn complete(&mut self, seq: &str) -> Result<()> {
        if !self.saved.complete.iter().any(|s| s == seq) {
            self.saved.complete.push(seq.to_string());
        }
        if self.stopped_at(seq).is_some() {
            self.saved.stopped = None;
        }
        self.save()
    }

    /// Records that the run stopped on `signal` after `frames` frames of `seq` (of `total`
    /// when known), whose partial results are in its result file; returns the error that says
    /// so.
    pub fn stop(
        &mut self,
        seq: &str,
        frames: u32,
        total: Option<u64>,
        signal: Signal,
    ) -> Result<anyhow::Error> {
        self.saved.stopped = Some(Stopped {
            sequence: seq.to_string(),
            frames,
            signal: signal.to_string(),
        });
        self.save()?;
        let of = total.map_or_else(String::new, |t| format!(" of {t}"));
        let message = format!(
            "stopped by {signal} in sequence {seq} after frame {frames}{of} ({} of {} sequences \
             complete); results of frames 1-{frames} -> {}\nto continue: {}",
            self.saved.complete.len(),
            self.sequences,
            self.result(seq).display(),
            resume_command()
        );
        Ok(Interrupted { signal, message }.into())
    }

    /// Ends the run: every sequence is complete, so the progress file and the kept
    /// detections are removed.
    pub fn finish(self) {
        let _ = std::fs::remove_dir_all(self.partial_dir());
        let _ = std::fs::remove_file(self.out.join(PROGRESS_FILE));
    }

    fn save(&self) -> Result<()> {
        let text = serde_json::to_string_pretty(&self.saved)?;
        crowdsort::io::write_atomic(&self.out.join(PROGRESS_FILE), text.as_bytes())?;
        Ok(())
    }
}

/// Fails, naming every difference, unless `now` (this run's options) equals `then` (those
/// of the run being resumed).
fn check_same(
    then: &BTreeMap<String, String>,
    now: &BTreeMap<String, String>,
    out: &Path,
) -> Result<()> {
    let keys: std::collections::BTreeSet<&String> = then.keys().chain(now.keys()).collect();
    let none = "(not given)".to_string();
    let diffs: Vec<String> = keys
        .into_iter()
        .filter_map(|k| {
            let (a, b) = (then.get(k).unwrap_or(&none), now.get(k).unwrap_or(&none));
            (a != b).then(|| format!("  {k}: {a} then, {b} now"))
        })
        .collect();
    if !diffs.is_empty() {
        bail!(
            "--resume: {} was written with other options; resume with the same options, or \
             start afresh without --resume (or into another --out):\n{}",
            out.display(),
            diffs.join("\n")
        );
    }
    Ok(())
}

/// The options of `args` that decide what a run writes (all but `--out`, `--eval`,
/// `--benchmark` and `--resume`), as printable values. The destructuring names every field,
/// so that a new option cannot be left out unnoticed.
fn options(args: &TrackArgs) -> Result<BTreeMap<String, String>> {
    let TrackArgs {
        dets,
        tracker,
        config: _, // by its content, below
        det_file,
        features_file,
        warps_file,
        cmc,
        seqs,
        min_score,
        post,
        min_box_area,
        max_aspect,
        out: _,
        eval: _,
        benchmark: _,
        resume: _,
        compute: BackendArgs { backend, adapter },
        input:
            SourceArgs {
                source,
                name,
                model,
                conf,
                iou,
                classes,
                imgsz,
                threads,
                jsonl,
                save_frames,
                save_video,
                detect_backend,
                jpeg_decoder,
                reid,
                reid_batch,
                features_out,
            },
    } = args;
    let config = crate::track::read_config(args)?
        .map(|text| format!("content fnv1a-64 {:016x}", fnv1a(text.as_bytes())));
    let path = |p: &Option<PathBuf>| p.as_deref().map(canonical);
    let debug = |v: &dyn std::fmt::Debug| format!("{v:?}");
    let sources: Vec<String> = source.iter().map(|p| canonical(p)).collect();
    let entries = [
        ("--dets", path(dets)),
        ("--tracker", Some(tracker.name().into())),
        ("--config", config),
        ("--det-file", Some(det_file.display().to_string())),
        ("--features-file", path(features_file)),
        ("--warps-file", path(warps_file)),
        ("--cmc", cmc.map(|m| m.to_string())),
        ("--seqs", seqs.as_ref().map(|s| s.join(","))),
        ("--min-score", min_score.map(|v| v.to_string())),
        ("--post", Some(post.clone())),
        ("--min-box-area", min_box_area.map(|v| v.to_string())),
        ("--max-aspect", max_aspect.map(|v| v.to_string())),
        ("--backend", Some(debug(backend))),
        ("--adapter", adapter.clone()),
    ];
    // The detector's options, for `--source` runs only (their defaults mean nothing with
    // `--dets`).
    let from_frames = [
        ("--source", Some(sources.join(" "))),
        ("--name", name.clone()),
        ("--model", path(model)),
        ("--conf", Some(conf.to_string())),
        ("--iou", Some(iou.to_string())),
        ("--classes", classes.as_ref().map(|c| c.join(","))),
        ("--imgsz", Some(imgsz.to_string())),
        ("--threads", Some(threads.to_string())),
        ("--jsonl", path(jsonl)),
        ("--save-frames", path(save_frames)),
        ("--save-video", path(save_video)),
        ("--detect-backend", Some(debug(detect_backend))),
        ("--jpeg-decoder", Some(debug(jpeg_decoder))),
        ("--reid", path(reid)),
        ("--reid-batch", Some(reid_batch.to_string())),
        ("--features-out", path(features_out)),
    ];
    let from_frames = from_frames.into_iter().filter(|_| !sources.is_empty());
    Ok(entries
        .into_iter()
        .chain(from_frames)
        .filter_map(|(k, v)| Some((k.to_string(), v?)))
        .collect())
}

/// `p` made absolute when it exists (so that a resumed run may name it differently).
fn canonical(p: &Path) -> String {
    std::fs::canonicalize(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

/// FNV-1a, 64 bits: a stable fingerprint of a configuration file's text.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// This process's command line with `--resume` (added when missing), quoted for a POSIX shell.
fn resume_command() -> String {
    let mut words: Vec<String> = std::env::args().collect();
    if let Some(first) = words.first_mut() {
        *first = "crowdsort".into();
    }
    if !words.iter().any(|w| w == "--resume") {
        words.push("--resume".into());
    }
    words
        .iter()
        .map(|w| shell_quote(w))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `w` as one POSIX shell word.
fn shell_quote(w: &str) -> String {
    let plain = !w.is_empty()
        && w.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_./=,:+@%".contains(&b));
    if plain {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_words_are_quoted_only_when_needed() {
        assert_eq!(shell_quote("--out"), "--out");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
    }

    #[test]
    fn differing_options_are_each_named() {
        let then: BTreeMap<String, String> = [
            ("--tracker".into(), "sort".into()),
            ("--post".into(), "none".into()),
        ]
        .into();
        let mut now = then.clone();
        assert!(check_same(&then, &now, Path::new("o")).is_ok());
        now.insert("--tracker".into(), "bytetrack".into());
        now.insert("--min-score".into(), "0.3".into());
        let err = check_same(&then, &now, Path::new("o"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("--tracker: sort then, bytetrack now"), "{err}");
        assert!(
            err.contains("--min-score: (not given) then, 0.3 now"),
            "{err}"
        );
        assert!(!err.contains("--post"), "{err}");
    }
}
