//! `crowdsort track --source ... --reid`: StrongSORT and DeepSORT from frames (YOLOv8n, OSNet
//! on crops), scored by `crowdsort eval`; `--features-out` replays byte-identical through
//! `track --dets`; the GPU pipeline (crops, letterbox, decode and tracker kernels on the
//! Vulkan adapter) gives the CPU's tracks; and the `--reid` / tracker mismatches are clear
//! errors. Tests needing the shared data, ONNX Runtime or an adapter print `SKIPPED: ...`
//! and pass without them, unless `CROWDSORT_STRICT=1`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{crowdsort, ok, ort_available, shared_path};

/// YOLOv8n int8, OSNet and the TUD-Campus frame folder.
fn inputs() -> Option<(PathBuf, PathBuf, PathBuf)> {
    let det = shared_path("models/yolov8n_int8.onnx")?;
    let reid = shared_path("models/osnet_x0_25_msmt17.onnx")?;
    let seq = shared_path("data/frames/TUD-Campus")?;
    ort_available().then_some((det, reid, seq))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `track --source seq --model det --reid reid --classes person` plus `extra`.
fn track(seq: &Path, det: &Path, reid: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "track",
        "--source",
        s(seq),
        "--model",
        s(det),
        "--reid",
        s(reid),
    ];
    args.extend(["--classes", "person"]);
    args.extend(extra);
    crowdsort(&args)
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
fn strongsort_from_frames_is_scored_and_replays_byte_identical() {
    let Some((det, reid, seq)) = inputs() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (out, feats, replay) = (
        dir.path().join("out"),
        dir.path().join("features"),
        dir.path().join("replay"),
    );
    let run = track(
        &seq,
        &det,
        &reid,
        &[
            "--tracker",
            "strongsort",
            "--out",
            s(&out),
            "--features-out",
            s(&feats),
        ],
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    for stage in ["detect", "reid crops", "reid", "track", "model bound"] {
        assert!(stderr.contains(stage), "{stage} missing from\n{stderr}");
    }
    let json = dir.path().join("m.json");
    let gt = seq.parent().unwrap();
    ok(&crowdsort(&[
        "eval",
        "--gt",
        s(gt),
        "--tracker",
        s(&out),
        "--seqs",
        "TUD-Campus",
        "--benchmark",
        "mot15",
        "--json",
        s(&json),
    ]));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let hota = doc["combined"]["HOTA"].as_f64().unwrap();
    let idf1 = doc["combined"]["IDF1"].as_f64().unwrap();
    // Pinned from this pipeline on this machine (yolov8n int8 through ONNX Runtime 1.32,
    // OSNet x0.25, ECC, StrongSORT defaults); the tolerance allows ONNX Runtime's last-bit
    // differences between CPUs, which can flip a borderline box.
    assert!((hota - 52.310).abs() < 0.05, "HOTA {hota}");
    assert!((idf1 - 77.266).abs() < 0.1, "IDF1 {idf1}");

    // The written inputs replay without the models to the very same file.
    let seq_dir = feats.join("TUD-Campus");
    for f in ["det.txt", "osnet.npy", "ecc.json", "seqinfo.ini"] {
        assert!(seq_dir.join(f).is_file(), "{f} missing");
    }
    ok(&crowdsort(&[
        "track",
        "--dets",
        s(&feats),
        "--det-file",
        "det.txt",
        "--features-file",
        "osnet.npy",
        "--warps-file",
        "ecc.json",
        "--tracker",
        "strongsort",
        "--out",
        s(&replay),
    ]));
    let a = std::fs::read(out.join("TUD-Campus.txt")).unwrap();
    let b = std::fs::read(replay.join("TUD-Campus.txt")).unwrap();
    assert!(a == b, "the replay differs from the run it was written by");
}

/// Frame, id and box of every track in a `--jsonl` log.
fn jsonl_tracks(path: &Path) -> Vec<(u64, u64, [f64; 4])> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = Vec::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let frame = v["frame"].as_u64().unwrap();
        for t in v["tracks"].as_array().unwrap() {
            let b = ["x", "y", "w", "h"].map(|k| t[k].as_f64().unwrap());
            out.push((frame, t["id"].as_u64().unwrap(), b));
        }
    }
    out
}

