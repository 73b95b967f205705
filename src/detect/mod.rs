//! Object detection with YOLOv8-family ONNX models through ONNX Runtime.
//!
//! The CPU code here is the reference for later WGSL twins and reproduces Ultralytics YOLOv8:
//! [`letterbox`] (OpenCV `INTER_LINEAR` resize, grey 114 padding), [`decode`] (head decoding,
//! per-class NMS, mapping back to image pixels), [`session`] (model checks and the ONNX
//! Runtime run), [`ortlib`] (finding the ONNX Runtime library), [`config`] (settings and class
//! names), [`draw`] (box outlines for annotated images) and [`annotate`] (tracks: ids, colours,
//! trails). [`load_image`] and
//! [`list_images`] read the inputs.

pub mod annotate;
pub mod config;
pub mod decode;
pub mod draw;
pub mod letterbox;
pub mod ortlib;
pub mod session;

use std::path::{Path, PathBuf};

pub use config::{ClassSelector, DetectConfig, GraphOptimization};
pub use decode::Detection;
pub use image::RgbImage;
pub use letterbox::Letterbox;
pub use session::{Detector, StageTimes};

use crate::{Error, Result};

/// File extensions (lower case) that [`list_images`] picks up.
pub const IMAGE_EXTENSIONS: [&str; 3] = ["jpg", "jpeg", "png"];

/// Decodes a JPEG or PNG file into an RGB8 image.
///
/// JPEGs go through `image`'s zune-jpeg, whose integer IDCT (stb_image's), 14-bit YCbCr->RGB
/// coefficients and chroma-upsampling rounding differ from libjpeg-turbo's (`islow` IDCT,
/// 16-bit colour tables), so pixels differ from OpenCV/Pillow by up to a few grey levels and
/// scores by about 0.01 (bus.jpg: 0.834/0.326 here, 0.822/0.312 in Ultralytics). Neither crate
/// exposes an option that changes this (zune-jpeg 0.5 offers output colour space, DCT scaling,
/// scan limits and a SIMD switch; `image` 0.25 forwards only colour space, strictness and size
/// limits), so matching libjpeg exactly would need a C dependency, which is avoided.
pub fn load_image(path: &Path) -> Result<RgbImage> {
    let img = image::ImageReader::open(path)
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            cause: source,
        })?
        .with_guessed_format()
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            cause: source,
        })?
        .decode()
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
    Ok(img.into_rgb8())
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
    fn bad_image_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.jpg");
        std::fs::write(&path, b"not a jpeg").unwrap();
        assert!(matches!(load_image(&path), Err(Error::Image { .. })));
        assert!(matches!(
            load_image(&dir.path().join("no.jpg")),
            Err(Error::Io { .. })
        ));
    }
}
