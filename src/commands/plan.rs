//! `stride plan [PROBLEM.toml] [--nodes N] [--scheme trap|hs] [--objective cot|torque2]
//! [--clearance-profile FRACTION] [--max-iterations N] [--solver sqp|ipm] [--format text|json]
//! [--out DIR]`.
//!
//! Plans one periodic step of the five-link biped (the benchmark NLP of
//! `docs/five_link_nlp.md`, by default the embedded `ref_T1.5` case) by SQP (or, with
//! `--solver ipm`, by the interior-point method) from the benchmark's initial guess, then
//! writes, for the last iterate whether or not it converged: `nodes.csv` (every collocation
//! point), `summary.json` (status, the Section 6 metrics, the re-integrated cost of transport,
//! the iteration log, the problem), both rendered by [`stride::report::plan`], and the figures
//! of [`stride::report::plan_figures`]. A run that does not converge exits with status 1 after
//! naming the ten most violated rows.

use super::{command_line, write_file, CommandError, Format};
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;
use stride::check::FieldError;
use stride::planning::gcipm::nlp_start;
use stride::planning::last_iterate::{LastIterate, WORST_ROWS};
use stride::planning::{ipm_settings, prepare, GaitSpec, Objective, PlanSolver, Scheme};
use stride::problem::{plan_file_field, PlanOverrides, PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::figures::Provenance;
use stride::report::plan::{case_name, nodes_csv, time_split, PlanReport};
use stride::report::plan_figures;
use stride_solvers::sqp::Settings;

/// The planner of `stride plan`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Direct-collocation NLP (minimum cost of transport) solved by our SQP.
    Nlp,
    /// The thesis's framework on the GCIPM (Sec. 2.2): a BVP, inverse kinematics and dynamics.
    Gcipm,
}

/// Options of the plan command; `None` keeps the problem file's value.
pub struct PlanOptions<'a> {
    /// Problem file (None: the embedded `five_link_ch2.toml`).
    pub problem: Option<&'a Path>,
    /// Number of intervals `N` (even).
    pub nodes: Option<usize>,
    /// Collocation scheme.
    pub scheme: Option<Scheme>,
    /// Objective.
    pub objective: Option<Objective>,
    /// Swing-clearance profile fraction in `[0, 1]`.
    pub clearance_profile: Option<f64>,
    /// Iteration limit of the solver.
    pub max_iterations: Option<usize>,
    /// NLP solver.
    pub solver: PlanSolver,
    /// Earlier `summary.json` whose `solution` is the starting point (None: the Sec. 7 guess).
    pub warm_start: Option<&'a Path>,
    /// Start the solver from the framework gait of the problem's `[framework]` table.
    pub from_gcipm: bool,
    /// Which planner.
    pub method: Method,
    /// Format of the summary on stdout.
    pub format: Format,
    /// Output folder.
    pub out: &'a Path,
    /// The command line named in every figure's `<desc>`.
    pub made: &'a Provenance,
}

/// The problem's gait and settings with the command's options applied; errors name the option
/// when it set the value, else the file's field.
fn effective(
    problem: &PlanProblem,
    source: &str,
    o: &PlanOptions<'_>,
) -> Result<(GaitSpec, Settings), CommandError> {
    let overrides = PlanOverrides {
        nodes: o.nodes,
        scheme: o.scheme,
        objective: o.objective,
        clearance_profile: o.clearance_profile,
        max_iterations: o.max_iterations,
    };
    problem
        .configured(&overrides)
        .map_err(|FieldError { field, message }| {
            let name = match field.as_str() {
                "nodes" if o.nodes.is_some() => "--nodes".to_string(),
                "clearance_profile.fraction" if o.clearance_profile.is_some() => {
                    "--clearance-profile".to_string()
                }
                "max_iterations" => "--max-iterations".to_string(),
                _ => format!("{source}: {}", plan_file_field(&field)),
            };
            CommandError::Input(format!("{name} {message}"))
        })
}

