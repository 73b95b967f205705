//! A Kalman state that turns non-finite (NaN or infinity from a degenerate covariance) is
//! caught after the update and the track re-initiated from its detection, on the CPU backend
//! and on the GPU backend with the state on the device; the other tracks are untouched and
//! the reset track predicts and updates to finite values afterwards.

mod common;

use crowdsort::compute::{GpuBackend, GpuOptions, SharedBackend};
use crowdsort::motion::{MotionModel, TrackBatch, XyahParams};

fn boxes() -> Vec<[f32; 4]> {
    vec![
        [100.0, 200.0, 40.0, 90.0],
        [400.0, 220.0, 35.0, 80.0],
        [700.0, 260.0, 50.0, 110.0],
    ]
}

/// Pushes three tracks, poisons slot 1's covariance with NaN, updates all three, and checks
/// the outcome against a batch that never saw the poison.
fn run(backend: &SharedBackend, model: MotionModel) {
    let name = backend.name();
    let mut batch = TrackBatch::new(model);
    let mut clean = TrackBatch::new(model);
    for b in boxes() {
        batch.push(b);
        clean.push(b);
    }
    let (mean, mut cov) = (*batch.mean(1), *batch.cov(1));
    cov[0] = f32::NAN;
    batch.set_state(1, mean, cov);

    let dets: Vec<[f32; 4]> = boxes()
        .iter()
        .map(|b| [b[0] + 3.0, b[1] - 2.0, b[2] + 1.0, b[3] + 2.0])
        .collect();
    let conf = [0.9, 0.8, 0.7];
    let matches = [(0, 0), (1, 1), (2, 2)];
    let cpu = SharedBackend::cpu();
    for (b, m) in [(&mut batch, backend), (&mut clean, &cpu)] {
        m.call(|k| k.predict(b)).unwrap();
        m.update(b, &matches, &dets, &conf).unwrap();
    }
    let all = [0, 1, 2];
    backend.call(|k| k.fetch(&mut batch, &all)).unwrap();

    // Slot 1 is the fresh track its detection starts, exactly.
    let mut fresh = TrackBatch::new(model);
    fresh.push(dets[1]);
    assert_eq!(batch.mean(1), fresh.mean(0), "{name}: reset mean");
    assert_eq!(batch.cov(1), fresh.cov(0), "{name}: reset covariance");
    // The other slots equal the clean run (1e-4 relative, the CPU/GPU tolerance of
    // backend_parity.rs; bit-equal on the CPU).
    for i in [0, 2] {
        for (a, b) in batch.mean(i).iter().zip(clean.mean(i)) {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{name}: slot {i}: {a} vs {b}"
            );
        }
    }
    // And the reset track goes on with finite values.
    backend.call(|k| k.predict(&mut batch)).unwrap();
    backend.update(&mut batch, &matches, &dets, &conf).unwrap();
    backend.call(|k| k.fetch(&mut batch, &all)).unwrap();
    for i in 0..3 {
        assert!(
            batch.mean(i).iter().all(|v| v.is_finite()),
            "{name}: slot {i} mean"
        );
        assert!(
            batch.cov(i).iter().all(|v| v.is_finite()),
            "{name}: slot {i} covariance"
        );
    }
}

fn models() -> [MotionModel; 3] {
    let nsa = XyahParams {
        nsa: true,
        ..XyahParams::default()
    };
    [
        MotionModel::Xysr,
        MotionModel::Xyah(XyahParams::default()),
        MotionModel::Xyah(nsa),
    ]
}

#[test]
fn non_finite_state_is_reset_on_the_cpu() {
    for m in models() {
        run(&SharedBackend::cpu(), m);
    }
}

#[test]
fn non_finite_state_is_reset_on_the_gpu_with_resident_state() {
    let gpu = match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => SharedBackend::new(Box::new(g)),
        Err(e) => return common::skip(&format!("no Vulkan adapter ({e})")),
    };
    for m in models() {
        run(&gpu, m);
    }
}
