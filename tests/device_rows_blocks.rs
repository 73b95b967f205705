//! The device rows (`compute::rows` on the GPU) beyond one storage binding and for several
//! keys at once, against their CPU reference `compute::HostRows`: under a 4 KiB binding, 1,000
//! rows over eight buffers (pages) started in steps that cross pages, blended, and costed in
//! a scrambled page order in blocks of pairs; banks across pages by span queries; a span
//! larger than a page refused by name. And the `_many` calls of three keys (a stream
//! group's): one submission each for the frames and updates, the costs of all in one round
//! trip, each key's what its own calls give; a key given twice runs its calls in turn; a bad
//! call fails the batch.

mod common;

use crowdsort::Error;
use crowdsort::compute::{
    Backend, GpuOptions, HostRows, RowBackend, RowCosts, RowFrame, RowKey, RowPair, RowSpan,
    RowUpdate,
};

use common::gpu_with as gpu;
use common::rows::{Rng, frame, worst};

#[test]
fn rows_beyond_one_binding_go_to_pages_and_pairs_beyond_it_to_blocks() {
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(4096),
        ..GpuOptions::default()
    };
    let Some(mut g) = gpu(&opts) else {
        return;
    };
    // 8-d rows (32 bytes): 128 to a page, 512 pairs (8 bytes each) to a block.
    let (dim, n) = (8, 100);
    let mut rng = Rng(11);
    let (key, mut host) = (RowKey::new(), HostRows::new());
    let feats = frame(&mut rng, n, dim);
    let order: Vec<u32> = (0..n as u32).collect();
    g.rows_frame(&key, &feats, dim, &order).unwrap();
    host.frame(&feats, dim, &order).unwrap();
    // 1,000 rows over eight pages, started in steps that cross pages, then all blended.
    for lo in (0..1000u32).step_by(90) {
        let init: Vec<RowPair> = (lo..(lo + 90).min(1000))
            .map(|r| (r, (r * 7) % n as u32))
            .collect();
        g.rows_update(&key, &[], &init, 0.9).unwrap();
        host.update(&[], &init, 0.9).unwrap();
    }
    let blend: Vec<RowPair> = (0..1000u32)
        .rev()
        .map(|r| (r, (r * 3) % n as u32))
        .collect();
    g.rows_update(&key, &blend, &[], 0.9).unwrap();
    host.update(&blend, &[], 0.9).unwrap();
    // 2,000 pairs in a scrambled page order come back in theirs.
    let pairs: Vec<RowPair> = (0..2000u32)
        .map(|k| ((k * 389) % 1000, (k * 13) % 100))
        .collect();
    g.take_transfer_counts();
    let (mut got, mut want) = (Vec::new(), Vec::new());
    g.rows_costs(&key, &pairs, &mut got).unwrap();
    let t = g.take_transfer_counts().expect("counts");
    host.costs(&pairs, &mut want).unwrap();
    assert!(worst(&got, &want) <= 1e-6, "{}", worst(&got, &want));
    assert_eq!(t.readbacks, 4, "2,000 pairs in blocks of 512");
    // Banks of 5 rows: 125 rows (25 banks) to a page, queries 12 bytes each.
    let (bank_key, mut bank_host) = (RowKey::banks(5), HostRows::banks(5));
    g.rows_frame(&bank_key, &feats, dim, &order).unwrap();
    bank_host.frame(&feats, dim, &order).unwrap();
    let init: Vec<RowPair> = (0..60u32)
        .flat_map(|b| (0..5).map(move |k| (b * 5 + k, (b * 11 + k * 3) % n as u32)))
        .collect();
    for part in init.chunks(17) {
        g.rows_update(&bank_key, &[], part, 0.9).unwrap();
        bank_host.update(&[], part, 0.9).unwrap();
    }
    let spans: Vec<RowSpan> = (0..700u32)
        .map(|k| ((k * 7) % 60 * 5 + k % 2, 1 + k % 4, (k * 29) % 100))
        .collect();
    g.rows_min_costs(&bank_key, &spans, &mut got).unwrap();
    bank_host.min_costs(&spans, &mut want).unwrap();
    assert!(worst(&got, &want) <= 1e-6, "{}", worst(&got, &want));
    // A span larger than a page is a typed error naming the rows.
    let huge = RowKey::banks(129);
    g.rows_frame(&huge, &feats, dim, &order).unwrap();
    match g.rows_update(&huge, &[], &[(0, 0)], 0.9) {
        Err(Error::Gpu(crowdsort::GpuError::Limits(m))) => {
            assert!(m.contains("appearance rows"), "{m}")
        }
        other => panic!("{other:?}"),
    }
}

