//! Reader for NumPy `.npy` files holding a `float32` little-endian `[N, D]` matrix in C order
//! (format versions 1.0, 2.0 and 3.0 of the NumPy `.npy` specification, `numpy.lib.format`),
//! the layout in which the reference pipeline stores per-detection appearance embeddings
//! (row `i` belongs to line `i` of the detection file). Every error names the file. The
//! writers ([`write_npy_f32`], [`NpyWriter`] for rows streamed in) produce format 1.0.

use std::path::Path;

use super::{SeqInfo, SequenceDetections, read_detections};
use crate::{Error, Result};

const MAGIC: &[u8] = b"\x93NUMPY";

/// A dense row-major `f32` matrix read from a `.npy` file.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyMatrix {
    /// Number of rows (`N`).
    pub rows: usize,
    /// Number of columns (`D`).
    pub cols: usize,
    /// `rows * cols` values, row-major.
    pub data: Vec<f32>,
}

impl NpyMatrix {
    /// Row `i` (`cols` values). Panics when `i >= rows`, like slice indexing.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }
}

fn invalid(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{}: {msg}", path.display()))
}

/// Reads a `float32` (`'<f4'`) two-dimensional C-order `.npy` file.
///
/// Errors (naming the file) on a missing file, a bad magic string or version, a header that
/// cannot be parsed, another dtype, Fortran order, a rank other than 2, and a data section
/// whose size differs from `N * D * 4` bytes.
pub fn read_npy_f32(path: &Path) -> Result<NpyMatrix> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        cause: source,
    })?;
    parse_npy_f32(&bytes, path)
}

/// [`read_npy_f32`] on the bytes of a file; `path` is used in error messages only. The data
/// section's length is checked against the header's shape before anything is allocated.
pub fn parse_npy_f32(bytes: &[u8], path: &Path) -> Result<NpyMatrix> {
    parse_bytes(bytes).map_err(|msg| invalid(path, msg))
}

fn parse_bytes(bytes: &[u8]) -> std::result::Result<NpyMatrix, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not a .npy file (bad magic string)".into());
    }
    let (header_len, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("unsupported .npy format version {v}.{}", bytes[7])),
    };
    let end = start
        .checked_add(header_len)
        .filter(|&e| e <= bytes.len())
        .ok_or("truncated .npy header")?;
    let header = std::str::from_utf8(&bytes[start..end]).map_err(|_| "header is not text")?;
    let descr = dict_value(header, "descr")?;
    if !matches!(descr, "'<f4'" | "\"<f4\"") {
        return Err(format!(
            "expected dtype float32 little-endian ('<f4'), found {descr}"
        ));
    }
    match dict_value(header, "fortran_order")? {
        "False" => {}
        "True" => return Err("Fortran-order arrays are not supported".into()),
        v => return Err(format!("bad fortran_order value {v}")),
    }
    let shape = parse_shape(dict_value(header, "shape")?)?;
    let [rows, cols] = shape[..] else {
        return Err(format!(
            "expected a 2-dimensional [N, D] array, found shape {shape:?}"
        ));
    };
    let data = &bytes[end..];
    let expected = rows
        .checked_mul(cols)
        .and_then(|n| n.checked_mul(4))
        .ok_or("shape is too large")?;
    if data.len() != expected {
        return Err(format!(
            "shape ({rows}, {cols}) needs {expected} data bytes, found {}",
            data.len()
        ));
    }
    let data = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(NpyMatrix { rows, cols, data })
}

/// The raw text of the value stored under `key` in the header's Python dict literal.
fn dict_value<'a>(header: &'a str, key: &str) -> std::result::Result<&'a str, String> {
    let missing = || format!("header has no '{key}' entry");
    let pos = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))
        .ok_or_else(missing)?;
    let rest = header[pos + key.len() + 2..].trim_start();
    let rest = rest.strip_prefix(':').ok_or_else(missing)?.trim_start();
    let len = if rest.starts_with('(') {
        rest.find(')').map(|i| i + 1)
    } else if let Some(q @ ('\'' | '"')) = rest.chars().next() {
        rest[1..].find(q).map(|i| i + 2)
    } else {
        rest.find([',', '}'])
    }
    .ok_or_else(|| format!("header entry '{key}' is not terminated"))?;
    Ok(rest[..len].trim())
}

/// Parses a Python tuple of non-negative integers such as `(959, 512)` or `(3,)`.
fn parse_shape(text: &str) -> std::result::Result<Vec<usize>, String> {
    let inner = text
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| format!("bad shape {text}"))?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| format!("bad shape {text}")))
        .collect()
}

