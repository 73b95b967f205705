//! `crowdsort demo`, the README's main job: runs every tracker on the built-in demo, prints
//! the comparison table and writes the chart.

use std::process::Command;

#[test]
fn demo_prints_every_tracker_and_writes_the_chart() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_crowdsort"))
        .args(["demo", "--out", dir.path().to_str().unwrap()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for t in ["sort", "deepsort", "bytetrack", "ocsort", "strongsort"] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(t))
            .unwrap_or_else(|| panic!("{t}: {stdout}"));
        let hota: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(hota > 30.0 && hota <= 100.0, "{t}: {line}");
        assert!(dir.path().join(t).join("DEMO-01.txt").is_file());
    }
    let svg = std::fs::read_to_string(dir.path().join("demo.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("strongsort") && svg.trim_end().ends_with("</svg>")
    );
}
