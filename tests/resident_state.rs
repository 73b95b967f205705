//! The device-resident track state of the GPU backend (`compute::gpu::state`): after every
//! sequence of predicts, updates, subset predicts, removals, moves and new tracks the state
//! fetched back equals the CPU reference (means and covariances within 1e-4 relative, as in
//! `backend_parity.rs`), and the traffic is what the design promises: a predict reads back
//! 32 bytes a track and uploads no track that the device already holds, an update reads back
//! 32 bytes a match, moving tracks on the host uploads nothing but the slot map, and only new
//! tracks go up whole (288 bytes; states the host wrote in many separate slots go up packed,
//! 292 bytes each with their slot, and are scattered on the device).

mod common;

use crowdsort::compute::{Backend, GpuBackend, GpuOptions, TransferCounts};
use crowdsort::motion::{MotionModel, TrackBatch, XyahParams};

fn gpu() -> Option<GpuBackend> {
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => Some(g),
        Err(e) => {
            common::skip(&format!("no Vulkan adapter ({e})"));
            None
        }
    }
}

fn boxes(n: usize, seed: usize) -> Vec<[f32; 4]> {
    (0..n)
        .map(|k| {
            let u = |j: usize| crowdsort::compute::workload::unit(4 * (k + seed * 7919) + j);
            [
                1800.0 * u(0),
                1000.0 * u(1),
                10.0 + 80.0 * u(2),
                20.0 + 160.0 * u(3),
            ]
        })
        .collect()
}

fn start(model: MotionModel, n: usize) -> TrackBatch {
    let mut b = TrackBatch::new(model);
    for r in boxes(n, 0) {
        b.push(r);
    }
    b
}

fn close(a: f32, b: f32) -> bool {
    (a == b) || (a - b).abs() <= 1e-4 * a.abs().max(b.abs()).max(1.0)
}

fn assert_same(what: &str, g: &mut GpuBackend, got: &mut TrackBatch, want: &TrackBatch) {
    let all: Vec<usize> = (0..got.len()).collect();
    g.fetch(got, &all).expect("fetch");
    assert_eq!(got.len(), want.len(), "{what}: length");
    for i in 0..got.len() {
        let (gm, wm) = (got.mean(i), want.mean(i));
        let (gc, wc) = (got.cov(i), want.cov(i));
        for (k, (a, b)) in gm.iter().zip(wm).enumerate() {
            assert!(close(*a, *b), "{what}: slot {i} mean[{k}]: {a} vs {b}");
        }
        for (k, (a, b)) in gc.iter().zip(wc).enumerate() {
            assert!(close(*a, *b), "{what}: slot {i} cov[{k}]: {a} vs {b}");
        }
    }
}

fn counts(g: &mut GpuBackend) -> TransferCounts {
    g.take_transfer_counts().expect("GPU counts")
}

#[test]
fn resident_predict_and_update_move_only_means() {
    let Some(mut g) = gpu() else { return };
    for model in [MotionModel::Xysr, MotionModel::Xyah(XyahParams::default())] {
        let n = 1000;
        let mut got = start(model, n);
        let mut want = got.clone();
        counts(&mut g);
        g.predict(&mut got).expect("predict");
        want.predict_all();
        let c = counts(&mut g);
        assert_eq!(
            c.down_bytes,
            n as u64 * 32,
            "{model:?}: first predict reads back means only"
        );
        assert!(
            c.up_bytes >= n as u64 * 288,
            "{model:?}: first predict uploads the tracks"
        );
        assert!(
            !got.cov_on_host(0),
            "the covariance now lives on the device"
        );
        // The means are current on the host without a fetch.
        for (gm, wm) in got.means().iter().zip(want.means()) {
            assert!(
                gm.iter().zip(wm).all(|(a, b)| close(*a, *b)),
                "{model:?}: {gm:?} vs {wm:?}"
            );
        }

        g.predict(&mut got).expect("predict");
        want.predict_all();
        let c = counts(&mut g);
        assert_eq!(c.down_bytes, n as u64 * 32);
        assert!(
            c.up_bytes < 256,
            "{model:?}: second predict uploads {} bytes",
            c.up_bytes
        );
        assert_eq!(
            (c.submits, c.readbacks),
            (1, 1),
            "{model:?}: one round trip"
        );
        assert!(c.wait_ns > 0, "{model:?}: the round trip's wait is timed");
        assert!(c.submit_ns > 0, "{model:?}: and its submission");

        let dets = boxes(n, 1);
        let matches: Vec<(usize, usize)> = (0..n).step_by(10).map(|t| (t, (t * 7) % n)).collect();
        let conf = vec![0.8; n];
        g.update(&mut got, &matches, &dets, &conf).expect("update");
        for &(t, d) in &matches {
            want.update(t, dets[d], conf[d]);
        }
        let c = counts(&mut g);
        assert_eq!(
            c.down_bytes,
            matches.len() as u64 * 32,
            "{model:?}: update reads back matched means"
        );
        assert!(
            c.up_bytes < matches.len() as u64 * 64,
            "{model:?}: update uploads {}",
            c.up_bytes
        );
        assert_same(&format!("{model:?} after update"), &mut g, &mut got, &want);
    }
}

