//! Annotated video output of `crowdsort track --source --save-video`: raw RGB24 frames piped
//! into the `ffmpeg` program (H.264, yuv420p), written atomically.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Stdio};

use anyhow::{Context, Result, bail};
use crowdsort::detect::RgbImage;

use crate::frames::spawn;

/// An `ffmpeg` encoder taking raw RGB24 frames on its stdin (H.264, yuv420p, even size). It
/// writes a hidden temporary file beside the target (same extension, so ffmpeg picks the same
/// container) and renames it over the target only once ffmpeg has finished successfully.
pub struct VideoWriter {
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    path: PathBuf,
    partial: PathBuf,
}

impl VideoWriter {
    /// Starts `ffmpeg` writing `path` from `width` x `height` frames at `frame_rate`.
    pub fn start(path: &Path, width: u32, height: u32, frame_rate: f64) -> Result<Self> {
        let what = format!("--save-video {}", path.display());
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let name = path
            .file_stem()
            .with_context(|| format!("{what}: not a file path"))?
            .to_string_lossy();
        let ext = path
            .extension()
            .map_or_else(|| "mp4".into(), |e| e.to_string_lossy().into_owned());
        let partial = dir.join(format!(".{name}.{}.partial.{ext}", std::process::id()));
        let (size, rate) = (format!("{width}x{height}"), format!("{frame_rate}"));
        let out = partial.to_string_lossy();
        let args = [
            "-v",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            &size,
            "-r",
            &rate,
            "-i",
            "-",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
            &out,
        ];
        let mut child = spawn("ffmpeg", &args, &what, Stdio::piped(), Stdio::null())?;
        let stdin = child.stdin.take();
        Ok(Self {
            child: Some(child),
            stdin,
            path: path.to_path_buf(),
            partial,
        })
    }

    /// Appends one frame. If ffmpeg has stopped, the error carries its exit status (its own
    /// message is on stderr above).
    pub fn write(&mut self, img: &RgbImage) -> Result<()> {
        let stdin = self.stdin.as_mut().context("video writer already closed")?;
        if let Err(e) = stdin.write_all(img.as_raw()) {
            self.stdin = None;
            let status = self.child.as_mut().map(Child::wait);
            return match status {
                Some(Ok(s)) if !s.success() => {
                    bail!("ffmpeg stopped writing {} ({s})", self.path.display())
                }
                _ => Err(anyhow::Error::new(e).context(format!(
                    "piping frames to ffmpeg for {}",
                    self.path.display()
                ))),
            };
        }
        Ok(())
    }

    /// Closes the pipe, waits for `ffmpeg` to finish and moves the video into place.
    pub fn finish(mut self) -> Result<()> {
        drop(self.stdin.take());
        let mut child = self.child.take().context("video writer already closed")?;
        let status = child.wait().context("waiting for ffmpeg")?;
        if !status.success() {
            bail!("ffmpeg failed writing {} ({status})", self.path.display());
        }
        std::fs::rename(&self.partial, &self.path)
            .with_context(|| format!("moving the video into {}", self.path.display()))
    }
}

impl Drop for VideoWriter {
    /// An unfinished video (an error upstream) is abandoned: ffmpeg is stopped and the partial
    /// file removed, so the target keeps whatever it held before.
    fn drop(&mut self) {
        drop(self.stdin.take());
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = std::fs::remove_file(&self.partial);
    }
}

/// Checks up front that the `ffmpeg` program can be started, for `what`.
pub fn require_ffmpeg(what: &str) -> Result<()> {
    spawn("ffmpeg", &["-version"], what, Stdio::null(), Stdio::null())?
        .wait()
        .context("running ffmpeg -version")?;
    Ok(())
}
