//! stride as a library: the passive flat-foot walker of Chapter 3 with typed parameters, its
//! limit cycle and Floquet multipliers, and one-parameter sweeps, without problem-file types or
//! the CLI.
//!
//! Everything is built on the study code ([`crate::studies::limit_cycle`],
//! [`crate::studies::sweep`]) and validated by the same checks as a problem file
//! ([`Problem::check`]), so an invalid value is an [`Error`] naming the field as a file would
//! spell it (`actuation.k_ft must be > 0, got 0`).
//!
//! Units are SI (kg, m, s, rad, N·m); the section state is `(θ1, θ2, θ̇1)` right after the
//! trailing foot's toe lifts off, as in [`crate::hybrid::step_map`].
//!
//! ```no_run
//! use stride::walker::{FlatFootWalker, Parameter};
//!
//! // The reference gait of Section 3.5.1 with a stiffer ankle.
//! let walker = FlatFootWalker::builder().k_ft(0.25).build()?;
//! let cycle = walker.limit_cycle()?;
//! println!("fixed point {:?}, stable: {}", cycle.state, cycle.is_stable());
//! for z in &cycle.floquet_multipliers {
//!     println!("multiplier {z} (|λ| = {:.4})", z.norm());
//! }
//! let sweep = walker.sweep(Parameter::KFt).values([0.25, 0.3]).run()?;
//! for p in &sweep.points {
//!     println!("K_ft = {}: {:?}", p.value, p.status);
//! }
//! # Ok::<(), stride::walker::Error>(())
//! ```

use crate::check::FieldError;
use crate::gait::GaitMetrics;
use crate::hybrid::step_map::FlatFootMap;
use crate::hybrid::Failure;
use crate::hybrid::ReturnMap;
use crate::models::flat_foot::{Actuation, Geometry};
use crate::problem::{FlatFootProblem, Problem, ProblemError, REFERENCE_GAIT};
use crate::studies::limit_cycle::{self, LimitCycleStatus, Metrics, UnknownName, FLAT_FOOT_STATES};
use crate::studies::spec::{FlatFootGuess, SolverSpec};
use crate::studies::sweep::{self, AxisSpec, Grid, PointResult, SweepSpec, PARAMETERS};
use nalgebra::Complex;
use std::sync::Mutex;

/// How the library names a walker built in code in validation messages.
const BUILDER_ORIGIN: &str = "walker";

/// Why a walker could not be built, or a study found no result.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value failed the problem checks; the message names the field and the value.
    #[error(transparent)]
    Invalid(#[from] ProblemError),
    /// A parameter name that [`Parameter::from_name`] does not know.
    #[error("unknown parameter `{name}` (known: {})", PARAMETERS.join(", "))]
    UnknownParameter {
        /// The name asked for.
        name: String,
    },
    /// A section-state name that a limit-cycle report does not hold.
    #[error(transparent)]
    UnknownName(#[from] UnknownName),
    /// Newton–Poincaré found no limit cycle from the guess.
    #[error("no limit cycle: {status} ({iterations} Newton iterations, residual {residual:.2e})")]
    NoLimitCycle {
        /// Why (typed; its text is the CLI's `status`).
        status: LimitCycleStatus,
        /// Newton iterations spent.
        iterations: usize,
        /// `‖f(u) − u‖∞` at the last iterate.
        residual: f64,
    },
    /// One step of the walker could not be simulated (fall, running, contact or integration).
    #[error("step map: {0}")]
    Step(#[from] Failure),
}

/// The section state `(θ1, θ2, θ̇1)` of the flat-foot walker: leg 1 (front, flat foot) and
/// leg 2 (rear, on its toe) angles from the vertical \[rad\] and leg 1's rate [rad/s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionState {
    /// Leg 1 angle θ1 \[rad\].
    pub theta1: f64,
    /// Leg 2 angle θ2 \[rad\].
    pub theta2: f64,
    /// Leg 1 angular velocity θ̇1 [rad/s].
    pub dtheta1: f64,
}

impl SectionState {
    /// `[θ1, θ2, θ̇1]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.theta1, self.theta2, self.dtheta1]
    }

    /// From `[θ1, θ2, θ̇1]`.
    pub fn from_array(u: [f64; 3]) -> Self {
        SectionState {
            theta1: u[0],
            theta2: u[1],
            dtheta1: u[2],
        }
    }
}

