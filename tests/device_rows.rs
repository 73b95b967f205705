//! Appearance rows on the device (`Backend::rows_*` on the GPU, `shaders/rows.wgsl`) against
//! their CPU reference `compute::HostRows`: seeded frames of detection embeddings (dims 7, 16
//! and 128, so both the blocks of 8 and the leftover lanes of the dot product are used), rows
//! started, blended and reused over many frames, the store grown past several buffer sizes,
//! and the candidate pairs' costs compared after every frame (the detections a shuffled subset of
//! the frame's input embeddings, gathered on the device): within 1e-6 (the kernels repeat
//! the host's operations in its order; measured: bit-equal on lavapipe). Also what crosses the
//! bus (the costs alone come back, in one round trip; the updates read nothing back), two keys
//! kept apart, and the errors: a row never started, a detection out of range, a row twice in
//! one update, a new row far beyond the store, an embedding length that changes, and a backend
//! without rows. DeepSORT's banks as spans of rows written as rings, their span queries (the
//! smallest cost over a bank's filled rows) against the reference over many frames, and their
//! errors (a query out of its span or on unstarted rows). Rows over several buffers, pairs in
//! blocks and several keys in one call: `tests/device_rows_blocks.rs`; StrongSORT and DeepSORT
//! with these rows: `tests/device_rows_trackers.rs`.

mod common;

use crowdsort::Error;
use crowdsort::compute::{
    Backend, CpuBackend, GpuOptions, HostRows, RowBackend, RowKey, RowPair, RowSpan,
};

use common::gpu_with as gpu;
use common::rows::{Rng, frame, worst};

#[test]
fn device_rows_equal_the_host_reference_over_many_frames() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    assert!(g.device_rows());
    for (dim, people, frames) in [(7, 40, 12), (16, 300, 10), (128, 3000, 6)] {
        let mut rng = Rng(dim as u64);
        let (key, mut host) = (RowKey::new(), HostRows::new());
        // Live rows, and the ids freed for reuse.
        let (mut live, mut free, mut next) = (Vec::<u32>::new(), Vec::<u32>::new(), 0u32);
        let mut max_diff = 0f32;
        for f in 0..frames {
            let n_in = people - rng.below(people / 4);
            let feats = frame(&mut rng, n_in, dim);
            // The tracker's detections: the inputs but every fifth, in a shuffled order.
            let mut order: Vec<u32> = (0..n_in as u32).filter(|i| i % 5 != 4).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, rng.below(i + 1));
            }
            let n = order.len();
            g.rows_frame(&key, &feats, dim, &order)
                .expect("device frame");
            host.frame(&feats, dim, &order).expect("host frame");
            // Candidate pairs: each live row against a few detections.
            let pairs: Vec<RowPair> = live
                .iter()
                .flat_map(|&r| (0..3).map(move |k| (r, k)))
                .map(|(r, k)| (r, ((r as usize * 7 + k * 31 + f) % n) as u32))
                .collect();
            g.take_transfer_counts();
            let (mut got, mut want) = (Vec::new(), Vec::new());
            g.rows_costs(&key, &pairs, &mut got).expect("device costs");
            let t = g.take_transfer_counts().expect("counts");
            host.costs(&pairs, &mut want).expect("host costs");
            max_diff = max_diff.max(worst(&got, &want));
            if !pairs.is_empty() {
                assert_eq!((t.readbacks, t.down_bytes), (1, pairs.len() as u64 * 4));
                assert_eq!(t.up_bytes, pairs.len() as u64 * 8 + 16, "pairs and params");
            }
            // Two thirds of the rows matched, a tenth removed, new rows for some detections.
            let mut blend = Vec::new();
            for (i, &r) in live.iter().enumerate() {
                if i % 3 != 2 {
                    blend.push((r, ((i * 13 + f) % n) as u32));
                }
            }
            let mut init = Vec::new();
            for k in 0..(people / 5).max(1) {
                let r = free.pop().unwrap_or_else(|| {
                    next += 1;
                    next - 1
                });
                init.push((r, ((k * 17 + 3 * f) % n) as u32));
            }
            g.take_transfer_counts();
            g.rows_update(&key, &blend, &init, 0.9)
                .expect("device update");
            let t = g.take_transfer_counts().expect("counts");
            assert_eq!(
                (t.readbacks, t.down_bytes),
                (0, 0),
                "an update reads nothing back"
            );
            host.update(&blend, &init, 0.9).expect("host update");
            live.extend(init.iter().map(|p| p.0));
            let removed: Vec<u32> = live
                .iter()
                .copied()
                .filter(|r| r % 10 == f as u32 % 10)
                .collect();
            live.retain(|r| !removed.contains(r));
            free.extend(removed);
        }
        // Every row ever started, against every detection of the last frame's first ten.
        let pairs: Vec<RowPair> = (0..next)
            .flat_map(|r| (0..10).map(move |d| (r, d)))
            .collect();
        let (mut got, mut want) = (Vec::new(), Vec::new());
        g.rows_costs(&key, &pairs, &mut got).expect("device costs");
        host.costs(&pairs, &mut want).expect("host costs");
        max_diff = max_diff.max(worst(&got, &want));
        println!(
            "dim {dim}: {next} rows, {} costs, max difference {max_diff:e}",
            pairs.len()
        );
        assert!(
            max_diff <= 1e-6,
            "dim {dim}: device costs differ by {max_diff}"
        );
    }
}