/// Plans the step and writes its outputs.
pub fn run(o: &PlanOptions<'_>) -> Result<String, CommandError> {
    let made = o.made;
    if o.method == Method::Gcipm {
        return super::plan_gcipm::run(o);
    }
    if o.from_gcipm && o.warm_start.is_some() {
        return Err(CommandError::Input(
            "--from-gcipm and --warm-start both choose the start point: give one".into(),
        ));
    }
    let start = Instant::now();
    let problem = PlanProblem::load(o.problem)?;
    let source = o.problem.map_or(FIVE_LINK_CH2_ORIGIN.to_string(), |p| {
        p.display().to_string()
    });
    let (spec, settings) = effective(&problem, &source, o)?;
    let prepared = prepare(&spec).map_err(|e| CommandError::Input(format!("{source}: {e}")))?;
    let nlp = &prepared.nlp;
    let start_point = match (o.warm_start, o.from_gcipm) {
        (Some(path), _) => warm_start(path, nlp.num_variables())?,
        (None, true) => nlp_start(nlp, &problem.framework_for(&spec))
            .map_err(|e| CommandError::Failed(format!("--from-gcipm: no start point: {e}")))?,
        (None, false) => prepared.initial_guess.clone(),
    };
    eprintln!(
        "plan: {} ({}, N = {}: {} variables, {} rows, built in {:.3} s); {} from {}, at most {} iterations",
        case_name(&problem),
        spec.scheme.name(),
        spec.intervals,
        nlp.num_variables(),
        nlp.num_rows(),
        prepared.build_time_s,
        o.solver.name().to_uppercase(),
        match (o.warm_start, o.from_gcipm) {
            (Some(p), _) => format!("the solution in {}", p.display()),
            (None, true) => "the GCIPM framework gait".to_string(),
            (None, false) => "the initial guess".to_string(),
        },
        settings.max_iterations
    );
    let outcome = match o.solver {
        PlanSolver::Sqp => prepared.solve_from(&start_point, &settings),
        PlanSolver::Ipm => prepared.solve_ipm_from(&start_point, &ipm_settings(&settings)),
    };
    let sol = outcome.solution.summary();
    let solver = o.solver.name().to_uppercase();
    eprintln!(
        "plan: {solver} {} after {} iterations in {:.2} s ({}): constraint violation {:.3e}, stationarity {:.3e}",
        outcome.solution.status(),
        sol.iterations,
        sol.wall_time_s,
        time_split(&sol),
        sol.constraint_violation,
        sol.stationarity
    );

    let last = LastIterate::of(nlp, sol.x, WORST_ROWS);
    let (points, worst) = (&last.points, &last.worst);

    let command = command_line();
    if let Ok(p) = &points {
        write_file(&o.out.join("nodes.csv"), &nodes_csv(p, &command))?;
        plan_figures::write_all(o.out, made, &spec, p).map_err(|e| CommandError::Output {
            path: o.out.display().to_string(),
            message: e.to_string(),
        })?;
    }
    let summary = PlanReport {
        problem: &problem,
        source: &source,
        spec: &spec,
        settings: &settings,
        outcome: &outcome,
        metrics: &last.metrics,
        replay: &last.replay,
        worst,
    };
    let json = summary.json(&command, start.elapsed().as_secs_f64());
    write_file(&o.out.join("summary.json"), &json)?;
    let report = match o.format {
        Format::Json => json,
        Format::Text => summary.text(o.out, points.is_ok()),
    };
    if outcome.converged() {
        return Ok(report);
    }
    print!("{report}");
    let mut msg = format!(
        "{solver} did not converge: {} after {} iterations (constraint violation {:.3e}, stationarity {:.3e}); the outputs in {} are for the last iterate. The {} most violated rows:",
        outcome.solution.status(),
        sol.iterations,
        sol.constraint_violation,
        sol.stationarity,
        o.out.display(),
        worst.len()
    );
    for (name, v) in worst {
        let _ = write!(msg, "\n  {name:<28} {v:.3e}");
    }
    Err(CommandError::Failed(msg))
}

/// The `solution` vector of an earlier run's `summary.json`, checked for length (`n`
/// variables) and finiteness; errors name `--warm-start` and the file.
fn warm_start(path: &Path, n: usize) -> Result<Vec<f64>, CommandError> {
    let bad = |why: String| CommandError::Input(format!("--warm-start {}: {why}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let values = json
        .get("solution")
        .and_then(|v| v.as_array())
        .ok_or_else(|| bad("no `solution` array (a summary.json of `stride plan`)".into()))?;
    let x: Vec<f64> = values
        .iter()
        .map(|v| v.as_f64().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("`solution` holds a non-finite or non-numeric entry".into()))?;
    if x.len() != n {
        return Err(bad(format!(
            "`solution` has {} variables, this problem {n} (the same scheme and N are needed)",
            x.len()
        )));
    }
    Ok(x)
}
