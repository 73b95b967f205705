//! `crowdsort demo`: the built-in showcase, with no files and no models. It simulates a dense
//! crowd (`crowdsort::synth`: a few thousand people, camera shake, appearance embeddings),
//! runs all five trackers on the CPU and, when a Vulkan adapter opens, on the GPU, scores
//! each against the simulated ground truth with the TrackEval-exact metrics, prints a table
//! with the tracker-only speed, and writes the results, the simulated sequence (so that
//! `track --dets` and `eval` can be rerun on it), a bar chart (SVG) and a contact sheet of
//! the crowd with its tracks (PNG).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use crowdsort::compute::{BackendChoice, SharedBackend, open_backend};
use crowdsort::eval::{Benchmark, Metrics};
use crowdsort::io::MotRecord;
use crowdsort::synth::{CameraMotion, SynthConfig, SynthSequence, simulate};
use crowdsort::trackers::{self, TrackerKind};

use crate::{demo_sheet, table};

/// Whether the demo also runs on the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GpuChoice {
    /// When a Vulkan adapter opens.
    Auto,
    /// Always (fails without an adapter).
    On,
    /// Never.
    Off,
}

/// Arguments of `crowdsort demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where results, the simulated sequence, the chart and the contact sheet go.
    #[arg(long, value_name = "OUT_DIR", default_value = "target/demo")]
    pub out: PathBuf,
    /// People in view per frame.
    #[arg(long, default_value_t = 3000)]
    pub objects: usize,
    /// Frames to simulate.
    #[arg(long, default_value_t = 200)]
    pub frames: u32,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also run every tracker on the GPU.
    #[arg(long, value_enum, default_value = "auto")]
    pub gpu: GpuChoice,
    /// Vulkan adapter name (substring) for the GPU runs.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

/// Embedding length of the simulated appearance.
const DEMO_DIM: usize = 64;

/// One tracker's demo result on one backend.
pub struct Row {
    /// `"<tracker>"` on the CPU, `"<tracker> (gpu)"` on the GPU.
    pub name: String,
    metrics: Metrics,
    fps: f64,
}

/// The backends to run on: the CPU, and the GPU as `--gpu` says.
fn backends(args: &DemoArgs) -> Result<Vec<(&'static str, SharedBackend)>> {
    let mut out = vec![("cpu", SharedBackend::cpu())];
    match args.gpu {
        GpuChoice::Off => {}
        GpuChoice::On => out.push((
            "gpu",
            open_backend(BackendChoice::Gpu, args.adapter.as_deref())?,
        )),
        GpuChoice::Auto => match open_backend(BackendChoice::Gpu, args.adapter.as_deref()) {
            Ok(b) => out.push(("gpu", b)),
            Err(e) => eprintln!("crowdsort: no GPU run ({e}); pass --gpu off to silence this"),
        },
    }
    Ok(out)
}

