//! Problem files: TOML descriptions of a model, its parameters, the task and solver settings.
//!
//! Every table rejects unknown fields; after parsing, every number is checked for physical
//! sense, and errors name the offending field (`actuation.k_ft must be > 0, got -1`). Units are
//! SI throughout (kg, m, s, rad, N·m); angles in files are radians unless the field name ends in
//! `_deg`.

use crate::models::flat_foot::{Actuation, Geometry};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The reference gait of Section 3.5.1, embedded as the default problem.
pub const REFERENCE_GAIT: &str = include_str!("../problems/reference_gait.toml");

/// Why a problem could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Not valid TOML for the schema (unknown field, wrong type, missing field).
    #[error("{origin}: {message}")]
    Parse {
        /// File name or `<embedded>`.
        origin: String,
        /// Parser message (names the field and position).
        message: String,
    },
    /// A value is non-physical or out of range.
    #[error("{origin}: {field} {message}")]
    Invalid {
        /// File name or `<embedded>`.
        origin: String,
        /// Dotted field path.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Integration and Newton settings.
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
    /// Longest simulated step [s] before the step map gives up.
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

/// Spring, damper and torque parameters as written in a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationSpec {
    /// Frontside ankle stiffness `K_ft` [N·m/rad].
    pub k_ft: f64,
    /// Backside-to-frontside stiffness ratio `r` [-] (1: uniform ankle stiffness).
    #[serde(default = "one")]
    pub ratio: f64,
    /// Hip spring stiffness `K_h` [N·m/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub k_h: f64,
    /// Ankle damping `B_a` [N·m·s/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub b_a: f64,
    /// Hip torque `τ_hip` [N·m] applied in single support.
    pub tau_hip: f64,
}

fn one() -> f64 {
    1.0
}

impl ActuationSpec {
    /// As model parameters.
    pub fn actuation(&self) -> Actuation<f64> {
        Actuation {
            k_ft: self.k_ft,
            ratio: self.ratio,
            k_h: self.k_h,
            b_a: self.b_a,
            tau_hip: self.tau_hip,
        }
    }
}

/// Initial guess of the section state `(θ1, θ2, θ̇1)` [rad, rad, rad/s].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFootGuess {
    /// Leg 1 (front, flat foot) angle [rad].
    pub theta1: f64,
    /// Leg 2 (rear, on its toe) angle [rad].
    pub theta2: f64,
    /// Leg 1 angular velocity [rad/s].
    pub dtheta1: f64,
}

/// Record of a `stride calibrate` run, kept in the problem file it produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRecord {
    /// Method and settings, in words.
    pub method: String,
    /// Command that regenerates it.
    pub command: String,
    /// Parameters fitted (dotted names).
    pub fitted: Vec<String>,
    /// Weighted least-squares cost `½ Σ r_i²` at the optimum.
    pub cost: f64,
    /// Relative residual (ours − thesis) / thesis per target.
    pub residuals: BTreeMap<String, f64>,
    /// Optimiser iterations.
    pub iterations: usize,
}

/// A flat-foot walker problem (`model = "flat_foot"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFootProblem {
    /// Must be `"flat_foot"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Masses and lengths (defaults: Table 3.2).
    #[serde(default)]
    pub geometry: Geometry,
    /// Springs, damper and hip torque.
    pub actuation: ActuationSpec,
    /// Stance-leg angle beyond which the walker has fallen [deg].
    #[serde(default = "sixty")]
    pub fall_angle_deg: f64,
    /// Newton starting point.
    pub guess: FlatFootGuess,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// How the unknown parameters were identified, if they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationRecord>,
    /// A parameter study (`stride sweep`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<crate::studies::sweep::SweepSpec>,
    /// A design optimisation (`stride optimise`); defaults apply without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimise: Option<crate::studies::optimise::OptimiseSpec>,
}

fn sixty() -> f64 {
    60.0
}

/// Guess for the simplest walker's section state `(θ, θ̇)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplestGuess {
    /// Stance-leg angle from the slope normal right after heel strike [rad].
    pub theta: f64,
    /// Its rate [rad/s, in units of √(g/l)].
    pub dtheta: f64,
}

/// The simplest walking model of Garcia et al. (1998) (`model = "simplest_walker"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplestProblem {
    /// Must be `"simplest_walker"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Slope angle γ [rad].
    pub slope: f64,
    /// Newton starting point.
    pub guess: SimplestGuess,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
}

/// Any problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// Chapter 3 walker.
    FlatFoot(Box<FlatFootProblem>),
    /// Garcia's simplest walker.
    Simplest(SimplestProblem),
}

