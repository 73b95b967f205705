// Cosine appearance distances (Wojke 2017 DeepSORT `_cosine_distance` /
// `_nn_cosine_distance`), one thread per output entry.
// * `matrix`: `1 - a_i . b_j` (`association::cosine_distance`, dot as `dot_rows` below).
// * `min_bank`: per (track, detection), the minimum of `1 - bank_r . det_j` over the
//   track's bank rows `rows[offsets[i] .. offsets[i + 1]]` (infinity when it has none).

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
@group(0) @binding(1) var<storage, read> lhs: array<f32>;
@group(0) @binding(2) var<storage, read> rhs: array<f32>;
@group(0) @binding(3) var<storage, read_write> out: array<f32>;
@group(0) @binding(4) var<storage, read> offsets: array<u32>;
@group(0) @binding(5) var<storage, read> bank_rows: array<u32>;

// `association::cost::dot`, in the same order: lanes k mod 8 over the whole blocks of 8
// (two vec4 accumulators: lanes 0-3 and 4-7), combined as ((l0+l4)+(l2+l6))+((l1+l5)+(l3+l7)),
// then the leftover products in index order.
fn dot_rows(i: u32, j: u32) -> f32 {
    let a = i * params.dim;
    let b = j * params.dim;
    let whole = params.dim / 8u * 8u;
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var k = 0u; k < whole; k += 8u) {
        let x0 = vec4<f32>(lhs[a + k], lhs[a + k + 1u], lhs[a + k + 2u], lhs[a + k + 3u]);
        let y0 = vec4<f32>(rhs[b + k], rhs[b + k + 1u], rhs[b + k + 2u], rhs[b + k + 3u]);
        let x1 = vec4<f32>(lhs[a + k + 4u], lhs[a + k + 5u], lhs[a + k + 6u], lhs[a + k + 7u]);
        let y1 = vec4<f32>(rhs[b + k + 4u], rhs[b + k + 5u], rhs[b + k + 6u], rhs[b + k + 7u]);
        lo += x0 * y0;
        hi += x1 * y1;
    }
    let s = lo + hi;
    var d = (s.x + s.z) + (s.y + s.w);
    for (var k = whole; k < params.dim; k++) {
        d += lhs[a + k] * rhs[b + k];
    }
    return d;
}

@compute @workgroup_size(64)
fn matrix(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let g = params.base + t;
    out[t] = 1.0 - dot_rows(g / params.cols, g % params.cols);
}

// `lhs` holds the bank rows, `rhs` the detections.
@compute @workgroup_size(64)
fn min_bank(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let g = params.base + t;
    let i = g / params.cols;
    let j = g % params.cols;
    var best = bitcast<f32>(0x7f800000u);
    for (var r = offsets[i]; r < offsets[i + 1u]; r++) {
        let d = 1.0 - dot_rows(bank_rows[r], j);
        if (d < best) {
            best = d;
        }
    }
    out[t] = best;
}
