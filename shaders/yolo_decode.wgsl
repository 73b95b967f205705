// YOLOv8 detection head decoding (Ultralytics `non_max_suppression` before the NMS), one
// invocation per anchor; GPU twin of `decode_anchor` (src/detect/decode.rs). The head is
// `[1, 4 + C, N]` channel-major. Best class (first maximum, NaN scores never win), strict
// `score > conf`, optional class mask, `xywh` -> `xyxy` in network-input pixels, non-finite
// boxes dropped. Survivors are appended to `cands` through an atomic counter (unordered; the
// host sorts by score descending then anchor ascending, which is the CPU order).

struct Params {
    num_anchors: u32,
    num_classes: u32,
    use_mask: u32,
    pad0: u32,
    conf: f32,
    pad1: f32,
    pad2: f32,
    pad3: f32,
}

struct Cand {
    x1: f32,
    y1: f32,
    x2: f32,
    y2: f32,
    score: f32,
    cls: u32,
    anchor: u32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> head: array<f32>;
@group(0) @binding(2) var<storage, read> mask: array<u32>;
@group(0) @binding(3) var<storage, read_write> count: atomic<u32>;
@group(0) @binding(4) var<storage, read_write> cands: array<Cand>;

// Bit-level tests, immune to fast-math assumptions about NaN and infinity.
fn is_nan(v: f32) -> bool {
    let b = bitcast<u32>(v);
    return (b & 0x7f800000u) == 0x7f800000u && (b & 0x007fffffu) != 0u;
}

fn is_finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) g: vec3<u32>, @builtin(num_workgroups) nw: vec3<u32>) {
    let a = g.x + g.y * nw.x * 64u;
    let n = p.num_anchors;
    if (a >= n) {
        return;
    }
    var cls = 0u;
    var score = head[4u * n + a];
    if (is_nan(score)) {
        return;
    }
    for (var c = 1u; c < p.num_classes; c++) {
        let s = head[(4u + c) * n + a];
        if (!is_nan(s) && s > score) {
            cls = c;
            score = s;
        }
    }
    if (!(score > p.conf)) {
        return;
    }
    if (p.use_mask != 0u && mask[cls] == 0u) {
        return;
    }
    let cx = head[a];
    let cy = head[n + a];
    let hw = head[2u * n + a] * 0.5;
    let hh = head[3u * n + a] * 0.5;
    let b = vec4<f32>(cx - hw, cy - hh, cx + hw, cy + hh);
    if (!(is_finite(b.x) && is_finite(b.y) && is_finite(b.z) && is_finite(b.w))) {
        return;
    }
    let slot = atomicAdd(&count, 1u);
    cands[slot] = Cand(b.x, b.y, b.z, b.w, score, cls, a, 0u);
}
