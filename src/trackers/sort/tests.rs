use super::*;
use crate::trackers::Detections;

fn step(t: &mut dyn Tracker, boxes: &[[f32; 4]]) -> Vec<TrackOutput> {
    let scores = vec![0.9; boxes.len()];
    let input = FrameInput {
        frame: 1,
        detections: Detections {
            tlwh: boxes,
            scores: &scores,
            embeddings: None,
            embedding_dim: 0,
        },
        warp: None,
    };
    t.update(&input).unwrap()
}

/// Two objects moving in opposite directions, `n` frames.
fn scene(n: usize) -> Vec<Vec<[f32; 4]>> {
    (0..n)
        .map(|k| {
            let k = k as f32;
            vec![
                [100.0 + 3.0 * k, 200.0, 40.0, 90.0],
                [600.0 - 2.0 * k, 180.0 + k, 50.0, 110.0],
            ]
        })
        .collect()
}

#[test]
fn empty_frames_give_nothing() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    for _ in 0..5 {
        assert!(step(&mut t, &[]).is_empty());
    }
    let out = step(&mut t, &[[1.0, 2.0, 30.0, 60.0]]);
    assert!(
        out.is_empty(),
        "frame 6 > min_hits: a new track is unconfirmed"
    );
}

#[test]
fn linear_motion_keeps_one_id() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    let mut ids = Vec::new();
    for k in 0..60 {
        let out = step(&mut t, &[[10.0 + 4.0 * k as f32, 50.0, 40.0, 80.0]]);
        assert_eq!(out.len(), 1, "frame {k}");
        ids.push(out[0].id);
        assert!((out[0].tlwh[0] - (10.0 + 4.0 * k as f32)).abs() < 2.0);
    }
    assert!(ids.iter().all(|&i| i == 1));
}

#[test]
fn reset_restarts_ids() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    let first: Vec<_> = scene(5).iter().map(|f| step(&mut t, f)).collect();
    t.reset();
    assert_eq!(t.state_size().tracks, 0);
    let out = step(&mut t, &scene(1)[0]);
    let mut ids: Vec<u64> = out.iter().map(|o| o.id).collect();
    ids.sort_unstable();
    assert_eq!(ids, vec![1, 2]);
    // The run after a reset is the first run again, boxes and all.
    t.reset();
    let again: Vec<_> = scene(5).iter().map(|f| step(&mut t, f)).collect();
    assert_eq!(again, first);
}

/// One track from frame 1, then an empty frame 2 under `warp`: the tracks left.
fn tracks_after_warp(warp: glam::Mat3) -> usize {
    let cfg = SortConfig {
        cmc: true,
        ..SortConfig::default()
    };
    let mut t = Sort::new(cfg).unwrap();
    step(&mut t, &[[20.0, 30.0, 40.0, 80.0]]);
    let input = FrameInput {
        frame: 2,
        detections: Detections {
            tlwh: &[],
            scores: &[],
            embeddings: None,
            embedding_dim: 0,
        },
        warp: Some(warp),
    };
    t.update(&input).unwrap();
    t.state_size().tracks
}

#[test]
fn tracks_whose_warped_box_has_no_area_are_dropped() {
    // The official code drops a track whose predicted box has a NaN (`sqrt(s * r)` of a
    // non-positive product): a warp to a vertical line leaves `s = r = 0`.
    let line = glam::Mat3::from_diagonal(glam::vec3(0.0, 1.0, 1.0));
    assert_eq!(tracks_after_warp(line), 0);
    // A mirror makes `s` and `r` negative, their product (`w^2`) positive: the track stays.
    let mirror = glam::Mat3::from_cols_array(&[-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 200.0, 0.0, 1.0]);
    assert_eq!(tracks_after_warp(mirror), 1);
    assert_eq!(tracks_after_warp(glam::Mat3::IDENTITY), 1);
}

