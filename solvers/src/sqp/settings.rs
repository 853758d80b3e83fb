//! Settings, status, per-iteration log and result of [`super::solve`].

use crate::error::{positive, SettingsError, POSITIVE};
use clarabel::solver::traits::Settings as _;

/// Settings of [`super::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Maximum number of iterations (accepted or rejected steps at distinct iterates).
    pub max_iterations: usize,
    /// Constraint tolerance: max-norm of the constraint-row violation.
    pub tol_constraint: f64,
    /// Relative stationarity tolerance on `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)`.
    pub tol_stationarity: f64,
    /// Absolute complementarity tolerance on `max |λ_i|·gap_i` (see `sqp/termination.rs`).
    pub tol_complementarity: f64,
    /// Largest stabilisation parameter `μ` of the stabilised QP (the dual regularisation).
    pub stabilization_max: f64,
    /// Smallest `μ`: below it the QP is the plain SQP subproblem in all but name.
    pub stabilization_min: f64,
    /// Merit function of the line search.
    pub merit: MeritFunction,
    /// Penalty safety factor: the ℓ1 penalty is kept at `ν ≥ penalty_factor · ‖λ‖∞`.
    pub penalty_factor: f64,
    /// Armijo sufficient-decrease constant η.
    pub armijo: f64,
    /// Backtracking factor applied to the step length after a rejected trial.
    pub backtrack: f64,
    /// Smallest step length tried before the iteration counts as failed.
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected.
    pub second_order_correction: bool,
    /// Try Newton steps on the KKT system of the predicted active set (the local EQP phase)
    /// once the KKT residual is below [`Settings::local_threshold`].
    pub local_phase: bool,
    /// KKT residual (max of violation, absolute stationarity, complementarity) below which
    /// the local phase is tried.
    pub local_threshold: f64,
    /// Use damped BFGS even if the problem provides an exact Hessian.
    pub force_bfgs: bool,
    /// Largest `n` accepted in BFGS mode (dense `n × n` Hessian approximation).
    pub max_bfgs_variables: usize,
    /// How the QP's Hessian block is made positive semidefinite.
    pub convexification: Convexification,
    /// Smallest eigenvalue a block keeps under [`Convexification::Blocks`], relative to the
    /// block's largest eigenvalue magnitude.
    pub block_eigenvalue_floor: f64,
    /// First `δ` of the `δI` Hessian regularisation.
    pub regularization_min: f64,
    /// Largest `δ` tried before giving up with [`Status::QpFailed`].
    pub regularization_max: f64,
    /// Overwrite the data of the existing Clarabel solver (same pattern) instead of rebuilding.
    pub reuse_qp: bool,
    /// Clarabel `direct_solve_method`: `"auto"`, `"qdldl"` or `"faer"`.
    pub qp_direct_solve_method: String,
    /// Clarabel feasibility and (absolute and relative) gap tolerance near a solution.
    pub qp_tolerance: f64,
    /// Loosest Clarabel tolerance, used far from a solution: each QP is solved to
    /// `clamp(0.01·KKT residual, qp_tolerance, qp_tolerance_loose)`.
    pub qp_tolerance_loose: f64,
    /// Clarabel's iterative-refinement steps per KKT solve (at most).
    pub qp_refinement_max_iterations: u32,
    /// Clarabel's iterative-refinement relative tolerance (absolute: a tenth of it).
    pub qp_refinement_tolerance: f64,
    /// Clarabel iteration limit.
    pub qp_max_iterations: u32,
}

impl Default for Settings {
    /// 200 iterations; constraint tolerance 1e-8 (max-norm), stationarity 1e-6 (relative),
    /// complementarity 1e-6; stabilisation `μ ∈ [1e-10, 1e-1]`; penalty factor 1.1; Armijo
    /// η = 1e-4, backtracking ×0.5 down to a step of 1e-10; second-order correction on; local
    /// phase on below a KKT residual of 1e-2; exact Hessian when available, convexified block
    /// by block where the problem declares blocks (eigenvalue floor 1e-8 relative); BFGS up to
    /// 2000 variables; δ from 1e-8 to 1e12; QP reuse on; Clarabel `"auto"` with tolerance
    /// 1e-10 (also far from a solution: looser QPs cost more SQP iterations than they save on
    /// the five-link benchmark), 200 iterations, iterative refinement to 1e-9 relative (1e-13,
    /// Clarabel's default, spends more in refinement than in factorisation there).
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tol_constraint: 1e-8,
            tol_stationarity: 1e-6,
            tol_complementarity: 1e-6,
            stabilization_max: 1e-1,
            stabilization_min: 1e-10,
            merit: MeritFunction::AugmentedLagrangian,
            penalty_factor: 1.1,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            second_order_correction: true,
            local_phase: true,
            local_threshold: 1e-2,
            force_bfgs: false,
            max_bfgs_variables: 2000,
            convexification: Convexification::Blocks,
            block_eigenvalue_floor: 1e-8,
            regularization_min: 1e-8,
            regularization_max: 1e12,
            reuse_qp: true,
            qp_direct_solve_method: "auto".to_string(),
            qp_tolerance: 1e-10,
            qp_tolerance_loose: 1e-10,
            qp_refinement_max_iterations: 10,
            qp_refinement_tolerance: 1e-9,
            qp_max_iterations: 200,
        }
    }
}

