//! Frames of a video file or stream from a running `ffmpeg` (raw RGB24 on a pipe), read on a
//! thread of their own so that a stream that stalls is a clear error after a bounded wait
//! ([`stall_timeout`], 60 s unless `CROWDSORT_STALL_SECS` says otherwise) instead of a hang,
//! and an `ffmpeg` that dies mid-video an error naming the video.

use std::io::Read;
use std::process::{Child, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, sync_channel};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use crowdsort::detect::RgbImage;

/// What the pipe thread sends: a whole frame, or the bytes of the last, partial one.
enum Chunk {
    Frame(Vec<u8>),
    Partial(usize),
    Failed(std::io::Error),
}

/// A running decoder and the frames its pipe thread has read.
pub struct VideoReader {
    child: Child,
    frames: Receiver<Chunk>,
    path: String,
    size: (u32, u32),
    stall: Duration,
}

/// How long a frame may take to arrive before the stream counts as stalled.
pub fn stall_timeout() -> Duration {
    std::env::var("CROWDSORT_STALL_SECS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .map_or(Duration::from_secs(60), Duration::from_secs_f64)
}

impl VideoReader {
    /// Starts `program` (`ffmpeg`) decoding `path` into `width x height` RGB24 frames.
    pub fn open(program: &str, path: &str, (width, height): (u32, u32)) -> Result<Self> {
        let what = format!("reading video {path}");
        let args = [
            "-v", "error", "-i", path, "-f", "rawvideo", "-pix_fmt", "rgb24", "-",
        ];
        let mut child = crate::frames::spawn(program, &args, &what, Stdio::null(), Stdio::piped())?;
        let mut stdout = child.stdout.take().context("ffmpeg without stdout")?;
        let bytes = width as usize * height as usize * 3;
        let (tx, frames) = sync_channel(2);
        std::thread::spawn(move || {
            loop {
                let mut buf = vec![0u8; bytes];
                let mut filled = 0;
                while filled < bytes {
                    match stdout.read(&mut buf[filled..]) {
                        Ok(0) => break,
                        Ok(n) => filled += n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => {
                            let _ = tx.send(Chunk::Failed(e));
                            return;
                        }
                    }
                }
                let chunk = match filled {
                    0 => return,
                    n if n < bytes => Chunk::Partial(n),
                    _ => Chunk::Frame(buf),
                };
                let last = matches!(chunk, Chunk::Partial(_));
                if tx.send(chunk).is_err() || last {
                    return;
                }
            }
        });
        Ok(Self {
            child,
            frames,
            path: path.to_string(),
            size: (width, height),
            stall: stall_timeout(),
        })
    }

    /// Waits at most `stall` for each frame (tests).
    #[cfg(test)]
    fn with_stall(mut self, stall: Duration) -> Self {
        self.stall = stall;
        self
    }

    /// The next frame, or `None` at the end of the video.
    pub fn next_frame(&mut self) -> Result<Option<RgbImage>> {
        let path = &self.path;
        let (w, h) = self.size;
        match self.frames.recv_timeout(self.stall) {
            Ok(Chunk::Frame(buf)) => RgbImage::from_raw(w, h, buf)
                .map(Some)
                .with_context(|| format!("{path}: frame buffer of the wrong size")),
            Ok(Chunk::Partial(n)) => {
                bail!(
                    "{path}: ffmpeg ended mid-frame ({n} of {} bytes)",
                    w as usize * h as usize * 3
                )
            }
            Ok(Chunk::Failed(e)) => {
                Err(anyhow::Error::new(e).context(format!("reading frames of {path} from ffmpeg")))
            }
            Err(RecvTimeoutError::Timeout) => {
                let _ = self.child.kill();
                bail!(
                    "{path}: no frame from ffmpeg for {:.0} s: the stream stalled (set \
                     CROWDSORT_STALL_SECS to wait longer)",
                    self.stall.as_secs_f64()
                )
            }
            Err(RecvTimeoutError::Disconnected) => {
                let status = self.child.wait().context("waiting for ffmpeg")?;
                if !status.success() {
                    bail!("ffmpeg failed decoding {path} ({status})");
                }
                Ok(None)
            }
        }
    }
}

impl Drop for VideoReader {
    fn drop(&mut self) {
        // A reader dropped early (a stop, an error) must not leave ffmpeg running.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;
    use std::time::Instant;

    /// A fake `ffmpeg`: a shell script running `body`, under a fresh name each call.
    ///
    /// `cp` writes the script, not this process: a descriptor this process held open for
    /// writing can be inherited by a child that a parallel test forks at that moment, and
    /// running the file then fails with ETXTBSY ("Text file busy").
    fn fake(dir: &std::path::Path, body: &str) -> String {
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (text, p) = (
            dir.join(format!("body-{n}")),
            dir.join(format!("fake-ffmpeg-{n}")),
        );
        std::fs::write(&text, format!("#!/bin/sh\n{body}\n")).unwrap();
        let copied = std::process::Command::new("cp").arg(&text).arg(&p).status();
        assert!(copied.unwrap().success(), "cp {}", p.display());
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p.to_string_lossy().into_owned()
    }

    #[test]
    fn a_stalled_stream_is_an_error_after_the_timeout_not_a_hang() {
        let dir = tempfile::tempdir().unwrap();
        // One whole 2x2 frame (12 bytes), then silence.
        let prog = fake(dir.path(), "printf 'aaaabbbbcccc'; sleep 30");
        let mut r = VideoReader::open(&prog, "cam.stream", (2, 2))
            .unwrap()
            .with_stall(Duration::from_millis(500));
        assert!(r.next_frame().unwrap().is_some());
        let t = Instant::now();
        let e = r.next_frame().unwrap_err().to_string();
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "waited {:?}",
            t.elapsed()
        );
        assert!(e.contains("cam.stream") && e.contains("stalled"), "{e}");
    }

    #[test]
    fn ffmpeg_dying_mid_video_is_an_error_naming_the_video() {
        let dir = tempfile::tempdir().unwrap();
        let prog = fake(dir.path(), "printf 'aaaabbbbccccdd'; exit 1");
        let mut r = VideoReader::open(&prog, "clip.mp4", (2, 2)).unwrap();
        assert!(r.next_frame().unwrap().is_some());
        let e = r.next_frame().unwrap_err().to_string();
        assert!(e.contains("clip.mp4") && e.contains("mid-frame"), "{e}");
        let prog = fake(dir.path(), "printf 'aaaabbbbcccc'; kill -9 $$");
        let mut r = VideoReader::open(&prog, "clip.mp4", (2, 2)).unwrap();
        assert!(r.next_frame().unwrap().is_some());
        let e = r.next_frame().unwrap_err().to_string();
        assert!(e.contains("clip.mp4") && e.contains("failed"), "{e}");
        let prog = fake(dir.path(), "printf 'aaaabbbbcccc'");
        let mut r = VideoReader::open(&prog, "clip.mp4", (2, 2)).unwrap();
        assert!(r.next_frame().unwrap().is_some());
        assert!(r.next_frame().unwrap().is_none(), "a clean end");
    }
}
