//! Drawing one person: simple filled shapes (rectangles, ellipses, tapering quads) in colours
//! picked from the person's id.

use image::RgbImage;

use crate::synth::rng::mix64;

type Rgb = [u8; 3];

fn hsv(h: f32, s: f32, v: f32) -> Rgb {
    let c = v * s;
    let hp = (h.rem_euclid(1.0)) * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|u| ((u + m) * 255.0).round() as u8)
}

fn shade(c: Rgb, k: f32) -> Rgb {
    c.map(|u| (u as f32 * k).min(255.0) as u8)
}

/// Fills `[x0, x1) x [y0, y1)` (pixel centres inside), clipped to the image.
fn rect(img: &mut RgbImage, x0: f32, y0: f32, x1: f32, y1: f32, c: Rgb) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let xa = ((x0 - 0.5).ceil() as i64).max(0);
    let xb = ((x1 - 0.5).ceil() as i64).min(w);
    let ya = ((y0 - 0.5).ceil() as i64).max(0);
    let yb = ((y1 - 0.5).ceil() as i64).min(h);
    for y in ya..yb {
        for x in xa..xb {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    }
}

/// Fills an ellipse; with `alpha < 1` blends `c` over what is there.
fn ellipse(img: &mut RgbImage, cx: f32, cy: f32, rx: f32, ry: f32, c: Rgb, alpha: f32) {
    if rx <= 0.0 || ry <= 0.0 {
        return;
    }
    let (w, h) = (img.width() as i64, img.height() as i64);
    let ya = ((cy - ry - 0.5).ceil() as i64).max(0);
    let yb = ((cy + ry - 0.5).ceil() as i64).min(h);
    for y in ya..yb {
        let dy = (y as f32 + 0.5 - cy) / ry;
        let half = rx * (1.0 - dy * dy).max(0.0).sqrt();
        let xa = ((cx - half - 0.5).ceil() as i64).max(0);
        let xb = ((cx + half - 0.5).ceil() as i64).min(w);
        for x in xa..xb {
            let p = img.get_pixel_mut(x as u32, y as u32);
            for (v, &c) in p.0.iter_mut().zip(&c) {
                *v = (*v as f32 * (1.0 - alpha) + c as f32 * alpha) as u8;
            }
        }
    }
}

const SKIN: [Rgb; 5] = [
    [241, 194, 167],
    [224, 172, 132],
    [198, 134, 96],
    [141, 85, 54],
    [96, 60, 40],
];
const TROUSERS: [Rgb; 6] = [
    [40, 48, 80],
    [30, 30, 34],
    [90, 90, 96],
    [96, 72, 48],
    [150, 132, 96],
    [60, 80, 60],
];
const HAIR: [Rgb; 4] = [[30, 22, 16], [70, 46, 26], [150, 110, 60], [120, 120, 120]];

/// Fills the shape between rows `y0` and `y1` whose left and right edges run linearly from
/// `top` (`[left, right]` at `y0`) to `bottom` (at `y1`).
fn taper(img: &mut RgbImage, y0: f32, y1: f32, top: [f32; 2], bottom: [f32; 2], c: Rgb) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let ya = ((y0 - 0.5).ceil() as i64).max(0);
    let yb = ((y1 - 0.5).ceil() as i64).min(h);
    for y in ya..yb {
        let t = ((y as f32 + 0.5 - y0) / (y1 - y0)).clamp(0.0, 1.0);
        let l = top[0] + (bottom[0] - top[0]) * t;
        let r = top[1] + (bottom[1] - top[1]) * t;
        let xa = ((l - 0.5).ceil() as i64).max(0);
        let xb = ((r - 0.5).ceil() as i64).min(w);
        for x in xa..xb {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    }
}

/// Draws person `id` in box `b` (`[x, y, w, h]`): shadow, legs apart by `stride` (0: feet
/// together, 1: mid-stride), shoes, arms, a tapering shaded torso, neck and head with hair.
pub(super) fn figure(img: &mut RgbImage, id: u64, b: [f32; 4], stride: f32) {
    let [x, y, w, h] = b;
    let hsh = mix64(id ^ 0xC0FF_EE00);
    let shirt = hsv(
        (hsh & 0xFFFF) as f32 / 65536.0,
        0.45 + ((hsh >> 16) & 0xFF) as f32 / 600.0,
        0.45 + ((hsh >> 24) & 0xFF) as f32 / 600.0,
    );
    let skin = SKIN[(hsh >> 32) as usize % SKIN.len()];
    let trousers = TROUSERS[(hsh >> 40) as usize % TROUSERS.len()];
    let hair = HAIR[(hsh >> 48) as usize % HAIR.len()];
    let cx = x + w / 2.0;
    let u = |f: f32| f * h;
    ellipse(img, cx, y + 0.985 * h, 0.5 * w, 0.025 * h, [0, 0, 0], 0.35);
    // Legs from the hips to the ankles, spread by the stride; shoes.
    let spread = 0.02 + 0.11 * stride;
    let (hip, ankle) = (y + u(0.5), y + u(0.955));
    for side in [-1.0f32, 1.0] {
        let foot = cx + side * u(spread);
        let inner = cx + side * u(0.008);
        let outer = cx + side * u(0.095);
        let (l0, r0) = if side < 0.0 {
            (outer, inner)
        } else {
            (inner, outer)
        };
        taper(
            img,
            hip,
            ankle,
            [l0, r0],
            [foot - u(0.035), foot + u(0.035)],
            trousers,
        );
        ellipse(
            img,
            foot + side * u(0.01),
            y + u(0.965),
            u(0.05),
            u(0.025),
            [28, 26, 24],
            1.0,
        );
    }
    // Arms hang beside the torso, a little outwards; sleeves, then hands.
    let sleeve = shade(shirt, 0.78);
    for side in [-1.0f32, 1.0] {
        let (a, b) = (cx + side * u(0.105), cx + side * u(0.155));
        let (c, d) = (cx + side * u(0.125), cx + side * u(0.17));
        let (t0, t1) = if side < 0.0 {
            ([b, a], [d, c])
        } else {
            ([a, b], [c, d])
        };
        taper(img, y + u(0.165), y + u(0.47), t0, t1, sleeve);
        ellipse(
            img,
            (c + d) / 2.0,
            y + u(0.49),
            u(0.024),
            u(0.03),
            skin,
            1.0,
        );
    }
    // Torso: shoulders to hips, darker at the sides.
    let (top, bottom) = (y + u(0.155), y + u(0.52));
    taper(
        img,
        top,
        bottom,
        [cx - u(0.13), cx + u(0.13)],
        [cx - u(0.1), cx + u(0.1)],
        shade(shirt, 0.82),
    );
    taper(
        img,
        top,
        bottom,
        [cx - u(0.09), cx + u(0.1)],
        [cx - u(0.065), cx + u(0.075)],
        shirt,
    );
    ellipse(
        img,
        cx,
        top + u(0.012),
        u(0.13),
        u(0.025),
        shade(shirt, 0.9),
        1.0,
    );
    // Neck and head; hair on top and behind.
    rect(
        img,
        cx - u(0.022),
        y + u(0.115),
        cx + u(0.022),
        y + u(0.16),
        shade(skin, 0.85),
    );
    ellipse(img, cx, y + u(0.066), u(0.058), u(0.064), hair, 1.0);
    ellipse(img, cx, y + u(0.078), u(0.05), u(0.058), skin, 1.0);
}
