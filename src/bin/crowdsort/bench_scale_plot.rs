//! The SVG line plots of `crowdsort bench scale` and `bench density`: milliseconds (or bytes
//! moved) per frame, or a metric, against objects per frame on a logarithmic axis, one line
//! per tracker and backend (a line style per backend: CPU solid, GPU dashed, the host-state
//! GPU path dotted), the legend beside the plot area and the devices named once under the
//! title. The vertical axis is logarithmic, or linear over a given range ([`YAxis`]).

use std::fmt::Write;

const W: f64 = 960.0;
const H: f64 = 600.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 220.0;
const TOP: f64 = 60.0;
const BOTTOM: f64 = 60.0;
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
];

/// One line: its label, its line style (0 solid, 1 dashed, 2 dotted) and its `(objects, y)`
/// points.
pub type Series = (String, u8, Vec<(f64, f64)>);

/// The line style of a backend name.
pub fn style(backend: &str) -> u8 {
    match backend {
        "cpu" => 0,
        "gpu" => 1,
        _ => 2,
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The vertical axis of a plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YAxis {
    /// Logarithmic, whole decades around the data.
    Log,
    /// Linear from the first value to the second, with five intervals.
    Linear(f64, f64),
}

/// The SVG document: `title`, the `devices` under it, `y_label` on the vertical axis.
pub fn svg(series: &[Series], title: &str, y_label: &str, devices: &str, axis: YAxis) -> String {
    let log = axis == YAxis::Log;
    let shown = |p: &&(f64, f64)| p.0 > 0.0 && (p.1 > 0.0 || !log);
    let pts = series.iter().flat_map(|s| s.2.iter()).filter(shown);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x.log10());
        x1 = x1.max(x.log10());
        y0 = y0.min(y.log10());
        y1 = y1.max(y.log10());
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let (x0, x1) = (x0.floor(), x1.ceil().max(x0.floor() + 1.0));
    let (y0, y1) = match axis {
        YAxis::Log => (y0.floor(), y1.ceil().max(y0.floor() + 1.0)),
        YAxis::Linear(lo, hi) => (lo, hi),
    };
    let (pw, ph) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
    let sx = |x: f64| LEFT + (x.log10() - x0) / (x1 - x0) * pw;
    let ty = |y: f64| if log { y.log10() } else { y };
    let sy = |y: f64| TOP + ph - (ty(y) - y0) / (y1 - y0) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="13">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="24" text-anchor="middle" font-size="16">{}</text>
<text x="{}" y="44" text-anchor="middle" fill="#555">{}</text>
"##,
        W / 2.0,
        esc(title),
        W / 2.0,
        esc(devices)
    );
    for d in (x0 as i32)..=(x1 as i32) {
        let x = LEFT + (f64::from(d) - x0) / (x1 - x0) * pw;
        let _ = writeln!(
            s,
            r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
            TOP + ph,
            TOP + ph + 18.0,
            fmt_pow(d)
        );
    }
    let ticks: Vec<(f64, String)> = match axis {
        YAxis::Log => ((y0 as i32)..=(y1 as i32))
            .map(|d| (f64::from(d), fmt_pow(d)))
            .collect(),
        YAxis::Linear(lo, hi) => {
            // As many decimals as the step needs (up to 2): 20 -> "40", 0.5 -> "1.5".
            let step = (hi - lo) / 5.0;
            let whole = |x: f64| (x - x.round()).abs() < 1e-9;
            let dec = (0..2).find(|&d| whole(step * 10f64.powi(d))).unwrap_or(2) as usize;
            (0..=5)
                .map(|k| {
                    let v = lo + f64::from(k) * step;
                    (v, format!("{v:.dec$}"))
                })
                .collect()
        }
    };
    for (v, label) in ticks {
        let y = TOP + ph - (v - y0) / (y1 - y0) * ph;
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            LEFT + pw,
            LEFT - 6.0,
            y + 4.0,
            label
        );
    }
    let _ = writeln!(
        s,
        r##"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>
<text x="{}" y="{}" text-anchor="middle">objects per frame</text>
<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>"##,
        LEFT + pw / 2.0,
        H - 16.0,
        TOP + ph / 2.0,
        TOP + ph / 2.0,
        esc(y_label)
    );
    let mut tracker_colour: Vec<String> = Vec::new();
    for (k, (label, line, points)) in series.iter().enumerate() {
        let tracker = label.split(' ').next().unwrap_or("").to_string();
        let ci = tracker_colour
            .iter()
            .position(|t| *t == tracker)
            .unwrap_or_else(|| {
                tracker_colour.push(tracker.clone());
                tracker_colour.len() - 1
            });
        let colour = COLOURS[ci % COLOURS.len()];
        let dash = match line {
            0 => "",
            1 => r#" stroke-dasharray="7 4""#,
            _ => r#" stroke-dasharray="2 3""#,
        };
        let path: Vec<String> = points
            .iter()
            .filter(shown)
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"{dash}/>"#,
            path.join(" ")
        );
        for p in &path {
            let (x, y) = p.split_once(',').unwrap_or(("0", "0"));
            let _ = writeln!(s, r#"<circle cx="{x}" cy="{y}" r="3" fill="{colour}"/>"#);
        }
        let ly = TOP + 14.0 + k as f64 * 20.0;
        let lx = LEFT + pw + 16.0;
        let _ = writeln!(
            s,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
            lx + 28.0,
            lx + 34.0,
            ly + 4.0,
            esc(label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// `10^d` as a short label.
fn fmt_pow(d: i32) -> String {
    match d {
        -3..=6 => {
            let v = 10f64.powi(d);
            if v >= 1.0 {
                let mut t = format!("{}", v as u64);
                let mut k = t.len();
                while k > 3 {
                    k -= 3;
                    t.insert(k, ',');
                }
                t
            } else {
                format!("{v}")
            }
        }
        _ => format!("1e{d}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_keep_the_decimals_their_step_needs() {
        let line = vec![("a".to_string(), 1, vec![(1000.0, 0.5), (10000.0, 2.0)])];
        let halves = svg(&line, "t", "y", "d", YAxis::Linear(0.0, 2.5));
        for label in [">0.0<", ">0.5<", ">1.5<", ">2.5<"] {
            assert!(halves.contains(label), "{label}");
        }
        let tens = svg(&line, "t", "y", "d", YAxis::Linear(0.0, 100.0));
        assert!(tens.contains(">40<") && !tens.contains(">40.0<"));
    }
}
