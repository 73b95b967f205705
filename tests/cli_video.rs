//! `crowdsort track --source` and `detect --source` on video through the `ffmpeg`/`ffprobe`
//! programs: a lossless video of real frames is tracked and detected exactly like the folder
//! of those frames, `--save-video`
//! writes an annotated video atomically, and a missing ffmpeg or a failing encoder gives a
//! clear error. Without ffmpeg (or the shared data / ONNX Runtime) the tests print `SKIPPED`
//! and pass, unless `CROWDSORT_STRICT=1`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{ort_available, skip};

/// Whether both `ffmpeg` and `ffprobe` run (else a `SKIPPED` notice).
fn ffmpeg_available() -> bool {
    let runs = |p: &str| Command::new(p).arg("-version").output().is_ok();
    let ok = runs("ffmpeg") && runs("ffprobe");
    if !ok {
        skip("ffmpeg/ffprobe not installed (apt install ffmpeg)");
    }
    ok
}

fn crowdsort(args: &[&str], path_env: Option<&Path>) -> Output {
    let mut cmd = common::crowdsort_cmd(args);
    if let Some(p) = path_env {
        cmd.env("PATH", p);
    }
    cmd.output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ffmpeg(args: &[&str]) {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-y"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ffmpeg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Frame count of the first video stream of `path`, counted by decoding.
fn frame_count(path: &Path) -> usize {
    #[rustfmt::skip]
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
               "stream=nb_read_frames,width,height", "-of", "csv=p=0", s(path)])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = text.trim().split(',').collect();
    assert_eq!(fields[..2], ["1920", "1080"], "{text}");
    fields[2].parse().unwrap()
}

/// The single `.txt` results file written into `dir`.
fn results_in(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "txt"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files[0].clone()
}

/// Hidden temporary files left in `dir` (there should be none).
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn lossless_video_tracks_exactly_like_its_frames() {
    let (Some(model), Some(mini)) = (
        common::shared_path("models/yolov8n_int8.onnx"),
        common::shared_path("data/frames/ADL-Rundle-6/img1"),
    ) else {
        return;
    };
    if !ffmpeg_available() || !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("clip/img1");
    std::fs::create_dir_all(&frames).unwrap();
    for i in 1..=6 {
        let img = crowdsort::io::load_image(&mini.join(format!("{i:06}.jpg"))).unwrap();
        img.save(frames.join(format!("{i:06}.png"))).unwrap();
    }
    // PNG-in-Matroska keeps the RGB bytes exactly, so both runs see the same pixels.
    let video = dir.path().join("clip.mkv");
    #[rustfmt::skip]
    ffmpeg(&["-framerate", "30", "-i", s(&frames.join("%06d.png")), "-c:v", "png", s(&video)]);

    let (out_frames, out_video) = (dir.path().join("out_frames"), dir.path().join("out_video"));
    let annotated = out_video.join("annotated.mp4");
    for (source, out, extra) in [
        (&frames, &out_frames, vec![]),
        (&video, &out_video, vec!["--save-video", s(&annotated)]),
    ] {
        #[rustfmt::skip]
        let mut args = vec![
            "track", "--source", s(source), "--model", s(&model), "--tracker", "bytetrack",
            "--classes", "person", "--out", s(out),
        ];
        args.extend(extra);
        let res = crowdsort(&args, None);
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert!(res.status.success(), "{stderr}");
        assert!(stderr.contains("6 frames"), "{stderr}");
    }
    // The video is named after its file stem, the folder after the folder above img1/.
    let (a, b) = (results_in(&out_frames), results_in(&out_video));
    assert_eq!(b.file_name().unwrap(), "clip.txt");
    let (a, b) = (
        std::fs::read_to_string(a).unwrap(),
        std::fs::read_to_string(b).unwrap(),
    );
    assert!(a.lines().count() >= 6, "too few tracks:\n{a}");
    assert_eq!(a, b, "video and frames give different tracks");

    assert_eq!(frame_count(&annotated), 6);
    assert!(
        leftovers(&out_video).is_empty(),
        "{:?}",
        leftovers(&out_video)
    );
}

#[test]
fn rotated_video_is_read_upright() {
    if !ffmpeg_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A 64x32 clip whose display matrix says "turn a quarter": ffmpeg writes 32x64 frames.
    let (plain, rotated) = (dir.path().join("plain.mp4"), dir.path().join("rotated.mp4"));
    #[rustfmt::skip]
    ffmpeg(&["-f", "lavfi", "-i", "testsrc=size=64x32:rate=10", "-frames:v", "3", "-c:v", "mpeg4",
             s(&plain)]);
    #[rustfmt::skip]
    ffmpeg(&["-i", s(&plain), "-c", "copy", "-metadata:s:v", "rotate=90", s(&rotated)]);
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tiny_yolo.onnx");
    if !ort_available() {
        return;
    }
    let saved = dir.path().join("saved");
    #[rustfmt::skip]
    let res = crowdsort(&[
        "detect", "--source", s(&rotated), "--model", s(&model), "--save", s(&saved),
    ], None);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    for f in ["000001.jpg", "000002.jpg", "000003.jpg"] {
        let img = image::open(saved.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), (32, 64), "{f}");
    }
}

#[test]
fn failing_encoder_is_an_error_keeps_the_old_file_and_the_tracks() {
    if !ffmpeg_available() || !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("frame.png");
    image::RgbImage::new(64, 48).save(&img).unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tiny_yolo.onnx");
    // ffmpeg has no muxer for this extension, so it exits at once.
    let target = dir.path().join("old.notavideoformat");
    std::fs::write(&target, b"previous contents").unwrap();
    #[rustfmt::skip]
    let res = crowdsort(&[
        "track", "--source", s(&img), "--model", s(&model), "--tracker", "sort",
        "--out", s(&dir.path().join("out")), "--save-video", s(&target),
    ], None);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success(), "{stderr}");
    assert!(
        stderr.contains("ffmpeg") && stderr.contains("old.notavideoformat"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(std::fs::read(&target).unwrap(), b"previous contents");
    // The tracks are still written.
    assert!(dir.path().join("out/frame.txt").is_file(), "{stderr}");
    assert!(
        leftovers(dir.path()).is_empty(),
        "{:?}",
        leftovers(dir.path())
    );
}

#[test]
fn video_without_ffmpeg_is_a_clear_error() {
    // An empty PATH hides ffmpeg and ffprobe whether or not they are installed.
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("clip.mp4");
    std::fs::write(&video, b"not really a video").unwrap();
    let model = dir.path().join("m.onnx");
    #[rustfmt::skip]
    let res = crowdsort(&[
        "track", "--source", s(&video), "--model", s(&model), "--tracker", "bytetrack",
        "--out", s(dir.path()),
    ], Some(dir.path()));
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success());
    assert!(
        stderr.contains("clip.mp4") && stderr.contains("ffprobe"),
        "{stderr}"
    );
    assert!(stderr.contains("package `ffmpeg`"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
