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
//! without rows; pairs beyond one storage binding costed in blocks, rows beyond it refused by
//! name. StrongSORT with these rows: `tests/device_rows_trackers.rs`.

mod common;

use crowdsort::Error;
use crowdsort::compute::{Backend, CpuBackend, GpuOptions, HostRows, RowKey, RowPair};

use common::gpu_with as gpu;

/// splitmix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let z = (self.0 ^ (self.0 >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One frame's embeddings: `n` rows, some scaled far from unit length, one all zeros.
fn frame(rng: &mut Rng, n: usize, dim: usize) -> Vec<f32> {
    let mut f: Vec<f32> = (0..n * dim).map(|_| rng.f()).collect();
    for (k, row) in f.chunks_exact_mut(dim).enumerate() {
        match k % 13 {
            3 => row.iter_mut().for_each(|v| *v *= 1e3),
            7 => row.fill(0.0),
            _ => {}
        }
    }
    f
}

fn worst(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "number of costs");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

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

#[test]
fn pairs_beyond_one_binding_are_costed_in_blocks_and_rows_beyond_it_are_refused_by_name() {
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(4096),
        ..GpuOptions::default()
    };
    let Some(mut g) = gpu(&opts) else {
        return;
    };
    // 8-d rows (32 bytes): 128 fit the binding, 512 pairs (8 bytes each) a block.
    let (dim, n) = (8, 100);
    let mut rng = Rng(11);
    let (key, mut host) = (RowKey::new(), HostRows::new());
    let feats = frame(&mut rng, n, dim);
    let order: Vec<u32> = (0..n as u32).collect();
    g.rows_frame(&key, &feats, dim, &order).unwrap();
    host.frame(&feats, dim, &order).unwrap();
    let init: Vec<RowPair> = (0..n as u32).map(|r| (r, (r * 7) % n as u32)).collect();
    g.rows_update(&key, &[], &init, 0.9).unwrap();
    host.update(&[], &init, 0.9).unwrap();
    let pairs: Vec<RowPair> = (0..2000u32).map(|k| (k % 100, (k * 13) % 100)).collect();
    g.take_transfer_counts();
    let (mut got, mut want) = (Vec::new(), Vec::new());
    g.rows_costs(&key, &pairs, &mut got).unwrap();
    let t = g.take_transfer_counts().expect("counts");
    host.costs(&pairs, &mut want).unwrap();
    assert!(worst(&got, &want) <= 1e-6);
    assert_eq!(t.readbacks, 4, "2,000 pairs in blocks of 512");
    // 129 rows of 8 floats exceed the 4,096-byte binding: a typed error naming it.
    let more: Vec<RowPair> = (100..129u32).map(|r| (r, 0)).collect();
    match g.rows_update(&key, &[], &more, 0.9) {
        Err(Error::Gpu(crowdsort::GpuError::Limits(m))) => {
            assert!(m.contains("appearance rows"), "{m}")
        }
        other => panic!("{other:?}"),
    }
}
