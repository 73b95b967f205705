// Row-wise L2 normalisation of appearance embeddings (Wojke 2017 DeepSORT), one thread per
// row: `normalize_row` of `norm_common.wgsl` (prepended when built), which mirrors
// `crowdsort::association::cost::l2_normalize`, summation order included.
// requires: norm_common.wgsl

struct Params {
    n: u32,
    cols: u32,
    base: u32,
    flag: u32,
    f0: f32,
    f1: f32,
    dim: u32,
    nseg: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> rows: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    normalize_row(t * params.dim);
}
