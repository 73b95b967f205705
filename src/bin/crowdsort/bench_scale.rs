//! `crowdsort bench scale`: tracker-only time per frame and peak memory against crowd size, on
//! simulated scenes (`crowdsort::synth`, constant density: the scene grows with the crowd;
//! `--density` sets it),
//! per tracker and compute backend, split into phases (predict, candidates + costs,
//! assignment, update, the rest). Each configuration runs in a child process of this binary
//! so that its peak resident memory is its own. Prints a table, the fitted scaling exponent
//! per tracker/backend and the CPU/GPU crossover, and optionally writes JSON and a log-log
//! SVG plot.

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use crowdsort::compute::{BackendChoice, GpuBackend, GpuOptions, SharedBackend, open_backend};
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig};
use crowdsort::trackers::phases::{self, Phase};
use crowdsort::trackers::{FrameInput, StreamGroup, TrackerKind, build};
use serde_json::{Value, json};

use crate::bench_scale_report::report;
use crate::track;

/// Arguments of `crowdsort bench scale`.
#[derive(Args, Debug)]
pub struct BenchScaleArgs {
    /// Comma-separated crowd sizes (people per frame).
    #[arg(long, value_delimiter = ',', default_value = "100,1000,10000,100000")]
    pub objects: Vec<usize>,
    /// Comma-separated trackers.
    #[arg(long, value_delimiter = ',', default_value = "sort,bytetrack,ocsort,deepsort,strongsort", value_parser = track::parse_kind)]
    pub tracker: Vec<TrackerKind>,
    /// Comma-separated compute backends: cpu, gpu (track state on the device, pairs found on
    /// the device), gpu-host (the earlier GPU path: state and pair search on the host, for
    /// comparison).
    #[arg(long, value_delimiter = ',', default_value = "cpu", value_parser = ["cpu", "gpu", "gpu-host"])]
    pub backend: Vec<String>,
    /// Frames per configuration (default: 100 up to 3,000 people, fewer above, at least 10;
    /// the first 3 are a warm-up and not timed).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Independent streams (cameras) per configuration, each with its own tracker and crowd of
    /// `--objects` people, tracked together as a `StreamGroup` (on the GPU each kind of their
    /// backend calls runs as one batched call); times are per frame of all streams together
    /// (with several streams the phases overlap and are not split).
    #[arg(long, default_value_t = 1)]
    pub streams: usize,
    /// Embedding length given to DeepSORT and StrongSORT (simulated identity embeddings).
    #[arg(long, default_value_t = 128)]
    pub embedding_dim: usize,
    /// Seed of the simulated scenes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// People per pixel, as a multiple of the simulator's default density (300 people on
    /// 1920x1080): the scene's sides shrink by its square root. Above about 3 the overlap
    /// graph percolates (one association component holds much of the crowd).
    #[arg(long, default_value_t = 1.0)]
    pub density: f64,
    /// Vulkan adapter name (substring) for the GPU backend.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Write the results here as JSON.
    #[arg(long, value_name = "F.json")]
    pub json: Option<PathBuf>,
    /// Write a log-log plot of ms per frame against objects here (SVG).
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// Write a log-log plot of the host-device bytes per frame (up + down) of the GPU
    /// backends against objects here (SVG).
    #[arg(long, value_name = "F.svg")]
    pub transfers_plot: Option<PathBuf>,
    /// Write a plot of the host's share of each GPU backend's frame (its ms per frame outside
    /// the waits for the device and the submissions: what a device that took no time would
    /// leave) as a fraction of the CPU's frame, against objects, here (SVG; needs cpu and a
    /// GPU backend).
    #[arg(long, value_name = "F.svg")]
    pub host_plot: Option<PathBuf>,
    /// Internal: run one `TRACKER/BACKEND/OBJECTS` configuration and print its JSON line.
    #[arg(long, hide = true, value_name = "T/B/N")]
    pub one: Option<String>,
}

/// Warm-up frames (tracks are born and confirmed) before timing starts.
const WARMUP: u32 = 3;

fn frames_for(args: &BenchScaleArgs, objects: usize) -> u32 {
    args.frames
        .unwrap_or_else(|| (300_000 / objects.max(1)).clamp(10, 100) as u32)
        .max(WARMUP + 1)
}

