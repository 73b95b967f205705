// Letterbox (Ultralytics YOLOv8 `LetterBox`, OpenCV `INTER_LINEAR` 8-bit fixed point), one
// invocation per network-input pixel; GPU twin of `Letterbox::pixel` (src/detect/letterbox.rs).
// The host uploads the RGB8 frame packed 4 bytes per u32 (little endian), the per-column and
// per-row taps (i0, i1, w0, w1 with 11-bit weights, the CPU twin's integers) and a 256-entry
// table of v / 255 (so the float conversion is bit exact). Output: CHW f32, plane c = channel c.

struct Params {
    src_w: u32,
    src_h: u32,
    dst_w: u32,
    dst_h: u32,
    new_w: u32,
    new_h: u32,
    left: u32,
    top: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> rgb: array<u32>;
@group(0) @binding(2) var<storage, read> xt: array<vec4<i32>>;
@group(0) @binding(3) var<storage, read> yt: array<vec4<i32>>;
@group(0) @binding(4) var<storage, read> lut: array<f32, 256>;
@group(0) @binding(5) var<storage, read_write> dst: array<f32>;

const PAD: i32 = 114;

// Byte `i` of the packed frame.
fn byte_at(i: u32) -> i32 {
    return i32((rgb[i >> 2u] >> ((i & 3u) * 8u)) & 0xffu);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) g: vec3<u32>) {
    let x = g.x;
    let y = g.y;
    if (x >= p.dst_w || y >= p.dst_h) {
        return;
    }
    var px = vec3<i32>(PAD, PAD, PAD);
    if (x >= p.left && y >= p.top && x - p.left < p.new_w && y - p.top < p.new_h) {
        let tx = xt[x - p.left];
        let ty = yt[y - p.top];
        let stride = p.src_w * 3u;
        let r0 = u32(ty.x) * stride;
        let r1 = u32(ty.y) * stride;
        let c0 = u32(tx.x) * 3u;
        let c1 = u32(tx.y) * 3u;
        for (var c = 0u; c < 3u; c++) {
            let h0 = byte_at(r0 + c0 + c) * tx.z + byte_at(r0 + c1 + c) * tx.w;
            let h1 = byte_at(r1 + c0 + c) * tx.z + byte_at(r1 + c1 + c) * tx.w;
            let v = (((h0 >> 4u) * ty.z) >> 16u) + (((h1 >> 4u) * ty.w) >> 16u);
            px[c] = clamp((v + 2) >> 2u, 0, 255);
        }
    }
    let plane = p.dst_w * p.dst_h;
    let i = y * p.dst_w + x;
    dst[i] = lut[px.x];
    dst[plane + i] = lut[px.y];
    dst[2u * plane + i] = lut[px.z];
}
