//! The bodies of the fuzz targets, one function per input class, shared by the cargo-fuzz
//! targets (`fuzz/fuzz_targets/*.rs`, nightly + libFuzzer) and by the stable regression test
//! `tests/fuzz_corpus.rs`, which runs every committed corpus and crash file through them.
//!
//! Each function feeds arbitrary bytes to the library's real parser or decoder. Bad input must
//! come back as an `Err`; a panic, a hang or an unbounded allocation is a bug. Where a value
//! is accepted the harness also asserts what the library promises about it (frames inside the
//! sequence, unique ids, a warp file that round-trips, unit-length embeddings, detections
//! inside the image...).

use std::path::Path;

use crowdsort::appearance::reid::model::{check_embeddings, embedding_dim, normalize_embeddings};
use crowdsort::compute::SharedBackend;
use crowdsort::detect::config::class_names;
use crowdsort::detect::decode::{HeadShape, NmsParams, postprocess};
use crowdsort::detect::letterbox::Letterbox;
use crowdsort::io::{JpegDecoder, images, mot, npy, seqinfo, warps};
use crowdsort::trackers::{self, Detections, FrameInput, TrackerKind};

/// Reads the fuzz input front to back; past its end every read gives zeros.
struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    fn u8(&mut self) -> u8 {
        let (first, rest) = self
            .data
            .split_first()
            .map_or((0, &[][..]), |(f, r)| (*f, r));
        self.data = rest;
        first
    }

    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    /// A tensor dimension: mostly small (-2..=237), sometimes extreme.
    fn dim(&mut self) -> i64 {
        match self.u8() {
            v @ 0..=239 => i64::from(v) - 2,
            240 => i64::MAX,
            241 => i64::MIN,
            242 => 1 << 40,
            243 => (1 << 16) + 4,
            244 => (1 << 16) + 5,
            245 => 8400,
            246 => 84,
            247 => 512,
            248 => u32::MAX as i64,
            v => i64::from(self.u16()) + i64::from(v),
        }
    }

    /// A shape of rank 0..=4.
    fn shape(&mut self) -> Vec<i64> {
        let rank = self.u8() % 5;
        (0..rank).map(|_| self.dim()).collect()
    }

    /// A float: usually a small multiple of a power of two, sometimes a special value.
    fn f32(&mut self) -> f32 {
        const SPECIAL: [f32; 10] = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            -f32::MAX,
            f32::MIN_POSITIVE,
            1e-40,
            -0.0,
            1e20,
            -1e20,
        ];
        match self.u8() {
            m @ 0..=229 => (f32::from(self.u8()) - 128.0) * (f32::from(m) / 32.0),
            230..=239 => f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()]),
            s => SPECIAL[usize::from(s - 240) % SPECIAL.len()],
        }
    }

    /// The rest of the input as text; `None` for invalid UTF-8, which no text reader of ours
    /// parses (they read files with `read_to_string`, which refuses it).
    fn rest_str(&mut self) -> Option<&'a str> {
        std::str::from_utf8(std::mem::take(&mut self.data)).ok()
    }
}

/// A sequence length: small, large, or the largest a `seqinfo.ini` allows.
fn seq_length(b: &mut Bytes) -> u32 {
    match b.u8() {
        0 => 0,
        1 => u32::MAX,
        2 => 1 << 20,
        v => u32::from(v) * 4,
    }
}

/// MOTChallenge gt / result / detection text ([`mot::parse_gt`] and friends).
pub fn mot_lines(data: &[u8]) {
    let mut b = Bytes { data };
    let kind = b.u8() % 4;
    let len = seq_length(&mut b);
    let Some(text) = b.rest_str() else { return };
    let path = Path::new("fuzz/gt.txt");
    let parsed = match kind {
        0 => mot::parse_gt(text, path, len),
        1 => mot::parse_results(text, path, len),
        2 => mot::parse_detections(text, path, Some(len)),
        _ => mot::parse_detections(text, path, None),
    };
    let Ok(rows) = parsed else { return };
    assert!(rows.len() <= text.lines().count());
    for r in &rows {
        assert!(r.frame >= 1 && (kind == 3 || r.frame <= len), "{r:?}");
        assert!(r.tlwh().iter().all(|v| v.is_finite()), "{r:?}");
        let positive = r.w > 0.0 && r.h > 0.0;
        assert!(positive || (kind == 0 && r.w >= 0.0 && r.h >= 0.0), "{r:?}");
    }
    if kind <= 1 {
        let mut keys: Vec<(u32, i64)> = rows.iter().map(|r| (r.frame, r.id)).collect();
        keys.sort_unstable();
        assert!(
            keys.windows(2).all(|w| w[0] != w[1]),
            "repeated id accepted"
        );
    }
}