impl Problem {
    /// Parses and validates TOML text; `origin` names it in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Problem, ProblemError> {
        let parse = |message: String| ProblemError::Parse {
            origin: origin.to_string(),
            message,
        };
        let value: toml::Table = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
        let model = match value.get("model") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(_) => return Err(parse("field `model` must be a string".into())),
            None => {
                return Err(parse(
                    "missing field `model` (\"flat_foot\" or \"simplest_walker\")".into(),
                ))
            }
        };
        let problem = match model.as_str() {
            "flat_foot" => Problem::FlatFoot(Box::new(
                toml::from_str(text).map_err(|e| parse(e.to_string()))?,
            )),
            "simplest_walker" => {
                Problem::Simplest(toml::from_str(text).map_err(|e| parse(e.to_string()))?)
            }
            other => {
                return Err(parse(format!(
                    "unknown model `{other}` (expected \"flat_foot\" or \"simplest_walker\")"
                )))
            }
        };
        problem
            .validate()
            .map_err(|(field, message)| ProblemError::Invalid {
                origin: origin.to_string(),
                field,
                message,
            })?;
        Ok(problem)
    }

    /// Reads a file, or the embedded reference gait when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Problem, ProblemError> {
        match path {
            None => Problem::from_toml(REFERENCE_GAIT, "<embedded reference_gait.toml>"),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| ProblemError::Io {
                    path: p.display().to_string(),
                    source,
                })?;
                Problem::from_toml(&text, &p.display().to_string())
            }
        }
    }

    /// Solver settings of either model.
    pub fn solver(&self) -> &SolverSpec {
        match self {
            Problem::FlatFoot(p) => &p.solver,
            Problem::Simplest(p) => &p.solver,
        }
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = Checker::default();
        match self {
            Problem::FlatFoot(p) => {
                let g = &p.geometry;
                for (name, v) in [
                    ("hip_mass", g.hip_mass),
                    ("leg_mass", g.leg_mass),
                    ("foot_mass", g.foot_mass),
                    ("leg_length", g.leg_length),
                    ("ankle_to_toe", g.ankle_to_toe),
                    ("ankle_to_heel", g.ankle_to_heel),
                    ("ankle_height", g.ankle_height),
                    ("gravity", g.gravity),
                ] {
                    c.positive(&format!("geometry.{name}"), v);
                }
                c.range("geometry.leg_com", g.leg_com, 0.0, g.leg_length);
                c.range("geometry.foot_com", g.foot_com, 0.0, g.ankle_to_toe);
                let a = &p.actuation;
                c.positive("actuation.k_ft", a.k_ft);
                c.positive("actuation.ratio", a.ratio);
                c.non_negative("actuation.k_h", a.k_h);
                c.non_negative("actuation.b_a", a.b_a);
                c.finite("actuation.tau_hip", a.tau_hip);
                c.range("fall_angle_deg", p.fall_angle_deg, 1.0, 89.0);
                c.range("guess.theta1", p.guess.theta1, -1.5, 1.5);
                c.range("guess.theta2", p.guess.theta2, -1.5, 1.5);
                c.finite("guess.dtheta1", p.guess.dtheta1);
                if let Some(spec) = &p.optimise {
                    if let Err((field, message)) = spec.validate() {
                        c.fail(&field, message);
                    }
                }
                if let Some(spec) = &p.sweep {
                    if let Err((field, message)) = crate::studies::sweep::Grid::new(spec) {
                        c.fail(&field, message);
                    }
                }
            }
            Problem::Simplest(p) => {
                c.range("slope", p.slope, 0.0, 0.1);
                c.range("guess.theta", p.guess.theta, 0.0, 1.0);
                c.finite("guess.dtheta", p.guess.dtheta);
            }
        }
        let s = self.solver();
        c.range("solver.rtol", s.rtol, 1e-14, 1e-3);
        c.range("solver.atol", s.atol, 1e-16, 1e-3);
        c.range("solver.newton_tol", s.newton_tol, 1e-15, 1e-2);
        c.positive("solver.max_step_time", s.max_step_time);
        if s.max_iterations == 0 {
            c.fail("solver.max_iterations", "must be at least 1".into());
        }
        c.result()
    }
}

/// Collects the first validation failure.
#[derive(Default)]
struct Checker {
    first: Option<(String, String)>,
}

impl Checker {
    fn fail(&mut self, field: &str, message: String) {
        if self.first.is_none() {
            self.first = Some((field.to_string(), message));
        }
    }
    fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(field, format!("must be a finite number, got {v}"));
            return false;
        }
        true
    }
    fn positive(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v <= 0.0 {
            self.fail(field, format!("must be > 0, got {v}"));
        }
    }
    fn non_negative(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v < 0.0 {
            self.fail(field, format!("must be ≥ 0, got {v}"));
        }
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(field, v) && !(lo..=hi).contains(&v) {
            self.fail(field, format!("must lie in [{lo}, {hi}], got {v}"));
        }
    }
    fn result(self) -> Result<(), (String, String)> {
        match self.first {
            None => Ok(()),
            Some(e) => Err(e),
        }
    }
}
