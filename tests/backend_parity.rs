//! CPU / GPU parity of every `Backend` kernel on seeded random inputs (degenerate,
//! zero-area and far-apart boxes, 0 and 10,000 tracks). Each test is written once and
//! run against every backend from `backends()`, comparing with the CPU reference.
//!
//! Tolerances: Kalman means and covariances `1e-4` relative (to `max(|a|, |b|, 1)`);
//! gating distances `1e-4` relative (infinities must agree); IoU, cosine, L2 and EMA
//! `1e-5` absolute. Without a Vulkan adapter the GPU half prints
//! `SKIPPED: no Vulkan adapter` and passes, unless `CROWDSORT_STRICT=1`.

mod common;

use crowdsort::compute::{Backend, CpuBackend, GpuBackend, GpuOptions, MultiStream};
use crowdsort::motion::{MotionModel, TrackBatch, XyahParams};
use crowdsort::{Error, GpuError};

/// The CPU reference and, when available, the Vulkan backend.
fn backends() -> Vec<Box<dyn Backend>> {
    let mut v: Vec<Box<dyn Backend>> = vec![Box::new(CpuBackend)];
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => {
            assert_eq!(g.adapter_info().backend, wgpu::Backend::Vulkan);
            v.push(Box::new(g));
        }
        Err(e) => common::skip(&format!("no Vulkan adapter ({e})")),
    }
    v
}

/// xorshift64* PRNG.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn f(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next() >> 40) as f32 / (1u64 << 24) as f32)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    /// A `tlwh` box; every 7th is degenerate (zero or negative extent, far away).
    fn tlwh(&mut self, k: usize) -> [f32; 4] {
        let b = [
            self.f(0.0, 1900.0),
            self.f(0.0, 1000.0),
            self.f(5.0, 300.0),
            self.f(10.0, 400.0),
        ];
        match k % 7 {
            1 => [b[0], b[1], 0.0, b[3]],
            3 => [b[0], b[1], b[2], 0.0],
            5 => [b[0] + 1e5, b[1] - 1e5, b[2], b[3]],
            6 => [b[0], b[1], -b[2], b[3]],
            _ => b,
        }
    }
}

fn models() -> [MotionModel; 3] {
    let nsa = XyahParams {
        nsa: true,
        ..Default::default()
    };
    [
        MotionModel::Xyah(Default::default()),
        MotionModel::Xyah(nsa),
        MotionModel::Xysr,
    ]
}

/// `n` tracks with non-trivial covariances (two predict/update rounds on the CPU).
fn batch(model: MotionModel, n: usize, rng: &mut Rng) -> TrackBatch {
    let mut b = TrackBatch::new(model);
    let boxes: Vec<[f32; 4]> = (0..n).map(|k| rng.tlwh(k)).collect();
    for t in &boxes {
        b.push(*t);
    }
    for _ in 0..2 {
        b.predict_all();
        for (i, t) in boxes.iter().enumerate() {
            let j = [t[0] + rng.f(-5.0, 5.0), t[1] + rng.f(-5.0, 5.0), t[2], t[3]];
            b.update(i, j, rng.f(0.0, 1.0));
        }
    }
    b
}

fn close(a: f32, b: f32, rel: f32) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

fn assert_close(what: &str, got: &[f32], want: &[f32], rel: f32, abs: f32) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let ok = g == w || (g - w).abs() <= abs || close(*g, *w, rel);
        assert!(ok, "{what}[{k}]: got {g}, want {w}");
    }
}

/// Brings a device-resident state back to the host before comparing it.
fn fetch_all(be: &mut dyn Backend, b: &mut TrackBatch) {
    let all: Vec<usize> = (0..b.len()).collect();
    be.fetch(b, &all).expect("fetch");
}

fn assert_state(what: &str, got: &TrackBatch, want: &TrackBatch) {
    let flat = |b: &TrackBatch| -> (Vec<f32>, Vec<f32>) {
        (
            b.means().iter().flatten().copied().collect(),
            b.covs().iter().flatten().copied().collect(),
        )
    };
    let (gm, gc) = flat(got);
    let (wm, wc) = flat(want);
    assert_close(&format!("{what} means"), &gm, &wm, 1e-4, 0.0);
    assert_close(&format!("{what} covs"), &gc, &wc, 1e-4, 0.0);
}

