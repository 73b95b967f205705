//! Frame sources of `crowdsort track --source` and `detect --source`: an image file, a folder
//! of images (MOTChallenge `img1/`, with `seqinfo.ini` beside it giving name and frame rate), or
//! a video file/stream decoded by the `ffmpeg` program (raw RGB24 frames on a pipe, size and
//! rate from `ffprobe`). Annotated videos are written by [`crate::video_out`].

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use crate::video_in::VideoReader;

use anyhow::{Context, Result, bail};
use crowdsort::detect::RgbImage;
use crowdsort::io::images::IMAGE_EXTENSIONS;
use crowdsort::io::{JpegDecoder, list_images, load_image_with, read_seqinfo};
use indicatif::{ProgressBar, ProgressState, ProgressStyle};

/// Frame rate assumed when neither `seqinfo.ini` nor the video says.
pub const DEFAULT_FRAME_RATE: f64 = 30.0;

/// Where the frames of a sequence come from.
pub enum FrameList {
    /// Image files, in frame order.
    Images(Vec<PathBuf>),
    /// A video file or stream URL with its frame size, decoded by `ffmpeg`.
    Video {
        /// The path or URL given.
        path: String,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
    },
}

/// One sequence to track: its name (the results file is `<name>.txt`), frame rate and frames.
pub struct SourceInfo {
    /// Sequence name: `seqinfo.ini`'s `name`, else the folder's or file's stem.
    pub name: String,
    /// Frames per second, for the tracker's buffers.
    pub frame_rate: f64,
    /// Number of frames when known (video containers may not say).
    pub frames: Option<u64>,
    /// The frames.
    pub list: FrameList,
}

fn is_image_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(|| "source".into(), |s| s.to_string_lossy().into_owned())
}

/// Resolves `--source PATH`. A folder holding `seqinfo.ini` and its `imDir` is read as a
/// MOTChallenge sequence, as is an image folder with `seqinfo.ini` beside it.
pub fn resolve(path: &Path) -> Result<SourceInfo> {
    let text = path.to_string_lossy();
    if text.contains("://") || (path.is_file() && !is_image_file(path)) {
        return probe_video(&text);
    }
    if !path.exists() {
        bail!("source {} does not exist", path.display());
    }
    let (dir, seqinfo) = if path.join("seqinfo.ini").is_file() {
        let info = read_seqinfo(&path.join("seqinfo.ini"))?;
        (path.join(&info.im_dir), Some(info))
    } else {
        let beside = path.parent().map(|p| p.join("seqinfo.ini"));
        match beside {
            Some(ini) if path.is_dir() && ini.is_file() => {
                (path.to_path_buf(), Some(read_seqinfo(&ini)?))
            }
            _ => (path.to_path_buf(), None),
        }
    };
    let files = list_images(&dir)?;
    let name = match &seqinfo {
        Some(info) => info.name.clone(),
        None if path.is_dir() && path.file_name().is_some_and(|n| n == "img1") => {
            path.parent().map_or_else(|| stem(path), stem)
        }
        None => stem(path),
    };
    Ok(SourceInfo {
        name,
        frame_rate: seqinfo.map_or(DEFAULT_FRAME_RATE, |i| i.frame_rate),
        frames: Some(files.len() as u64),
        list: FrameList::Images(files),
    })
}

/// The error for a missing `ffmpeg`/`ffprobe`, naming what needed it and the Debian package.
fn missing_ffmpeg(program: &str, what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{what} needs the `{program}` program (from FFmpeg), which is not installed; \
         install the Debian/Ubuntu package `ffmpeg` (apt install ffmpeg)"
    )
}

/// Spawns `program args`, turning "not found" into [`missing_ffmpeg`].
pub fn spawn(
    program: &str,
    args: &[&str],
    what: &str,
    stdin: Stdio,
    stdout: Stdio,
) -> Result<Child> {
    Command::new(program)
        .args(args)
        .stdin(stdin)
        .stdout(stdout)
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => missing_ffmpeg(program, what),
            _ => anyhow::Error::new(e).context(format!("starting {program} for {what}")),
        })
}

/// Size, frame rate and frame count of the first video stream of `path`, from `ffprobe`.
fn probe_video(path: &str) -> Result<SourceInfo> {
    let what = format!("reading video {path}");
    let args = [
        "-v",
        "error",
        "-select_streams",
        "v:0",
        "-show_entries",
        "stream=width,height,r_frame_rate,nb_frames:stream_side_data=rotation",
        "-of",
        "default=noprint_wrappers=1",
        path,
    ];
    let out = spawn("ffprobe", &args, &what, Stdio::null(), Stdio::piped())?
        .wait_with_output()
        .with_context(|| format!("running ffprobe for {what}"))?;
    if !out.status.success() {
        bail!("ffprobe could not read {path} ({})", out.status);
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
            .map(str::trim)
    };
    let dim = |key: &str| -> Result<u32> {
        field(key)
            .and_then(|v| v.parse().ok())
            .filter(|&v| v > 0)
            .with_context(|| format!("{path}: ffprobe reports no video {key} (no video stream?)"))
    };
    let (mut width, mut height) = (dim("width")?, dim("height")?);
    // ffmpeg turns frames upright by the display matrix (phone videos): a quarter turn swaps
    // the size of the frames it writes.
    let rotation: f64 = field("rotation")
        .and_then(|r| r.parse().ok())
        .unwrap_or(0.0);
    if (rotation.abs() / 90.0).round() as i64 % 2 == 1 {
        std::mem::swap(&mut width, &mut height);
    }
    let frame_rate = field("r_frame_rate")
        .and_then(|r| {
            let (n, d) = r.split_once('/')?;
            let (n, d): (f64, f64) = (n.parse().ok()?, d.parse().ok()?);
            (d > 0.0 && n > 0.0).then(|| n / d)
        })
        .unwrap_or(DEFAULT_FRAME_RATE);
    Ok(SourceInfo {
        name: stem(Path::new(path)),
        frame_rate,
        frames: field("nb_frames").and_then(|n| n.parse().ok()),
        list: FrameList::Video {
            path: path.into(),
            width,
            height,
        },
    })
}