/// The `_many` calls of several keys (a stream group's): what each key's own calls give, the
/// costs of all in one round trip, the frames and updates in one submission each; a key given
/// twice runs its calls in turn.
#[test]
fn several_keys_run_in_one_submission_as_each_alone() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let mut rng = Rng(21);
    let dim = 16;
    let keys = [RowKey::new(), RowKey::banks(4), RowKey::new()];
    let mut hosts = [HostRows::new(), HostRows::banks(4), HostRows::new()];
    let feats: Vec<Vec<f32>> = (0..3).map(|k| frame(&mut rng, 30 + 10 * k, dim)).collect();
    let orders: Vec<Vec<u32>> = feats
        .iter()
        .map(|f| (0..(f.len() / dim) as u32).rev().collect())
        .collect();
    let frames: Vec<RowFrame<'_>> = (0..3)
        .map(|k| (&keys[k], &feats[k][..], dim, &orders[k][..]))
        .collect();
    g.take_transfer_counts();
    g.rows_frame_many(&frames).unwrap();
    assert_eq!(
        g.take_transfer_counts().unwrap().submits,
        1,
        "one submission"
    );
    for (k, h) in hosts.iter_mut().enumerate() {
        h.frame(&feats[k], dim, &orders[k]).unwrap();
    }
    let inits: Vec<Vec<RowPair>> = (0..3u32)
        .map(|k| (0..20u32).map(|r| (r, (r * 3 + k) % 30)).collect())
        .collect();
    let updates: Vec<RowUpdate<'_>> = (0..3)
        .map(|k| (&keys[k], &[][..], &inits[k][..], 0.9))
        .collect();
    g.rows_update_many(&updates).unwrap();
    assert_eq!(
        g.take_transfer_counts().unwrap().submits,
        1,
        "one submission"
    );
    for (k, h) in hosts.iter_mut().enumerate() {
        h.update(&[], &inits[k], 0.9).unwrap();
    }
    let pairs: Vec<RowPair> = (0..60u32).map(|i| (i % 20, (i * 7) % 30)).collect();
    let spans: Vec<RowSpan> = (0..60u32).map(|i| (i % 5 * 4, 1 + i % 4, i % 30)).collect();
    let calls = [
        (&keys[0], RowCosts::Pairs(&pairs)),
        (&keys[1], RowCosts::Spans(&spans)),
        (&keys[2], RowCosts::Pairs(&pairs[..17])),
    ];
    let mut got = Vec::new();
    g.rows_costs_many(&calls, &mut got).unwrap();
    let t = g.take_transfer_counts().unwrap();
    assert_eq!(t.readbacks, 1, "the costs of three keys in one round trip");
    let mut want = vec![Vec::new(); 3];
    hosts[0].costs(&pairs, &mut want[0]).unwrap();
    hosts[1].min_costs(&spans, &mut want[1]).unwrap();
    hosts[2].costs(&pairs[..17], &mut want[2]).unwrap();
    assert_eq!(got, want);
    // A key twice: its calls in turn, as alone.
    let twice = [calls[0], calls[0]];
    g.rows_costs_many(&twice, &mut got).unwrap();
    assert_eq!(got, vec![want[0].clone(), want[0].clone()]);
    // A bad call fails the batch.
    let bad = [calls[0], (&keys[1], RowCosts::Spans(&[(2, 3, 0)]))];
    assert!(matches!(
        g.rows_costs_many(&bad, &mut got),
        Err(Error::Invalid(_))
    ));
}