#[test]
fn predict_and_update_match_cpu() {
    let mut rng = Rng(0x1234_5678);
    for mut be in backends() {
        for model in models() {
            for n in [0, 1, 37, 10_000] {
                let mut state = batch(model, n, &mut rng);
                for step in 0..3 {
                    let what = format!("{} {model:?} n={n} step={step}", be.name());
                    let mut want = state.clone();
                    want.predict_all();
                    let mut got = state.clone();
                    be.predict(&mut got).expect("predict");
                    fetch_all(be.as_mut(), &mut got);
                    assert_state(&format!("{what} predict"), &got, &want);
                    // Update a random distinct subset with noisy / degenerate detections.
                    let dets: Vec<[f32; 4]> = (0..n).map(|k| rng.tlwh(k + step)).collect();
                    let conf: Vec<f32> = (0..n).map(|_| rng.f(-0.5, 1.5)).collect();
                    let mut matches = Vec::new();
                    for t in 0..n {
                        if rng.below(3) != 0 {
                            matches.push((t, rng.below(n)));
                        }
                    }
                    let mut got = want.clone();
                    be.update(&mut got, &matches, &dets, &conf).expect("update");
                    fetch_all(be.as_mut(), &mut got);
                    for &(t, d) in &matches {
                        want.update(t, dets[d], conf[d]);
                    }
                    assert_state(&format!("{what} update"), &got, &want);
                    state = want;
                }
            }
        }
    }
}

#[test]
fn invalid_matches_are_typed_errors_on_every_backend() {
    let mut rng = Rng(7);
    for mut be in backends() {
        let mut b = batch(MotionModel::Xysr, 3, &mut rng);
        let dets = [[0.0, 0.0, 10.0, 10.0]];
        for bad in [vec![(0, 0), (0, 0)], vec![(3, 0)], vec![(0, 1)]] {
            let r = be.update(&mut b, &bad, &dets, &[]);
            assert!(
                matches!(r, Err(Error::Invalid(_))),
                "{}: {bad:?}",
                be.name()
            );
        }
        let mut g = vec![1.0; 4];
        let r = be.ema_update(&mut g, &[0, 0], &[1.0; 4], 2, 0.9);
        assert!(matches!(r, Err(Error::Invalid(_))));
    }
}

#[test]
fn gating_matches_cpu() {
    let mut rng = Rng(99);
    for mut be in backends() {
        for model in models() {
            for (n, m) in [(0, 5), (5, 0), (23, 41), (10_000, 3)] {
                let b = batch(model, n, &mut rng);
                let dets: Vec<[f32; 4]> = (0..m).map(|k| rng.tlwh(k)).collect();
                let mut idx: Vec<usize> = (0..n).rev().collect();
                idx.push(n + 3);
                for only_position in [false, true] {
                    let mut want = Vec::new();
                    CpuBackend
                        .gating_matrix(&b, &idx, &dets, only_position, &mut want)
                        .expect("cpu gating");
                    let mut got = Vec::new();
                    be.gating_matrix(&b, &idx, &dets, only_position, &mut got)
                        .expect("gating");
                    let what = format!("{} {model:?} {n}x{m} pos={only_position}", be.name());
                    assert_close(&what, &got, &want, 1e-4, 0.0);
                }
            }
        }
    }
}

fn xyxy(rng: &mut Rng, n: usize) -> Vec<[f32; 4]> {
    (0..n)
        .map(|k| {
            let t = rng.tlwh(k);
            [t[0], t[1], t[0] + t[2], t[1] + t[3]]
        })
        .collect()
}

