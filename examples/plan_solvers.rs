//! The five-link benchmark NLP (`docs/five_link_nlp.md`) solved in this process by one of the
//! NLP solvers, with the settings of our IPOPT peer where the solver has them: one JSON line on
//! stdout.
//!
//! ```text
//! cargo run --release --example plan_solvers -- --solver sqp|ipm \
//!     [--case ref_T1.5|fast_T1.0|fast_T1.0_SL0.3] [--scheme trap|hs] [--nodes N] [--repeat R]
//!     [--x0 summary.json] [--solution-out FILE] [--max-iter K] [--adaptive-mu] [--print]
//! cargo run --release --features ripopt --example plan_solvers -- --solver ripopt \
//!     [...] [--print-level 0..5] [--default-tolerances] [--no-linear-detection]
//! ```
//!
//! The NLP and its Sec. 7 initial guess are built exactly as `stride plan` builds them: the
//! problem file of the case (`problems/five_link_ch2.toml` for `ref_T1.5`,
//! `problems/five_link_fast.toml` for `fast_T1.0`, the same with `step_length = 0.30` for
//! `fast_T1.0_SL0.3`, as `benches/peers/plan_vs_ipopt.py` does), `--nodes` and `--scheme`
//! applied to its specification, then [`stride::planning::prepare`]. Each repeat solves from
//! the same guess on a freshly built NLP (so no evaluation cache survives between repeats);
//! only the solver call is timed, in wall time and in this thread's CPU time
//! (`/proc/thread-self/schedstat`, which other processes on the same core do not inflate).
//!
//! * `sqp`: our SQP with the problem file's settings, as `stride plan` runs it.
//! * `ipm`: our interior-point method ([`stride_solvers::ipm`]) with
//!   [`ipm::Settings::ipopt_peer`] (tol 1e-10, constr_viol_tol 1e-9, no bound relaxation);
//!   `--adaptive-mu` selects the adaptive barrier update.
//! * `ripopt` (feature `ripopt`): ripopt through [`stride_solvers::ripopt_nlp`], IPOPT peer →
//!   ripopt: `tol` 1e-10, `constr_viol_tol` 1e-9, `bound_relax_factor` 0, exact Hessian,
//!   `max_iter` 3000; `linear_solver = mumps` has no counterpart (ripopt uses its own
//!   multifrontal LDLᵀ). `--default-tolerances` keeps ripopt's defaults, like the peer's
//!   `--default-ipopt`; `--adaptive-mu` sets `mu_strategy_adaptive`; `--no-linear-detection`
//!   turns off `detect_linear_constraints`.
//!
//! Diagnostics: `--x0` starts from the `solution` array of a JSON file (e.g. `stride plan`'s
//! `summary.json`) instead of the Sec. 7 guess; `--solution-out` writes the last solve's point
//! as `{"solution": [...]}` (the form `--x0` and the IPOPT peer's `--x0` read); `--max-iter`
//! overrides the iteration limit. The
//! maximum constraint violation is computed here from the NLP's rows and bounds at the returned
//! point, not taken from the solver.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use stride::check::FieldError;
use stride::planning::{prepare, GaitSpec, Prepared, Scheme};
use stride::problem::PlanProblem;
use stride_solvers::ipm;
use stride_solvers::nlp::{max_bound_violation, max_constraint_violation};

/// Which solver.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Solver {
    Sqp,
    Ipm,
    Ripopt,
}

/// Command-line arguments.
struct Args {
    solver: Solver,
    case: String,
    scheme: Scheme,
    nodes: usize,
    repeat: usize,
    print_level: u8,
    default_tolerances: bool,
    x0: Option<PathBuf>,
    solution_out: Option<PathBuf>,
    max_iter: Option<usize>,
    adaptive_mu: bool,
    no_linear_detection: bool,
    print: bool,
}

const SWITCHES: [&str; 4] = [
    "--default-tolerances",
    "--adaptive-mu",
    "--no-linear-detection",
    "--print",
];

