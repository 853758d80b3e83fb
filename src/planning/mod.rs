//! Gait planning for the five-link biped of Chapter 2 as a direct-collocation NLP.
//!
//! The problem is the benchmark of `docs/five_link_nlp.md`, built exactly as that
//! file states it: the same decision variables (Section 3), the same constraint rows in the same
//! order (Section 4), the same objective with its regularisation (Section 5) and the same
//! deterministic initial guess (Section 7); the metrics are those of Section 6.
//!
//! * [`nlp::GaitNlp`] implements [`stride_solvers::nlp::Nlp`] with an exact sparse Jacobian and
//!   an exact, block-sparse Lagrangian Hessian. Every nonlinear quantity (accelerations,
//!   ground reaction, centroidal momentum rate, positions, joint powers, impact map) comes from
//!   [`crate::models::five_link`] evaluated on num-dual numbers.
//! * [`guess`]: the initial guess (inverse kinematics, `numpy.gradient(…, edge_order=2)`,
//!   inverse dynamics).
//! * [`prepare`] / [`plan`]: build the NLP and its initial guess, solve by SQP (or, with
//!   [`Prepared::solve_ipm_from`], by the interior-point method; [`solved`] holds either
//!   result under one vocabulary).
//! * [`metrics`]: the Section 6 metrics of a solution vector, with the objective's quadrature.
//! * [`reintegrate`]: the optimal torques replayed through the model by DOP853 (piecewise
//!   linear or quadratic in time as the scheme implies), with the work integrals as ODE states.
//!
//! Units are SI throughout (m, s, kg, rad, N, N·m, J); the conventions are those of
//! [`crate::models::five_link`].

pub mod gcipm;
pub mod guess;
pub mod last_iterate;
pub mod metrics;
pub mod nlp;
pub mod reintegrate;
pub mod solved;

use crate::check::FieldError;
use crate::models::five_link::FiveLink;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use stride_solvers::ipm;
use stride_solvers::sqp::{self, Settings};

pub use solved::{LogRow, PlanSolver, SolveSummary, Solved};

/// Collocation scheme (benchmark Section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Trapezoidal: 25(N+1) variables.
    Trap,
    /// Compressed Hermite–Simpson with midpoint torques (and work slacks) as variables:
    /// 25(N+1) + 15N variables.
    Hs,
}

impl Scheme {
    /// `"trap"` or `"hs"`.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Trap => "trap",
            Scheme::Hs => "hs",
        }
    }
}

/// Objective of the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The benchmark objective (Section 5): mechanical cost of transport through the smooth
    /// positive/negative work slacks, `J = (1/(W·D)) ∫ [Σ(p+n) + ε_τ Σ τ² + ε_r Σ τ̇²] dt`.
    Cot,
    /// Integral of squared torque, `J = (1/(W·D)) ∫ [Σ τ² + ε_w Σ(p+n) + ε_r Σ τ̇²] dt` with
    /// `ε_w` = [`TORQUE2_WORK_WEIGHT`] (so that the work slacks stay determined); not part of
    /// the benchmark.
    Torque2,
}

impl Objective {
    /// `"cot"` or `"torque2"`.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Cot => "cot",
            Objective::Torque2 => "torque2",
        }
    }
}

/// Weight `ε_w` \[N·m·s\] of the work slacks `Σ(p + n)` \[W\] in the [`Objective::Torque2`]
/// objective, beside `Σ τ²` \[N²·m²\].
pub const TORQUE2_WORK_WEIGHT: f64 = 1e-3;

/// A user-facing swing-clearance profile (not part of the benchmark): at every interior node
/// (and HS midpoint) the swing ankle must stay above `fraction · H_m · sin(π t / T)`, instead
/// of only above the ground. The middle node keeps its benchmark row `p_sw,z ≥ H_m`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClearanceProfile {
    /// `α` in `p_sw,z ≥ α · H_m · sin(π t/T)`, in `[0, 1]`.
    pub fraction: f64,
}

/// Everything that defines one planning problem (benchmark Sections 3–5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaitSpec {
    /// Model parameters (Table 2.2 by default).
    pub model: FiveLink,
    /// Step length `S_L` \[m\]: the swing ankle goes from `−S_L` to `+S_L`.
    pub step_length: f64,
    /// Hip height at touchdown `Z_hip*` \[m\].
    pub hip_height: f64,
    /// Swing-ankle height `H_m` \[m\] demanded at `t = T/2`.
    pub clearance: f64,
    /// Step period `T` \[s\].
    pub period: f64,
    /// Number of intervals `N` (even).
    pub intervals: usize,
    /// Collocation scheme.
    pub scheme: Scheme,
    /// Objective.
    pub objective: Objective,
    /// Torque regularisation `ε_τ` [1/(N·m·s)].
    pub eps_tau: f64,
    /// Torque-rate regularisation `ε_r` [s/(N·m)].
    pub eps_rate: f64,
    /// Ground friction coefficient of the path rows `|F_x/F_z| ≤ μ`.
    pub friction: f64,
    /// Friction coefficient of the impact-admissibility rows `|Λ_x| ≤ μ Λ_z`.
    pub impact_friction: f64,
    /// Bound on the normalized CMP–ZMP separation `|Ḣ/F_z| / L_f`.
    pub cmp_ratio: f64,
    /// Upper bound of both knee ranges `θ_1 − θ_2` and `θ_5 − θ_4` \[rad\].
    pub knee_max: f64,
    /// Optional clearance profile (not in the benchmark).
    pub clearance_profile: Option<ClearanceProfile>,
}

