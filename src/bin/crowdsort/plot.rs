//! Hand-written SVG plot of `crowdsort bench kernels`: one small log-log panel per kernel (time
//! per call against size), the CPU as a solid line and the GPU as a dashed one, measured sizes
//! marked; the devices are named once, in the title block. Every panel has its own time range
//! and the same size range; all text lies inside the drawing.

use crate::bench_kernels::Sample;

const COLS: usize = 4;
const PANEL_W: f64 = 250.0;
const PANEL_H: f64 = 190.0;
/// Inside a panel: room for the time labels on the left and the size labels below.
const PAD_L: f64 = 58.0;
const PAD_R: f64 = 12.0;
const PAD_T: f64 = 24.0;
const PAD_B: f64 = 30.0;
const MARGIN: f64 = 16.0;
const HEADER: f64 = 62.0;
const CPU: &str = "#1f77b4";
const GPU: &str = "#d62728";

/// Decade range `[floor(log10 min), ceil(log10 max)]` of positive values.
fn decades(v: impl Iterator<Item = f64>) -> (i32, i32) {
    let (lo, hi) = v
        .filter(|x| *x > 0.0 && x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0, 1);
    }
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (a, if b > a { b } else { a + 1 })
}

/// `10^d` items as `1`, `10`, `100`, `1k`, ... `1M`.
fn size_label(d: i32) -> String {
    match d {
        ..=2 => format!("{}", 10f64.powi(d)),
        3..=5 => format!("{}k", 10i64.pow(d as u32 - 3)),
        _ => format!("{}M", 10i64.pow((d - 6).max(0) as u32)),
    }
}

/// `10^d` microseconds as `1 us`, `10 us`, `100 us`, `1 ms`, ... `1 s`, ...
fn time_label(d: i32) -> String {
    let (unit, base) = match d {
        ..=2 => ("us", 0),
        3..=5 => ("ms", 3),
        _ => ("s", 6),
    };
    format!("{} {unit}", 10f64.powi(d - base))
}

/// `text` with the XML special characters escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The plot as an SVG document; `gpu_label` names the GPU adapter.
pub fn svg(samples: &[Sample], gpu_label: &str) -> String {
    let mut kernels: Vec<&str> = Vec::new();
    for smp in samples {
        if !kernels.contains(&smp.kernel.as_str()) {
            kernels.push(&smp.kernel);
        }
    }
    let cols = COLS.min(kernels.len()).max(1);
    let rows = kernels.len().div_ceil(cols).max(1);
    let width = 2.0 * MARGIN + cols as f64 * PANEL_W;
    let height = HEADER + rows as f64 * PANEL_H + MARGIN;
    let has_gpu = samples.iter().any(|s| s.backend == "gpu");
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" \
         viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{MARGIN}\" y=\"22\" font-size=\"15\">crowdsort bench kernels: time per call \
         against size (log-log, transfers included)</text>\n"
    );
    // Legend: the devices, once.
    let y = 44.0;
    s += &format!(
        "<line x1=\"{MARGIN}\" y1=\"{y}\" x2=\"{:.0}\" y2=\"{y}\" stroke=\"{CPU}\" \
         stroke-width=\"2\"/><text x=\"{:.0}\" y=\"{:.0}\">cpu (the reference)</text>\n",
        MARGIN + 30.0,
        MARGIN + 36.0,
        y + 4.0
    );
    if has_gpu {
        let x = MARGIN + 170.0;
        s += &format!(
            "<line x1=\"{x}\" y1=\"{y}\" x2=\"{:.0}\" y2=\"{y}\" stroke=\"{GPU}\" \
             stroke-width=\"2\" stroke-dasharray=\"6 4\"/><text x=\"{:.0}\" y=\"{:.0}\">gpu: \
             {}</text>\n",
            x + 30.0,
            x + 36.0,
            y + 4.0,
            escape(gpu_label)
        );
    }
    let (x0, x1) = decades(samples.iter().map(|p| p.n as f64));
    for (k, kernel) in kernels.iter().enumerate() {
        let ox = MARGIN + (k % cols) as f64 * PANEL_W;
        let oy = HEADER + (k / cols) as f64 * PANEL_H;
        s += &panel(samples, kernel, (ox, oy), (x0, x1));
    }
    s + "</svg>\n"
}