/// Runs `crowdsort bench scale`.
pub fn run(args: &BenchScaleArgs) -> Result<()> {
    if let Some(one) = &args.one {
        let line = run_one(args, one)?;
        println!("{line}");
        return Ok(());
    }
    if args.objects.is_empty() || args.objects.contains(&0) || args.streams == 0 {
        bail!("--objects needs positive sizes and --streams at least 1");
    }
    if !(args.density.is_finite() && args.density > 0.0) {
        bail!("--density must be a positive number, got {}", args.density);
    }
    if args.backend.iter().any(|b| b.starts_with("gpu")) {
        // Fail before the first configuration when no adapter opens.
        let b = open_backend(BackendChoice::Gpu, args.adapter.as_deref())
            .context("--backend gpu: no Vulkan adapter")?;
        eprintln!("crowdsort: GPU backend: {}", b.name());
    }
    let mut configs = Vec::new();
    for &n in &args.objects {
        for t in &args.tracker {
            for b in &args.backend {
                configs.push((*t, b.clone(), n));
            }
        }
    }
    let bar = indicatif::ProgressBar::new(configs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let exe = std::env::current_exe().context("locating the crowdsort binary")?;
    let mut results = Vec::new();
    for (t, b, n) in configs {
        bar.set_message(format!("{} {b} {n} objects", t.name()));
        let mut cmd = Command::new(&exe);
        cmd.args(["bench", "scale", "--one", &format!("{}/{b}/{n}", t.name())])
            .args(["--frames", &frames_for(args, n).to_string()])
            .args(["--streams", &args.streams.to_string()])
            .args(["--embedding-dim", &args.embedding_dim.to_string()])
            .args(["--seed", &args.seed.to_string()])
            .args(["--density", &args.density.to_string()]);
        if let Some(a) = &args.adapter {
            cmd.args(["--adapter", a]);
        }
        let out = cmd.output().context("running a benchmark configuration")?;
        if !out.status.success() {
            bar.abandon();
            bail!(
                "{} on {b} with {n} objects failed: {}",
                t.name(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Value = serde_json::from_str(text.trim())
            .with_context(|| format!("reading the result of {} {b} {n}: {text}", t.name()))?;
        results.push(v);
        bar.inc(1);
    }
    bar.finish_and_clear();
    report(args, &results)
}

/// Simulates and tracks one configuration; returns its JSON result line.
fn run_one(args: &BenchScaleArgs, spec: &str) -> Result<String> {
    let parts: Vec<&str> = spec.split('/').collect();
    let [t, b, n] = parts[..] else {
        bail!("--one takes TRACKER/BACKEND/OBJECTS, got {spec}");
    };
    let kind: TrackerKind = t.parse()?;
    let objects: usize = n.parse().with_context(|| format!("objects in {spec}"))?;
    let backend = match b {
        "cpu" => SharedBackend::cpu(),
        "gpu" | "gpu-host" => {
            let opts = GpuOptions {
                adapter_name: args.adapter.clone(),
                host_state: b == "gpu-host",
                host_pairs: b == "gpu-host",
                ..Default::default()
            };
            SharedBackend::new(Box::new(GpuBackend::new(&opts)?))
        }
        _ => bail!("backend {b} is not cpu, gpu or gpu-host"),
    };
    let frames = frames_for(args, objects);
    let appearance = matches!(kind, TrackerKind::DeepSort | TrackerKind::StrongSort);
    let dim = if appearance { args.embedding_dim } else { 0 };
    // The streams' scenes differ only by their seed.
    let mut scene = SynthConfig {
        objects,
        frames,
        camera: CameraMotion::None,
        embedding_dim: dim,
        ..SynthConfig::default()
    };
    if args.density != 1.0 {
        scene.pack(args.density)?;
    }
    let mut sims = (0..args.streams)
        .map(|s| {
            Simulator::new(&SynthConfig {
                seed: args.seed.wrapping_add(s as u64),
                ..scene.clone()
            })
        })
        .collect::<crowdsort::Result<Vec<_>>>()?;
    let fps = scene.fps;
    let mut group = StreamGroup::new(&backend, args.streams, |b| build(kind, None, fps, b))?;
    // With several streams the phases run on the streams' threads and overlap (and include
    // the waits at the rendezvous): only the wall time per frame is reported then.
    let split = args.streams == 1;
    phases::enable(split);
    let (mut spent, mut timed_frames, mut rows) = (Duration::ZERO, 0u32, 0usize);
    for f in 1..=frames {
        if f == WARMUP + 1 {
            phases::take();
            backend.take_transfer_counts();
        }
        let frames: Vec<_> = sims
            .iter_mut()
            .map(Simulator::next_frame)
            .collect::<Option<_>>()
            .ok_or_else(|| anyhow!("the simulator ended before frame {f}"))?;
        let inputs: Vec<FrameInput<'_>> = frames
            .iter()
            .map(|frame| FrameInput {
                frame: f,
                ..frame.tracker_input(dim, false)
            })
            .collect();
        let start = Instant::now();
        rows += group.update(&inputs)?.iter().map(Vec::len).sum::<usize>();
        let frame_time = start.elapsed();
        if f > WARMUP {
            spent += frame_time;
            timed_frames += 1;
        }
    }
    let p = phases::take();
    let per_frame = |v: u64| v as f64 / f64::from(timed_frames);
    let transfers = backend.take_transfer_counts().map(|t| {
        json!({
            "up_bytes": per_frame(t.up_bytes),
            "down_bytes": per_frame(t.down_bytes),
            "submits": per_frame(t.submits),
            "readbacks": per_frame(t.readbacks),
            "wait_ms": per_frame(t.wait_ns) / 1e6,
            "submit_ms": per_frame(t.submit_ns) / 1e6,
            "host_fallbacks": per_frame(t.host_fallbacks),
        })
    });
    let ms = |d: Duration| d.as_secs_f64() * 1000.0 / f64::from(timed_frames);
    let known: Duration = p.spent.iter().sum();
    let total_ms = ms(spent);
    Ok(json!({
        "tracker": kind.name(),
        "backend": b,
        "device": backend.name(),
        "objects": objects,
        "density": args.density,
        "streams": args.streams,
        "frames": timed_frames,
        "fps": f64::from(timed_frames) / spent.as_secs_f64(),
        "ms_per_frame": total_ms,
        "phases_ms": split.then(|| json!({
            "predict": ms(p.get(Phase::Predict)),
            "costs": ms(p.get(Phase::Costs)),
            "assign": ms(p.get(Phase::Assign)),
            "update": ms(p.get(Phase::Update)),
            "other": (total_ms - ms(known)).max(0.0),
        })),
        "rows": rows,
        "peak_rss_mb": peak_rss_mb(),
        "transfers_per_frame": transfers,
    })
    .to_string())
}

/// The process's peak resident set (`VmHWM`) in MB, or NaN where `/proc` has none.
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}
