//! `crowdsort bench kernels`: time per call of every compute kernel on the CPU reference and
//! on the Vulkan backend for several sizes, with the GPU's upload and read-back shares,
//! printed as a table (the devices named once above it), written as JSON (atomically) and
//! plotted as one small log-log panel per kernel (SVG). A least-squares fit
//! `t(n) = overhead + n * per_item` over all sizes per kernel and backend ([`crate::fit`])
//! gives the size at which the GPU would catch up with the CPU.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use clap::Args;
use crowdsort::compute::{Backend, CpuBackend, GpuBackend, GpuOptions};
use serde_json::json;

use crate::kernels::{KERNELS, Workload};
use crate::{fit, plot, table};

/// Arguments of `crowdsort bench kernels`.
#[derive(Args, Debug)]
pub struct BenchKernelsArgs {
    /// Comma-separated backends to time: cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "cpu,gpu", value_parser = ["cpu", "gpu"])]
    pub backend: Vec<String>,
    /// Case-insensitive substring of the Vulkan adapter's name.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Comma-separated sizes: tracks (gallery or bank rows for cosine, min_bank and ema).
    #[arg(long, value_delimiter = ',', default_value = "100,1000,10000,100000")]
    pub tracks: Vec<usize>,
    /// Comma-separated kernels (default: all of predict_xyah, predict_xysr, update, gating,
    /// iou, cosine, min_bank, ema).
    #[arg(long, value_delimiter = ',', value_parser = KERNELS)]
    pub kernels: Option<Vec<String>>,
    /// Detections per frame (the columns of every matrix kernel).
    #[arg(long, default_value_t = 100)]
    pub dets: usize,
    /// Embedding length of the appearance kernels.
    #[arg(long, default_value_t = 128)]
    pub dim: usize,
    /// Keep calling each kernel until this many seconds have passed (at least one call
    /// after a warm-up call).
    #[arg(long, default_value_t = 0.3)]
    pub min_time: f64,
    /// Per-call overhead (microseconds) of a hypothetical GPU with negligible per-item cost,
    /// for the printed crossover estimate.
    #[arg(long, default_value_t = 50.0)]
    pub overhead_us: f64,
    /// Write the results here as JSON.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Draw the log-log plot (time per call against size) here as SVG.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
}

/// One measured kernel, backend and size; times in microseconds per call.
#[derive(Debug, Clone)]
pub struct Sample {
    pub kernel: String,
    pub backend: &'static str,
    pub n: usize,
    pub calls: usize,
    pub total_us: f64,
    /// GPU only: upload and read-back shares of `total_us`.
    pub transfers: Option<(f64, f64)>,
}

/// A backend under test; the GPU one is kept concrete to read its transfer times.
enum Under {
    Cpu(CpuBackend),
    Gpu(Box<GpuBackend>),
}