/// DeepSORT's banks as rings of `span` rows: each live bank keeps how many embeddings were
/// written to it; a match writes the next ring row, a new track starts a freed bank or a new
/// one; every frame each bank's filled rows are queried against a few detections (one query
/// over a part of the ring, too) and compared with the reference.
#[test]
fn device_banks_equal_the_host_reference_over_many_frames() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    for (dim, span, people, frames) in [(7, 3, 40, 14), (16, 5, 300, 10), (128, 20, 1500, 8)] {
        let mut rng = Rng(100 + dim as u64);
        let (key, mut host) = (RowKey::banks(span), HostRows::banks(span));
        // Live banks with the embeddings written to each, and the banks freed for reuse.
        let (mut live, mut free, mut next) = (Vec::<(u32, u32)>::new(), Vec::<u32>::new(), 0u32);
        let (mut max_diff, mut queries) = (0f32, 0usize);
        for f in 0..frames {
            let n = people - rng.below(people / 4);
            let feats = frame(&mut rng, n, dim);
            let order: Vec<u32> = (0..n as u32).rev().collect();
            g.rows_frame(&key, &feats, dim, &order).unwrap();
            host.frame(&feats, dim, &order).unwrap();
            let s = span as u32;
            let spans: Vec<RowSpan> = live
                .iter()
                .flat_map(|&(b, w)| {
                    let filled = w.min(s);
                    let d = (b as usize * 5 + f) % n;
                    [
                        (b * s, filled, d as u32),
                        (b * s + filled / 2, filled - filled / 2, 0),
                    ]
                })
                .collect();
            let (mut got, mut want) = (Vec::new(), Vec::new());
            g.take_transfer_counts();
            g.rows_min_costs(&key, &spans, &mut got).unwrap();
            let t = g.take_transfer_counts().expect("counts");
            host.min_costs(&spans, &mut want).unwrap();
            if !spans.is_empty() {
                assert_eq!((t.readbacks, t.down_bytes), (1, spans.len() as u64 * 4));
            }
            max_diff = max_diff.max(worst(&got, &want));
            queries += spans.len();
            // Four fifths of the banks matched (the next ring row written), a tenth removed,
            // then new banks.
            let mut init = Vec::new();
            for (i, (b, w)) in live.iter_mut().enumerate() {
                if i % 5 != 4 {
                    init.push((*b * s + *w % s, ((i * 13 + f) % n) as u32));
                    *w += 1;
                }
            }
            for k in 0..(people / 6).max(1) {
                let b = free.pop().unwrap_or_else(|| {
                    next += 1;
                    next - 1
                });
                init.push((b * s, ((k * 17 + 3 * f) % n) as u32));
                live.push((b, 1));
            }
            g.rows_update(&key, &[], &init, 0.9).unwrap();
            host.update(&[], &init, 0.9).unwrap();
            let gone = |b: u32| b % 10 == f as u32 % 10;
            free.extend(live.iter().map(|l| l.0).filter(|&b| gone(b)));
            live.retain(|l| !gone(l.0));
        }
        println!(
            "dim {dim}, banks of {span}: {next} banks, {queries} queries, max difference {max_diff:e}"
        );
        assert!(
            max_diff <= 1e-6,
            "dim {dim}: device bank costs differ by {max_diff}"
        );
    }
}

