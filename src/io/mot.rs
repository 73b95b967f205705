//! MOTChallenge text files: ground truth (`frame,id,x,y,w,h,flag,class,visibility`), public
//! detections (7 columns `frame,-1,x,y,w,h,conf` or the 10-column layout) and tracker results
//! (`frame,id,x,y,w,h,conf,-1,-1,-1`). Values are separated by commas (or whitespace, as
//! TrackEval also accepts); every error names the file and the 1-based line.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

use crate::{Error, Result};

/// One row of a MOTChallenge file. Columns missing from the file are -1 (`class`, `visibility`)
/// or 1 (`conf`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRecord {
    /// 1-based frame number.
    pub frame: u32,
    /// Object id (-1 for detections).
    pub id: i64,
    /// Left edge of the box.
    pub x: f64,
    /// Top edge of the box.
    pub y: f64,
    /// Box width.
    pub w: f64,
    /// Box height.
    pub h: f64,
    /// Column 7: detection score, or the gt "consider" flag (0 = ignore).
    pub conf: f64,
    /// Column 8: gt class (MOT16/17/20), or a world coordinate in MOT15 files.
    pub class: i64,
    /// Column 9: gt visibility ratio.
    pub visibility: f64,
}

impl MotRecord {
    /// The box as `[x, y, w, h]`.
    pub fn tlwh(&self) -> [f64; 4] {
        [self.x, self.y, self.w, self.h]
    }
}

/// Which kind of file is being read: decides the minimum column count and the checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Gt,
    Detections,
    Results,
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        cause: source,
    })
}

/// Parses the numeric fields of one line into `out`; returns the number of fields.
fn split_numbers(line: &str, out: &mut Vec<f64>) -> std::result::Result<(), String> {
    if super::number::parse_csv_line(line, out) {
        return Ok(());
    }
    out.clear();
    let mut push = |col: usize, field: &str| {
        // ASCII trimming first (the common case), Unicode whitespace as TrackEval strips it.
        let v = super::number::parse_f64(field.trim_ascii())
            .or_else(|| super::number::parse_f64(field.trim()))
            .ok_or_else(|| format!("column {}: not a number: {:?}", col + 1, field.trim()))?;
        if !v.is_finite() {
            return Err(format!(
                "column {}: value must be finite, got {}",
                col + 1,
                field.trim()
            ));
        }
        out.push(v);
        Ok(())
    };
    if line.contains(',') {
        for (col, field) in line.split(',').enumerate() {
            push(col, field)?;
        }
    } else {
        for (col, field) in line
            .split([' ', '\t'])
            .filter(|f| !f.is_empty())
            .enumerate()
        {
            push(col, field)?;
        }
    }
    Ok(())
}

/// Files larger than this are parsed in two halves on two threads (one after the other inside
/// a worker of an outer parallel loop, see [`crate::parallel::join`]).
const SPLIT_BYTES: usize = 1 << 20;

fn parse(text: &str, path: &Path, kind: Kind, seq_length: Option<u32>) -> Result<Vec<MotRecord>> {
    // At least 16 bytes per line (`1,1,1,1,1,1,1,...`): never a reallocation, and the pages
    // reserved beyond the rows are never touched.
    let mut rows = Vec::with_capacity(text.len() / 16 + 1);
    match split_at_line(text) {
        // The halves give the same rows and, the first half's first, the same first error as
        // one pass would.
        Some((head, tail, tail_line)) => {
            let (a, b) = crate::parallel::join(
                || parse_lines(head, 0, path, kind, seq_length, &mut rows),
                || {
                    let mut rows = Vec::with_capacity(tail.len() / 16 + 1);
                    parse_lines(tail, tail_line, path, kind, seq_length, &mut rows).map(|()| rows)
                },
            );
            a?;
            let b =
                b.map_err(|_| Error::Invalid(format!("{}: parser panicked", path.display())))?;
            rows.extend(b?);
        }
        None => parse_lines(text, 0, path, kind, seq_length, &mut rows)?,
    }
    if kind != Kind::Detections {
        check_unique_ids(&rows, text, path)?;
    }
    Ok(rows)
}

/// `text` cut after the newline nearest its middle, with the number of lines in the first
/// part; `None` for a text under [`SPLIT_BYTES`].
fn split_at_line(text: &str) -> Option<(&str, &str, usize)> {
    if text.len() < SPLIT_BYTES {
        return None;
    }
    let cut = text.as_bytes()[text.len() / 2..]
        .iter()
        .position(|&b| b == b'\n')?;
    let (head, tail) = text.split_at(text.len() / 2 + cut + 1);
    Some((head, tail, head.lines().count()))
}

