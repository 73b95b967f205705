//! `crowdsort track --dets`: runs a tracker over MOTChallenge detection files (optionally with
//! embeddings and camera warps from files), post-processes, writes `OUT_DIR/<SEQ>.txt`
//! atomically, and optionally scores the result.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{ArgGroup, Args};
use crowdsort::eval::Split;
use crowdsort::io::{self, MotRecord};
use crowdsort::motion::cmc::CmcMethod;
use crowdsort::trackers::{self, TrackerKind, postprocess};
use indicatif::ProgressBar;

use crate::backend::BackendArgs;
pub use crate::dets::{load_sequence, select_sequences};
use crate::eval::{self as eval_cmd, BenchmarkArg};
use crate::interrupt::Stop;
use crate::resume::Progress;
use crate::{checks, frames, presets};

/// The two forms of `crowdsort track`, shown in its usage line.
const USAGE: &str = "crowdsort track --dets DET_DIR --tracker TRACKER --out OUT_DIR [OPTIONS]
       crowdsort track --source PATH.. --model M.onnx --tracker TRACKER --out OUT_DIR [OPTIONS]";

/// Arguments of `crowdsort track`.
#[derive(Args, Debug)]
#[command(
    override_usage = USAGE,
    after_long_help = long_help(),
    group(ArgGroup::new("input").required(true).args(["dets", "source"])),
)]
pub struct TrackArgs {
    /// Folder with `<SEQ>/det/det.txt` and `<SEQ>/seqinfo.ini` per sequence.
    #[arg(long, value_name = "DET_DIR")]
    pub dets: Option<PathBuf>,
    /// The tracker. deepsort and strongsort need appearance embeddings (--features-file with
    /// --dets, --reid with --source); sort, bytetrack and ocsort use boxes and scores alone.
    #[arg(long, value_name = "TRACKER", value_parser = tracker_parser())]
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
    /// Camera motion estimated from the frames, for the trackers that compensate it
    /// (strongsort): none, ecc (StrongSORT's ECC) or phase (phase correlation refined by ECC,
    /// for large motion such as fast pans). Default: ecc for strongsort with --source, none
    /// otherwise; with --dets the frames are each sequence's `<imDir>` (seqinfo.ini), used
    /// only when --warps-file is not given.
    #[arg(long, value_name = "METHOD", value_parser = cmc_parser())]
    pub cmc: Option<CmcMethod>,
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
    #[arg(long, value_enum, default_value_t = BenchmarkArg::Mot17)]
    pub benchmark: BenchmarkArg,
    /// Continue a run into the same --out that SIGINT or SIGTERM stopped (it printed the
    /// command): the same options are required, complete sequences are kept as they are and
    /// the others tracked from their first frame, so the files equal an uninterrupted run's.
    /// With --source, the frames detected before the stop are not detected again (with
    /// --save-frames or --save-video they are: drawing needs the frames).
    #[arg(long)]
    pub resume: bool,
    /// Compute backend.
    #[command(flatten)]
    pub compute: BackendArgs,
    /// Detection from images or video (`--source`, `--model`, ...).
    #[command(flatten)]
    pub input: crate::source::SourceArgs,
}

/// `--cmc`'s values.
fn cmc_parser() -> impl TypedValueParser<Value = CmcMethod> {
    let values = CmcMethod::ALL.map(|(name, _)| PossibleValue::new(name));
    PossibleValuesParser::new(values).try_map(|s| s.parse::<CmcMethod>())
}

/// The camera-motion method of a run: `--cmc`, else `default` for trackers that compensate
/// camera motion (with the configuration `config`); `--cmc` other than none for a tracker
/// that does not is an error.
pub fn cmc_method(args: &TrackArgs, config: Option<&str>, default: CmcMethod) -> Result<CmcMethod> {
    let takes = args.tracker.compensates_camera_motion(config);
    match args.cmc {
        Some(m) if m != CmcMethod::None && !takes => bail!(
            "{} does not compensate camera motion with this configuration, so --cmc {m} would \
             be ignored (strongsort does by default; sort, bytetrack and ocsort with `cmc = true` \
             in --config)",
            args.tracker.name()
        ),
        Some(m) => Ok(m),
        None if takes => Ok(default),
        None => Ok(CmcMethod::None),
    }
}

/// Parses a tracker name for clap.
pub fn parse_kind(s: &str) -> Result<TrackerKind, String> {
    s.parse().map_err(|e: crowdsort::Error| e.to_string())
}

/// `--tracker`'s values, each with what it needs.
fn tracker_parser() -> impl TypedValueParser<Value = TrackerKind> {
    let values = TrackerKind::ALL.map(|k| {
        let needs = if k.uses_embeddings() {
            "boxes, scores and appearance embeddings (--features-file or --reid)"
        } else {
            "boxes and scores"
        };
        PossibleValue::new(k.name()).help(needs)
    });
    PossibleValuesParser::new(values).try_map(|s| s.parse::<TrackerKind>())
}

/// The long help's tail: every tracker's parameters (Rust doc links as plain names) and the
/// YOLOv8 presets.
fn long_help() -> String {
    format!(
        "{}\n{}",
        plain_doc(
            &trackers::parameters_help()
                .replace("see [`OutputFilter`]", "the `filter.*` keys below")
        ),
        presets::help()
    )
}

