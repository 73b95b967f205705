use super::*;
use crate::trackers::Detections;

fn step_scored(t: &mut OcSort, boxes: &[[f32; 4]], scores: &[f32]) -> Vec<TrackOutput> {
    let input = FrameInput {
        frame: 1,
        detections: Detections {
            tlwh: boxes,
            scores,
            embeddings: None,
            embedding_dim: 0,
        },
        warp: None,
    };
    t.update(&input).unwrap()
}

fn step(t: &mut OcSort, boxes: &[[f32; 4]]) -> Vec<TrackOutput> {
    step_scored(t, boxes, &vec![0.9; boxes.len()])
}

fn tracker() -> OcSort {
    OcSort::new(OcSortConfig::default()).unwrap()
}

fn at(k: usize) -> [f32; 4] {
    [100.0 + 3.0 * k as f32, 200.0, 40.0, 90.0]
}

#[test]
fn empty_frames_give_nothing() {
    let mut t = tracker();
    for _ in 0..5 {
        assert!(step(&mut t, &[]).is_empty());
    }
    assert!(step(&mut t, &[at(0)]).is_empty());
}

#[test]
fn linear_motion_keeps_one_id_and_reports_observations() {
    let mut t = tracker();
    for k in 0..60 {
        let out = step(&mut t, &[at(k)]);
        assert_eq!(out.len(), 1, "frame {k}");
        assert_eq!(out[0].id, 1);
        if k > 0 {
            assert_eq!(out[0].tlwh, at(k));
        }
    }
    assert!((t.tracks[0].velocity()[1] - 1.0).abs() < 1e-4);
}

#[test]
fn occlusion_gap_keeps_the_id_and_oru_restores_velocity() {
    let mut t = tracker();
    for k in 0..20 {
        step(&mut t, &[at(k)]);
    }
    for _ in 20..30 {
        assert!(step(&mut t, &[]).is_empty());
    }
    let out = step(&mut t, &[at(30)]);
    assert!(out.is_empty(), "hit streak restarts after the gap");
    for k in 31..34 {
        let out = step(&mut t, &[at(k)]);
        if k == 33 {
            assert_eq!(out.len(), 1);
            assert_eq!(out[0].id, 1);
        }
    }
    let vx = t.batch.mean(0)[4];
    assert!((vx - 3.0).abs() < 0.1, "vx {vx}");
}

#[test]
fn ocr_recovers_a_track_that_stopped_while_unseen() {
    let mut t = tracker();
    let fast = |k: usize| [100.0 + 15.0 * k as f32, 200.0, 40.0, 90.0];
    for k in 0..10 {
        step(&mut t, &[fast(k)]);
    }
    for _ in 0..4 {
        step(&mut t, &[]);
    }
    // It reappears where it was last seen; the prediction has moved 60 px on.
    for _ in 0..4 {
        step(&mut t, &[fast(9)]);
    }
    let out = step(&mut t, &[fast(9)]);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].id, 1);
    assert_eq!(t.tracks.len(), 1);
}

#[test]
fn low_scores_need_byte() {
    let cfg = OcSortConfig {
        use_byte: true,
        ..OcSortConfig::default()
    };
    for use_byte in [false, true] {
        let mut t = OcSort::new(OcSortConfig {
            use_byte,
            ..cfg.clone()
        })
        .unwrap();
        assert_eq!(t.config().use_byte, use_byte);
        for k in 0..10 {
            step(&mut t, &[at(k)]);
        }
        for k in 10..14 {
            let out = step_scored(&mut t, &[at(k)], &[0.3]);
            assert_eq!(out.len(), usize::from(use_byte), "byte {use_byte}");
        }
        assert_eq!(t.tracks.len(), 1, "low scores never start tracks");
        assert_eq!(t.stages().len(), if use_byte { 3 } else { 2 });
    }
}

