//! `stride optimise` on the Ch. 4 prototype: the optimum against a fine scan (a second
//! method), the written optimum file against an independent `stride limit-cycle` run, and the
//! report's slice verdict against the slice data it comes from.

use crate::common::stride;
use stride::problem::{KneedProblem, Problem};
use stride::studies::cycle::Walker;
use stride::studies::kneed::KneedCycle;
use stride::studies::kneed_optimise::{optimise, KneedOptimiseSpec};
use stride::studies::limit_cycle::floquet;
use stride::studies::optimise::{Objective, Variable};
use stride_solvers::newton::Status;

fn prototype() -> KneedProblem {
    match Problem::load(Some(std::path::Path::new("problems/prototype.toml"))) {
        Ok(Problem::Kneed(p)) => *p,
        _ => panic!("problems/prototype.toml is a kneed problem"),
    }
}

/// Total cost of transport of a return, from its steps' energies and lengths.
fn total_cot(steps: &[(f64, f64, f64)], mass: f64, g: f64) -> f64 {
    let energy: f64 = steps.iter().map(|s| s.0 + s.1).sum();
    let length: f64 = steps.iter().map(|s| s.2).sum();
    energy / (mass * g * length)
}

#[test]
#[ignore = "about 20 s in release mode; run by .ci/run with --release -- --ignored"]
fn one_variable_optimum_matches_a_fine_scan() {
    let base = prototype();
    let (lower, upper) = (0.25, 0.65);
    let spec = KneedOptimiseSpec {
        variables: vec![Variable {
            parameter: "hip.amplitude".into(),
            lower,
            upper,
        }],
        grid_points: 1,
        starts: 0,
        ..KneedOptimiseSpec::default()
    };
    let opt =
        optimise(&base.spec, &spec, Objective::Cot, &|_| {}).expect("the file's design walks");
    assert!(opt.best.feasible);
    assert!(opt.best.objective <= opt.base.objective);
    // The scan: natural-parameter continuation in A from the file's value both ways, the total
    // CoT recomputed here from the steps' energies.
    let g = base.spec.ground.gravity;
    let a0 = base.spec.hip.as_ref().unwrap().amplitude;
    let mut scan = Vec::new();
    for direction in [-1.0, 1.0] {
        let mut u = base.spec.guess_state();
        for k in 0..=80 {
            let a = a0 + direction * 0.005 * k as f64;
            if !(lower..=upper).contains(&a) {
                break;
            }
            let mut p = base.clone();
            p.spec.hip.as_mut().unwrap().amplitude = a;
            let w = KneedCycle::new(&p.spec);
            let (fp, next) = w.fixed_point(&u);
            if fp.status != Status::Converged {
                break;
            }
            let m = w.metrics(&next).expect("a converged cycle steps");
            let steps: Vec<(f64, f64, f64)> = m
                .steps
                .iter()
                .map(|s| (s.motor_electrical_j, s.solenoid_j, s.length_m))
                .collect();
            if floquet(&fp).1 <= spec.max_spectral_radius {
                scan.push((a, total_cot(&steps, m.mass_kg, g)));
            }
            u = next;
        }
    }
    assert!(scan.len() > 20, "the scan finds the family: {scan:?}");
    // The optimiser's objective is the total CoT of its cycle, recomputed here.
    let mut p = base.clone();
    p.spec.hip.as_mut().unwrap().amplitude = opt.best.values[0];
    let w = KneedCycle::new(&p.spec);
    let (fp, u) = w.fixed_point(&opt.best.fixed_point);
    assert_eq!(fp.status, Status::Converged);
    let m = w.metrics(&u).unwrap();
    let steps: Vec<(f64, f64, f64)> = m
        .steps
        .iter()
        .map(|s| (s.motor_electrical_j, s.solenoid_j, s.length_m))
        .collect();
    let at_optimum = total_cot(&steps, m.mass_kg, g);
    assert!(
        ((opt.best.objective - at_optimum) / at_optimum).abs() < 1e-8,
        "objective {} against the recomputed total CoT {at_optimum}",
        opt.best.objective
    );
    let (a_scan, cot_scan) = scan
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // The search stops at a step of 1e-3 of the box; the scan's grid is 0.005 rad.
    assert!(
        opt.best.objective <= cot_scan * (1.0 + 1e-6),
        "optimum {} at A = {} is worse than the scan's {cot_scan} at A = {a_scan}",
        opt.best.objective,
        opt.best.values[0]
    );
    assert!(
        (opt.best.values[0] - a_scan).abs() <= 0.0075,
        "optimum at A = {}, scan minimum at A = {a_scan}",
        opt.best.values[0]
    );
}

