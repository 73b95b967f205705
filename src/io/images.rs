//! Image frame sources: listing the frames of a folder (a MOTChallenge `img1/`) and decoding
//! JPEG and PNG files to RGB8.
//!
//! JPEGs are decoded by default with libjpeg-turbo's decoder (through the `mozjpeg` crate,
//! whose decompressor is libjpeg-turbo's: `islow` integer IDCT, fancy chroma upsampling,
//! 16-bit YCbCr tables), which is what OpenCV's `cv2.imread` and Pillow use. Ultralytics reads
//! frames with OpenCV, so this gives its exact pixels and therefore its detection scores. The
//! `image` crate's zune-jpeg uses stb_image's IDCT and its own upsampling rounding and differs
//! by up to 5 grey levels on 4:2:0 files (bus.jpg: about 0.01 in YOLOv8 scores); it stays
//! selectable with [`JpegDecoder::Image`]. Other formats always go through `image`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use image::metadata::Orientation;
use image::{ImageDecoder, RgbImage};
use mozjpeg::ColorSpace;

use crate::{Error, Result};

/// File extensions (lower case) that [`list_images`] picks up.
pub const IMAGE_EXTENSIONS: [&str; 3] = ["jpg", "jpeg", "png"];

/// Most bytes of decoded RGB8 pixels a JPEG may claim (its header's width x height x 3) before
/// libjpeg decodes it: the `image` crate's default allocation limit, about a 13,000 x 13,000
/// frame. A tiny file claiming 65,500 x 65,500 is refused instead of allocating 12 GiB.
pub const MAX_DECODED_BYTES: usize = 512 << 20;

/// Which decoder reads JPEG files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JpegDecoder {
    /// libjpeg-turbo's decoder, bit-exact with OpenCV and Pillow (the default).
    #[default]
    Libjpeg,
    /// The `image` crate's pure-Rust decoder (zune-jpeg).
    Image,
}

impl std::str::FromStr for JpegDecoder {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "libjpeg" => Ok(Self::Libjpeg),
            "image" => Ok(Self::Image),
            other => Err(Error::Invalid(format!(
                "unknown JPEG decoder {other:?} (expected libjpeg or image)"
            ))),
        }
    }
}

/// Decodes a JPEG or PNG file into an RGB8 image with the default [`JpegDecoder`].
pub fn load_image(path: &Path) -> Result<RgbImage> {
    load_image_with(path, JpegDecoder::default())
}

/// Decodes a JPEG or PNG file into an RGB8 image, reading JPEGs with `jpeg`. The format is
/// taken from the file's first bytes, not its extension.
pub fn load_image_with(path: &Path, jpeg: JpegDecoder) -> Result<RgbImage> {
    let data = std::fs::read(path).map_err(|cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    decode_image(&data, jpeg).map_err(|msg| Error::Image {
        path: path.to_path_buf(),
        msg,
    })
}

/// Decodes the bytes of a JPEG or PNG image; the error is the decoder's message.
///
/// JPEGs are turned upright by their EXIF orientation, as `cv2.imread` does. CMYK and YCCK
/// JPEGs, which libjpeg cannot convert to RGB, are read by `image` with either setting.
pub fn decode_image(data: &[u8], jpeg: JpegDecoder) -> std::result::Result<RgbImage, String> {
    let is_jpeg = data.starts_with(&[0xFF, 0xD8, 0xFF]);
    let by_libjpeg = match jpeg {
        JpegDecoder::Libjpeg if is_jpeg => decode_libjpeg(data)?,
        _ => None,
    };
    let img = match by_libjpeg {
        Some(img) => img,
        None => image::load_from_memory(data)
            .map_err(|e| e.to_string())?
            .into_rgb8(),
    };
    if !is_jpeg {
        return Ok(img);
    }
    let orientation = image::codecs::jpeg::JpegDecoder::new(std::io::Cursor::new(data))
        .and_then(|mut d| d.orientation())
        .unwrap_or(Orientation::NoTransforms);
    if orientation == Orientation::NoTransforms {
        return Ok(img);
    }
    let mut dynamic = image::DynamicImage::ImageRgb8(img);
    dynamic.apply_orientation(orientation);
    Ok(dynamic.into_rgb8())
}

/// libjpeg-turbo decoding; `None` for CMYK/YCCK files. Fatal libjpeg errors unwind out of the
/// C code (`mozjpeg-sys` is built with `-fexceptions`) and are caught here; a file cut short,
/// which libjpeg would silently pad with grey, is refused.
fn decode_libjpeg(data: &[u8]) -> std::result::Result<Option<RgbImage>, String> {
    let last = |marker: u8| data.windows(2).rposition(|w| w == [0xFF, marker]);
    match (last(0xDA), last(0xD9)) {
        (Some(sos), Some(eoi)) if eoi > sos => {}
        (None, _) => return Err("JPEG is truncated or corrupt (no start-of-scan marker)".into()),
        _ => return Err("JPEG is truncated (no end-of-image marker after the last scan)".into()),
    }
    let run = || -> std::io::Result<Option<(usize, usize, Vec<u8>)>> {
        let header = mozjpeg::Decompress::new_mem(data)?;
        let space = header.color_space();
        if matches!(space, ColorSpace::JCS_CMYK | ColorSpace::JCS_YCCK) {
            return Ok(None);
        }
        let (w, h) = (header.width(), header.height());
        if w.saturating_mul(h).saturating_mul(3) > MAX_DECODED_BYTES {
            return Err(std::io::Error::other(format!(
                "a {w}x{h} image needs more than the {} MiB limit of decoded pixels",
                MAX_DECODED_BYTES >> 20
            )));
        }
        let mut started = header.rgb()?;
        let (w, h) = (started.width(), started.height());
        let pixels = started.read_scanlines::<u8>()?;
        started.finish()?;
        Ok(Some((w, h, pixels)))
    };
    let decoded = match catch_unwind(AssertUnwindSafe(run)) {
        Ok(result) => result.map_err(|e| format!("libjpeg: {e}"))?,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "libjpeg failed".into());
            return Err(msg);
        }
    };
    let Some((w, h, pixels)) = decoded else {
        return Ok(None);
    };
    let (w, h) = (
        u32::try_from(w).map_err(|_| "JPEG too wide")?,
        u32::try_from(h).map_err(|_| "JPEG too tall")?,
    );
    RgbImage::from_raw(w, h, pixels)
        .map(Some)
        .ok_or_else(|| "libjpeg returned a short image".into())
}

