//! `ReidModel` batching against models whose batch is fixed or dynamic: a tiny ONNX model
//! (`Flatten` of a `[B, 3, 4, 2]` input into `[B, 24]`, written here as protobuf bytes) returns
//! each crop's normalised pixels, so the embedding of every box is known exactly from the CPU
//! crop. A fixed batch of 1 is run box by box, a fixed batch of 2 pads its last run, a dynamic
//! batch takes `max_batch` boxes per run, and all give the same rows in box order; a model
//! with two inputs or a rank-3 output is an error naming the tensor.

mod common;

use common::ort_available;
use crowdsort::appearance::reid::crop::{self, NormTable};
use crowdsort::appearance::reid::{ReidConfig, ReidModel};

/// Protobuf field `field` holding the varint `v`.
fn varint(field: u32, v: u64, out: &mut Vec<u8>) {
    key(field, 0, out);
    leb(v, out);
}

/// Protobuf field `field` holding the bytes `b` (a string or an embedded message).
fn bytes(field: u32, b: &[u8], out: &mut Vec<u8>) {
    key(field, 2, out);
    leb(b.len() as u64, out);
    out.extend_from_slice(b);
}

fn key(field: u32, wire: u32, out: &mut Vec<u8>) {
    leb(u64::from(field << 3 | wire), out);
}

fn leb(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// `ValueInfoProto` of a float tensor `name` with dims (`None`: the symbolic dim "B").
fn value_info(name: &str, dims: &[Option<u64>]) -> Vec<u8> {
    let mut shape = Vec::new();
    for d in dims {
        let mut dim = Vec::new();
        match d {
            Some(v) => varint(1, *v, &mut dim),
            None => bytes(2, b"B", &mut dim),
        }
        bytes(1, &dim, &mut shape);
    }
    let mut tensor = Vec::new();
    varint(1, 1, &mut tensor); // elem_type FLOAT
    bytes(2, &shape, &mut tensor);
    let mut ty = Vec::new();
    bytes(1, &tensor, &mut ty);
    let mut vi = Vec::new();
    bytes(1, name.as_bytes(), &mut vi);
    bytes(2, &ty, &mut vi);
    vi
}

/// An ONNX model (opset 13) flattening `[batch, 3, 4, 2]` inputs into `[batch, out_dims..]`.
fn flatten_model(batch: Option<u64>, inputs: usize, out_dims: &[Option<u64>]) -> Vec<u8> {
    let mut node = Vec::new();
    bytes(1, b"images", &mut node);
    bytes(2, b"output", &mut node);
    bytes(4, b"Flatten", &mut node);
    let mut graph = Vec::new();
    bytes(1, &node, &mut graph);
    bytes(2, b"flatten", &mut graph);
    bytes(
        11,
        &value_info("images", &[batch, Some(3), Some(4), Some(2)]),
        &mut graph,
    );
    if inputs == 2 {
        bytes(11, &value_info("extra", &[Some(1)]), &mut graph);
    }
    let mut out = vec![batch];
    out.extend_from_slice(out_dims);
    bytes(12, &value_info("output", &out), &mut graph);
    let mut opset = Vec::new();
    bytes(1, b"", &mut opset);
    varint(2, 13, &mut opset);
    let mut model = Vec::new();
    varint(1, 8, &mut model); // ir_version
    bytes(8, &opset, &mut model);
    bytes(7, &graph, &mut model);
    model
}

fn write_model(dir: &std::path::Path, name: &str, model: &[u8]) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, model).unwrap();
    path
}

#[test]
fn fixed_and_dynamic_batches_give_the_same_rows_in_box_order() {
    if !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (40u32, 30u32);
    let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 37 % 251) as u8).collect();
    let boxes: Vec<[f32; 4]> = (0..5)
        .map(|i| [i as f32 * 6.0, i as f32 * 3.0, 8.0 + i as f32, 10.0])
        .collect();
    // Expected: each box's crop, L2-normalised.
    let mut want = Vec::new();
    crop::fill_batch(
        &rgb,
        (w, h),
        &boxes,
        (2, 4),
        &NormTable::default(),
        &mut want,
    )
    .unwrap();
    crowdsort::association::cost::l2_normalize(&mut want, 24);
    for (name, batch, max_batch) in [
        ("fixed1.onnx", Some(1), 32),
        ("fixed2.onnx", Some(2), 32),
        ("dynamic.onnx", None, 2),
        ("dynamic32.onnx", None, 32),
    ] {
        let path = write_model(dir.path(), name, &flatten_model(batch, 1, &[Some(24)]));
        let cfg = ReidConfig {
            max_batch,
            ..ReidConfig::default()
        };
        let mut model = ReidModel::new(&path, &cfg).unwrap();
        assert_eq!((model.input_size(), model.dim()), ((2, 4), 24), "{name}");
        assert_eq!(
            model.batch(),
            batch.map_or(max_batch, |b| b as usize),
            "{name}"
        );
        let got = model.embed(&rgb, w, h, &boxes).unwrap();
        assert_eq!(got.len(), want.len(), "{name}");
        let diff = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        // Flatten copies values; only the normalisation's rounding can differ.
        assert!(diff < 1e-6, "{name}: rows differ by {diff}");
    }
}

#[test]
fn models_with_two_inputs_or_a_rank_3_output_are_refused() {
    if !ort_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let two = write_model(dir.path(), "two.onnx", &flatten_model(None, 2, &[Some(24)]));
    let e = ReidModel::new(&two, &ReidConfig::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("expected one input, found 2"), "{e}");
    let rank3 = write_model(
        dir.path(),
        "r3.onnx",
        &flatten_model(None, 1, &[Some(4), Some(6)]),
    );
    let e = ReidModel::new(&rank3, &ReidConfig::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("output") && e.contains("[B, D]"), "{e}");
}