fn parse() -> Result<Args, String> {
    let mut a = Args {
        solver: Solver::Sqp,
        case: "ref_T1.5".into(),
        scheme: Scheme::Trap,
        nodes: 40,
        repeat: 1,
        print_level: 0,
        default_tolerances: false,
        x0: None,
        solution_out: None,
        max_iter: None,
        adaptive_mu: false,
        no_linear_detection: false,
        print: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if SWITCHES.contains(&flag.as_str()) {
            match flag.as_str() {
                "--default-tolerances" => a.default_tolerances = true,
                "--adaptive-mu" => a.adaptive_mu = true,
                "--no-linear-detection" => a.no_linear_detection = true,
                _ => a.print = true,
            }
            continue;
        }
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        let bad = |e: String| format!("{flag} {value}: {e}");
        match flag.as_str() {
            "--solver" => {
                a.solver = match value.as_str() {
                    "sqp" => Solver::Sqp,
                    "ipm" => Solver::Ipm,
                    "ripopt" => Solver::Ripopt,
                    _ => return Err(bad("expected sqp, ipm or ripopt".into())),
                }
            }
            "--case" => a.case = value,
            "--scheme" => {
                a.scheme = match value.as_str() {
                    "trap" => Scheme::Trap,
                    "hs" => Scheme::Hs,
                    _ => return Err(bad("expected trap or hs".into())),
                }
            }
            "--nodes" => a.nodes = value.parse().map_err(|e| bad(format!("{e}")))?,
            "--repeat" => a.repeat = value.parse().map_err(|e| bad(format!("{e}")))?,
            "--x0" => a.x0 = Some(PathBuf::from(value)),
            "--solution-out" => a.solution_out = Some(PathBuf::from(value)),
            "--max-iter" => a.max_iter = Some(value.parse().map_err(|e| bad(format!("{e}")))?),
            "--print-level" => a.print_level = value.parse().map_err(|e| bad(format!("{e}")))?,
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    if a.repeat == 0 {
        return Err("--repeat must be at least 1".into());
    }
    if a.solver == Solver::Ripopt && !cfg!(feature = "ripopt") {
        return Err("--solver ripopt needs `--features ripopt`".into());
    }
    Ok(a)
}

/// The problem file of a case and its step-length override.
fn case_file(case: &str) -> Result<(PathBuf, Option<f64>), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems");
    match case {
        "ref_T1.5" => Ok((root.join("five_link_ch2.toml"), None)),
        "fast_T1.0" => Ok((root.join("five_link_fast.toml"), None)),
        "fast_T1.0_SL0.3" => Ok((root.join("five_link_fast.toml"), Some(0.30))),
        _ => Err(format!(
            "unknown case {case} (ref_T1.5, fast_T1.0, fast_T1.0_SL0.3)"
        )),
    }
}

/// The `solution` array of a JSON file.
fn read_x0(path: &PathBuf, n: usize) -> Result<Vec<f64>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let x: Vec<f64> = json
        .get("solution")
        .and_then(|v| v.as_array())
        .ok_or(format!("{}: no `solution` array", path.display()))?
        .iter()
        .map(|v| v.as_f64().unwrap_or(f64::NAN))
        .collect();
    if x.len() != n || x.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{}: `solution` must hold {n} finite numbers",
            path.display()
        ));
    }
    Ok(x)
}

/// CPU time of this thread so far (`/proc/thread-self/schedstat`, ns), if readable \[s\].
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len();
    if k % 2 == 1 {
        s[k / 2]
    } else {
        0.5 * (s[k / 2 - 1] + s[k / 2])
    }
}

/// One solve: its final point and the solver-specific fields of the JSON line.
struct Solved {
    x: Vec<f64>,
    iterations: usize,
    fields: serde_json::Map<String, serde_json::Value>,
}