/// `text` with rustdoc links (``[`Name`]``, ``[`Name`](path)``) turned into `` `Name` ``.
///
/// ```text
/// plain_doc("see [`A`] and [`B`](crate::b)") == "see `A` and `B`"
/// ```
pub fn plain_doc(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("[`") {
        let Some(len) = rest[start + 2..].find("`]") else {
            break;
        };
        out.push_str(&rest[..start]);
        out.push('`');
        out.push_str(&rest[start + 2..start + 2 + len]);
        out.push('`');
        rest = &rest[start + 2 + len + 2..];
        if rest.starts_with('(')
            && let Some(end) = rest.find(')')
        {
            rest = &rest[end + 1..];
        }
    }
    out.push_str(rest);
    out
}

/// The text of `--config`, if given.
pub fn read_config(args: &TrackArgs) -> Result<Option<String>> {
    args.config
        .as_ref()
        .map(|p| {
            std::fs::read_to_string(p).with_context(|| format!("reading config {}", p.display()))
        })
        .transpose()
}

/// Number of distinct track ids in `rows`.
pub fn distinct_ids(rows: &[MotRecord]) -> usize {
    let mut ids: Vec<i64> = rows.iter().map(|r| r.id).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.len()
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
    let config = read_config(args)?;
    if args.tracker.uses_embeddings() && args.features_file.is_none() {
        bail!(
            "{} needs appearance embeddings: pass --features-file (e.g. reference/osnet_x0_25.npy)",
            args.tracker.name()
        );
    }
    if args.input.name.is_some() {
        bail!("--name names the sequence of a single --source; --dets uses the folder names");
    }
    // Everything that can fail is checked before the first frame: configuration, output
    // folder, ground truth, and every sequence's input files.
    checks::tracker_config(args.tracker, config.as_deref(), args.config.as_deref())?;
    let seqs = select_sequences(dets, &args.det_file, args.seqs.as_deref())?;
    checks::writable_dir(&args.out, "--out")?;
    if let Some(gt) = &args.eval {
        checks::ground_truth(gt, &seqs)?;
    }
    // With --dets, camera motion is computed from frames only when asked for.
    let cmc = cmc_method(args, config.as_deref(), CmcMethod::None)?;
    let mut progress = Progress::start(args, seqs.len())?;
    progress.report_kept(&seqs);
    let todo: Vec<&String> = seqs.iter().filter(|s| !progress.is_complete(s)).collect();
    let loaded = todo
        .iter()
        .map(|name| {
            load_sequence(
                &dets.join(name),
                &args.det_file,
                args.features_file.as_deref(),
                args.warps_file.as_deref(),
                cmc,
                args.min_score,
            )
            .with_context(|| format!("sequence {name}"))
        })
        .collect::<Result<Vec<_>>>()?;
    if !loaded.is_empty()
        && loaded
            .iter()
            .all(|(_, seq)| seq.frames.iter().all(Vec::is_empty))
    {
        bail!(
            "no detections in any sequence of {} ({})",
            dets.display(),
            args.det_file.display()
        );
    }
    let backend = args.compute.open()?;
    let stop = Stop::install()?;
    for (name, (info, seq)) in todo.into_iter().zip(&loaded) {
        let mut tracker =
            trackers::build(args.tracker, config.as_deref(), info.frame_rate, &backend)?;
        let bar = ProgressBar::new(u64::from(info.seq_length)).with_style(frames::progress_style());
        bar.set_prefix(name.clone());
        let (rows, done) = trackers::run_sequence_until(tracker.as_mut(), seq, &mut |f| {
            bar.set_position(u64::from(f));
            match stop.signal() {
                Some(_) if f < info.seq_length => ControlFlow::Break(()),
                _ => ControlFlow::Continue(()),
            }
        })
        .with_context(|| format!("sequence {name}"))?;
        bar.finish_and_clear();
        let rows = finish(rows, args).with_context(|| format!("sequence {name}"))?;
        let out = progress.result(name);
        io::write_results(&out, &rows)?;
        if let Some(signal) = stop.signal().filter(|_| done < info.seq_length) {
            let total = Some(u64::from(info.seq_length));
            return Err(progress.stop(name, done, total, signal)?);
        }
        progress.complete(name)?;
        eprintln!("{}", summary(name, info.seq_length, &rows, &out));
    }
    progress.finish();
    if let Some(gt) = &args.eval {
        let benchmark = args.benchmark.into();
        let (per_seq, combined) = eval_cmd::score(gt, &args.out, &seqs, benchmark, Split::Full, 0)?;
        eval_cmd::print_tables(&seqs, &per_seq, &combined);
    }
    Ok(())
}

/// The line printed per finished sequence: frames, result rows, distinct ids, file.
pub fn summary(name: &str, frames: u32, rows: &[MotRecord], out: &Path) -> String {
    format!(
        "{name}: {frames} frames, {} result rows, {} track ids -> {}",
        rows.len(),
        distinct_ids(rows),
        out.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doc_links_become_plain_names() {
        assert_eq!(
            plain_doc("see [`A`] and [`B`](crate::b)."),
            "see `A` and `B`."
        );
        assert_eq!(plain_doc("no [link here"), "no [link here");
        let help = long_help();
        assert!(!help.contains("[`"), "{help}");
        assert!(help.contains("the `filter.*` keys below"));
    }
}
