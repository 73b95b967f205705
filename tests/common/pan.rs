//! Synthetic camera motion over real frames: a virtual camera of `view` size looks at a real
//! frame through a pose (view pixel to source pixel), rendered by bilinear sampling, so that
//! the warp between two rendered frames is known exactly.

use glam::{Mat3, Vec2};

/// Renders the `view_w x view_h` RGB8 view of `src` (`src_w x src_h`, RGB8) through `pose`
/// (view pixel centre to source pixel), bilinear, clamped at the source borders.
pub fn render(src: &[u8], src_w: u32, src_h: u32, pose: Mat3, view_w: u32, view_h: u32) -> Vec<u8> {
    let (sw, sh) = (src_w as usize, src_h as usize);
    let mut out = Vec::with_capacity(view_w as usize * view_h as usize * 3);
    for y in 0..view_h {
        for x in 0..view_w {
            let s = pose.transform_point2(Vec2::new(x as f32, y as f32));
            let fx = s.x.clamp(0.0, (sw - 1) as f32);
            let fy = s.y.clamp(0.0, (sh - 1) as f32);
            let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(sw - 1), (y0 + 1).min(sh - 1));
            let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
            for c in 0..3 {
                let p = |xx: usize, yy: usize| f32::from(src[(yy * sw + xx) * 3 + c]);
                let top = p(x0, y0) * (1.0 - ax) + p(x1, y0) * ax;
                let bottom = p(x0, y1) * (1.0 - ax) + p(x1, y1) * ax;
                out.push((top * (1.0 - ay) + bottom * ay).round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    out
}

/// The warp `d` (view pixels of one frame to the next) about the view centre `(cx, cy)`:
/// rotation `angle`, scale `scale`, then translation `(tx, ty)`.
pub fn motion(angle: f32, scale: f32, tx: f32, ty: f32, cx: f32, cy: f32) -> Mat3 {
    let c = Vec2::new(cx, cy);
    Mat3::from_translation(c + Vec2::new(tx, ty))
        * Mat3::from_scale_angle_translation(Vec2::splat(scale), angle, Vec2::ZERO)
        * Mat3::from_translation(-c)
}
