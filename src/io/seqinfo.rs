//! `seqinfo.ini`: the MOTChallenge per-sequence description (`[Sequence]` section with name,
//! imDir, frameRate, seqLength, imWidth, imHeight, imExt).

use std::path::Path;

use crate::{Error, Result};

/// The contents of a sequence's `seqinfo.ini`.
#[derive(Debug, Clone, PartialEq)]
pub struct SeqInfo {
    /// Sequence name (`name`).
    pub name: String,
    /// Image folder relative to the sequence folder (`imDir`, usually `img1`).
    pub im_dir: String,
    /// Frames per second (`frameRate`).
    pub frame_rate: f64,
    /// Number of frames (`seqLength`); frames are numbered `1..=seq_length`.
    pub seq_length: u32,
    /// Image width in pixels (`imWidth`).
    pub im_width: u32,
    /// Image height in pixels (`imHeight`).
    pub im_height: u32,
    /// Image file extension including the dot (`imExt`, e.g. `.jpg`).
    pub im_ext: String,
}

/// Reads and validates a `seqinfo.ini` file.
pub fn read_seqinfo(path: &Path) -> Result<SeqInfo> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        cause: source,
    })?;
    parse_seqinfo(&text, path)
}

/// Parses the text of a `seqinfo.ini`; `path` is used in error messages only.
pub fn parse_seqinfo(text: &str, path: &Path) -> Result<SeqInfo> {
    let err = |line: usize, msg: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        msg,
    };
    let mut fields: Vec<(String, String, usize)> = Vec::new();
    let mut in_sequence = false;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with(';') || line.starts_with('#') {
            continue;
        }
        if line.starts_with('[') {
            in_sequence = line.eq_ignore_ascii_case("[sequence]");
            continue;
        }
        if !in_sequence {
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .ok_or_else(|| err(n + 1, format!("expected key=value, found {line:?}")))?;
        fields.push((k.trim().to_ascii_lowercase(), v.trim().to_string(), n + 1));
    }
    let get = |key: &str| fields.iter().find(|(k, _, _)| k == key);
    let required = |key: &str| {
        get(key)
            .map(|(_, v, l)| (v.as_str(), *l))
            .ok_or_else(|| err(0, format!("missing `{key}` in [Sequence]")))
    };
    let number = |key: &str| -> Result<(f64, usize)> {
        let (v, l) = required(key)?;
        let x: f64 = v
            .parse()
            .map_err(|_| err(l, format!("`{key}` is not a number: {v:?}")))?;
        if !x.is_finite() || x < 0.0 {
            return Err(err(
                l,
                format!("`{key}` must be a non-negative number, got {v}"),
            ));
        }
        Ok((x, l))
    };
    let integer = |key: &str| -> Result<u32> {
        let (x, l) = number(key)?;
        if x.fract() != 0.0 || x > u32::MAX as f64 {
            return Err(err(l, format!("`{key}` must be an integer, got {x}")));
        }
        Ok(x as u32)
    };
    let name = get("name")
        .map(|(_, v, _)| v.clone())
        .or_else(|| {
            let dir = path.parent()?;
            let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
            dir.file_name().map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_default();
    let optional = |key: &str, default: &str| {
        get(key)
            .map(|(_, v, _)| v.clone())
            .unwrap_or_else(|| default.to_string())
    };
    let (frame_rate, _) = number("framerate")?;
    let im_dir = optional("imdir", "img1");
    let info = SeqInfo {
        name,
        im_dir,
        frame_rate,
        seq_length: integer("seqlength")?,
        im_width: if get("imwidth").is_some() {
            integer("imwidth")?
        } else {
            0
        },
        im_height: if get("imheight").is_some() {
            integer("imheight")?
        } else {
            0
        },
        im_ext: optional("imext", ".jpg"),
    };
    let line_of = |key: &str| get(key).map_or(0, |(_, _, l)| *l);
    super::names::check_plain_name(&info.name, "`name`")
        .map_err(|e| err(line_of("name"), e.to_string()))?;
    super::names::check_plain_name(&info.im_dir, "`imDir`")
        .map_err(|e| err(line_of("imdir"), e.to_string()))?;
    Ok(info)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_image_folders_must_be_plain() {
        let p = Path::new("SEQ/seqinfo.ini");
        for (ini, line) in [
            ("[Sequence]\nname=../../etc\nframeRate=30\nseqLength=5\n", 2),
            ("[Sequence]\nname=a\u{7}b\nframeRate=30\nseqLength=5\n", 2),
            (
                "[Sequence]\nname=ok\nimDir=/tmp/x\nframeRate=30\nseqLength=5\n",
                3,
            ),
            (
                "[Sequence]\nname=ok\nimDir=..\nframeRate=30\nseqLength=5\n",
                3,
            ),
        ] {
            let e = parse_seqinfo(ini, p).unwrap_err().to_string();
            assert!(e.contains(&format!("seqinfo.ini:{line}:")), "{ini}: {e}");
            assert!(e.contains("not a plain name"), "{ini}: {e}");
        }
        let ok = "[Sequence]\nname=MOT17-02\nimDir=img1\nframeRate=30\nseqLength=5\n";
        assert_eq!(parse_seqinfo(ok, p).unwrap().name, "MOT17-02");
    }

    #[test]
    fn parses_mot17_layout() {
        let t = "[Sequence]\nname=MOT17-02-FRCNN\nimDir=img1\nframeRate=30\nseqLength=600\nimWidth=1920\nimHeight=1080\nimExt=.jpg\n";
        let s = parse_seqinfo(t, Path::new("x/seqinfo.ini")).unwrap();
        assert_eq!(s.name, "MOT17-02-FRCNN");
        assert_eq!(s.seq_length, 600);
        assert_eq!(s.frame_rate, 30.0);
        assert_eq!((s.im_width, s.im_height), (1920, 1080));
    }

    #[test]
    fn missing_length_is_an_error() {
        let e = parse_seqinfo("[Sequence]\nframeRate=30\n", Path::new("s.ini")).unwrap_err();
        assert!(e.to_string().contains("seqlength"), "{e}");
    }

    #[test]
    fn bad_number_names_the_line() {
        let e = parse_seqinfo(
            "[Sequence]\nframeRate=30\nseqLength=abc\n",
            Path::new("s.ini"),
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("s.ini:3:"), "{e}");
    }
}
