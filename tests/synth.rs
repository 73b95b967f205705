//! The crowd simulator (`crowdsort::synth`) and `crowdsort synth`: determinism, ground truth
//! that scores 100 against itself, occlusion, the written folder read back by the crate's own
//! readers and commands, scale, camera warps, and a tracker's score falling with density.

mod common;

use std::collections::HashMap;
use std::time::Instant;

use crowdsort::compute::SharedBackend;
use crowdsort::eval::Benchmark;
use crowdsort::io;
use crowdsort::synth::{
    self, CameraMotion, CrowdConfig, DetectorConfig, Simulator, SynthConfig, SynthFrame, occlusion,
    simulate,
};
use crowdsort::trackers::{self, TrackerKind};

fn config(objects: usize, frames: u32, seed: u64) -> SynthConfig {
    SynthConfig {
        objects,
        frames,
        seed,
        ..Default::default()
    }
}

/// Every value of a frame, floats as bit patterns.
fn bits(f: &SynthFrame) -> Vec<u64> {
    let mut v = vec![u64::from(f.frame)];
    for g in &f.gt {
        v.push(g.id);
        v.extend(g.tlwh.iter().map(|x| u64::from(x.to_bits())));
        v.push(u64::from(g.visibility.to_bits()));
    }
    v.extend(f.det_tlwh.iter().flatten().map(|x| u64::from(x.to_bits())));
    v.extend(f.det_scores.iter().map(|x| u64::from(x.to_bits())));
    v.extend(f.det_ids.iter().copied());
    v.extend(f.embeddings.iter().map(|x| u64::from(x.to_bits())));
    v.extend(
        f.warp
            .to_cols_array()
            .iter()
            .map(|x| u64::from(x.to_bits())),
    );
    v
}

#[test]
fn same_seed_gives_identical_frames_and_another_seed_does_not() {
    let cfg = SynthConfig {
        camera: CameraMotion::Shake,
        embedding_dim: 8,
        ..config(400, 20, 11)
    };
    let a = simulate(&cfg).unwrap();
    let b = simulate(&cfg).unwrap();
    let c = simulate(&SynthConfig {
        seed: 12,
        ..cfg.clone()
    })
    .unwrap();
    assert_eq!(a.frames.len(), 20);
    let (fa, fb, fc): (Vec<_>, Vec<_>, Vec<_>) = (
        a.frames.iter().map(bits).collect(),
        b.frames.iter().map(bits).collect(),
        c.frames.iter().map(bits).collect(),
    );
    assert_eq!(fa, fb);
    for (x, y) in fa.iter().zip(&fc) {
        assert_ne!(x, y);
    }
    // Streaming gives the same frames as collecting, and the same tracker input.
    let streamed: Vec<_> = Simulator::new(&cfg).unwrap().map(|f| bits(&f)).collect();
    assert_eq!(streamed, fa);
    let (all, lean) = (a.detections(), synth::simulate_detections(&cfg).unwrap());
    assert_eq!(
        (
            &all.frames,
            &all.tlwh,
            &all.scores,
            &all.embeddings,
            &all.warps
        ),
        (
            &lean.frames,
            &lean.tlwh,
            &lean.scores,
            &lean.embeddings,
            &lean.warps
        )
    );
    assert_eq!(lean.embedding_dim, 8);
    let input = a.frames[3].tracker_input(8, true);
    assert_eq!(input.detections.tlwh, &a.frames[3].det_tlwh[..]);
    assert_eq!(input.warp, Some(a.frames[3].warp));
    assert_eq!(
        input.detections.embedding(0),
        Some(&a.frames[3].embeddings[..8])
    );
    // Every detection has an embedding row of unit length.
    for f in &a.frames {
        assert_eq!(f.embeddings.len(), f.det_tlwh.len() * 8);
        for row in f.embeddings.chunks(8) {
            let n: f32 = row.iter().map(|x| x * x).sum();
            assert!((n - 1.0).abs() < 1e-4);
        }
    }
}