#[test]
fn iou_matches_cpu() {
    let mut rng = Rng(4242);
    for mut be in backends() {
        for (n, m) in [(0, 5), (5, 0), (37, 53), (10_000, 20)] {
            let mut a = xyxy(&mut rng, n);
            let b = xyxy(&mut rng, m);
            if let (Some(x), Some(y)) = (a.first_mut(), b.first()) {
                *x = *y; // identical pair
            }
            for plus_one in [false, true] {
                let mut want = Vec::new();
                CpuBackend
                    .iou_matrix(&a, &b, plus_one, &mut want)
                    .expect("cpu iou");
                let mut got = Vec::new();
                be.iou_matrix(&a, &b, plus_one, &mut got).expect("iou");
                let what = format!("{} iou {n}x{m} plus_one={plus_one}", be.name());
                assert_close(&what, &got, &want, 0.0, 1e-5);
            }
        }
    }
}

#[test]
fn cosine_l2_and_ema_match_cpu() {
    let mut rng = Rng(31337);
    let dim = 128;
    for mut be in backends() {
        let name = be.name();
        let mut rows: Vec<f32> = (0..50 * dim).map(|_| rng.f(-1.0, 1.0)).collect();
        rows[dim..2 * dim].fill(0.0); // zero row stays zero
        let mut want = rows.clone();
        CpuBackend.l2_normalize(&mut want, dim).expect("cpu l2");
        be.l2_normalize(&mut rows, dim).expect("l2");
        assert_close(&format!("{name} l2"), &rows, &want, 0.0, 1e-5);
        let (a, b) = (&want[..20 * dim], &want[20 * dim..]);
        for (x, y) in [(a, b), (&a[..0], b), (a, &b[..0])] {
            let (mut w, mut g) = (Vec::new(), Vec::new());
            CpuBackend
                .cosine_matrix(x, y, dim, &mut w)
                .expect("cpu cos");
            be.cosine_matrix(x, y, dim, &mut g).expect("cos");
            assert_close(&format!("{name} cosine"), &g, &w, 0.0, 1e-5);
        }
        // Bank: 30 rows, owners among 6 tracks plus an ignored owner 9; track 5 has none.
        let owners: Vec<u32> = (0..30).map(|k| [0, 1, 2, 3, 4, 9][k % 6]).collect();
        let (mut w, mut g) = (Vec::new(), Vec::new());
        CpuBackend
            .cosine_min_bank(b, &want[..30 * dim], &owners, 6, dim, &mut w)
            .expect("cpu bank");
        be.cosine_min_bank(b, &want[..30 * dim], &owners, 6, dim, &mut g)
            .expect("bank");
        assert_close(&format!("{name} min_bank"), &g, &w, 0.0, 1e-5);
        assert!(g[5 * 30..].iter().all(|v| v.is_infinite()));
        let feats: Vec<f32> = (0..3 * dim).map(|_| rng.f(-1.0, 1.0)).collect();
        let mut wg = want.clone();
        CpuBackend
            .ema_update(&mut wg, &[4, 0, 17], &feats, dim, 0.9)
            .expect("cpu ema");
        let mut gg = want.clone();
        be.ema_update(&mut gg, &[4, 0, 17], &feats, dim, 0.9)
            .expect("ema");
        assert_close(&format!("{name} ema"), &gg, &wg, 0.0, 1e-5);
    }
}

