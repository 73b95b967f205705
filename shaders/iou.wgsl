// IoU matrices (Bewley 2016 SORT; `plus_one` = cython_bbox convention of Zhang 2022
// ByteTrack), one thread per output entry. Several independent (A, B) pairs share one
// dispatch (MultiStream): `segs` holds each pair's offsets. Mirrors
// `crowdsort::geometry::iou` (Rust `f32::min`/`max` NaN semantics emulated).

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

// One (A, B) pair: rows of A start at `a_off`, of B at `b_off`; B has `cols` rows; its
// outputs start at flattened index `out_off`.
struct Seg {
    a_off: u32,
    b_off: u32,
    cols: u32,
    out_off: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> segs: array<Seg>;
@group(0) @binding(2) var<storage, read> boxes_a: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> boxes_b: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;

// Rust `f32::min`: a NaN operand yields the other one.
fn rmin(a: f32, b: f32) -> f32 {
    return select(select(b, a, a < b), a, b != b);
}

// Rust `f32::max`: a NaN operand yields the other one.
fn rmax(a: f32, b: f32) -> f32 {
    return select(select(b, a, a > b), a, b != b);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = gid.x + gid.y * nwg.x * 64u;
    if (t >= params.n) {
        return;
    }
    let g = params.base + t;
    var s = 0u;
    for (var k = 0u; k < params.nseg; k++) {
        if (segs[k].out_off <= g) {
            s = k;
        }
    }
    let seg = segs[s];
    let local = g - seg.out_off;
    let a = boxes_a[seg.a_off + local / seg.cols];
    let b = boxes_b[seg.b_off + local % seg.cols];
    let pad = select(0.0, 1.0, params.flag != 0u);
    let iw = rmin(a.z, b.z) - rmax(a.x, b.x) + pad;
    let ih = rmin(a.w, b.w) - rmax(a.y, b.y) + pad;
    var inter = 0.0;
    if (iw > 0.0 && ih > 0.0) {
        inter = iw * ih;
    }
    let area_a = rmax(a.z - a.x + pad, 0.0) * rmax(a.w - a.y + pad, 0.0);
    let area_b = rmax(b.z - b.x + pad, 0.0) * rmax(b.w - b.y + pad, 0.0);
    let uni = area_a + area_b - inter;
    var v = 0.0;
    if (uni > 0.0) {
        let r = inter / uni;
        if (r >= 0.0) {
            v = rmin(r, 1.0);
        }
    }
    out[t] = v;
}
