//! Track annotations drawn straight into an RGB8 buffer for `crowdsort track --source`
//! (`--save-frames`, `--save-video`): box outlines, the track id in digits of a built-in 3x5
//! bitmap font (no font files), one stable colour per id (golden-ratio hues, as in common MOT
//! visualisers) and a trail through the last centres of each track.

use std::collections::{HashMap, VecDeque};

use image::RgbImage;

use crate::io::TrackOutput;

/// Digits 0-9 of a 3x5 bitmap font, row-major, the most significant of the 15 bits first.
const DIGITS: [u16; 10] = [
    0b111_101_101_101_111,
    0b010_110_010_010_111,
    0b111_001_111_100_111,
    0b111_001_111_001_111,
    0b101_101_111_001_001,
    0b111_100_111_001_111,
    0b111_100_111_101_111,
    0b111_001_001_001_001,
    0b111_101_111_101_111,
    0b111_101_111_001_111,
];

/// The colour of track `id`: hue `frac(id * 0.618..)` at saturation 0.85 and value 0.95, so
/// consecutive ids get well separated colours and an id keeps its colour for the whole video.
pub fn id_colour(id: u64) -> [u8; 3] {
    let hue = (id as f64 * 0.618_033_988_749_895).fract() * 6.0;
    let (s, v) = (0.85, 0.95);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let q = |u: f64| ((u + m) * 255.0).round() as u8;
    [q(r), q(g), q(b)]
}

/// Fills the rectangle `[x0, x1) x [y0, y1)`, clipped to the image.
fn fill(img: &mut RgbImage, [x0, y0, x1, y1]: [i64; 4], colour: [u8; 3]) {
    let (w, h) = img.dimensions();
    for y in y0.max(0)..y1.min(i64::from(h)) {
        for x in x0.max(0)..x1.min(i64::from(w)) {
            img.put_pixel(x as u32, y as u32, image::Rgb(colour));
        }
    }
}

/// Draws the decimal digits of `n` with their top-left corner at `(x, y)`, each font pixel a
/// `scale` x `scale` square, one font pixel between digits.
pub fn draw_number(img: &mut RgbImage, n: u64, x: i64, y: i64, scale: i64, colour: [u8; 3]) {
    for (k, ch) in n.to_string().bytes().enumerate() {
        let glyph = DIGITS[usize::from(ch - b'0')];
        let left = x + k as i64 * 4 * scale;
        for bit in 0..15 {
            if (glyph >> (14 - bit)) & 1 == 1 {
                let (gx, gy) = (left + (bit % 3) * scale, y + (bit / 3) * scale);
                fill(img, [gx, gy, gx + scale, gy + scale], colour);
            }
        }
    }
}

/// Width in pixels of `n` drawn by [`draw_number`] at `scale`.
pub fn number_width(n: u64, scale: i64) -> i64 {
    let digits = n.to_string().len() as i64;
    (digits * 4 - 1) * scale
}

