//! Camera motion of a whole image sequence and the corner metric used to compare warps
//! (the largest displacement between two warps at the four image corners, in pixels).

use std::path::PathBuf;

use glam::{Mat3, Vec2};

use super::{CameraMotion, CmcConfig, CmcMethod};
use crate::Result;
use crate::io::images::load_image;

/// The largest distance, over the corners `(0, 0)`, `(w, 0)`, `(0, h)` and `(w, h)` of a
/// `width x height` image, between the points mapped by `a` and by `b` (affine part only,
/// as [`super::apply_warp`] uses them).
pub fn corner_error(a: &Mat3, b: &Mat3, width: f32, height: f32) -> f32 {
    [(0.0, 0.0), (width, 0.0), (0.0, height), (width, height)]
        .into_iter()
        .map(|(x, y)| {
            let p = Vec2::new(x, y);
            a.transform_point2(p).distance(b.transform_point2(p))
        })
        .fold(0.0, f32::max)
}

/// The warps of the frames `files` (in order) by `method`: index `k` holds the warp from frame
/// `k` to frame `k + 1` (1-based numbering, `ecc.json` key `k + 1`), `None` for the first.
/// `on_frame` is called after each frame. Errors name the image that failed.
pub fn sequence_warps(
    files: &[PathBuf],
    method: CmcMethod,
    cfg: &CmcConfig,
    mut on_frame: impl FnMut(usize),
) -> Result<Vec<Option<Mat3>>> {
    let mut cmc = CameraMotion::new(method, cfg)?;
    let mut out = Vec::with_capacity(files.len());
    for (i, path) in files.iter().enumerate() {
        let img = load_image(path)?;
        let warp = cmc
            .push(img.as_raw(), img.width(), img.height())
            .map_err(|e| crate::Error::Invalid(format!("{}: {e}", path.display())))?;
        out.push(warp);
        on_frame(i + 1);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::cmc::tests::sine_card;

    #[test]
    fn corner_error_of_a_shift_and_a_rotation() {
        let shift = Mat3::from_translation(Vec2::new(3.0, 4.0));
        assert_eq!(corner_error(&shift, &Mat3::IDENTITY, 100.0, 50.0), 5.0);
        // A rotation about the origin moves the far corner most: |(100, 50)| * 2 sin(a / 2).
        let rot = Mat3::from_angle(0.01);
        let want = 125.0f32.sqrt() * 10.0 * 2.0 * 0.005f32.sin();
        assert!((corner_error(&rot, &Mat3::IDENTITY, 100.0, 50.0) - want).abs() < 1e-3);
    }

    #[test]
    fn sequence_warps_are_the_streaming_warps_of_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let shifts = [0, 4, 0];
        let files: Vec<PathBuf> = shifts
            .iter()
            .enumerate()
            .map(|(k, &dx)| {
                let p = dir.path().join(format!("{k:06}.png"));
                sine_card(dx, 120).save(&p).unwrap();
                p
            })
            .collect();
        let cfg = CmcConfig {
            scale: 0.5,
            ..Default::default()
        };
        let mut seen = Vec::new();
        let warps = sequence_warps(&files, CmcMethod::Ecc, &cfg, |n| seen.push(n)).unwrap();
        assert_eq!(seen, [1, 2, 3]);
        let mut cmc = CameraMotion::new(CmcMethod::Ecc, &cfg).unwrap();
        let streamed: Vec<_> = shifts
            .iter()
            .map(|&dx| cmc.push(sine_card(dx, 120).as_raw(), 120, 80).unwrap())
            .collect();
        assert_eq!(warps, streamed);
        assert!(warps[0].is_none());
        // Content 4 px left, then back: translations of about -4 and +4 px.
        for (w, want) in warps[1..].iter().zip([-4.0, 4.0]) {
            let w = w.unwrap();
            assert!(
                (w.z_axis.x - want).abs() < 0.3 && w.z_axis.y.abs() < 0.3,
                "{w}"
            );
        }
        // Errors name the file: one that is not an image, one of another size.
        std::fs::write(&files[1], b"not an image").unwrap();
        let e = sequence_warps(&files, CmcMethod::Ecc, &cfg, |_| {}).unwrap_err();
        assert!(e.to_string().contains("000001.png"), "{e}");
        sine_card(0, 100).save(&files[1]).unwrap();
        let e = sequence_warps(&files, CmcMethod::Ecc, &cfg, |_| {}).unwrap_err();
        assert!(
            e.to_string().contains("000001.png") && e.to_string().contains("frame 2"),
            "{e}"
        );
    }
}
