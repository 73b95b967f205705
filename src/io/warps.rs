//! Reader for per-frame camera warps in the `ecc.json` layout of StrongSORT (Du et al. 2023,
//! `--ECC`, read by its `opts.py` and applied by `Track.camera_update`):
//! `{SEQ: {"k": [[a, b, c], [d, e, f], [g, h, i]]}}`, where the 3x3 matrix for frame `k`
//! (1-based, usually `k >= 2`) maps boxes of frame `k - 1` into frame `k`. Every error names
//! the file and, where one is concerned, the frame.
//!
//! In memory a warp is a column-major [`glam::Mat3`]; the row-major JSON layout is converted
//! only here ([`warp_from_rows`], [`warp_to_rows`]). [`warps_json`] writes the same layout.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use crate::{Error, Result};

/// One 3x3 warp matrix (`glam` is column-major: `m.col(2)` holds the translation).
pub type Warp = glam::Mat3;

/// The warp whose row `r` is `rows[r]` (the `ecc.json` layout).
pub fn warp_from_rows(rows: [[f32; 3]; 3]) -> Warp {
    glam::Mat3::from_cols_array_2d(&rows).transpose()
}

/// The rows of `warp` (the `ecc.json` layout).
pub fn warp_to_rows(warp: &Warp) -> [[f32; 3]; 3] {
    warp.transpose().to_cols_array_2d()
}

/// The `ecc.json` text of one sequence: `{seq: {"k": rows}}` for every `(k, warp)` of
/// `warps`, in the given order, numbers in Rust's shortest round-trip form.
pub fn warps_json(seq: &str, warps: &[(u32, Warp)]) -> String {
    let mut out = String::new();
    let _ = write!(out, "{{{}: {{", Value::from(seq));
    for (i, (frame, w)) in warps.iter().enumerate() {
        let r = warp_to_rows(w);
        let _ = write!(
            out,
            "{}\"{frame}\": [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]",
            if i == 0 { "" } else { ", " },
            r[0][0],
            r[0][1],
            r[0][2],
            r[1][0],
            r[1][1],
            r[1][2],
            r[2][0],
            r[2][1],
            r[2][2]
        );
    }
    out.push_str("}}\n");
    out
}

/// Reads the warps of sequence `seq` from an `ecc.json` file, as a vector indexed by
/// `frame - 1` (`seq_length` entries; frames without a warp are `None`).
///
/// Errors when the file cannot be read or is not JSON, when `seq` is missing, when a frame key
/// is not an integer in `1..=seq_length`, or when a matrix is not 3x3 finite numbers.
pub fn read_warps(path: &Path, seq: &str, seq_length: u32) -> Result<Vec<Option<Warp>>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        cause: source,
    })?;
    parse_warps_json(&text, path, seq, seq_length)
}

/// [`read_warps`] on the text of an `ecc.json` file; `path` is used in error messages only.
pub fn parse_warps_json(
    text: &str,
    path: &Path,
    seq: &str,
    seq_length: u32,
) -> Result<Vec<Option<Warp>>> {
    parse_warps(text, seq, seq_length)
        .map_err(|msg| Error::Invalid(format!("{}: {msg}", path.display())))
}

fn parse_warps(
    text: &str,
    seq: &str,
    seq_length: u32,
) -> std::result::Result<Vec<Option<Warp>>, String> {
    let root: Value = serde_json::from_str(text).map_err(|e| format!("invalid JSON: {e}"))?;
    let root = root.as_object().ok_or("top level must be an object")?;
    let frames = root
        .get(seq)
        .ok_or_else(|| {
            let names: Vec<&str> = root.keys().map(String::as_str).collect();
            format!("no sequence {seq:?} (the file has {names:?})")
        })?
        .as_object()
        .ok_or_else(|| format!("sequence {seq:?} must map frame numbers to matrices"))?;
    let mut out = vec![None; seq_length as usize];
    for (key, value) in frames {
        let frame: u32 = key
            .trim()
            .parse()
            .map_err(|_| format!("frame key {key:?} is not a frame number"))?;
        if frame == 0 || frame > seq_length {
            return Err(format!(
                "frame {frame} is outside the sequence (1..={seq_length})"
            ));
        }
        out[frame as usize - 1] =
            Some(parse_matrix(value).map_err(|msg| format!("frame {frame}: {msg}"))?);
    }
    Ok(out)
}