impl Settings {
    /// Checks the fields the solver depends on (tolerances of the QPs, line search and
    /// stabilisation); the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check(
            "qp_tolerance",
            self.qp_tolerance,
            self.qp_tolerance > 0.0,
            "positive",
        )?;
        let loose = self.qp_tolerance_loose;
        check(
            "qp_tolerance_loose",
            loose,
            loose >= self.qp_tolerance,
            "at least qp_tolerance",
        )?;
        let clarabel = super::qp::clarabel_settings(self, loose);
        check(
            "qp_direct_solve_method",
            f64::NAN,
            clarabel.validate().is_ok(),
            "a Clarabel direct solve method (\"auto\", \"qdldl\" or \"faer\")",
        )?;
        let b = self.backtrack;
        check("backtrack", b, b > 0.0 && b < 1.0, "in (0, 1)")?;
        check("min_step", self.min_step, self.min_step > 0.0, "positive")?;
        let (lo, hi) = (self.stabilization_min, self.stabilization_max);
        check("stabilization_min", lo, positive(lo), POSITIVE)?;
        check(
            "stabilization_max",
            hi,
            hi.is_finite() && lo <= hi,
            "finite and at least stabilization_min",
        )
    }
}

/// How the QP's Hessian block `H` is made positive semidefinite (see `sqp/hessian.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convexification {
    /// `H + δI`, `δ` raised ×10 until a sparse `LDLᵀ` (with `ρJ_EᵀJ_E`) shows positive
    /// definiteness: one global shift, several factorisations per QP.
    GlobalShift,
    /// Each nonconvex block of [`crate::nlp::Nlp::hessian_blocks`] alone: its eigenvalues below
    /// [`Settings::block_eigenvalue_floor`] (relative) are raised to the floor, so the sum is
    /// positive semidefinite by construction and no factorisation is needed. Problems without blocks
    /// fall back to [`Convexification::GlobalShift`].
    Blocks,
}

/// Merit function of the line search (see `sqp/globalisation.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeritFunction {
    /// `f + ν‖viol(c)‖₁`: exact for `ν > ‖λ*‖∞`, but non-smooth, so a curved constraint
    /// manifold cuts full steps short (the Maratos effect) unless the second-order correction
    /// repairs them.
    L1,
    /// Rockafellar's augmented Lagrangian `f + Σ ψ_i(c_i; λ̂_i, ρ)` with `λ̂` the new QP
    /// multipliers: smooth, and with accurate multipliers free of the Maratos effect.
    AugmentedLagrangian,
}

/// Termination status of [`super::solve`].
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Constraint, stationarity and complementarity tolerances met.
    Converged,
    /// Iteration limit reached; the last iterate is returned.
    MaxIterations,
    /// No step length down to [`Settings::min_step`] decreased the merit function enough,
    /// even with the smallest stabilisation.
    LineSearchFailed,
    /// A QP subproblem could not be solved (Clarabel status or reason attached).
    QpFailed(String),
    /// The iterate is a stationary point of the constraint violation: even the least
    /// stabilised QP cannot reduce the linearised violation.
    Infeasible,
    /// The problem functions returned non-finite values at the start or at an accepted point.
    NonFinite,
    /// Inconsistent problem data or settings (lengths, crossed bounds, indices out of range).
    InvalidInput(String),
}

status_vocabulary!(Status, Status::Converged);

/// Which kind of step an iteration took.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// No step (the solver stopped at this iterate).
    None,
    /// Stabilised QP step with line search.
    Qp,
    /// Stabilised QP step with a second-order correction.
    SecondOrderCorrection,
    /// Newton step on the KKT system of the predicted active set (local phase).
    Newton,
}

