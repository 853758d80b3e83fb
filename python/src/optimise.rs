//! `stride.optimise`: the design optimisation of `stride optimise` (the Chapter 3 walker's
//! ankle and hip stiffness for the cost of transport, speed or stability; or a kneed walker's
//! series-elastic hip), returning the document `optimum.json` holds.

use crate::errors;
use crate::problem::NativeProblem;
use pyo3::prelude::*;
use std::time::Instant;
use stride::problem::Problem;
use stride::report::{optimise as flat_report, optimise_kneed as kneed_report};
use stride::studies::optimise::{restrict_variables, Objective};
use stride::studies::{kneed_optimise, optimise as flat_optimise};

/// The `command` named in the optimum document (the CLI writes its command line there).
const MADE_BY: &str = "stride.optimise (Python)";

/// Optimises the problem's design (`objective`: `"cot"`, `"speed"`, `"stability"`, or `None`
/// for the problem's own; `variables`: a subset of the problem's design variables). Returns the
/// JSON text of `optimum.json` and whether the best design meets the constraints (the CLI
/// exits with status 1 when it does not). `progress(message)` receives the optimiser's progress lines,
/// called from its worker threads with the GIL taken for the call.
#[pyfunction]
#[pyo3(signature = (problem, objective=None, variables=None, progress=None))]
pub fn optimise(
    py: Python<'_>,
    problem: &NativeProblem,
    objective: Option<&str>,
    variables: Option<Vec<String>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, bool)> {
    let objective: Option<Objective> = errors::choice(
        py,
        "objective",
        objective,
        "\"cot\", \"speed\" or \"stability\"",
    )?;
    let report = |message: &str| {
        if let Some(callback) = &progress {
            Python::attach(|py| {
                if let Err(e) = callback.call1(py, (message,)) {
                    e.write_unraisable(py, Some(callback.bind(py)));
                }
            });
        }
    };
    let restrict = |list: &mut Vec<flat_optimise::Variable>| match &variables {
        Some(keep) => restrict_variables(list, keep)
            .map_err(|e| errors::input(py, e.message, Some("variables"))),
        None => Ok(()),
    };
    let start = Instant::now();
    match &problem.problem {
        Problem::FlatFoot(p) => {
            let mut spec = p.optimise.clone().unwrap_or_default();
            restrict(&mut spec.variables)?;
            let objective = objective.unwrap_or(spec.objective);
            let opt = py
                .detach(|| flat_optimise::optimise(&p.spec, &spec, objective, &report))
                .map_err(|e| errors::library(py, &problem.origin, e))?;
            let wall = start.elapsed().as_secs_f64();
            Ok((
                flat_report::optimum_json(&opt, objective, &spec, MADE_BY, wall),
                opt.best.feasible,
            ))
        }
        Problem::Kneed(k) => {
            k.spec
                .require_round_feet("optimise")
                .map_err(|e| errors::library(py, &problem.origin, e))?;
            let mut spec = k.optimise.clone().unwrap_or_default();
            restrict(&mut spec.variables)?;
            let objective = objective.unwrap_or(spec.objective);
            let opt = py
                .detach(|| kneed_optimise::optimise(&k.spec, &spec, objective, &report))
                .map_err(|e| errors::library(py, &problem.origin, e))?;
            let wall = start.elapsed().as_secs_f64();
            Ok((
                kneed_report::optimum_json(&spec, objective, &opt, MADE_BY, wall),
                opt.best.feasible,
            ))
        }
        Problem::Simplest(_) => Err(errors::input(
            py,
            format!(
                "{}: optimise needs a flat_foot problem (the Chapter 3 walker) or a kneed walker with a series-elastic hip (the Chapter 4 prototype)",
                problem.origin
            ),
            Some("model"),
        )),
    }
}