#[test]
fn ground_truth_scores_100_against_itself() {
    let seq = simulate(&SynthConfig {
        camera: CameraMotion::Pan,
        ..config(500, 40, 3)
    })
    .unwrap();
    let gt = seq.gt_records();
    assert!(gt.len() > 40 * 400, "{} gt rows", gt.len());
    for bench in [Benchmark::Mot17, Benchmark::Mot15] {
        let m = seq.evaluate(&gt, bench).unwrap();
        for name in ["HOTA", "DetA", "AssA", "MOTA", "IDF1"] {
            assert!(
                (m.field(name).unwrap() - 100.0).abs() < 1e-9,
                "{bench:?} {name}"
            );
        }
        assert_eq!(m.field("IDSW").unwrap(), 0.0);
    }
    // And a perturbed copy does not.
    let mut off = gt.clone();
    off.iter_mut().for_each(|r| r.x += 0.3 * r.w);
    assert!(
        seq.evaluate(&off, Benchmark::Mot17)
            .unwrap()
            .field("HOTA")
            .unwrap()
            < 90.0
    );
}

#[test]
fn visibility_is_a_fraction_and_falls_when_boxes_overlap() {
    // Hand-made: B (bottom 200) stands in front of A (bottom 180) and covers 1400 of its 3200 px.
    let a = [100.0, 100.0, 40.0, 80.0];
    let b = [120.0, 110.0, 40.0, 90.0];
    let v = occlusion::visibility(&[a, b], 640, 480);
    assert!((v[0] - 0.5625).abs() < 1e-6 && v[1] == 1.0, "{v:?}");
    let apart = occlusion::visibility(&[a, [400.0, 110.0, 40.0, 90.0]], 640, 480);
    assert_eq!(apart, [1.0, 1.0]);
    // In simulated scenes: always in [0, 1], lower on average in a denser crowd.
    let mean_vis = |objects| {
        let seq = simulate(&SynthConfig {
            width: Some(1920),
            height: Some(1080),
            ..config(objects, 5, 1)
        })
        .unwrap();
        let all: Vec<f32> = seq
            .frames
            .iter()
            .flat_map(|f| f.gt.iter().map(|g| g.visibility))
            .collect();
        assert!(all.iter().all(|v| (0.0..=1.0).contains(v)));
        all.iter().sum::<f32>() / all.len() as f32
    };
    let (sparse, dense) = (mean_vis(100), mean_vis(2000));
    assert!(sparse > 0.7 && dense < sparse - 0.2, "{sparse} {dense}");
}

#[test]
fn written_folder_reads_back_with_the_crates_readers() {
    let dir = tempfile::tempdir().unwrap();
    let mut seq = simulate(&SynthConfig {
        camera: CameraMotion::Shake,
        embedding_dim: 12,
        ..config(200, 25, 5)
    })
    .unwrap();
    seq.name = "SYN-01".into();
    let folder = seq.write_mot(dir.path()).unwrap();
    assert_eq!(folder, dir.path().join("SYN-01"));
    let info = io::read_seqinfo(&folder.join("seqinfo.ini")).unwrap();
    assert_eq!(info, seq.seqinfo());
    let gt = io::read_gt(&folder.join("gt/gt.txt"), info.seq_length).unwrap();
    assert_eq!(
        gt.len(),
        seq.frames.iter().map(|f| f.gt.len()).sum::<usize>()
    );
    assert!(gt.iter().all(|r| r.conf == 1.0 && r.class == 1));
    let dets = io::read_detections(&folder.join("det/det.txt")).unwrap();
    let n_det: usize = seq.frames.iter().map(|f| f.det_tlwh.len()).sum();
    assert_eq!(dets.len(), n_det);
    let emb = io::npy::read_npy_f32(&folder.join("det/embeddings.npy")).unwrap();
    assert_eq!((emb.rows, emb.cols), (n_det, 12));
    let mine = seq.detections();
    assert_eq!(emb.data, *mine.embeddings.as_ref().unwrap());
    let warps = io::warps::read_warps(&folder.join("ecc.json"), "SYN-01", info.seq_length).unwrap();
    assert!(warps[0].is_none());
    for (f, w) in seq.frames.iter().zip(&warps).skip(1) {
        assert_eq!(w.unwrap(), f.warp, "frame {}", f.frame);
    }
    assert_eq!(mine.warps.as_ref().unwrap(), &warps);
    // The folder loads as tracker input with the embeddings and warps attached.
    let loaded = io::npy::appearance_sequence(
        &info,
        &folder.join("det/det.txt"),
        &folder.join("det/embeddings.npy"),
        Some(&folder.join("ecc.json")),
    )
    .unwrap();
    assert_eq!(loaded.frames, mine.frames);
    assert!(
        loaded
            .tlwh
            .iter()
            .zip(&mine.tlwh)
            .all(|(a, b)| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 0.006))
    );
}

