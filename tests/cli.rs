//! Command-line behaviour: exit statuses, JSON fields, bad input named by field, no panics;
//! for `stride plan` also the outputs of a run that does not converge and the file families kept
//! apart.

use crate::common::stride;
use stride::problem::{model_name, PlanProblem, Problem, PLAN_MODEL};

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

/// A kneed walker's report: the section states by name, McGeer's four numbers, and per-step
/// metrics with the energy bookkeeping of Eqs. 4.1–4.2 (electrical = positive work / 0.528).
#[test]
fn kneed_limit_cycle_json_has_its_states_and_energy_metrics() {
    let (code, out, err) = stride(&["limit-cycle", "problems/prototype.toml", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["model"], "kneed");
    for key in ["theta1", "dtheta1", "dtheta2", "psi"] {
        assert!(v["fixed_point"][key].is_f64(), "fixed_point.{key}");
    }
    assert_eq!(
        v["state"]["stance_minus_swing"].as_array().unwrap().len(),
        2
    );
    let steps = v["metrics"]["steps"].as_array().unwrap();
    assert_eq!(
        steps.len(),
        2,
        "the motor housing makes the return map a stride"
    );
    for s in steps {
        let positive = s["motor_work_j"][1].as_f64().unwrap();
        let electrical = s["motor_electrical_j"].as_f64().unwrap();
        assert!((electrical - positive / (0.88 * 0.60)).abs() < 1e-12);
        assert!((s["solenoid_j"].as_f64().unwrap() - 12.0 * 1.4 * 0.15).abs() < 1e-12);
    }
}

/// The prototype on flat feet: its section states by name (a flat stance foot: no φ1f), the
/// Ch. 3 posture sequence and a flat-foot energy budget per step; the commands that do not
/// support flat feet yet say so and exit 2, and a file mixing both feet is rejected naming the
/// field.
#[test]
fn flat_foot_prototype_reports_its_cycle_and_other_commands_refuse_it() {
    let file = "problems/prototype_flat_foot.toml";
    let (code, out, err) = stride(&["limit-cycle", file, "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["model"], "kneed (flat feet)");
    for key in ["theta1", "phi2f", "dtheta1", "dtheta2", "dphi2f", "psi"] {
        assert!(v["fixed_point"][key].is_f64(), "fixed_point.{key}");
    }
    assert!(v["fixed_point"].get("phi1f").is_none());
    assert_eq!(v["state"]["q"].as_array().unwrap().len(), 8);
    assert!(v["postures"][0].as_str().unwrap().contains("HS"));
    let steps = v["metrics"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 2);
    for s in steps {
        for key in [
            "cot_total",
            "damping_loss_j",
            "scuff_depth_m",
            "impact_loss_j",
        ] {
            assert!(s.get(key).is_some(), "steps[].{key}");
        }
    }
    for command in ["optimise", "calibrate"] {
        let (code, _, err) = stride(&[command, file]);
        assert_eq!(code, 2, "{command}: {err}");
        assert!(err.contains("flat feet"), "{command}: {err}");
    }
    let text = std::fs::read_to_string(file).unwrap();
    assert_rejected(
        "limit-cycle",
        &[],
        &text,
        &[
            (
                "both_feet.toml",
                "hip_mass = 2.25",
                "hip_mass = 2.25\nfoot_radius = 0.05",
                "foot_radius",
            ),
            ("no_ankle.toml", "[ankle]", "[ankle_missing]", "ankle"),
            ("no_phi2f.toml", "phi2f = -0.281", "", "guess.phi2f"),
            (
                "heel_off_no_phi1f.toml",
                "section = \"flat\"",
                "section = \"heel_off\"",
                "guess.phi1f",
            ),
            (
                "massless_foot.toml",
                "mass = 0.1 ",
                "mass = 0.0 ",
                "flat_foot.mass",
            ),
        ],
    );
    let round = std::fs::read_to_string("problems/prototype.toml").unwrap();
    assert_rejected(
        "limit-cycle",
        &[],
        &round,
        &[("no_feet.toml", "foot_radius = 0.05\n", "", "foot_radius")],
    );
}

/// Each `(file, from, to, field)` turns `base` (`from` replaced by `to`) into a problem file
/// that `stride COMMAND FILE ARGS…` must reject with exit status 2, naming `field`, without a
/// panic. File names are unique across tests (the folder is per process).
fn assert_rejected(command: &str, args: &[&str], base: &str, cases: &[(&str, &str, &str, &str)]) {
    for (name, from, to, needle) in cases {
        assert!(base.contains(from), "{name}: `{from}` not in the base file");
        let path = temp_problem(name, &base.replace(from, to));
        let mut all = vec![command, path.to_str().unwrap()];
        all.extend(args);
        let (code, _, err) = stride(&all);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(
            err.contains(needle),
            "{name}: message does not name `{needle}`: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

#[test]
fn bad_problem_files_name_the_field_and_exit_2() {
    let base = reference_text();
    let syntax = "model = \"flat_foot\"\n[actuation\n";
    #[rustfmt::skip]
    let cases = [
        ("unknown.toml", "k_ft = 0.2", "k_ft = 0.2\nstiffness = 3", "stiffness"),
        ("negative.toml", "hip_mass = 1.0", "hip_mass = -1.0", "geometry.hip_mass"),
        ("nan.toml", "k_ft = 0.2", "k_ft = nan", "actuation.k_ft"),
        ("type.toml", "tau_hip = 0.5", "tau_hip = \"half\"", "tau_hip"),
        ("model.toml", "model = \"flat_foot\"", "model = \"hexapod\"", "hexapod"),
        ("syntax.toml", base.as_str(), syntax, "actuation"),
    ];
    assert_rejected("limit-cycle", &[], &base, &cases);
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
            let text = std::fs::read_to_string(&path).unwrap();
            let origin = path.display().to_string();
            let result = match model_name(&text, &origin).unwrap().as_str() {
                PLAN_MODEL => PlanProblem::from_toml(&text, &origin).map(|_| ()),
                _ => Problem::from_toml(&text, &origin).map(|_| ()),
            };
            result.unwrap_or_else(|e| panic!("{origin}: {e}"));
            n += 1;
        }
    }
    assert!(n >= 7, "only {n} problem files found");
}

/// A fresh output folder for one test.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("stride-plan-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn ch2() -> String {
    std::fs::read_to_string("problems/five_link_ch2.toml").unwrap()
}

#[test]
fn bad_plan_files_and_options_name_the_field_and_exit_2() {
    let base = ch2();
    #[rustfmt::skip]
    let cases = [
        ("plan_unknown.toml", "period = 1.5", "period = 1.5\nspeed = 0.2", "speed"),
        ("plan_nan.toml", "hip_height = 0.65", "hip_height = nan", "gait.hip_height"),
        ("plan_odd.toml", "nodes = 40", "nodes = 39", "transcription.nodes"),
        ("plan_negative.toml", "period = 1.5", "period = -1.5", "gait.period"),
        ("plan_scheme.toml", "scheme = \"trap\"", "scheme = \"rk4\"", "rk4"),
        ("plan_reach.toml", "hip_height = 0.65", "hip_height = 0.75", "gait.step_length"),
    ];
    let out = fresh_dir("bad");
    assert_rejected("plan", &["--out", out.to_str().unwrap()], &base, &cases);
    for (args, needle) in [
        (vec!["--nodes", "21"], "--nodes"),
        (vec!["--clearance-profile", "1.5"], "--clearance-profile"),
        (vec!["--max-iterations", "0"], "--max-iterations"),
        (vec!["--scheme", "rk4"], "--scheme"),
    ] {
        let mut all = vec!["plan", "--out", out.to_str().unwrap()];
        all.extend(args);
        let (code, _, err) = stride(&all);
        assert_eq!(code, 2, "{all:?}: {err}");
        assert!(err.contains(needle), "{all:?}: {err}");
    }
    assert!(!out.exists(), "nothing is written for bad input");
}

#[test]
fn plan_and_the_walker_commands_refuse_each_others_files() {
    let (code, _, err) = stride(&["plan", "problems/reference_gait.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("five_link"), "{err}");
    for cmd in ["limit-cycle", "simulate", "sweep", "calibrate", "optimise"] {
        let (code, _, err) = stride(&[cmd, "problems/five_link_ch2.toml"]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(
            err.contains("stride plan problems/five_link_ch2.toml"),
            "{cmd}: {err}"
        );
    }
}

/// Runs `stride plan` (trap N = 20) for two SQP iterations with a JSON summary into a fresh
/// folder `name`: (folder, exit code, stdout, stderr).
fn two_iteration_plan(name: &str) -> (std::path::PathBuf, i32, String, String) {
    let out = fresh_dir(name);
    let (code, stdout, err) = stride(&[
        "plan",
        "--nodes",
        "20",
        "--max-iterations",
        "2",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]);
    (out, code, stdout, err)
}

#[test]
fn unconverged_plan_writes_everything_names_the_worst_rows_and_exits_1() {
    let (out, code, stdout, err) = two_iteration_plan("two");
    assert_eq!(code, 1, "{err}");
    // Start and finish lines, then the failure with status, iterations, violation,
    // stationarity and ten named rows.
    assert!(
        err.contains("plan: ref_T1.5 (trap, N = 20: 525 variables, 526 rows"),
        "{err}"
    );
    assert!(
        err.contains("SQP did not converge: MaxIterations after 2 iterations"),
        "{err}"
    );
    assert!(
        err.contains("constraint violation") && err.contains("stationarity"),
        "{err}"
    );
    let rows: Vec<&str> = err
        .lines()
        .skip_while(|l| !l.contains("most violated rows"))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 10, "{err}");
    for row in rows {
        let fields: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(fields.len(), 2, "row name and violation: {row}");
        assert!(fields[1].parse::<f64>().is_ok_and(|v| v >= 0.0), "{row}");
    }

    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v, file, "stdout is summary.json");
    for key in [
        "status",
        "converged",
        "iterations",
        "objective",
        "cot",
        "froude",
        "max_constraint_violation",
        "stationarity",
        "zmp_range",
        "max_cmp_zmp_ratio",
        "max_friction_ratio",
        "wall_time_s",
        "build_time_s",
        "qp_time_s",
        "nodes",
        "scheme",
        "case",
        "parameters",
        "metrics",
        "reintegration",
        "worst_rows",
        "iteration_log",
        "problem",
        "problem_source",
        "stride_version",
        "generated_by",
    ] {
        assert!(v.get(key).is_some_and(|x| !x.is_null()), "missing {key}");
    }
    assert_eq!(v["status"], "MaxIterations");
    assert_eq!(v["converged"], false);
    assert_eq!(v["iterations"], 2);
    assert_eq!(v["nodes"], 20);
    assert_eq!(v["scheme"], "trap");
    assert_eq!(v["case"], "ref_T1.5");
    assert_eq!(v["iteration_log"].as_array().unwrap().len(), 2);
    assert_eq!(v["worst_rows"].as_array().unwrap().len(), 10);
    assert_eq!(v["parameters"]["intervals"], 20);
    assert_eq!(
        v["problem"]["transcription"]["nodes"], 40,
        "the file as written"
    );
    let froude = v["froude"].as_f64().unwrap();
    assert!((froude - 0.0763).abs() < 1e-4, "{froude}");
    for key in [
        "cot_mech",
        "cot_mech_hipdist",
        "cot_positive_work",
        "int_tau2",
        "froude",
        "froude_leg065",
        "froude_hipdist",
        "zmp_min",
        "zmp_max",
        "zmp_max_excursion",
        "cmp_zmp_ratio_max",
        "friction_ratio_max",
        "min_fz_over_weight",
        "impact_impulse",
        "impact_old_stance_vz",
        "impact_ke_loss_J",
        "touchdown_swing_velocity",
        "joint_positive_work",
        "joint_abs_work",
        "joint_torque_peak",
    ] {
        assert!(!v["metrics"][key].is_null(), "metrics.{key}");
    }
    for key in ["cot_mech", "final_state_deviation", "max_node_deviation"] {
        assert!(!v["reintegration"][key].is_null(), "reintegration.{key}");
    }

    let csv = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 3 + 15 + 9);
    for col in [
        "t", "theta1", "dtheta5", "tau3", "zmp", "cmp", "fz", "hdot", "swing_z", "hip_x",
    ] {
        assert!(header.contains(&col), "column {col}");
    }
    assert_eq!(lines.count(), 21, "one row per node");
    for f in stride::report::plan_figures::FILES {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 1000, "{f} is empty");
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn text_summary_of_a_hermite_simpson_plan_flags_the_midpoints() {
    let out = fresh_dir("hs");
    let (code, stdout, err) = stride(&[
        "plan",
        "problems/five_link_fast.toml",
        "--scheme",
        "hs",
        "--nodes",
        "4",
        "--clearance-profile",
        "0.5",
        "--objective",
        "torque2",
        "--max-iterations",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    for needle in [
        "fast_T1.0",
        "hs N = 4",
        "objective torque2",
        "MaxIterations",
        "cost of transport",
        "Froude",
        "re-integration",
        "stance ankle",
    ] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
    let csv = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    let kinds: Vec<&str> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        kinds,
        ["node", "mid", "node", "mid", "node", "mid", "node", "mid", "node"]
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["parameters"]["clearance_profile"]["fraction"], 0.5);
    assert_eq!(summary["objective_kind"], "torque2");
    let _ = std::fs::remove_dir_all(out);
}

/// `--warm-start` starts the SQP at the `solution` of an earlier summary (the first iterate's
/// objective is the earlier run's final one), and a summary of another size or a file that is
/// not a summary is refused with exit 2 naming the option.
#[test]
fn plan_warm_start_continues_from_a_summary_and_refuses_a_mismatch() {
    let (first, code, _, err) = two_iteration_plan("warm-first");
    assert_eq!(code, 1, "{err}");
    let summary = first.join("summary.json");
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(a["solution"].as_array().unwrap().len(), 525);

    let second = fresh_dir("warm-second");
    let (code, _, err) = stride(&[
        "plan",
        "--nodes",
        "20",
        "--max-iterations",
        "1",
        "--format",
        "json",
        "--warm-start",
        summary.to_str().unwrap(),
        "--out",
        second.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("SQP from the solution in"), "{err}");
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(second.join("summary.json")).unwrap())
            .unwrap();
    let (fa, fb) = (
        a["objective"].as_f64().unwrap(),
        b["iteration_log"][0]["objective"].as_f64().unwrap(),
    );
    assert!((fa - fb).abs() <= 1e-12 * fa.abs(), "{fa} vs {fb}");
    // The guess's objective is far from the second iterate's: the start really moved.
    assert!((a["iteration_log"][0]["objective"].as_f64().unwrap() - fb).abs() > 1e-3);

    for (args, expected) in [
        (
            vec!["--nodes", "40"],
            "has 525 variables, this problem 1025",
        ),
        (vec![], "no `solution` array"),
    ] {
        let file = if args.is_empty() {
            let not_a_summary = second.join("not_a_summary.json");
            std::fs::write(&not_a_summary, "{\"objective\": 0.04}").unwrap();
            not_a_summary
        } else {
            summary.clone()
        };
        let out = fresh_dir("warm-bad");
        let mut all = vec!["plan", "--warm-start", file.to_str().unwrap()];
        all.extend(args);
        all.extend(["--out", out.to_str().unwrap()]);
        let (code, _, err) = stride(&all);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("--warm-start") && err.contains(expected),
            "{err}"
        );
    }
}

#[test]
fn plan_gcipm_writes_the_framework_gait_and_refuses_nlp_options() {
    let out = fresh_dir("gcipm");
    let (code, stdout, err) = stride(&[
        "plan",
        "--method",
        "gcipm",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["method"], "gcipm");
    assert_eq!(json["converged"], true);
    let a = json["profiles"]["zmp"][0].as_f64().unwrap();
    assert!((a - 0.14).abs() < 0.005, "X_zmp slope {a}");
    assert_eq!(json["bvp"]["unknowns"], 5 * 201 + 4);
    for f in [
        "nodes.csv",
        "framework.csv",
        "report.md",
        "summary.json",
        "gcipm_zmp.svg",
        "gcipm_momentum.svg",
        "zmp_cmp.svg",
        "grf.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("framework.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 1 + 201);

    for args in [
        vec!["--scheme", "hs"],
        vec!["--max-iterations", "3"],
        vec!["--from-gcipm"],
        vec!["--nodes", "7"],
    ] {
        let mut all = vec!["plan", "--method", "gcipm"];
        all.extend(&args);
        let (code, _, err) = stride(&all);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(args[0]), "{args:?}: {err}");
    }
    let (code, _, err) = stride(&["plan", "--from-gcipm", "--warm-start", "x.json"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--from-gcipm") && err.contains("--warm-start"),
        "{err}"
    );
}

#[test]
fn plan_gcipm_reports_a_failed_bvp_and_rejects_bad_framework_tables() {
    let text = ch2().replace(
        "pre_impact_velocity = [-0.02, -0.03, -0.01, 0.0, 0.0]",
        "pre_impact_velocity = \"impact_map\"",
    );
    assert!(text.contains("\"impact_map\""));
    let out = fresh_dir("gcipm-map");
    let file = temp_problem("gcipm_map.toml", &text);
    let (code, _, err) = stride(&[
        "plan",
        file.to_str().unwrap(),
        "--method",
        "gcipm",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("BVP did not converge"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");

    for (from, to, field) in [
        (
            "pre_impact_velocity = [-0.02, -0.03, -0.01, 0.0, 0.0]",
            "pre_impact_velocity = \"mapped\"",
            "framework.pre_impact_velocity",
        ),
        (
            "initial_velocity = [0.01, 0.01, 0.05, 0.05, 0.0]",
            "initial_velocity = [0.01, 0.01, 0.05, 0.05, 0.3]",
            "framework.initial_velocity[4]",
        ),
        (
            "initial_velocity = [0.01, 0.01, 0.05, 0.05, 0.0]",
            "initial_velocity = [0.0, 0.01, 0.05, 0.05, 0.0]",
            "framework.initial_velocity[0]",
        ),
    ] {
        let text = ch2().replace(from, to);
        assert!(text.contains(to), "{to}");
        let file = temp_problem("gcipm_bad.toml", &text);
        let (code, _, err) = stride(&["plan", file.to_str().unwrap(), "--method", "gcipm"]);
        assert_eq!(code, 2, "{to}: {err}");
        assert!(err.contains(field), "{to}: {err}");
    }
}

/// The fields of the suite records under `dir` that do not depend on timing, one line each.
fn untimed(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = stride::solver_suite::record::read_all(dir)
        .unwrap()
        .into_iter()
        .map(|r| {
            format!(
                "{} {} {} {:?} {:?}",
                r.problem, r.solver, r.status, r.iterations, r.objective
            )
        })
        .collect();
    v.sort();
    v
}

/// `stride bench-solvers` on the HS subset: two shards merged hold exactly the records of the
/// unsharded run; a second run resumes (computes nothing); the report and both profiles are
/// written; a damaged record is named, not skipped.
#[test]
fn the_solver_suite_shards_merges_and_resumes() {
    let base = fresh_dir("suite");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "bench-solvers",
            "--suite",
            "hs",
            "--solvers",
            "sqp,ipm",
            "--repeat",
            "1",
        ];
        args.extend_from_slice(extra);
        stride(&args)
    };
    let whole = base.join("whole");
    let (code, out, err) = run(&["--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("20 records (20 computed now)"), "{out}");
    for f in [
        "suite.md",
        "suite.json",
        "profile_time.svg",
        "profile_time.png",
    ] {
        assert!(whole.join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(whole.join("suite.md")).unwrap();
    assert!(md.contains("| hs/HS71 |"), "{md}");
    let (code, out, _) = run(&["--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("(0 computed now)"), "{out}");
    let mut shards = Vec::new();
    for k in 1..=2 {
        let dir = base.join(format!("shard{k}"));
        let shard = format!("{k}/2");
        let (code, _, err) = run(&["--shard", &shard, "--out", dir.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        shards.push(dir);
    }
    let merged = base.join("merged");
    let mut args = vec!["--out", merged.to_str().unwrap(), "--merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(untimed(&merged), untimed(&whole));
    assert_eq!(untimed(&whole).len(), 20);
    std::fs::write(shards[0].join("records/sqp/hs__HS1.json"), "{").unwrap();
    let (code, _, err) = run(&["--out", shards[0].to_str().unwrap(), "--report-only"]);
    assert_eq!(code, 1);
    assert!(err.contains("hs__HS1.json"), "{err}");
}

/// Copies the folder `from` (recursively) into `to`.
fn copy_tree(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// The committed suite reports follow from the records beside them: rewritten from a copy of
/// the records (`--report-only`, in a build without ripopt), each `suite.md` equals the
/// committed one except for the line naming the command; and the README's sentence on the
/// second solve slowing the IPM "by about half and IPOPT hardly at all" holds for ref_T1.5 trap
/// N = 40 between the two-job suite and the one-job run.
#[test]
fn the_committed_solver_suite_reports_follow_from_their_records() {
    let base = fresh_dir("suite-committed");
    for (dir, suite, solvers) in [
        ("results/solver_suite", "all", "sqp,ipm,ipopt,ripopt"),
        ("results/solver_suite/one_job", "five-link", "ipm,ipopt"),
    ] {
        let copy = base.join(dir.replace('/', "_"));
        for part in ["records", "cross_starts"] {
            copy_tree(&std::path::Path::new(dir).join(part), &copy.join(part));
        }
        std::fs::copy(format!("{dir}/runs.json"), copy.join("runs.json")).unwrap();
        let (code, _, err) = stride(&[
            "bench-solvers",
            "--suite",
            suite,
            "--solvers",
            solvers,
            "--report-only",
            "--out",
            copy.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let made = std::fs::read_to_string(copy.join("suite.md")).unwrap();
        let committed = std::fs::read_to_string(format!("{dir}/suite.md")).unwrap();
        let body = |t: &str| -> Vec<String> {
            t.lines()
                .filter(|l| !l.starts_with("Made by `"))
                .map(String::from)
                .collect()
        };
        assert_eq!(body(&made), body(&committed), "{dir}/suite.md is stale");
    }
    let cpu = |dir: &str, solver: &str| -> f64 {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(format!("{dir}/suite.json")).unwrap())
                .unwrap();
        v["records"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| {
                r["record"]["problem"] == "five_link/ref_T1.5/trap/40"
                    && r["record"]["solver"] == solver
            })
            .and_then(|r| r["cpu_median_s"].as_f64())
            .unwrap()
    };
    let slow =
        |solver| cpu("results/solver_suite", solver) / cpu("results/solver_suite/one_job", solver);
    assert!((1.3..1.8).contains(&slow("ipm")), "ipm {}", slow("ipm"));
    assert!(
        (0.9..1.15).contains(&slow("ipopt")),
        "ipopt {}",
        slow("ipopt")
    );
}

/// Bad `bench-solvers` and `bench-solve` options exit 2 and name the option.
#[test]
fn bad_solver_suite_options_name_the_option_and_exit_2() {
    let out = fresh_dir("suite-bad");
    let out = out.to_str().unwrap();
    let suite = |extra: &[&str]| {
        let mut a = vec!["bench-solvers", "--suite", "hs", "--out", out];
        a.extend_from_slice(extra);
        stride(&a)
    };
    for (extra, needle) in [
        (&["--repeat", "0"][..], "--repeat"),
        (&["--jobs", "0"][..], "--jobs"),
        (&["--time-limit=-1"][..], "--time-limit"),
        (&["--time-limit", "nan"][..], "--time-limit"),
        (&["--only", "hs/HS999"][..], "--only"),
        (&["--shard", "3/2"][..], "shard"),
        (&["--solvers", "sqp,simplex"][..], "simplex"),
    ] {
        let (code, _, err) = suite(extra);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
    if !cfg!(feature = "ripopt") {
        let (code, _, err) = suite(&["--solvers", "ripopt"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("ripopt"), "{err}");
    }
    let (code, _, err) = stride(&[
        "bench-solve",
        "--problem",
        "hs/HS999",
        "--solver",
        "sqp",
        "--record",
        "/tmp/x.json",
        "--solution",
        "/tmp/y.json",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--problem"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
