//! Gait planning for the five-link biped (Chapter 2): the direct-collocation NLP solved by our
//! SQP (QP subproblems on Clarabel) or the interior-point method, as `stride plan` runs it, and
//! the thesis's GCIPM framework (`stride plan --method gcipm`).

use crate::errors;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::time::Instant;
use stride::check::FieldError;
use stride::planning::gcipm::{self as framework, nlp_start};
use stride::planning::last_iterate::{LastIterate, WORST_ROWS};
use stride::planning::metrics::Point;
use stride::planning::{ipm_settings, prepare, Objective, PlanSolver, Scheme};
use stride::problem::{plan_file_field, PlanOverrides, PlanProblem, FIVE_LINK_CH2_ORIGIN};
use stride::report::gcipm::{summary_json, FrameworkRun};
use stride::report::plan::{derived, PlanReport, DERIVED_COLUMNS};

/// The `command` named in the summaries (the CLI writes its command line there).
const MADE_BY: &str = "stride.plan (Python)";

/// A validated gait-planning problem (`model = "five_link"`).
#[pyclass(name = "PlanProblem", module = "stride._native", frozen)]
pub struct NativePlanProblem {
    problem: PlanProblem,
    origin: String,
}

#[pymethods]
impl NativePlanProblem {
    /// The thesis's Chapter 2 case (`problems/five_link_ch2.toml`, what `stride plan` plans
    /// without a file).
    #[staticmethod]
    fn default() -> Self {
        NativePlanProblem {
            problem: PlanProblem::load(None).expect("the embedded five-link problem is valid"),
            origin: FIVE_LINK_CH2_ORIGIN.into(),
        }
    }

    /// Parses and validates the text of a planning problem; `origin` names it in messages.
    #[staticmethod]
    fn from_text(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        PlanProblem::from_toml(text, origin)
            .map(|problem| NativePlanProblem {
                problem,
                origin: origin.into(),
            })
            .map_err(|e| errors::problem(py, e))
    }

    /// Reads and validates a planning problem file.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        PlanProblem::load(Some(&path))
            .map(|problem| NativePlanProblem {
                problem,
                origin: path.display().to_string(),
            })
            .map_err(|e| errors::problem(py, e))
    }

    /// Where the problem came from.
    #[getter]
    fn origin(&self) -> &str {
        &self.origin
    }

    /// The problem as a dict laid out like its file.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pythonize::pythonize(py, &self.problem).map_err(errors::conversion)
    }
}

/// The collocation points as columns: `kind` (node/mid), `k`, `t` [s], `theta`, `dtheta`,
/// `tau` (rows of link angles [rad], rates [rad/s], torques [N·m]) and [`DERIVED_COLUMNS`].
fn columns<'py>(py: Python<'py>, points: &[Point]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let kind: Vec<&str> = points
        .iter()
        .map(|p| if p.midpoint { "mid" } else { "node" })
        .collect();
    out.set_item("kind", kind)?;
    out.set_item("k", points.iter().map(|p| p.k).collect::<Vec<_>>())?;
    out.set_item("t", points.iter().map(|p| p.t).collect::<Vec<_>>())?;
    out.set_item(
        "theta",
        points.iter().map(|p| p.theta.to_vec()).collect::<Vec<_>>(),
    )?;
    out.set_item(
        "dtheta",
        points.iter().map(|p| p.omega.to_vec()).collect::<Vec<_>>(),
    )?;
    out.set_item(
        "tau",
        points.iter().map(|p| p.tau.to_vec()).collect::<Vec<_>>(),
    )?;
    let derived: Vec<[f64; 9]> = points.iter().map(derived).collect();
    for (i, name) in DERIVED_COLUMNS.iter().enumerate() {
        out.set_item(*name, derived.iter().map(|d| d[i]).collect::<Vec<_>>())?;
    }
    Ok(out)
}

/// What a planning run returns: `summary.json`'s text, the collocation points as columns (or
/// `None` when the last iterate could not be evaluated), and whether the solver converged.
type PlanReturn<'py> = (String, Option<Bound<'py, PyDict>>, bool);

