//! The README's result tables scored through the CLI path they come from: `crowdsort track
//! ... --eval` writes the 3-decimal MOTChallenge result files, `crowdsort eval --json` scores
//! those files, and every figure of the tables "Parity with the official trackers" and
//! "YOLOv8 presets" must come out as printed (string-equal at the printed precision, counts
//! exact), the official trackers' figures within their rounding, and `track --eval`'s printed
//! COMBINED HOTA must be the same figure. Tracker-only runs on `../shared` (fast).

mod common;

use std::path::{Path, PathBuf};

use common::{crowdsort, ok, shared_path};

/// The official figures' tolerance: the README prints them with 3 (2) decimals, so both sides'
/// rounding is allowed and nothing more (0.0005 + 0.0005 + float slack; 0.005 + 0.0005).
const OFFICIAL3: f64 = 0.0015;
const OFFICIAL2: f64 = 0.006;

/// The appearance inputs of the README's MOT15 reference runs.
const REFERENCE: [&str; 6] = [
    "--det-file",
    "reference/det_yolov8n_int8.txt",
    "--features-file",
    "reference/osnet_x0_25.npy",
    "--warps-file",
    "reference/ecc.json",
];

/// One README row: how `track` is run and what it must score.
struct Row<'a> {
    /// The tracker, and what the README's row names it.
    tracker: &'a str,
    label: &'a str,
    /// TOML given through `--config` (written to a temporary file), if any.
    config: Option<&'a str>,
    /// Arguments after the data arguments (`--post gsi`, `--min-score 0.25`, `--config`).
    extra: &'a [&'a str],
    /// crowdsort's figures as the README prints them: `(field, text)`; ratios compare as
    /// `format!("{:.N}")` with N the printed decimals, counts as integers.
    pins: &'a [(&'a str, &'a str)],
    /// The official tracker's figures from the README's last column: `(field, value, tol)`.
    official: &'a [(&'a str, f64, f64)],
}

/// Runs one row over `data` (`--dets` and `--eval` folder) and returns `eval --json`'s
/// `combined` object and `track --eval`'s stdout.
fn run(
    data: &Path,
    bench: &str,
    seqs: Option<&str>,
    args: &[&str],
    row: &Row,
) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let data = data.to_str().unwrap();
    let mut cmd = vec!["track", "--dets", data, "--tracker", row.tracker];
    cmd.extend(args);
    if let Some(s) = seqs {
        cmd.extend(["--seqs", s]);
    }
    cmd.extend([
        "--benchmark",
        bench,
        "--eval",
        data,
        "--out",
        out.to_str().unwrap(),
    ]);
    let config = dir.path().join("config.toml");
    if let Some(toml) = row.config {
        std::fs::write(&config, toml).unwrap();
        cmd.extend(["--config", config.to_str().unwrap()]);
    }
    cmd.extend(row.extra);
    let printed = ok(&crowdsort(&cmd));
    let json = dir.path().join("eval.json");
    let scored = crowdsort(&[
        "eval",
        "--gt",
        data,
        "--tracker",
        out.to_str().unwrap(),
        "--benchmark",
        bench,
        "--json",
        json.to_str().unwrap(),
    ]);
    ok(&scored);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (v["combined"].clone(), printed)
}

/// The first number of the first `COMBINED` line of `track --eval`'s output: the HOTA
/// table's combined HOTA, as printed.
fn printed_hota(stdout: &str) -> &str {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("COMBINED"))
        .unwrap_or_else(|| panic!("no COMBINED row in {stdout}"));
    line.split_whitespace().nth(1).unwrap()
}

/// Checks one row: every pin at its printed precision, every official figure within its
/// tolerance, and the printed HOTA equal to the JSON's at 3 decimals.
fn check(combined: &serde_json::Value, printed: &str, row: &Row) {
    let what = row.label;
    for &(field, want) in row.pins {
        let v = &combined[field];
        if let Some(n) = v.as_u64() {
            assert_eq!(n.to_string(), want, "{what} {field}: count (exact)");
            continue;
        }
        let got = v
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: no {field} in {combined}"));
        let decimals = want.split('.').nth(1).map_or(0, str::len);
        assert_eq!(
            format!("{got:.decimals$}"),
            want,
            "{what} {field}: {got} must print as the README's {want}"
        );
    }
    for &(field, want, tol) in row.official {
        let got = combined[field].as_f64().unwrap();
        assert!(
            (got - want).abs() <= tol,
            "{what} {field}: {got:.4}, official {want} ± {tol}"
        );
    }
    let hota = combined["HOTA"].as_f64().unwrap();
    assert_eq!(
        printed_hota(printed),
        format!("{hota:.3}"),
        "{what}: printed HOTA"
    );
}

