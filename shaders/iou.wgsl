// IoU matrices (Bewley 2016 SORT; `plus_one` = cython_bbox convention of Zhang 2022
// ByteTrack), one thread per output entry. Several independent (A, B) pairs share one
// dispatch (MultiStream): `segs` holds each pair's offsets. Mirrors
// `crowdsort::geometry::iou` through `iou_pad` of `iou_common.wgsl`, prepended when built.
// requires: iou_common.wgsl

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
    out[t] = iou_pad(a, b, pad);
}
