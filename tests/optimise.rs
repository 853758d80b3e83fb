//! `stride optimise`: exact gradients against central differences, a one-parameter optimum
//! against a fine scan, and bad input.

use crate::common::stride;
use stride::problem::{FlatFootProblem, Problem};
use stride::studies::limit_cycle::{self, Metrics};
use stride::studies::optimise::{optimise, Objective, OptimiseSpec, Variable};
use stride::studies::sensitivity::Sensitivity;
use stride::studies::sweep::set_parameter;

fn reference() -> FlatFootProblem {
    match Problem::load(None).unwrap() {
        Problem::FlatFoot(p) => *p,
        _ => panic!("embedded problem must be the flat-foot walker"),
    }
}

/// (cot, froude, spectral radius) of the limit cycle with `name` set to `value`, Newton from
/// `guess`.
fn metrics_at(p: &FlatFootProblem, name: &str, value: f64, guess: [f64; 3]) -> (f64, f64, f64) {
    let mut q = p.clone();
    set_parameter(&mut q.spec, name, value).unwrap();
    let r = limit_cycle::flat_foot(&q.spec, guess);
    assert!(r.converged, "{}", r.status);
    let Some(Metrics::FlatFoot(m)) = r.metrics else {
        panic!("metrics missing")
    };
    (m.cot, m.froude, r.spectral_radius)
}

/// Fine scan in K_h by continuation: `(K_h, cot, spectral radius)` of every converged point of
/// `n + 1` equally spaced values from `from` to `to`.
fn scan_k_h(p: &FlatFootProblem, from: f64, to: f64, n: usize) -> Vec<(f64, f64, f64)> {
    let mut guess = [
        p.spec.guess.theta1,
        p.spec.guess.theta2,
        p.spec.guess.dtheta1,
    ];
    let mut out = Vec::new();
    for i in 0..=n {
        let mut q = p.clone();
        q.spec.actuation.k_h = from + (to - from) * i as f64 / n as f64;
        let r = limit_cycle::flat_foot(&q.spec, guess);
        if let (true, Some(Metrics::FlatFoot(m))) = (r.converged, &r.metrics) {
            guess = r.fixed_point.flat_foot_state();
            out.push((q.spec.actuation.k_h, m.cot, r.spectral_radius));
        }
    }
    out
}

#[test]
fn exact_gradients_match_central_differences() {
    let p = reference();
    let r = limit_cycle::flat_foot(
        &p.spec,
        [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ],
    );
    let u = r.fixed_point.flat_foot_state();
    let names: Vec<String> = ["actuation.k_ft", "actuation.ratio", "actuation.k_h"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let s = Sensitivity::at(&p.spec, &u, &names).unwrap();
    let rho = s.radius(&p.spec, &u).unwrap();
    let base = [
        p.spec.actuation.k_ft,
        p.spec.actuation.ratio,
        p.spec.actuation.k_h,
    ];
    for (k, name) in names.iter().enumerate() {
        // r = 1 sits on the branch switch of Eq. 3.1: differentiate r one-sidedly above it.
        let h = 1e-5 * base[k].max(1.0);
        let (lo, hi) = if name == "actuation.ratio" {
            (base[k], base[k] + h)
        } else {
            (base[k] - h, base[k] + h)
        };
        let (cp, fp, rp) = metrics_at(&p, name, hi, u);
        let (cm, fm, rm) = metrics_at(&p, name, lo, u);
        let fd_cot = (cp - cm) / (hi - lo);
        let fd_froude = (fp - fm) / (hi - lo);
        let fd_rho = (rp - rm) / (hi - lo);
        let tol = |x: f64| 1e-3 * x.abs() + 1e-7;
        assert!(
            (s.cot.1[k] - fd_cot).abs() < tol(fd_cot),
            "dcot/d{name}: {} vs {fd_cot}",
            s.cot.1[k]
        );
        assert!(
            (s.froude.1[k] - fd_froude).abs() < tol(fd_froude),
            "dFr/d{name}: {} vs {fd_froude}",
            s.froude.1[k]
        );
        assert!(
            (rho.1[k] - fd_rho).abs() < 2e-3 * fd_rho.abs() + 1e-6,
            "dρ/d{name}: {} vs {fd_rho}",
            rho.1[k]
        );
    }
    assert!((rho.0 - r.spectral_radius).abs() < 1e-9);
}

#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn one_parameter_optimum_matches_a_fine_scan() {
    let p = reference();
    let spec = OptimiseSpec {
        variables: vec![Variable {
            parameter: "actuation.k_h".into(),
            lower: 10.0,
            upper: 22.0,
        }],
        max_spectral_radius: 1.0,
        grid_points: 4,
        starts: 1,
        ..OptimiseSpec::default()
    };
    let opt = optimise(&p.spec, &spec, Objective::Cot, &|_| {}).unwrap();
    let best = scan_k_h(&p, 16.0, 22.0, 48)
        .into_iter()
        .map(|(kh, cot, _)| (cot, kh))
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
    assert!(
        opt.best.objective <= best.0 + 1e-7,
        "optimiser {} vs scan {}",
        opt.best.objective,
        best.0
    );
    assert!(
        (opt.best.values[0] - best.1).abs() < 0.3,
        "K_h {} vs scan {}",
        opt.best.values[0],
        best.1
    );
}

