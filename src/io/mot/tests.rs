//! Tests of the MOTChallenge text readers and writers.

use super::*;

fn p() -> &'static Path {
    Path::new("t.txt")
}

#[test]
fn reads_seven_and_ten_column_detections() {
    let seven = parse(
        "2,-1,1,2,3,4,0.9\n1,-1,5,6,7,8,1\n",
        p(),
        Kind::Detections,
        None,
    );
    let seven = seven.unwrap();
    assert_eq!(seven.len(), 2);
    assert_eq!(seven[0].frame, 2, "file order is kept");
    assert_eq!(seven[1].class, -1);
    let ten = parse("1,-1,1,2,3,4,-0.5,-1,-1,-1\n", p(), Kind::Detections, None).unwrap();
    assert_eq!(ten[0].conf, -0.5);
}

#[test]
fn gt_columns() {
    let r = parse("3,7,10,20,30,40,0,7,0.25\n", p(), Kind::Gt, Some(5)).unwrap();
    assert_eq!((r[0].frame, r[0].id, r[0].class), (3, 7, 7));
    assert_eq!((r[0].conf, r[0].visibility), (0.0, 0.25));
}

#[test]
fn errors_name_file_and_line() {
    let cases = [
        (
            "1,1,1,2,3,4,1\n1,2,1,2\n",
            Kind::Results,
            "t.txt:2: expected at least 6",
        ),
        (
            "1,1,1,2,3,4,1\n1,2,x,2,3,4,1\n",
            Kind::Results,
            "t.txt:2: column 3: not a number",
        ),
        (
            "1,1,NaN,2,3,4,1\n",
            Kind::Results,
            "t.txt:1: column 3: value must be finite",
        ),
        ("1,1,1,2,0,4,1\n", Kind::Results, "t.txt:1: box width"),
        ("1,1,1,2,-3,4,1\n", Kind::Detections, "t.txt:1: box width"),
        (
            "9,1,1,2,3,4,1\n",
            Kind::Results,
            "t.txt:1: frame 9 is outside",
        ),
        ("0,1,1,2,3,4,1\n", Kind::Results, "t.txt:1: frame must be"),
        (
            "1,1,1,2,3,4,1\n\n1,1,5,5,3,4,1\n",
            Kind::Results,
            "t.txt:3: id 1 appears",
        ),
        (
            "1,1.5,1,2,3,4,1\n",
            Kind::Gt,
            "t.txt:1: id must be an integer",
        ),
    ];
    for (text, kind, want) in cases {
        let e = parse(text, p(), kind, Some(5)).unwrap_err().to_string();
        assert!(e.starts_with(want), "{e:?} should start with {want:?}");
    }
}

#[test]
fn missing_file_names_the_path() {
    let e = read_gt(Path::new("/nonexistent/gt.txt"), 10).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/gt.txt"));
}

#[test]
fn results_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("S.txt");
    let rows = vec![
        MotRecord {
            frame: 2,
            id: 1,
            x: 1.5,
            y: 2.0,
            w: 3.0,
            h: 4.0,
            conf: 0.5,
            class: -1,
            visibility: -1.0,
        },
        MotRecord {
            frame: 1,
            id: 3,
            x: -1.0,
            y: 0.0,
            w: 10.25,
            h: 4.0,
            conf: 1.0,
            class: -1,
            visibility: -1.0,
        },
    ];
    write_results(&path, &rows).unwrap();
    let back = read_results(&path, 2).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0].frame, 1);
    assert_eq!(back[0].w, 10.25);
    assert_eq!(back[1].tlwh(), [1.5, 2.0, 3.0, 4.0]);
}

/// The exact text `write_results` writes: sorted by frame then id, boxes with 3 decimals and
/// the score with 6 (Rust's `{:.N}`: the exact binary value rounded, ties to even), then
/// `-1,-1,-1`. 12.3456 -> 12.346; 2.0625 (exact in binary, a tie) -> 2.062; 0.0625 -> 0.062
/// (tie); 1e6/3 -> 333333.333; -0.0004 -> -0.000 (the sign is kept; readers parse it);
/// 0.123456789 -> 0.123457; 0.0000005 (binary 4.99999e-7) -> 0.000000.
#[test]
fn results_text_is_pinned_rounding_included() {
    let row = |frame, id, x, y, w, h, conf| MotRecord {
        frame,
        id,
        x,
        y,
        w,
        h,
        conf,
        class: -1,
        visibility: -1.0,
    };
    let rows = [
        row(2, 1, 12.3456, 2.0625, 0.0625, 1e6 / 3.0, 0.123_456_789),
        row(1, 7, -0.0004, 0.0, 10.0, 4.5, 1.0),
        row(1, 3, 100.0, 200.0, 50.0, 120.0, 0.000_000_5),
    ];
    let want = "1,3,100.000,200.000,50.000,120.000,0.000000,-1,-1,-1\n\
                1,7,-0.000,0.000,10.000,4.500,1.000000,-1,-1,-1\n\
                2,1,12.346,2.062,0.062,333333.333,0.123457,-1,-1,-1\n";
    assert_eq!(format_results(&rows), want);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("S.txt");
    write_results(&path, &rows).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), want);
    assert_eq!(format_results(&[]), "");
}

#[test]
fn whitespace_separated() {
    let r = parse("1 1 1 2 3 4 1\n", p(), Kind::Results, None).unwrap();
    assert_eq!(r[0].h, 4.0);
}

#[test]
fn large_files_parse_in_halves_like_one_pass() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.txt");
    // About 1.5 MB: parsed in two halves.
    let n = 30_000;
    let mut text: String = (0..n)
        .map(|i| {
            format!(
                "{},{},10.5,20.25,30,40,0.9,-1,-1,-1\n",
                i / 10 + 1,
                i % 10 + 1
            )
        })
        .collect();
    assert!(text.len() > SPLIT_BYTES);
    std::fs::write(&path, &text).unwrap();
    let rows = read_results(&path, 5_000).unwrap();
    assert_eq!(rows.len(), n);
    assert!(
        rows.iter()
            .enumerate()
            .all(|(i, r)| r.frame as usize == i / 10 + 1
                && r.id as usize == i % 10 + 1
                && r.y == 20.25)
    );
    // A bad value and a repeated id in the second half are reported at their own lines.
    let at = |text: &str, line: usize| {
        text.lines()
            .take(line - 1)
            .map(|l| l.len() + 1)
            .sum::<usize>()
    };
    let bad = at(&text, 25_001);
    text.replace_range(bad..bad + 1, "x");
    std::fs::write(&path, &text).unwrap();
    let e = read_results(&path, 5_000).unwrap_err().to_string();
    assert!(e.contains("big.txt:25001: column 1: not a number"), "{e}");
    text.replace_range(bad..bad + 1, "2");
    let dup = at(&text, 29_000);
    text.insert_str(dup, "2,1,1,1,1,1,1,-1,-1,-1\n");
    std::fs::write(&path, &text).unwrap();
    let e = read_results(&path, 5_000).unwrap_err().to_string();
    assert!(e.contains("id 1 appears more than once in frame 2"), "{e}");
    assert!(e.contains("big.txt:29000:"), "{e}");
}
