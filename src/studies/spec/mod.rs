//! What a study runs on: the walker's parameters, the Newton guess and the solver settings,
//! as typed values with their physical checks.
//!
//! These are the domain types of the walker studies. A problem file (`crate::problem`, the
//! layer above) reads into them and adds what only a file has (its `model` tag, a title, the
//! study tables); studies never see the file. Every spec has a `validate` that names the first
//! offending field as a problem file spells it (`actuation.k_ft`), so a variant a study
//! generates (a sweep point, an optimiser's trial design) is checked exactly like a file.
//! Units are SI (kg, m, s, rad, N·m) unless a field name says otherwise (`_deg`).

pub mod flat_foot;
pub mod kneed;
pub mod simplest;

pub use flat_foot::{ActuationSpec, FlatFootGuess, FlatFootSpec};
pub use kneed::KneedSpec;
pub use simplest::{SimplestGuess, SimplestSpec};

use crate::check::Checker;
use serde::{Deserialize, Serialize};

/// Integration and Newton settings of a walker study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// Relative tolerance of the Runge–Kutta integrator.
    pub rtol: f64,
    /// Absolute tolerance of the integrator.
    pub atol: f64,
    /// Newton convergence threshold on `|Δu|∞`.
    pub newton_tol: f64,
    /// Newton iteration limit.
    pub max_iterations: usize,
    /// Longest simulated step \[s\] before the step map gives up.
    pub max_step_time: f64,
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: 1e-12,
            newton_tol: 1e-10,
            max_iterations: 30,
            max_step_time: 10.0,
        }
    }
}

impl SolverSpec {
    /// The solver-table checks shared by every walker model.
    pub(crate) fn check(&self, c: &mut Checker) {
        c.range("solver.rtol", self.rtol, 1e-14, 1e-3);
        c.range("solver.atol", self.atol, 1e-16, 1e-3);
        c.range("solver.newton_tol", self.newton_tol, 1e-15, 1e-2);
        c.positive("solver.max_step_time", self.max_step_time);
        if self.max_iterations == 0 {
            c.fail("solver.max_iterations", "must be at least 1".into());
        }
    }
}
