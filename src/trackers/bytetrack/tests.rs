//! Unit tests of ByteTrack's frame procedure on small synthetic scenes.

use super::*;
use crate::trackers::filter::OutputFilter;

fn frame<'a>(n: u32, tlwh: &'a [[f32; 4]], scores: &'a [f32]) -> FrameInput<'a> {
    FrameInput {
        frame: n,
        detections: Detections {
            tlwh,
            scores,
            embeddings: None,
            embedding_dim: 0,
        },
        warp: None,
    }
}

fn tracker() -> ByteTrack {
    ByteTrack::new(ByteTrackConfig::default(), 30.0).unwrap()
}

/// Runs `frames` of (boxes, scores) and returns each frame's outputs.
fn run(t: &mut ByteTrack, frames: &[(Vec<[f32; 4]>, Vec<f32>)]) -> Vec<Vec<TrackOutput>> {
    frames
        .iter()
        .enumerate()
        .map(|(k, (b, s))| t.update(&frame(k as u32 + 1, b, s)).unwrap())
        .collect()
}

/// Two objects moving right at 3 px/frame, 40 frames.
fn two_walkers() -> Vec<(Vec<[f32; 4]>, Vec<f32>)> {
    (0..40)
        .map(|k| {
            let x = 3.0 * k as f32;
            (
                vec![
                    [100.0 + x, 50.0, 40.0, 100.0],
                    [600.0 - x, 300.0, 50.0, 120.0],
                ],
                vec![0.9, 0.8],
            )
        })
        .collect()
}

#[test]
fn empty_frames_report_nothing() {
    let mut t = tracker();
    for n in 1..=5 {
        assert!(t.update(&frame(n, &[], &[])).unwrap().is_empty());
    }
}

#[test]
fn linear_object_keeps_one_id() {
    let mut t = tracker();
    let frames: Vec<_> = (0..60)
        .map(|k| (vec![[10.0 + 4.0 * k as f32, 20.0, 30.0, 80.0]], vec![0.95]))
        .collect();
    let outs = run(&mut t, &frames);
    for (k, o) in outs.iter().enumerate() {
        assert_eq!(o.len(), 1, "frame {}", k + 1);
        assert_eq!(o[0].id, 1);
    }
    let last = outs.last().unwrap()[0].tlwh;
    assert!((last[0] - (10.0 + 4.0 * 59.0)).abs() < 1.0, "{last:?}");
}

#[test]
fn reset_restarts_ids_and_runs_are_deterministic() {
    let mut t = tracker();
    let a = run(&mut t, &two_walkers());
    let ids: Vec<u64> = a[0].iter().map(|o| o.id).collect();
    assert_eq!(ids, [1, 2]);
    t.reset();
    let b = run(&mut t, &two_walkers());
    assert_eq!(a, b);
    let mut fresh = tracker();
    assert_eq!(run(&mut fresh, &two_walkers()), a);
}

#[test]
fn low_score_detections_never_start_tracks() {
    let mut t = tracker();
    // Between low_thresh and track_thresh, and high but below det_thresh (0.7).
    for s in [0.3, 0.65] {
        t.reset();
        let frames: Vec<_> = (0..10)
            .map(|k| (vec![[10.0 + k as f32, 20.0, 30.0, 80.0]], vec![s]))
            .collect();
        assert!(run(&mut t, &frames).iter().all(Vec::is_empty), "score {s}");
    }
}

#[test]
fn a_score_at_the_new_track_threshold_starts_a_track() {
    let mut t = tracker();
    let at = t.thresholds.new_track;
    let b = [[10.0, 20.0, 30.0, 80.0]];
    // Official: `if track.score < self.det_thresh: continue`.
    assert_eq!(t.update(&frame(1, &b, &[at])).unwrap().len(), 1);
    t.reset();
    let below = f32::from_bits(at.to_bits() - 1);
    assert!(t.update(&frame(1, &b, &[below])).unwrap().is_empty());
    assert_eq!(t.state_size().tracks, 0);
}

#[test]
fn state_size_counts_tracks_and_lost_ones() {
    // 3 fps: lost tracks are kept int(3 / 30 * 30) = 3 frames.
    let mut t = ByteTrack::new(ByteTrackConfig::default(), 3.0).unwrap();
    let size = |t: &ByteTrack| {
        let s = t.state_size();
        (s.tracks, s.lost, s.samples)
    };
    run(&mut t, &two_walkers()[..1]);
    assert_eq!(size(&t), (2, 0, 0));
    t.update(&frame(2, &[], &[])).unwrap();
    assert_eq!(size(&t), (2, 2, 0));
    for n in 3..7 {
        t.update(&frame(n, &[], &[])).unwrap();
    }
    assert_eq!(size(&t), (0, 0, 0));
}