fn frames() -> Option<PathBuf> {
    shared_path("data/frames/TUD-Campus/reference/osnet_x0_25.npy")?;
    shared_path("data/frames")
}

/// The README's MOT17 sequence list for one detector.
fn mot17_seqs(det: &str) -> String {
    ["02", "04", "05", "09", "10", "11", "13"]
        .map(|n| format!("MOT17-{n}-{det}"))
        .join(",")
}

/// README, "Parity with the official trackers", the appearance table: 3 MOT15 sequences
/// combined. crowdsort's figures are 3-decimal pins; the official column (2 decimals) comes
/// from the official code's runs scored with TrackEval (see tests/parity_appearance.rs).
#[test]
fn appearance_table_through_the_cli() {
    let Some(data) = frames() else { return };
    let rows = [
        Row {
            tracker: "strongsort",
            label: "strongsort",
            config: None,
            extra: &[],
            pins: &[("HOTA", "46.376"), ("IDF1", "63.303")],
            official: &[("HOTA", 46.38, OFFICIAL2), ("IDF1", 63.30, OFFICIAL2)],
        },
        Row {
            tracker: "strongsort",
            label: "strongsort --post gsi",
            config: None,
            extra: &["--post", "gsi"],
            pins: &[("HOTA", "50.353"), ("IDF1", "67.485")],
            official: &[("HOTA", 50.35, OFFICIAL2), ("IDF1", 67.49, OFFICIAL2)],
        },
        Row {
            tracker: "bytetrack",
            label: "bytetrack match_thresh = 0.8",
            config: Some("match_thresh = 0.8\n"),
            extra: &[],
            pins: &[("HOTA", "48.123"), ("IDF1", "63.940")],
            official: &[("HOTA", 48.12, OFFICIAL2), ("IDF1", 63.94, OFFICIAL2)],
        },
        Row {
            tracker: "ocsort",
            label: "ocsort det_thresh = 0.5",
            config: Some("det_thresh = 0.5\n"),
            extra: &[],
            pins: &[("HOTA", "42.515"), ("IDF1", "56.237")],
            official: &[("HOTA", 42.51, OFFICIAL2), ("IDF1", 56.24, OFFICIAL2)],
        },
        // No official DeepSORT run on these inputs: pins only.
        Row {
            tracker: "deepsort",
            label: "deepsort",
            config: None,
            extra: &[],
            pins: &[("HOTA", "28.951"), ("IDF1", "36.972")],
            official: &[],
        },
    ];
    for row in &rows {
        let (combined, printed) = run(&data, "MOT15", None, &REFERENCE, row);
        check(&combined, &printed, row);
    }
}

/// README, "Parity with the official trackers", the MOT17 FRCNN table (all 7 train
/// sequences, benchmark MOT17): every column pinned as printed, counts exact; the official
/// HOTA / MOTA / IDF1 (3 decimals) within their rounding. Default ByteTrack builds its
/// lost-track buffer from each sequence's frame rate, which the official evaluation does not
/// (README): its official column is the `frame_rate = 30` row's, so it is checked there only.
#[test]
fn mot17_frcnn_table_through_the_cli() {
    let Some(data) = shared_path("data/MOT17") else {
        return;
    };
    let seqs = mot17_seqs("FRCNN");
    let rows = [
        Row {
            tracker: "sort",
            label: "sort FRCNN",
            config: None,
            extra: &[],
            pins: &[
                ("HOTA", "44.671"),
                ("DetA", "44.230"),
                ("AssA", "45.368"),
                ("MOTA", "48.543"),
                ("IDF1", "50.625"),
                ("IDSW", "693"),
                ("CLR_FP", "1548"),
                ("CLR_FN", "55544"),
            ],
            official: &[
                ("HOTA", 44.671, OFFICIAL3),
                ("MOTA", 48.542, OFFICIAL3),
                ("IDF1", 50.625, OFFICIAL3),
            ],
        },
        Row {
            tracker: "bytetrack",
            label: "bytetrack FRCNN",
            config: None,
            extra: &[],
            pins: &[
                ("HOTA", "47.307"),
                ("DetA", "44.246"),
                ("AssA", "50.813"),
                ("MOTA", "49.502"),
                ("IDF1", "54.992"),
                ("IDSW", "541"),
                ("CLR_FP", "1572"),
                ("CLR_FN", "54595"),
            ],
            official: &[],
        },
        Row {
            tracker: "bytetrack",
            label: "bytetrack frame_rate = 30 FRCNN",
            config: Some("frame_rate = 30\n"),
            extra: &[],
            pins: &[
                ("HOTA", "47.276"),
                ("DetA", "44.243"),
                ("AssA", "50.749"),
                ("MOTA", "49.503"),
                ("IDF1", "54.962"),
                ("IDSW", "541"),
                ("CLR_FP", "1584"),
                ("CLR_FN", "54582"),
            ],
            official: &[
                ("HOTA", 47.275, OFFICIAL3),
                ("MOTA", 49.503, OFFICIAL3),
                ("IDF1", 54.962, OFFICIAL3),
            ],
        },
        Row {
            tracker: "ocsort",
            label: "ocsort FRCNN",
            config: None,
            extra: &[],
            pins: &[
                ("HOTA", "47.020"),
                ("DetA", "43.573"),
                ("AssA", "50.916"),
                ("MOTA", "47.983"),
                ("IDF1", "54.496"),
                ("IDSW", "436"),
                ("CLR_FP", "771"),
                ("CLR_FN", "57206"),
            ],
            official: &[
                ("HOTA", 47.020, OFFICIAL3),
                ("MOTA", 47.983, OFFICIAL3),
                ("IDF1", 54.496, OFFICIAL3),
            ],
        },
    ];
    for row in &rows {
        let (combined, printed) = run(&data, "MOT17", Some(&seqs), &[], row);
        check(&combined, &printed, row);
    }
}