#[test]
fn reset_restarts_ids_and_runs_are_deterministic() {
    let scene: Vec<Vec<[f32; 4]>> = (0..40)
        .map(|k| {
            let k = k as f32;
            vec![
                [100.0 + 3.0 * k, 200.0, 40.0, 90.0],
                [400.0 - 3.0 * k, 205.0, 42.0, 88.0],
            ]
        })
        .collect();
    let run = |t: &mut OcSort| scene.iter().map(|f| step(t, f)).collect::<Vec<_>>();
    let mut t = tracker();
    let first = run(&mut t);
    t.reset();
    let second = run(&mut t);
    assert_eq!(first, second);
    let mut ids: Vec<u64> = first[0].iter().map(|o| o.id).collect();
    ids.sort_unstable();
    assert_eq!(ids, vec![1, 2]);
}

#[test]
fn unconfirmed_tracks_are_not_reported() {
    let mut t = tracker();
    for k in 0..5 {
        step(&mut t, &[at(k)]);
    }
    let b = [800.0, 100.0, 40.0, 80.0];
    for k in 5..9 {
        let out = step(&mut t, &[at(k), b]);
        assert_eq!(out.len(), if k < 8 { 1 } else { 2 }, "frame {k}");
    }
}

#[test]
fn config_from_toml_and_similarities() {
    let cfg: OcSortConfig = toml::from_str("det_thresh = 0.5\nasso_func = \"giou\"").unwrap();
    assert_eq!(cfg.det_thresh, 0.5);
    assert_eq!(cfg.asso_func, AssoFunc::Giou);
    assert!(toml::from_str::<OcSortConfig>("thresh = 0.5").is_err());
    let a = [[0.0, 0.0, 10.0, 10.0]];
    let b = [[0.0, 0.0, 10.0, 10.0], [20.0, 0.0, 30.0, 10.0]];
    for f in AssoFunc::ALL {
        let m = f.matrix(&a, &b);
        assert!((m[0] - 1.0).abs() < 1e-6, "{f:?}");
        assert!(m[1] < 0.5 && m[1].is_finite(), "{f:?}");
    }
}

#[test]
fn bad_settings_are_errors() {
    let ok = OcSortConfig::default();
    let bad = [
        OcSortConfig {
            det_thresh: f32::NAN,
            ..ok.clone()
        },
        OcSortConfig {
            inertia: f32::INFINITY,
            ..ok.clone()
        },
        OcSortConfig {
            iou_threshold: 1.5,
            ..ok.clone()
        },
        OcSortConfig {
            iou_threshold: -0.1,
            ..ok.clone()
        },
    ];
    for cfg in bad {
        let e = OcSort::new(cfg.clone()).unwrap_err().to_string();
        assert!(e.contains("ocsort"), "{cfg:?}: {e}");
    }
    let edges = [0.0, 1.0].map(|iou_threshold| OcSortConfig {
        iou_threshold,
        ..ok.clone()
    });
    for cfg in edges {
        assert!(OcSort::new(cfg).is_ok());
    }
}

#[test]
fn name_and_stage_thresholds() {
    let t = tracker();
    assert_eq!(t.name(), "ocsort");
    let stages = t.stages();
    assert_eq!(stages.len(), 2);
    for s in &stages {
        assert!((s.threshold - 0.7).abs() < 1e-6, "{s:?}");
    }
}

/// The second rounds run only when some similarity exceeds the threshold (the official
/// `iou_left.max() > iou_threshold`): an IoU of exactly the threshold is not enough. Boxes
/// `[0, 0, 10, 10]` and `[5, 0, 15, 10]` overlap in 50 of 150: IoU 1/3, rounded as `1/3f32`.
/// Both paths: the dense matrix and the sparse pairs.
#[test]
fn second_rounds_need_a_similarity_above_the_threshold() {
    let (det, trk) = ([0.0, 0.0, 10.0, 10.0], [5.0, 0.0, 15.0, 10.0]);
    let third = 1.0f32 / 3.0;
    for mode in [AssociationMode::Dense, AssociationMode::Sparse] {
        for (thr, want) in [(third, None), (0.33, Some(vec![(0, 0)]))] {
            let mut t = OcSort::new(OcSortConfig {
                iou_threshold: thr,
                ..OcSortConfig::default()
            })
            .unwrap();
            t.set_association(mode);
            let got = t.rematch(&[det], &[trk]).unwrap();
            assert_eq!(got, want, "{mode:?}, threshold {thr}");
        }
    }
}
