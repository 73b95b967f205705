//! `crowdsort synth`: simulates a crowd (`crowdsort::synth`) and streams it into a MOTChallenge
//! sequence folder (ground truth, detections, embeddings, camera warps, optionally rendered
//! frames) that `track --dets` and `eval --gt` read as they are.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use crowdsort::synth::{self, CameraMotion, MotWriter, Simulator, SynthConfig};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `crowdsort synth`.
#[derive(Args, Debug)]
pub struct SynthArgs {
    /// People in view per frame (on average).
    #[arg(long, value_name = "N")]
    pub objects: usize,
    /// Number of frames.
    #[arg(long, value_name = "F")]
    pub frames: u32,
    /// Random seed (the whole sequence follows from it) [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Image width (with --height; default 1920x1080 up to 300 people, scaled by
    /// sqrt(N / 300) per side above, so the density stays the same).
    #[arg(long, value_name = "W", requires = "height")]
    pub width: Option<u32>,
    /// Image height (with --width).
    #[arg(long, value_name = "H", requires = "width")]
    pub height: Option<u32>,
    /// Camera motion: none, shake or pan [default: none].
    #[arg(long, value_parser = parse_camera)]
    pub camera: Option<CameraMotion>,
    /// Embedding dimension, written to det/embeddings.npy [default: 0, none].
    #[arg(long, value_name = "DIM")]
    pub embeddings: Option<usize>,
    /// Frames per second [default: 30].
    #[arg(long)]
    pub fps: Option<f64>,
    /// TOML file with further simulator knobs (`[crowd]`, `[detector]` tables, see
    /// `crowdsort::synth::SynthConfig`); the options given override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Sequence (folder) name (default: synth-n<N>-s<SEED>).
    #[arg(long, value_name = "SEQ")]
    pub name: Option<String>,
    /// Also draw the frames into <SEQ>/img1/ (JPEG).
    #[arg(long)]
    pub render: bool,
    /// Output folder; the sequence goes to OUT_DIR/<SEQ>/.
    #[arg(long, value_name = "OUT_DIR")]
    pub out: PathBuf,
}

fn parse_camera(s: &str) -> Result<CameraMotion, String> {
    s.parse().map_err(|e: crowdsort::Error| e.to_string())
}

/// Runs `crowdsort synth`.
pub fn run(args: &SynthArgs) -> Result<()> {
    let mut cfg = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading config {}", p.display()))?;
            toml::from_str::<SynthConfig>(&text)
                .with_context(|| format!("config {}", p.display()))?
        }
        None => SynthConfig::default(),
    };
    cfg.objects = args.objects;
    cfg.frames = args.frames;
    cfg.seed = args.seed.unwrap_or(cfg.seed);
    cfg.fps = args.fps.unwrap_or(cfg.fps);
    cfg.camera = args.camera.unwrap_or(cfg.camera);
    cfg.embedding_dim = args.embeddings.unwrap_or(cfg.embedding_dim);
    if args.width.is_some() {
        (cfg.width, cfg.height) = (args.width, args.height);
    }
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| synth::default_name(&cfg));
    let mut sim = Simulator::new(&cfg)?;
    let mut writer = MotWriter::create(
        &args.out,
        &name,
        sim.width(),
        sim.height(),
        cfg.fps,
        cfg.embedding_dim,
    )?;
    if args.render {
        writer = writer.with_render(90)?;
    }
    let bar = ProgressBar::new(u64::from(cfg.frames)).with_style(
        ProgressStyle::with_template("{prefix:>16} [{bar:30}] {pos}/{len} frames {per_sec}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(name.clone());
    let (mut gt, mut dets) = (0usize, 0usize);
    while let Some(frame) = sim.next_frame() {
        gt += frame.gt.len();
        dets += frame.det_tlwh.len();
        writer.push(&frame)?;
        bar.set_position(u64::from(frame.frame));
    }
    bar.finish_and_clear();
    let dir = writer.finish()?;
    println!(
        "wrote {} ({}x{}, {} frames, {:.0} people and {:.0} detections per frame{}{})",
        dir.display(),
        sim.width(),
        sim.height(),
        cfg.frames,
        gt as f64 / f64::from(cfg.frames),
        dets as f64 / f64::from(cfg.frames),
        if cfg.embedding_dim > 0 {
            format!(", {}-d embeddings", cfg.embedding_dim)
        } else {
            String::new()
        },
        if args.render { ", frames in img1/" } else { "" },
    );
    Ok(())
}
