// Device-resident appearance rows (StrongSORT's EMA embeddings, Du 2023), one per track, kept
// in the `rows` binding between frames at stable row ids; the frame's detection embeddings in
// `feats`. Mirrors `crowdsort::compute::HostRows`, operation for operation:
// * `gather`: the frame's detections in the tracker's order, row `t` the input embedding
//   `order[t]` (the input bound as `feats`, the order as `pairs`, the result as `rows`),
//   L2-normalised as `association::cost::l2_normalize`;
// * `costs`: per candidate pair `(row, det)`, `1 - rows[row] . feats[det]`, the dot in the
//   order of `association::cost::dot` (as `cosine.wgsl`);
// * `min_costs`: per span query `(row, count, det)`, the smallest of those costs over rows
//   `row .. row + count`, from +inf with `<` (a DeepSORT bank's distance);
// * `blend`: per matched pair, `rows[row] = alpha * rows[row] + (1 - alpha) * feats[det]`,
//   then normalised (`association::cost::ema_blend`);
// * `init`: per new track, `rows[row] = feats[det]`, then normalised again (the official
//   track normalises the feature it keeps).
// Each dispatch covers the pairs `base .. base + n` of `pairs` and `out` on one page of rows
// (`rows` bound to it, the row ids page-local).
// requires: norm_common.wgsl

struct Params {
    // Pairs (or rows) of this dispatch, embedding length, EMA weight, first pair.
    n: u32,
    dim: u32,
    alpha: f32,
    base: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> rows: array<f32>;
@group(0) @binding(2) var<storage, read> feats: array<f32>;
// `(row, det)` pairs, two words each.
@group(0) @binding(3) var<storage, read> pairs: array<u32>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;

fn thread(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}

// `association::cost::dot` of row `r` and detection `d`: lanes k mod 8 over the whole blocks
// of 8 (two vec4 accumulators), combined as ((l0+l4)+(l2+l6))+((l1+l5)+(l3+l7)), then the
// leftover products in index order.
fn dot_pair(r: u32, d: u32) -> f32 {
    let a = r * params.dim;
    let b = d * params.dim;
    let whole = params.dim / 8u * 8u;
    var lo = vec4<f32>(0.0);
    var hi = vec4<f32>(0.0);
    for (var k = 0u; k < whole; k += 8u) {
        let x0 = vec4<f32>(rows[a + k], rows[a + k + 1u], rows[a + k + 2u], rows[a + k + 3u]);
        let y0 = vec4<f32>(feats[b + k], feats[b + k + 1u], feats[b + k + 2u], feats[b + k + 3u]);
        let x1 = vec4<f32>(rows[a + k + 4u], rows[a + k + 5u], rows[a + k + 6u], rows[a + k + 7u]);
        let y1 = vec4<f32>(feats[b + k + 4u], feats[b + k + 5u], feats[b + k + 6u], feats[b + k + 7u]);
        lo += x0 * y0;
        hi += x1 * y1;
    }
    let s = lo + hi;
    var v = (s.x + s.z) + (s.y + s.w);
    for (var k = whole; k < params.dim; k++) {
        v += rows[a + k] * feats[b + k];
    }
    return v;
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = thread(gid, nwg);
    if (t >= params.n) {
        return;
    }
    let o = t * params.dim;
    let f = pairs[t] * params.dim;
    for (var k = 0u; k < params.dim; k++) {
        rows[o + k] = feats[f + k];
    }
    normalize_row(o);
}

@compute @workgroup_size(64)
fn costs(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = thread(gid, nwg);
    if (t < params.n) {
        let p = 2u * (params.base + t);
        out[params.base + t] = 1.0 - dot_pair(pairs[p], pairs[p + 1u]);
    }
}

@compute @workgroup_size(64)
fn min_costs(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = thread(gid, nwg);
    if (t < params.n) {
        let p = 3u * (params.base + t);
        var m = bitcast<f32>(0x7f800000u);
        for (var k = 0u; k < pairs[p + 1u]; k++) {
            let v = 1.0 - dot_pair(pairs[p] + k, pairs[p + 2u]);
            if (v < m) {
                m = v;
            }
        }
        out[params.base + t] = m;
    }
}

@compute @workgroup_size(64)
fn blend(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = thread(gid, nwg);
    if (t >= params.n) {
        return;
    }
    let p = 2u * (params.base + t);
    let o = pairs[p] * params.dim;
    let f = pairs[p + 1u] * params.dim;
    let beta = 1.0 - params.alpha;
    for (var k = 0u; k < params.dim; k++) {
        rows[o + k] = params.alpha * rows[o + k] + beta * feats[f + k];
    }
    normalize_row(o);
}

@compute @workgroup_size(64)
fn init(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = thread(gid, nwg);
    if (t >= params.n) {
        return;
    }
    let p = 2u * (params.base + t);
    let o = pairs[p] * params.dim;
    let f = pairs[p + 1u] * params.dim;
    for (var k = 0u; k < params.dim; k++) {
        rows[o + k] = feats[f + k];
    }
    normalize_row(o);
}
