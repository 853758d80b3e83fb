//! `stride._native`: the Rust side of the Python package `stride`.
//!
//! It is deliberately thin: each function takes a validated problem (a [`problem::NativeProblem`]
//! built from a problem file's text, a path or a shipped name), calls the same library function
//! as the `stride` command, and returns what that function returns as Python objects through
//! serde ([`pythonize`]), so numbers arrive bit for bit as the CLI's JSON writes them. The
//! Python side (`python/stride/*.py`) turns them into numpy arrays and result classes, and
//! defines the exceptions raised here ([`errors`]).
//!
//! Every long computation releases the GIL (`Python::detach`), and no Rust panic crosses into
//! Python: PyO3 turns one into `pyo3_runtime.PanicException`, and the library reports failures
//! as values that become `stride.SolverError`.

use pyo3::prelude::*;

mod errors;
mod optimise;
mod plan;
mod problem;
mod shipped;
mod simulate;
mod sweep;
mod thesis;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<problem::NativeProblem>()?;
    m.add_class::<plan::NativePlanProblem>()?;
    m.add_function(wrap_pyfunction!(shipped::shipped_problems, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(optimise::optimise, m)?)?;
    m.add_function(wrap_pyfunction!(thesis::thesis_tables_3_3_3_4, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(plan::gcipm, m)?)?;
    Ok(())
}