/// Draws a line `thickness` pixels wide from `a` to `b` (Bresenham).
fn line(img: &mut RgbImage, a: [i64; 2], b: [i64; 2], thickness: i64, colour: [u8; 3]) {
    let (dx, dy) = ((b[0] - a[0]).abs(), -(b[1] - a[1]).abs());
    let (sx, sy) = ((b[0] - a[0]).signum(), (b[1] - a[1]).signum());
    let (mut x, mut y, mut err) = (a[0], a[1], dx + dy);
    loop {
        fill(img, [x, y, x + thickness, y + thickness], colour);
        if x == b[0] && y == b[1] {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Draws tracks frame after frame, remembering each id's recent centres for its trail.
#[derive(Debug, Clone)]
pub struct TrackPainter {
    trail_len: usize,
    trails: HashMap<u64, (u32, VecDeque<[i64; 2]>)>,
}

impl TrackPainter {
    /// A painter whose trails join the last `trail_len` centres of each track.
    pub fn new(trail_len: usize) -> Self {
        Self {
            trail_len,
            trails: HashMap::new(),
        }
    }

    /// Draws `tracks` (the tracker's output for `frame`) on `img`: outline, id label and trail.
    /// Tracks with non-finite boxes are skipped; trails of ids unseen for `trail_len` frames
    /// are forgotten.
    pub fn draw(&mut self, img: &mut RgbImage, frame: u32, tracks: &[TrackOutput]) {
        let (_, h) = img.dimensions();
        let thickness = i64::from(h / 540).max(1) + 1;
        let scale = i64::from(h / 360).max(1) + 1;
        for t in tracks {
            if !t.tlwh.iter().all(|v| v.is_finite() && v.abs() < 1e7) {
                continue;
            }
            let [x, y, w, bh] = t.tlwh.map(|v| v.round() as i64);
            let centre = [x + w / 2, y + bh / 2];
            let entry = self.trails.entry(t.id).or_default();
            entry.0 = frame;
            entry.1.push_back(centre);
            while entry.1.len() > self.trail_len {
                entry.1.pop_front();
            }
        }
        let trail_len = self.trail_len as u32;
        self.trails
            .retain(|_, (last, _)| frame.saturating_sub(*last) < trail_len.max(1));
        for (id, (_, pts)) in &self.trails {
            let colour = id_colour(*id);
            for (a, b) in pts.iter().zip(pts.iter().skip(1)) {
                line(img, *a, *b, thickness, colour);
            }
        }
        for t in tracks {
            if !t.tlwh.iter().all(|v| v.is_finite() && v.abs() < 1e7) {
                continue;
            }
            let [x, y, w, bh] = t.tlwh.map(|v| v.round() as i64);
            let colour = id_colour(t.id);
            fill(img, [x, y, x + w, y + thickness], colour);
            fill(img, [x, y + bh - thickness, x + w, y + bh], colour);
            fill(img, [x, y, x + thickness, y + bh], colour);
            fill(img, [x + w - thickness, y, x + w, y + bh], colour);
            let (lw, lh) = (number_width(t.id, scale) + 2 * scale, 7 * scale);
            let top = if y - lh >= 0 { y - lh } else { y };
            fill(img, [x, top, x + lw, top + lh], colour);
            draw_number(img, t.id, x + scale, top + scale, scale, [255, 255, 255]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(id: u64, tlwh: [f32; 4]) -> TrackOutput {
        TrackOutput {
            id,
            tlwh,
            score: 0.9,
        }
    }

    #[test]
    fn digits_are_drawn_pixel_exact() {
        let mut img = RgbImage::new(16, 8);
        draw_number(&mut img, 17, 0, 0, 1, [255, 255, 255]);
        let on = |x, y| img.get_pixel(x, y).0 == [255, 255, 255];
        // "1": middle column lit on every row, top-left notch on row 1.
        assert!(on(1, 0) && on(1, 4) && on(0, 1) && !on(0, 0));
        // "7" starts at x = 4: full top row, right column below.
        assert!(on(4, 0) && on(6, 0) && on(6, 4) && !on(4, 4));
        assert_eq!(number_width(17, 1), 7);
    }

    #[test]
    fn colours_are_stable_and_distinct() {
        assert_eq!(id_colour(5), id_colour(5));
        assert_ne!(id_colour(1), id_colour(2));
        assert_ne!(id_colour(2), id_colour(3));
    }

    #[test]
    fn boxes_trails_and_clipping() {
        let mut img = RgbImage::new(100, 100);
        let mut painter = TrackPainter::new(30);
        painter.draw(&mut img, 1, &[track(3, [10.0, 40.0, 20.0, 30.0])]);
        painter.draw(&mut img, 2, &[track(3, [40.0, 40.0, 20.0, 30.0])]);
        let c = id_colour(3);
        assert_eq!(img.get_pixel(40, 69).0, c); // bottom-left corner of the outline
        assert_eq!(img.get_pixel(35, 55).0, c); // on the trail between the two centres
        assert_eq!(img.get_pixel(50, 60).0, [0, 0, 0]); // inside the box stays untouched
        // Boxes off the image, huge or not finite are clipped or skipped without panicking.
        let odd = [
            track(4, [-50.0, -50.0, 500.0, 500.0]),
            track(5, [f32::NAN, 0.0, 1.0, 1.0]),
            track(6, [99.0, 99.0, 1e30, 5.0]),
        ];
        painter.draw(&mut img, 3, &odd);
        painter.draw(&mut RgbImage::new(1, 1), 4, &odd);
        assert!(painter.trails.contains_key(&4) && !painter.trails.contains_key(&5));
    }
}
