//! Pixel drawing shared by the annotated outputs ([`super::draw`] for detections,
//! [`super::annotate`] for tracks): clipped filled rectangles and text in a built-in 5x7 bitmap
//! font (capital letters, digits and `. - : ?`; lower case is drawn as capitals, anything else
//! as `?`), each font pixel a `scale` x `scale` square, so no font files are needed.

use image::RgbImage;

/// Height of a glyph in font pixels.
pub const GLYPH_H: i64 = 7;
/// Width of a glyph in font pixels; characters advance by one more.
pub const GLYPH_W: i64 = 5;

/// The 5x7 glyph of `c`: seven rows, the leftmost pixel the highest of five bits.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        '?' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
        ' ' => [0; 7],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
    }
}

/// Fills the rectangle `[x0, x1) x [y0, y1)`, clipped to the image.
pub fn fill(img: &mut RgbImage, [x0, y0, x1, y1]: [i64; 4], colour: [u8; 3]) {
    let (w, h) = img.dimensions();
    for y in y0.max(0)..y1.min(i64::from(h)) {
        for x in x0.max(0)..x1.min(i64::from(w)) {
            img.put_pixel(x as u32, y as u32, image::Rgb(colour));
        }
    }
}

/// Width in pixels of `text` drawn by [`draw_text`] at `scale` (one font pixel between
/// characters, none after the last).
pub fn text_width(text: &str, scale: i64) -> i64 {
    let n = text.chars().count() as i64;
    (n * (GLYPH_W + 1) - 1).max(0) * scale
}

/// Draws `text` with its top-left corner at `(x, y)`, clipped to the image.
pub fn draw_text(img: &mut RgbImage, text: &str, x: i64, y: i64, scale: i64, colour: [u8; 3]) {
    for (k, c) in text.chars().enumerate() {
        let left = x + k as i64 * (GLYPH_W + 1) * scale;
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..GLYPH_W {
                if (bits >> (GLYPH_W - 1 - col)) & 1 == 1 {
                    let (gx, gy) = (left + col * scale, y + row as i64 * scale);
                    fill(img, [gx, gy, gx + scale, gy + scale], colour);
                }
            }
        }
    }
}

/// Draws `text` on a filled box of `background` (one font pixel of padding) whose bottom-left
/// corner is at `(x, y)`, or whose top-left corner is there when the box would leave the top
/// of the image; returns the box as `[x0, y0, x1, y1]`.
pub fn label(
    img: &mut RgbImage,
    text: &str,
    (x, y): (i64, i64),
    scale: i64,
    background: [u8; 3],
) -> [i64; 4] {
    let (w, h) = (text_width(text, scale) + 2 * scale, (GLYPH_H + 2) * scale);
    let top = if y - h >= 0 { y - h } else { y };
    let rect = [x, top, x + w, top + h];
    fill(img, rect, background);
    let ink = if u32::from(background[0]) * 299
        + u32::from(background[1]) * 587
        + u32::from(background[2]) * 114
        > 150_000
    {
        [0, 0, 0]
    } else {
        [255, 255, 255]
    };
    draw_text(img, text, x + scale, top + scale, scale, ink);
    rect
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_drawn_pixel_exact_and_scaled() {
        let mut img = RgbImage::new(40, 20);
        draw_text(&mut img, "1A", 0, 0, 1, [255, 255, 255]);
        let on = |img: &RgbImage, x, y| img.get_pixel(x, y).0 == [255, 255, 255];
        // "1": middle column on rows 0-5, bottom row 1..=3; "A" from x = 6: apex at 7..=9.
        assert!(on(&img, 2, 0) && on(&img, 2, 5) && on(&img, 1, 6) && !on(&img, 0, 0));
        assert!(on(&img, 7, 0) && !on(&img, 6, 0) && on(&img, 6, 3) && on(&img, 10, 6));
        assert_eq!(text_width("1A", 1), 11);
        assert_eq!(text_width("1A", 3), 33);
        let mut big = RgbImage::new(40, 30);
        draw_text(&mut big, "1", 0, 0, 3, [255, 255, 255]);
        assert!(on(&big, 6, 0) && on(&big, 8, 17) && !on(&big, 5, 0) && !on(&big, 9, 0));
        // Lower case is upper case; unknown characters are '?'.
        assert_eq!(glyph('a'), glyph('A'));
        assert_eq!(glyph('%'), glyph('?'));
    }

    #[test]
    fn labels_sit_above_the_point_or_inside_at_the_top() {
        let mut img = RgbImage::new(60, 40);
        let r = label(&mut img, "ID 7", (5, 30), 1, [255, 255, 255]);
        assert_eq!(r, [5, 21, 5 + 23 + 2, 30]);
        assert_eq!(img.get_pixel(5, 21).0, [255, 255, 255]);
        // White background, black ink ('I' starts with its top bar at x = 7..=9).
        assert_eq!(img.get_pixel(6, 22).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(7, 22).0, [0, 0, 0]);
        let r = label(&mut img, "7", (0, 2), 2, [0, 0, 200]);
        assert_eq!((r[1], r[3]), (2, 20));
    }
}
