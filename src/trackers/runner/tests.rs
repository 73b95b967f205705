//! The runner's framing of a sequence: file order, embeddings, the rows it reports and stops.

use super::*;
use crate::trackers::{TrackerKind, build};

fn walkers(frames: u32) -> Vec<MotRecord> {
    let mut records = Vec::new();
    for f in 1..=frames {
        for (k, y) in [(0, 10.0), (1, 200.0)] {
            let x = 10.0 + 5.0 * f64::from(f) + 100.0 * f64::from(k);
            records.push(MotRecord {
                frame: f,
                id: -1,
                x,
                y,
                w: 40.0,
                h: 80.0,
                conf: 0.9,
                class: -1,
                visibility: -1.0,
            });
        }
    }
    records
}

#[test]
fn synthetic_embeddings_are_seeded_unit_rows() {
    let mut seq = SequenceDetections::from_records(&walkers(25), 25, None).unwrap();
    let dim = 48;
    seq.set_synthetic_embeddings(dim, 7);
    assert_eq!(seq.embedding_dim, dim);
    let e = seq.embeddings.clone().unwrap();
    assert_eq!(e.len(), 50 * dim);
    for row in e.chunks(dim) {
        let norm = row.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "{norm}");
        // Spread over both signs, never a constant row.
        assert!(row.iter().any(|&v| v > 0.05) && row.iter().any(|&v| v < -0.05));
    }
    // Rows differ from one another, and the mean stays near 0 (uniform in [-0.5, 0.5)).
    assert!(
        e.chunks(dim)
            .zip(e.chunks(dim).skip(1))
            .all(|(a, b)| a != b)
    );
    let mean = e.iter().sum::<f32>() / e.len() as f32;
    assert!(mean.abs() < 0.01, "{mean}");
    seq.set_synthetic_embeddings(dim, 7);
    assert_eq!(
        seq.embeddings.as_ref(),
        Some(&e),
        "the same seed, the same rows"
    );
    seq.set_synthetic_embeddings(dim, 8);
    assert_ne!(
        seq.embeddings.as_ref(),
        Some(&e),
        "another seed, other rows"
    );
}

#[test]
fn frames_out_of_file_order_track_like_sorted_ones() {
    // Two people walking right for 6 frames.
    let records = walkers(6);
    let run = |records: &[MotRecord]| {
        let seq = SequenceDetections::from_records(records, 6, None).unwrap();
        let mut t = build(
            TrackerKind::Sort,
            None,
            30.0,
            &crate::compute::SharedBackend::cpu(),
        )
        .unwrap();
        run_sequence(t.as_mut(), &seq).unwrap()
    };
    let sorted = run(&records);
    assert!(!sorted.is_empty());
    // Interleaving the frames makes every frame's rows non-contiguous (the copying path).
    let (even, odd): (Vec<_>, Vec<_>) = records.iter().enumerate().partition(|(i, _)| i % 2 == 0);
    let shuffled: Vec<MotRecord> = even.into_iter().chain(odd).map(|(_, r)| *r).collect();
    let seq = SequenceDetections::from_records(&shuffled, 6, None).unwrap();
    assert!(seq.frames.iter().all(|rows| contiguous(rows).is_none()));
    assert_eq!(run(&shuffled), sorted);
}

/// What a [`Spy`] saw of one frame: its number, boxes, scores and embedding rows.
type Seen = (u32, Vec<[f32; 4]>, Vec<f32>, Option<Vec<f32>>);

/// A tracker that records its inputs and reports, every frame, a good box followed by boxes
/// the runner must drop (not finite, no width, no height).
#[derive(Default)]
struct Spy {
    seen: Vec<Seen>,
    resets: usize,
}

impl Tracker for Spy {
    fn name(&self) -> &'static str {
        "spy"
    }
    fn stages(&self) -> Vec<crate::trackers::StageSpec> {
        Vec::new()
    }
    fn update(&mut self, input: &FrameInput<'_>) -> Result<Vec<crate::trackers::TrackOutput>> {
        let d = &input.detections;
        let emb = d.embeddings.map(<[f32]>::to_vec);
        assert_eq!(d.embedding_dim, 3);
        self.seen
            .push((input.frame, d.tlwh.to_vec(), d.scores.to_vec(), emb));
        let f = input.frame as f32;
        let out = |id, tlwh| crate::trackers::TrackOutput {
            id,
            tlwh,
            score: 0.25 * f,
        };
        Ok(vec![
            out(7, [f, 2.0, 3.0, 4.5]),
            out(8, [f32::NAN, 2.0, 3.0, 4.0]),
            out(9, [1.0, f32::INFINITY, 3.0, 4.0]),
            out(10, [1.0, 2.0, 0.0, 4.0]),
            out(11, [1.0, 2.0, 3.0, 0.0]),
            out(12, [1.0, 2.0, -3.0, 4.0]),
            out(13, [1.0, 2.0, 3.0, -1.0]),
        ])
    }
    fn reset(&mut self) {
        self.resets += 1;
        self.seen.clear();
    }
    fn state_size(&self) -> crate::trackers::StateSize {
        crate::trackers::StateSize::default()
    }
    fn set_association(&mut self, _: crate::trackers::AssociationMode) {}
}