#[test]
fn runs_are_deterministic() {
    let run = || {
        let mut t = Sort::new(SortConfig::default()).unwrap();
        scene(40)
            .iter()
            .map(|f| step(&mut t, f))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn unconfirmed_tracks_are_not_reported() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    let a = [100.0, 100.0, 40.0, 80.0];
    for _ in 0..5 {
        assert_eq!(step(&mut t, &[a]).len(), 1);
    }
    let b = [500.0, 100.0, 40.0, 80.0];
    // The new track's hit streak is 0, 1, 2 in its first three frames, 3 in the fourth.
    for k in 0..4 {
        let out = step(&mut t, &[a, b]);
        assert_eq!(out.len(), if k < 3 { 1 } else { 2 }, "frame {k}");
    }
}

#[test]
fn a_missed_frame_deletes_the_track_with_max_age_1() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    let a = [100.0, 100.0, 40.0, 80.0];
    for _ in 0..5 {
        step(&mut t, &[a]);
    }
    step(&mut t, &[]);
    step(&mut t, &[]);
    let out = step(&mut t, &[a]);
    assert!(out.is_empty());
    assert!(t.tracks.len() == 1 && t.tracks[0].id == 2);
}

#[test]
fn association_shortcut_and_rejection() {
    // One-to-one above threshold: taken as is.
    let iou = [0.9, 0.0, 0.0, 0.5];
    let a = associate(&iou, 2, 2, 0.3, || unreachable!()).unwrap();
    assert_eq!(a.matches, vec![(0, 0), (1, 1)]);
    // Solver path, then a low-IoU pair is rejected and listed after the never-assigned ones.
    let iou = [0.5, 0.4, 0.0, 0.05, 0.0, 0.02];
    let cost: Vec<f64> = iou.iter().map(|&v| -f64::from(v)).collect();
    let a = associate(&iou, 2, 3, 0.3, || cost).unwrap();
    assert_eq!(a.matches, vec![(0, 0)]);
    assert_eq!(a.unmatched_dets, vec![1]);
    assert_eq!(a.unmatched_tracks, vec![1, 2]);
    let a = associate(&[], 3, 0, 0.3, || unreachable!()).unwrap();
    assert_eq!(a.unmatched_dets, vec![0, 1, 2]);
}

#[test]
fn the_sparse_path_needs_a_positive_threshold() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    t.set_association(AssociationMode::Sparse);
    assert!(t.sparse_path(3, 4));
    t.set_association(AssociationMode::Dense);
    assert!(!t.sparse_path(3, 4));
    t.set_association(AssociationMode::Auto);
    assert!(!t.sparse_path(3, 4) && t.sparse_path(100, 100));
    let mut zero = Sort::new(SortConfig {
        iou_threshold: 0.0,
        ..SortConfig::default()
    })
    .unwrap();
    zero.set_association(AssociationMode::Sparse);
    assert!(
        !zero.sparse_path(100, 100),
        "a pair without overlap may be kept"
    );
}

#[test]
fn stages_and_config() {
    let t = Sort::new(SortConfig::default()).unwrap();
    assert_eq!(t.name(), "sort");
    let s = t.stages();
    assert_eq!(s.len(), 1);
    assert!((s[0].threshold - 0.7).abs() < 1e-6);
    let cfg: SortConfig = toml::from_str("max_age = 2").unwrap();
    assert_eq!((cfg.max_age, cfg.min_hits), (2, 3));
    assert_eq!(Sort::new(cfg.clone()).unwrap().config(), &cfg);
    assert!(toml::from_str::<SortConfig>("maxage = 2").is_err());
    assert!(
        Sort::new(SortConfig {
            iou_threshold: 2.0,
            ..SortConfig::default()
        })
        .is_err()
    );
}

#[test]
fn mismatched_scores_are_an_error() {
    let mut t = Sort::new(SortConfig::default()).unwrap();
    let input = FrameInput {
        frame: 1,
        detections: Detections {
            tlwh: &[[0.0, 0.0, 1.0, 1.0]],
            scores: &[],
            embeddings: None,
            embedding_dim: 0,
        },
        warp: None,
    };
    assert!(t.update(&input).is_err());
}