impl GaitSpec {
    /// The benchmark case `ref_T1.5` (Eq. 2.25): S_L 0.15 m, Z_hip* 0.65 m, H_m 0.1 m, T 1.5 s,
    /// with `intervals` intervals and the given scheme, cost-of-transport objective.
    pub fn reference(intervals: usize, scheme: Scheme) -> Self {
        Self {
            model: FiveLink::default(),
            step_length: 0.15,
            hip_height: 0.65,
            clearance: 0.10,
            period: 1.5,
            intervals,
            scheme,
            objective: Objective::Cot,
            eps_tau: 1e-3,
            eps_rate: 1e-3,
            friction: 0.7,
            impact_friction: 0.7,
            cmp_ratio: 0.14,
            knee_max: 2.0,
            clearance_profile: None,
        }
    }

    /// The benchmark case `fast_T1.0` (Froude ≈ 0.12): as [`reference`](Self::reference) with
    /// T = 1.0 s.
    pub fn fast(intervals: usize, scheme: Scheme) -> Self {
        Self {
            period: 1.0,
            ..Self::reference(intervals, scheme)
        }
    }

    /// Interval length `h = T/N` \[s\].
    pub fn h(&self) -> f64 {
        self.period / self.intervals as f64
    }

    /// Distance per step period used for the cost of transport and the Froude number,
    /// `D = 2 S_L` \[m\] (benchmark Section 9.1).
    pub fn distance(&self) -> f64 {
        2.0 * self.step_length
    }

    /// Checks the specification; the error names the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        let fail = |f: &str, m: String| Err(FieldError::new(f.to_string(), m));
        let pos = |f: &str, v: f64| -> Result<(), FieldError> {
            if !(v.is_finite() && v > 0.0) {
                return fail(f, format!("must be a finite number > 0, got {v}"));
            }
            Ok(())
        };
        if self.intervals < 2 || !self.intervals.is_multiple_of(2) || self.intervals > 2000 {
            return fail(
                "nodes",
                format!("must be even and in [2, 2000], got {}", self.intervals),
            );
        }
        pos("step_length", self.step_length)?;
        pos("hip_height", self.hip_height)?;
        pos("period", self.period)?;
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return fail("clearance", format!("must be ≥ 0, got {}", self.clearance));
        }
        for (f, v) in [("eps_tau", self.eps_tau), ("eps_rate", self.eps_rate)] {
            if !(v.is_finite() && v >= 0.0) {
                return fail(f, format!("must be ≥ 0, got {v}"));
            }
        }
        pos("friction", self.friction)?;
        pos("impact_friction", self.impact_friction)?;
        pos("cmp_ratio", self.cmp_ratio)?;
        pos("knee_max", self.knee_max)?;
        if let Some(p) = &self.clearance_profile {
            if !(p.fraction.is_finite() && (0.0..=1.0).contains(&p.fraction)) {
                return fail(
                    "clearance_profile.fraction",
                    format!("must lie in [0, 1], got {}", p.fraction),
                );
            }
        }
        let m = &self.model;
        for i in 0..5 {
            for (f, v) in [
                ("length", m.length[i]),
                ("mass", m.mass[i]),
                ("inertia", m.inertia[i]),
            ] {
                pos(&format!("geometry.{f}[{i}]"), v)?;
            }
            if !(m.com[i].is_finite() && m.com[i] >= 0.0 && m.com[i] <= m.length[i]) {
                return fail(
                    &format!("geometry.com[{i}]"),
                    format!("must lie in [0, length[{i}]], got {}", m.com[i]),
                );
            }
        }
        pos("geometry.gravity", m.gravity)?;
        pos("geometry.heel", m.heel)?;
        pos("geometry.toe", m.toe)?;
        // Both touchdown postures must be reachable.
        let sl = self.step_length;
        if m.posture([-sl / 2.0, self.hip_height], [-sl, 0.0])
            .is_none()
        {
            return fail(
                "step_length",
                format!(
                    "touchdown posture unreachable for S_L = {sl} m, Z_hip* = {} m",
                    self.hip_height
                ),
            );
        }
        Ok(())
    }
}

/// Everything a solve produced.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// The problem.
    pub spec: GaitSpec,
    /// The solver's result (status, last iterate, multipliers, log).
    pub solution: Solved,
    /// Wall time to build the NLP (layout, rows, derivative patterns) \[s\].
    pub build_time_s: f64,
    /// Wall time of the solve \[s\].
    pub solve_time_s: f64,
    /// Starting point `w_0` of the solve (the Sec. 7 guess, or a warm start).
    pub initial_guess: Vec<f64>,
    /// Number of variables and rows.
    pub size: (usize, usize),
}

