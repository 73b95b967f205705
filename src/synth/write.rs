//! Writes simulated frames as a MOTChallenge sequence folder `OUT/<SEQ>/`, streaming (one frame
//! at a time, nothing kept in memory) and atomically (every file appears complete or not at
//! all):
//!
//! - `gt/gt.txt`: `frame,id,x,y,w,h,1,1,visibility` (class 1 = pedestrian, flag 1 = consider);
//! - `det/det.txt`: `frame,-1,x,y,w,h,score,-1,-1,-1`;
//! - `det/embeddings.npy`: float32 `[N, D]`, row `i` for line `i` of `det.txt` (when `D > 0`);
//! - `ecc.json`: `{SEQ: {"k": 3x3}}` for frames `k >= 2` (StrongSORT's layout, as
//!   [`crate::io::warps::read_warps`] reads it; identities for a fixed camera);
//! - `seqinfo.ini` (`imDir=img1`, `imExt=.jpg`) and, with [`MotWriter::with_render`],
//!   `img1/000001.jpg ...` drawn by [`super::render`].

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::SynthFrame;
use super::render::Renderer;
use crate::io::atomic::{AtomicFile, write_atomic};
use crate::io::npy::NpyWriter;
use crate::{Error, Result};

/// Streams frames into a MOTChallenge folder; [`MotWriter::finish`] writes `seqinfo.ini` and
/// moves the files into place.
#[derive(Debug)]
pub struct MotWriter {
    dir: PathBuf,
    name: String,
    width: u32,
    height: u32,
    fps: f64,
    dim: usize,
    gt: AtomicFile,
    det: AtomicFile,
    npy: Option<NpyWriter>,
    ecc: String,
    frames: u32,
    renderer: Option<Renderer>,
    line: String,
}

/// Errors unless `name` can be a folder name (no separators, not `.` or `..`, not empty).
fn check_name(name: &str) -> Result<()> {
    let bad = name.is_empty()
        || name == "."
        || name == ".."
        || name.contains(['/', '\\'])
        || name.chars().any(char::is_control);
    if bad {
        return Err(Error::Invalid(format!(
            "sequence name {name:?} is not a plain folder name"
        )));
    }
    Ok(())
}

impl MotWriter {
    /// Starts writing sequence `name` into `out/<name>/` (created when missing).
    pub fn create(
        out: &Path,
        name: &str,
        width: u32,
        height: u32,
        fps: f64,
        embedding_dim: usize,
    ) -> Result<MotWriter> {
        check_name(name)?;
        let dir = out.join(name);
        let npy = match embedding_dim {
            0 => None,
            d => Some(NpyWriter::create(&dir.join("det/embeddings.npy"), d)?),
        };
        let mut ecc = String::from("{");
        ecc.push_str(&serde_json::to_string(name).map_err(|e| Error::Invalid(e.to_string()))?);
        ecc.push_str(": {");
        Ok(MotWriter {
            gt: AtomicFile::create(&dir.join("gt/gt.txt"))?,
            det: AtomicFile::create(&dir.join("det/det.txt"))?,
            dir,
            name: name.to_string(),
            width,
            height,
            fps,
            dim: embedding_dim,
            npy,
            ecc,
            frames: 0,
            renderer: None,
            line: String::new(),
        })
    }

    /// Also draws every frame into `img1/NNNNNN.jpg` (JPEG `quality` 1..=100). Errors when the
    /// image would exceed 50 megapixels.
    pub fn with_render(mut self, quality: u8) -> Result<MotWriter> {
        self.renderer = Some(Renderer::new(self.width, self.height, quality)?);
        Ok(self)
    }

    /// The sequence folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Appends one frame (frames must come in order `1, 2, ...`).
    pub fn push(&mut self, f: &SynthFrame) -> Result<()> {
        if f.frame != self.frames + 1 {
            return Err(Error::Invalid(format!(
                "frame {} written after frame {}",
                f.frame, self.frames
            )));
        }
        if f.embeddings.len() != f.det_tlwh.len() * self.dim {
            return Err(Error::Invalid(format!(
                "frame {}: {} embedding values for {} detections of dimension {}",
                f.frame,
                f.embeddings.len(),
                f.det_tlwh.len(),
                self.dim
            )));
        }
        self.frames = f.frame;
        let line = &mut self.line;
        line.clear();
        for g in &f.gt {
            let [x, y, w, h] = g.tlwh;
            let _ = writeln!(
                line,
                "{},{},{x:.2},{y:.2},{w:.2},{h:.2},1,1,{:.4}",
                f.frame, g.id, g.visibility
            );
        }
        self.gt
            .write_all(line.as_bytes())
            .map_err(|e| self.gt.error(e))?;
        line.clear();
        for (b, s) in f.det_tlwh.iter().zip(&f.det_scores) {
            let [x, y, w, h] = *b;
            let _ = writeln!(
                line,
                "{},-1,{x:.2},{y:.2},{w:.2},{h:.2},{s:.4},-1,-1,-1",
                f.frame
            );
        }
        self.det
            .write_all(line.as_bytes())
            .map_err(|e| self.det.error(e))?;
        if let Some(npy) = &mut self.npy
            && !f.embeddings.is_empty()
        {
            npy.push(&f.embeddings)?;
        }
        if f.frame > 1 {
            if f.frame > 2 {
                self.ecc.push_str(", ");
            }
            let w = crate::io::warps::warp_to_rows(&f.warp);
            let _ = write!(
                self.ecc,
                "\"{}\": [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]",
                f.frame,
                w[0][0],
                w[0][1],
                w[0][2],
                w[1][0],
                w[1][1],
                w[1][2],
                w[2][0],
                w[2][1],
                w[2][2]
            );
        }
        if let Some(r) = &mut self.renderer {
            let jpeg = r.render_jpeg(f)?;
            write_atomic(
                &self.dir.join("img1").join(format!("{:06}.jpg", f.frame)),
                &jpeg,
            )?;
        }
        Ok(())
    }

    /// Writes `seqinfo.ini` and `ecc.json`, moves every file into place and returns the folder.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.gt.commit()?;
        self.det.commit()?;
        if let Some(npy) = self.npy.take() {
            npy.finish()?;
        }
        self.ecc.push_str("}}\n");
        write_atomic(&self.dir.join("ecc.json"), self.ecc.as_bytes())?;
        let seqinfo = format!(
            "[Sequence]\nname={}\nimDir=img1\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt=.jpg\n",
            self.name, self.fps, self.frames, self.width, self.height
        );
        write_atomic(&self.dir.join("seqinfo.ini"), seqinfo.as_bytes())?;
        Ok(self.dir)
    }
}
