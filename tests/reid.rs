//! ReID (`crowdsort::appearance::reid`): the WGSL crops equal the CPU crops bit for bit on
//! seeded frames and boxes (degenerate, 1-px, partly and wholly outside, whole image; one
//! dispatch and several), OSNet embeddings of the reference detections agree with the
//! reference pipeline's `osnet_x0_25.npy`, batching does not change embeddings, and a model
//! of the wrong shape is an error naming its tensor.
//!
//! Without a Vulkan adapter, ONNX Runtime or the shared data a test prints `SKIPPED: ...`
//! and passes, unless `CROWDSORT_STRICT=1`.

mod common;

use common::{ort_available, shared_path, skip};
use crowdsort::appearance::reid::crop::{self, NormTable};
use crowdsort::appearance::reid::{GpuCrops, ReidConfig, ReidModel};
use crowdsort::compute::GpuOptions;
use crowdsort::detect::{GpuDetect, Letterbox};
use crowdsort::io::{load_image, npy, read_detections};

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
        lo + (hi - lo) * (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Boxes of every awkward kind in a `w x h` frame, then random ones.
fn boxes(rng: &mut Rng, w: u32, h: u32, random: usize) -> Vec<[f32; 4]> {
    let (wf, hf) = (w as f32, h as f32);
    let mut b = vec![
        [0.0, 0.0, wf, hf],                         // whole image
        [-20.0, -10.0, wf + 40.0, hf + 30.0],       // larger than the image
        [wf * 0.5, hf * 0.5, 0.0, 0.0],             // degenerate
        [wf * 0.3, hf * 0.2, 1.0, 1.0],             // one pixel
        [wf * 0.3 + 0.5, hf * 0.2 + 0.5, 0.3, 0.7], // inside one pixel
        [-5.0, hf * 0.5, 12.0, hf],                 // partly outside, left and bottom
        [wf - 3.0, -4.0, 50.0, 9.0],                // partly outside, right and top
        [wf + 10.0, hf + 10.0, 5.0, 5.0],           // wholly outside
    ];
    for _ in 0..random {
        let x = rng.f(-0.1 * wf, wf);
        let y = rng.f(-0.1 * hf, hf);
        b.push([x, y, rng.f(0.0, 0.6 * wf), rng.f(0.0, 0.9 * hf)]);
    }
    b
}

fn frame(rng: &mut Rng, w: u32, h: u32) -> Vec<u8> {
    (0..w * h * 3).map(|_| (rng.next() >> 56) as u8).collect()
}

#[test]
fn gpu_crops_equal_cpu_crops_bit_for_bit() {
    let Some(gpu) = GpuCrops::new(&GpuOptions::default())
        .map_err(|e| skip(&format!("no Vulkan adapter ({e})")))
        .ok()
    else {
        return;
    };
    let mut rng = Rng(0x5eed_c40b);
    let table = NormTable::default();
    for (w, h) in [(1, 1), (7, 3), (640, 480), (1920, 1080)] {
        let rgb = frame(&mut rng, w, h);
        let b = boxes(&mut rng, w, h, 12);
        for out in [(128, 256), (64, 128), (13, 7)] {
            let (mut cpu, mut dev) = (Vec::new(), Vec::new());
            crop::fill_batch(&rgb, (w, h), &b, out, &table, &mut cpu).unwrap();
            gpu.crops(&rgb, (w, h), &b, out, &table, &mut dev).unwrap();
            assert_eq!(cpu.len(), b.len() * 3 * (out.0 * out.1) as usize);
            // Tolerance 0: the kernel runs the CPU's integer taps and table look-ups.
            if let Some(i) = (0..cpu.len()).find(|&i| cpu[i].to_bits() != dev[i].to_bits()) {
                panic!(
                    "{w}x{h} -> {out:?}: value {i}: cpu {} gpu {}",
                    cpu[i], dev[i]
                );
            }
        }
    }
}

#[test]
fn gpu_crops_split_batches_over_the_binding_limit() {
    // 64 KiB bindings hold 2 crops of 3 x 64 x 32 floats: 23 boxes take 12 dispatches.
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(64 * 1024),
        ..GpuOptions::default()
    };
    let Some(gpu) = GpuCrops::new(&opts)
        .map_err(|e| skip(&format!("no Vulkan adapter ({e})")))
        .ok()
    else {
        return;
    };
    let mut rng = Rng(7);
    let (w, h) = (100, 80);
    let rgb = frame(&mut rng, w, h);
    let b = boxes(&mut rng, w, h, 15);
    let table = NormTable::default();
    let (mut cpu, mut dev) = (Vec::new(), Vec::new());
    crop::fill_batch(&rgb, (w, h), &b, (32, 64), &table, &mut cpu).unwrap();
    gpu.crops(&rgb, (w, h), &b, (32, 64), &table, &mut dev)
        .unwrap();
    assert!(cpu == dev, "chunked GPU crops differ from the CPU's");
}

