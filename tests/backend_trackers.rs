//! The trackers on the CPU and on the Vulkan backend give the same tracks: same rows, same
//! ids, boxes within 1e-3 px, on the seven MOT17 FRCNN training sequences with their public
//! detections, every frame of every sequence, for all five trackers. DeepSORT and StrongSORT get
//! seeded synthetic embeddings (`set_synthetic_embeddings`: 128-d for StrongSORT, 32-d for
//! DeepSORT, whose 100-sample banks are the slowest kernel on lavapipe). Each tracker is its own
//! test so that they run in parallel.
//!
//! Also: `--backend auto`'s fallback. A backend that fails with a GPU error after `N` calls,
//! shared with CPU fallback, must give exactly the CPU's tracks (no track lost at the switch);
//! without fallback the typed error reaches the caller.
//!
//! Without a Vulkan adapter the GPU test prints `SKIPPED: no Vulkan adapter` and passes,
//! unless `CROWDSORT_STRICT=1` (as `tests/backend_parity.rs` does).

mod common;

use std::path::Path;

use crowdsort::compute::{Backend, CpuBackend, GpuBackend, GpuOptions, SharedBackend};
use crowdsort::io::{self, MotRecord, read_detections, read_seqinfo};
use crowdsort::motion::TrackBatch;
use crowdsort::trackers::{self, AssociationMode, SequenceDetections, TrackerKind, run_sequence};
use crowdsort::{Error, GpuError, Result};

const MOT17: [&str; 7] = ["02", "04", "05", "09", "10", "11", "13"];
/// Largest allowed box difference, in pixels.
const TOL: f64 = 1e-3;

/// The Vulkan backend, or `None` after `SKIPPED: no Vulkan adapter` (a failure with
/// `CROWDSORT_STRICT=1`).
fn gpu() -> Option<GpuBackend> {
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => Some(g),
        Err(e) => {
            common::skip(&format!("no Vulkan adapter ({e})"));
            None
        }
    }
}

fn mot17(seq: &str, dim: usize) -> Option<(f64, SequenceDetections)> {
    let dir = common::shared_path(&format!("data/MOT17/MOT17-{seq}-FRCNN"))?;
    let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let dets = read_detections(&dir.join("det/det.txt")).unwrap();
    let mut s = SequenceDetections::from_records(&dets, info.seq_length, None).unwrap();
    if dim > 0 {
        s.set_synthetic_embeddings(dim, 0x5eed);
    }
    Some((info.frame_rate, s))
}

/// Same rows in the same order (frame, id), boxes within [`TOL`]; returns the largest
/// box difference.
fn compare(what: &str, cpu: &[MotRecord], gpu: &[MotRecord]) -> f64 {
    assert_eq!(cpu.len(), gpu.len(), "{what}: number of rows");
    let mut worst = 0.0f64;
    for (c, g) in cpu.iter().zip(gpu) {
        assert_eq!((c.frame, c.id), (g.frame, g.id), "{what}: row order / id");
        for (a, b) in [(c.x, g.x), (c.y, g.y), (c.w, g.w), (c.h, g.h)] {
            worst = worst.max((a - b).abs());
        }
        assert!(
            worst <= TOL,
            "{what}: frame {} id {}: {c:?} vs {g:?}",
            c.frame,
            c.id
        );
    }
    worst
}