/// Runs `stride optimise` on the reference problem with `extra` appended (file `name`);
/// returns the exit code and stderr.
fn optimise_with(name: &str, extra: &str) -> (i32, String) {
    let base = std::fs::read_to_string("problems/reference_gait.toml").unwrap();
    let dir = std::env::temp_dir().join(format!("stride-opt-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, format!("{base}\n{extra}")).unwrap();
    let (code, _, err) = stride(&[
        "optimise",
        path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    (code, err)
}

#[test]
fn bad_optimise_tables_are_named_and_exit_2() {
    let cases = [
        (
            "bounds.toml",
            "[[optimise.variables]]\nparameter = \"actuation.k_h\"\nlower = 5.0\nupper = 1.0\n",
            "optimise.variables[0].lower",
        ),
        (
            "name.toml",
            "[[optimise.variables]]\nparameter = \"actuation.spring\"\nlower = 1.0\nupper = 2.0\n",
            "actuation.spring",
        ),
        (
            "radius.toml",
            "[optimise]\nmax_spectral_radius = 1.5\n",
            "optimise.max_spectral_radius",
        ),
        (
            "nan.toml",
            "[[optimise.variables]]\nparameter = \"actuation.k_h\"\nlower = nan\nupper = 2.0\n",
            "optimise.variables[0].lower",
        ),
        (
            "twice.toml",
            "[[optimise.variables]]\nparameter = \"actuation.k_h\"\nlower = 10.0\nupper = 20.0\n\n[[optimise.variables]]\nparameter = \"actuation.k_h\"\nlower = 12.0\nupper = 18.0\n",
            "optimise.variables[1].parameter",
        ),
        (
            "grid.toml",
            "[optimise]\ngrid_points = 40\n",
            "optimise.grid_points",
        ),
        (
            "starts.toml",
            "[optimise]\nstarts = 0\n",
            "optimise.starts",
        ),
        (
            "froude.toml",
            "[optimise]\nmin_froude = -0.5\n",
            "optimise.min_froude",
        ),
        (
            "heel.toml",
            "[optimise]\nheel_off = \"sometimes\"\n",
            "heel_off",
        ),
        (
            "iterations.toml",
            "[optimise]\nmax_iterations = 0\n",
            "optimise.max_iterations",
        ),
        (
            "objective.toml",
            "[optimise]\nobjective = \"beauty\"\n",
            "objective",
        ),
        (
            "unknown.toml",
            "[optimise]\nobjectiv = \"cot\"\n",
            "objectiv",
        ),
    ];
    for (name, extra, needle) in cases {
        let (code, err) = optimise_with(name, extra);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
    }
}

/// K_h alone at K_ft = 0.1 with a radius margin that binds: the spectral radius grows towards
/// the heel-tip boundary near K_h = 16.5 while the cost of transport still falls, so the
/// optimum sits where ρ = ρ_max, which a fine scan locates independently.
#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn active_radius_constraint_is_met_with_equality() {
    let mut p = reference();
    p.spec.actuation.k_ft = 0.1;
    let rho_max = 0.75;
    let spec = OptimiseSpec {
        variables: vec![Variable {
            parameter: "actuation.k_h".into(),
            lower: 14.0,
            upper: 16.5,
        }],
        max_spectral_radius: rho_max,
        grid_points: 3,
        starts: 1,
        ..OptimiseSpec::default()
    };
    let opt = optimise(&p.spec, &spec, Objective::Cot, &|_| {}).unwrap();
    assert!(opt.best.feasible, "{:?}", opt.status);
    assert!(
        (opt.best.spectral_radius - rho_max).abs() < 2e-3,
        "ρ {} at K_h {}; {:?}",
        opt.best.spectral_radius,
        opt.best.values[0],
        opt.starts.iter().map(|s| &s.status).collect::<Vec<_>>()
    );
    // Fine scan: the best feasible point may not beat the optimiser.
    let best = scan_k_h(&p, 15.0, 16.5, 50)
        .into_iter()
        .filter(|&(_, _, rho)| rho <= rho_max)
        .map(|(_, cot, _)| cot)
        .fold(f64::INFINITY, f64::min);
    assert!(best.is_finite());
    assert!(
        opt.best.objective <= best + 1e-7,
        "optimiser {} vs scan {best}",
        opt.best.objective
    );
}

/// A model the objectives do not apply to is bad input, named.
#[test]
fn optimising_the_simplest_walker_is_refused() {
    let (code, _, err) = stride(&["optimise", "problems/simplest_walker.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("flat_foot"), "{err}");
}

/// A box without any stable gait is a clear failure (exit 1), not a panic.
#[test]
#[ignore = "a few seconds in release mode; run by .ci/run with --release -- --ignored"]
fn box_without_a_gait_is_reported() {
    let extra = "[optimise]\ngrid_points = 2\n\n[[optimise.variables]]\nparameter = \"actuation.k_h\"\nlower = 5.0\nupper = 7.0\n";
    let (code, err) = optimise_with("none.toml", extra);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no stable gait"), "{err}");
}

/// The JSON summary carries the fields the issue names.
#[test]
#[ignore = "about 7 s in release mode; run by .ci/run with --release -- --ignored"]
fn default_optimisation_beats_the_grid_and_writes_its_fields() {
    let dir = std::env::temp_dir().join(format!("stride-opt-json-{}", std::process::id()));
    let (code, out, err) = stride(&[
        "optimise",
        "--objective",
        "cot",
        "--format",
        "json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "status",
        "objective",
        "design",
        "metrics",
        "spectral_radius",
        "postures",
        "heel_off",
        "iterations",
        "evaluations",
        "wall_time_s",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}`");
    }
    assert_eq!(v["status"], "optimal");
    // Both designs below lie in the box, so the optimum can be no worse than either, each
    // solved here on its own by Newton–Poincaré: the reference gait (the problem's design) and
    // the best Table 3.4 corner of the box, K_ft = 0.1, r = 1 (the thesis's lowest c_amt at
    // r = 1, 0.0290).
    let p = reference();
    let guess = [
        p.spec.guess.theta1,
        p.spec.guess.theta2,
        p.spec.guess.dtheta1,
    ];
    let (reference_cot, _, _) = metrics_at(&p, "actuation.k_h", p.spec.actuation.k_h, guess);
    let (corner_cot, _, _) = metrics_at(&p, "actuation.k_ft", 0.1, guess);
    let objective = v["objective"].as_f64().unwrap();
    assert!(
        objective <= corner_cot.min(reference_cot),
        "optimum {objective} vs reference {reference_cot}, K_ft = 0.1 corner {corner_cot}"
    );
    assert!(v["spectral_radius"].as_f64().unwrap() <= 0.9);
    // Coordinate-wise optimality: no feasible point of the slices through the optimum is better.
    let best = v["objective"].as_f64().unwrap();
    let slices = v["slices"].as_array().unwrap();
    assert_eq!(slices.len(), 3);
    for sl in slices {
        for p in sl["points"].as_array().unwrap() {
            if p["feasible"].as_bool().unwrap() {
                assert!(p["objective"].as_f64().unwrap() >= best - 1e-12, "{sl}");
            }
        }
    }
    for f in [
        "objective.svg",
        "slices.svg",
        "phase_portrait.svg",
        "stick_figure.svg",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
}