/// Crops on the detector's device read the frame its letterbox kept there (the host's copy
/// given alongside is garbage, so a crop equal to the real frame's proves no upload was used),
/// and once the ring has reused the frame's slot they fall back to the host's copy.
#[test]
fn gpu_crops_read_the_frame_the_letterbox_kept_on_the_device() {
    let Some(det) = GpuDetect::new(&GpuOptions::default())
        .map_err(|e| skip(&format!("no Vulkan adapter ({e})")))
        .ok()
    else {
        return;
    };
    let gpu = GpuCrops::on_device_of(&det).unwrap();
    let mut rng = Rng(0xf4a3e);
    let table = NormTable::default();
    let (w, h) = (320, 200);
    let lb = Letterbox::new(w, h, 64, 64).unwrap();
    let mut input = vec![0.0; 3 * 64 * 64];
    let rgb = frame(&mut rng, w, h);
    let kept = det.letterbox_kept(&lb, &rgb, &mut input).unwrap();
    let mut want = vec![0.0; input.len()];
    lb.fill_chw(&rgb, &mut want).unwrap();
    assert!(input == want, "the kept letterbox is the letterbox");
    let b = boxes(&mut rng, w, h, 10);
    let garbage = frame(&mut rng, w, h);
    let (mut cpu, mut dev) = (Vec::new(), Vec::new());
    crop::fill_batch(&rgb, (w, h), &b, (32, 64), &table, &mut cpu).unwrap();
    let on_device = gpu
        .crops_from(&kept, &garbage, (w, h), &b, ((32, 64), &table), &mut dev)
        .unwrap();
    assert!(on_device, "the kept frame is read on the device");
    assert!(cpu == dev, "crops of the kept frame differ from the CPU's");
    // Ten more frames reuse every slot of the ring: the old handle is stale.
    for _ in 0..10 {
        let other = frame(&mut rng, w, h);
        det.letterbox_kept(&lb, &other, &mut input).unwrap();
    }
    let on_device = gpu
        .crops_from(&kept, &garbage, (w, h), &b, ((32, 64), &table), &mut dev)
        .unwrap();
    assert!(!on_device, "a reused slot is not read");
    crop::fill_batch(&garbage, (w, h), &b, (32, 64), &table, &mut cpu).unwrap();
    assert!(cpu == dev, "a stale frame falls back to the host's copy");
    // Crops on another device cannot read this device's frames and upload instead.
    let own = GpuCrops::new(&GpuOptions::default()).unwrap();
    let fresh = det.letterbox_kept(&lb, &rgb, &mut input).unwrap();
    let used = own
        .crops_from(&fresh, &garbage, (w, h), &b, ((32, 64), &table), &mut dev)
        .unwrap();
    assert!(
        !used && cpu == dev,
        "another device uploads the host's copy"
    );
}

fn osnet() -> Option<std::path::PathBuf> {
    let model = shared_path("models/osnet_x0_25_msmt17.onnx")?;
    ort_available().then_some(model)
}