#[test]
fn moves_removals_and_new_tracks_stay_on_the_device() {
    let Some(mut g) = gpu() else { return };
    let model = MotionModel::Xyah(XyahParams {
        nsa: true,
        ..Default::default()
    });
    let n = 500;
    let mut got = start(model, n);
    let mut want = got.clone();
    g.predict(&mut got).expect("predict");
    want.predict_all();
    // Host bookkeeping of a tracker: remove, compact, add.
    let keep: Vec<bool> = (0..n - 1).map(|i| ![5, 11, n - 4].contains(&i)).collect();
    for b in [&mut got, &mut want] {
        b.swap_remove(3);
        b.retain(&keep);
        b.push([5.0, 6.0, 30.0, 60.0]);
    }
    counts(&mut g);
    g.predict(&mut got).expect("predict after moves");
    want.predict_all();
    let c = counts(&mut g);
    let len = (n - 3) as u64;
    // The slot map (4 bytes a slot), one new track (288), parameters: no moved track goes up.
    assert!(
        c.up_bytes <= len * 4 + 288 + 256,
        "uploaded {} bytes",
        c.up_bytes
    );
    assert_eq!(c.down_bytes, len * 32);
    assert_same("after moves", &mut g, &mut got, &want);

    // A subset predict (ByteTrack's pool) and a partial fetch.
    let slots: Vec<usize> = (0..got.len()).filter(|s| s % 3 == 0).collect();
    g.predict_slots(&mut got, &slots).expect("predict_slots");
    want.predict_slots(&slots);
    g.fetch(&mut got, &[1, 2]).expect("fetch");
    assert!(got.cov_on_host(1) && got.cov_on_host(2) && !got.cov_on_host(0));
    assert_eq!(got.cov(1), want.cov(1));
    assert_same("after predict_slots", &mut g, &mut got, &want);
}

#[test]
fn scattered_host_writes_go_up_packed_and_land_in_their_slots() {
    let Some(mut g) = gpu() else { return };
    let model = MotionModel::Xyah(XyahParams::default());
    for moved in [false, true] {
        let n = 300;
        let mut got = start(model, n);
        let mut want = got.clone();
        g.predict(&mut got).expect("predict");
        want.predict_all();
        counts(&mut g);
        g.predict(&mut got).expect("predict");
        want.predict_all();
        // What a predict uploads when nothing changed on the host: its parameters.
        let params = counts(&mut g).up_bytes;
        // OC-SORT's re-updates: whole states written on the host in many separate slots (and
        // a move in the same frame, so that the device gathers before it scatters them in).
        let edited: Vec<usize> = (0..n - 1).filter(|i| i % 7 == 2).collect();
        for b in [&mut got, &mut want] {
            if moved {
                b.swap_remove(0);
            }
            for &i in &edited {
                let (mut m, mut c) = (*b.mean(i), [0.0f32; 64]);
                m[0] += 3.0;
                for k in 0..8 {
                    c[k * 9] = 1.0 + (i + k) as f32;
                }
                b.set_state(i, m, c);
            }
        }
        counts(&mut g);
        g.predict(&mut got).expect("predict after host writes");
        want.predict_all();
        let c = counts(&mut g);
        let slots = edited.len() as u64;
        // The packed states (slot, mean and covariance: 4 + 32 + 256 bytes each) and their
        // 16-byte uniform, the slot map and its uniform when moved, the predict's parameters.
        let map = if moved { got.len() as u64 * 4 + 16 } else { 0 };
        assert_eq!(
            c.up_bytes,
            slots * 292 + 16 + map + params,
            "moved {moved}: bytes uploaded for {slots} slots"
        );
        assert_same(&format!("moved {moved}"), &mut g, &mut got, &want);
    }
}