#[test]
fn multistream_matches_single_streams() {
    let mut rng = Rng(555);
    for mut be in backends() {
        let streams = vec![
            batch(MotionModel::Xyah(Default::default()), 40, &mut rng),
            batch(MotionModel::Xysr, 0, &mut rng),
            batch(MotionModel::Xysr, 25, &mut rng),
        ];
        let mut want = streams.clone();
        for s in &mut want {
            s.predict_all();
        }
        let mut ms = MultiStream::new(streams);
        ms.predict(be.as_mut()).expect("predict_many");
        for s in &mut ms.streams {
            fetch_all(be.as_mut(), s);
        }
        for (g, w) in ms.streams.iter().zip(&want) {
            assert_state(&be.name(), g, w);
        }
        // Updates and gates of all streams at once equal each stream's own.
        let boxes: Vec<Vec<[f32; 4]>> = ms
            .streams
            .iter()
            .map(|b| (0..b.len()).map(|_| rng.tlwh(3)).collect())
            .collect();
        let matches: Vec<Vec<(usize, usize)>> = ms
            .streams
            .iter()
            .map(|b| {
                (0..b.len())
                    .step_by(2)
                    .map(|t| (t, b.len() - 1 - t))
                    .collect()
            })
            .collect();
        let inputs: Vec<_> = (0..3)
            .map(|s| (&matches[s][..], &boxes[s][..], &[][..]))
            .collect();
        ms.update(be.as_mut(), &inputs).expect("update_many");
        let slots: Vec<Vec<usize>> = ms.streams.iter().map(|b| (0..b.len()).collect()).collect();
        let mut gates = Vec::new();
        ms.gates(be.as_mut(), &slots, false, &mut gates)
            .expect("gates_many");
        for (s, w) in want.iter_mut().enumerate() {
            for &(t, d) in &matches[s] {
                w.update(t, boxes[s][d], 0.0);
            }
        }
        for (s, (g, w)) in ms.streams.iter_mut().zip(&want).enumerate() {
            fetch_all(be.as_mut(), g);
            assert_state(&format!("{} stream {s} update", be.name()), g, w);
            assert_eq!(gates[s].len(), w.len());
            for (t, gate) in gates[s].iter().enumerate() {
                let (a, b) = (gate.expect("gate"), w.gate(t, false).expect("gate"));
                let d = boxes[s][0];
                let (x, y) = (a.distance(w.model(), d), b.distance(w.model(), d));
                assert!(
                    (x - y).abs() <= 1e-4 * y.abs().max(1.0),
                    "stream {s}: {x} vs {y}"
                );
            }
        }
        let dets = vec![xyxy(&mut rng, 7), xyxy(&mut rng, 3), Vec::new()];
        let mut got = Vec::new();
        ms.iou(be.as_mut(), &dets, false, &mut got)
            .expect("iou_many");
        assert_eq!(got.len(), 3);
        for (s, g) in got.iter().enumerate() {
            let boxes: Vec<[f32; 4]> = (0..ms.streams[s].len())
                .map(|i| {
                    let t = ms.streams[s].tlwh(i);
                    [t[0], t[1], t[0] + t[2], t[1] + t[3]]
                })
                .collect();
            let mut w = Vec::new();
            CpuBackend
                .iou_matrix(&boxes, &dets[s], false, &mut w)
                .expect("cpu");
            assert_close(&format!("{} stream {s}", be.name()), g, &w, 0.0, 1e-5);
            // The sparse twin: the positive entries of the same matrix, in row order.
            let want: Vec<(u32, u32, f32)> = (0..w.len())
                .filter(|&k| w[k] > 0.0)
                .map(|k| ((k / dets[s].len()) as u32, (k % dets[s].len()) as u32, w[k]))
                .collect();
            let mut sparse = Vec::new();
            ms.iou_pairs(be.as_mut(), &dets, false, &mut sparse)
                .expect("iou_pairs_many");
            assert_eq!(sparse.len(), 3);
            let got = &sparse[s];
            assert_eq!(got.len(), want.len(), "{} stream {s} pairs", be.name());
            for (x, y) in got.iter().zip(&want) {
                assert!(x.0 == y.0 && x.1 == y.1 && (x.2 - y.2).abs() <= 1e-6 * y.2);
            }
        }
    }
}

#[test]
fn unknown_adapter_name_is_a_typed_error() {
    let opts = GpuOptions {
        adapter_name: Some("no-such-adapter-xyz".to_string()),
        ..Default::default()
    };
    assert!(matches!(
        GpuBackend::new(&opts),
        Err(Error::Gpu(GpuError::NoAdapter(_)))
    ));
}

