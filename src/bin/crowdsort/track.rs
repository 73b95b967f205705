//! `crowdsort track --dets`: runs a tracker over MOTChallenge detection files (optionally with
//! embeddings and camera warps from files), post-processes, writes `OUT_DIR/<SEQ>.txt`
//! atomically, and optionally scores the result.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::eval::{Benchmark, Split};
use crowdsort::io::{self, MotRecord};
use crowdsort::trackers::{self, SequenceDetections, TrackerKind, postprocess};
use indicatif::{ProgressBar, ProgressStyle};

use crate::backend::BackendArgs;
use crate::eval as eval_cmd;

/// Arguments of `crowdsort track`.
#[derive(Args, Debug)]
#[command(after_long_help = trackers::parameters_help())]
pub struct TrackArgs {
    /// Folder with `<SEQ>/det/det.txt` and `<SEQ>/seqinfo.ini` per sequence.
    #[arg(long, value_name = "DET_DIR", required_unless_present = "source")]
    pub dets: Option<PathBuf>,
    /// Tracker: sort, deepsort, bytetrack, ocsort or strongsort.
    #[arg(long, value_parser = parse_kind)]
    pub tracker: TrackerKind,
    /// TOML file with tracker parameters (the tracker's fields at top level; unknown keys are an
    /// error). Parameters not given keep their defaults, listed below.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Detection file inside each `<SEQ>/` folder.
    #[arg(long, value_name = "REL", default_value = "det/det.txt")]
    pub det_file: PathBuf,
    /// Embeddings inside each `<SEQ>/`: float32 `.npy` [N, D], row i for line i of the det file.
    #[arg(long, value_name = "REL")]
    pub features_file: Option<PathBuf>,
    /// Camera warps inside each `<SEQ>/`: `ecc.json` with a 3x3 per frame (StrongSORT's layout).
    #[arg(long, value_name = "REL")]
    pub warps_file: Option<PathBuf>,
    /// Comma-separated sequence names (default: every sequence folder with a det file).
    #[arg(long, value_delimiter = ',')]
    pub seqs: Option<Vec<String>>,
    /// Drop detections scoring below this before tracking.
    #[arg(long, value_name = "S")]
    pub min_score: Option<f32>,
    /// Post-processing of the finished tracks: none, linear (gap interpolation, ByteTrack) or
    /// gsi (Gaussian-smoothed interpolation, StrongSORT++).
    #[arg(long, default_value = "none", value_parser = ["none", "linear", "gsi"])]
    pub post: String,
    /// Output filter: drop output boxes with area <= this (ByteTrack's MOT17 scripts use 100).
    #[arg(long, value_name = "AREA")]
    pub min_box_area: Option<f32>,
    /// Output filter: drop output boxes with w/h > this (ByteTrack's MOT17 scripts use 1.6).
    #[arg(long, value_name = "RATIO")]
    pub max_aspect: Option<f32>,
    /// Output folder; `<SEQ>.txt` is written there per sequence.
    #[arg(long, value_name = "OUT_DIR")]
    pub out: PathBuf,
    /// Score the results against this ground-truth folder and print the tables.
    #[arg(long, value_name = "GT_DIR")]
    pub eval: Option<PathBuf>,
    /// Benchmark rules for `--eval`.
    #[arg(long, default_value = "MOT17", value_parser = eval_cmd::parse_benchmark)]
    pub benchmark: Benchmark,
    /// Compute backend.
    #[command(flatten)]
    pub compute: BackendArgs,
    /// Detection from images or video (`--source`, `--model`, ...).
    #[command(flatten)]
    pub input: crate::source::SourceArgs,
}