#[test]
fn low_score_detections_extend_tracks() {
    let mut t = tracker();
    let mut frames: Vec<_> = (0..10)
        .map(|k| (vec![[10.0 + 2.0 * k as f32, 20.0, 30.0, 80.0]], vec![0.9]))
        .collect();
    frames.extend((10..15).map(|k| (vec![[10.0 + 2.0 * k as f32, 20.0, 30.0, 80.0]], vec![0.3])));
    let outs = run(&mut t, &frames);
    assert!(outs.iter().all(|o| o.len() == 1 && o[0].id == 1));
    assert_eq!(outs[14][0].score, 0.3);
}

#[test]
fn later_tracks_wait_one_frame_and_lost_tracks_come_back() {
    let mut t = tracker();
    let b = [100.0, 100.0, 40.0, 100.0];
    assert!(t.update(&frame(1, &[], &[])).unwrap().is_empty());
    // Born in frame 2: tentative, reported from frame 3 on.
    assert!(t.update(&frame(2, &[b], &[0.9])).unwrap().is_empty());
    assert_eq!(t.update(&frame(3, &[b], &[0.9])).unwrap()[0].id, 1);
    // Missed for 5 frames, then found again with its old id.
    for n in 4..9 {
        assert!(t.update(&frame(n, &[], &[])).unwrap().is_empty());
    }
    assert_eq!(t.update(&frame(9, &[b], &[0.9])).unwrap()[0].id, 1);
}

#[test]
fn the_configuration_is_the_one_given_and_its_frame_rate_wins() {
    let cfg = ByteTrackConfig {
        track_thresh: 0.55,
        track_buffer: 20,
        frame_rate: Some(15.0),
        ..Default::default()
    };
    let t = ByteTrack::new(cfg.clone(), 30.0).unwrap();
    assert_eq!(t.config(), &cfg);
    // int(15 / 30 * 20) = 10: the configured rate, not the video's 30.
    assert_eq!(t.max_frames_lost(), 10);
}

#[test]
fn the_sparse_path_needs_a_limit_of_at_most_one() {
    let mut t = tracker();
    t.set_association(AssociationMode::Sparse);
    assert!(t.sparse_path(3, 4, 0.8) && t.sparse_path(3, 4, 1.0));
    assert!(
        !t.sparse_path(3, 4, 1.01),
        "a pair without overlap would be a candidate"
    );
    t.set_association(AssociationMode::Dense);
    assert!(!t.sparse_path(3, 4, 0.8));
    t.set_association(AssociationMode::Auto);
    assert!(!t.sparse_path(3, 4, 0.8) && t.sparse_path(100, 100, 0.8));
}

#[test]
fn lost_tracks_expire_after_the_buffer() {
    // 10 fps: int(10 / 30 * 30) = 10 frames.
    let mut t = ByteTrack::new(ByteTrackConfig::default(), 10.0).unwrap();
    assert_eq!(t.max_frames_lost(), 10);
    let b = [100.0, 100.0, 40.0, 100.0];
    t.update(&frame(1, &[b], &[0.9])).unwrap();
    for n in 2..15 {
        t.update(&frame(n, &[], &[])).unwrap();
    }
    // Frames 2..=14 missed: expired at frame 12, left the lost list at frame 13.
    let o = t.update(&frame(15, &[b], &[0.9])).unwrap();
    assert!(o.is_empty(), "a new, tentative track");
    assert_eq!(t.update(&frame(16, &[b], &[0.9])).unwrap()[0].id, 2);
}

#[test]
fn output_filter_hides_but_keeps_tracking() {
    let config = ByteTrackConfig {
        filter: OutputFilter {
            min_box_area: Some(100.0),
            max_aspect: Some(1.6),
        },
        ..Default::default()
    };
    let mut t = ByteTrack::new(config, 30.0).unwrap();
    let wide = [0.0, 0.0, 200.0, 100.0];
    let tall = [400.0, 0.0, 40.0, 100.0];
    let o = t.update(&frame(1, &[wide, tall], &[0.9, 0.9])).unwrap();
    assert_eq!(o.len(), 1);
    assert_eq!(o[0].id, 2);
}

#[test]
fn bad_input_is_an_error() {
    let mut t = tracker();
    let b = [0.0, 0.0, 10.0, 10.0];
    assert!(t.update(&frame(1, &[b], &[])).is_err());
    assert!(t.update(&frame(1, &[b], &[f32::NAN])).is_err());
    assert!(
        t.update(&frame(1, &[[f32::INFINITY, 0.0, 1.0, 1.0]], &[0.9]))
            .is_err()
    );
    assert!(ByteTrack::new(ByteTrackConfig::default(), 0.0).is_err());
}

#[test]
fn stages_are_declared() {
    let s = tracker().stages();
    assert_eq!(s.len(), 3);
    assert_eq!(s[0].threshold, 0.9);
    assert_eq!(s[1].cost, "1 - IoU");
}