/// `seqinfo.ini` text ([`seqinfo::parse_seqinfo`]); an accepted file written back parses to
/// the same value.
pub fn seqinfo(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/SEQ/seqinfo.ini");
    let Ok(info) = seqinfo::parse_seqinfo(text, path) else {
        return;
    };
    assert!(info.frame_rate.is_finite() && info.frame_rate >= 0.0);
    let again = format!(
        "[Sequence]\nname={}\nimDir={}\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt={}\n",
        info.name,
        info.im_dir,
        info.frame_rate,
        info.seq_length,
        info.im_width,
        info.im_height,
        info.im_ext
    );
    let back = seqinfo::parse_seqinfo(&again, path);
    assert_eq!(back.as_ref().ok(), Some(&info), "{again:?}: {back:?}");
}

/// A tracker's TOML configuration, as `crowdsort track --tracker T --config FILE` reads it
/// ([`trackers::build`]); an accepted one then runs a few frames.
pub fn tracker_config(data: &[u8]) {
    let mut b = Bytes { data };
    let kind = TrackerKind::ALL[usize::from(b.u8()) % TrackerKind::ALL.len()];
    let fps = [30.0, 0.0, 1e-9, 1e12, f64::NAN][usize::from(b.u8()) % 5];
    let Some(text) = b.rest_str() else { return };
    let Ok(mut tracker) = trackers::build(kind, Some(text), fps, &SharedBackend::cpu()) else {
        return;
    };
    let tlwh = [
        [10.0, 10.0, 20.0, 40.0],
        [12.0, 11.0, 20.0, 40.0],
        [200.0, 5.0, 8.0, 9.0],
    ];
    let scores = [0.9, 0.5, 0.2];
    let dim = 4;
    let emb: Vec<f32> = (0..tlwh.len() * dim)
        .map(|i| if i % (dim + 1) == 0 { 1.0 } else { 0.0 })
        .collect();
    let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for frame in 1..=4 {
        let input = FrameInput {
            frame,
            detections: Detections {
                tlwh: &tlwh,
                scores: &scores,
                embeddings: Some(&emb),
                embedding_dim: dim,
            },
            warp: Some(warps::warp_from_rows(eye)),
        };
        if tracker.update(&input).is_err() {
            return;
        }
    }
}

/// A `.npy` file ([`npy::parse_npy_f32`]).
pub fn npy(data: &[u8]) {
    let Ok(m) = npy::parse_npy_f32(data, Path::new("fuzz/emb.npy")) else {
        return;
    };
    assert_eq!(Some(m.data.len()), m.rows.checked_mul(m.cols));
    assert!(m.data.len() * 4 <= data.len());
}

/// An `ecc.json` file ([`warps::parse_warps_json`]); accepted warps written back with
/// [`warps::warps_json`] read back equal.
pub fn warps_json(data: &[u8]) {
    let mut b = Bytes { data };
    let len = u32::from(b.u8());
    let Some(text) = b.rest_str() else { return };
    let path = Path::new("fuzz/ecc.json");
    let Ok(ws) = warps::parse_warps_json(text, path, "S", len) else {
        return;
    };
    assert_eq!(ws.len(), len as usize);
    let listed: Vec<(u32, warps::Warp)> = (1..)
        .zip(&ws)
        .filter_map(|(k, w)| w.map(|w| (k, w)))
        .collect();
    assert!(listed.iter().all(|(_, w)| w.is_finite()));
    let back = warps::parse_warps_json(&warps::warps_json("S", &listed), path, "S", len);
    assert_eq!(back.ok(), Some(ws));
}

/// JPEG / PNG bytes through both JPEG decoders ([`images::decode_image`]).
pub fn images(data: &[u8]) {
    for jpeg in [JpegDecoder::Libjpeg, JpegDecoder::Image] {
        if let Ok(img) = images::decode_image(data, jpeg) {
            let (w, h) = (img.width() as usize, img.height() as usize);
            assert_eq!(img.as_raw().len(), w * h * 3);
        }
    }
}