fn fields(v: serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
    match v {
        serde_json::Value::Object(m) => m,
        _ => unreachable!("an object literal"),
    }
}

/// `sqp`: the SQP as `stride plan` runs it (the file's solver settings).
fn solve_sqp(prepared: &Prepared, x0: &[f64], problem: &PlanProblem, a: &Args) -> Solved {
    let mut settings = problem.settings();
    if let Some(k) = a.max_iter {
        settings.max_iterations = k;
    }
    let sol = stride_solvers::sqp::solve(&prepared.nlp, x0, &settings);
    let converged = sol.status == stride_solvers::sqp::Status::Converged;
    Solved {
        iterations: sol.iterations,
        fields: fields(serde_json::json!({
            "status": sol.status.to_string(),
            "converged": converged,
            "objective": sol.objective,
            "stationarity": sol.stationarity,
            "qp_time_s_last": sol.qp_time_s,
            "eval_time_s_last": sol.eval_time_s,
            "factor_time_s_last": sol.factor_time_s,
        })),
        x: sol.x,
    }
}

/// `ipm`: our interior-point method with the IPOPT peer's tolerances.
fn solve_ipm(prepared: &Prepared, x0: &[f64], a: &Args) -> Solved {
    let mut settings = ipm::Settings {
        print: a.print,
        ..ipm::Settings::ipopt_peer()
    };
    if a.adaptive_mu {
        settings.mu_strategy = ipm::MuStrategy::Adaptive;
    }
    if let Some(k) = a.max_iter {
        settings.max_iter = k;
    }
    let sol = ipm::solve(&prepared.nlp, x0, &settings);
    let factorizations: usize = sol.log.iter().map(|l| l.factorizations).sum();
    Solved {
        iterations: sol.iterations,
        fields: fields(serde_json::json!({
            "status": sol.status.to_string(),
            "converged": sol.status == ipm::Status::Converged,
            "objective": sol.objective,
            "stationarity": sol.stationarity,
            "stationarity_ipopt": sol.stationarity_ipopt,
            "complementarity": sol.complementarity,
            "eval_time_s_last": sol.eval_time_s,
            "factor_time_s_last": sol.factor_time_s,
            "factorizations_last": factorizations,
            "settings": {
                "tol": settings.tol,
                "constr_viol_tol": settings.constr_viol_tol,
                "mu_strategy": format!("{:?}", settings.mu_strategy),
            },
        })),
        x: sol.x,
    }
}

/// `ripopt`: ripopt with the IPOPT peer's settings.
#[cfg(feature = "ripopt")]
fn solve_ripopt(prepared: &Prepared, x0: &[f64], a: &Args) -> Solved {
    use stride_solvers::ripopt_nlp::{self, RipoptOptions};
    let mut options = RipoptOptions {
        print_level: a.print_level,
        ..if a.default_tolerances {
            RipoptOptions::default()
        } else {
            RipoptOptions::ipopt_peer()
        }
    };
    if let Some(k) = a.max_iter {
        options.max_iter = k;
    }
    options.base.mu_strategy_adaptive = a.adaptive_mu;
    options.base.detect_linear_constraints = !a.no_linear_detection;
    let out = ripopt_nlp::solve(&prepared.nlp, x0, &options);
    let d = &out.diagnostics;
    Solved {
        iterations: out.iterations,
        fields: fields(serde_json::json!({
            "status": out.status,
            "converged": out.converged,
            "objective": out.objective,
            "eval_time_s_last": out.eval.total_s(),
            "eval_split_s_last": {
                "objective": out.eval.objective.0,
                "gradient": out.eval.gradient.0,
                "constraints": out.eval.constraints.0,
                "jacobian": out.eval.jacobian.0,
                "hessian": out.eval.hessian.0,
            },
            "ripopt_wall_time_s_last": out.ripopt_wall_time_s,
            "final_mu": d.final_mu,
            "final_primal_inf": d.final_primal_inf,
            "final_dual_inf": d.final_dual_inf,
            "restorations": d.restoration_count + d.nlp_restoration_count,
            "fallback_used": d.fallback_used,
            "settings": {
                "tol": options.tol,
                "constr_viol_tol": options.constr_viol_tol,
                "bound_relax_factor": options.bound_relax_factor,
                "max_iter": options.max_iter,
                "exact_hessian": options.exact_hessian,
                "mu_strategy_adaptive": options.base.mu_strategy_adaptive,
                "detect_linear_constraints": options.base.detect_linear_constraints,
            },
        })),
        x: out.x,
    }
}

