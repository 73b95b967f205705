//! Plain-text tables in the style of TrackEval's printed summaries.

use crowdsort::eval::Value;

/// Formats one value: integers as they are, ratios with three decimals.
pub fn cell(v: Value) -> String {
    match v {
        Value::Int(i) => i.to_string(),
        Value::Float(f) => format!("{f:.3}"),
    }
}

/// The score columns of the demo's and `bench density`'s tables, before the speed column.
pub const SCORES: [&str; 6] = ["HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW"];

/// The cells of [`SCORES`] (ratios in percent at 2 decimals, IDSW as a count) and the
/// frames per second (no decimals).
pub fn score_cells(m: &crowdsort::eval::Metrics, fps: f64) -> Vec<String> {
    let field = |f: &str| m.field(f).unwrap_or(f64::NAN);
    let mut c: Vec<String> = SCORES[..5]
        .iter()
        .map(|f| format!("{:.2}", field(f)))
        .collect();
    c.push(format!("{}", field("IDSW")));
    c.push(format!("{fps:.0}"));
    c
}

/// Renders a table with a header row and one row per `(name, cells)`.
pub fn render(title: &str, header: &[&str], rows: &[(String, Vec<String>)]) -> String {
    let first = rows
        .iter()
        .map(|(n, _)| n.len())
        .chain([title.len()])
        .max()
        .unwrap_or(0);
    let widths: Vec<usize> = header
        .iter()
        .enumerate()
        .map(|(c, h)| {
            rows.iter()
                .map(|(_, cells)| cells.get(c).map_or(0, String::len))
                .chain([h.len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = format!("{title:<first$}");
    for (h, w) in header.iter().zip(&widths) {
        out.push_str(&format!("  {h:>w$}"));
    }
    out.push('\n');
    for (name, cells) in rows {
        out.push_str(&format!("{name:<first$}"));
        for (c, w) in cells.iter().zip(&widths) {
            out.push_str(&format!("  {c:>w$}"));
        }
        out.push('\n');
    }
    out
}