/// Attaches the embedding matrix `emb` to `seq`: row `i` of `emb` belongs to detection row `i`
/// of `seq`, so `seq` must hold every row of the detection file (built without a score
/// filter). Errors when the row counts differ or the matrix has no columns.
pub fn attach_embeddings(seq: &mut SequenceDetections, emb: NpyMatrix) -> Result<()> {
    if emb.rows != seq.tlwh.len() {
        return Err(Error::Invalid(format!(
            "{} embedding rows for {} detections (build the detections without a score filter)",
            emb.rows,
            seq.tlwh.len()
        )));
    }
    if emb.cols == 0 {
        return Err(Error::Invalid("embeddings have zero columns".into()));
    }
    seq.embedding_dim = emb.cols;
    seq.embeddings = Some(emb.data);
    Ok(())
}

/// The detections of sequence `info` from `det_file` (every row, file order) with the
/// embeddings of `embeddings` (row `i` for line `i`) and, when `warps` is given, the camera
/// warps of `info.name` from that `ecc.json` file: the input of DeepSORT and StrongSORT.
pub fn appearance_sequence(
    info: &SeqInfo,
    det_file: &Path,
    embeddings: &Path,
    warps: Option<&Path>,
) -> Result<SequenceDetections> {
    let records = read_detections(det_file)?;
    let mut seq = SequenceDetections::from_records(&records, info.seq_length, None)?;
    attach_embeddings(&mut seq, read_npy_f32(embeddings)?).map_err(|e| {
        Error::Invalid(format!(
            "{} with {}: {e}",
            embeddings.display(),
            det_file.display()
        ))
    })?;
    if let Some(path) = warps {
        seq.warps = Some(super::warps::read_warps(path, &info.name, info.seq_length)?);
    }
    Ok(seq)
}

/// Total length of the header [`NpyWriter`] writes (magic to newline), room for any shape.
const WRITER_HEADER: usize = 128;

