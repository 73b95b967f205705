//! The inputs of `crowdsort track --dets` (and `bench trackers`): the sequence folders of a
//! detection folder, and one sequence's detections with its embeddings and camera warps (from
//! files, or estimated from the frames).

use std::path::Path;

use anyhow::{Context, Result, bail};
use crowdsort::io;
use crowdsort::motion::cmc::{CmcConfig, CmcMethod};
use crowdsort::trackers::SequenceDetections;

/// Sequence folders of `dir` holding `det_file` (or the named ones, which must).
pub fn select_sequences(
    dir: &Path,
    det_file: &Path,
    seqs: Option<&[String]>,
) -> Result<Vec<String>> {
    if !dir.is_dir() {
        bail!("detection folder {} does not exist", dir.display());
    }
    if let Some(named) = seqs {
        for s in named {
            let f = dir.join(s).join(det_file);
            if !f.is_file() {
                bail!("sequence {s}: detection file {} not found", f.display());
            }
        }
        return Ok(named.to_vec());
    }
    let mut found: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join(det_file).is_file() && e.path().join("seqinfo.ini").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    if found.is_empty() {
        let without_seqinfo: Vec<String> = std::fs::read_dir(dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().join(det_file).is_file())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        if let Some(first) = without_seqinfo.first() {
            bail!(
                "{}: no seqinfo.ini (each sequence folder needs one beside {}; {} folder(s) \
                 lack it)",
                dir.join(first).display(),
                det_file.display(),
                without_seqinfo.len()
            );
        }
        bail!(
            "no sequence folder of {} has {}",
            dir.display(),
            det_file.display()
        );
    }
    Ok(found)
}

/// Loads one sequence's detections (and embeddings / warps when asked for).
pub fn load_sequence(
    dir: &Path,
    det_file: &Path,
    features: Option<&Path>,
    warps: Option<&Path>,
    cmc: CmcMethod,
    min_score: Option<f32>,
) -> Result<(io::SeqInfo, SequenceDetections)> {
    let info = io::read_seqinfo(&dir.join("seqinfo.ini"))?;
    let det_path = dir.join(det_file);
    let records = io::mot::read_detections_in(&det_path, info.seq_length)?;
    if records.is_empty() {
        eprintln!("warning: {} holds no detections", det_path.display());
    }
    let mut seq = SequenceDetections::from_records(&records, info.seq_length, None)?;
    if let Some(f) = features {
        let npy = dir.join(f);
        io::npy::attach_embeddings(&mut seq, io::npy::read_npy_f32(&npy)?)
            .with_context(|| format!("{} for {}", npy.display(), det_path.display()))?;
    }
    match (warps, cmc) {
        (Some(w), _) => {
            seq.warps = Some(io::warps::read_warps(
                &dir.join(w),
                &info.name,
                info.seq_length,
            )?);
        }
        (None, CmcMethod::None) => {}
        (None, method) => seq.warps = Some(frame_warps(dir, &info, method)?),
    }
    if let Some(m) = min_score {
        seq.drop_below(m);
    }
    Ok((info, seq))
}

/// The camera motion of the sequence in `dir`, estimated by `method` from its frames
/// (`<imDir>` of `seqinfo.ini`, one image per frame).
fn frame_warps(
    dir: &Path,
    info: &io::SeqInfo,
    method: CmcMethod,
) -> Result<Vec<Option<io::warps::Warp>>> {
    let frames = dir.join(&info.im_dir);
    let files = io::list_images(&frames)
        .with_context(|| format!("--cmc {method}: the frames of {}", info.name))?;
    if files.len() != info.seq_length as usize {
        bail!(
            "--cmc {method}: {} holds {} images, seqinfo.ini says seqLength={}",
            frames.display(),
            files.len(),
            info.seq_length
        );
    }
    let prefix = format!("{} cmc", info.name);
    crate::cmc::warps_with_progress(&files, method, &CmcConfig::default(), prefix)
}
