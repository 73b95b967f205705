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