/// Detection row `k` of [`spied_sequence`]: its box, score and embedding.
fn detection(k: usize) -> ([f32; 4], f32, [f32; 3]) {
    let v = k as f32;
    ([v, 0.0, 10.0 + v, 20.0], 0.5 + 0.125 * v, [v, v + 0.5, -v])
}

/// Three frames (the second empty) with rows out of file order, row `k` being
/// [`detection`]`(k)`.
fn spied_sequence() -> SequenceDetections {
    let frames = [3u32, 1, 3, 1, 1];
    let records: Vec<MotRecord> = frames
        .iter()
        .enumerate()
        .map(|(k, &frame)| {
            let ([x, y, w, h], conf, _) = detection(k);
            MotRecord {
                frame,
                id: -1,
                x: x.into(),
                y: y.into(),
                w: w.into(),
                h: h.into(),
                conf: conf.into(),
                class: -1,
                visibility: -1.0,
            }
        })
        .collect();
    let mut seq = SequenceDetections::from_records(&records, 3, None).unwrap();
    seq.embeddings = Some((0..frames.len()).flat_map(|k| detection(k).2).collect());
    seq.embedding_dim = 3;
    seq
}

#[test]
fn each_frame_gets_its_own_rows_and_embeddings() {
    let seq = spied_sequence();
    let mut spy = Spy::default();
    let mut called = Vec::new();
    let rows = run_sequence_with(&mut spy, &seq, &mut |f| called.push(f)).unwrap();
    assert_eq!(spy.resets, 1);
    assert_eq!(called, [1, 2, 3]);
    let frame = |f: u32, ks: &[usize]| -> Seen {
        let dets = ks.iter().map(|&k| detection(k));
        let emb = dets.clone().flat_map(|d| d.2).collect();
        (
            f,
            dets.clone().map(|d| d.0).collect(),
            dets.map(|d| d.1).collect(),
            Some(emb),
        )
    };
    // Frame 1 is rows 1, 3, 4 (copied: not one run); frame 3 rows 0 and 2.
    let want = vec![frame(1, &[1, 3, 4]), frame(2, &[]), frame(3, &[0, 2])];
    assert_eq!(spy.seen, want);
    // Frames of one run are views: the last two rows of frame 1 alone.
    let mut tail = seq.clone();
    tail.frames[0] = vec![3, 4];
    run_sequence(&mut spy, &tail).unwrap();
    assert_eq!(spy.seen[0], frame(1, &[3, 4]));
    assert_eq!(spy.seen[2], frame(3, &[0, 2]));
    // One row a frame survives the runner's check, written as MOTChallenge rows.
    let want_rows: Vec<MotRecord> = (1..=3u32)
        .map(|f| MotRecord {
            frame: f,
            id: 7,
            x: f64::from(f),
            y: 2.0,
            w: 3.0,
            h: 4.5,
            conf: 0.25 * f64::from(f),
            class: -1,
            visibility: -1.0,
        })
        .collect();
    assert_eq!(rows, want_rows);
}

#[test]
fn a_stop_request_ends_after_its_frame() {
    let seq = spied_sequence();
    let mut spy = Spy::default();
    let stop_at = |at: u32| {
        move |f: u32| match f == at {
            true => ControlFlow::Break(()),
            false => ControlFlow::Continue(()),
        }
    };
    let (rows, ran) = run_sequence_until(&mut spy, &seq, &mut stop_at(2)).unwrap();
    assert_eq!((rows.len(), ran, spy.seen.len()), (2, 2, 2));
    let (rows, ran) = run_sequence_until(&mut spy, &seq, &mut stop_at(9)).unwrap();
    assert_eq!((rows.len(), ran, spy.seen.len(), spy.resets), (3, 3, 3, 2));
}

/// The view shortcut (the copying path gives the same frames; this is what picks it).
#[test]
fn contiguous_rows_are_one_ascending_run() {
    assert_eq!(contiguous(&[3, 4, 5]), Some(3..6));
    assert_eq!(contiguous(&[0, 1]), Some(0..2));
    assert_eq!(contiguous(&[7]), Some(7..8));
    assert_eq!(contiguous(&[]), Some(0..0));
    assert_eq!(contiguous(&[3, 5]), None);
    assert_eq!(contiguous(&[4, 3]), None);
    assert_eq!(contiguous(&[1, 1]), None);
}
