//! `crowdsort eval`: loads ground truth and tracker files, scores them and prints/writes the
//! results (TrackEval's field names; percentages for ratios, integers for counts).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use crowdsort::eval::{self, Benchmark, Metrics, SeqFiles, Split};

use crate::table;

/// Arguments of `crowdsort eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Folder with `<SEQ>/gt/gt.txt` and `<SEQ>/seqinfo.ini` for each sequence.
    #[arg(long, value_name = "GT_DIR")]
    pub gt: PathBuf,
    /// Folder with one `<SEQ>.txt` result file per sequence.
    #[arg(long, value_name = "TRACKER_DIR")]
    pub tracker: PathBuf,
    /// Evaluation rules: MOT15 (no preprocessing), or MOT16/MOT17/MOT20 (pedestrians only,
    /// distractor-matched tracker boxes removed).
    #[arg(long, value_enum, default_value_t = BenchmarkArg::Mot17)]
    pub benchmark: BenchmarkArg,
    /// Comma-separated sequence names (default: every sequence in GT_DIR with a tracker file).
    #[arg(long, value_delimiter = ',')]
    pub seqs: Option<Vec<String>>,
    /// `full`, or `val-half` (ByteTrack's MOT17 ablation half: the second half of each sequence).
    #[arg(long, default_value = "full", value_parser = parse_split)]
    pub split: Split,
    /// Also write `{"sequences": {SEQ: {FIELD: value}}, "combined": {FIELD: value}}` here.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Worker threads, one sequence each at a time (0: one per core); the results do not
    /// depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// The MOTChallenge benchmark whose rules apply (`--benchmark`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchmarkArg {
    /// No preprocessing beyond dropping zero-marked ground truth (2D MOT 2015).
    #[value(name = "MOT15", alias = "mot15")]
    Mot15,
    /// Pedestrians only; tracker boxes matched to distractors removed.
    #[value(name = "MOT16", alias = "mot16")]
    Mot16,
    /// The MOT16 rules.
    #[value(name = "MOT17", alias = "mot17")]
    Mot17,
    /// The MOT16 rules, non-MOT vehicles also distractors.
    #[value(name = "MOT20", alias = "mot20")]
    Mot20,
}

impl From<BenchmarkArg> for Benchmark {
    fn from(b: BenchmarkArg) -> Self {
        match b {
            BenchmarkArg::Mot15 => Benchmark::Mot15,
            BenchmarkArg::Mot16 => Benchmark::Mot16,
            BenchmarkArg::Mot17 => Benchmark::Mot17,
            BenchmarkArg::Mot20 => Benchmark::Mot20,
        }
    }
}

fn parse_split(s: &str) -> Result<Split, String> {
    match s {
        "full" => Ok(Split::Full),
        "val-half" => Ok(Split::ValHalf),
        _ => Err(format!("unknown split {s:?} (expected full or val-half)")),
    }
}

/// The sequences to evaluate: the named ones (each must have a tracker file), else every
/// sequence folder of `gt` that has one.
pub fn select_sequences(gt: &Path, tracker: &Path, seqs: Option<&[String]>) -> Result<Vec<String>> {
    if !gt.is_dir() {
        bail!("ground-truth folder {} does not exist", gt.display());
    }
    if !tracker.is_dir() {
        bail!("tracker folder {} does not exist", tracker.display());
    }
    if let Some(named) = seqs {
        for s in named {
            let f = tracker.join(format!("{s}.txt"));
            if !f.is_file() {
                bail!("sequence {s}: tracker file {} not found", f.display());
            }
        }
        return Ok(named.to_vec());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(gt).with_context(|| format!("reading {}", gt.display()))? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if entry.path().join("seqinfo.ini").is_file()
            && tracker.join(format!("{name}.txt")).is_file()
        {
            found.push(name);
        }
    }
    found.sort();
    if found.is_empty() {
        bail!(
            "no sequence of {} has a result file in {}",
            gt.display(),
            tracker.display()
        );
    }
    Ok(found)
}

/// Loads and scores `seqs`; returns per-sequence metrics (input order) and the combination.
pub fn score(
    gt: &Path,
    tracker: &Path,
    seqs: &[String],
    benchmark: Benchmark,
    split: Split,
    threads: usize,
) -> Result<(Vec<Metrics>, Metrics)> {
    let files: Vec<SeqFiles> = seqs
        .iter()
        .map(|s| SeqFiles {
            seqinfo: gt.join(s).join("seqinfo.ini"),
            gt: gt.join(s).join("gt").join("gt.txt"),
            tracker: tracker.join(format!("{s}.txt")),
        })
        .collect();
    let per_seq = eval::evaluate_files(&files, benchmark, split, threads)?;
    let combined = Metrics::combine(&per_seq);
    Ok((per_seq, combined))
}

/// Prints the summary tables (HOTA, CLEAR, Identity, Count) for the sequences and COMBINED.
pub fn print_tables(seqs: &[String], per_seq: &[Metrics], combined: &Metrics) {
    let groups: [(&str, &[&str]); 4] = [
        ("HOTA", &eval::SUMMARY_FIELDS[0..12]),
        ("CLEAR", &eval::SUMMARY_FIELDS[12..29]),
        ("Identity", &eval::SUMMARY_FIELDS[29..35]),
        ("Count", &eval::SUMMARY_FIELDS[35..39]),
    ];
    let named: Vec<(&str, &Metrics)> = seqs
        .iter()
        .map(String::as_str)
        .zip(per_seq)
        .chain([("COMBINED", combined)])
        .collect();
    for (title, fields) in groups {
        let rows: Vec<(String, Vec<String>)> = named
            .iter()
            .map(|(name, m)| {
                let summary = m.summary();
                let cells = fields
                    .iter()
                    .map(|f| {
                        summary
                            .iter()
                            .find(|(k, _)| k == f)
                            .map_or_else(String::new, |(_, v)| table::cell(*v))
                    })
                    .collect();
                (name.to_string(), cells)
            })
            .collect();
        println!("{}", table::render(title, fields, &rows));
    }
}

/// The JSON document `{"sequences": {SEQ: {FIELD: value}}, "combined": {FIELD: value}}`.
pub fn to_json(seqs: &[String], per_seq: &[Metrics], combined: &Metrics) -> serde_json::Value {
    let fields = |m: &Metrics| {
        serde_json::Value::Object(
            m.summary()
                .into_iter()
                .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                .collect(),
        )
    };
    let sequences: serde_json::Map<String, serde_json::Value> = seqs
        .iter()
        .zip(per_seq)
        .map(|(s, m)| (s.clone(), fields(m)))
        .collect();
    serde_json::json!({ "sequences": sequences, "combined": fields(combined) })
}

/// Runs `crowdsort eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    let seqs = select_sequences(&args.gt, &args.tracker, args.seqs.as_deref())?;
    let started = std::time::Instant::now();
    let (per_seq, combined) = score(
        &args.gt,
        &args.tracker,
        &seqs,
        args.benchmark.into(),
        args.split,
        args.threads,
    )?;
    print_tables(&seqs, &per_seq, &combined);
    eprintln!(
        "evaluated {} sequence(s) in {:.3} s",
        seqs.len(),
        started.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.json {
        let doc = to_json(&seqs, &per_seq, &combined);
        crowdsort::io::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
