// StrongSORT (Du 2023) appearance EMA: `g = alpha * g + (1 - alpha) * f`, then the row is
// L2-normalised by `normalize_row` of `norm_common.wgsl` (prepended when built), as
// `crowdsort::association::cost::l2_normalize` does. One thread per gallery row; the gallery
// is the `rows` binding.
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
@group(0) @binding(2) var<storage, read> feats: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let o = t * params.dim;
    let alpha = params.f0;
    let beta = 1.0 - alpha;
    for (var k = 0u; k < params.dim; k++) {
        rows[o + k] = alpha * rows[o + k] + beta * feats[o + k];
    }
    normalize_row(o);
}