#[test]
#[ignore = "about 30 s in release mode; run by .ci/run with --release -- --ignored"]
fn optimum_file_reproduces_the_optimum_and_the_slices_back_the_verdict() {
    let dir = std::env::temp_dir().join(format!("stride-kneed-opt-{}", std::process::id()));
    let out = dir.display().to_string();
    let (code, text, err) = stride(&[
        "optimise",
        "problems/prototype.toml",
        "--variables",
        "hip.stiffness,knees.solenoid_time",
        "--out",
        &out,
        "--report",
        &dir.join("report.md").display().to_string(),
    ]);
    assert_eq!(code, 0, "{text}\n{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("optimum.json")).unwrap()).unwrap();
    let r = &json["result"];
    let best = &r["best"];
    let num = |v: &serde_json::Value| v.as_f64().expect("a number");
    assert_eq!(r["names"].as_array().unwrap().len(), 2);
    assert!(best["feasible"].as_bool().unwrap());
    assert!(num(&best["objective"]) < num(&r["base"]["objective"]));
    // Every bound respected.
    for (v, b) in best["values"]
        .as_array()
        .unwrap()
        .iter()
        .zip(json["bounds"].as_array().unwrap())
    {
        assert!(num(v) >= num(&b["lower"]) && num(v) <= num(&b["upper"]));
    }
    // The optimum file, run by `stride limit-cycle`, gives the optimum's cycle and cost.
    let (code, lc, err) = stride(&[
        "limit-cycle",
        &dir.join("optimum.toml").display().to_string(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let lc: serde_json::Value = serde_json::from_str(&lc).unwrap();
    let m = &lc["metrics"];
    let steps: Vec<(f64, f64, f64)> = m["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                num(&s["motor_electrical_j"]),
                num(&s["solenoid_j"]),
                num(&s["length_m"]),
            )
        })
        .collect();
    let cot = total_cot(&steps, num(&m["mass_kg"]), 9.81);
    let want = num(&best["cot_total"]);
    assert!(
        ((cot - want) / want).abs() < 1e-6,
        "limit-cycle on optimum.toml: total CoT {cot}, the optimum's {want}"
    );
    assert!((num(&lc["spectral_radius"]) - num(&best["spectral_radius"])).abs() < 1e-6);
    // The verdict "no feasible slice point is better" is what the slice data say.
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let slice_min = r["slices"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["points"].as_array().unwrap().clone())
        .filter(|p| p[2].as_bool().unwrap())
        .map(|p| num(&p[1]))
        .fold(f64::INFINITY, f64::min);
    let claims_optimal = report.contains("no feasible slice point");
    let is_optimal = slice_min >= num(&best["objective"]) * (1.0 - 1e-6);
    assert_eq!(claims_optimal, is_optimal, "report:\n{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn unmeetable_constraints_exit_1_and_keep_the_outputs() {
    let dir = std::env::temp_dir().join(format!("stride-kneed-infeasible-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("problems/prototype.toml").unwrap();
    let head = &text[..text
        .find("[optimise]")
        .expect("the file has an [optimise] table")];
    // The file's cycle has ρ ≈ 0.26: no design near it has ρ ≤ 0.01.
    let problem = dir.join("infeasible.toml");
    std::fs::write(
        &problem,
        format!(
            "{head}[optimise]\nmax_spectral_radius = 0.01\ngrid_points = 1\nstarts = 0\nmax_iterations = 2\n\n[[optimise.variables]]\nparameter = \"hip.amplitude\"\nlower = 0.3\nupper = 0.4\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let (code, text, err) = stride(&[
        "optimise",
        &problem.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(code, 1, "{text}\n{err}");
    assert!(err.contains("no design meets the constraints"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("optimum.json")).unwrap()).unwrap();
    assert_eq!(json["result"]["best"]["feasible"], serde_json::json!(false));
    let _ = std::fs::remove_dir_all(&dir);
}