fn parse_matrix(value: &Value) -> std::result::Result<Warp, String> {
    let rows = value
        .as_array()
        .filter(|r| r.len() == 3)
        .ok_or("warp must be a 3x3 array")?;
    let mut m = [[0.0f32; 3]; 3];
    for (r, row) in rows.iter().enumerate() {
        let cols = row
            .as_array()
            .filter(|c| c.len() == 3)
            .ok_or("warp must be a 3x3 array")?;
        for (c, v) in cols.iter().enumerate() {
            // A number finite in f64 but beyond f32's range (1e39) would become infinite.
            m[r][c] = v
                .as_f64()
                .map(|x| x as f32)
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    format!("entry ({r}, {c}) is not a finite number within f32 range: {v}")
                })?;
        }
    }
    Ok(warp_from_rows(m))
}

#[cfg(test)]
mod tests {
    use super::*;

    const EYE: &str = "[[1, 0, 2.5], [0, 1, -1], [0, 0, 1]]";

    #[test]
    fn reads_frames_by_number() {
        let text = format!("{{\"S\": {{\"2\": {EYE}, \"4\": {EYE}}}, \"T\": {{}}}}");
        let w = parse_warps(&text, "S", 5).unwrap();
        assert_eq!(w.len(), 5);
        assert!(w[0].is_none() && w[2].is_none() && w[4].is_none());
        assert_eq!(warp_to_rows(&w[1].unwrap())[0], [1.0, 0.0, 2.5]);
        assert_eq!(w[3].unwrap().row(1).to_array(), [0.0, 1.0, -1.0]);
        assert_eq!(w[1].unwrap().col(2).to_array(), [2.5, -1.0, 1.0]);
        assert!(
            parse_warps(&text, "T", 3)
                .unwrap()
                .iter()
                .all(Option::is_none)
        );
    }

    #[test]
    fn json_round_trip() {
        let a = warp_from_rows([[1.0, 0.25, 3.5], [-0.25, 1.0, -7.0], [0.0, 0.0, 1.0]]);
        let text = warps_json("S\"Q", &[(2, a), (3, Warp::IDENTITY)]);
        let back = parse_warps(&text, "S\"Q", 3).unwrap();
        assert_eq!(back, vec![None, Some(a), Some(Warp::IDENTITY)]);
    }

    #[test]
    fn errors_name_file_and_frame() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (format!("{{\"S\": {{\"9\": {EYE}}}}}"), "frame 9 is outside"),
            (
                "{\"S\": {\"3\": [[1, 0], [0, 1], [0, 0]]}}".to_string(),
                "frame 3: warp must be a 3x3",
            ),
            (
                "{\"S\": {\"2\": [[1, 0, \"x\"], [0, 1, 0], [0, 0, 1]]}}".to_string(),
                "frame 2: entry (0, 2)",
            ),
            (
                "{\"S\": {\"2\": [[1, 0, -4e60], [0, 1, 0], [0, 0, 1]]}}".to_string(),
                "frame 2: entry (0, 2) is not a finite number within f32 range",
            ),
            (format!("{{\"S\": {{\"two\": {EYE}}}}}"), "\"two\""),
            (format!("{{\"Q\": {{\"2\": {EYE}}}}}"), "no sequence \"S\""),
            ("{not json".to_string(), "invalid JSON"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let path = dir.path().join(format!("ecc{i}.json"));
            std::fs::write(&path, text).unwrap();
            let err = read_warps(&path, "S", 5).unwrap_err().to_string();
            assert!(err.contains(want), "case {i}: {err}");
            assert!(err.contains(&format!("ecc{i}.json")), "case {i}: {err}");
        }
        assert!(read_warps(&dir.path().join("none.json"), "S", 5).is_err());
    }
}