/// README, "Parity with the official trackers", the DPM sentence: HOTA of sort 26.205
/// (official 26.205), bytetrack 28.313, with `frame_rate = 30` 28.365 (official 28.365),
/// ocsort 23.430 (official 23.429).
#[test]
fn mot17_dpm_figures_through_the_cli() {
    let Some(data) = shared_path("data/MOT17") else {
        return;
    };
    let seqs = mot17_seqs("DPM");
    let row = |tracker, label, config, hota, official| Row {
        tracker,
        label,
        config,
        extra: &[],
        pins: hota,
        official,
    };
    let rows = [
        row(
            "sort",
            "sort DPM",
            None,
            &[("HOTA", "26.205")],
            &[("HOTA", 26.205, OFFICIAL3)],
        ),
        row(
            "bytetrack",
            "bytetrack DPM",
            None,
            &[("HOTA", "28.313")],
            &[],
        ),
        row(
            "bytetrack",
            "bytetrack frame_rate = 30 DPM",
            Some("frame_rate = 30\n"),
            &[("HOTA", "28.365")],
            &[("HOTA", 28.365, OFFICIAL3)],
        ),
        row(
            "ocsort",
            "ocsort DPM",
            None,
            &[("HOTA", "23.430")],
            &[("HOTA", 23.429, OFFICIAL3)],
        ),
    ];
    for row in &rows {
        let (combined, printed) = run(&data, "MOT17", Some(&seqs), &[], row);
        check(&combined, &printed, row);
    }
}

/// README, "YOLOv8 presets": HOTA / IDF1 (2 decimals, crowdsort's own figures: pins) with the
/// defaults and with `--config assets/configs/<tracker>_yolov8.toml`, 3 MOT15 sequences
/// combined; the appearance trackers also get the embeddings and warps.
#[test]
fn yolov8_presets_table_through_the_cli() {
    let Some(data) = frames() else { return };
    let table: [(&str, [&str; 2], [&str; 2]); 5] = [
        ("sort", ["37.93", "43.47"], ["41.10", "50.05"]),
        ("bytetrack", ["42.53", "52.40"], ["44.54", "55.64"]),
        ("ocsort", ["41.23", "56.70"], ["43.40", "55.72"]),
        ("deepsort", ["28.95", "36.97"], ["46.24", "59.02"]),
        ("strongsort", ["46.38", "63.30"], ["44.12", "56.35"]),
    ];
    for (tracker, defaults, preset) in table {
        let args: &[&str] = if matches!(tracker, "deepsort" | "strongsort") {
            &REFERENCE
        } else {
            &REFERENCE[..2]
        };
        let config = format!("assets/configs/{tracker}_yolov8.toml");
        let preset_extra: Vec<&str> = if tracker == "sort" {
            vec!["--config", &config, "--min-score", "0.25"]
        } else {
            vec!["--config", &config]
        };
        for (label, pins, extra) in [
            ("defaults", defaults, vec![]),
            ("preset", preset, preset_extra),
        ] {
            let label = format!("{tracker} {label}");
            let pins = [("HOTA", pins[0]), ("IDF1", pins[1])];
            let row = Row {
                tracker,
                label: &label,
                config: None,
                extra: &extra,
                pins: &pins,
                official: &[],
            };
            let (combined, printed) = run(&data, "MOT15", None, args, &row);
            check(&combined, &printed, &row);
        }
    }
}