/// A model parameter that may be set by name or swept (the names of [`PARAMETERS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// Frontside ankle stiffness `K_ft` [N·m/rad] (`actuation.k_ft`).
    KFt,
    /// Backside-to-frontside ankle stiffness ratio `r` [-] (`actuation.ratio`).
    Ratio,
    /// Hip spring stiffness `K_h` [N·m/rad] (`actuation.k_h`).
    KH,
    /// Ankle damping `B_a` [N·m·s/rad] (`actuation.b_a`).
    BA,
    /// Hip torque in single support `τ_hip` [N·m] (`actuation.tau_hip`).
    TauHip,
    /// Ankle-to-toe length `l_f` \[m\] (`geometry.ankle_to_toe`).
    AnkleToToe,
    /// Ankle-to-heel length `l_b` \[m\] (`geometry.ankle_to_heel`).
    AnkleToHeel,
    /// Foot mass `m_f` \[kg\] (`geometry.foot_mass`).
    FootMass,
    /// Hip mass `m_h` \[kg\] (`geometry.hip_mass`).
    HipMass,
}

impl Parameter {
    /// Every parameter, in the order of [`PARAMETERS`].
    pub const ALL: [Parameter; 9] = [
        Parameter::KFt,
        Parameter::Ratio,
        Parameter::KH,
        Parameter::BA,
        Parameter::TauHip,
        Parameter::AnkleToToe,
        Parameter::AnkleToHeel,
        Parameter::FootMass,
        Parameter::HipMass,
    ];

    /// The dotted name used in problem files (`"actuation.k_ft"`).
    pub fn name(self) -> &'static str {
        PARAMETERS[self as usize]
    }

    /// The parameter of a dotted name; an error listing the known names otherwise.
    ///
    /// ```
    /// use stride::walker::Parameter;
    /// assert_eq!(Parameter::from_name("actuation.k_ft").unwrap(), Parameter::KFt);
    /// assert!(Parameter::from_name("actuation.kft").unwrap_err().to_string().contains("actuation.k_ft"));
    /// ```
    pub fn from_name(name: &str) -> Result<Parameter, Error> {
        Parameter::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| Error::UnknownParameter {
                name: name.to_string(),
            })
    }
}

/// Validates a flat-foot problem with the problem-file checks.
fn checked(problem: FlatFootProblem, origin: &str) -> Result<FlatFootProblem, Error> {
    Problem::FlatFoot(Box::new(problem.clone())).check(origin)?;
    Ok(problem)
}

/// A validated flat-foot walker (Chapter 3): geometry, actuation, Newton guess and solver
/// settings.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatFootWalker {
    problem: FlatFootProblem,
}

impl FlatFootWalker {
    /// The reference gait of Section 3.5.1 (Table 3.2 geometry, `K_ft` = 0.2 N·m/rad, uniform
    /// ankle, `τ_hip` = 0.5 N·m, calibrated `K_h`, `B_a`), as in `problems/reference_gait.toml`.
    ///
    /// ```
    /// let w = stride::walker::FlatFootWalker::reference();
    /// assert_eq!(w.actuation().k_ft, 0.2);
    /// assert_eq!(w.geometry().leg_length, 1.0);
    /// ```
    pub fn reference() -> Self {
        match Problem::from_toml(REFERENCE_GAIT, "<embedded reference_gait.toml>") {
            Ok(Problem::FlatFoot(p)) => FlatFootWalker { problem: *p },
            // The embedded file is a valid flat-foot problem (checked by the test suite).
            Ok(Problem::Simplest(_) | Problem::Kneed(_)) | Err(_) => {
                unreachable!("the embedded reference gait is a valid flat-foot problem")
            }
        }
    }