/// Plans one periodic step as `stride plan` does, with the GIL released while the solver runs.
/// `start`: `None` (the benchmark's initial guess), `"gcipm"` (the framework's gait) or a
/// vector of every NLP variable (a `summary.json`'s `solution`).
#[pyfunction]
#[pyo3(signature = (problem, nodes=None, scheme=None, objective=None, clearance_profile=None, max_iterations=None, solver=None, start=None))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    problem: &NativePlanProblem,
    nodes: Option<usize>,
    scheme: Option<&str>,
    objective: Option<&str>,
    clearance_profile: Option<f64>,
    max_iterations: Option<usize>,
    solver: Option<&str>,
    start: Option<Bound<'py, PyAny>>,
) -> PyResult<PlanReturn<'py>> {
    let began = Instant::now();
    let origin = &problem.origin;
    let overrides = PlanOverrides {
        nodes,
        scheme: errors::choice::<Scheme>(py, "scheme", scheme, "\"trap\" or \"hs\"")?,
        objective: errors::choice::<Objective>(
            py,
            "objective",
            objective,
            "\"cot\" or \"torque2\"",
        )?,
        clearance_profile,
        max_iterations,
    };
    let solver: PlanSolver =
        errors::choice(py, "solver", solver, "\"sqp\" or \"ipm\"")?.unwrap_or_default();
    let (spec, settings) =
        problem
            .problem
            .configured(&overrides)
            .map_err(|FieldError { field, message }| {
                let name = match field.as_str() {
                    "clearance_profile.fraction" if clearance_profile.is_some() => {
                        "clearance_profile".to_string()
                    }
                    "nodes" | "max_iterations" => field.clone(),
                    _ => plan_file_field(&field),
                };
                errors::input(py, format!("{origin}: {name} {message}"), Some(&name))
            })?;
    let prepared = prepare(&spec).map_err(|e| errors::library(py, origin, e))?;
    let nlp = &prepared.nlp;
    let x0: Vec<f64> = match start {
        None => prepared.initial_guess.clone(),
        Some(s) if s.extract::<String>().is_ok_and(|t| t == "gcipm") => {
            nlp_start(nlp, &problem.problem.framework_for(&spec))
                .map_err(|e| errors::library(py, origin, e))?
        }
        Some(s) => {
            let x: Vec<f64> = s.extract().map_err(|_| {
                errors::input(
                    py,
                    "start must be None, \"gcipm\" or a vector of floats",
                    Some("start"),
                )
            })?;
            if x.len() != nlp.num_variables() || x.iter().any(|v| !v.is_finite()) {
                return Err(errors::input(
                    py,
                    format!(
                        "start has {} values (finite ones needed), this problem {} variables (the same scheme and nodes are needed)",
                        x.len(),
                        nlp.num_variables()
                    ),
                    Some("start"),
                ));
            }
            x
        }
    };
    // The NLP caches its last evaluation (not `Sync`): it moves to the solving thread and back.
    let sqp = settings.clone();
    let (prepared, outcome) = py.detach(move || {
        let outcome = match solver {
            PlanSolver::Sqp => prepared.solve_from(&x0, &sqp),
            PlanSolver::Ipm => prepared.solve_ipm_from(&x0, &ipm_settings(&sqp)),
        };
        (prepared, outcome)
    });
    let nlp = &prepared.nlp;
    let last = LastIterate::of(nlp, outcome.solution.summary().x, WORST_ROWS);
    let report = PlanReport {
        problem: &problem.problem,
        source: origin,
        spec: &spec,
        settings: &settings,
        outcome: &outcome,
        metrics: &last.metrics,
        replay: &last.replay,
        worst: &last.worst,
    };
    let json = report.json(MADE_BY, began.elapsed().as_secs_f64());
    let points = last
        .points
        .as_ref()
        .ok()
        .map(|p| columns(py, p))
        .transpose()?;
    Ok((json, points, outcome.converged()))
}

/// Plans the step with the thesis's GCIPM framework (`nodes`: its BVP's intervals, `None` for
/// the file's), GIL released. Returns `summary.json`'s text and the points as columns; a
/// framework that finds no gait raises `SolverError`.
#[pyfunction]
#[pyo3(signature = (problem, nodes=None))]
pub fn gcipm<'py>(
    py: Python<'py>,
    problem: &NativePlanProblem,
    nodes: Option<usize>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let began = Instant::now();
    let origin = &problem.origin;
    let spec = problem
        .problem
        .framework_with(nodes)
        .map_err(|e| errors::input(py, format!("{origin}: nodes {}", e.message), Some("nodes")))?;
    let gait = py
        .detach(|| framework::plan(&spec))
        .map_err(|e| errors::library(py, origin, e))?;
    let run = FrameworkRun::of(&problem.problem, origin, gait)
        .map_err(|e| errors::library(py, origin, e))?;
    let json = summary_json(&run, MADE_BY, began.elapsed().as_secs_f64());
    Ok((json, columns(py, &run.gait.points)?))
}
