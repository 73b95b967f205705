//! `crowdsort cmc`: estimates the camera motion of a frame folder (`crowdsort::motion::cmc`)
//! and writes it as StrongSORT's `ecc.json`; with `--reference`, compares it frame by frame
//! with another `ecc.json` by the largest corner displacement.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::io::atomic::write_atomic;
use crowdsort::io::images::list_images;
use crowdsort::io::warps::{read_warps, warps_json};
use crowdsort::motion::cmc::{
    CmcConfig, CmcMethod, EccMotion, Resize, corner_error, sequence_warps,
};
use indicatif::ProgressBar;

use crate::frames;

/// Arguments of `crowdsort cmc`.
#[derive(Args, Debug)]
pub struct CmcArgs {
    /// Frames: a folder of JPEG/PNG images, or a MOTChallenge sequence folder holding `img1/`.
    #[arg(long, value_name = "DIR_OR_IMG1")]
    pub source: PathBuf,
    /// Estimator: ecc (StrongSORT's OpenCV ECC), phase (phase correlation refined by ECC) or
    /// none.
    #[arg(long, default_value_t = CmcMethod::Ecc)]
    pub method: CmcMethod,
    /// ECC motion model: translation, euclidean or affine [default: the config's, euclidean].
    #[arg(long)]
    pub motion: Option<EccMotion>,
    /// Frame reduction before estimation: linear (StrongSORT, OpenCV INTER_LINEAR) or area
    /// (anti-aliased) [default: the config's, linear].
    #[arg(long)]
    pub resize: Option<Resize>,
    /// TOML file with the estimator settings (`crowdsort::motion::cmc::CmcConfig`: scale,
    /// motion, max_iterations, eps, resize, phase_refine); the options given override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Output `ecc.json` (written atomically).
    #[arg(long, value_name = "ECC.json")]
    pub out: PathBuf,
    /// Sequence name, the top-level key of the JSON [default: the sequence folder's name].
    #[arg(long, value_name = "SEQ")]
    pub name: Option<String>,
    /// An `ecc.json` to compare with (its `--name` entry): prints the max and mean corner
    /// difference over the frames, in pixels.
    #[arg(long, value_name = "REF.json")]
    pub reference: Option<PathBuf>,
}

/// The image folder and the default sequence name of `source`.
fn resolve(source: &Path) -> (PathBuf, String) {
    let img1 = source.join("img1");
    let (dir, seq_dir) = if img1.is_dir() {
        (img1, source.to_path_buf())
    } else {
        let parent = source.parent().filter(|_| source.ends_with("img1"));
        (source.to_path_buf(), parent.unwrap_or(source).to_path_buf())
    };
    let name = seq_dir
        .canonicalize()
        .unwrap_or(seq_dir)
        .file_name()
        .map_or_else(|| "SEQ".to_string(), |n| n.to_string_lossy().into_owned());
    (dir, name)
}

/// The camera motion of the frames `files` by `method` (`sequence_warps`), with a progress bar
/// labelled `prefix`.
pub fn warps_with_progress(
    files: &[PathBuf],
    method: CmcMethod,
    cfg: &CmcConfig,
    prefix: String,
) -> Result<Vec<Option<glam::Mat3>>> {
    let bar = ProgressBar::new(files.len() as u64).with_style(frames::progress_style());
    bar.set_prefix(prefix);
    let warps = sequence_warps(files, method, cfg, |i| bar.set_position(i as u64))?;
    bar.finish_and_clear();
    Ok(warps)
}

/// Runs `crowdsort cmc`.
pub fn run(args: &CmcArgs) -> Result<()> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading config {}", p.display()))?;
            toml::from_str::<CmcConfig>(&text).with_context(|| format!("config {}", p.display()))?
        }
        None => CmcConfig::default(),
    };
    cfg.motion = args.motion.unwrap_or(cfg.motion);
    cfg.resize = args.resize.unwrap_or(cfg.resize);
    let (dir, default_name) = resolve(&args.source);
    let name = args.name.clone().unwrap_or(default_name);
    let files = list_images(&dir)?;
    let warps = warps_with_progress(&files, args.method, &cfg, name.clone())?;
    let keyed: Vec<(u32, glam::Mat3)> = warps
        .iter()
        .enumerate()
        .filter_map(|(i, w)| w.map(|w| (i as u32 + 1, w)))
        .collect();
    write_atomic(&args.out, warps_json(&name, &keyed).as_bytes())?;
    eprintln!(
        "{name}: {} frames, {} warps ({}) -> {}",
        files.len(),
        keyed.len(),
        args.method,
        args.out.display()
    );
    if let Some(reference) = &args.reference {
        let theirs = read_warps(reference, &name, files.len() as u32)?;
        let first = crowdsort::io::images::load_image(&files[0])?;
        let (w, h) = (first.width() as f32, first.height() as f32);
        let errs: Vec<(u32, f32)> = keyed
            .iter()
            .filter_map(|(k, m)| theirs[*k as usize - 1].map(|r| (*k, corner_error(m, &r, w, h))))
            .collect();
        if errs.is_empty() {
            bail!("{}: no frame of {name} to compare", reference.display());
        }
        let (worst, max) = errs
            .iter()
            .copied()
            .fold((0, f32::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        let mean = errs.iter().map(|e| e.1).sum::<f32>() / errs.len() as f32;
        println!(
            "corner difference vs {} over {} frames: max {max:.4} px (frame {worst}), mean {mean:.4} px",
            reference.display(),
            errs.len()
        );
    }
    Ok(())
}
