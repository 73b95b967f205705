// Shared by `iou.wgsl` and `iou_pairs.wgsl` (the pipelines prepend it; `shaders_validate.rs`
// checks each composed module): IoU of two xyxy boxes with `pad` added to the extents
// (1 for cython_bbox's convention of Zhang 2022 ByteTrack, else 0), operation by operation
// `crowdsort::geometry::iou`, with Rust's `f32::min` / `max` NaN semantics.

// Rust `f32::min`: a NaN operand yields the other one.
fn rmin(a: f32, b: f32) -> f32 {
    return select(select(b, a, a < b), a, b != b);
}

// Rust `f32::max`: a NaN operand yields the other one.
fn rmax(a: f32, b: f32) -> f32 {
    return select(select(b, a, a > b), a, b != b);
}

fn iou_pad(a: vec4<f32>, b: vec4<f32>, pad: f32) -> f32 {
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
    return v;
}
