//! Behaviour tests of DeepSORT and StrongSORT on small synthetic scenes.

use super::{DeepSort, DeepSortConfig};
use crate::trackers::strongsort::{StrongSort, StrongSortConfig};
use crate::trackers::{AssociationMode, Detections, EmbedFilter, FrameInput, TrackOutput, Tracker};

/// Two people walking right, 40x100 boxes, with orthogonal embeddings.
fn scene(frame: u32, shift: f32) -> (Vec<[f32; 4]>, Vec<f32>, Vec<f32>) {
    let x = 3.0 * frame as f32 + shift;
    let boxes = vec![
        [100.0 + x, 50.0, 40.0, 100.0],
        [400.0 + x, 60.0, 40.0, 100.0],
    ];
    (boxes, vec![0.9, 0.85], vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
}

fn step(
    t: &mut dyn Tracker,
    frame: u32,
    dets: &(Vec<[f32; 4]>, Vec<f32>, Vec<f32>),
    warp: Option<glam::Mat3>,
) -> Vec<TrackOutput> {
    let input = FrameInput {
        frame,
        detections: Detections {
            tlwh: &dets.0,
            scores: &dets.1,
            embeddings: Some(&dets.2),
            embedding_dim: dets.2.len() / dets.0.len().max(1),
        },
        warp,
    };
    t.update(&input).unwrap()
}

fn ids(out: &[TrackOutput]) -> Vec<u64> {
    let mut v: Vec<u64> = out.iter().map(|o| o.id).collect();
    v.sort_unstable();
    v
}

fn trackers() -> Vec<Box<dyn Tracker>> {
    vec![
        Box::new(DeepSort::new(&DeepSortConfig::default()).unwrap()),
        Box::new(StrongSort::new(&StrongSortConfig::default()).unwrap()),
    ]
}

#[test]
fn confirms_after_n_init_and_keeps_ids() {
    for mut t in trackers() {
        let mut seen = Vec::new();
        for f in 1..=12 {
            seen.push(ids(&step(t.as_mut(), f, &scene(f, 0.0), None)));
        }
        assert!(seen[0].is_empty() && seen[1].is_empty(), "{}", t.name());
        for s in &seen[2..] {
            assert_eq!(s, &[1, 2], "{}", t.name());
        }
    }
}

#[test]
fn empty_frames_coast_then_stop_reporting() {
    for mut t in trackers() {
        for f in 1..=5 {
            step(t.as_mut(), f, &scene(f, 0.0), None);
        }
        let empty = FrameInput {
            frame: 6,
            detections: Detections {
                tlwh: &[],
                scores: &[],
                embeddings: None,
                embedding_dim: 0,
            },
            warp: None,
        };
        // One missed frame is still reported (predicted box), the next is not.
        assert_eq!(ids(&t.update(&empty).unwrap()), [1, 2]);
        assert!(
            t.update(&FrameInput { frame: 7, ..empty })
                .unwrap()
                .is_empty()
        );
        // The tracks survive the gap and pick their detections up again.
        for f in 8..=9 {
            assert_eq!(ids(&step(t.as_mut(), f, &scene(f, 0.0), None)), [1, 2]);
        }
    }
}

#[test]
fn reset_restarts_ids_and_runs_are_deterministic() {
    for mut t in trackers() {
        let run = |t: &mut dyn Tracker| -> Vec<Vec<TrackOutput>> {
            (1..=8).map(|f| step(t, f, &scene(f, 0.0), None)).collect()
        };
        let first = run(t.as_mut());
        t.reset();
        assert_eq!(run(t.as_mut()), first, "{}", t.name());
    }
}

#[test]
fn missing_embeddings_are_an_error() {
    // None, a length that is not one row per detection, and rows of no dimension.
    let cases: [(Option<&[f32]>, usize); 4] = [
        (None, 0),
        (Some(&[1.0, 0.0, 0.0, 0.0]), 3),
        (Some(&[1.0, 0.0]), 3),
        (Some(&[]), 0),
    ];
    for mut t in trackers() {
        for (embeddings, embedding_dim) in cases {
            let input = FrameInput {
                frame: 1,
                detections: Detections {
                    tlwh: &[[0.0, 0.0, 10.0, 20.0]],
                    scores: &[0.9],
                    embeddings,
                    embedding_dim,
                },
                warp: None,
            };
            let err = t.update(&input).unwrap_err().to_string();
            assert!(
                err.contains("embedding") && err.contains("1 detection"),
                "{err}"
            );
        }
    }
}

#[test]
fn camera_warp_keeps_ids_through_a_camera_jump() {
    const JUMP: f32 = 60.0;
    let shift = glam::Mat3::from_translation(glam::vec2(JUMP, 0.0));
    for ecc in [true, false] {
        let cfg = StrongSortConfig {
            ecc,
            ..Default::default()
        };
        let mut t = StrongSort::new(&cfg).unwrap();
        for f in 1..=6 {
            step(&mut t, f, &scene(f, 0.0), None);
        }
        let after = ids(&step(&mut t, 7, &scene(7, JUMP), Some(shift)));
        let after = [after, ids(&step(&mut t, 8, &scene(8, JUMP), None))];
        if ecc {
            assert_eq!(after, [vec![1, 2], vec![1, 2]]);
        } else {
            // Without compensation the jump breaks the Mahalanobis gate and the IoU match.
            assert_ne!(after[1], vec![1, 2]);
        }
    }
}

#[test]
fn low_scores_are_ignored() {
    let mut t = DeepSort::new(&DeepSortConfig::default()).unwrap();
    let (boxes, _, emb) = scene(1, 0.0);
    for f in 1..=5 {
        let dets = (boxes.clone(), vec![0.5, 0.79], emb.clone());
        assert!(step(&mut t, f, &dets, None).is_empty());
    }
}

#[test]
fn stages_and_configs() {
    for t in trackers() {
        let s = t.stages();
        assert_eq!(s.len(), 2, "{}", t.name());
        assert_eq!(s[1].threshold, 0.7);
    }
    let ds = DeepSort::new(&DeepSortConfig::default()).unwrap();
    assert_eq!(ds.stages()[0].threshold, 0.2);
    let ss = StrongSort::new(&StrongSortConfig::default()).unwrap();
    assert_eq!(ss.stages()[0].name, "appearance");
    let cfg: StrongSortConfig = toml::from_str("max_age = 10\ncascade = true").unwrap();
    assert_eq!((cfg.max_age, cfg.cascade, cfg.n_init), (10, true, 3));
    assert!(toml::from_str::<DeepSortConfig>("max_agee = 1").is_err());
    let bad = StrongSortConfig {
        mc_lambda: 1.5,
        ..Default::default()
    };
    assert!(StrongSort::new(&bad).is_err());
    let bad = DeepSortConfig {
        max_cosine_distance: f32::NAN,
        ..Default::default()
    };
    assert!(DeepSort::new(&bad).is_err());
}

#[test]
fn deleting_a_track_keeps_the_others_boxes() {
    let cfg = DeepSortConfig {
        max_age: 2,
        ..Default::default()
    };
    let mut t = DeepSort::new(&cfg).unwrap();
    let three = |f: u32, keep_first: bool| {
        let (mut b, mut s, mut e) = scene(f, 0.0);
        b.push([700.0 + 3.0 * f as f32, 40.0, 50.0, 120.0]);
        s.push(0.95);
        e.extend([0.0, 0.0, 1.0]);
        if !keep_first {
            b.remove(0);
            s.remove(0);
            e.drain(..3);
        }
        (b, s, e)
    };
    for f in 1..=5 {
        step(&mut t, f, &three(f, true), None);
    }
    for f in 6..=12 {
        let dets = three(f, false);
        let out = step(&mut t, f, &dets, None);
        // Ids follow the score order of frame 1: the removed box (0.9) is track 2. It coasts
        // for one frame and is deleted once missed more than max_age times.
        assert_eq!(ids(&out), if f == 6 { vec![1, 2, 3] } else { vec![1, 3] });
        for o in out.iter().filter(|o| o.id != 2) {
            let near = dets.0.iter().any(|b| (b[0] - o.tlwh[0]).abs() < 5.0);
            assert!(near, "frame {f}: {o:?}");
        }
    }
}

#[test]
fn names_embed_filters_and_association_modes() {
    let mut ds = DeepSort::new(&DeepSortConfig {
        min_confidence: 0.3,
        min_detection_height: 20.0,
        ..Default::default()
    })
    .unwrap();
    let mut ss = StrongSort::new(&StrongSortConfig {
        min_confidence: 0.3,
        min_detection_height: 20.0,
        ..Default::default()
    })
    .unwrap();
    // Both paths give the same tracks, so the mode is read where it is kept.
    for mode in [AssociationMode::Sparse, AssociationMode::Dense] {
        ds.set_association(mode);
        ss.set_association(mode);
        assert_eq!((ds.engine.mode, ss.engine.mode), (mode, mode));
    }
    let filter = EmbedFilter {
        min_score: 0.3,
        min_height: 20.0,
    };
    for (t, name) in [(&ds as &dyn Tracker, "deepsort"), (&ss, "strongsort")] {
        assert_eq!(t.name(), name);
        assert_eq!(t.appearance(), Some(filter), "{name}");
    }
}

/// The embeddings of `scene` padded to four dimensions.
fn scene4(frame: u32) -> (Vec<[f32; 4]>, Vec<f32>, Vec<f32>) {
    let (boxes, scores, _) = scene(frame, 0.0);
    (boxes, scores, vec![0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
}

#[test]
fn a_new_embedding_dimension_starts_the_galleries_afresh() {
    // A track's stored embeddings of another length count as none (cost 1, or no bank
    // entry): the appearance stage cannot match it, the IoU stage does, and the gallery
    // starts again from the new embedding. Both paths agree.
    let mut runs = Vec::new();
    for mode in [AssociationMode::Dense, AssociationMode::Sparse] {
        let mut by_tracker = Vec::new();
        for mut t in trackers() {
            t.set_association(mode);
            let mut frames = Vec::new();
            for f in 1..=12 {
                let out = if f <= 5 {
                    step(t.as_mut(), f, &scene(f, 0.0), None)
                } else {
                    step(t.as_mut(), f, &scene4(f), None)
                };
                if f >= 3 {
                    assert_eq!(ids(&out), [1, 2], "{} {mode:?} frame {f}", t.name());
                }
                frames.push(out);
            }
            // StrongSORT's EMA keeps one embedding per track; DeepSORT's bank starts again at
            // the new length (its 7 hits each).
            let want = if t.name() == "strongsort" { 2 } else { 14 };
            assert_eq!(t.state_size().samples, want, "{} {mode:?}", t.name());
            by_tracker.push(frames);
        }
        runs.push(by_tracker);
    }
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn tiny_boxes_are_matched_by_appearance_on_both_paths() {
    // Boxes 1 x 2 px, as in aerial crowds, drifting 0.2 px a frame, under tight gates.
    // With an IoU limit of 0.01 only a still box passes the IoU stage (frame 2, where
    // the tracks confirm with `n_init = 1`); after that only the appearance cascade keeps ids.
    let frame = |f: u32| {
        let x = 100.0 + 0.2 * f.saturating_sub(2) as f32;
        let boxes = vec![[x, 50.0, 1.0, 2.0], [x + 40.0, 80.0, 1.0, 2.0]];
        (boxes, vec![0.9; 2], vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    };
    let cfg = DeepSortConfig {
        max_iou_distance: 0.01,
        n_init: 1,
        ..Default::default()
    };
    let mut runs = Vec::new();
    for mode in [AssociationMode::Dense, AssociationMode::Sparse] {
        let mut t = DeepSort::new(&cfg).unwrap();
        t.set_association(mode);
        let out: Vec<_> = (1..=20).map(|f| step(&mut t, f, &frame(f), None)).collect();
        for (f, o) in out.iter().enumerate().skip(1) {
            assert_eq!(ids(o), [1, 2], "{mode:?} frame {}", f + 1);
        }
        runs.push(out);
    }
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn a_gate_under_a_pixel_tall_finds_a_detection_above_the_centre_on_both_paths() {
    // A 0.5 x 1 px track missed for 3 frames: its gate reaches about 0.85 px above and below
    // the predicted centre (y = 500.5). The detection that comes back lies 0.78 px higher,
    // inside the gate, wholly above the centre; a neighbour 3 px to the right (another
    // embedding, outside the gate) keeps the grid's cells at 1 px. Only the appearance
    // cascade can match a track missed for more than one frame, so the id is kept only if
    // the sparse query box spans the gate's upper half as well as its lower one.
    let cfg = DeepSortConfig {
        max_iou_distance: 0.01,
        n_init: 1,
        ..Default::default()
    };
    let seen = (vec![[100.0, 500.0, 0.5, 1.0]], vec![0.9], vec![1.0, 0.0]);
    let back = (
        vec![[100.0, 499.22, 0.5, 1.0], [103.0, 497.25, 0.5, 1.0]],
        vec![0.9, 0.9],
        vec![1.0, 0.0, 0.0, 1.0],
    );
    let mut runs = Vec::new();
    for mode in [AssociationMode::Dense, AssociationMode::Sparse] {
        let mut t = DeepSort::new(&cfg).unwrap();
        t.set_association(mode);
        step(&mut t, 1, &seen, None);
        assert_eq!(ids(&step(&mut t, 2, &seen, None)), [1], "{mode:?}");
        for f in 3..6 {
            step(&mut t, f, &(vec![], vec![], vec![]), None);
        }
        let out = step(&mut t, 6, &back, None);
        assert_eq!(ids(&out), [1], "{mode:?}");
        runs.push(out);
    }
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn a_cascade_level_takes_its_own_costs_from_the_frames_in_its_order() {
    use super::sparse::Levels;
    use crate::association::sparse::{Entry, SparseCosts};
    let e = |row: u32, col: u32, cost: f64| Entry { row, col, cost };
    // Tracks 4, 1 and 7 against the frame's 5 detections.
    let full = SparseCosts {
        rows: 3,
        cols: 5,
        entries: vec![
            e(0, 0, 0.1),
            e(0, 3, 0.2),
            e(0, 4, 0.3),
            e(1, 2, 0.4),
            e(2, 0, 0.5),
            e(2, 4, 0.6),
        ],
    };
    // A level of tracks 7 and 4 (track 9 has no costs) against detections 4, 0 and 2.
    let levels = Levels::new(&full, &[4, 1, 7]);
    let triples = |c: &SparseCosts| -> Vec<(u32, u32, f64)> {
        c.entries.iter().map(|x| (x.row, x.col, x.cost)).collect()
    };
    let level = levels.level(&[7, 9, 4], &[4, 0, 2]);
    assert_eq!((level.rows, level.cols), (3, 3));
    assert_eq!(
        triples(&level),
        [(0, 0, 0.6), (0, 1, 0.5), (2, 0, 0.3), (2, 1, 0.1)],
        "rows in the level's order, columns ascending, detection 3 left out"
    );
    // A later level from the same index: track 1 alone, detections 2 and 3.
    let later = levels.level(&[1], &[2, 3]);
    assert_eq!((later.rows, later.cols), (1, 2));
    assert_eq!(triples(&later), [(0, 0, 0.4)]);
}
