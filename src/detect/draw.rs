//! Detections drawn straight into an RGB8 buffer for the annotated images of `crowdsort detect
//! --save`, as Ultralytics' `Annotator` lays them out: an outline per box in its class colour
//! (the Ultralytics `Colors` palette), `max(round((w + h) / 2 * 0.003), 2)` pixels wide, and a
//! `label score` tag on the box's top edge, its text scaled with the line width.

use super::decode::Detection;
use super::paint::{fill, label};
use image::RgbImage;

/// Ultralytics' 20-colour palette, indexed by `class % 20`.
pub const PALETTE: [[u8; 3]; 20] = [
    [255, 56, 56],
    [255, 157, 151],
    [255, 112, 31],
    [255, 178, 29],
    [207, 210, 49],
    [72, 249, 10],
    [146, 204, 23],
    [61, 219, 134],
    [26, 147, 52],
    [0, 212, 187],
    [44, 153, 168],
    [0, 194, 255],
    [52, 69, 147],
    [100, 115, 255],
    [0, 24, 236],
    [132, 56, 255],
    [82, 0, 133],
    [203, 56, 255],
    [255, 149, 200],
    [255, 55, 199],
];

/// The outline colour of `class`.
pub fn class_colour(class: usize) -> [u8; 3] {
    PALETTE[class % PALETTE.len()]
}

/// Ultralytics' line width for a `w` x `h` image: `max(round((w + h) / 2 * 0.003), 2)` (ties
/// to even, as Python rounds); 4 on 1920x1080, 2 on 640x480. The label's font pixel is as wide.
pub fn line_width(w: u32, h: u32) -> u32 {
    ((f64::from(w) + f64::from(h)) / 2.0 * 0.003)
        .round_ties_even()
        .max(2.0) as u32
}

/// The tag text of `d`: its class name (or id when `names` has none) and score, e.g.
/// `person 0.90`.
pub fn label_text(d: &Detection, names: &[String]) -> String {
    match names.get(d.class).filter(|n| !n.is_empty()) {
        Some(n) => format!("{n} {:.2}", d.score),
        None => format!("{} {:.2}", d.class, d.score),
    }
}

/// Draws every detection: outline (`thickness` pixels, inside the box) and a label tag with
/// class name and score at scale `thickness`, clipped to the image.
pub fn draw_detections(img: &mut RgbImage, dets: &[Detection], names: &[String], thickness: u32) {
    let t = i64::from(thickness.max(1));
    for d in dets {
        let [x1, y1, x2, y2] = d.xyxy();
        if ![x1, y1, x2, y2]
            .iter()
            .all(|v| v.is_finite() && v.abs() < 1e7)
        {
            continue;
        }
        let [x1, y1, x2, y2] = [x1, y1, x2, y2].map(|v| v.round() as i64);
        let colour = class_colour(d.class);
        fill(img, [x1, y1, x2, y1 + t], colour);
        fill(img, [x1, y2 - t, x2, y2], colour);
        fill(img, [x1, y1, x1 + t, y2], colour);
        fill(img, [x2 - t, y1, x2, y2], colour);
        label(img, &label_text(d, names), (x1, y1), t, colour);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_label_and_clipping() {
        let mut img = RgbImage::new(100, 60);
        let det = Detection {
            x: 10.0,
            y: 30.0,
            w: 50.0,
            h: 20.0,
            score: 0.9,
            class: 0,
        };
        let off = Detection {
            x: 90.0,
            y: -30.0,
            w: 500.0,
            h: 50.0,
            class: 1,
            ..det
        };
        let names = vec!["person".to_string()];
        assert_eq!(label_text(&det, &names), "person 0.90");
        assert_eq!(label_text(&off, &names), "1 0.90");
        draw_detections(&mut img, &[det, off], &names, 2);
        let c = PALETTE[0];
        assert_eq!(img.get_pixel(10, 49).0, c); // outline, 2 px
        assert_eq!(img.get_pixel(11, 40).0, c);
        assert_eq!(img.get_pixel(12, 40).0, [0, 0, 0]); // inside stays untouched
        // The tag sits on the box's top edge: 9 font pixels of 2 px high, as wide as the text.
        let tag_w = super::super::paint::text_width("person 0.90", 2) + 4;
        assert_eq!(img.get_pixel(10, 12).0, c);
        assert_ne!(img.get_pixel(10, 11).0, c);
        assert_eq!(tag_w, 134); // runs off the 100 px image: clipped, no panic
        assert_eq!(img.get_pixel(99, 12).0, c);
        assert_eq!(img.get_pixel(90, 5).0, PALETTE[1]); // clipped box still drawn
        draw_detections(&mut RgbImage::new(1, 1), &[det, off], &names, 4);
    }

    #[test]
    fn line_width_scales_with_the_image() {
        assert_eq!(line_width(1920, 1080), 4);
        assert_eq!(line_width(640, 480), 2);
        assert_eq!(line_width(810, 1080), 3);
        assert_eq!(line_width(100, 100), 2);
        assert_eq!(line_width(3840, 2160), 9);
    }
}
