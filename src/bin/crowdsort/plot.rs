//! Hand-written SVG log-log plot of `crowdsort bench kernels`: time per call against size,
//! one line per kernel and backend (solid CPU, dashed GPU), decade grid lines, legend.

use crate::bench_kernels::Sample;

const W: f64 = 900.0;
const H: f64 = 560.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 230.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 50.0;
const COLOURS: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Decade range `[floor(log10 min), ceil(log10 max)]` of positive values.
fn decades(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| *x > 0.0 && x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    (a, if b > a { b } else { a + 1.0 })
}

/// The plot as an SVG document (`gpu_label` names the adapter in the legend).
pub fn svg(samples: &[Sample], gpu_label: &str) -> String {
    let (x0, x1) = decades(samples.iter().map(|s| s.n as f64));
    let (y0, y1) = decades(samples.iter().map(|s| s.total_us));
    let px = |n: f64| LEFT + (n.log10() - x0) / (x1 - x0) * (W - LEFT - RIGHT);
    let py = |t: f64| H - BOTTOM - (t.log10() - y0) / (y1 - y0) * (H - TOP - BOTTOM);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" \
         font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" \
         fill=\"white\"/>\n<text x=\"{LEFT}\" y=\"22\" font-size=\"15\">crowdsort kernels: \
         time per call (transfers included)</text>\n"
    );
    for d in (x0 as i32)..=(x1 as i32) {
        let x = px(10f64.powi(d));
        s += &format!(
            "<line x1=\"{x:.1}\" y1=\"{TOP}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">1e{d}</text>\n",
            H - BOTTOM,
            H - BOTTOM + 16.0
        );
    }
    for d in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(d));
        s += &format!(
            "<line x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{d}</text>\n",
            W - RIGHT,
            LEFT - 6.0,
            y + 4.0
        );
    }
    s += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">n (tracks or rows)</text>\n\
         <text x=\"16\" y=\"{:.1}\" transform=\"rotate(-90 16 {:.1})\" \
         text-anchor=\"middle\">microseconds per call</text>\n",
        (LEFT + W - RIGHT) / 2.0,
        H - 12.0,
        H / 2.0,
        H / 2.0
    );
    let mut kernels: Vec<&str> = Vec::new();
    for smp in samples {
        if !kernels.contains(&smp.kernel.as_str()) {
            kernels.push(&smp.kernel);
        }
    }
    let mut legend_y = TOP;
    for (ki, k) in kernels.iter().enumerate() {
        let colour = COLOURS[ki % COLOURS.len()];
        for backend in ["cpu", "gpu"] {
            let pts: Vec<String> = samples
                .iter()
                .filter(|p| p.kernel == *k && p.backend == backend && p.total_us > 0.0)
                .map(|p| format!("{:.1},{:.1}", px(p.n as f64), py(p.total_us)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let dash = if backend == "gpu" {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            };
            let label = if backend == "gpu" { gpu_label } else { "cpu" };
            s += &format!(
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"{dash}/>\n\
                 <line x1=\"{:.1}\" y1=\"{legend_y:.1}\" x2=\"{:.1}\" y2=\"{legend_y:.1}\" \
                 stroke=\"{colour}\" stroke-width=\"2\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\">\
                 {k} ({})</text>\n",
                pts.join(" "),
                W - RIGHT + 10.0,
                W - RIGHT + 40.0,
                W - RIGHT + 46.0,
                legend_y + 4.0,
                escape(label)
            );
            legend_y += 16.0;
        }
    }
    s + "</svg>\n"
}

/// `text` with the XML special characters escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