#[test]
fn gpu_pipeline_gives_the_cpu_tracks() {
    let Some((det, reid, seq)) = inputs() else {
        return;
    };
    if crowdsort::compute::GpuBackend::new(&Default::default())
        .map_err(|e| common::skip(&format!("no Vulkan adapter ({e})")))
        .is_err()
    {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let clip = first_frames(&seq, dir.path(), "tud25", 25);
    let mut runs = Vec::new();
    for backend in ["cpu", "gpu"] {
        let jsonl = dir.path().join(format!("{backend}.jsonl"));
        let out = dir.path().join(backend);
        let res = track(
            &clip,
            &det,
            &reid,
            &[
                "--tracker",
                "strongsort",
                "--backend",
                backend,
                "--detect-backend",
                backend,
                "--out",
                s(&out),
                "--jsonl",
                s(&jsonl),
            ],
        );
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert!(res.status.success(), "{stderr}");
        if backend == "gpu" {
            // Every frame's crops read the frame the letterbox uploaded: the ring outlasts the
            // frames in flight between the reader and the ReID.
            let line = stderr
                .lines()
                .find(|l| l.starts_with("reid crops: "))
                .unwrap_or_else(|| panic!("no device-frame line: {stderr}"));
            let n: Vec<u32> = line
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect();
            assert!(n.len() == 2 && n[0] == n[1] && n[0] > 20, "{line}");
        }
        runs.push(jsonl_tracks(&jsonl));
    }
    let (cpu, gpu) = (&runs[0], &runs[1]);
    assert!(cpu.len() > 50, "only {} tracks", cpu.len());
    assert_eq!(cpu.len(), gpu.len());
    for (a, b) in cpu.iter().zip(gpu) {
        assert_eq!((a.0, a.1), (b.0, b.1), "frame/id differ");
        let d = (0..4).map(|i| (a.2[i] - b.2[i]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-3, "frame {} id {}: boxes differ by {d} px", a.0, a.1);
    }
}

#[test]
fn reid_and_tracker_mismatches_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let base = [
        "track",
        "--source",
        "x.mp4",
        "--model",
        "m.onnx",
        "--out",
        s(&out),
    ];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend(extra);
        let o = crowdsort(&args);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run(&["--tracker", "strongsort"]);
    assert!(e.contains("--reid") && e.contains("strongsort"), "{e}");
    let e = run(&["--tracker", "bytetrack", "--reid", "osnet.onnx"]);
    assert!(e.contains("does not use appearance"), "{e}");
    let e = run(&["--tracker", "ocsort", "--cmc", "ecc"]);
    assert!(e.contains("does not compensate camera motion"), "{e}");
    let e = run(&["--tracker", "strongsort", "--cmc", "sift"]);
    assert!(e.contains("sift") && e.contains("phase"), "{e}");
    let e = run(&["--tracker", "deepsort", "--reid", "no/such/osnet.onnx"]);
    assert!(
        e.contains("x.mp4") || e.contains("no/such/osnet.onnx"),
        "{e}"
    );
}

#[test]
fn dets_with_cmc_from_frames_track_as_the_reference_warps() {
    let Some(frames) = shared_path("data/frames") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for (name, warps) in [
        ("cmc", &["--cmc", "ecc"][..]),
        ("file", &["--warps-file", "reference/ecc.json"][..]),
    ] {
        let out = dir.path().join(name);
        let mut args = vec![
            "track",
            "--dets",
            s(&frames),
            "--seqs",
            "TUD-Campus,PETS09-S3MF1",
            "--det-file",
            "reference/det_yolov8n_int8.txt",
            "--features-file",
            "reference/osnet_x0_25.npy",
            "--tracker",
            "strongsort",
            "--out",
            s(&out),
        ];
        args.extend(warps);
        ok(&crowdsort(&args));
        files.push(
            ["TUD-Campus", "PETS09-S3MF1"]
                .map(|q| crowdsort::io::read_results(&out.join(format!("{q}.txt")), 200).unwrap()),
        );
    }
    // ECC from the frames agrees with the reference ecc.json to about 1e-3 px at the corners,
    // so the tracks are the same (ids exact, boxes to 0.01 px).
    for (a, b) in files[0].iter().zip(&files[1]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert_eq!((x.frame, x.id), (y.frame, y.id));
            let d = (0..4)
                .map(|i| (x.tlwh()[i] - y.tlwh()[i]).abs())
                .fold(0.0, f64::max);
            assert!(d <= 0.01, "frame {} id {}: {d} px", x.frame, x.id);
        }
    }
}
