//! `results/prototype/*.md` and `results/prototype/flat_foot/` (`comparison.md`,
//! `limit_cycle.json` up to its wall time) are what `stride prototype-report` writes today:
//! regenerated into a temporary folder and compared with the committed files (a regression check that
//! the committed reports were regenerated after the last change to the models or the report).

use std::path::PathBuf;
use std::process::Command;

#[test]
#[ignore = "about a minute in release mode; run by .ci/run with --release -- --ignored"]
fn committed_prototype_reports_are_current() {
    let dir = std::env::temp_dir().join(format!("stride-proto-report-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_stride"))
        .args(["prototype-report", "--out"])
        .arg(&dir)
        .output()
        .expect("stride runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let committed = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("results/prototype");
    for name in [
        "validation.md",
        "thesis_arithmetic.md",
        "comparison.md",
        "calibration.md",
    ] {
        let fresh = std::fs::read_to_string(dir.join(name)).expect("regenerated");
        let old = std::fs::read_to_string(committed.join(name)).expect("committed");
        assert_eq!(
            fresh, old,
            "results/prototype/{name} is out of date: run `stride prototype-report`"
        );
    }
    // The prototype on flat feet: its comparison and the limit-cycle data beside it.
    let fresh = std::fs::read_to_string(dir.join("flat_foot/comparison.md")).expect("regenerated");
    let old =
        std::fs::read_to_string(committed.join("flat_foot/comparison.md")).expect("committed");
    assert_eq!(
        fresh, old,
        "results/prototype/flat_foot/comparison.md is out of date: run `stride prototype-report`"
    );
    let json = |path: PathBuf| {
        let text = std::fs::read_to_string(&path).expect("limit_cycle.json");
        let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        // The wall time differs from run to run; everything else must not.
        v.as_object_mut().map(|o| o.remove("wall_time_s"));
        v
    };
    assert_eq!(
        json(dir.join("flat_foot/limit_cycle.json")),
        json(committed.join("flat_foot/limit_cycle.json")),
        "results/prototype/flat_foot/limit_cycle.json is out of date: run `stride prototype-report`"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
