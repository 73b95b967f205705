//! `track --source --features-out DIR`: what the tracker was given, in the layout `track --dets`
//! reads (`DIR/<SEQ>/det.txt`, `osnet.npy` with row i for line i, `ecc.json` with the camera
//! warps, `seqinfo.ini`), so a run can be replayed without the models and frames:
//! `track --dets DIR --det-file det.txt --features-file osnet.npy --warps-file ecc.json ...`
//! gives the same tracks.
//! Numbers are written in Rust's shortest round-trip form, so the replay reads back the very
//! same `f32` values. Every file is written atomically when the sequence ends.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use crowdsort::io::atomic::{AtomicFile, write_atomic};
use crowdsort::io::npy::NpyWriter;
use crowdsort::io::warps::{Warp, warps_json};

use crate::frames::SourceInfo;

/// The detection file written in each sequence folder.
pub const DET_FILE: &str = "det.txt";
/// The embeddings written beside it.
pub const FEATURES_FILE: &str = "osnet.npy";
/// The camera warps written beside it.
pub const WARPS_FILE: &str = "ecc.json";

/// Collects one sequence's detections and embeddings.
pub struct FeaturesOut {
    dir: PathBuf,
    name: String,
    frame_rate: f64,
    det: AtomicFile,
    npy: Option<NpyWriter>,
    frames: u32,
    size: (u32, u32),
    warps: Vec<(u32, Warp)>,
}

impl FeaturesOut {
    /// Starts `dir/<SEQ>/` for the sequence `info`, with embeddings of `dim` values (0: none).
    pub fn new(dir: &Path, info: &SourceInfo, dim: usize) -> Result<Self> {
        let dir = dir.join(&info.name);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("--features-out: creating {}", dir.display()))?;
        let det = AtomicFile::create(&dir.join(DET_FILE))?;
        let npy = (dim > 0)
            .then(|| NpyWriter::create(&dir.join(FEATURES_FILE), dim))
            .transpose()?;
        Ok(Self {
            dir,
            name: info.name.clone(),
            frame_rate: info.frame_rate,
            det,
            npy,
            frames: 0,
            size: (0, 0),
            warps: Vec::new(),
        })
    }

    /// Records frame `frame` (of `size` pixels): its detections, their embedding rows and the
    /// camera warp from the previous frame.
    pub fn push(
        &mut self,
        frame: u32,
        size: (u32, u32),
        tlwh: &[[f32; 4]],
        scores: &[f32],
        emb: &[f32],
        warp: Option<Warp>,
    ) -> Result<()> {
        if let Some(w) = warp {
            self.warps.push((frame, w));
        }
        use std::io::Write;
        self.frames = frame;
        self.size = size;
        let mut text = String::new();
        for (b, s) in tlwh.iter().zip(scores) {
            let _ = writeln!(
                text,
                "{frame},-1,{},{},{},{},{s},-1,-1,-1",
                b[0], b[1], b[2], b[3]
            );
        }
        self.det
            .write_all(text.as_bytes())
            .map_err(|e| self.det.error(e))?;
        if let Some(npy) = &mut self.npy
            && !emb.is_empty()
        {
            npy.push(emb)?;
        }
        Ok(())
    }

    /// Writes `seqinfo.ini` (and `ecc.json` when there were warps), moves the files into place
    /// and returns the sequence folder.
    pub fn finish(self) -> Result<PathBuf> {
        self.det.commit()?;
        if let Some(npy) = self.npy {
            npy.finish()?;
        }
        if !self.warps.is_empty() {
            let json = warps_json(&self.name, &self.warps);
            write_atomic(&self.dir.join(WARPS_FILE), json.as_bytes())?;
        }
        let seqinfo = format!(
            "[Sequence]\nname={}\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\n",
            self.name, self.frame_rate, self.frames, self.size.0, self.size.1
        );
        write_atomic(&self.dir.join("seqinfo.ini"), seqinfo.as_bytes())?;
        Ok(self.dir)
    }
}