impl Under {
    fn backend(&mut self) -> &mut dyn Backend {
        match self {
            Under::Cpu(c) => c,
            Under::Gpu(g) => g.as_mut(),
        }
    }
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// Warm-up call, then calls until `min_time` seconds have passed.
fn measure(w: &mut Workload, u: &mut Under, min_time: f64) -> Result<(usize, f64, (f64, f64))> {
    w.call(u.backend())?;
    if let Under::Gpu(g) = u {
        g.take_transfer_times();
    }
    let (mut calls, mut busy) = (0usize, Duration::ZERO);
    let started = Instant::now();
    while calls == 0 || started.elapsed().as_secs_f64() < min_time {
        busy += w.call(u.backend())?;
        calls += 1;
    }
    let tr = match u {
        Under::Gpu(g) => {
            let t = g.take_transfer_times();
            (us(t.upload) / calls as f64, us(t.readback) / calls as f64)
        }
        Under::Cpu(_) => (0.0, 0.0),
    };
    Ok((calls, us(busy) / calls as f64, tr))
}

/// Runs `crowdsort bench kernels`.
pub fn run(args: &BenchKernelsArgs) -> Result<()> {
    let kernels: Vec<String> = match &args.kernels {
        Some(k) => k.clone(),
        None => KERNELS.iter().map(|s| s.to_string()).collect(),
    };
    let mut under: Vec<(&'static str, Under)> = Vec::new();
    let mut adapter = None;
    for b in &args.backend {
        if b == "cpu" {
            under.push(("cpu", Under::Cpu(CpuBackend)));
        } else {
            let opts = GpuOptions {
                adapter_name: args.adapter.clone(),
                ..Default::default()
            };
            let g = GpuBackend::new(&opts)?;
            eprintln!("crowdsort: GPU adapter: {}", g.adapter_info().name);
            adapter = Some(g.adapter_info().name.clone());
            under.push(("gpu", Under::Gpu(Box::new(g))));
        }
    }
    let mut samples = Vec::new();
    for kernel in &kernels {
        for &n in &args.tracks {
            for (name, u) in under.iter_mut() {
                let Some(mut w) = Workload::new(kernel, n, args.dets, args.dim) else {
                    bail!("unknown kernel {kernel:?}");
                };
                let (calls, total_us, tr) = measure(&mut w, u, args.min_time)?;
                samples.push(Sample {
                    kernel: kernel.clone(),
                    backend: name,
                    n,
                    calls,
                    total_us,
                    transfers: matches!(u, Under::Gpu(_)).then_some(tr),
                });
            }
        }
    }
    let gpu_label = adapter.clone().unwrap_or_default();
    print_table(&samples, &gpu_label);
    let (fits, notes) = crossovers(&kernels, &samples, &gpu_label, args.overhead_us);
    for n in &notes {
        println!("{n}");
    }
    if let Some(path) = &args.json {
        let doc = json!({
            "adapter": adapter,
            "dets": args.dets,
            "dim": args.dim,
            "results": samples.iter().map(|s| json!({
                "kernel": s.kernel,
                "backend": s.backend,
                "device": if s.backend == "gpu" { gpu_label.as_str() } else { "cpu" },
                "n": s.n,
                "calls": s.calls,
                "us_per_call": s.total_us,
                "upload_us": s.transfers.map(|t| t.0),
                "submit_us": s.transfers.map(|t| (s.total_us - t.0 - t.1).max(0.0)),
                "wait_readback_us": s.transfers.map(|t| t.1),
            })).collect::<Vec<_>>(),
            "fits": fits,
        });
        crowdsort::io::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        crowdsort::io::write_atomic(path, plot::svg(&samples, &gpu_label).as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// The devices, once, then one row per kernel, size and backend.
fn print_table(samples: &[Sample], gpu_label: &str) {
    println!("devices: cpu = the CPU reference (this machine), gpu = {gpu_label}");
    let rows: Vec<(String, Vec<String>)> = samples
        .iter()
        .map(|s| {
            let (up, rb, disp) = match s.transfers {
                Some((u, r)) => (
                    format!("{u:.1}"),
                    format!("{r:.1}"),
                    format!("{:.1}", (s.total_us - u - r).max(0.0)),
                ),
                None => ("-".into(), "-".into(), "-".into()),
            };
            (
                s.kernel.clone(),
                vec![
                    s.n.to_string(),
                    s.backend.to_string(),
                    format!("{:.1}", s.total_us),
                    up,
                    disp,
                    rb,
                    s.calls.to_string(),
                ],
            )
        })
        .collect();
    let header = [
        "n",
        "backend",
        "us/call",
        "upload",
        "submit",
        "wait+read",
        "calls",
    ];
    println!("{}", table::render("kernel", &header, &rows));
}

/// Per-kernel fits, GPU/CPU ratios and the extrapolated crossover, as JSON and as notes.
fn crossovers(
    kernels: &[String],
    samples: &[Sample],
    gpu_label: &str,
    overhead_us: f64,
) -> (Vec<serde_json::Value>, Vec<String>) {
    let mut fits = Vec::new();
    let mut notes = Vec::new();
    if gpu_label.contains("llvmpipe") {
        notes.push(
            "note: the GPU adapter is Mesa lavapipe (llvmpipe), a software rasteriser on these \
             same CPU cores: it is expected to lose at every size; the figures show the \
             per-call overhead and per-item cost a real GPU would have to beat."
                .to_string(),
        );
    }
    for k in kernels {
        let pts = |b: &str| -> Vec<(f64, f64)> {
            samples
                .iter()
                .filter(|s| &s.kernel == k && s.backend == b)
                .map(|s| (s.n as f64, s.total_us))
                .collect()
        };
        let (cpu, gpu) = (pts("cpu"), pts("gpu"));
        let ratios: Vec<String> = gpu
            .iter()
            .zip(&cpu)
            .map(|(g, c)| format!("n={}: {:.2}x", g.0, g.1 / c.1.max(1e-9)))
            .collect();
        let (fc, fg) = (fit::fit(&cpu), fit::fit(&gpu));
        for (b, f) in [("cpu", fc), ("gpu", fg)] {
            if let Some(f) = f {
                fits.push(json!({"kernel": k, "backend": b, "overhead_us": f.overhead,
                    "per_item_us": f.per_item, "rms_relative_residual": f.residual}));
            }
        }
        let (Some(c), Some(g)) = (fc, fg) else {
            if let Some(c) = fc {
                notes.push(format!("{k}: cpu {}", c.describe()));
            }
            continue;
        };
        let (ac, bc, ag, bg) = (c.overhead, c.per_item, g.overhead, g.per_item);
        let measured = if bg < bc {
            let n = ((ag - ac) / (bc - bg)).max(0.0);
            format!("the fitted lines cross at n ~ {n:.0}")
        } else {
            format!(
                "no crossover on this adapter (its per-item cost is {:.1}x the CPU's)",
                bg / bc.max(1e-12)
            )
        };
        let hypothetical = if bc > 0.0 {
            format!(
                "a GPU with {overhead_us:.0} us per call and negligible per-item cost would \
                 match the CPU at n ~ {:.0}",
                ((overhead_us - ac) / bc).max(0.0)
            )
        } else {
            "the CPU's per-item cost is too small to measure".to_string()
        };
        notes.push(format!(
            "{k}: GPU/CPU time {}; cpu {}, gpu {}; {measured}; {hypothetical}",
            ratios.join(", "),
            c.describe(),
            g.describe()
        ));
    }
    (fits, notes)
}