#[test]
fn chunked_dispatch_matches_cpu() {
    // 256 KiB bindings and 4 workgroups per dimension: predict runs in chunks of 1024
    // tracks on a 2-D grid, IoU in chunks of 1024 outputs, gating in chunks of tracks, the
    // cosine kernels in blocks of input rows.
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(256 * 1024),
        max_workgroups_per_dimension: Some(4),
        ..Default::default()
    };
    let Ok(mut gpu) = GpuBackend::new(&opts) else {
        common::skip("no Vulkan adapter");
        return;
    };
    let mut rng = Rng(2024);
    let b = batch(MotionModel::Xysr, 5000, &mut rng);
    let (mut want, mut got) = (b.clone(), b.clone());
    want.predict_all();
    gpu.predict(&mut got).expect("chunked predict");
    assert_state("chunked predict", &got, &want);
    let (a, d) = (xyxy(&mut rng, 3000), xyxy(&mut rng, 7));
    let (mut w, mut g) = (Vec::new(), Vec::new());
    CpuBackend
        .iou_matrix(&a, &d, true, &mut w)
        .expect("cpu iou");
    gpu.iou_matrix(&a, &d, true, &mut g).expect("chunked iou");
    assert_close("chunked iou", &g, &w, 0.0, 1e-5);
    // Gating chunks by track rows (5000 x 256 B of covariances exceed one binding).
    let idx: Vec<usize> = (0..5000).collect();
    let dets: Vec<[f32; 4]> = (0..9).map(|k| rng.tlwh(k)).collect();
    CpuBackend
        .gating_matrix(&b, &idx, &dets, false, &mut w)
        .expect("cpu gating");
    gpu.gating_matrix(&b, &idx, &dets, false, &mut g)
        .expect("chunked gating");
    assert_close("chunked gating", &g, &w, 1e-4, 0.0);
    // Cosine inputs larger than a binding are split into blocks of rows: 3000 x 512 B of
    // tracks and 700 x 512 B of detections; a 2500-row bank over 40 tracks (plus rows of an
    // ignored owner) against 600 detections.
    let dim = 128;
    let mut unit_rows = |n: usize| -> Vec<f32> {
        let mut v: Vec<f32> = (0..n * dim).map(|_| rng.f(-1.0, 1.0)).collect();
        CpuBackend.l2_normalize(&mut v, dim).expect("cpu l2");
        v
    };
    let (ta, tb) = (unit_rows(3000), unit_rows(700));
    CpuBackend
        .cosine_matrix(&ta, &tb, dim, &mut w)
        .expect("cpu cosine");
    gpu.cosine_matrix(&ta, &tb, dim, &mut g)
        .expect("chunked cosine");
    assert_close("chunked cosine", &g, &w, 0.0, 1e-5);
    let (bank, dets) = (unit_rows(2500), unit_rows(600));
    let owners: Vec<u32> = (0..2500).map(|k| (k * 7 % 41) as u32).collect();
    CpuBackend
        .cosine_min_bank(&dets, &bank, &owners, 40, dim, &mut w)
        .expect("cpu bank");
    gpu.cosine_min_bank(&dets, &bank, &owners, 40, dim, &mut g)
        .expect("chunked bank");
    assert_close("chunked min_bank", &g, &w, 0.0, 1e-5);
    // Detection sets beyond one binding (20,000 x 16 B against 256 KiB) are split into
    // blocks of columns for gating, and into blocks of boxes on either side for IoU.
    let many: Vec<[f32; 4]> = (0..20_000).map(|k| rng.tlwh(k)).collect();
    CpuBackend
        .gating_matrix(&b, &idx[..3], &many, false, &mut w)
        .expect("cpu gating");
    gpu.gating_matrix(&b, &idx[..3], &many, false, &mut g)
        .expect("gating of 20,000 detections");
    assert_close("column-blocked gating", &g, &w, 1e-4, 0.0);
    let (few, lots) = (xyxy(&mut rng, 3), xyxy(&mut rng, 20_000));
    for (a, d) in [(&few, &lots), (&lots, &few)] {
        CpuBackend.iou_matrix(a, d, false, &mut w).expect("cpu iou");
        gpu.iou_matrix(a, d, false, &mut g)
            .expect("iou of 20,000 boxes");
        assert_close("blocked iou", &g, &w, 0.0, 1e-5);
    }
}

