//! The report of `crowdsort bench scale`: the table of results, the host-device transfers
//! of the GPU configurations (with the host's waits for the device and the rest of the frame),
//! the least-squares scaling exponent per tracker/backend, the CPU/GPU crossover, the JSON
//! and the plots.

use anyhow::{Result, bail};
use serde_json::{Value, json};

use crate::bench_scale::BenchScaleArgs;
use crate::bench_scale_plot::YAxis;
use crate::{bench_scale_plot, table};

/// Least-squares slope of `ln(ms)` on `ln(objects)` (the JSON's `exponents`) over the sizes of
/// at least 1,000 when there are two or more, else over all sizes; `None` with fewer than two
/// points.
fn exponent(points: &[(f64, f64)]) -> Option<f64> {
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

/// A GPU configuration's host share: its ms per frame outside the waits for the device and
/// the submissions (which on lavapipe can hold the device's work); `None` on the CPU.
fn host_ms(r: &Value) -> Option<f64> {
    let t = &r["transfers_per_frame"];
    Some(r["ms_per_frame"].as_f64()? - t["wait_ms"].as_f64()? - t["submit_ms"].as_f64()?)
}

/// The per-frame host-device traffic of the GPU configurations, when there are any.
fn print_transfers(results: &[Value]) {
    let rows: Vec<(String, Vec<String>)> = results
        .iter()
        .filter(|r| r["transfers_per_frame"].is_object())
        .map(|r| {
            let t = &r["transfers_per_frame"];
            let g = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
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
                    format!("{:.2}", g("submit_ms")),
                    format!("{:.2}", host_ms(r).unwrap_or(f64::NAN)),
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
        "submit ms",
        "host ms",
    ];
    println!(
        "host-device transfers per frame (wait: the host blocked on the device; submit: in \
         submissions; host: the rest of the frame)"
    );
    print!("{}", table::render("tracker", &header, &rows));
}

/// Prints the results table, the transfers of the GPU configurations, the scaling exponents
/// and the CPU/GPU crossovers, and writes the JSON and the plots `args` asks for.
pub fn report(args: &BenchScaleArgs, results: &[Value]) -> Result<()> {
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
        "bench scale ({} stream(s), {}x the default density, tracker only, ms per frame; {})",
        args.streams,
        args.density,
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
    let mut host = Vec::new();
    for t in &args.tracker {
        let ms_of = |b: &str, n: usize| {
            results
                .iter()
                .find(|r| r["tracker"] == t.name() && r["backend"] == b && r["objects"] == n)
                .map(|r| f(r, "ms_per_frame"))
        };
        for b in &args.backend {
            let mine = || {
                results
                    .iter()
                    .filter(|r| r["tracker"] == t.name() && r["backend"] == b.as_str())
            };
            let pts: Vec<(f64, f64)> = mine()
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
            let line = |pts: Vec<(f64, f64)>| {
                let label = format!("{} {b}", t.name());
                (!pts.is_empty()).then(|| (label, bench_scale_plot::style(b), pts))
            };
            let bytes = mine().filter_map(|r| {
                let x = &r["transfers_per_frame"];
                let kib = (x["up_bytes"].as_f64()? + x["down_bytes"].as_f64()?) / 1024.0;
                Some((f(r, "objects"), kib))
            });
            traffic.extend(line(bytes.collect()));
            // Each GPU backend's frame less its device waits, as a fraction of the CPU's frame.
            let share = mine().filter_map(|r| {
                let cpu = ms_of("cpu", usize::try_from(r["objects"].as_u64()?).ok()?)?;
                Some((f(r, "objects"), host_ms(r)? / cpu))
            });
            host.extend(line(share.collect()));
        }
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
    let mut devices = devices.join(", ");
    if args.density != 1.0 {
        devices = format!("{}x the default density; {devices}", args.density);
    }
    let plot = |path: &std::path::Path, series: &[bench_scale_plot::Series], title, y, axis| {
        let svg = bench_scale_plot::svg(series, title, y, &devices, axis);
        crowdsort::io::write_atomic(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
        anyhow::Ok(())
    };
    if let Some(path) = &args.plot {
        let title = "Tracker time per frame against crowd size (log-log)";
        plot(path, &series, title, "ms per frame", YAxis::Log)?;
    }
    if let Some(path) = &args.transfers_plot {
        if traffic.is_empty() {
            bail!("--transfers-plot needs a GPU backend in --backend");
        }
        let title = "Host-device traffic per frame against crowd size (log-log)";
        plot(
            path,
            &traffic,
            title,
            "KiB per frame (up + down)",
            YAxis::Log,
        )?;
    }
    if let Some(path) = &args.host_plot {
        if host.is_empty() {
            bail!("--host-plot needs cpu and a GPU backend in --backend");
        }
        let title =
            "The host's share of a GPU frame (less device waits and submissions) per CPU frame";
        // A top of 2.5, 5 or 10 times a power of ten, so that the grid lines are round
        // (and 1 is one of them up to 5).
        let max = host
            .iter()
            .flat_map(|s| s.2.iter().map(|p| p.1))
            .fold(0.0_f64, f64::max);
        let top = (0..=12)
            .flat_map(|k| [2.5, 5.0, 10.0].map(|t| t * 10f64.powi(k)))
            .find(|&t| t >= max)
            .unwrap_or(max.ceil());
        let y = "host ms / CPU ms (below 1: the GPU path can lead)";
        plot(path, &host, title, y, YAxis::Linear(0.0, top))?;
    }
    Ok(())
}
