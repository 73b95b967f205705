//! SIGINT and SIGTERM during `crowdsort track`, and `--resume`: a child process is stopped by a
//! signal once its first sequence is written; its files must be valid results of the frames it
//! tracked, its message must say where it stopped and how to resume, its exit code must be the
//! shell's for the signal, and `--resume` must finish the run to files byte-identical to an
//! uninterrupted run's without touching the sequences already complete. The `--dets` cases
//! simulate their sequences with `crowdsort synth` (no data needed); the `--source` case needs
//! the shared frames, YOLOv8n, OSNet and ONNX Runtime (else `SKIPPED`, see `tests/common`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{crowdsort, crowdsort_cmd, ok, ort_available, shared_path};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Three simulated sequences in `dir/dets`: a short `a-short`, a long `b-long` (where the
/// signal lands) and a short `c-short`.
fn synth_sequences(dir: &Path) -> PathBuf {
    let dets = dir.join("dets");
    for (name, objects, frames, seed) in [
        ("a-short", "40", "60", "1"),
        ("b-long", "300", "1500", "2"),
        ("c-short", "40", "60", "3"),
    ] {
        #[rustfmt::skip]
        ok(&crowdsort(&[
            "synth", "--objects", objects, "--frames", frames, "--seed", seed, "--name", name,
            "--out", s(&dets),
        ]));
    }
    dets
}

/// `track --dets dets --tracker TRACKER --out out` plus `extra`.
fn track_args<'a>(
    dets: &'a Path,
    out: &'a Path,
    tracker: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "track",
        "--dets",
        s(dets),
        "--tracker",
        tracker,
        "--out",
        s(out),
    ];
    args.extend(extra);
    args
}

/// Starts `crowdsort args`, sends `signal` (`INT` or `TERM`) once `wait_for` exists, and
/// returns the output; panics if the run ends first.
fn interrupt(args: &[&str], wait_for: &Path, signal: &str) -> Output {
    let mut child = crowdsort_cmd(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start crowdsort");
    let start = Instant::now();
    while !wait_for.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the run ended ({status}) before {} appeared",
                wait_for.display()
            );
        }
        assert!(start.elapsed() < Duration::from_secs(300), "timed out");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    let sent = Command::new("kill")
        .args(["-s", signal, &pid])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait_with_output().unwrap()
}

