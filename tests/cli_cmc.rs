//! `crowdsort cmc` end to end: the warps of a shared frame folder written as `ecc.json`, read
//! back by `io::warps`, compared with the reference by `--reference`, and bad input reported.

mod common;

use common::{crowdsort, ok};
use crowdsort::io::warps::read_warps;

#[test]
fn writes_ecc_json_that_matches_the_reference() {
    let Some(seq) = common::shared_path("data/frames/TUD-Campus") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ecc.json");
    let reference = seq.join("reference/ecc.json");
    let stdout = ok(&crowdsort(&[
        "cmc",
        "--source",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--reference",
        reference.to_str().unwrap(),
    ]));
    // "corner difference vs REF over 70 frames: max X px (frame K), mean Y px"
    assert!(stdout.contains("over 70 frames"), "{stdout}");
    let max: f32 = stdout
        .split("max ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no max in {stdout}"));
    assert!(max < 0.005, "{stdout}");
    let warps = read_warps(&out, "TUD-Campus", 71).unwrap();
    assert!(warps[0].is_none() && warps[1..].iter().all(Option::is_some));

    // The phase method from img1/ itself, under another name.
    let out2 = dir.path().join("phase.json");
    let img1 = seq.join("img1");
    ok(&crowdsort(&[
        "cmc",
        "--source",
        img1.to_str().unwrap(),
        "--method",
        "phase",
        "--name",
        "X",
        "--out",
        out2.to_str().unwrap(),
    ]));
    assert_eq!(read_warps(&out2, "X", 71).unwrap().len(), 71);
}

#[test]
fn bad_input_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ecc.json");
    let missing = dir.path().join("nothing-here");
    let o = crowdsort(&[
        "cmc",
        "--source",
        missing.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothing-here"));
    // A frame that is not an image.
    std::fs::write(dir.path().join("000001.jpg"), b"not a jpeg").unwrap();
    let o = crowdsort(&[
        "cmc",
        "--source",
        dir.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("000001.jpg"));
    assert!(!out.exists());
    let o = crowdsort(&[
        "cmc", "--source", ".", "--method", "sift", "--out", "x.json",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("sift"));
}