#[test]
fn predict_uploads_only_changed_tracks() {
    // The host-state path (`--backend auto`); the device-resident one is in resident_state.rs.
    let opts = GpuOptions {
        host_state: true,
        ..Default::default()
    };
    let Ok(mut gpu) = GpuBackend::new(&opts) else {
        common::skip("no Vulkan adapter");
        return;
    };
    let mut rng = Rng(8);
    let mut b = batch(MotionModel::Xyah(Default::default()), 1000, &mut rng);
    let mut want = b.clone();
    gpu.predict(&mut b).expect("predict");
    assert_eq!(gpu.predict_upload_bytes(), 1000 * 288);
    gpu.predict(&mut b).expect("predict");
    assert_eq!(gpu.predict_upload_bytes(), 0);
    // Host-side changes to two far-apart tracks: only those go up.
    b.update(10, [100.0, 100.0, 50.0, 120.0], 0.9);
    b.update(900, [300.0, 100.0, 50.0, 120.0], 0.9);
    gpu.predict(&mut b).expect("predict");
    assert_eq!(gpu.predict_upload_bytes(), 2 * 288);
    for _ in 0..2 {
        want.predict_all();
    }
    want.update(10, [100.0, 100.0, 50.0, 120.0], 0.9);
    want.update(900, [300.0, 100.0, 50.0, 120.0], 0.9);
    want.predict_all();
    assert_state("resident predict", &b, &want);
    // A new track changes the layout: full upload.
    b.push([0.0, 0.0, 10.0, 20.0]);
    gpu.predict(&mut b).expect("predict");
    assert_eq!(gpu.predict_upload_bytes(), 1001 * 288);
}

#[test]
fn batched_updates_and_subset_predicts_equal_one_batch_at_a_time() {
    let mut rng = Rng(0xB47C);
    for mut be in backends() {
        let models = models();
        let sizes = [50, 0, 7, 300];
        let start: Vec<TrackBatch> = sizes
            .iter()
            .enumerate()
            .map(|(k, &n)| batch(models[k % 3], n, &mut rng))
            .collect();
        let dets: Vec<Vec<[f32; 4]>> = sizes
            .iter()
            .map(|&n| (0..n).map(|k| rng.tlwh(k)).collect())
            .collect();
        let conf: Vec<Vec<f32>> = sizes
            .iter()
            .map(|&n| (0..n).map(|_| rng.f(0.0, 1.0)).collect())
            .collect();
        let matches: Vec<Vec<(usize, usize)>> = sizes
            .iter()
            .map(|&n| {
                (0..n)
                    .filter(|t| t % 3 != 1)
                    .map(|t| (t, n - 1 - t))
                    .collect()
            })
            .collect();
        let slots: Vec<Vec<usize>> = sizes
            .iter()
            .map(|&n| (0..n).rev().filter(|t| t % 2 == 0).collect())
            .collect();
        let mut want = start.clone();
        for (k, b) in want.iter_mut().enumerate() {
            CpuBackend
                .update(b, &matches[k], &dets[k], &conf[k])
                .expect("cpu update");
            CpuBackend.predict_slots(b, &slots[k]).expect("cpu predict");
        }
        let mut got = start.clone();
        let inputs: Vec<_> = (0..sizes.len())
            .map(|k| (&matches[k][..], &dets[k][..], &conf[k][..]))
            .collect();
        be.take_transfer_counts();
        be.update_many(&mut got, &inputs).expect("update_many");
        let updated = be.take_transfer_counts();
        be.predict_slots_many(&mut got, &slots)
            .expect("predict_slots_many");
        let predicted = be.take_transfer_counts();
        let all: Vec<Vec<usize>> = got.iter().map(|b| (0..b.len()).collect()).collect();
        be.fetch_many(&mut got, &all).expect("fetch_many");
        let fetched = be.take_transfer_counts();
        if be.name() != "cpu" {
            // One submission and one read-back for all batches, each.
            let calls = [
                ("update", updated),
                ("predict", predicted),
                ("fetch", fetched),
            ];
            for (what, t) in calls {
                let t = t.expect("GPU counts");
                assert_eq!(t.readbacks, 1, "{what}: round trips for 4 batches");
            }
        }
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_state(&format!("{} batch {k}", be.name()), g, w);
        }
        let err = be
            .update_many(&mut got, &inputs[..2])
            .expect_err("2 inputs");
        assert!(
            err.to_string().contains("2 inputs for 4 track batches"),
            "{err}"
        );
        let err = be
            .predict_slots_many(&mut got, &[vec![0, 0], vec![], vec![], vec![]])
            .expect_err("a slot twice");
        assert!(err.to_string().contains("given twice"), "{err}");
    }
}
