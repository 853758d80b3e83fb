//! `FlatFootWalker.simulate`: a walk of the Chapter 3 walker from the problem's guess, sampled
//! as `stride simulate` samples it (every [`DT`] seconds, with the contact forces), and its
//! event log.

use crate::errors;
use crate::problem::NativeProblem;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pythonize::pythonize;
use stride::report::simulation::{sampled_walk, DT};
use stride::studies::limit_cycle::{sim_settings, walker};

/// The names of the generalized coordinates, in the order of `q` and `qdot`.
const COORDINATES: [&str; 6] = ["x_h", "y_h", "theta1", "theta2", "theta_f1", "theta_f2"];

/// Walks `steps` steps from the problem's guess (GIL released). A dict: `t`, `q`, `qdot`,
/// `posture`, `normal` per sample; `events` (each with its `step`, from 1); `steps`
/// completed; `failure` (the message of the failure that ended the walk, or `None`).
#[pyfunction]
pub fn simulate<'py>(
    py: Python<'py>,
    problem: &NativeProblem,
    steps: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let p = problem.flat_foot(py, "simulate")?;
    if steps == 0 {
        return Err(errors::input(py, "steps must be at least 1", Some("steps")));
    }
    let (samples, walk) = py.detach(|| {
        let w = walker(&p.spec);
        sampled_walk(
            &w,
            &p.spec.guess.state(),
            steps,
            &sim_settings(&p.spec.solver),
        )
    });
    let out = PyDict::new(py);
    out.set_item("coordinates", COORDINATES.to_vec())?;
    out.set_item("dt", DT)?;
    out.set_item("t", samples.iter().map(|s| s.t).collect::<Vec<_>>())?;
    out.set_item(
        "q",
        samples.iter().map(|s| s.q.to_vec()).collect::<Vec<_>>(),
    )?;
    out.set_item(
        "qdot",
        samples.iter().map(|s| s.qdot.to_vec()).collect::<Vec<_>>(),
    )?;
    out.set_item(
        "posture",
        samples
            .iter()
            .map(|s| s.posture.as_str())
            .collect::<Vec<_>>(),
    )?;
    out.set_item(
        "normal",
        samples
            .iter()
            .map(|s| s.normal.to_vec())
            .collect::<Vec<_>>(),
    )?;
    let events = pyo3::types::PyList::empty(py);
    for (k, step) in walk.steps.iter().enumerate() {
        for e in &step.events {
            let record = pythonize(py, e).map_err(errors::conversion)?;
            record.set_item("step", k + 1)?;
            events.append(record)?;
        }
    }
    out.set_item("events", events)?;
    out.set_item("steps", walk.steps.len())?;
    out.set_item("failure", walk.failure.as_ref().map(|f| f.to_string()))?;
    Ok(out)
}