/// The images of `source`: the file itself, or the JPEG/PNG files of a folder (for example a
/// MOTChallenge `img1/`) sorted by name. An empty folder is an error.
pub fn list_images(source: &Path) -> Result<Vec<PathBuf>> {
    let io_err = |source_err| Error::Io {
        path: source.to_path_buf(),
        cause: source_err,
    };
    if source.metadata().map_err(io_err)?.is_file() {
        return Ok(vec![source.to_path_buf()]);
    }
    let mut files = Vec::new();
    for entry in std::fs::read_dir(source).map_err(io_err)? {
        let path = entry.map_err(io_err)?.path();
        let is_image = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
        if is_image && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no .jpg, .jpeg or .png images",
            source.display()
        )));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg_bytes(w: u32, h: u32) -> Vec<u8> {
        let img = RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([
                (x * 7 % 256) as u8,
                (y * 5 % 256) as u8,
                ((x + y) % 256) as u8,
            ])
        });
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
            .encode_image(&img)
            .unwrap();
        bytes
    }

    #[test]
    fn lists_images_sorted_and_skips_others() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["000002.jpg", "000001.JPG", "notes.txt", "000003.png"] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        let names: Vec<String> = list_images(dir.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["000001.JPG", "000002.jpg", "000003.png"]);
        let single = dir.path().join("notes.txt");
        assert_eq!(list_images(&single).unwrap(), [single]);
        let empty = tempfile::tempdir().unwrap();
        assert!(list_images(empty.path()).is_err());
        assert!(list_images(&dir.path().join("missing")).is_err());
    }

    #[test]
    fn both_jpeg_decoders_read_the_same_picture() {
        let bytes = jpeg_bytes(67, 41);
        let a = decode_image(&bytes, JpegDecoder::Libjpeg).unwrap();
        let b = decode_image(&bytes, JpegDecoder::Image).unwrap();
        assert_eq!(a.dimensions(), (67, 41));
        assert_eq!(a.dimensions(), b.dimensions());
        let max_diff = a
            .as_raw()
            .iter()
            .zip(b.as_raw())
            .map(|(p, q)| p.abs_diff(*q))
            .max()
            .unwrap();
        assert!(max_diff <= 8, "decoders differ by {max_diff} levels");
    }

    /// `jpeg` with an EXIF APP1 segment holding only `Orientation = value` after its SOI.
    fn with_orientation(jpeg: &[u8], value: u8) -> Vec<u8> {
        let mut tiff = b"II*\0\x08\0\0\0\x01\0\x12\x01\x03\0\x01\0\0\0".to_vec();
        tiff.extend_from_slice(&[value, 0, 0, 0, 0, 0, 0, 0]);
        let mut app1 = b"Exif\0\0".to_vec();
        app1.extend_from_slice(&tiff);
        let len = (app1.len() + 2) as u16;
        let mut out = jpeg[..2].to_vec();
        out.extend_from_slice(&[0xFF, 0xE1]);
        out.extend_from_slice(&len.to_be_bytes());
        out.extend_from_slice(&app1);
        out.extend_from_slice(&jpeg[2..]);
        out
    }

    #[test]
    fn exif_orientation_turns_jpegs_upright() {
        let plain = jpeg_bytes(40, 24);
        for jpeg in [JpegDecoder::Libjpeg, JpegDecoder::Image] {
            let upright = decode_image(&plain, jpeg).unwrap();
            let cw = decode_image(&with_orientation(&plain, 6), jpeg).unwrap();
            assert_eq!(cw, image::imageops::rotate90(&upright), "{jpeg:?}");
            let flipped = decode_image(&with_orientation(&plain, 3), jpeg).unwrap();
            assert_eq!(flipped, image::imageops::rotate180(&upright), "{jpeg:?}");
            assert_eq!(
                decode_image(&with_orientation(&plain, 1), jpeg).unwrap(),
                upright
            );
        }
    }

    /// A CMYK JPEG (mozjpeg writes it with an Adobe marker: inverted CMYK, byte 255 = no
    /// ink) of two flat 8 x 8 blocks decodes, with either setting (libjpeg hands CMYK to
    /// `image`), to RGB = C * K / 255 per channel: [255, 255, 255, 255] is white, and
    /// [200, 100, 50, 128] is (200 * 128 / 255, 100 * 128 / 255, 50 * 128 / 255) =
    /// (100.39, 50.20, 25.10) -> (100, 50, 25). Exact: a flat block keeps only its DC
    /// coefficient, whose quantisation at quality 90 (step 3 on 8 x the mean) moves the
    /// mean by at most 0.19 of a level.
    #[test]
    fn cmyk_jpegs_decode_to_pinned_rgb() {
        let (w, h) = (16usize, 8usize);
        let (left, right) = ([255u8, 255, 255, 255], [200u8, 100, 50, 128]);
        let cmyk: Vec<u8> = (0..w * h)
            .flat_map(|k| if k % w < 8 { left } else { right })
            .collect();
        let mut comp = mozjpeg::Compress::new(ColorSpace::JCS_CMYK);
        comp.set_size(w, h);
        comp.set_quality(90.0);
        let mut started = comp.start_compress(Vec::new()).unwrap();
        started.write_scanlines(&cmyk).unwrap();
        let bytes = started.finish().unwrap();
        assert!(bytes.windows(5).any(|m| m == b"Adobe"), "no Adobe marker");
        for jpeg in [JpegDecoder::Libjpeg, JpegDecoder::Image] {
            let img = decode_image(&bytes, jpeg).unwrap();
            assert_eq!(img.dimensions(), (16, 8));
            for (x, y, p) in img.enumerate_pixels() {
                let want = if x < 8 {
                    [255, 255, 255]
                } else {
                    [100, 50, 25]
                };
                assert_eq!(p.0, want, "{jpeg:?} ({x}, {y})");
            }
        }
    }

    #[test]
    fn bad_jpegs_are_errors_not_panics() {
        let bytes = jpeg_bytes(32, 32);
        for cut in [bytes.len() / 2, bytes.len() - 10] {
            let err = decode_image(&bytes[..cut], JpegDecoder::Libjpeg).unwrap_err();
            assert!(err.contains("truncated"), "{err}");
        }
        let mut corrupt = bytes[..4].to_vec();
        corrupt.extend_from_slice(&[0x13; 64]);
        corrupt.extend_from_slice(&[0xFF, 0xDA, 0xFF, 0xD9]);
        let err = decode_image(&corrupt, JpegDecoder::Libjpeg).unwrap_err();
        assert!(err.contains("libjpeg"), "{err}");
        assert!(decode_image(b"\xFF\xD8\xFFgarbage", JpegDecoder::Libjpeg).is_err());
    }

    #[test]
    fn bad_image_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.jpg");
        std::fs::write(&path, b"not a jpeg").unwrap();
        assert!(matches!(load_image(&path), Err(Error::Image { .. })));
        assert!(matches!(
            load_image(&dir.path().join("no.jpg")),
            Err(Error::Io { .. })
        ));
        assert!("libjpeg".parse::<JpegDecoder>().is_ok());
        assert!("opencv".parse::<JpegDecoder>().is_err());
    }
}