/// Parses the lines of `text`, the first of which is line `first_line + 1` of the file, into
/// `rows`.
fn parse_lines(
    text: &str,
    first_line: usize,
    path: &Path,
    kind: Kind,
    seq_length: Option<u32>,
    rows: &mut Vec<MotRecord>,
) -> Result<()> {
    let min_cols = match kind {
        Kind::Gt | Kind::Detections => 7,
        Kind::Results => 6,
    };
    let mut vals = Vec::with_capacity(10);
    for (n, raw) in (first_line..).zip(text.lines()) {
        // ASCII trimming, then Unicode trimming only where a line ends in a non-ASCII byte.
        let ascii = raw.trim_ascii();
        let ends = ascii.as_bytes();
        let line = match (ends.first(), ends.last()) {
            (Some(a), Some(b)) if a.is_ascii() && b.is_ascii() => ascii,
            _ => ascii.trim(),
        };
        if line.is_empty() {
            continue;
        }
        let err = |msg: String| Error::Parse {
            path: path.to_path_buf(),
            line: n + 1,
            msg,
        };
        split_numbers(line, &mut vals).map_err(err)?;
        if vals.len() < min_cols {
            return Err(err(format!(
                "expected at least {min_cols} columns, found {}",
                vals.len()
            )));
        }
        if let Some(c) = vals
            .iter()
            .position(|v| !v.is_finite() || v.abs() > f64::from(f32::MAX))
        {
            return Err(err(format!(
                "column {} is {:e}, not a finite number within f32 range",
                c + 1,
                vals[c]
            )));
        }
        let (frame, id) = (vals[0], vals[1]);
        if frame.fract() != 0.0 || frame < 1.0 || frame > u32::MAX as f64 {
            return Err(err(format!(
                "frame must be a positive integer, got {frame}"
            )));
        }
        if let Some(len) = seq_length
            && frame > len as f64
        {
            return Err(err(format!(
                "frame {frame} is outside the sequence (1..={len})"
            )));
        }
        if id.fract() != 0.0 {
            return Err(err(format!("id must be an integer, got {id}")));
        }
        let (w, h) = (vals[4], vals[5]);
        if kind != Kind::Gt && (w <= 0.0 || h <= 0.0) {
            return Err(err(format!(
                "box width and height must be > 0, got w={w} h={h}"
            )));
        }
        if kind == Kind::Gt && (w < 0.0 || h < 0.0) {
            return Err(err(format!(
                "box width and height must be >= 0, got w={w} h={h}"
            )));
        }
        rows.push(MotRecord {
            frame: frame as u32,
            id: id as i64,
            x: vals[2],
            y: vals[3],
            w,
            h,
            conf: vals.get(6).copied().unwrap_or(1.0),
            class: vals.get(7).map_or(-1, |&c| c as i64),
            visibility: vals.get(8).copied().unwrap_or(-1.0),
        });
    }
    Ok(())
}

/// TrackEval rejects a file in which one id appears twice in the same frame; so do we.
fn check_unique_ids(rows: &[MotRecord], text: &str, path: &Path) -> Result<()> {
    let Some((frame, id)) = repeated_id(rows) else {
        return Ok(());
    };
    report_repeated(rows, text, path, frame, id)
}

/// The smallest frame in which an id repeats, with that id (the smallest one repeated there).
fn repeated_id(rows: &[MotRecord]) -> Option<(u32, i64)> {
    let frames = rows.iter().map(|r| r.frame as usize).max().unwrap_or(0);
    if frames > 4 * rows.len() + 1024 {
        // Few rows spread over many frames (frame numbers up to 2^32 - 1 are allowed): one
        // sort of the rows, no buffer sized by the largest frame number.
        let mut keys: Vec<(u32, i64)> = rows.iter().map(|r| (r.frame, r.id)).collect();
        keys.sort_unstable();
        return keys.windows(2).find(|w| w[0] == w[1]).map(|w| w[0]);
    }
    // Rows bucketed by frame (counting sort), then each frame's ids sorted: linear in the rows
    // but for the small per-frame sorts.
    let mut starts = vec![0usize; frames + 2];
    for r in rows {
        starts[r.frame as usize + 1] += 1;
    }
    for f in 0..=frames {
        starts[f + 1] += starts[f];
    }
    let mut ids = vec![0i64; rows.len()];
    let mut fill = starts.clone();
    for r in rows {
        ids[fill[r.frame as usize]] = r.id;
        fill[r.frame as usize] += 1;
    }
    (0..=frames).find_map(|f| {
        let frame_ids = &mut ids[starts[f]..starts[f + 1]];
        frame_ids.sort_unstable();
        let w = frame_ids.windows(2).find(|w| w[0] == w[1])?;
        Some((f as u32, w[0]))
    })
}

