//! Command-line behaviour: exit statuses, JSON fields, bad input named by field, no panics.

mod common;
use common::stride;
use stride::problem::Problem;

fn temp_problem(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("stride-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn reference_text() -> String {
    std::fs::read_to_string("problems/reference_gait.toml").unwrap()
}

#[test]
fn limit_cycle_json_has_the_documented_fields() {
    let (code, out, err) = stride(&["limit-cycle", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "converged",
        "newton_iterations",
        "residual",
        "fixed_point",
        "state",
        "floquet_multipliers",
        "spectral_radius",
        "stable",
        "postures",
        "heel_off",
        "metrics",
        "parameters",
        "wall_time_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in ["theta1", "theta2", "dtheta1"] {
        assert!(v["fixed_point"][key].is_f64());
    }
    for key in [
        "step_length",
        "step_period",
        "froude",
        "w_act",
        "cot",
        "plain",
    ] {
        assert!(v["metrics"].get(key).is_some(), "metrics.{key}");
    }
    assert_eq!(v["state"]["q"].as_array().unwrap().len(), 6);
    assert!(v["parameters"]["actuation"]["k_h"].is_f64());
}

#[test]
fn bad_problem_files_name_the_field_and_exit_2() {
    let base = reference_text();
    let cases = [
        (
            "unknown.toml",
            base.replace("k_ft = 0.2", "k_ft = 0.2\nstiffness = 3"),
            "stiffness",
        ),
        (
            "negative.toml",
            base.replace("hip_mass = 1.0", "hip_mass = -1.0"),
            "geometry.hip_mass",
        ),
        (
            "nan.toml",
            base.replace("k_ft = 0.2", "k_ft = nan"),
            "actuation.k_ft",
        ),
        (
            "type.toml",
            base.replace("tau_hip = 0.5", "tau_hip = \"half\""),
            "tau_hip",
        ),
        (
            "model.toml",
            base.replace("model = \"flat_foot\"", "model = \"hexapod\""),
            "hexapod",
        ),
        (
            "syntax.toml",
            "model = \"flat_foot\"\n[actuation\n".to_string(),
            "actuation",
        ),
    ];
    for (name, text, needle) in cases {
        let path = temp_problem(name, &text);
        let (code, _, err) = stride(&["limit-cycle", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(
            err.contains(needle),
            "{name}: message does not name `{needle}`: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let (code, _, err) = stride(&["limit-cycle", "/nonexistent/problem.toml"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn failed_newton_run_says_why_and_exits_1() {
    // A hip torque far too weak to walk: the first step falls or stalls.
    let text = reference_text().replace("tau_hip = 0.5", "tau_hip = 0.01");
    let path = temp_problem("weak.toml", &text);
    let (code, _, err) = stride(&["limit-cycle", path.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no limit cycle"), "{err}");
    assert!(err.contains("last iterate"), "{err}");
}

#[test]
fn simulate_writes_trajectory_events_and_figures() {
    let dir = std::env::temp_dir().join(format!("stride-sim-{}", std::process::id()));
    let (code, out, err) = stride(&[
        "simulate",
        "problems/reference_gait.toml",
        "--steps",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("simulated 2 of 2 steps"), "{out}");
    for f in [
        "trajectory.csv",
        "events.csv",
        "phase_portrait.svg",
        "stick_figure.svg",
        "vertical_force.svg",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 100, "{f} is empty");
    }
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(events.contains("DIP:L1HO:L2HS"));
}

#[test]
fn bad_command_arguments_exit_2_with_a_reason() {
    let (code, _, err) = stride(&["simulate", "problems/reference_gait.toml", "--steps", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--steps"), "{err}");
    // A sweep needs a [sweep] table; a simplest-walker problem cannot be calibrated.
    let (code, _, err) = stride(&[
        "sweep",
        "problems/reference_gait.toml",
        "--out",
        std::env::temp_dir().to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("[sweep]"), "{err}");
    let (code, _, err) = stride(&["calibrate", "problems/simplest_walker.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("flat_foot"), "{err}");
}

#[test]
fn every_shipped_problem_file_validates() {
    let mut n = 0;
    for entry in std::fs::read_dir("problems").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Problem::load(Some(&path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} problem files found");
}