/// Runs `kind` on every MOT17 FRCNN sequence on the CPU and on the GPU in each association
/// `mode`, and compares every GPU run with the CPU's (`Auto`) tracks.
fn gpu_equals_cpu(kind: TrackerKind, dim: usize, modes: &[AssociationMode]) {
    let Some(g) = gpu() else { return };
    let gpu = SharedBackend::new(Box::new(g));
    let adapter = gpu.name();
    let cpu = SharedBackend::cpu();
    let (mut worst, mut rows) = (0.0f64, 0usize);
    for seq in MOT17 {
        let Some((fps, s)) = mot17(seq, dim) else {
            return;
        };
        let run = |b: &SharedBackend, mode: AssociationMode| {
            let mut t = trackers::build(kind, None, fps, b).unwrap();
            t.set_association(mode);
            run_sequence(t.as_mut(), &s).unwrap()
        };
        let c = run(&cpu, AssociationMode::Auto);
        for &mode in modes {
            let g = run(&gpu, mode);
            let what = format!("{} {mode:?} MOT17-{seq}", kind.name());
            worst = worst.max(compare(&what, &c, &g));
        }
        rows += c.len();
    }
    println!(
        "{} on cpu vs {adapter} ({modes:?}): {rows} rows, ids equal, max box difference \
         {worst:.2e} px",
        kind.name()
    );
}

#[test]
fn sort_gpu_equals_cpu_on_mot17() {
    gpu_equals_cpu(TrackerKind::Sort, 0, &[AssociationMode::Auto]);
}

#[test]
fn bytetrack_gpu_equals_cpu_on_mot17() {
    gpu_equals_cpu(TrackerKind::ByteTrack, 0, &[AssociationMode::Auto]);
}

#[test]
fn ocsort_gpu_equals_cpu_on_mot17() {
    gpu_equals_cpu(TrackerKind::OcSort, 0, &[AssociationMode::Auto]);
}

/// The appearance trackers' gated stages take the sparse path in `Auto` (gates from the
/// device, costs on the host); `Dense` runs the device's gating and cosine kernels.
const BOTH: [AssociationMode; 2] = [AssociationMode::Auto, AssociationMode::Dense];

#[test]
fn strongsort_gpu_equals_cpu_on_mot17() {
    gpu_equals_cpu(TrackerKind::StrongSort, 128, &BOTH);
}

#[test]
fn deepsort_gpu_equals_cpu_on_mot17() {
    gpu_equals_cpu(TrackerKind::DeepSort, 32, &BOTH);
}

/// [`CpuBackend`] that fails with a GPU error from its `fail_at`-th call on.
struct FailAfter {
    calls: usize,
    fail_at: usize,
}

impl FailAfter {
    fn tick(&mut self) -> Result<()> {
        self.calls += 1;
        if self.calls >= self.fail_at {
            return Err(Error::Gpu(GpuError::DeviceLost("injected".to_string())));
        }
        Ok(())
    }
}

impl crowdsort::compute::RowBackend for FailAfter {}

impl Backend for FailAfter {
    fn name(&self) -> String {
        "fail-after".to_string()
    }
    fn predict(&mut self, tracks: &mut TrackBatch) -> Result<()> {
        self.tick()?;
        CpuBackend.predict(tracks)
    }
    fn update(
        &mut self,
        tracks: &mut TrackBatch,
        matches: &[(usize, usize)],
        dets_tlwh: &[[f32; 4]],
        det_conf: &[f32],
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.update(tracks, matches, dets_tlwh, det_conf)
    }
    fn iou_matrix(
        &mut self,
        a: &[[f32; 4]],
        b: &[[f32; 4]],
        plus_one: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.iou_matrix(a, b, plus_one, out)
    }
    fn gating_matrix(
        &mut self,
        tracks: &TrackBatch,
        idx: &[usize],
        dets: &[[f32; 4]],
        only_position: bool,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.gating_matrix(tracks, idx, dets, only_position, out)
    }
    fn cosine_matrix(
        &mut self,
        a: &[f32],
        b: &[f32],
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.cosine_matrix(a, b, dim, out)
    }
    fn cosine_min_bank(
        &mut self,
        dets: &[f32],
        bank: &[f32],
        owner: &[u32],
        n_tracks: usize,
        dim: usize,
        out: &mut Vec<f32>,
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.cosine_min_bank(dets, bank, owner, n_tracks, dim, out)
    }
    fn l2_normalize(&mut self, rows: &mut [f32], dim: usize) -> Result<()> {
        self.tick()?;
        CpuBackend.l2_normalize(rows, dim)
    }
    fn ema_update(
        &mut self,
        g: &mut [f32],
        rows: &[usize],
        feats: &[f32],
        dim: usize,
        alpha: f32,
    ) -> Result<()> {
        self.tick()?;
        CpuBackend.ema_update(g, rows, feats, dim, alpha)
    }
}