fn npy_header(rows: usize, cols: usize) -> Vec<u8> {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    let mut out = MAGIC.to_vec();
    out.extend([1u8, 0]);
    let body_len = WRITER_HEADER - 10;
    out.extend((body_len as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out.resize(WRITER_HEADER - 1, b' ');
    out.push(b'\n');
    out
}

/// Writes `data` (`rows * cols` values, row-major) as a `float32` `[rows, cols]` `.npy` file,
/// atomically. Errors when the length does not match.
pub fn write_npy_f32(path: &Path, rows: usize, cols: usize, data: &[f32]) -> Result<()> {
    if data.len() != rows * cols {
        return Err(invalid(
            path,
            format!("{} values for a {rows}x{cols} matrix", data.len()),
        ));
    }
    let mut w = NpyWriter::create(path, cols)?;
    if !data.is_empty() {
        w.push(data)?;
    }
    w.finish()
}

/// Streams rows into a `float32` `[N, cols]` `.npy` file; `N` is fixed by
/// [`NpyWriter::finish`], which also moves the file into place atomically.
#[derive(Debug)]
pub struct NpyWriter {
    file: super::atomic::AtomicFile,
    cols: usize,
    values: usize,
}

impl NpyWriter {
    /// Starts a file of rows of `cols` values.
    pub fn create(path: &Path, cols: usize) -> Result<NpyWriter> {
        use std::io::Write;
        let mut file = super::atomic::AtomicFile::create(path)?;
        file.write_all(&npy_header(0, cols))
            .map_err(|e| file.error(e))?;
        Ok(NpyWriter {
            file,
            cols,
            values: 0,
        })
    }

    /// Appends rows (`values.len()` must be a multiple of `cols`).
    pub fn push(&mut self, values: &[f32]) -> Result<()> {
        use std::io::Write;
        if self.cols == 0 || !values.len().is_multiple_of(self.cols) {
            return Err(invalid(
                self.file.path(),
                format!(
                    "{} values are not whole rows of {}",
                    values.len(),
                    self.cols
                ),
            ));
        }
        let mut bytes = Vec::with_capacity(values.len() * 4);
        for v in values {
            bytes.extend(v.to_le_bytes());
        }
        self.file
            .write_all(&bytes)
            .map_err(|e| self.file.error(e))?;
        self.values += values.len();
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.values.checked_div(self.cols).unwrap_or(0)
    }

    /// Writes the final shape into the header and moves the file into place.
    pub fn finish(mut self) -> Result<()> {
        use std::io::{Seek, SeekFrom, Write};
        let header = npy_header(self.rows(), self.cols);
        let r = self
            .file
            .seek(SeekFrom::Start(0))
            .and_then(|_| self.file.write_all(&header));
        r.map_err(|e| self.file.error(e))?;
        self.file.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(version: u8, header: &str, data: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend([version, 0]);
        let mut h = header.to_string();
        let fixed = if version == 1 { 10 } else { 12 };
        while !(fixed + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        if version == 1 {
            out.extend((h.len() as u16).to_le_bytes());
        } else {
            out.extend((h.len() as u32).to_le_bytes());
        }
        out.extend(h.as_bytes());
        out.extend(data);
        out
    }

    fn floats(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    const F4: &str = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";

    #[test]
    fn reads_v1_and_v2() {
        let vals = [1.0, 2.0, 3.0, -4.0, 5.5, 6.0];
        for v in [1, 2] {
            let m = parse_bytes(&npy(v, F4, &floats(&vals))).unwrap();
            assert_eq!((m.rows, m.cols), (2, 3));
            assert_eq!(m.row(1), &vals[3..]);
        }
        let empty = "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 512), }";
        assert_eq!(parse_bytes(&npy(1, empty, &[])).unwrap().rows, 0);
    }

    #[test]
    fn rejects_bad_files_with_the_file_name() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (npy(1, &F4.replace("<f4", "<f8"), &[0; 48]), "float32"),
            (
                npy(1, F4, &floats(&[1.0; 5])),
                "needs 24 data bytes, found 20",
            ),
            (
                npy(1, &F4.replace("(2, 3)", "(6,)"), &floats(&[1.0; 6])),
                "2-dimensional",
            ),
            (
                npy(1, &F4.replace("(2, 3)", "(1, 2, 3)"), &floats(&[1.0; 6])),
                "2-dimensional",
            ),
            (
                npy(1, &F4.replace("False", "True"), &floats(&[1.0; 6])),
                "Fortran",
            ),
            (b"hello world".to_vec(), "magic"),
            (npy(1, F4, &[])[..20].to_vec(), "truncated"),
        ];
        for (i, (bytes, want)) in cases.iter().enumerate() {
            let path = dir.path().join(format!("emb{i}.npy"));
            std::fs::write(&path, bytes).unwrap();
            let err = read_npy_f32(&path).unwrap_err().to_string();
            assert!(err.contains(want), "case {i}: {err}");
            assert!(err.contains(&format!("emb{i}.npy")), "case {i}: {err}");
        }
        let err = read_npy_f32(&dir.path().join("missing.npy")).unwrap_err();
        assert!(err.to_string().contains("missing.npy"));
    }

    #[test]
    fn attach_checks_row_count() {
        let mut seq = SequenceDetections {
            tlwh: vec![[0.0; 4]; 2],
            ..Default::default()
        };
        let m = NpyMatrix {
            rows: 3,
            cols: 1,
            data: vec![0.0; 3],
        };
        assert!(attach_embeddings(&mut seq, m).is_err());
        let m = NpyMatrix {
            rows: 2,
            cols: 2,
            data: vec![1.0; 4],
        };
        attach_embeddings(&mut seq, m).unwrap();
        assert_eq!(seq.embedding_dim, 2);
    }

    #[test]
    fn appearance_sequence_joins_the_three_files() {
        let dir = tempfile::tempdir().unwrap();
        let det = dir.path().join("det.txt");
        std::fs::write(&det, "1,-1,1,2,3,4,0.9\n2,-1,5,6,7,8,0.3\n").unwrap();
        let emb = dir.path().join("emb.npy");
        std::fs::write(&emb, npy(1, F4, &floats(&[1.0; 6]))).unwrap();
        let ecc = dir.path().join("ecc.json");
        std::fs::write(&ecc, r#"{"S": {"2": [[1, 0, 3], [0, 1, 0], [0, 0, 1]]}}"#).unwrap();
        let info = SeqInfo {
            name: "S".into(),
            im_dir: "img1".into(),
            frame_rate: 30.0,
            seq_length: 3,
            im_width: 64,
            im_height: 64,
            im_ext: ".jpg".into(),
        };
        let seq = appearance_sequence(&info, &det, &emb, Some(&ecc)).unwrap();
        assert_eq!((seq.frames[1].clone(), seq.embedding_dim), (vec![1], 3));
        assert_eq!(seq.warps.unwrap()[1].unwrap().z_axis.x, 3.0);
        std::fs::write(&det, "1,-1,1,2,3,4,0.9\n").unwrap();
        let err = appearance_sequence(&info, &det, &emb, None).unwrap_err();
        assert!(err.to_string().contains("emb.npy"), "{err}");
    }

    #[test]
    fn writer_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.npy");
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 1.0).collect();
        let mut w = NpyWriter::create(&p, 4).unwrap();
        w.push(&data[..4]).unwrap();
        w.push(&data[4..]).unwrap();
        assert!(w.push(&data[..3]).is_err());
        w.finish().unwrap();
        let m = read_npy_f32(&p).unwrap();
        assert_eq!((m.rows, m.cols), (3, 4));
        assert_eq!(m.data, data);
        write_npy_f32(&p, 2, 2, &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(read_npy_f32(&p).unwrap().row(1), [3.0, 4.0]);
        assert!(write_npy_f32(&p, 2, 2, &[1.0]).is_err());
    }
}