    /// A builder starting from the [`reference`](Self::reference) walker.
    ///
    /// ```
    /// use stride::walker::FlatFootWalker;
    /// let w = FlatFootWalker::builder().k_ft(0.3).ratio(2.0).build().unwrap();
    /// assert_eq!((w.actuation().k_ft, w.actuation().ratio), (0.3, 2.0));
    /// let err = FlatFootWalker::builder().k_ft(0.0).build().unwrap_err();
    /// assert_eq!(err.to_string(), "walker: actuation.k_ft must be > 0, got 0");
    /// ```
    pub fn builder() -> WalkerBuilder {
        Self::reference().to_builder()
    }

    /// A builder starting from this walker.
    pub fn to_builder(&self) -> WalkerBuilder {
        WalkerBuilder {
            problem: self.problem.clone(),
            unknown: None,
        }
    }

    /// The walker of a problem (e.g. loaded from a file), checked as a file would be.
    pub fn from_problem(problem: FlatFootProblem) -> Result<Self, Error> {
        Ok(FlatFootWalker {
            problem: checked(problem, BUILDER_ORIGIN)?,
        })
    }

    /// The underlying problem (for the file-based studies and the CLI).
    pub fn problem(&self) -> &FlatFootProblem {
        &self.problem
    }

    /// Masses \[kg\] and lengths \[m\].
    pub fn geometry(&self) -> &Geometry {
        &self.problem.spec.geometry
    }

    /// Springs, damper and hip torque.
    pub fn actuation(&self) -> Actuation<f64> {
        self.problem.spec.actuation.actuation()
    }

    /// The Newton starting point of [`limit_cycle`](Self::limit_cycle).
    pub fn guess(&self) -> SectionState {
        let g = &self.problem.spec.guess;
        SectionState {
            theta1: g.theta1,
            theta2: g.theta2,
            dtheta1: g.dtheta1,
        }
    }

    /// One step of the walker (the Poincaré map of the section): the section state after one
    /// step from `u`, with the legs relabelled.
    pub fn step(&self, u: SectionState) -> Result<SectionState, Error> {
        let walker = limit_cycle::walker(&self.problem.spec);
        let settings = limit_cycle::sim_settings(&self.problem.spec.solver);
        let map = FlatFootMap {
            walker: &walker,
            settings: &settings,
        };
        Ok(SectionState::from_array(map.apply(u.to_array())?))
    }

    /// The limit cycle from the walker's [`guess`](Self::guess).
    pub fn limit_cycle(&self) -> Result<LimitCycle, Error> {
        self.limit_cycle_from(self.guess())
    }

    /// The limit cycle by Newton–Poincaré from `guess`, with Floquet multipliers from the
    /// dual-number Jacobian of the step map; [`Error::NoLimitCycle`] with the typed status when
    /// Newton fails or the converged step does not simulate.
    pub fn limit_cycle_from(&self, guess: SectionState) -> Result<LimitCycle, Error> {
        let r = limit_cycle::flat_foot(&self.problem.spec, guess.to_array());
        let no_cycle = |status: LimitCycleStatus| Error::NoLimitCycle {
            status,
            iterations: r.newton_iterations,
            residual: r.residual,
        };
        if !r.status.is_converged() {
            return Err(no_cycle(r.status.clone()));
        }
        let Some(Metrics::FlatFoot(metrics)) = r.metrics else {
            return Err(no_cycle(LimitCycleStatus::StepFailed(
                "the converged step has no flat-foot metrics".into(),
            )));
        };
        let [theta1, theta2, dtheta1] = FLAT_FOOT_STATES.map(|n| r.fixed_point.get(n));
        Ok(LimitCycle {
            state: SectionState {
                theta1: theta1?,
                theta2: theta2?,
                dtheta1: dtheta1?,
            },
            floquet_multipliers: r
                .floquet_multipliers
                .iter()
                .map(|&[re, im]| Complex::new(re, im))
                .collect(),
            spectral_radius: r.spectral_radius,
            metrics,
            postures: r.postures,
            heel_off: r.heel_off,
            newton_iterations: r.newton_iterations,
            residual: r.residual,
        })
    }

    /// A one-parameter sweep of this walker over `parameter`, by natural-parameter
    /// continuation from the walker's own limit cycle (see [`crate::studies::sweep`]).
    pub fn sweep(&self, parameter: Parameter) -> SweepBuilder<'_> {
        SweepBuilder {
            walker: self,
            parameter,
            axis: None,
            min_step_fraction: None,
        }
    }
}