#[test]
fn cli_synth_then_track_then_eval() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("synth");
    let out_s = out.to_str().unwrap();
    let o = common::crowdsort(&[
        "synth",
        "--objects",
        "150",
        "--frames",
        "30",
        "--seed",
        "4",
        "--camera",
        "pan",
        "--embeddings",
        "16",
        "--out",
        out_s,
    ]);
    let stdout = common::ok(&o);
    assert!(stdout.contains("wrote "), "{stdout}");
    let seq = out.join("synth-n150-s4");
    for f in [
        "gt/gt.txt",
        "det/det.txt",
        "det/embeddings.npy",
        "ecc.json",
        "seqinfo.ini",
    ] {
        assert!(seq.join(f).is_file(), "{f}");
    }
    for (tracker, extra) in [
        ("bytetrack", vec![]),
        (
            "strongsort",
            vec![
                "--features-file",
                "det/embeddings.npy",
                "--warps-file",
                "ecc.json",
            ],
        ),
    ] {
        let res = dir.path().join(tracker);
        let mut args = vec!["track", "--dets", out_s, "--tracker", tracker, "--out"];
        args.push(res.to_str().unwrap());
        args.extend(extra);
        common::ok(&common::crowdsort(&args));
        assert!(res.join("synth-n150-s4.txt").is_file());
        for bench in ["MOT17", "MOT15"] {
            let text = common::ok(&common::crowdsort(&[
                "eval",
                "--gt",
                out_s,
                "--tracker",
                res.to_str().unwrap(),
                "--benchmark",
                bench,
            ]));
            assert!(
                text.contains("HOTA") && text.contains("synth-n150-s4"),
                "{text}"
            );
        }
    }
    // Rendered frames, one per frame, and a named sequence.
    let o = common::crowdsort(&[
        "synth",
        "--objects",
        "40",
        "--frames",
        "3",
        "--width",
        "320",
        "--height",
        "240",
        "--render",
        "--name",
        "tiny",
        "--out",
        out_s,
    ]);
    common::ok(&o);
    let imgs = io::list_images(&out.join("tiny/img1")).unwrap();
    assert_eq!(imgs.len(), 3);
    let img = io::load_image(&imgs[0]).unwrap();
    assert_eq!(img.dimensions(), (320, 240));
    // Bad arguments are clear errors.
    let o = common::crowdsort(&["synth", "--objects", "10", "--frames", "0", "--out", out_s]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("frames"));
}

#[test]
fn a_hundred_thousand_people_per_frame() {
    let cfg = config(100_000, 2, 9);
    let started = Instant::now();
    let seq = simulate(&cfg).unwrap();
    let per_frame = started.elapsed().as_secs_f64() / 2.0;
    eprintln!(
        "100k objects: {}x{}, {} gt / {} dets in frame 1, {per_frame:.3} s per frame (test profile)",
        seq.width,
        seq.height,
        seq.frames[0].gt.len(),
        seq.frames[0].det_tlwh.len()
    );
    for f in &seq.frames {
        assert!((90_000..130_000).contains(&f.gt.len()), "{}", f.gt.len());
        assert!(f.det_tlwh.len() > f.gt.len() / 2);
    }
    // The grid agrees with all pairs on a small crowded scene.
    let small = simulate(&SynthConfig {
        width: Some(640),
        height: Some(480),
        ..config(300, 3, 2)
    })
    .unwrap();
    for f in &small.frames {
        let boxes: Vec<[f32; 4]> = f.gt.iter().map(|g| g.tlwh).collect();
        let brute = occlusion::visibility_brute_force(&boxes, 640, 480);
        for (g, b) in f.gt.iter().zip(&brute) {
            assert!(
                (g.visibility - b).abs() < 1e-4,
                "id {}: {} vs {b}",
                g.id,
                g.visibility
            );
        }
        assert!(brute.iter().filter(|&&v| v < 0.5).count() > 20);
    }
}

