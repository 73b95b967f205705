//! `crowdsort bench density`: tracking quality against crowd density. Simulated crowds
//! (`crowdsort::synth`) of increasing size in one fixed scene, so that only the density
//! changes; each sequence's ground truth is first scored against itself (it must be 100 HOTA,
//! or the row says so), then every tracker runs on it (CPU) and is scored with the
//! TrackEval-exact metrics (MOT17 rules). Prints a table, writes
//! `{"scene": [W, H], "results": [{"tracker", "objects", "people", "hota", "deta", "assa",
//! "mota", "idf1", "idsw", "fps"}]}` with `--json` and a plot of HOTA against people per frame
//! (log scale) with `--plot`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::compute::SharedBackend;
use crowdsort::eval::{Benchmark, Metrics};
use crowdsort::synth::{CameraMotion, SynthConfig, simulate};
use crowdsort::trackers::{self, TrackerKind};
use serde_json::json;

use crate::bench_scale_plot::{self, YAxis};
use crate::{table, track};

/// Arguments of `crowdsort bench density`.
#[derive(Args, Debug)]
pub struct BenchDensityArgs {
    /// Comma-separated crowd sizes (people in the scene).
    #[arg(long, value_delimiter = ',', default_value = "50,100,200,400,800,1600")]
    pub objects: Vec<usize>,
    /// Comma-separated trackers.
    #[arg(long, value_delimiter = ',', default_value = "sort,bytetrack,ocsort,deepsort,strongsort", value_parser = track::parse_kind)]
    pub tracker: Vec<TrackerKind>,
    /// Frames per sequence.
    #[arg(long, default_value_t = 150)]
    pub frames: u32,
    /// Scene width in pixels (fixed for every size).
    #[arg(long, default_value_t = 1920)]
    pub width: u32,
    /// Scene height in pixels.
    #[arg(long, default_value_t = 1080)]
    pub height: u32,
    /// Seed of the simulated crowds.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Embedding length given to DeepSORT and StrongSORT.
    #[arg(long, default_value_t = 64)]
    pub embedding_dim: usize,
    /// Write the results here as JSON.
    #[arg(long, value_name = "F.json")]
    pub json: Option<PathBuf>,
    /// Write a plot of HOTA against people per frame here (SVG).
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
}

/// One tracker's scores at one crowd size.
struct Row {
    tracker: TrackerKind,
    objects: usize,
    people: f64,
    metrics: Metrics,
    fps: f64,
}

/// Runs `crowdsort bench density`.
pub fn run(args: &BenchDensityArgs) -> Result<()> {
    if args.objects.is_empty() || args.objects.contains(&0) || args.frames == 0 {
        bail!("bench density: --objects needs positive sizes and --frames at least 1");
    }
    let cpu = SharedBackend::cpu();
    let bar = indicatif::ProgressBar::new((args.objects.len() * args.tracker.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    for &objects in &args.objects {
        let cfg = SynthConfig {
            objects,
            frames: args.frames,
            seed: args.seed,
            width: Some(args.width),
            height: Some(args.height),
            camera: CameraMotion::None,
            embedding_dim: args.embedding_dim,
            ..SynthConfig::default()
        };
        bar.set_message(format!("simulating {objects} people"));
        let seq = simulate(&cfg).with_context(|| format!("simulating {objects} people"))?;
        let own = seq.evaluate(&seq.gt_records(), Benchmark::Mot17)?;
        let own_hota = own.field("HOTA").unwrap_or(f64::NAN);
        if (own_hota - 100.0).abs() > 1e-9 {
            bail!("{objects} people: the ground truth scores {own_hota} HOTA against itself");
        }
        let people = seq.frames.iter().map(|f| f.gt.len()).sum::<usize>() as f64
            / seq.frames.len().max(1) as f64;
        let dets = seq.detections();
        for &kind in &args.tracker {
            bar.set_message(format!("{} on {objects} people", kind.name()));
            let mut t = trackers::build(kind, None, seq.fps, &cpu)?;
            let t0 = Instant::now();
            let res = trackers::run_sequence(t.as_mut(), &dets)?;
            let fps = f64::from(args.frames) / t0.elapsed().as_secs_f64();
            let metrics = seq.evaluate(&res, Benchmark::Mot17)?;
            rows.push(Row {
                tracker: kind,
                objects,
                people,
                metrics,
                fps,
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    print_table(args, &rows);
    if let Some(path) = &args.json {
        let results: Vec<_> = rows
            .iter()
            .map(|r| {
                let f = |name: &str| r.metrics.field(name).unwrap_or(f64::NAN);
                json!({
                    "tracker": r.tracker.name(), "objects": r.objects, "people": r.people,
                    "hota": f("HOTA"), "deta": f("DetA"), "assa": f("AssA"), "mota": f("MOTA"),
                    "idf1": f("IDF1"), "fps": r.fps,
                    // A count, written as an integer as `eval --json` writes it.
                    "idsw": r.metrics.field("IDSW").map(|v| v as u64),
                })
            })
            .collect();
        let doc = json!({"scene": [args.width, args.height], "results": results});
        crowdsort::io::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        let series: Vec<bench_scale_plot::Series> = args
            .tracker
            .iter()
            .map(|&k| {
                let pts = rows
                    .iter()
                    .filter(|r| r.tracker == k)
                    .map(|r| (r.people, r.metrics.field("HOTA").unwrap_or(f64::NAN)))
                    .collect();
                (format!("{} cpu", k.name()), 0, pts)
            })
            .collect();
        let title = format!(
            "HOTA against crowd density ({}x{} scene, {} frames, MOT17 rules)",
            args.width, args.height, args.frames
        );
        let note =
            "simulated crowds (crowdsort::synth); the ground truth scores 100 against itself";
        let svg = bench_scale_plot::svg(&series, &title, "HOTA", note, YAxis::Linear(0.0, 100.0));
        crowdsort::io::write_atomic(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn print_table(args: &BenchDensityArgs, rows: &[Row]) {
    let header: Vec<&str> = table::SCORES.iter().copied().chain(["FPS"]).collect();
    let cells: Vec<(String, Vec<String>)> = rows
        .iter()
        .map(|r| {
            let name = format!("{} {:.0}", r.tracker.name(), r.people);
            (name, table::score_cells(&r.metrics, r.fps))
        })
        .collect();
    println!(
        "crowdsort bench density: simulated crowds in a {}x{} scene, {} frames each, MOT17 rules \
         (every ground truth scores 100 HOTA against itself); rows: tracker, people a frame",
        args.width, args.height, args.frames
    );
    print!("{}", table::render("tracker people", &header, &cells));
}
