//! A CPU group against its trackers run alone: the bookkeeping (length, reset, wrong input
//! counts) and each stream's rows. The batched device path is held in `tests/stream_group.rs`.

use super::*;
use crate::synth::rng::Rng;
use crate::trackers::test_scene::{SceneFrame, scene};
use crate::trackers::{TrackerKind, build};

fn group(streams: usize) -> StreamGroup {
    let cpu = SharedBackend::cpu();
    StreamGroup::new(&cpu, streams, |b| {
        build(TrackerKind::ByteTrack, None, 30.0, b)
    })
    .unwrap()
}

fn scenes(n: usize) -> Vec<Vec<SceneFrame>> {
    (0..n)
        .map(|s| scene(&mut Rng::new(40, s as u64, 0), 30))
        .collect()
}

/// Each stream's outputs, frame by frame, from `group`.
fn grouped(group: &mut StreamGroup, scenes: &[Vec<SceneFrame>]) -> Vec<Vec<Vec<TrackOutput>>> {
    let mut out = vec![Vec::new(); scenes.len()];
    for f in 0..scenes[0].len() {
        let inputs: Vec<_> = scenes.iter().map(|s| s[f].input(f as u32 + 1)).collect();
        for (s, rows) in group.update(&inputs).unwrap().into_iter().enumerate() {
            out[s].push(rows);
        }
    }
    out
}

#[test]
fn each_stream_gets_the_rows_of_its_tracker_alone() {
    let scenes = scenes(5);
    for streams in [1, 5] {
        let mut g = group(streams);
        assert_eq!(g.len(), streams);
        assert!(!g.is_empty());
        assert_eq!(g.trackers().len(), streams);
        assert!(g.trackers().iter().all(|t| t.name() == "bytetrack"));
        let got = grouped(&mut g, &scenes[..streams]);
        let mut rows = 0;
        for (s, frames) in scenes[..streams].iter().enumerate() {
            let mut alone =
                build(TrackerKind::ByteTrack, None, 30.0, &SharedBackend::cpu()).unwrap();
            for (f, frame) in frames.iter().enumerate() {
                let want = alone.update(&frame.input(f as u32 + 1)).unwrap();
                rows += want.len();
                assert_eq!(
                    got[s][f],
                    want,
                    "{streams} streams: stream {s} frame {}",
                    f + 1
                );
            }
        }
        // Measured: 73 rows for one stream, 325 for five.
        assert!(rows > 50 * streams, "{streams} streams: {rows} rows");
        // After a reset the streams start again: ids from 1, the same rows as the first run.
        g.reset();
        assert!(g.trackers().iter().all(|t| t.state_size().tracks == 0));
        assert_eq!(grouped(&mut g, &scenes[..streams]), got);
    }
}

#[test]
fn wrong_input_counts_are_refused_and_described() {
    let scenes = scenes(3);
    let inputs: Vec<_> = scenes.iter().map(|s| s[0].input(1)).collect();
    let mut g = group(2);
    for n in [0, 1, 3] {
        let e = g.update(&inputs[..n]).unwrap_err();
        assert!(
            e.to_string()
                .contains(&format!("{n} frame inputs for 2 streams")),
            "{e}"
        );
    }
    assert_eq!(
        format!("{g:?}"),
        "StreamGroup { streams: 2, batched: false }"
    );
    let mut empty = group(0);
    assert_eq!((empty.len(), empty.is_empty()), (0, true));
    assert_eq!(empty.update(&[]).unwrap(), Vec::<Vec<TrackOutput>>::new());
}