#[test]
fn batches_keep_their_own_device_state() {
    let Some(mut g) = gpu() else { return };
    let mut a = start(MotionModel::Xysr, 40);
    let mut b = start(MotionModel::Xyah(XyahParams::default()), 70);
    let (mut wa, mut wb) = (a.clone(), b.clone());
    for _ in 0..3 {
        g.predict_many(std::slice::from_mut(&mut a)).expect("a");
        g.predict(&mut b).expect("b");
        wa.predict_all();
        wb.predict_all();
        // A short-lived batch on the same device leaves nothing behind.
        let mut tmp = start(MotionModel::Xysr, 5);
        g.predict(&mut tmp).expect("tmp");
    }
    assert_same("batch a", &mut g, &mut a, &wa);
    assert_same("batch b", &mut g, &mut b, &wb);
    // A clone is a new host-only batch.
    let mut c = a.clone();
    g.predict(&mut c).expect("clone");
    wa.predict_all();
    assert_same("clone", &mut g, &mut c, &wa);
}

/// xorshift64*.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 33) as usize % n.max(1)
    }
}

#[test]
fn a_tracker_like_frame_loop_equals_the_cpu_every_frame() {
    let Some(mut g) = gpu() else { return };
    for model in [MotionModel::Xysr, MotionModel::Xyah(XyahParams::default())] {
        let mut rng = Rng(99);
        // From one track up: the means and covariance buffers grow at different sizes.
        let mut got = start(model, 1);
        let mut want = got.clone();
        for frame in 0..40 {
            let what = format!("{model:?} frame {frame}");
            g.predict(&mut got).expect("predict");
            want.predict_all();
            // Compaction as SORT's retain_slots does it.
            let keep: Vec<bool> = (0..got.len()).map(|_| rng.below(10) != 0).collect();
            got.retain(&keep);
            want.retain(&keep);
            let dets = boxes(got.len() + 12, frame + 1);
            let mut matches = Vec::new();
            for t in 0..got.len() {
                if rng.below(4) != 0 {
                    matches.push((t, rng.below(dets.len())));
                }
            }
            let conf = vec![0.7; dets.len()];
            g.update(&mut got, &matches, &dets, &conf).expect("update");
            for &(t, d) in &matches {
                want.update(t, dets[d], conf[d]);
            }
            // ByteTrack's edit of a lost track's mean before predicting it.
            if !got.is_empty() {
                let s = rng.below(got.len());
                got.mean_mut(s)[7] = 0.0;
                want.mean_mut(s)[7] = 0.0;
            }
            for d in dets.iter().take(rng.below(12)) {
                got.push(*d);
                want.push(*d);
            }
            if rng.below(3) == 0 && got.len() > 2 {
                let s = rng.below(got.len());
                got.swap_remove(s);
                want.swap_remove(s);
            }
            for (i, (a, b)) in got.means().iter().zip(want.means()).enumerate() {
                assert!(
                    a.iter().zip(b).all(|(x, y)| close(*x, *y)),
                    "{what}: slot {i}: {a:?} vs {b:?}"
                );
            }
        }
        assert_same(&format!("{model:?} end"), &mut g, &mut got, &want);
    }
}

