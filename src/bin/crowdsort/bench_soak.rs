//! `crowdsort bench soak`: a long stream (100,000 frames by default) of a simulated crowd,
//! produced frame by frame by `crowdsort::synth::Simulator` and never held, through each
//! tracker in a child process of its own, to show that memory stays flat (resident memory at
//! the end of every window of frames, the tracker's own count of tracks, lost tracks and kept
//! samples), that ids neither repeat within a frame nor overflow, and that the speed does not
//! fall (tracker frames per second per window).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use crowdsort::compute::SharedBackend;
use crowdsort::synth::{CameraMotion, Simulator, SynthConfig};
use crowdsort::trackers::{FrameInput, StateSize, TrackerKind, build};
use serde_json::{Value, json};

use crate::{table, track};

/// Arguments of `crowdsort bench soak`.
#[derive(Args, Debug)]
pub struct BenchSoakArgs {
    /// Frames per tracker, streamed from the simulator.
    #[arg(long, default_value_t = 100_000)]
    pub frames: u32,
    /// People in the scene (about this many in view at a time; those who leave are replaced
    /// by new people with new ids).
    #[arg(long, default_value_t = 300)]
    pub objects: usize,
    /// Comma-separated trackers.
    #[arg(long, value_delimiter = ',', default_value = "sort,bytetrack,ocsort,deepsort,strongsort", value_parser = track::parse_kind)]
    pub tracker: Vec<TrackerKind>,
    /// Frames per reporting window.
    #[arg(long, default_value_t = 10_000)]
    pub window: u32,
    /// Embedding length given to DeepSORT and StrongSORT (the simulator's identity
    /// embeddings).
    #[arg(long, default_value_t = 64)]
    pub embedding_dim: usize,
    /// Seed of the simulated crowd.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the results here as JSON.
    #[arg(long, value_name = "F.json")]
    pub json: Option<PathBuf>,
    /// Internal: run one tracker and print its JSON result.
    #[arg(long, hide = true, value_name = "TRACKER", value_parser = track::parse_kind)]
    pub one: Option<TrackerKind>,
}