/// A progress bar over the frames of `info` (a spinner when the count is unknown, hidden for
/// a single frame), prefixed with the sequence name.
pub fn progress_bar(info: &SourceInfo) -> ProgressBar {
    let bar = match info.frames {
        Some(n) if n > 1 => ProgressBar::new(n),
        Some(_) => ProgressBar::hidden(),
        None => ProgressBar::new_spinner(),
    };
    bar.set_style(progress_style());
    bar.set_prefix(info.name.clone());
    bar
}

/// A rate as a whole number per second, e.g. `19824/s`.
pub fn whole_rate(per_sec: f64) -> String {
    format!("{:.0}/s", per_sec.max(0.0))
}

/// The style of every per-sequence progress bar: name, bar, frames done and the rate in whole
/// frames per second.
pub fn progress_style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>16} [{bar:30}] {pos}/{len} frames {rate}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key(
            "rate",
            |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&whole_rate(state.per_sec()));
            },
        )
        .progress_chars("=> ")
}

/// Decodes the frames of a [`FrameList`] one at a time.
pub enum FrameReader {
    /// Image files still to read, in reverse order, and the JPEG decoder.
    Images(Vec<PathBuf>, JpegDecoder),
    /// The running `ffmpeg` decoder (see [`crate::video_in`]).
    Video(VideoReader),
}

impl FrameReader {
    /// Starts reading `list` (spawning `ffmpeg` for a video).
    pub fn open(list: &FrameList, jpeg: JpegDecoder) -> Result<Self> {
        Ok(match list {
            FrameList::Images(files) => Self::Images(files.iter().rev().cloned().collect(), jpeg),
            FrameList::Video {
                path,
                width,
                height,
            } => Self::Video(VideoReader::open("ffmpeg", path, (*width, *height))?),
        })
    }

    /// Passes over the next `n` frames (image files unread, video frames decoded and dropped).
    pub fn skip(&mut self, n: usize) -> Result<()> {
        match self {
            Self::Images(rest, _) => rest.truncate(rest.len().saturating_sub(n)),
            Self::Video(_) => {
                for _ in 0..n {
                    if self.next_frame()?.is_none() {
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// The next frame, or `None` at the end.
    pub fn next_frame(&mut self) -> Result<Option<RgbImage>> {
        match self {
            Self::Images(rest, jpeg) => match rest.pop() {
                Some(path) => Ok(Some(load_image_with(&path, *jpeg)?)),
                None => Ok(None),
            },
            Self::Video(v) => v.next_frame(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames_in(dir: &Path, n: usize) {
        std::fs::create_dir_all(dir).unwrap();
        for i in 1..=n {
            RgbImage::new(4, 3)
                .save(dir.join(format!("{i:06}.png")))
                .unwrap();
        }
    }

    #[test]
    fn rates_are_whole_numbers() {
        assert_eq!(whole_rate(19_824.439_7), "19824/s");
        assert_eq!(whole_rate(0.4), "0/s");
        assert_eq!(whole_rate(2.5001), "3/s");
    }

    #[test]
    fn names_and_rates_of_image_sources() {
        let root = tempfile::tempdir().unwrap();
        let seq = root.path().join("SEQ-01");
        frames_in(&seq.join("img1"), 3);
        let ini = "[Sequence]\nname=MOT-X\nimDir=img1\nframeRate=14\nseqLength=3\n\
                   imWidth=4\nimHeight=3\nimExt=.png\n";
        std::fs::write(seq.join("seqinfo.ini"), ini).unwrap();
        for path in [seq.join("img1"), seq.clone()] {
            let info = resolve(&path).unwrap();
            assert_eq!((info.name.as_str(), info.frame_rate), ("MOT-X", 14.0));
            assert_eq!(info.frames, Some(3));
        }
        let bare = root.path().join("clip/img1");
        frames_in(&bare, 2);
        let info = resolve(&bare).unwrap();
        assert_eq!(
            (info.name.as_str(), info.frame_rate),
            ("clip", DEFAULT_FRAME_RATE)
        );
        let single = resolve(&bare.join("000001.png")).unwrap();
        assert_eq!((single.name.as_str(), single.frames), ("000001", Some(1)));
        assert!(resolve(&root.path().join("missing")).is_err());
    }
}