/// The frame number in "after frame K" of a stop message.
fn stopped_after(stderr: &str) -> u32 {
    let rest = &stderr[stderr.find("after frame ").expect(stderr) + "after frame ".len()..];
    rest.split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// The lines of a result file whose frame is at most `k`.
fn lines_up_to(text: &str, k: u32) -> Vec<&str> {
    text.lines()
        .filter(|l| l.split(',').next().unwrap().parse::<u32>().unwrap() <= k)
        .collect()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Names in `dir` starting with a dot (progress file, kept detections, temporaries).
fn hidden(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// Interrupts a `--dets` run with `signal`, checks what it left, resumes it and compares the
/// files with an uninterrupted run's.
fn stop_and_resume(signal: &str, code: i32, tracker: &str) {
    let dir = tempfile::tempdir().unwrap();
    let dets = synth_sequences(dir.path());
    let (reference, out) = (dir.path().join("reference"), dir.path().join("out"));
    ok(&crowdsort(&track_args(&dets, &reference, tracker, &[])));
    assert!(hidden(&reference).is_empty(), "{:?}", hidden(&reference));

    let args = track_args(&dets, &out, tracker, &[]);
    let stopped = interrupt(&args, &out.join("a-short.txt"), signal);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(code), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "stopped by SIG{signal} in sequence b-long after frame"
        )),
        "{stderr}"
    );
    assert!(stderr.contains("(1 of 3 sequences complete)"), "{stderr}");
    assert!(stderr.contains("--resume"), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
    let k = stopped_after(&stderr);
    assert!((1..1500).contains(&k), "{k}");
    // The complete sequence is final; the stopped one holds exactly the frames 1..=k of the
    // uninterrupted result; the next one was not started.
    assert_eq!(
        read(&out.join("a-short.txt")),
        read(&reference.join("a-short.txt"))
    );
    let partial = read(&out.join("b-long.txt"));
    let full = read(&reference.join("b-long.txt"));
    assert_eq!(partial.lines().collect::<Vec<_>>(), lines_up_to(&full, k));
    assert!(!partial.is_empty());
    assert!(!out.join("c-short.txt").exists());
    assert_eq!(hidden(&out), [".crowdsort-resume.json"]);

    let kept = std::fs::metadata(out.join("a-short.txt"))
        .unwrap()
        .modified()
        .unwrap();
    let mut resume_args = args.clone();
    resume_args.push("--resume");
    let resumed = crowdsort(&resume_args);
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    assert!(
        stderr.contains("1 of 3 sequences complete, kept as they are: a-short"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("a-short: "),
        "a-short was tracked again:\n{stderr}"
    );
    let after = std::fs::metadata(out.join("a-short.txt"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(kept, after, "a-short.txt was rewritten");
    for seq in ["a-short", "b-long", "c-short"] {
        let f = format!("{seq}.txt");
        assert_eq!(read(&out.join(&f)), read(&reference.join(&f)), "{seq}");
    }
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
}

#[test]
fn sigint_writes_the_frames_done_and_resume_equals_an_uninterrupted_run() {
    stop_and_resume("INT", 130, "bytetrack");
}

#[test]
fn sigterm_writes_the_frames_done_and_resume_equals_an_uninterrupted_run() {
    stop_and_resume("TERM", 143, "sort");
}

#[test]
fn resume_with_other_options_or_nothing_to_resume_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let dets = synth_sequences(dir.path());
    let out = dir.path().join("out");
    let nothing = crowdsort(&track_args(&dets, &out, "sort", &["--resume"]));
    let stderr = String::from_utf8_lossy(&nothing.stderr);
    assert_eq!(nothing.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no interrupted run to resume"), "{stderr}");

    let args = track_args(&dets, &out, "bytetrack", &[]);
    let stopped = interrupt(&args, &out.join("a-short.txt"), "INT");
    assert_eq!(stopped.status.code(), Some(130));
    let before = read(&out.join("b-long.txt"));
    let other = track_args(&dets, &out, "sort", &["--min-score", "0.3", "--resume"]);
    let refused = crowdsort(&other);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("written with other options"), "{stderr}");
    assert!(
        stderr.contains("--tracker: bytetrack then, sort now"),
        "{stderr}"
    );
    assert!(
        stderr.contains("--min-score: (not given) then, 0.3 now"),
        "{stderr}"
    );
    // Nothing was changed: the partial result and the progress file are still there.
    assert_eq!(read(&out.join("b-long.txt")), before);
    assert!(!out.join("c-short.txt").exists());
    assert_eq!(hidden(&out), [".crowdsort-resume.json"]);
}

/// A folder `<dir>/<name>/img1` with the first `n` frames of `seq` (symbolic links).
fn first_frames(seq: &Path, dir: &Path, name: &str, n: usize) -> PathBuf {
    let img1 = dir.join(name).join("img1");
    std::fs::create_dir_all(&img1).unwrap();
    let mut frames: Vec<PathBuf> = std::fs::read_dir(seq.join("img1"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    for f in &frames[..n] {
        std::os::unix::fs::symlink(f, img1.join(f.file_name().unwrap())).unwrap();
    }
    img1
}

#[test]
fn source_run_resumes_without_detecting_the_frames_done_again() {
    let (Some(det), Some(reid), Some(seq)) = (
        shared_path("models/yolov8n_int8.onnx"),
        shared_path("models/osnet_x0_25_msmt17.onnx"),
        shared_path("data/frames/TUD-Campus"),
    ) else {
        return;
    };
    if !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A short first source, so that the signal can wait for its result file.
    let head = first_frames(&seq, dir.path(), "head", 3);
    let (reference, out) = (dir.path().join("reference"), dir.path().join("out"));
    let args = |out: &Path| -> Vec<String> {
        #[rustfmt::skip]
        let a = [
            "track", "--source", s(&head), s(&seq), "--model", s(&det), "--reid", s(&reid),
            "--classes", "person", "--tracker", "strongsort", "--out", s(out),
        ];
        a.iter().map(|w| w.to_string()).collect()
    };
    let (reference_args, run_args) = (args(&reference), args(&out));
    let r: Vec<&str> = reference_args.iter().map(String::as_str).collect();
    ok(&crowdsort(&r));
    let a: Vec<&str> = run_args.iter().map(String::as_str).collect();
    let stopped = interrupt(&a, &out.join("head.txt"), "INT");
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    if stopped.status.code() == Some(0) {
        common::skip("the --source run finished before the signal reached it");
        return;
    }
    assert_eq!(stopped.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("stopped by SIGINT in sequence TUD-Campus after frame"),
        "{stderr}"
    );
    let k = stopped_after(&stderr);
    let full = read(&reference.join("TUD-Campus.txt"));
    let partial = read(&out.join("TUD-Campus.txt"));
    assert_eq!(partial.lines().collect::<Vec<_>>(), lines_up_to(&full, k));

    let mut resume = a.clone();
    resume.push("--resume");
    let resumed = crowdsort(&resume);
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "TUD-Campus: frames 1-{k} tracked from the kept detections"
        )),
        "{stderr}"
    );
    for f in ["head.txt", "TUD-Campus.txt"] {
        assert_eq!(read(&out.join(f)), read(&reference.join(f)), "{f}");
    }
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
}