#[test]
fn osnet_embeddings_match_the_reference_pipeline() {
    let (Some(model), Some(seq)) = (osnet(), shared_path("data/frames/TUD-Campus")) else {
        return;
    };
    let dets = read_detections(&seq.join("reference/det_yolov8n_int8.txt")).unwrap();
    let want = npy::read_npy_f32(&seq.join("reference/osnet_x0_25.npy")).unwrap();
    assert_eq!(want.rows, dets.len());
    let mut reid = ReidModel::new(&model, &ReidConfig::default()).unwrap();
    assert_eq!((reid.input_size(), reid.dim()), ((128, 256), 512));
    let (mut worst, mut count) = (1.0f32, 0);
    for frame in (1..=71).step_by(5) {
        let img = load_image(&seq.join(format!("img1/{frame:06}.jpg"))).unwrap();
        // The reference embeds the detections StrongSORT keeps (score >= 0.6).
        let rows: Vec<usize> = (0..dets.len())
            .filter(|&i| dets[i].frame == frame && dets[i].conf >= 0.6)
            .collect();
        let b: Vec<[f32; 4]> = rows
            .iter()
            .map(|&i| dets[i].tlwh().map(|v| v as f32))
            .collect();
        let emb = reid
            .embed(img.as_raw(), img.width(), img.height(), &b)
            .unwrap();
        for (k, &i) in rows.iter().enumerate() {
            let got = &emb[k * 512..(k + 1) * 512];
            let norm: f32 = got.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-5, "row {i}: norm {norm}");
            let cos: f32 = got.iter().zip(want.row(i)).map(|(a, b)| a * b).sum();
            worst = worst.min(cos);
            count += 1;
        }
    }
    assert!(count > 50, "only {count} embeddings compared");
    // Measured: min cosine 0.99992 over the sequence from crowdsort's own (unrounded)
    // detections; the file's 3-decimal boxes move a few crop edges by one pixel.
    assert!(
        worst > 0.999,
        "worst cosine similarity to the reference {worst}"
    );
}

#[test]
fn batching_does_not_change_embeddings_and_no_box_costs_nothing() {
    let (Some(model), Some(img)) = (osnet(), shared_path("data/images/bus.jpg")) else {
        return;
    };
    let img = load_image(&img).unwrap();
    let mut rng = Rng(99);
    let b = boxes(&mut rng, img.width(), img.height(), 9);
    let mut whole = ReidModel::new(&model, &ReidConfig::default()).unwrap();
    let one = ReidConfig {
        max_batch: 1,
        ..ReidConfig::default()
    };
    let mut single = ReidModel::new(&model, &one).unwrap();
    let (w, h) = (img.width(), img.height());
    let a = whole.embed(img.as_raw(), w, h, &b).unwrap();
    let c = single.embed(img.as_raw(), w, h, &b).unwrap();
    assert_eq!(a.len(), b.len() * 512);
    let diff = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(diff < 1e-4, "batch of {} vs one at a time: {diff}", b.len());
    let (none, t) = whole.embed_timed(img.as_raw(), w, h, &[]).unwrap();
    assert!(none.is_empty() && t.inference.is_zero() && t.crop.is_zero());
}

#[test]
fn models_of_the_wrong_shape_name_the_tensor() {
    let (Some(_), Some(yolo)) = (osnet(), shared_path("models/yolov8n_int8.onnx")) else {
        return;
    };
    let err = ReidModel::new(&yolo, &ReidConfig::default())
        .err()
        .expect("a detector is not a ReID model")
        .to_string();
    assert!(err.contains("output0") && err.contains("[B, D]"), "{err}");
    let missing = ReidModel::new("no/such/model.onnx".as_ref(), &ReidConfig::default());
    let err = missing.err().expect("missing file").to_string();
    assert!(err.contains("no/such/model.onnx"), "{err}");
}

#[test]
fn bad_frames_and_boxes_are_errors() {
    let Some(model) = osnet() else {
        return;
    };
    let mut reid = ReidModel::new(&model, &ReidConfig::default()).unwrap();
    let err = reid
        .embed(&[0; 10], 4, 4, &[[0.0, 0.0, 2.0, 2.0]])
        .unwrap_err();
    assert!(err.to_string().contains("expected 48"), "{err}");
    let err = reid
        .embed(&[0; 48], 4, 4, &[[f32::NAN, 0.0, 2.0, 2.0]])
        .unwrap_err();
    assert!(err.to_string().contains("NaN"), "{err}");
}
