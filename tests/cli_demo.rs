//! `crowdsort demo`, the README's main job: simulates a crowd, runs every tracker (on the CPU,
//! and on the GPU when an adapter opens), prints the scores, writes the results, the simulated
//! sequence, the chart and the contact sheet. The printed HOTA must be what `crowdsort eval`
//! computes from the written files, and the GPU runs must write the CPU's rows exactly.

mod common;

use std::process::Command;

fn crowdsort(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_crowdsort"))
        .args(args)
        .output()
        .unwrap()
}

/// The printed HOTA of `tracker` (`name` as the table shows it).
fn printed_hota(stdout: &str, name: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.split_whitespace().next() == Some(name) && !l.contains('('))
        .unwrap_or_else(|| panic!("{name}: {stdout}"));
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn demo_scores_every_tracker_and_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = crowdsort(&[
        "demo",
        "--out",
        out,
        "--objects",
        "300",
        "--frames",
        "60",
        "--gpu",
        "auto",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let seq = "synth-n300-s0";
    for t in ["sort", "deepsort", "bytetrack", "ocsort", "strongsort"] {
        let hota = printed_hota(&stdout, t);
        // A 300-person crowd with shake: every tracker follows most people.
        assert!(hota > 40.0 && hota <= 100.0, "{t}: HOTA {hota}");
        let res = dir.path().join("cpu").join(t).join(format!("{seq}.txt"));
        assert!(res.is_file(), "{}", res.display());
        // The figure printed is the one `eval` computes from the written files (to the 2
        // decimals printed; the files hold 3-decimal boxes).
        let json = dir.path().join(format!("{t}.json"));
        let e = crowdsort(&[
            "eval",
            "--gt",
            &format!("{out}/data"),
            "--tracker",
            dir.path().join("cpu").join(t).to_str().unwrap(),
            "--benchmark",
            "MOT17",
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let evaluated = v["combined"]["HOTA"].as_f64().unwrap();
        assert!(
            (evaluated - hota).abs() <= 0.011,
            "{t}: eval {evaluated} vs printed {hota}"
        );
    }
    // StrongSORT, with appearance and camera-motion compensation, leads SORT on this crowd.
    assert!(printed_hota(&stdout, "strongsort") > printed_hota(&stdout, "sort") + 3.0);
    assert!(dir.path().join(format!("data/{seq}/gt/gt.txt")).is_file());
    let svg = std::fs::read_to_string(dir.path().join("demo.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("strongsort") && svg.trim_end().ends_with("</svg>")
    );
    let png = image::open(dir.path().join("demo.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1920, 2 * (360 + 22)));
    if stdout.contains("GPU runs") {
        assert!(
            stdout.contains("exactly the CPU's result rows: 5 of 5"),
            "{stdout}"
        );
    } else {
        common::skip("no Vulkan adapter: the demo ran on the CPU only");
    }
}

#[test]
fn demo_rejects_bad_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let o = crowdsort(&[
        "demo",
        "--out",
        dir.path().to_str().unwrap(),
        "--objects",
        "0",
        "--gpu",
        "off",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("objects"), "{err}");
}