/// Runs `crowdsort demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    let started = Instant::now();
    if args.objects == 0 || args.frames == 0 {
        anyhow::bail!("demo: --objects and --frames must be at least 1");
    }
    let cfg = SynthConfig {
        objects: args.objects,
        frames: args.frames,
        seed: args.seed,
        camera: CameraMotion::Shake,
        embedding_dim: DEMO_DIM,
        ..SynthConfig::default()
    };
    let seq = simulate(&cfg).context("simulating the demo crowd")?;
    let folder = seq.write_mot(&args.out.join("data"))?;
    let dets = seq.detections();
    let backends = backends(args)?;
    let bar = indicatif::ProgressBar::new((backends.len() * TrackerKind::ALL.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    let mut sheet_tracks: Option<Vec<MotRecord>> = None;
    let mut identical = 0;
    let mut cpu_rows: std::collections::HashMap<&str, (Vec<MotRecord>, Metrics)> =
        std::collections::HashMap::new();
    for (label, backend) in &backends {
        eprintln!("crowdsort: compute backend {label}: {}", backend.name());
        for kind in TrackerKind::ALL {
            bar.set_message(format!("{} on {label}", kind.name()));
            let mut t = trackers::build(kind, None, seq.fps, backend)?;
            let t0 = Instant::now();
            let res = trackers::run_sequence(t.as_mut(), &dets)?;
            let fps = f64::from(seq.frames.len() as u32) / t0.elapsed().as_secs_f64();
            let out = args.out.join(label).join(kind.name());
            crowdsort::io::write_results(&out.join(format!("{}.txt", seq.name)), &res)?;
            // A GPU run that gave exactly the CPU's rows has the CPU's metrics.
            let same = cpu_rows.get(kind.name()).filter(|(rows, _)| *rows == res);
            identical += usize::from(same.is_some());
            let metrics = match same {
                Some((_, m)) => *m,
                None => seq.evaluate(&res, Benchmark::Mot17)?,
            };
            if *label == "cpu" {
                cpu_rows.insert(kind.name(), (res.clone(), metrics));
            }
            let name = match *label {
                "cpu" => kind.name().to_string(),
                other => format!("{} ({other})", kind.name()),
            };
            if kind == TrackerKind::StrongSort && *label == "cpu" {
                sheet_tracks = Some(res);
            }
            rows.push(Row { name, metrics, fps });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    print_table(&seq, &rows);
    let devices: Vec<String> = backends
        .iter()
        .map(|(l, b)| format!("{l}: {}", b.name()))
        .collect();
    if backends.len() > 1 {
        println!(
            "GPU runs that wrote exactly the CPU's result rows: {identical} of {} trackers",
            TrackerKind::ALL.len()
        );
    }
    let svg_path = args.out.join("demo.svg");
    crowdsort::io::write_atomic(&svg_path, chart(&rows, &devices.join(", ")).as_bytes())?;
    let sheet_path = args.out.join("demo.png");
    if let Some(tracks) = &sheet_tracks {
        demo_sheet::write(&seq, tracks, &sheet_path)?;
    }
    println!(
        "simulated sequence in {} (track --dets / eval --gt {} read it)",
        folder.display(),
        args.out.join("data").display()
    );
    println!(
        "results in {}/<backend>/<tracker>/, chart {}, contact sheet {} ({:.1} s in all)",
        args.out.display(),
        svg_path.display(),
        sheet_path.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn print_table(seq: &SynthSequence, rows: &[Row]) {
    let cols: Vec<&str> = table::SCORES
        .iter()
        .copied()
        .chain(["FPS (tracker)"])
        .collect();
    let cells: Vec<(String, Vec<String>)> = rows
        .iter()
        .map(|r| (r.name.clone(), table::score_cells(&r.metrics, r.fps)))
        .collect();
    let dets: usize = seq.frames.iter().map(|f| f.det_tlwh.len()).sum();
    println!(
        "crowdsort demo: simulated crowd {} ({}x{}, {} frames, {:.0} people and {:.0} detections a frame, \
         camera shake, {DEMO_DIM}-d embeddings), MOT17 rules\n",
        seq.name,
        seq.width,
        seq.height,
        seq.frames.len(),
        seq.frames.iter().map(|f| f.gt.len()).sum::<usize>() as f64
            / seq.frames.len().max(1) as f64,
        dets as f64 / seq.frames.len().max(1) as f64,
    );
    println!("{}", table::render("tracker", &cols, &cells));
}

/// A grouped bar chart (HOTA, MOTA, IDF1 per tracker) as a standalone SVG.
fn chart(rows: &[Row], devices: &str) -> String {
    let metrics = [
        ("HOTA", "#4e79a7"),
        ("MOTA", "#f28e2b"),
        ("IDF1", "#59a14f"),
    ];
    let (h, left, bottom, top) = (390.0, 50.0, 50.0, 50.0);
    let w = (110.0 * rows.len() as f64 + 70.0).max(640.0);
    let plot_h = h - bottom - top;
    let group_w = (w - left - 20.0) / rows.len() as f64;
    let bar_w = group_w / (metrics.len() as f64 + 1.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{left}\" y=\"22\" font-size=\"15\">crowdsort demo: trackers on the simulated crowd (MOT17 rules)</text>\n\
         <text x=\"{left}\" y=\"36\" fill=\"#555\">{}</text>\n",
        devices.replace('&', "&amp;").replace('<', "&lt;")
    );
    for tick in (0..=100).step_by(20) {
        let y = top + plot_h * (1.0 - tick as f64 / 100.0);
        s.push_str(&format!(
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{tick}</text>\n",
            w - 20.0,
            left - 6.0,
            y + 4.0
        ));
    }
    for (g, r) in rows.iter().enumerate() {
        let x0 = left + g as f64 * group_w + bar_w / 2.0;
        for (i, (name, colour)) in metrics.iter().enumerate() {
            let v = r.metrics.field(name).unwrap_or(f64::NAN).clamp(0.0, 100.0);
            let bh = plot_h * v / 100.0;
            let x = x0 + i as f64 * bar_w;
            s.push_str(&format!(
                "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"{colour}\"><title>{} {name} {v:.2}</title></rect>\n",
                top + plot_h - bh,
                bar_w - 2.0,
                r.name
            ));
        }
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n\
             <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\">{:.0} FPS</text>\n",
            x0 + bar_w * metrics.len() as f64 / 2.0,
            h - bottom + 16.0,
            r.name,
            x0 + bar_w * metrics.len() as f64 / 2.0,
            h - bottom + 31.0,
            r.fps
        ));
    }
    for (i, (name, colour)) in metrics.iter().enumerate() {
        let x = w - 220.0 + i as f64 * 70.0;
        s.push_str(&format!(
            "<rect x=\"{x}\" y=\"30\" width=\"10\" height=\"10\" fill=\"{colour}\"/><text x=\"{}\" y=\"39\">{name}</text>\n",
            x + 14.0
        ));
    }
    s.push_str("</svg>\n");
    s
}