/// Parses a tracker name for clap.
pub fn parse_kind(s: &str) -> Result<TrackerKind, String> {
    s.parse().map_err(|e: crowdsort::Error| e.to_string())
}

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
    min_score: Option<f32>,
) -> Result<(io::SeqInfo, SequenceDetections)> {
    let info = io::read_seqinfo(&dir.join("seqinfo.ini"))?;
    let det_path = dir.join(det_file);
    let records = io::read_detections(&det_path)?;
    let mut seq = SequenceDetections::from_records(&records, info.seq_length, None)?;
    if let Some(f) = features {
        let npy = dir.join(f);
        io::npy::attach_embeddings(&mut seq, io::npy::read_npy_f32(&npy)?)
            .with_context(|| format!("{} for {}", npy.display(), det_path.display()))?;
    }
    if let Some(w) = warps {
        seq.warps = Some(io::warps::read_warps(
            &dir.join(w),
            &info.name,
            info.seq_length,
        )?);
    }
    if let Some(m) = min_score {
        seq.drop_below(m);
    }
    Ok((info, seq))
}

/// Applies `--post` and the output filter to one sequence's rows.
pub fn finish(rows: Vec<MotRecord>, args: &TrackArgs) -> Result<Vec<MotRecord>> {
    let rows = match args.post.as_str() {
        "linear" => postprocess::linear::interpolate(&rows, &Default::default()),
        "gsi" => postprocess::gsi::gsi(&rows, &Default::default())?,
        _ => rows,
    };
    let filter = trackers::filter::OutputFilter {
        min_box_area: args.min_box_area,
        max_aspect: args.max_aspect,
    };
    Ok(rows
        .into_iter()
        .filter(|r| filter.keeps([r.x as f32, r.y as f32, r.w as f32, r.h as f32]))
        .collect())
}

/// Runs `crowdsort track --dets`.
pub fn run(args: &TrackArgs) -> Result<()> {
    let Some(dets) = &args.dets else {
        return crate::source::run(args);
    };
    let config = match &args.config {
        Some(p) => Some(
            std::fs::read_to_string(p)
                .with_context(|| format!("reading config {}", p.display()))?,
        ),
        None => None,
    };
    if args.tracker.uses_embeddings() && args.features_file.is_none() {
        bail!(
            "{} needs appearance embeddings: pass --features-file (e.g. reference/osnet_x0_25.npy)",
            args.tracker.name()
        );
    }
    let seqs = select_sequences(dets, &args.det_file, args.seqs.as_deref())?;
    let backend = args.compute.open()?;
    for name in &seqs {
        let dir = dets.join(name);
        let (info, seq) = load_sequence(
            &dir,
            &args.det_file,
            args.features_file.as_deref(),
            args.warps_file.as_deref(),
            args.min_score,
        )
        .with_context(|| format!("sequence {name}"))?;
        let mut tracker =
            trackers::build(args.tracker, config.as_deref(), info.frame_rate, &backend)
                .with_context(|| match &args.config {
                    Some(p) => format!("config {}", p.display()),
                    None => "tracker configuration".into(),
                })?;
        let bar = ProgressBar::new(u64::from(info.seq_length)).with_style(
            ProgressStyle::with_template("{prefix:>16} [{bar:30}] {pos}/{len} frames {per_sec}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(name.clone());
        let rows = trackers::run_sequence_with(tracker.as_mut(), &seq, &mut |f| {
            bar.set_position(u64::from(f))
        })
        .with_context(|| format!("sequence {name}"))?;
        bar.finish_and_clear();
        let rows = finish(rows, args).with_context(|| format!("sequence {name}"))?;
        let out = args.out.join(format!("{name}.txt"));
        io::write_results(&out, &rows)?;
        eprintln!(
            "{name}: {} frames, {} boxes -> {}",
            info.seq_length,
            rows.len(),
            out.display()
        );
    }
    if let Some(gt) = &args.eval {
        let (per_seq, combined) =
            eval_cmd::score(gt, &args.out, &seqs, args.benchmark, Split::Full, 0)?;
        eval_cmd::print_tables(&seqs, &per_seq, &combined);
    }
    Ok(())
}
