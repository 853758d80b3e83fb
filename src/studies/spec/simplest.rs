//! The simplest walking model of Garcia et al. (1998) as a study sees it.

use super::SolverSpec;
use crate::check::{Checker, FieldError};
use serde::{Deserialize, Serialize};

/// Guess for the simplest walker's section state `(θ, θ̇)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplestGuess {
    /// Stance-leg angle from the slope normal right after heel strike \[rad\].
    pub theta: f64,
    /// Its rate [rad/s, in units of √(g/l)].
    pub dtheta: f64,
}

/// The simplest walker: its slope, the Newton guess and the solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SimplestSpec {
    /// Slope angle γ \[rad\].
    pub slope: f64,
    /// Newton starting point.
    pub guess: SimplestGuess,
    /// Solver settings.
    pub solver: SolverSpec,
}

impl SimplestSpec {
    /// Physical checks; `Err(FieldError)` names the first offending field.
    pub fn validate(&self) -> Result<(), FieldError> {
        let mut c = Checker::default();
        c.range("slope", self.slope, 0.0, 0.1);
        c.range("guess.theta", self.guess.theta, 0.0, 1.0);
        c.finite("guess.dtheta", self.guess.dtheta);
        self.solver.check(&mut c);
        c.result()
    }
}
