//! `stride sweep`: agreement with single limit-cycle solves, thread-count independence,
//! resumption after an interruption, and clear errors for bad grids.

use crate::common::stride;
use std::path::{Path, PathBuf};
use stride::problem::Problem;
use stride::studies::limit_cycle::{self, Metrics};
use stride::studies::sweep::{set_parameter, PointResult};

fn dir(name: &str) -> PathBuf {
    crate::common::temp_dir("sweep", name)
}

/// A six-point study: K_ft ∈ {0.19, 0.20, 0.21} × r ∈ {1, 2.5}.
fn small_problem(d: &Path) -> PathBuf {
    crate::common::small_stiffness_ratio(d, "0.19", "0.21", "[1.0, 2.5]")
}

/// A three-point branch in the hip torque τ_hip ∈ {0, 0.45, 0.5} N·m (continuation down from the
/// reference 0.5). At τ_hip = 0 nothing feeds energy in while the ankle dampers and the plastic
/// impacts dissipate on level ground, so no walking cycle can exist there: that point fails.
fn branch_with_failure(d: &Path) -> PathBuf {
    let base = std::fs::read_to_string("problems/stiffness_ratio.toml").unwrap();
    let head = &base[..base
        .find("[sweep]")
        .expect("stiffness_ratio.toml has a [sweep] table")];
    let text = format!(
        "{head}[sweep]\ncontinuation = \"actuation.tau_hip\"\n\n[[sweep.axes]]\n\
         parameter = \"actuation.tau_hip\"\nvalues = [0.0, 0.45, 0.5]\n"
    );
    let path = d.join("failing.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn points(d: &Path) -> Vec<PointResult> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("points.json")).unwrap()).unwrap();
    serde_json::from_value(v["points"].clone()).unwrap()
}

/// `points.csv` without its first line (which names the output folder).
fn csv_body(d: &Path) -> String {
    let text = std::fs::read_to_string(d.join("points.csv")).unwrap();
    text.lines().skip(1).collect::<Vec<_>>().join("\n")
}

#[test]
fn small_grid_matches_single_limit_cycles_and_threads_do_not_matter() {
    let d1 = dir("t1");
    let d2 = dir("t2");
    let problem = small_problem(&d1);
    for (d, threads) in [(&d1, "1"), (&d2, "2")] {
        let (code, _, err) = stride(&[
            "sweep",
            problem.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--threads",
            threads,
        ]);
        assert_eq!(code, 0, "{err}");
    }
    assert_eq!(csv_body(&d1), csv_body(&d2));
    assert_eq!(points(&d1), points(&d2));
    let pts = points(&d1);
    assert_eq!(pts.len(), 6);
    let Problem::FlatFoot(base) = Problem::load(Some(&problem)).unwrap() else {
        panic!("flat-foot problem expected")
    };
    for p in &pts {
        assert!(p.converged, "{:?}: {}", p.parameters, p.status);
        let mut q = (*base).clone();
        for (k, v) in &p.parameters {
            set_parameter(&mut q.spec, k, *v).unwrap();
        }
        // The full engine from the thesis's guess finds the same cycle and metrics.
        let r = limit_cycle::flat_foot(
            &q.spec,
            [
                q.spec.guess.theta1,
                q.spec.guess.theta2,
                q.spec.guess.dtheta1,
            ],
        );
        assert!(r.converged, "{}", r.status);
        for (i, name) in ["theta1", "theta2", "dtheta1"].iter().enumerate() {
            assert!(
                (r.fixed_point.get(name).unwrap() - p.fixed_point[i]).abs() < 1e-8,
                "{name} at {:?}",
                p.parameters
            );
        }
        assert!((r.spectral_radius - p.spectral_radius).abs() < 1e-6);
        assert_eq!(r.postures, p.postures);
        let (Some(Metrics::FlatFoot(a)), Some(b)) = (&r.metrics, &p.metrics) else {
            panic!("metrics missing")
        };
        assert!((a.cot - b.cot).abs() < 1e-9 && (a.froude - b.froude).abs() < 1e-9);
    }
    for f in [
        "step_length.svg",
        "step_period.svg",
        "froude.svg",
        "w_act.svg",
        "cot.svg",
        "comparison.md",
    ] {
        assert!(d1.join(f).exists(), "{f} missing");
    }
}

#[test]
fn resuming_an_interrupted_run_gives_the_same_files() {
    let full = dir("full");
    let cut = dir("cut");
    let problem = branch_with_failure(&full);
    let p = problem.to_str().unwrap();
    assert_eq!(stride(&["sweep", p, "--out", full.to_str().unwrap()]).0, 0);
    assert_eq!(stride(&["sweep", p, "--out", cut.to_str().unwrap()]).0, 0);
    // Interrupt: keep the first two journal lines and half of a third, drop the final files.
    let journal = std::fs::read_to_string(cut.join("points.jsonl")).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    let partial = format!(
        "{}\n{}\n{}",
        lines[0],
        lines[1],
        &lines[2][..lines[2].len() / 2]
    );
    std::fs::write(cut.join("points.jsonl"), partial).unwrap();
    std::fs::remove_file(cut.join("points.json")).unwrap();
    let (code, _, err) = stride(&["sweep", p, "--out", cut.to_str().unwrap(), "--resume"]);
    assert_eq!(code, 0, "{err}");
    let json = |d: &Path| serde_json::to_string(&points(d)).unwrap();
    assert_eq!(json(&full), json(&cut));
    assert_eq!(csv_body(&full), csv_body(&cut));
    // The unpowered point has no cycle (energy balance), and its failure (NaN radius, written
    // as null) survives the resume.
    let unpowered: Vec<_> = points(&cut)
        .into_iter()
        .filter(|p| {
            p.parameters
                .iter()
                .any(|(k, v)| k == "actuation.tau_hip" && *v == 0.0)
        })
        .collect();
    assert_eq!(unpowered.len(), 1);
    assert!(!unpowered[0].converged, "{:?}", unpowered[0].status);
    // A resumed, completed run appends nothing to the journal.
    let lines = |d: &Path| {
        std::fs::read_to_string(d.join("points.jsonl"))
            .unwrap()
            .lines()
            .count()
    };
    let before = lines(&cut);
    assert_eq!(
        stride(&["sweep", p, "--out", cut.to_str().unwrap(), "--resume"]).0,
        0
    );
    assert_eq!(lines(&cut), before);
}

#[test]
fn bad_grids_are_named_and_exit_2() {
    let d = dir("bad");
    let base = std::fs::read_to_string("problems/stiffness_ratio.toml").unwrap();
    let cases = [
        (
            "unknown.toml",
            base.replace(
                "parameter = \"actuation.ratio\"",
                "parameter = \"actuation.stiffness\"",
            ),
            "actuation.stiffness",
        ),
        (
            "empty.toml",
            base.replace("from = 0.10\nto = 0.30", "from = 0.30\nto = 0.10"),
            "empty range",
        ),
        (
            "novalues.toml",
            base.replace("values = [1.0, 2.5, 5.0, 7.5, 10.0]", "values = []"),
            "empty list",
        ),
        (
            "continuation.toml",
            base.replace(
                "continuation = \"actuation.k_ft\"",
                "continuation = \"actuation.k_h\"",
            ),
            "sweep.continuation",
        ),
        // The fold curve needs two differentiable axes (here K_ft and the foot length).
        (
            "fold_curve.toml",
            base.replace(
                "continuation = \"actuation.k_ft\"",
                "continuation = \"actuation.k_ft\"\ncurves = [\"fold\"]",
            )
            .replace(
                "parameter = \"actuation.ratio\"\nvalues = [1.0, 2.5, 5.0, 7.5, 10.0]",
                "parameter = \"geometry.ankle_to_toe\"\nvalues = [0.07, 0.08]",
            )
            .replace("compare = \"tables_3_3_3_4\"", ""),
            "sweep.curves",
        ),
        // A tiny step would build 2·10¹¹ values (old code: capacity-overflow panic).
        (
            "tiny_step.toml",
            base.replace("step = 0.01", "step = 1e-12"),
            "sweep.axes[0].step",
        ),
        // K_ft = 0 is not a physical ankle spring (old code: swept without validation).
        (
            "zero_k_ft.toml",
            base.replace("from = 0.10", "from = 0.0"),
            "sweep.axes[0] value 0: actuation.k_ft = 0 gives an invalid problem: actuation.k_ft must be > 0",
        ),
        // A foot shorter than the distance to its mass centre (foot_com = 0.04 m).
        (
            "foot_com.toml",
            base.replace(
                "parameter = \"actuation.ratio\"\nvalues = [1.0, 2.5, 5.0, 7.5, 10.0]",
                "parameter = \"geometry.ankle_to_toe\"\nvalues = [0.07, 0.03]",
            )
            .replace("compare = \"tables_3_3_3_4\"", ""),
            "sweep.axes[1] value 0.03: geometry.ankle_to_toe = 0.03 gives an invalid problem: geometry.foot_com must lie in [0, 0.03]",
        ),
        // Each axis within the limit, their product not.
        (
            "product.toml",
            base.replace("step = 0.01", "step = 0.0001").replace(
                "values = [1.0, 2.5, 5.0, 7.5, 10.0]",
                "from = 1.0\nto = 10.0\nstep = 0.01",
            ),
            "sweep.axes the grid has 2001 × 901 points",
        ),
        // An optimiser bound that makes the foot shorter than its mass-centre distance.
        (
            "optimise_bound.toml",
            format!(
                "{base}\n[optimise]\n[[optimise.variables]]\nparameter = \"geometry.ankle_to_toe\"\nlower = 0.02\nupper = 0.1\n"
            ),
            "optimise.variables[0].lower value 0.02: geometry.ankle_to_toe = 0.02 gives an invalid problem: geometry.foot_com",
        ),
    ];
    for (name, text, needle) in cases {
        let path = d.join(name);
        std::fs::write(&path, text).unwrap();
        let (code, _, err) = stride(&[
            "sweep",
            path.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
    }
}

/// A one-point study (K_ft = 0.2, r = 1: the problem's own base point).
fn one_point(d: &Path, tau_hip: &str) -> PathBuf {
    let text = std::fs::read_to_string("problems/stiffness_ratio.toml")
        .unwrap()
        .replace(
            "from = 0.10\nto = 0.30\nstep = 0.01",
            "from = 0.20\nto = 0.20\nstep = 0.01",
        )
        .replace("values = [1.0, 2.5, 5.0, 7.5, 10.0]", "values = [1.0]")
        .replace("tau_hip = 0.5 ", &format!("tau_hip = {tau_hip} "));
    let path = d.join("one.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn resume_refuses_a_journal_of_another_problem_or_code_version_unless_forced() {
    let d = dir("fingerprint");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let problem = one_point(&d, "0.5");
    let p = problem.to_str().unwrap();
    let (code, _, err) = stride(&["sweep", p, "--out", o]);
    assert_eq!(code, 0, "{err}");
    let first = points(&out);
    // The same values, written differently: the canonical problem is unchanged.
    let text = std::fs::read_to_string(&problem).unwrap();
    std::fs::write(
        &problem,
        format!(
            "# reformatted\n{}",
            text.replace("k_h = 15.91314", "k_h = 1.591314e1")
        ),
    )
    .unwrap();
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--resume"]);
    assert_eq!(code, 0, "{err}");
    // Another hip torque: the stored point belongs to another problem.
    one_point(&d, "0.55");
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the problem changed") && err.contains("--force"),
        "{err}"
    );
    assert!(!err.contains("the code changed"), "{err}");
    // Forced, the old point is merged as it is (not recomputed for τ_hip = 0.55).
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--resume", "--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        serde_json::to_string(&points(&out)).unwrap(),
        serde_json::to_string(&first).unwrap()
    );
    // The journal now carries this problem's fingerprint; a journal from another build is
    // refused in the same way.
    let journal = out.join("points.jsonl");
    let text = std::fs::read_to_string(&journal).unwrap();
    let (header, rest) = text.split_once('\n').unwrap();
    let mut h: serde_json::Value = serde_json::from_str(header).unwrap();
    h["code_version"] = "0.0.1+0123456789ab".into();
    std::fs::write(&journal, format!("{h}\n{rest}")).unwrap();
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the code changed") && err.contains("0.0.1+0123456789ab"),
        "{err}"
    );
    assert!(!err.contains("the problem changed"), "{err}");
    // A journal without a header (an older stride's) is refused too.
    std::fs::write(&journal, rest).unwrap();
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no header"), "{err}");
    // --force needs --resume.
    let (code, _, err) = stride(&["sweep", p, "--out", o, "--force"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume"), "{err}");
}