/// Changes a walker's parameters; [`build`](Self::build) checks them all as a problem file
/// would be checked.
#[derive(Clone, Debug)]
pub struct WalkerBuilder {
    problem: FlatFootProblem,
    /// The first name that [`sweep::set_parameter`] refused.
    unknown: Option<String>,
}

impl WalkerBuilder {
    /// Sets `parameter` to `value` (in its unit, see [`Parameter`]).
    pub fn set(mut self, parameter: Parameter, value: f64) -> Self {
        if sweep::set_parameter(&mut self.problem.spec, parameter.name(), value).is_err() {
            self.unknown.get_or_insert(parameter.name().to_string());
        }
        self
    }

    /// Frontside ankle stiffness `K_ft` [N·m/rad].
    pub fn k_ft(self, value: f64) -> Self {
        self.set(Parameter::KFt, value)
    }

    /// Backside-to-frontside ankle stiffness ratio `r` [-].
    pub fn ratio(self, value: f64) -> Self {
        self.set(Parameter::Ratio, value)
    }

    /// Hip spring stiffness `K_h` [N·m/rad].
    pub fn k_h(self, value: f64) -> Self {
        self.set(Parameter::KH, value)
    }

    /// Ankle damping `B_a` [N·m·s/rad].
    pub fn b_a(self, value: f64) -> Self {
        self.set(Parameter::BA, value)
    }

    /// Hip torque in single support `τ_hip` [N·m].
    pub fn tau_hip(self, value: f64) -> Self {
        self.set(Parameter::TauHip, value)
    }

    /// The whole geometry (masses \[kg\], lengths \[m\], gravity [m/s²]).
    pub fn geometry(mut self, geometry: Geometry) -> Self {
        self.problem.spec.geometry = geometry;
        self
    }

    /// The Newton starting point.
    pub fn guess(mut self, guess: SectionState) -> Self {
        self.problem.spec.guess = FlatFootGuess {
            theta1: guess.theta1,
            theta2: guess.theta2,
            dtheta1: guess.dtheta1,
        };
        self
    }

    /// Integration and Newton settings.
    pub fn solver(mut self, solver: SolverSpec) -> Self {
        self.problem.spec.solver = solver;
        self
    }

    /// The walker, or the first invalid value (naming its field).
    pub fn build(self) -> Result<FlatFootWalker, Error> {
        if let Some(name) = self.unknown {
            return Err(Error::UnknownParameter { name });
        }
        FlatFootWalker::from_problem(self.problem)
    }
}

/// A converged limit cycle of the flat-foot walker.
#[derive(Clone, Debug)]
pub struct LimitCycle {
    /// The fixed point of the step map.
    pub state: SectionState,
    /// Eigenvalues of the step-map Jacobian at the fixed point, by decreasing modulus.
    pub floquet_multipliers: Vec<Complex<f64>>,
    /// Largest Floquet modulus.
    pub spectral_radius: f64,
    /// Gait metrics (thesis and plain conventions).
    pub metrics: GaitMetrics,
    /// Posture sequence of one step (Table 3.1 names).
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// `‖f(u) − u‖∞` at the fixed point.
    pub residual: f64,
}

impl LimitCycle {
    /// Orbitally stable: every Floquet multiplier inside the unit circle.
    pub fn is_stable(&self) -> bool {
        self.spectral_radius < 1.0
    }
}

/// A one-parameter sweep being set up: give the values by [`values`](Self::values) or
/// [`range`](Self::range), then [`run`](Self::run).
#[derive(Clone, Debug)]
pub struct SweepBuilder<'a> {
    walker: &'a FlatFootWalker,
    parameter: Parameter,
    axis: Option<AxisSpec>,
    min_step_fraction: Option<f64>,
}

