//! Box outlines drawn straight into an RGB8 buffer, one colour per class (the Ultralytics
//! `Colors` palette), for the annotated images of `crowdsort detect --save`.

use super::decode::Detection;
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

/// Draws the outline of every detection, `thickness` pixels wide (inside the box), clipped to
/// the image.
pub fn draw_detections(img: &mut RgbImage, dets: &[Detection], thickness: u32) {
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 {
        return;
    }
    let clamp = |v: f32, max: u32| (v.max(0.0) as u32).min(max - 1);
    for d in dets {
        let [x1, y1, x2, y2] = d.xyxy();
        if !(x1.is_finite() && y1.is_finite() && x2.is_finite() && y2.is_finite()) {
            continue;
        }
        let (x1, y1, x2, y2) = (clamp(x1, w), clamp(y1, h), clamp(x2, w), clamp(y2, h));
        let colour = image::Rgb(class_colour(d.class));
        let t = thickness.max(1);
        for y in y1..=y2 {
            for x in x1..=x2 {
                let edge = x < x1 + t || x + t > x2 || y < y1 + t || y + t > y2;
                if edge {
                    img.put_pixel(x, y, colour);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_only_and_clipped() {
        let mut img = RgbImage::new(10, 10);
        let det = Detection {
            x: 2.0,
            y: 2.0,
            w: 5.0,
            h: 5.0,
            score: 0.9,
            class: 0,
        };
        let off = Detection {
            x: 8.0,
            y: -3.0,
            w: 50.0,
            h: 5.0,
            ..det
        };
        draw_detections(&mut img, &[det, off], 1);
        assert_eq!(img.get_pixel(2, 2).0, PALETTE[0]);
        assert_eq!(img.get_pixel(7, 4).0, PALETTE[0]);
        assert_eq!(img.get_pixel(4, 4).0, [0, 0, 0]); // inside stays untouched
        assert_eq!(img.get_pixel(9, 0).0, PALETTE[0]); // clipped box still drawn
    }
}