/// Runs `crowdsort bench soak`.
pub fn run(args: &BenchSoakArgs) -> Result<()> {
    if args.frames == 0 || args.window == 0 || args.objects == 0 {
        bail!("--frames, --window and --objects must be positive");
    }
    if let Some(kind) = args.one {
        println!("{}", soak_one(args, kind)?);
        return Ok(());
    }
    let exe = std::env::current_exe().context("locating the crowdsort binary")?;
    let mut results = Vec::new();
    for kind in &args.tracker {
        eprintln!(
            "{}: {} frames of {} people...",
            kind.name(),
            args.frames,
            args.objects
        );
        // The child's window lines go straight to this stderr as it runs.
        let out = Command::new(&exe)
            .args(["bench", "soak", "--one", kind.name()])
            .args(["--frames", &args.frames.to_string()])
            .args(["--objects", &args.objects.to_string()])
            .args(["--window", &args.window.to_string()])
            .args(["--embedding-dim", &args.embedding_dim.to_string()])
            .args(["--seed", &args.seed.to_string()])
            .stderr(Stdio::inherit())
            .output()
            .context("running a soak child")?;
        if !out.status.success() {
            bail!("the soak of {} failed ({})", kind.name(), out.status);
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Value = serde_json::from_str(text.trim())
            .with_context(|| format!("reading the soak result of {}: {text}", kind.name()))?;
        results.push(v);
    }
    report(args, &results)
}

/// One window of frames: its speed, and the memory and tracker state at its end.
struct Window {
    end: u32,
    tracker_time: Duration,
    wall: Duration,
    rss_mb: f64,
    state: StateSize,
    max_id: u64,
}

/// Streams the simulated crowd through one tracker; returns its JSON result.
fn soak_one(args: &BenchSoakArgs, kind: TrackerKind) -> Result<String> {
    let dim = if kind.uses_embeddings() {
        args.embedding_dim
    } else {
        0
    };
    let cfg = SynthConfig {
        objects: args.objects,
        frames: args.frames,
        seed: args.seed,
        camera: CameraMotion::None,
        embedding_dim: dim,
        ..SynthConfig::default()
    };
    let mut sim = Simulator::new(&cfg)?;
    let mut tracker = build(kind, None, cfg.fps, &SharedBackend::cpu())?;
    let mut windows: Vec<Window> = Vec::new();
    let (mut spent, mut started, mut max_id) = (Duration::ZERO, Instant::now(), 0u64);
    let (mut peak, mut ids) = (StateSize::default(), Vec::new());
    for f in 1..=args.frames {
        let frame = sim
            .next_frame()
            .ok_or_else(|| anyhow!("the simulator ended before frame {f}"))?;
        let input = FrameInput {
            frame: f,
            ..frame.tracker_input(dim, false)
        };
        let t = Instant::now();
        let outputs = tracker.update(&input)?;
        spent += t.elapsed();
        ids.clear();
        ids.extend(outputs.iter().map(|o| o.id));
        ids.sort_unstable();
        if ids.windows(2).any(|w| w[0] == w[1]) {
            bail!("{}: frame {f} reports an id twice", kind.name());
        }
        max_id = max_id.max(ids.last().copied().unwrap_or(0));
        let state = tracker.state_size();
        peak = StateSize {
            tracks: peak.tracks.max(state.tracks),
            lost: peak.lost.max(state.lost),
            samples: peak.samples.max(state.samples),
        };
        if f % args.window == 0 || f == args.frames {
            let w = Window {
                end: f,
                tracker_time: std::mem::take(&mut spent),
                wall: started.elapsed(),
                rss_mb: proc_status_mb("VmRSS"),
                state,
                max_id,
            };
            started = Instant::now();
            let frames = f - windows.last().map_or(0, |w| w.end);
            eprintln!(
                "  {} frame {f}: {:.0} fps (tracker), {:.0} fps (with the simulator), RSS {:.1} \
                 MB, {} tracks ({} lost), {} samples, max id {max_id}",
                kind.name(),
                f64::from(frames) / w.tracker_time.as_secs_f64(),
                f64::from(frames) / w.wall.as_secs_f64(),
                w.rss_mb,
                state.tracks,
                state.lost,
                state.samples
            );
            windows.push(w);
        }
    }
    let mut previous = 0;
    let windows: Vec<Value> = windows
        .iter()
        .map(|w| {
            let frames = f64::from(w.end - previous);
            previous = w.end;
            json!({
                "end_frame": w.end,
                "fps": frames / w.tracker_time.as_secs_f64(),
                "fps_with_simulator": frames / w.wall.as_secs_f64(),
                "rss_mb": w.rss_mb,
                "tracks": w.state.tracks,
                "lost": w.state.lost,
                "samples": w.state.samples,
                "max_id": w.max_id,
            })
        })
        .collect();
    Ok(json!({
        "tracker": kind.name(),
        "objects": args.objects,
        "frames": args.frames,
        "embedding_dim": dim,
        "windows": windows,
        "max_id": max_id,
        "peak_state": {"tracks": peak.tracks, "lost": peak.lost, "samples": peak.samples},
        "peak_rss_mb": proc_status_mb("VmHWM"),
    })
    .to_string())
}

/// A `/proc/self/status` memory line (`VmRSS`, `VmHWM`) in MB, or NaN where there is none.
fn proc_status_mb(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Prints the summary table and the per-window speeds, and writes the JSON.
fn report(args: &BenchSoakArgs, results: &[Value]) -> Result<()> {
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let n = |v: &Value, k: &str| v[k].as_u64().unwrap_or(0).to_string();
    // RSS at the window ending at `frame` (or the last one).
    let rss_at = |r: &Value, frame: u32| {
        let ws = r["windows"].as_array().map_or(&[][..], Vec::as_slice);
        ws.iter()
            .find(|w| w["end_frame"].as_u64() == Some(u64::from(frame)))
            .or(ws.last())
            .map_or(f64::NAN, |w| f(w, "rss_mb"))
    };
    let first = args.window.min(args.frames);
    let rows: Vec<(String, Vec<String>)> = results
        .iter()
        .map(|r| {
            let fps: Vec<f64> = r["windows"]
                .as_array()
                .map(|ws| ws.iter().map(|w| f(w, "fps")).collect())
                .unwrap_or_default();
            let (lo, hi) = fps.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            let ps = &r["peak_state"];
            (
                r["tracker"].as_str().unwrap_or("?").to_string(),
                vec![
                    format!("{:.0}", fps.first().copied().unwrap_or(f64::NAN)),
                    format!("{lo:.0}-{hi:.0}"),
                    format!("{:.0}", fps.last().copied().unwrap_or(f64::NAN)),
                    format!("{:.1}", rss_at(r, first)),
                    format!("{:.1}", rss_at(r, args.frames)),
                    format!("{:.1}", f(r, "peak_rss_mb")),
                    n(r, "max_id"),
                    format!(
                        "{} / {} / {}",
                        n(ps, "tracks"),
                        n(ps, "lost"),
                        n(ps, "samples")
                    ),
                ],
            )
        })
        .collect();
    println!(
        "bench soak: {} frames of {} people (the simulator's crowd, {}-d embeddings for the \
         appearance trackers), CPU, one child process per tracker",
        args.frames, args.objects, args.embedding_dim
    );
    let rss_first = format!("RSS MB @{first}");
    let rss_last = format!("RSS MB @{}", args.frames);
    let header = [
        "fps 1st window",
        "fps min-max",
        "fps last",
        rss_first.as_str(),
        rss_last.as_str(),
        "peak MB",
        "max id",
        "max tracks / lost / samples",
    ];
    print!("{}", table::render("tracker", &header, &rows));
    for r in results {
        let fps: Vec<String> = r["windows"]
            .as_array()
            .map(|ws| ws.iter().map(|w| format!("{:.0}", f(w, "fps"))).collect())
            .unwrap_or_default();
        println!(
            "{} fps per {}-frame window: {}",
            r["tracker"].as_str().unwrap_or("?"),
            args.window,
            fps.join(" ")
        );
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&json!({ "results": results }))?;
        crowdsort::io::write_atomic(path, text.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