#[cfg(not(feature = "ripopt"))]
fn solve_ripopt(_: &Prepared, _: &[f64], _: &Args) -> Solved {
    unreachable!("refused in parse() without the ripopt feature")
}

fn run() -> Result<(), String> {
    let a = parse()?;
    let (path, step_length) = case_file(&a.case)?;
    let problem = PlanProblem::load(Some(&path)).map_err(|e| e.to_string())?;
    // As `stride plan`: the file's specification with --nodes and --scheme applied.
    let mut spec: GaitSpec = problem.spec();
    spec.intervals = a.nodes;
    spec.scheme = a.scheme;
    if let Some(sl) = step_length {
        spec.step_length = sl;
    }
    spec.validate()
        .map_err(|FieldError { field, message }| format!("{field} {message}"))?;
    let mut times = Vec::with_capacity(a.repeat);
    let mut cpu_times = Vec::with_capacity(a.repeat);
    let mut last = None;
    for _ in 0..a.repeat {
        let prepared = prepare(&spec).map_err(|e| e.to_string())?;
        let x0 = match &a.x0 {
            Some(p) => read_x0(p, prepared.nlp.num_variables())?,
            None => prepared.initial_guess.clone(),
        };
        let cpu0 = thread_cpu_s();
        let wall0 = Instant::now();
        let solved = match a.solver {
            Solver::Sqp => solve_sqp(&prepared, &x0, &problem, &a),
            Solver::Ipm => solve_ipm(&prepared, &x0, &a),
            Solver::Ripopt => solve_ripopt(&prepared, &x0, &a),
        };
        times.push(wall0.elapsed().as_secs_f64());
        if let (Some(c0), Some(c1)) = (cpu0, thread_cpu_s()) {
            cpu_times.push(c1 - c0);
        }
        last = Some((prepared, solved));
    }
    let (prepared, solved) = last.expect("repeat ≥ 1");
    if let Some(path) = &a.solution_out {
        let text = serde_json::json!({ "solution": solved.x }).to_string();
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let mut line = fields(serde_json::json!({
        "solver": match a.solver {
            Solver::Sqp => "sqp",
            Solver::Ipm => "ipm",
            Solver::Ripopt => "ripopt",
        },
        "case": a.case,
        "scheme": a.scheme.name(),
        "nodes": a.nodes,
        "n_vars": prepared.nlp.num_variables(),
        "n_rows": prepared.nlp.num_rows(),
        "iterations": solved.iterations,
        // Recomputed from the NLP at the returned point (independent of the solver).
        "max_constraint_violation": max_constraint_violation(&prepared.nlp, &solved.x),
        "max_bound_violation": max_bound_violation(&prepared.nlp, &solved.x),
        "solve_time_median_s": median(&times),
        "solve_time_min_s": times.iter().copied().fold(f64::INFINITY, f64::min),
        "solve_times_s": times,
        "solve_cpu_times_s": cpu_times,
        "ms_per_iteration_median": 1e3 * median(&times) / solved.iterations.max(1) as f64,
        "build_time_s": prepared.build_time_s,
        "start": a.x0.as_ref().map_or("sec7_guess".to_string(), |p| p.display().to_string()),
    }));
    line.extend(solved.fields);
    println!("{}", serde_json::Value::Object(line));
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plan_solvers: {e}");
            ExitCode::from(2)
        }
    }
}
