//! Track annotations drawn straight into an RGB8 buffer for `crowdsort track --source`
//! (`--save-frames`, `--save-video`): box outlines, the track id on a tag in the built-in
//! bitmap font of [`super::paint`] (sizes scaled with the frame height), one stable colour per
//! id (golden-ratio hues, as in common MOT visualisers) and, for the tracks reported in the
//! frame, a trail through their last centres.

use std::collections::{HashMap, VecDeque};

use image::RgbImage;

use super::paint::{fill, label};
use crate::io::TrackOutput;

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

/// Outline width and text scale (font pixel size) for frames `height` pixels high: about 1/270
/// of the height each, so tags stay readable on 1080p (4 px lines, 28 px tall digits) and
/// small on 480p (2 px, 14 px).
pub fn sizes_for_height(height: u32) -> (i64, i64) {
    let s = (f64::from(height) / 270.0).round().max(1.0) as i64;
    (s, s)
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

    /// Draws `tracks` (the tracker's output for `frame`) on `img`: outline, id tag and trail.
    /// Only the tracks reported here get a trail (a track not shown keeps its history for when
    /// it comes back); tracks with non-finite boxes are skipped; trails of ids unseen for
    /// `trail_len` frames are forgotten.
    pub fn draw(&mut self, img: &mut RgbImage, frame: u32, tracks: &[TrackOutput]) {
        let (_, h) = img.dimensions();
        let (thickness, scale) = sizes_for_height(h);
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
        let shown = |id: &u64| tracks.iter().any(|t| t.id == *id);
        for (id, (_, pts)) in self.trails.iter().filter(|(id, _)| shown(id)) {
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
            label(img, &t.id.to_string(), (x, y), scale, colour);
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
    fn sizes_scale_with_the_frame_height() {
        assert_eq!(sizes_for_height(1080), (4, 4));
        assert_eq!(sizes_for_height(720), (3, 3));
        assert_eq!(sizes_for_height(480), (2, 2));
        assert_eq!(sizes_for_height(100), (1, 1));
        // A 1080p tag: digits 7 font pixels of 4 px, on a tag 9 x 4 px high above the box.
        let mut img = RgbImage::new(1920, 1080);
        let mut painter = TrackPainter::new(30);
        painter.draw(&mut img, 1, &[track(12, [500.0, 500.0, 100.0, 200.0])]);
        let c = id_colour(12);
        assert_eq!(img.get_pixel(500, 500 - 36).0, c); // top-left of the tag
        assert_ne!(img.get_pixel(500, 500 - 37).0, c);
        let tag_w = super::super::paint::text_width("12", 4) + 8;
        assert_eq!(img.get_pixel(500 + tag_w as u32 - 1, 480).0, c);
        assert_ne!(img.get_pixel(500 + tag_w as u32, 480).0, c);
        assert_eq!(img.get_pixel(503, 600).0, c); // 4 px outline
        assert_eq!(img.get_pixel(504, 600).0, [0, 0, 0]);
    }

    #[test]
    fn trails_only_for_tracks_reported_in_the_frame() {
        let t = |id, x| track(id, [x, 40.0, 20.0, 30.0]);
        let mut painter = TrackPainter::new(30);
        let mut img = RgbImage::new(200, 100);
        painter.draw(&mut img, 1, &[t(3, 10.0), t(4, 120.0)]);
        painter.draw(&mut img, 2, &[t(3, 40.0), t(4, 150.0)]);
        // Both trails on frame 2 (between the centres 20 -> 50 and 130 -> 160, at y = 55).
        assert_eq!(img.get_pixel(35, 55).0, id_colour(3));
        assert_eq!(img.get_pixel(145, 55).0, id_colour(4));
        // Frame 3 reports only track 4: no trail of track 3 is drawn.
        let mut img = RgbImage::new(200, 100);
        painter.draw(&mut img, 3, &[t(4, 160.0)]);
        assert_eq!(img.get_pixel(35, 55).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(145, 55).0, id_colour(4));
        // Track 3 returns: its trail joins its old centres again.
        let mut img = RgbImage::new(200, 100);
        painter.draw(&mut img, 4, &[t(3, 60.0), t(4, 170.0)]);
        assert_eq!(img.get_pixel(35, 55).0, id_colour(3));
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