#[test]
fn keys_are_kept_apart_and_bad_calls_are_errors_on_both_sides() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let mut rng = Rng(5);
    let (a, b) = (RowKey::new(), RowKey::new());
    let (mut ha, mut hb) = (HostRows::new(), HostRows::new());
    let fa = frame(&mut rng, 4, 8);
    let fb = frame(&mut rng, 4, 8);
    let all = [0, 1, 2, 3];
    g.rows_frame(&a, &fa, 8, &all).unwrap();
    g.rows_frame(&b, &fb, 8, &all).unwrap();
    ha.frame(&fa, 8, &all).unwrap();
    hb.frame(&fb, 8, &all).unwrap();
    g.rows_update(&a, &[], &[(0, 1), (1, 2)], 0.9).unwrap();
    g.rows_update(&b, &[], &[(0, 3)], 0.9).unwrap();
    ha.update(&[], &[(0, 1), (1, 2)], 0.9).unwrap();
    hb.update(&[], &[(0, 3)], 0.9).unwrap();
    let pairs = [(0, 0), (0, 3)];
    for (key, host) in [(&a, &ha), (&b, &hb)] {
        let (mut got, mut want) = (Vec::new(), Vec::new());
        g.rows_costs(key, &pairs, &mut got).unwrap();
        host.costs(&pairs, &mut want).unwrap();
        assert!(worst(&got, &want) <= 1e-6, "{got:?} vs {want:?}");
    }
    let invalid = |r: crowdsort::Result<()>, what: &str| match r {
        Err(Error::Invalid(m)) => assert!(m.contains("appearance rows"), "{what}: {m}"),
        other => panic!("{what}: {other:?}"),
    };
    let mut out = Vec::new();
    // Row 1 of `b` was never started; detection 4 of 4; row 0 twice; a blend of a new row.
    invalid(g.rows_costs(&b, &[(1, 0)], &mut out), "gpu unstarted");
    invalid(hb.costs(&[(1, 0)], &mut out), "host unstarted");
    invalid(g.rows_costs(&a, &[(0, 4)], &mut out), "gpu detection");
    invalid(ha.costs(&[(0, 4)], &mut out), "host detection");
    invalid(
        g.rows_update(&a, &[(0, 4)], &[], 0.9),
        "gpu blended detection",
    );
    invalid(ha.update(&[(0, 4)], &[], 0.9), "host blended detection");
    invalid(
        g.rows_update(&a, &[], &[(2, 4)], 0.9),
        "gpu started detection",
    );
    invalid(ha.update(&[], &[(2, 4)], 0.9), "host started detection");
    invalid(g.rows_update(&a, &[(0, 0)], &[(0, 1)], 0.9), "gpu twice");
    invalid(ha.update(&[(0, 0)], &[(0, 1)], 0.9), "host twice");
    invalid(
        g.rows_update(&a, &[(5, 0)], &[], 0.9),
        "gpu blend of a new row",
    );
    invalid(ha.update(&[(5, 0)], &[], 0.9), "host blend of a new row");
    // A new row far beyond the store (rows 2 and 3 would be left unstarted; u32::MAX would
    // ask for a store of 2^32 rows).
    for far in [4, u32::MAX] {
        invalid(g.rows_update(&a, &[], &[(far, 0)], 0.9), "gpu far row");
        invalid(ha.update(&[], &[(far, 0)], 0.9), "host far row");
    }
    // Span queries: out of their span, on unstarted rows, a detection out of range; banks
    // grow by at most a span per new row.
    let (c, mut hc) = (RowKey::banks(4), HostRows::banks(4));
    g.rows_frame(&c, &fa, 8, &all).unwrap();
    hc.frame(&fa, 8, &all).unwrap();
    g.rows_update(&c, &[], &[(4, 0), (1, 2)], 0.9).unwrap();
    hc.update(&[], &[(4, 0), (1, 2)], 0.9).unwrap();
    let (mut got, mut want) = (Vec::new(), Vec::new());
    let ok = [(0, 4, 1), (4, 1, 0), (5, 3, 3), (6, 0, 2)];
    g.rows_min_costs(&c, &ok, &mut got).unwrap();
    hc.min_costs(&ok, &mut want).unwrap();
    assert_eq!(got, want);
    assert_eq!(got[3], f32::INFINITY, "no rows: no distance");
    for bad in [(3, 2, 0), (8, 1, 0), (8, 0, 0), (0, 1, 4)] {
        invalid(g.rows_min_costs(&c, &[bad], &mut out), "gpu span");
        invalid(hc.min_costs(&[bad], &mut out), "host span");
    }
    invalid(g.rows_update(&c, &[], &[(12, 0)], 0.9), "gpu far bank");
    invalid(hc.update(&[], &[(12, 0)], 0.9), "host far bank");
    g.rows_update(&c, &[], &[(11, 0)], 0.9).unwrap();
    hc.update(&[], &[(11, 0)], 0.9).unwrap();
    // Another embedding length once rows exist; ragged embeddings; an input out of range.
    invalid(g.rows_frame(&a, &[0.5; 12], 12, &[0]), "gpu dim");
    invalid(ha.frame(&[0.5; 12], 12, &[0]), "host dim");
    invalid(g.rows_frame(&a, &[0.5; 12], 8, &[0]), "gpu ragged");
    invalid(ha.frame(&[0.5; 12], 8, &[0]), "host ragged");
    invalid(g.rows_frame(&a, &fa, 8, &[0, 4]), "gpu input");
    invalid(ha.frame(&fa, 8, &[0, 4]), "host input");
    // A frame without detections is fine, and leaves nothing to pair with.
    g.rows_frame(&a, &[], 0, &[]).unwrap();
    invalid(g.rows_costs(&a, &[(0, 0)], &mut out), "gpu empty frame");
    // Backends without rows say so.
    assert!(!CpuBackend.device_rows());
    match CpuBackend.rows_frame(&a, &fa, 8, &all) {
        Err(Error::Invalid(m)) => assert!(m.contains("keeps no appearance rows"), "{m}"),
        other => panic!("cpu: {other:?}"),
    }
    let host_state = GpuOptions {
        host_state: true,
        ..GpuOptions::default()
    };
    if let Some(mut h) = gpu(&host_state) {
        assert!(!h.device_rows());
        assert!(h.rows_frame(&a, &fa, 8, &all).is_err());
    }
}