#[test]
fn camera_warp_moves_the_boxes_as_it_says() {
    for camera in [CameraMotion::Shake, CameraMotion::Pan] {
        let seq = simulate(&SynthConfig {
            camera,
            crowd: CrowdConfig {
                static_fraction: 1.0,
                flow_fraction: 0.0,
                hotspot_fraction: 0.0,
                ..Default::default()
            },
            detector: DetectorConfig {
                jitter: 0.0,
                ..Default::default()
            },
            ..config(300, 30, 8)
        })
        .unwrap();
        let centre = |b: &[f32; 4]| (b[0] + b[2] / 2.0, b[1] + b[3] / 2.0);
        let mut checked = 0;
        let mut moved = 0.0f32;
        for pair in seq.frames.windows(2) {
            let (prev, cur) = (&pair[0], &pair[1]);
            let w = cur.warp;
            let before: HashMap<u64, [f32; 4]> = prev.gt.iter().map(|g| (g.id, g.tlwh)).collect();
            for (b, id) in cur.det_tlwh.iter().zip(&cur.det_ids) {
                let Some(old) = before.get(id) else { continue };
                let (x, y) = centre(old);
                let glam::Vec2 { x: wx, y: wy } = w.transform_point2(glam::vec2(x, y));
                let (cx, cy) = centre(b);
                assert!(
                    (wx - cx).abs() < 0.02 && (wy - cy).abs() < 0.02,
                    "{camera}: frame {} id {id}: warped ({wx}, {wy}) vs ({cx}, {cy})",
                    cur.frame
                );
                moved += (x - cx).abs() + (y - cy).abs();
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        assert!(
            moved / checked as f32 > 0.3,
            "{camera}: the camera must move"
        );
    }
}

#[test]
fn bytetrack_scores_well_and_worse_as_density_rises() {
    let backend = SharedBackend::cpu();
    let hota = |objects| {
        let seq = simulate(&SynthConfig {
            width: Some(1920),
            height: Some(1080),
            ..config(objects, 60, 21)
        })
        .unwrap();
        let mut t = trackers::build(TrackerKind::ByteTrack, None, seq.fps, &backend).unwrap();
        let rows = trackers::run_sequence(t.as_mut(), &seq.detections()).unwrap();
        seq.evaluate(&rows, Benchmark::Mot17)
            .unwrap()
            .field("HOTA")
            .unwrap()
    };
    let h: Vec<f64> = [200, 800, 2000].into_iter().map(hota).collect();
    eprintln!("ByteTrack HOTA at 200 / 800 / 2000 people in 1920x1080: {h:?}");
    assert!(h[0] > 60.0, "{h:?}");
    assert!(h[0] > h[1] + 3.0 && h[1] > h[2] + 3.0, "{h:?}");
}

#[test]
fn detector_scores_misses_and_embeddings_depend_on_occlusion() {
    let seq = simulate(&SynthConfig {
        width: Some(1920),
        height: Some(1080),
        embedding_dim: 32,
        ..config(1200, 12, 6)
    })
    .unwrap();
    let dim = 32;
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let (mut visible, mut occluded, mut fp) = (Vec::new(), Vec::new(), Vec::new());
    // Detection rate by visibility band: [0, 0.2), [0.8, 1].
    let (mut found, mut total) = ([0usize; 2], [0usize; 2]);
    let mut same = Vec::new();
    let mut other = Vec::new();
    let mut last: HashMap<u64, Vec<f32>> = HashMap::new();
    let mut prev_id = 0;
    for f in &seq.frames {
        let vis: HashMap<u64, f32> = f.gt.iter().map(|g| (g.id, g.visibility)).collect();
        for g in &f.gt {
            let band = match g.visibility {
                v if v < 0.2 => 0,
                v if v >= 0.8 => 1,
                _ => continue,
            };
            total[band] += 1;
            found[band] += usize::from(f.det_ids.contains(&g.id));
        }
        for (k, (&id, &s)) in f.det_ids.iter().zip(&f.det_scores).enumerate() {
            let row = f.embeddings[k * dim..(k + 1) * dim].to_vec();
            if id == 0 {
                fp.push(s);
                continue;
            }
            match vis[&id] {
                v if v >= 0.8 => visible.push(s),
                v if v < 0.4 => occluded.push(s),
                _ => {}
            }
            if vis[&id] >= 0.8 {
                let dot = |a: &[f32]| a.iter().zip(&row).map(|(x, y)| x * y).sum::<f32>();
                if let Some(prev) = last.get(&id) {
                    same.push(dot(prev));
                }
                // Against a person seen earlier (the previous visible detection's person).
                if let Some(o) = last.get(&prev_id).filter(|_| prev_id != id) {
                    other.push(dot(o));
                }
                prev_id = id;
                last.insert(id, row);
            }
        }
    }
    let (mv, mo, mf) = (median(visible.clone()), median(occluded), median(fp));
    let rate = |b: usize| found[b] as f64 / total[b] as f64;
    let (ms, mc) = (median(same.clone()), median(other.clone()));
    eprintln!(
        "median scores: visible {mv}, occluded {mo}, false positives {mf}; detected: {:.3} of \
         visibility >= 0.8, {:.3} below 0.2; cosine same {ms}, other {mc}",
        rate(1),
        rate(0)
    );
    assert!(
        (0.8..0.95).contains(&mv),
        "visible people's median score {mv}"
    );
    let in_band = visible.iter().filter(|s| (0.5..=0.96).contains(*s)).count();
    assert!(in_band as f64 > 0.9 * visible.len() as f64);
    assert!(mo < mv - 0.2, "occluded {mo} vs visible {mv}");
    assert!(mf < 0.3, "false positives' median score {mf}");
    assert!(rate(1) > 0.9 && rate(0) < 0.3, "{} {}", rate(1), rate(0));
    assert!(ms > 0.85 && mc < 0.6 && mc > 0.2, "same {ms}, other {mc}");
}

#[test]
fn perspective_makes_far_people_smaller() {
    let mean_heights = |perspective| {
        let seq = simulate(&SynthConfig {
            crowd: CrowdConfig {
                perspective,
                ..Default::default()
            },
            ..config(600, 2, 3)
        })
        .unwrap();
        let (mut top, mut bottom) = (Vec::new(), Vec::new());
        for g in &seq.frames[1].gt {
            let foot = g.tlwh[1] + g.tlwh[3];
            if foot < seq.height as f32 / 3.0 {
                top.push(g.tlwh[3]);
            } else if foot > 2.0 * seq.height as f32 / 3.0 {
                bottom.push(g.tlwh[3]);
            }
        }
        let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
        (mean(&top), mean(&bottom))
    };
    let (t0, b0) = mean_heights(0.0);
    let (t1, b1) = mean_heights(0.6);
    eprintln!("mean heights top / bottom third: {t0} / {b0} flat, {t1} / {b1} with perspective");
    assert!((t0 / b0 - 1.0).abs() < 0.15, "{t0} {b0}");
    assert!(t1 < 0.6 * b1, "{t1} {b1}");
}

#[test]
fn rendered_frames_feed_track_source() {
    let Some(model) = common::shared_path("models/yolov8n_int8.onnx") else {
        return;
    };
    if !common::ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("synth");
    let o = common::crowdsort(&[
        "synth",
        "--objects",
        "12",
        "--frames",
        "4",
        "--width",
        "640",
        "--height",
        "360",
        "--seed",
        "3",
        "--camera",
        "shake",
        "--render",
        "--name",
        "R",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::ok(&o);
    let res = dir.path().join("res");
    let ann = dir.path().join("ann");
    let o = common::crowdsort(&[
        "track",
        "--source",
        out.join("R").to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--tracker",
        "bytetrack",
        "--out",
        res.to_str().unwrap(),
        "--save-frames",
        ann.to_str().unwrap(),
    ]);
    common::ok(&o);
    // Named by seqinfo.ini, one annotated frame per frame.
    assert!(res.join("R.txt").is_file());
    assert_eq!(io::list_images(&ann).unwrap().len(), 4);
    // YOLO sees the figures as people: some person boxes overlap the ground truth.
    let o = common::crowdsort(&[
        "detect",
        "--source",
        out.join("R/img1/000001.jpg").to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--conf",
        "0.2",
        "--json",
        dir.path().join("d.json").to_str().unwrap(),
    ]);
    common::ok(&o);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("d.json")).unwrap()).unwrap();
    let found = json[0]["boxes"].as_array().unwrap().len();
    eprintln!("YOLO finds {found} people at conf 0.2 in a rendered frame of about 12 people");
    assert!(
        found >= 3,
        "{found} people found by YOLO on the rendered frame"
    );
}

#[test]
fn packing_divides_the_scene_sides_by_the_root_of_the_density() {
    // 1,200 people by the default rule: 3840 x 2160; four times as dense, half the sides.
    let mut cfg = config(1200, 2, 0);
    assert_eq!(cfg.scene_size().unwrap(), (3840, 2160));
    cfg.pack(4.0).unwrap();
    assert_eq!(cfg.scene_size().unwrap(), (1920, 1080));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = config(1200, 2, 0).pack(bad).unwrap_err().to_string();
        assert!(err.contains("density"), "{err}");
    }
}