/// One kernel's panel with its top-left corner at `origin`.
fn panel(samples: &[Sample], kernel: &str, (ox, oy): (f64, f64), (x0, x1): (i32, i32)) -> String {
    let mine: Vec<&Sample> = samples.iter().filter(|p| p.kernel == kernel).collect();
    let (y0, y1) = decades(mine.iter().map(|p| p.total_us));
    let (left, right) = (ox + PAD_L, ox + PANEL_W - PAD_R);
    let (top, bottom) = (oy + PAD_T, oy + PANEL_H - PAD_B);
    let px = |n: f64| left + (n.log10() - f64::from(x0)) / f64::from(x1 - x0) * (right - left);
    let py = |t: f64| bottom - (t.log10() - f64::from(y0)) / f64::from(y1 - y0) * (bottom - top);
    let mut s = format!(
        "<text x=\"{left:.1}\" y=\"{:.1}\" font-size=\"13\" font-weight=\"bold\">{}</text>\n\
         <rect x=\"{left:.1}\" y=\"{top:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" \
         stroke=\"#999\"/>\n",
        top - 7.0,
        escape(kernel),
        right - left,
        bottom - top
    );
    for d in x0..=x1 {
        let x = px(10f64.powi(d));
        s += &format!(
            "<line x1=\"{x:.1}\" y1=\"{top:.1}\" x2=\"{x:.1}\" y2=\"{bottom:.1}\" stroke=\"#e4e4e4\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
            bottom + 14.0,
            size_label(d)
        );
    }
    for d in y0..=y1 {
        let y = py(10f64.powi(d));
        s += &format!(
            "<line x1=\"{left:.1}\" y1=\"{y:.1}\" x2=\"{right:.1}\" y2=\"{y:.1}\" stroke=\"#e4e4e4\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
            left - 5.0,
            y + 4.0,
            time_label(d)
        );
    }
    s += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\">n (tracks or rows)</text>\n",
        (left + right) / 2.0,
        bottom + 27.0
    );
    for (backend, colour, dash) in [("cpu", CPU, ""), ("gpu", GPU, " stroke-dasharray=\"6 4\"")] {
        let pts: Vec<(f64, f64)> = mine
            .iter()
            .filter(|p| p.backend == backend && p.total_us > 0.0)
            .map(|p| (px(p.n as f64), py(p.total_us)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let line: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        s += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"{dash}/>\n",
            line.join(" ")
        );
        for (x, y) in pts {
            s += &format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{colour}\"/>\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(kernel: &str, backend: &'static str, n: usize, us: f64) -> Sample {
        Sample {
            kernel: kernel.into(),
            backend,
            n,
            calls: 1,
            total_us: us,
            transfers: None,
        }
    }

    #[test]
    fn one_panel_per_kernel_inside_the_drawing() {
        let mut samples = Vec::new();
        for (i, k) in ["iou", "cosine", "ema", "update", "gating"]
            .iter()
            .enumerate()
        {
            for n in [100, 1000, 100_000] {
                samples.push(sample(k, "cpu", n, (n * (i + 1)) as f64));
                samples.push(sample(k, "gpu", n, 500.0 + n as f64));
            }
        }
        let svg = svg(&samples, "llvmpipe (LLVM 15.0.6, 256 bits) <&>");
        // The adapter appears once, escaped; five panel titles, two lines per panel.
        assert_eq!(svg.matches("llvmpipe").count(), 1);
        assert!(svg.contains("gpu: llvmpipe (LLVM 15.0.6, 256 bits) &lt;&amp;&gt;"));
        assert_eq!(svg.matches("font-weight=\"bold\"").count(), 5);
        assert_eq!(svg.matches("<polyline").count(), 10);
        // 4 columns, 2 rows: every coordinate lies inside the canvas.
        let (w, h) = (
            2.0 * MARGIN + 4.0 * PANEL_W,
            HEADER + 2.0 * PANEL_H + MARGIN,
        );
        assert!(svg.contains(&format!("width=\"{w}\" height=\"{h}\"")));
        for attr in [" x=\"", " x1=\"", " x2=\"", " cx=\""] {
            for v in svg.split(attr).skip(1) {
                let v: f64 = v.split('"').next().unwrap().parse().unwrap();
                assert!((0.0..=w).contains(&v), "{attr}{v}");
            }
        }
        for attr in [" y=\"", " y1=\"", " y2=\"", " cy=\""] {
            for v in svg.split(attr).skip(1) {
                let v: f64 = v.split('"').next().unwrap().parse().unwrap();
                assert!((0.0..=h).contains(&v), "{attr}{v}");
            }
        }
        assert_eq!(
            (size_label(2), size_label(3), size_label(5)),
            ("100".into(), "1k".into(), "100k".into())
        );
        assert_eq!(
            (time_label(1), time_label(3), time_label(7)),
            ("10 us".into(), "1 ms".into(), "10 s".into())
        );
    }
}
