// ReID crops (box clipped and rounded outwards, OpenCV INTER_LINEAR 8-bit fixed-point resize,
// per-channel normalisation), one invocation per output pixel of one box; GPU twin of
// `fill_crop` (src/appearance/reid/crop.rs). The host uploads the RGB8 frame packed 4 bytes
// per u32 (little endian), the column and row taps of every box in frame coordinates (i0, i1,
// w0, w1 with 11-bit weights, the CPU twin's integers) and the CPU's normalisation table
// (3 x 256 floats), so the result is bit exact. Output: [boxes, 3, out_h, out_w] f32.

struct Params {
    src_w: u32,
    out_w: u32,
    out_h: u32,
    boxes: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> rgb: array<u32>;
@group(0) @binding(2) var<storage, read> xt: array<vec4<i32>>;
@group(0) @binding(3) var<storage, read> yt: array<vec4<i32>>;
@group(0) @binding(4) var<storage, read> norm: array<f32, 768>;
@group(0) @binding(5) var<storage, read_write> dst: array<f32>;

// Byte `i` of the packed frame.
fn byte_at(i: u32) -> i32 {
    return i32((rgb[i >> 2u] >> ((i & 3u) * 8u)) & 0xffu);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) g: vec3<u32>) {
    let plane = p.out_w * p.out_h;
    let b = g.y;
    if (g.x >= plane || b >= p.boxes) {
        return;
    }
    let x = g.x % p.out_w;
    let y = g.x / p.out_w;
    let tx = xt[b * p.out_w + x];
    let ty = yt[b * p.out_h + y];
    let stride = p.src_w * 3u;
    let r0 = u32(ty.x) * stride;
    let r1 = u32(ty.y) * stride;
    let c0 = u32(tx.x) * 3u;
    let c1 = u32(tx.y) * 3u;
    let base = b * 3u * plane + g.x;
    for (var c = 0u; c < 3u; c++) {
        let h0 = byte_at(r0 + c0 + c) * tx.z + byte_at(r0 + c1 + c) * tx.w;
        let h1 = byte_at(r1 + c0 + c) * tx.z + byte_at(r1 + c1 + c) * tx.w;
        let v = (((h0 >> 4u) * ty.z) >> 16u) + (((h1 >> 4u) * ty.w) >> 16u);
        let px = u32(clamp((v + 2) >> 2u, 0, 255));
        dst[base + c * plane] = norm[c * 256u + px];
    }
}