#[test]
fn gates_come_from_the_device_without_the_covariances() {
    // DeepSORT's sparse gate: the device computes each track's Cholesky factor and reads back
    // 40 bytes a track; the gates measure detections as the CPU's do (within 1e-4 relative:
    // the device rounds square roots and divisions its own way) and bound the same boxes.
    let Some(mut g) = gpu() else { return };
    for model in [MotionModel::Xysr, MotionModel::Xyah(XyahParams::default())] {
        let n = 500;
        let mut got = start(model, n);
        let mut want = got.clone();
        let dets = boxes(n, 2);
        for step in 0..3 {
            g.predict(&mut got).expect("predict");
            want.predict_all();
            let matches: Vec<(usize, usize)> =
                (step..n).step_by(3).map(|t| (t, (t * 11) % n)).collect();
            g.update(&mut got, &matches, &dets, &[]).expect("update");
            for &(t, d) in &matches {
                want.update(t, dets[d], 0.0);
            }
        }
        g.predict(&mut got).expect("predict");
        want.predict_all();
        for only_position in [false, true] {
            counts(&mut g);
            let slots: Vec<usize> = (0..n).chain([n + 3]).collect();
            let mut gates = Vec::new();
            g.gates(&mut got, &slots, only_position, &mut gates)
                .expect("gates");
            let c = counts(&mut g);
            assert_eq!(c.down_bytes, n as u64 * 40, "{model:?}: factors only");
            assert_eq!(c.readbacks, 1, "{model:?}: one round trip");
            assert!(!got.cov_on_host(0), "no covariance was fetched");
            assert_eq!(gates.len(), n + 1);
            assert!(gates[n].is_none(), "an out-of-range slot has no gate");
            let dof = if only_position { 1 } else { 3 };
            let threshold = crowdsort::motion::CHI2INV95[dof];
            for (s, gate) in gates[..n].iter().enumerate() {
                let (gg, wg) = (gate.expect("gate"), want.gate(s, only_position).unwrap());
                assert_eq!(gg.centre(), wg.centre(), "{model:?} slot {s}: host means");
                let (gb, wb) = (gg.bounds(threshold), wg.bounds(threshold));
                assert_eq!(gb.is_some(), wb.is_some(), "{model:?} slot {s}");
                for (a, b) in gb.into_iter().flatten().zip(wb.into_iter().flatten()) {
                    assert!(close(a, b), "{model:?} slot {s}: bound {a} vs {b}");
                }
                for d in dets.iter().step_by(50) {
                    let (a, b) = (gg.distance(&model, *d), wg.distance(&model, *d));
                    assert!(close(a, b), "{model:?} slot {s}: distance {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn gates_of_several_batches_come_back_in_one_round_trip() {
    // The stream group's gate call: the factors of every batch in one submission, each gate
    // exactly what that batch's own call gives (the same kernel on the same state).
    let Some(mut g) = gpu() else { return };
    let models = [MotionModel::Xysr, MotionModel::Xyah(XyahParams::default())];
    let mut batches: Vec<TrackBatch> = [300, 0, 120]
        .iter()
        .enumerate()
        .map(|(k, &n)| start(models[k % 2], n))
        .collect();
    for b in &mut batches {
        g.predict(b).expect("predict");
    }
    let slots: Vec<Vec<usize>> = batches
        .iter()
        .map(|b| (0..b.len()).rev().step_by(2).chain([b.len() + 1]).collect())
        .collect();
    let mut single = Vec::new();
    for (b, s) in batches.iter_mut().zip(&slots) {
        let mut out = Vec::new();
        g.gates(b, s, false, &mut out).expect("gates");
        single.push(out);
    }
    counts(&mut g);
    let mut many = Vec::new();
    g.gates_many(&mut batches, &slots, false, &mut many)
        .expect("gates_many");
    let c = counts(&mut g);
    assert_eq!(c.readbacks, 1, "one round trip for three batches");
    let tracks: u64 = slots.iter().map(|s| s.len() as u64 - 1).sum();
    assert_eq!(c.down_bytes, tracks * 40, "the factors only");
    assert_eq!(many.len(), 3);
    let dets = boxes(40, 5);
    for (k, (m, s)) in many.iter().zip(&single).enumerate() {
        assert_eq!(m.len(), s.len(), "batch {k}");
        assert!(m.last().is_some_and(|g| g.is_none()), "out-of-range slot");
        for (a, b) in m.iter().zip(s).filter_map(|(a, b)| (*a).zip(*b)) {
            assert_eq!(a.bounds(9.4877), b.bounds(9.4877), "batch {k}");
            for d in &dets {
                let model = batches[k].model();
                assert_eq!(a.distance(model, *d), b.distance(model, *d), "batch {k}");
            }
        }
    }
}
