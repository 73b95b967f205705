// Row-wise L2 normalisation of appearance embeddings (Wojke 2017 DeepSORT), one thread per
// row. Mirrors `crowdsort::association::cost::l2_normalize` (its summation order included):
// all-zero or non-finite-norm rows are left unchanged.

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

// The squared norm of the row at `o`, summed in the order of `association::cost::dot` (as
// `cosine.wgsl`'s `dot_rows`): lanes k mod 8 over the whole blocks of 8, combined as
// ((l0+l4)+(l2+l6))+((l1+l5)+(l3+l7)), then the leftover squares in index order.
fn norm2(o: u32) -> f32 {
    let whole = params.dim / 8u * 8u;
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var k = 0u; k < whole; k += 8u) {
        let x0 = vec4<f32>(rows[o + k], rows[o + k + 1u], rows[o + k + 2u], rows[o + k + 3u]);
        let x1 = vec4<f32>(rows[o + k + 4u], rows[o + k + 5u], rows[o + k + 6u], rows[o + k + 7u]);
        lo += x0 * x0;
        hi += x1 * x1;
    }
    let s = lo + hi;
    var d = (s.x + s.z) + (s.y + s.w);
    for (var k = whole; k < params.dim; k++) {
        d += rows[o + k] * rows[o + k];
    }
    return d;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let o = t * params.dim;
    let n = sqrt(norm2(o));
    if (n > 0.0 && n <= 3.40282347e38) {
        for (var k = 0u; k < params.dim; k++) {
            rows[o + k] = rows[o + k] / n;
        }
    }
}
