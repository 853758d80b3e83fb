//! A validated problem of any limit-cycle walker (flat-foot, simplest, kneed), built from a
//! problem file's text, a path, a shipped name or the embedded reference gait, and the
//! limit-cycle study the `stride limit-cycle` command runs on it.

use crate::errors::{self, Failure};
use crate::shipped;
use pyo3::prelude::*;
use pythonize::pythonize;
use std::path::PathBuf;
use stride::problem::Problem;
use stride::studies::{kneed_optimise, sweep};

/// A validated walker problem (`stride._native.Problem`): the library's [`Problem`] and the
/// origin that names it in messages.
#[pyclass(name = "Problem", module = "stride._native", frozen)]
pub struct NativeProblem {
    /// The problem.
    pub problem: Problem,
    /// File path, shipped name or `<embedded …>`.
    pub origin: String,
}

impl NativeProblem {
    /// The flat-foot problem, or `InputError` naming what `what` needs.
    pub fn flat_foot(
        &self,
        py: Python<'_>,
        what: &str,
    ) -> PyResult<&stride::problem::FlatFootProblem> {
        match &self.problem {
            Problem::FlatFoot(p) => Ok(p),
            _ => Err(errors::input(
                py,
                format!(
                    "{}: {what} needs a flat_foot problem (the Chapter 3 walker), not `{}`",
                    self.origin,
                    self.model()
                ),
                Some("model"),
            )),
        }
    }

    fn parse(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        Problem::from_toml(text, origin)
            .map(|problem| NativeProblem {
                problem,
                origin: origin.to_string(),
            })
            .map_err(|e| errors::problem(py, e))
    }
}

#[pymethods]
impl NativeProblem {
    /// Parses and validates the text of a problem file; `origin` names it in messages.
    #[staticmethod]
    fn from_text(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        Self::parse(py, text, origin)
    }

    /// Reads and validates a problem file.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Problem::load(Some(&path))
            .map(|problem| NativeProblem {
                problem,
                origin: path.display().to_string(),
            })
            .map_err(|e| errors::problem(py, e))
    }

    /// A problem file shipped with stride, by name (`"prototype"`, `"stiffness_ratio"`).
    #[staticmethod]
    fn shipped(py: Python<'_>, name: &str) -> PyResult<Self> {
        let text = shipped::text(name).ok_or_else(|| {
            errors::input(
                py,
                format!(
                    "no shipped problem `{name}` (shipped: {})",
                    shipped::names().join(", ")
                ),
                None,
            )
        })?;
        Self::parse(py, text, &format!("<shipped {name}.toml>"))
    }

    /// The embedded reference gait (what `stride limit-cycle` solves without a file).
    #[staticmethod]
    fn reference() -> Self {
        NativeProblem {
            problem: Problem::load(None).expect("the embedded reference gait is valid"),
            origin: "<embedded reference_gait.toml>".into(),
        }
    }

    /// `"flat_foot"`, `"simplest_walker"` or `"kneed"`.
    #[getter]
    fn model(&self) -> &'static str {
        match self.problem {
            Problem::FlatFoot(_) => "flat_foot",
            Problem::Simplest(_) => "simplest_walker",
            Problem::Kneed(_) => "kneed",
        }
    }

    /// Where the problem came from.
    #[getter]
    fn origin(&self) -> &str {
        &self.origin
    }

    /// The problem as a dict laid out like its file.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.problem {
            Problem::FlatFoot(p) => pythonize(py, p.as_ref()),
            Problem::Simplest(p) => pythonize(py, p),
            Problem::Kneed(p) => pythonize(py, p.as_ref()),
        }
        .map_err(errors::conversion)
    }

    /// The dotted names of the parameters [`with_values`](Self::with_values) can set.
    fn parameter_names(&self) -> Vec<&'static str> {
        match self.problem {
            Problem::FlatFoot(_) => sweep::PARAMETERS.to_vec(),
            Problem::Simplest(_) => vec!["slope"],
            Problem::Kneed(_) => kneed_optimise::PARAMETERS.iter().map(|(n, _)| *n).collect(),
        }
    }

    /// The value of a parameter by dotted name (`NaN` where a kneed walker lacks the part).
    fn get(&self, py: Python<'_>, name: &str) -> PyResult<f64> {
        if !self.parameter_names().contains(&name) {
            return Err(self.unknown(py, name));
        }
        Ok(match &self.problem {
            Problem::FlatFoot(p) => sweep::get_parameter(&p.spec, name).unwrap_or(f64::NAN),
            Problem::Simplest(p) => p.spec.slope,
            Problem::Kneed(p) => kneed_optimise::file_value(&p.spec, name),
        })
    }

    /// A copy with the parameters set, checked as a problem file is (an `InputError` names the
    /// first invalid field).
    fn with_values(&self, py: Python<'_>, values: Vec<(String, f64)>) -> PyResult<Self> {
        let mut problem = self.problem.clone();
        for (name, v) in &values {
            if !self.parameter_names().contains(&name.as_str()) {
                return Err(self.unknown(py, name));
            }
            let set: Result<(), stride::Error> = match &mut problem {
                Problem::FlatFoot(p) => {
                    sweep::set_parameter(&mut p.spec, name, *v).map_err(Into::into)
                }
                Problem::Simplest(p) => {
                    p.spec.slope = *v;
                    Ok(())
                }
                Problem::Kneed(p) => {
                    kneed_optimise::set_parameter(&mut p.spec, name, *v).map_err(Into::into)
                }
            };
            // A known name the walker cannot take (a kneed walker without a hip table).
            set.map_err(|e| errors::input(py, e.to_string(), Some(name)))?;
        }
        problem
            .check(&self.origin)
            .map_err(|e| errors::problem(py, e))?;
        Ok(NativeProblem {
            problem,
            origin: self.origin.clone(),
        })
    }

    /// The limit cycle from the problem's guess: the report `stride limit-cycle --format json`
    /// writes, as a dict. The GIL is released while Newton runs; a solve that finds no cycle
    /// raises `SolverError` with the report attached.
    fn limit_cycle<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let report = py.detach(|| self.problem.limit_cycle());
        let dict = pythonize(py, &report).map_err(errors::conversion)?;
        if report.converged {
            return Ok(dict);
        }
        let last = pythonize(py, &report.fixed_point).map_err(errors::conversion)?;
        Err(errors::solver(
            py,
            Failure {
                message: format!(
                    "{}: no limit cycle: {} after {} Newton iterations (residual {:.3e})",
                    self.origin, report.status, report.newton_iterations, report.residual
                ),
                status: report.status.to_string(),
                iterations: Some(report.newton_iterations),
                residual: Some(report.residual),
                last_iterate: Some(last),
                report: Some(dict),
            },
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "<stride._native.Problem {} from {}>",
            self.model(),
            self.origin
        )
    }
}

impl NativeProblem {
    /// `InputError` for a parameter name the model does not have, listing those it has.
    fn unknown(&self, py: Python<'_>, name: &str) -> PyErr {
        errors::input(
            py,
            format!(
                "unknown parameter `{name}` for a {} walker (known: {})",
                self.model(),
                self.parameter_names().join(", ")
            ),
            Some(name),
        )
    }
}
