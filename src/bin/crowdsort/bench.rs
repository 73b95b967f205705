//! `crowdsort bench trackers` (and the dispatch to `bench kernels`, `scale`, `soak` and
//! `density`):
//! tracker-only speed with detections preloaded, printed as a table that says which embeddings
//! the appearance trackers ran on, and optionally written as JSON
//! `{"trackers": {NAME: {"fps", "frames", "seconds", "detections", "embeddings"}}}`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use crowdsort::trackers::{self, SequenceDetections, TrackerKind};

use crate::backend::BackendArgs;
use crate::bench_density::{self, BenchDensityArgs};
use crate::bench_kernels::{self, BenchKernelsArgs};
use crate::bench_scale::{self, BenchScaleArgs};
use crate::bench_soak::{self, BenchSoakArgs};
use crate::{table, track};

/// Benchmarks.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Tracker-only speed (detections preloaded, output not written).
    Trackers(BenchTrackersArgs),
    /// Time per call of every compute kernel on the CPU and the GPU, per size.
    Kernels(BenchKernelsArgs),
    /// Tracker time per frame and peak memory against crowd size, on simulated crowds.
    Scale(BenchScaleArgs),
    /// A long simulated stream through each tracker: memory, ids and speed per window.
    Soak(BenchSoakArgs),
    /// Tracking quality (HOTA, MOTA, IDF1) against crowd density in one fixed scene.
    Density(BenchDensityArgs),
}

/// Arguments of `crowdsort bench trackers`.
#[derive(Args, Debug)]
pub struct BenchTrackersArgs {
    /// Folder with `<SEQ>/det/det.txt` and `<SEQ>/seqinfo.ini` per sequence.
    #[arg(long, value_name = "DET_DIR")]
    pub dets: PathBuf,
    /// Comma-separated sequence names (default: all with a det file).
    #[arg(long, value_delimiter = ',')]
    pub seqs: Option<Vec<String>>,
    /// Comma-separated trackers to time.
    #[arg(long, value_delimiter = ',', default_value = "sort,bytetrack,ocsort,deepsort,strongsort", value_parser = track::parse_kind)]
    pub tracker: Vec<TrackerKind>,
    /// Detection file inside each `<SEQ>/`.
    #[arg(long, value_name = "REL", default_value = "det/det.txt")]
    pub det_file: PathBuf,
    /// Embeddings inside each `<SEQ>/` for deepsort/strongsort; without it they get seeded
    /// random unit vectors of `--embedding-dim` values (same cost, meaningless appearance).
    #[arg(long, value_name = "REL")]
    pub features_file: Option<PathBuf>,
    /// Length of the synthetic embeddings.
    #[arg(long, default_value_t = 512)]
    pub embedding_dim: usize,
    /// Runs per tracker; the fastest is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Write the results here as JSON.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Compute backend.
    #[command(flatten)]
    pub compute: BackendArgs,
}

/// What the `embeddings` column says for `kind`: `-` for the trackers without appearance,
/// `random 512-d` for synthetic embeddings, `file` for `--features-file`.
pub fn embeddings_label(kind: TrackerKind, synthetic: bool, dim: usize) -> String {
    match (kind.uses_embeddings(), synthetic) {
        (false, _) => "-".into(),
        (true, true) => format!("random {dim}-d"),
        (true, false) => "file".into(),
    }
}

/// Runs `crowdsort bench ...`.
pub fn run(cmd: &BenchCommand) -> Result<()> {
    let args = match cmd {
        BenchCommand::Trackers(args) => args,
        BenchCommand::Kernels(args) => return bench_kernels::run(args),
        BenchCommand::Scale(args) => return bench_scale::run(args),
        BenchCommand::Soak(args) => return bench_soak::run(args),
        BenchCommand::Density(args) => return bench_density::run(args),
    };
    let names = track::select_sequences(&args.dets, &args.det_file, args.seqs.as_deref())?;
    let mut seqs: Vec<(f64, SequenceDetections)> = Vec::new();
    for name in &names {
        let (info, mut seq) = track::load_sequence(
            &args.dets.join(name),
            &args.det_file,
            args.features_file.as_deref(),
            None,
            crowdsort::motion::cmc::CmcMethod::None,
            None,
        )
        .with_context(|| format!("sequence {name}"))?;
        if seq.embeddings.is_none() {
            seq.set_synthetic_embeddings(args.embedding_dim, 0x5eed);
        }
        seqs.push((info.frame_rate, seq));
    }
    let backend = args.compute.open()?;
    let frames: usize = seqs.iter().map(|(_, s)| s.frames.len()).sum();
    let detections: usize = seqs.iter().map(|(_, s)| s.tlwh.len()).sum();
    let synthetic = args.features_file.is_none();
    let mut rows = Vec::new();
    let mut doc = serde_json::Map::new();
    for &kind in &args.tracker {
        let mut best = f64::INFINITY;
        for _ in 0..args.repeat.max(1) {
            let started = Instant::now();
            for (fps, seq) in &seqs {
                let mut t = trackers::build(kind, None, *fps, &backend)?;
                std::hint::black_box(trackers::run_sequence(t.as_mut(), seq)?);
            }
            best = best.min(started.elapsed().as_secs_f64());
        }
        let fps = frames as f64 / best;
        let embeddings = embeddings_label(kind, synthetic, args.embedding_dim);
        rows.push((
            kind.name().to_string(),
            vec![
                format!("{fps:.0}"),
                frames.to_string(),
                format!("{best:.4}"),
                detections.to_string(),
                embeddings.clone(),
            ],
        ));
        doc.insert(
            kind.name().to_string(),
            serde_json::json!({"fps": fps, "frames": frames, "seconds": best,
                "detections": detections, "embeddings": embeddings}),
        );
    }
    println!(
        "{}",
        table::render(
            &format!("tracker ({})", backend.name()),
            &["fps", "frames", "seconds", "detections", "embeddings"],
            &rows
        )
    );
    if synthetic && args.tracker.iter().any(|k| k.uses_embeddings()) {
        println!(
            "random: seeded random unit vectors (no --features-file); the appearance trackers \
             do the work of real embeddings but their tracks mean nothing"
        );
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "trackers": doc }))?;
        crowdsort::io::write_atomic(path, text.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
