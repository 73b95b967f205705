//! `crowdsort bench scale`: tracker-only time per frame and peak memory against crowd size, on
//! simulated scenes (`crowdsort::synth`, constant density: the scene grows with the crowd),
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

use crate::bench_scale_plot::YAxis;
use crate::{bench_scale_plot, table, track};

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
            .args(["--seed", &args.seed.to_string()]);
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
    let scene = SynthConfig {
        objects,
        frames,
        camera: CameraMotion::None,
        embedding_dim: dim,
        ..SynthConfig::default()
    };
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

/// Least-squares slope of `ln(ms)` on `ln(objects)` (the JSON's `exponents`) over the sizes of
/// at least 1,000 when
/// there are two or more, else over all sizes; `None` with fewer than two points.
pub fn exponent(points: &[(f64, f64)]) -> Option<f64> {
    let big: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 >= 1000.0).collect();
    let pts = if big.len() >= 2 { big } else { points.to_vec() };
    if pts.len() < 2 {
        return None;
    }
    let logs: Vec<(f64, f64)> = pts.iter().map(|&(n, m)| (n.ln(), m.ln())).collect();
    let k = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / k,
        logs.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The per-frame host-device traffic of the GPU configurations, when there are any.
fn print_transfers(results: &[Value]) {
    let rows: Vec<(String, Vec<String>)> = results
        .iter()
        .filter(|r| r["transfers_per_frame"].is_object())
        .map(|r| {
            let t = &r["transfers_per_frame"];
            let g = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
            let ms = r["ms_per_frame"].as_f64().unwrap_or(f64::NAN);
            (
                r["tracker"].as_str().unwrap_or("?").to_string(),
                vec![
                    r["backend"].as_str().unwrap_or("?").to_string(),
                    format!("{}", r["objects"]),
                    format!("{:.1}", g("up_bytes") / 1024.0),
                    format!("{:.1}", g("down_bytes") / 1024.0),
                    format!("{:.1}", g("submits")),
                    format!("{:.1}", g("readbacks")),
                    format!("{:.2}", g("wait_ms")),
                    format!("{:.2}", ms - g("wait_ms")),
                ],
            )
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let header = [
        "backend",
        "objects",
        "up KiB",
        "down KiB",
        "submits",
        "read-backs",
        "wait ms",
        "host ms",
    ];
    println!(
        "host-device transfers per frame (wait: the host blocked on the device; host: the rest of the frame)"
    );
    print!("{}", table::render("tracker", &header, &rows));
}

fn report(args: &BenchScaleArgs, results: &[Value]) -> Result<()> {
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let devices: Vec<String> = {
        let mut d: Vec<String> = results
            .iter()
            .map(|r| {
                let d = r["device"].as_str().unwrap_or("?");
                let d = if d == "cpu" { "this machine's CPU" } else { d };
                format!("{}: {d}", r["backend"].as_str().unwrap_or("?"))
            })
            .collect();
        d.sort();
        d.dedup();
        d
    };
    let rows: Vec<(String, Vec<String>)> = results
        .iter()
        .map(|r| {
            let ph = &r["phases_ms"];
            let c = |x: f64| format!("{x:.2}");
            let phase = |k: &str| match ph.is_null() {
                true => "-".to_string(),
                false => c(f(ph, k)),
            };
            (
                r["tracker"].as_str().unwrap_or("?").to_string(),
                vec![
                    r["backend"].as_str().unwrap_or("?").to_string(),
                    format!("{}", r["objects"]),
                    format!("{:.1}", f(r, "fps")),
                    c(f(r, "ms_per_frame")),
                    phase("predict"),
                    phase("costs"),
                    phase("assign"),
                    phase("update"),
                    phase("other"),
                    format!("{:.0}", f(r, "peak_rss_mb")),
                ],
            )
        })
        .collect();
    let title = format!(
        "bench scale ({} stream(s), tracker only, ms per frame; {})",
        args.streams,
        devices.join(", ")
    );
    let header = [
        "backend", "objects", "FPS", "ms/frame", "predict", "costs", "assign", "update", "other",
        "peak MB",
    ];
    println!("{title}");
    print!("{}", table::render("tracker", &header, &rows));
    print_transfers(results);
    let mut exponents = serde_json::Map::new();
    let mut series = Vec::new();
    let mut traffic = Vec::new();
    for t in &args.tracker {
        for b in &args.backend {
            let pts: Vec<(f64, f64)> = results
                .iter()
                .filter(|r| r["tracker"] == t.name() && r["backend"] == b.as_str())
                .map(|r| (f(r, "objects"), f(r, "ms_per_frame")))
                .collect();
            if let Some(e) = exponent(&pts) {
                let steps: Vec<String> = pts
                    .windows(2)
                    .map(|w| {
                        let e = (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln();
                        format!("{} -> {}: {e:.2}", w[0].0, w[1].0)
                    })
                    .collect();
                println!(
                    "scaling exponent {}/{b}: {e:.2} (per step: {})",
                    t.name(),
                    steps.join(", ")
                );
                exponents.insert(format!("{}/{b}", t.name()), json!(e));
            }
            series.push((format!("{} {b}", t.name()), bench_scale_plot::style(b), pts));
            let bytes: Vec<(f64, f64)> = results
                .iter()
                .filter(|r| r["tracker"] == t.name() && r["backend"] == b.as_str())
                .filter_map(|r| {
                    let x = &r["transfers_per_frame"];
                    let kib = (x["up_bytes"].as_f64()? + x["down_bytes"].as_f64()?) / 1024.0;
                    Some((f(r, "objects"), kib))
                })
                .collect();
            if !bytes.is_empty() {
                traffic.push((
                    format!("{} {b}", t.name()),
                    bench_scale_plot::style(b),
                    bytes,
                ));
            }
        }
        let ms_of = |b: &str, n: usize| {
            results
                .iter()
                .find(|r| r["tracker"] == t.name() && r["backend"] == b && r["objects"] == n)
                .map(|r| f(r, "ms_per_frame"))
        };
        if args.backend.iter().any(|b| b == "cpu") && args.backend.iter().any(|b| b == "gpu") {
            let cross = args.objects.iter().find(
                |&&n| matches!((ms_of("gpu", n), ms_of("cpu", n)), (Some(g), Some(c)) if g < c),
            );
            match cross {
                Some(n) => println!("{}: the GPU is ahead from {n} objects", t.name()),
                None => println!("{}: no CPU/GPU crossover in the sizes run", t.name()),
            }
        }
    }
    if let Some(path) = &args.json {
        let doc = json!({"results": results, "exponents": exponents});
        let text = serde_json::to_string_pretty(&doc)?;
        crowdsort::io::write_atomic(path, text.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        let title = "Tracker time per frame against crowd size (log-log)";
        let svg = bench_scale_plot::svg(
            &series,
            title,
            "ms per frame",
            &devices.join(", "),
            YAxis::Log,
        );
        crowdsort::io::write_atomic(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.transfers_plot {
        if traffic.is_empty() {
            bail!("--transfers-plot needs a GPU backend in --backend");
        }
        let title = "Host-device traffic per frame against crowd size (log-log)";
        let svg = bench_scale_plot::svg(
            &traffic,
            title,
            "KiB per frame (up + down)",
            &devices.join(", "),
            YAxis::Log,
        );
        crowdsort::io::write_atomic(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
