//! `crowdsort demo`: the built-in showcase. Runs all five trackers on the synthetic crowd in
//! `assets/demo` (detections, embeddings and camera warps included), scores each with the
//! TrackEval-exact metrics, prints a comparison table and draws it as an SVG bar chart.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use crowdsort::eval::{Benchmark, Metrics, Split};
use crowdsort::trackers::{self, TrackerKind};

use crate::backend::BackendArgs;
use crate::{eval as eval_cmd, table, track};

/// Arguments of `crowdsort demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Demo data folder (default: the crate's `assets/demo`).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Where results and the chart go.
    #[arg(long, value_name = "OUT_DIR", default_value = "target/demo")]
    pub out: PathBuf,
    /// Compute backend.
    #[command(flatten)]
    pub compute: BackendArgs,
}

fn data_dir(args: &DemoArgs) -> Result<PathBuf> {
    let candidates = match &args.data {
        Some(d) => vec![d.clone()],
        None => vec![
            PathBuf::from("assets/demo"),
            Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo"),
        ],
    };
    for c in candidates {
        if c.join("gt").is_dir() {
            return Ok(c);
        }
    }
    bail!("demo data not found (expected assets/demo/gt; pass --data DIR)")
}

/// One tracker's demo result.
struct Row {
    name: &'static str,
    metrics: Metrics,
    fps: f64,
}

fn field(m: &Metrics, name: &str) -> f64 {
    m.summary()
        .into_iter()
        .find(|(k, _)| *k == name)
        .map_or(f64::NAN, |(_, v)| v.as_f64())
}

/// Runs `crowdsort demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    let data = data_dir(args)?;
    let gt = data.join("gt");
    let det_file = Path::new("det/det.txt");
    let seqs = track::select_sequences(&gt, det_file, None)?;
    let mut loaded = Vec::new();
    for name in &seqs {
        loaded.push(
            track::load_sequence(
                &gt.join(name),
                det_file,
                Some(Path::new("reference/features.npy")),
                Some(Path::new("reference/ecc.json")),
                None,
            )
            .with_context(|| format!("demo sequence {name}"))?,
        );
    }
    let backend = args.compute.open()?;
    let mut rows = Vec::new();
    for kind in TrackerKind::ALL {
        let out = args.out.join(kind.name());
        let started = Instant::now();
        let mut frames = 0usize;
        for (name, (info, seq)) in seqs.iter().zip(&loaded) {
            let mut t = trackers::build(kind, None, info.frame_rate, &backend)?;
            let res = trackers::run_sequence(t.as_mut(), seq)?;
            frames += seq.frames.len();
            crowdsort::io::write_results(&out.join(format!("{name}.txt")), &res)?;
        }
        let fps = frames as f64 / started.elapsed().as_secs_f64();
        let (_, combined) = eval_cmd::score(&gt, &out, &seqs, Benchmark::Mot17, Split::Full, 0)?;
        rows.push(Row {
            name: kind.name(),
            metrics: combined,
            fps,
        });
    }
    let cols = [
        "HOTA",
        "DetA",
        "AssA",
        "MOTA",
        "IDF1",
        "IDSW",
        "fps (incl. writing)",
    ];
    let cells: Vec<(String, Vec<String>)> = rows
        .iter()
        .map(|r| {
            let mut c: Vec<String> = cols[..5]
                .iter()
                .map(|f| format!("{:.2}", field(&r.metrics, f)))
                .collect();
            c.push(format!("{}", field(&r.metrics, "IDSW")));
            c.push(format!("{:.0}", r.fps));
            (r.name.to_string(), c)
        })
        .collect();
    println!(
        "crowdsort demo: {} synthetic sequences from {}, benchmark MOT17 rules\n",
        seqs.len(),
        data.display()
    );
    println!("{}", table::render("tracker", &cols, &cells));
    let svg = chart(&rows);
    let svg_path = args.out.join("demo.svg");
    crowdsort::io::write_atomic(&svg_path, svg.as_bytes())?;
    println!(
        "results in {}/<tracker>/, chart in {}",
        args.out.display(),
        svg_path.display()
    );
    Ok(())
}

/// A grouped bar chart (HOTA, MOTA, IDF1 per tracker) as a standalone SVG.
fn chart(rows: &[Row]) -> String {
    let metrics = [
        ("HOTA", "#4e79a7"),
        ("MOTA", "#f28e2b"),
        ("IDF1", "#59a14f"),
    ];
    let (w, h, left, bottom, top) = (640.0, 360.0, 50.0, 40.0, 40.0);
    let plot_h = h - bottom - top;
    let group_w = (w - left - 20.0) / rows.len() as f64;
    let bar_w = group_w / (metrics.len() as f64 + 1.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{left}\" y=\"22\" font-size=\"15\">crowdsort demo: trackers on the synthetic crowd (MOT17 rules)</text>\n"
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
            let v = field(&r.metrics, name).clamp(0.0, 100.0);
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
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
            x0 + bar_w * metrics.len() as f64 / 2.0,
            h - bottom + 18.0,
            r.name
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