/// What happened in one SQP iteration. Point quantities refer to the iterate `x_k` and the
/// multipliers carried into it; `step_norm` and `alpha` to the step taken from it
/// (`alpha = 0` when the solver stopped at `x_k`).
#[derive(Clone, Debug, PartialEq)]
pub struct IterationLog {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `f(x_k)`.
    pub objective: f64,
    /// Max-norm constraint violation at `x_k`.
    pub constraint_violation: f64,
    /// Relative stationarity at `x_k` (see `sqp/termination.rs`).
    pub stationarity: f64,
    /// Complementarity at `x_k`.
    pub complementarity: f64,
    /// Largest multiplier magnitude `max(‖λ‖∞, ‖z‖∞)` carried into `x_k`.
    pub multiplier_norm: f64,
    /// Max-norm of the step `d`.
    pub step_norm: f64,
    /// Accepted step length (0 if no step was taken).
    pub alpha: f64,
    /// Kind of the step taken.
    pub kind: StepKind,
    /// Stabilisation parameter `μ` of the QP (or of the Newton–KKT system).
    pub stabilization: f64,
    /// Clarabel iterations summed over all QPs of this iteration.
    pub qp_iterations: u32,
    /// Wall time of all QP setups, updates and solves of this iteration, in seconds.
    pub qp_time_s: f64,
    /// Number of QPs solved in this iteration (retries and second-order corrections included).
    pub qp_solves: usize,
    /// Number of those that (re)built a Clarabel solver instead of updating one in place.
    pub qp_rebuilds: usize,
    /// Number of QP solutions used at the reduced tolerance
    /// [`super::QP_ACCEPTABLE_RESIDUAL`] (Clarabel stopped short of its own tolerances).
    pub qp_acceptable: usize,
    /// Wall time of function and derivative evaluations in this iteration, in seconds.
    pub eval_time_s: f64,
    /// Wall time of the Hessian convexification and the Newton–KKT factorisations, in
    /// seconds.
    pub factor_time_s: f64,
    /// Merit penalty used in the line search (`ν` of the ℓ1 merit, `ρ` of the augmented
    /// Lagrangian).
    pub penalty: f64,
    /// `δ` added to the Hessian diagonal.
    pub regularization: f64,
}

/// Result of [`super::solve`].
#[derive(Clone, Debug)]
pub struct Solution {
    /// Termination status.
    pub status: Status,
    /// Final iterate (within the variable bounds).
    pub x: Vec<f64>,
    /// Constraint multipliers, `L = f − λᵀc − zᵀx`: `λ_i ≥ 0` on the lower side of row `i`,
    /// `λ_i ≤ 0` on the upper side, any sign for equalities.
    pub lambda: Vec<f64>,
    /// Bound multipliers: `z_j ≥ 0` on a lower bound, `z_j ≤ 0` on an upper bound.
    pub z: Vec<f64>,
    /// `f(x)`.
    pub objective: f64,
    /// Max-norm constraint violation at `x`.
    pub constraint_violation: f64,
    /// Relative stationarity `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)` at `x` (the test).
    pub stationarity: f64,
    /// Unscaled stationarity `‖∇f − Jᵀλ − z‖∞` at `x`.
    pub stationarity_abs: f64,
    /// IPOPT's multiplier-scaled stationarity `‖∇f − Jᵀλ − z‖∞ / s_d`, with
    /// `s_d = max(100, (‖λ‖₁ + ‖z‖₁)/(m + n)) / 100`, reported for comparison.
    pub stationarity_ipopt: f64,
    /// Complementarity at `x`.
    pub complementarity: f64,
    /// Iterations performed (equals `log.len()`).
    pub iterations: usize,
    /// One entry per iteration.
    pub log: Vec<IterationLog>,
    /// QP solutions used at the reduced tolerance, over all iterations (the sum of
    /// [`IterationLog::qp_acceptable`]).
    pub qp_acceptable: usize,
    /// Total wall time spent in Clarabel (setup, updates and solves), in seconds.
    pub qp_time_s: f64,
    /// Total wall time of function and derivative evaluations, in seconds.
    pub eval_time_s: f64,
    /// Total wall time of Hessian convexification and Newton–KKT factorisations, in seconds.
    pub factor_time_s: f64,
    /// Total wall time of [`super::solve`], in seconds.
    pub wall_time_s: f64,
}