impl SweepBuilder<'_> {
    /// Explicit values of the parameter (in its unit).
    pub fn values(mut self, values: impl IntoIterator<Item = f64>) -> Self {
        self.axis = Some(AxisSpec {
            parameter: self.parameter.name().to_string(),
            from: None,
            to: None,
            step: None,
            values: Some(values.into_iter().collect()),
        });
        self
    }

    /// Values `from, from + step, …` up to `to` (inclusive, up to rounding).
    pub fn range(mut self, from: f64, to: f64, step: f64) -> Self {
        self.axis = Some(AxisSpec {
            parameter: self.parameter.name().to_string(),
            from: Some(from),
            to: Some(to),
            step: Some(step),
            values: None,
        });
        self
    }

    /// Smallest continuation step as a fraction of the grid spacing, in `(0, 1]` (default
    /// 1/4, as in a `[sweep]` table).
    pub fn min_step_fraction(mut self, fraction: f64) -> Self {
        self.min_step_fraction = Some(fraction);
        self
    }

    /// Runs the sweep (sequentially: one continuation branch). Errors name the invalid field
    /// (`sweep.axes[0].step`, or the parameter at a grid value that fails the problem checks).
    pub fn run(self) -> Result<Sweep, Error> {
        let name = self.parameter.name();
        let spec = SweepSpec {
            continuation: name.to_string(),
            axes: self.axis.into_iter().collect(),
            min_step_fraction: self.min_step_fraction.unwrap_or(0.25),
            compare: None,
            curves: Vec::new(),
        };
        let grid =
            Grid::new(&spec).map_err(|FieldError { field, message }| ProblemError::Invalid {
                origin: "sweep".into(),
                field,
                message,
            })?;
        let base = &self.walker.problem;
        for &v in grid.continuation_values() {
            let mut p = base.clone();
            sweep::set_parameter(&mut p.spec, name, v).map_err(|_| Error::UnknownParameter {
                name: name.to_string(),
            })?;
            checked(p, &format!("sweep point {name} = {v}"))?;
        }
        let found: Mutex<Vec<PointResult>> = Mutex::new(Vec::new());
        let emit = |p: PointResult| {
            if let Ok(mut v) = found.lock() {
                v.push(p);
            }
        };
        sweep::run_branch(&base.spec, &grid, 0, &[], &|_| None, &emit);
        let mut found = found.into_inner().unwrap_or_else(|e| e.into_inner());
        found.sort_by_key(|p| p.index);
        let points = grid
            .continuation_values()
            .iter()
            .zip(found)
            .map(|(&value, p)| SweepPoint::new(value, p))
            .collect();
        Ok(Sweep {
            parameter: self.parameter,
            points,
        })
    }
}

/// Result of a one-parameter sweep, in grid order.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The swept parameter.
    pub parameter: Parameter,
    /// One point per grid value.
    pub points: Vec<SweepPoint>,
}

/// What continuation found at a grid value.
#[derive(Clone, Debug, PartialEq)]
pub enum PointStatus {
    /// A limit cycle of `period` steps (1: period one; 2: period two after a flip).
    Converged {
        /// Steps per period.
        period: usize,
    },
    /// No limit cycle; the classification of the failure (fold, flip, posture change, …) and
    /// Newton's message.
    Failed {
        /// Why, in words.
        reason: String,
    },
}

/// One grid value of a sweep.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    /// Parameter value (in its unit).
    pub value: f64,
    /// Converged (of which period) or why not.
    pub status: PointStatus,
    /// Fixed point (first step of a period-two gait; the last converged state on failure).
    pub state: SectionState,
    /// Floquet multipliers of the `period`-step map, by decreasing modulus (empty on failure).
    pub floquet_multipliers: Vec<Complex<f64>>,
    /// Largest Floquet modulus (NaN on failure).
    pub spectral_radius: f64,
    /// Gait metrics (averaged over the steps of a period-two gait).
    pub metrics: Option<GaitMetrics>,
    /// Posture sequence of one step.
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
}

impl SweepPoint {
    fn new(value: f64, p: PointResult) -> Self {
        SweepPoint {
            value,
            status: if p.converged {
                PointStatus::Converged { period: p.period }
            } else {
                PointStatus::Failed { reason: p.status }
            },
            state: SectionState::from_array(p.fixed_point),
            floquet_multipliers: p
                .floquet_multipliers
                .iter()
                .map(|&[re, im]| Complex::new(re, im))
                .collect(),
            spectral_radius: p.spectral_radius,
            metrics: p.metrics,
            postures: p.postures,
            heel_off: p.heel_off,
        }
    }
}
