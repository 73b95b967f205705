// Row-wise L2 normalisation of appearance embeddings (Wojke 2017 DeepSORT), one thread per
// row. Mirrors `crowdsort::association::l2_normalize`: all-zero or non-finite-norm rows
// are left unchanged.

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
    let o = t * params.dim;
    var n2 = 0.0;
    for (var k = 0u; k < params.dim; k++) {
        let v = rows[o + k];
        n2 += v * v;
    }
    let n = sqrt(n2);
    if (n > 0.0 && n <= 3.40282347e38) {
        for (var k = 0u; k < params.dim; k++) {
            rows[o + k] = rows[o + k] / n;
        }
    }
}
