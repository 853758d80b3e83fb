//! What `stride plan`'s NLP solver returned, whichever solver it was: the SQP
//! ([`stride_solvers::sqp`], the default) or the interior-point method
//! ([`stride_solvers::ipm`]), with the quantities both report under one set of names.

use serde::{Deserialize, Serialize};
use stride_solvers::{ipm, sqp};

/// The NLP solver of the planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PlanSolver {
    /// Stabilised SQP with Clarabel QPs ([`stride_solvers::sqp`]).
    #[default]
    Sqp,
    /// Primal–dual interior point with a filter line search ([`stride_solvers::ipm`]).
    Ipm,
}

impl PlanSolver {
    /// `"sqp"` or `"ipm"`.
    pub fn name(self) -> &'static str {
        match self {
            PlanSolver::Sqp => "sqp",
            PlanSolver::Ipm => "ipm",
        }
    }
}

/// The solver's own result.
#[derive(Clone, Debug)]
pub enum Solved {
    /// From [`sqp::solve`].
    Sqp(sqp::Solution),
    /// From [`ipm::solve`].
    Ipm(ipm::Solution),
}

/// One iteration of either solver, in the common vocabulary. Point quantities at the iterate,
/// step quantities for the step taken from it.
#[derive(Clone, Debug, Serialize)]
pub struct LogRow {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `f(x_k)`.
    pub objective: f64,
    /// Max-norm row violation.
    pub constraint_violation: f64,
    /// Stationarity as the solver measures it (SQP: relative; IPM: unscaled `inf_du`).
    pub stationarity: f64,
    /// Max-norm of the step.
    pub step_norm: f64,
    /// Accepted (primal) step length.
    pub alpha: f64,
    /// Kind of the step (the solver's names).
    pub kind: String,
    /// SQP: QP time of the iteration \[s\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qp_time_s: Option<f64>,
    /// SQP: stabilisation `μ` of the QP.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stabilization: Option<f64>,
    /// SQP: largest multiplier carried into the iterate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multiplier_norm: Option<f64>,
    /// IPM: barrier parameter of the step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// IPM: Hessian perturbation `δ_w` of the inertia correction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta_w: Option<f64>,
}

/// The [`SolveSummary`] of `$s`, an [`sqp::Solution`] or an [`ipm::Solution`] (their common
/// fields share names), with the SQP-only Clarabel time `$qp_time_s`.
macro_rules! summary_of {
    ($s:expr, $qp_time_s:expr) => {
        SolveSummary {
            x: &$s.x,
            lambda: &$s.lambda,
            z: &$s.z,
            objective: $s.objective,
            constraint_violation: $s.constraint_violation,
            stationarity: $s.stationarity,
            stationarity_abs: $s.stationarity_abs,
            stationarity_ipopt: $s.stationarity_ipopt,
            complementarity: $s.complementarity,
            iterations: $s.iterations,
            wall_time_s: $s.wall_time_s,
            eval_time_s: $s.eval_time_s,
            factor_time_s: $s.factor_time_s,
            qp_time_s: $qp_time_s,
        }
    };
}

/// The [`LogRow`] of `$l`, an [`sqp::IterationLog`] or an [`ipm::IterationLog`] (their common
/// fields share names), with the accepted (primal) step length `$alpha` and the
/// solver-specific fields `{ … }`.
macro_rules! log_row {
    ($l:expr, $alpha:expr, { $($field:ident: $value:expr),* $(,)? }) => {
        LogRow {
            iteration: $l.iteration,
            objective: $l.objective,
            constraint_violation: $l.constraint_violation,
            stationarity: $l.stationarity,
            step_norm: $l.step_norm,
            alpha: $alpha,
            kind: format!("{:?}", $l.kind),
            $($field: $value),*
        }
    };
}

impl Solved {
    /// Which solver.
    pub fn solver(&self) -> PlanSolver {
        match self {
            Solved::Sqp(_) => PlanSolver::Sqp,
            Solved::Ipm(_) => PlanSolver::Ipm,
        }
    }

    /// The status in words (its `Display`: the SQP's variant name, the IPM's words).
    pub fn status(&self) -> String {
        match self {
            Solved::Sqp(s) => s.status.to_string(),
            Solved::Ipm(s) => s.status.to_string(),
        }
    }

    /// Whether the solver met its own convergence test (the IPM's acceptable level does not
    /// count).
    pub fn converged(&self) -> bool {
        match self {
            Solved::Sqp(s) => s.status == sqp::Status::Converged,
            Solved::Ipm(s) => s.status == ipm::Status::Converged,
        }
    }

    /// The common quantities.
    pub fn summary(&self) -> SolveSummary<'_> {
        match self {
            Solved::Sqp(s) => summary_of!(s, Some(s.qp_time_s)),
            Solved::Ipm(s) => summary_of!(s, None),
        }
    }

    /// The iteration log in the common vocabulary.
    pub fn log(&self) -> Vec<LogRow> {
        match self {
            Solved::Sqp(s) => s
                .log
                .iter()
                .map(|l| {
                    log_row!(l, l.alpha, {
                        qp_time_s: Some(l.qp_time_s),
                        stabilization: Some(l.stabilization),
                        multiplier_norm: Some(l.multiplier_norm),
                        mu: None,
                        delta_w: None,
                    })
                })
                .collect(),
            Solved::Ipm(s) => s
                .log
                .iter()
                .map(|l| {
                    log_row!(l, l.alpha_primal, {
                        qp_time_s: None,
                        stabilization: None,
                        multiplier_norm: None,
                        mu: Some(l.mu),
                        delta_w: Some(l.delta_w),
                    })
                })
                .collect(),
        }
    }
}

/// The quantities both solvers report (see [`sqp::Solution`], [`ipm::Solution`]).
#[derive(Clone, Copy, Debug)]
pub struct SolveSummary<'a> {
    /// Final iterate.
    pub x: &'a [f64],
    /// Row multipliers (`L = f − λᵀc − zᵀx`).
    pub lambda: &'a [f64],
    /// Bound multipliers.
    pub z: &'a [f64],
    /// `f(x)`.
    pub objective: f64,
    /// Max-norm row violation at `x`.
    pub constraint_violation: f64,
    /// Relative stationarity `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)` (the SQP's test).
    pub stationarity: f64,
    /// Unscaled stationarity `‖∇f − Jᵀλ − z‖∞`.
    pub stationarity_abs: f64,
    /// IPOPT's multiplier-scaled stationarity.
    pub stationarity_ipopt: f64,
    /// Complementarity at `x`.
    pub complementarity: f64,
    /// Iterations.
    pub iterations: usize,
    /// Wall time of the solve \[s\].
    pub wall_time_s: f64,
    /// Wall time of function and derivative evaluations \[s\].
    pub eval_time_s: f64,
    /// Wall time of factorisations \[s\] (SQP: convexification and Newton–KKT; IPM: the KKT
    /// system).
    pub factor_time_s: f64,
    /// Wall time in Clarabel \[s\] (SQP only).
    pub qp_time_s: Option<f64>,
}