/// The error for id `id` repeated in frame `frame`, naming the line of its second row.
fn report_repeated(rows: &[MotRecord], text: &str, path: &Path, frame: u32, id: i64) -> Result<()> {
    // The first row that repeats an earlier (frame, id), in file order.
    let mut seen = HashSet::new();
    let r = rows
        .iter()
        .find(|r| (r.frame, r.id) == (frame, id) && !seen.insert((r.frame, r.id)))
        .copied()
        .unwrap_or(rows[0]);
    let line = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .filter_map(|(n, l)| {
            let mut v = Vec::new();
            split_numbers(l.trim(), &mut v).ok()?;
            (v[0] as u32 == r.frame && v[1] as i64 == r.id).then_some(n + 1)
        })
        .nth(1)
        .unwrap_or(0);
    Err(Error::Parse {
        path: path.to_path_buf(),
        line,
        msg: format!("id {} appears more than once in frame {}", r.id, r.frame),
    })
}

/// Reads a ground-truth file (`gt/gt.txt`); frames must lie in `1..=seq_length`.
pub fn read_gt(path: &Path, seq_length: u32) -> Result<Vec<MotRecord>> {
    parse_gt(&read_text(path)?, path, seq_length)
}

/// Reads a tracker result file; frames must lie in `1..=seq_length`, boxes must have positive
/// size and no id may repeat within a frame.
pub fn read_results(path: &Path, seq_length: u32) -> Result<Vec<MotRecord>> {
    parse_results(&read_text(path)?, path, seq_length)
}

/// Reads a detection file (7 or 10 columns, rows in any order), keeping the file order.
/// Scores may be any finite number (DPM margins are negative); boxes must have positive size.
pub fn read_detections(path: &Path) -> Result<Vec<MotRecord>> {
    parse_detections(&read_text(path)?, path, None)
}

/// [`read_detections`] for a sequence of `seq_length` frames: a row outside `1..=seq_length`
/// is an error naming the file and line.
pub fn read_detections_in(path: &Path, seq_length: u32) -> Result<Vec<MotRecord>> {
    parse_detections(&read_text(path)?, path, Some(seq_length))
}

/// [`read_gt`] on the text of a file; `path` is used in error messages only.
pub fn parse_gt(text: &str, path: &Path, seq_length: u32) -> Result<Vec<MotRecord>> {
    parse(text, path, Kind::Gt, Some(seq_length))
}

/// [`read_results`] on the text of a file; `path` is used in error messages only.
pub fn parse_results(text: &str, path: &Path, seq_length: u32) -> Result<Vec<MotRecord>> {
    parse(text, path, Kind::Results, Some(seq_length))
}

/// [`read_detections`] (`seq_length` `None`) or [`read_detections_in`] on the text of a
/// file; `path` is used in error messages only.
pub fn parse_detections(
    text: &str,
    path: &Path,
    seq_length: Option<u32>,
) -> Result<Vec<MotRecord>> {
    parse(text, path, Kind::Detections, seq_length)
}

/// Formats tracker results as MOTChallenge text, `frame,id,x,y,w,h,conf,-1,-1,-1`, sorted by
/// frame then id.
pub fn format_results(rows: &[MotRecord]) -> String {
    let mut sorted: Vec<&MotRecord> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.frame, r.id));
    let mut s = String::with_capacity(rows.len() * 48);
    for r in sorted {
        let _ = writeln!(
            s,
            "{},{},{:.3},{:.3},{:.3},{:.3},{:.6},-1,-1,-1",
            r.frame, r.id, r.x, r.y, r.w, r.h, r.conf
        );
    }
    s
}

/// Writes tracker results atomically (temporary file + rename).
pub fn write_results(path: &Path, rows: &[MotRecord]) -> Result<()> {
    super::write_atomic(path, format_results(rows).as_bytes())
}

#[cfg(test)]
mod tests;