/// YOLOv8 head decoding for an arbitrary declared shape, produced shape and values:
/// [`HeadShape::classes_of`], [`class_names`], [`HeadShape::of_output`], then
/// [`postprocess`], whose detections must respect the thresholds and lie in the image.
pub fn yolo_decode(data: &[u8]) {
    let mut b = Bytes { data };
    let declared = b.shape();
    let Ok(classes) = HeadShape::classes_of(&declared, "output0") else {
        return;
    };
    // (Bounded by MAX_CLASSES; the largest counts are only checked, to keep executions fast.)
    if classes <= 1024 {
        let names = class_names(None, classes).expect("names for a valid class count");
        assert_eq!(names.len(), classes);
    }
    let produced = b.shape();
    let Ok(head) = HeadShape::of_output(&produced, classes, "output0") else {
        return;
    };
    // A run's output holds exactly what its shape says; longer ones cannot be built here.
    let skew = usize::from(b.u8().is_multiple_of(8));
    if head.len() > 1 << 14 {
        return;
    }
    let out: Vec<f32> = (0..head.len() + skew).map(|_| b.f32()).collect();
    let (src_w, src_h) = (u32::from(b.u16() % 4000), u32::from(b.u16() % 4000));
    let (dst_w, dst_h) = (u32::from(b.u8() % 33) * 32, u32::from(b.u8() % 33) * 32);
    let params = NmsParams {
        conf: b.f32(),
        iou: b.f32(),
        max_det: usize::from(b.u16() % 400),
    };
    let mask: Option<Vec<bool>> = match b.u8() % 3 {
        0 => None,
        n => Some(
            (0..classes + usize::from(n) - 2)
                .map(|_| b.u8().is_multiple_of(2))
                .collect(),
        ),
    };
    let Ok(lb) = Letterbox::new(src_w, src_h, dst_w, dst_h) else {
        return;
    };
    let Ok(dets) = postprocess(&out, head, &lb, params, mask.as_deref()) else {
        assert!(skew == 1, "a well-formed output was refused");
        return;
    };
    assert!(dets.len() <= params.max_det);
    assert!(dets.windows(2).all(|d| d[0].score >= d[1].score));
    for d in &dets {
        assert!(d.score > params.conf && d.class < classes, "{d:?}");
        assert!(mask.as_ref().is_none_or(|m| m[d.class]), "{d:?}");
        let [x1, y1, x2, y2] = d.xyxy();
        // Clipped to the image (a box with a negative head width keeps x2 < x1, as in
        // Ultralytics; the tracking pipeline drops boxes without positive size).
        let (w, h) = (src_w as f32 * 1.0001, src_h as f32 * 1.0001);
        let inside = |v: f32, max: f32| (0.0..=max).contains(&v);
        assert!(
            inside(x1, w) && inside(x2, w) && inside(y1, h) && inside(y2, h),
            "{d:?}"
        );
    }
}

/// ReID output handling for an arbitrary declared shape, produced shape and values:
/// [`embedding_dim`], [`check_embeddings`], then [`normalize_embeddings`], after which every row has
/// unit length (or was zero).
pub fn reid_output(data: &[u8]) {
    let mut b = Bytes { data };
    let Ok(dim) = embedding_dim(&b.shape(), "output") else {
        return;
    };
    let rows = usize::from(b.u8() % 65);
    let produced = b.shape();
    let count = produced
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(usize::try_from(d).ok()?));
    let Some(count) = count.filter(|&n| n <= 1 << 14) else {
        return;
    };
    let skew = usize::from(b.u8().is_multiple_of(8));
    let mut emb: Vec<f32> = (0..count + skew).map(|_| b.f32()).collect();
    if check_embeddings(&produced, &emb, rows, dim, "output").is_err() {
        return;
    }
    assert_eq!(emb.len(), rows * dim);
    let zero: Vec<bool> = emb
        .chunks_exact(dim)
        .map(|r| r.iter().all(|v| *v == 0.0))
        .collect();
    normalize_embeddings(&mut emb, dim);
    for (r, row) in emb.chunks_exact(dim).enumerate() {
        let n2: f64 = row.iter().map(|v| f64::from(*v) * f64::from(*v)).sum();
        assert!(
            (zero[r] && n2 == 0.0) || (n2 - 1.0).abs() < 1e-3,
            "row {r} has squared norm {n2} after normalisation: {row:?}"
        );
    }
}