impl PlanOutcome {
    /// Whether the solver converged (its own test, not an acceptable level).
    pub fn converged(&self) -> bool {
        self.solution.converged()
    }
}

/// Why a plan could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The specification is invalid (prints as "{field} {message}").
    #[error(transparent)]
    Invalid(#[from] FieldError),
    /// The initial guess could not be built (a posture out of reach).
    #[error("initial guess: {0}")]
    Guess(#[from] guess::GuessError),
}

/// SQP settings used by the planner unless overridden: the solver's defaults with
/// [`PLAN_MAX_ITERATIONS`] iterations and stationarity [`PLAN_TOL_STATIONARITY`].
pub fn default_settings() -> Settings {
    Settings {
        max_iterations: PLAN_MAX_ITERATIONS,
        tol_stationarity: PLAN_TOL_STATIONARITY,
        ..Settings::default()
    }
}

/// Iteration limit of the planner (the Hermite–Simpson N = 80 cases need 300–600).
pub const PLAN_MAX_ITERATIONS: usize = 800;

/// Relative stationarity the planner asks for, tighter than the benchmark's 1e-6: on
/// `ref_T1.5` hs N = 40 the stabilised-QP phase creeps along a flat valley and meets 1e-6 with
/// the objective still 2.4e-5 (relative) above the optimum, while at 1e-9 it goes on until the
/// Newton–KKT phase takes over and converges quadratically (measured: 223 against 394
/// iterations, objective 1.4e-7 from the IPOPT peer's). Cases that converge quadratically are
/// unaffected.
pub const PLAN_TOL_STATIONARITY: f64 = 1e-9;

/// A built planning problem: the NLP and its initial guess, ready to solve.
#[derive(Debug)]
pub struct Prepared {
    /// The NLP.
    pub nlp: nlp::GaitNlp,
    /// Initial guess `w_0` (benchmark Section 7).
    pub initial_guess: Vec<f64>,
    /// Wall time to build the NLP and the guess \[s\].
    pub build_time_s: f64,
}

/// Builds the NLP of `spec` (layout, rows, derivative patterns) and its initial guess.
pub fn prepare(spec: &GaitSpec) -> Result<Prepared, PlanError> {
    spec.validate()?;
    let start = Instant::now();
    let nlp = nlp::GaitNlp::new(spec.clone())?;
    let initial_guess = guess::initial_guess(&nlp)?;
    Ok(Prepared {
        nlp,
        initial_guess,
        build_time_s: start.elapsed().as_secs_f64(),
    })
}

impl Prepared {
    /// Solves the NLP by SQP from the initial guess.
    pub fn solve(&self, settings: &Settings) -> PlanOutcome {
        self.solve_from(&self.initial_guess, settings)
    }

    /// Solves the NLP by SQP from `x0` (a point in the layout of [`nlp::GaitNlp`], e.g. the
    /// solution of another case with the same scheme and `N`: a warm start).
    pub fn solve_from(&self, x0: &[f64], settings: &Settings) -> PlanOutcome {
        let start = Instant::now();
        let solution = Solved::Sqp(sqp::solve(&self.nlp, x0, settings));
        self.outcome(x0, solution, start)
    }

    /// Solves the NLP by the interior-point method from `x0` (see [`ipm_settings`] for the
    /// settings the planner derives from its SQP settings).
    pub fn solve_ipm_from(&self, x0: &[f64], settings: &ipm::Settings) -> PlanOutcome {
        let start = Instant::now();
        let solution = Solved::Ipm(ipm::solve(&self.nlp, x0, settings));
        self.outcome(x0, solution, start)
    }

    fn outcome(&self, x0: &[f64], solution: Solved, start: Instant) -> PlanOutcome {
        PlanOutcome {
            spec: self.nlp.spec().clone(),
            solution,
            build_time_s: self.build_time_s,
            solve_time_s: start.elapsed().as_secs_f64(),
            initial_guess: x0.to_vec(),
            size: (self.nlp.num_variables(), self.nlp.num_rows()),
        }
    }
}

/// The interior-point settings of the planner for the planner's SQP `settings` (the problem
/// file's `[solver]` table): `constr_viol_tol = tol_constraint`, `max_iter = max_iterations`,
/// and IPOPT's scaled tolerance `tol` at [`PLAN_IPM_TOL`], the value of our IPOPT comparison
/// (the SQP's relative stationarity `tol_stationarity` has no counterpart in IPOPT's test);
/// everything else is [`ipm::Settings::default`].
pub fn ipm_settings(settings: &Settings) -> ipm::Settings {
    ipm::Settings {
        tol: PLAN_IPM_TOL,
        constr_viol_tol: settings.tol_constraint,
        max_iter: settings.max_iterations,
        ..ipm::Settings::default()
    }
}

/// IPOPT's scaled optimality tolerance `tol` for the planner's interior-point solves.
pub const PLAN_IPM_TOL: f64 = 1e-10;

/// Builds the NLP of `spec`, its initial guess, and solves it by SQP from that guess.
pub fn plan(spec: &GaitSpec, settings: &Settings) -> Result<PlanOutcome, PlanError> {
    Ok(prepare(spec)?.solve(settings))
}