fn demo() -> (f64, SequenceDetections) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/gt/DEMO-01");
    let info = read_seqinfo(&dir.join("seqinfo.ini")).unwrap();
    let recs = read_detections(&dir.join("det/det.txt")).unwrap();
    let mut s = SequenceDetections::from_records(&recs, info.seq_length, None).unwrap();
    let npy = io::npy::read_npy_f32(&dir.join("reference/features.npy")).unwrap();
    io::npy::attach_embeddings(&mut s, npy).unwrap();
    s.warps = Some(
        io::warps::read_warps(&dir.join("reference/ecc.json"), "DEMO-01", info.seq_length).unwrap(),
    );
    (info.frame_rate, s)
}

#[test]
fn failing_backend_falls_back_to_the_cpu_without_losing_tracks() {
    let (fps, seq) = demo();
    for kind in TrackerKind::ALL {
        let mut t = trackers::build(kind, None, fps, &SharedBackend::cpu()).unwrap();
        let want = run_sequence(t.as_mut(), &seq).unwrap();
        assert!(!want.is_empty(), "{}", kind.name());
        for fail_at in [1, 7, 100] {
            let failing = FailAfter { calls: 0, fail_at };
            let shared = SharedBackend::with_cpu_fallback(Box::new(failing));
            let mut t = trackers::build(kind, None, fps, &shared).unwrap();
            let got = run_sequence(t.as_mut(), &seq).unwrap();
            assert_eq!(got, want, "{} failing at call {fail_at}", kind.name());
            assert_eq!(shared.name(), "cpu");
        }
        let strict = SharedBackend::new(Box::new(FailAfter {
            calls: 0,
            fail_at: 7,
        }));
        let mut t = trackers::build(kind, None, fps, &strict).unwrap();
        let e = run_sequence(t.as_mut(), &seq).unwrap_err();
        assert!(matches!(e, Error::Gpu(GpuError::DeviceLost(_))), "{e}");
    }
}

#[test]
fn a_device_lost_mid_call_hands_over_to_the_cpu_without_losing_tracks() {
    // A real GPU backend (the host-state path of `--backend auto`) whose device is lost at
    // its k-th wait: during a predict, an IoU read-back or an update's read-back, whichever
    // the k-th one is. The CPU then continues from the same track state.
    if gpu().is_none() {
        return;
    }
    let (fps, seq) = demo();
    for kind in TrackerKind::ALL {
        let mut t = trackers::build(kind, None, fps, &SharedBackend::cpu()).unwrap();
        let want = run_sequence(t.as_mut(), &seq).unwrap();
        for k in [1, 2, 3, 5, 8, 13, 21, 60] {
            let opts = GpuOptions {
                host_state: true,
                fail_at_wait: Some(k),
                ..Default::default()
            };
            let g = GpuBackend::new(&opts).unwrap();
            let shared = SharedBackend::with_cpu_fallback(Box::new(g));
            let mut t = trackers::build(kind, None, fps, &shared).unwrap();
            let got = run_sequence(t.as_mut(), &seq).unwrap();
            compare(&format!("{} lost at wait {k}", kind.name()), &want, &got);
            assert_eq!(shared.name(), "cpu", "{}: wait {k}", kind.name());
        }
        // `--backend gpu` (state on the device): one clear error.
        let opts = GpuOptions {
            fail_at_wait: Some(5),
            ..Default::default()
        };
        let strict = SharedBackend::new(Box::new(GpuBackend::new(&opts).unwrap()));
        let mut t = trackers::build(kind, None, fps, &strict).unwrap();
        let e = run_sequence(t.as_mut(), &seq).unwrap_err();
        assert!(matches!(e, Error::Gpu(GpuError::DeviceLost(_))), "{e}");
    }
}
