//! Settings, status, per-iteration log and result of [`super::solve`], and the log printer.
//!
//! Constant names follow Wächter & Biegler (2006); the defaults are the paper's (and IPOPT's).

use crate::error::SettingsError;
use std::fmt;

/// How the barrier parameter `μ` is driven to zero (see `ipm/barrier.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MuStrategy {
    /// Fiacco–McCormick: `μ` is fixed until the barrier problem is solved to
    /// `E_μ ≤ κ_ε μ`, then `μ ← max(tol/10, min(κ_μ μ, μ^θ_μ))`.
    Monotone,
    /// Mehrotra probing in a "free mode" (a new `μ` every iteration from an affine-scaling
    /// predictor), globalised by a KKT-error test that falls back to the monotone rule.
    Adaptive,
}

/// Settings of [`super::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Scaled overall optimality tolerance on `E_0` (see the [module documentation](super)).
    pub tol: f64,
    /// Absolute tolerance on the unscaled primal residual `‖c(x) − s‖∞`.
    pub constr_viol_tol: f64,
    /// Absolute tolerance on the unscaled dual residual `‖∇f − Jᵀλ − z‖∞`.
    pub dual_inf_tol: f64,
    /// Absolute tolerance on the unscaled complementarity `max |z|·distance`.
    pub compl_inf_tol: f64,
    /// Scaled tolerance of the "acceptable" level.
    pub acceptable_tol: f64,
    /// Consecutive acceptable iterates needed for [`Status::Acceptable`].
    pub acceptable_iter: usize,
    /// Acceptable level of the primal residual.
    pub acceptable_constr_viol_tol: f64,
    /// Acceptable level of the dual residual.
    pub acceptable_dual_inf_tol: f64,
    /// Acceptable level of the complementarity.
    pub acceptable_compl_inf_tol: f64,
    /// [`Status::Converged`] and [`Status::Acceptable`] also need
    /// `max(‖λ‖∞, ‖z‖∞) ≤ multiplier_max · max(1, ‖∇f‖∞)`: the `s_d` scaling would otherwise
    /// certify limits where the multipliers diverge (no KKT point, e.g. HS13; IPOPT reports
    /// `Solve_Succeeded` there).
    pub multiplier_max: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Absolute push `κ₁` of the initial point into the bounds (relative to `max(1, |b|)`).
    pub bound_push: f64,
    /// Relative push `κ₂` of the initial point into two-sided bounds (fraction of `u − l`).
    pub bound_frac: f64,
    /// Initial value of the bound multipliers.
    pub bound_mult_init: f64,
    /// Initial least-squares constraint multipliers larger than this (max-norm) are discarded.
    pub constr_mult_init_max: f64,
    /// Initial barrier parameter.
    pub mu_init: f64,
    /// Barrier strategy.
    pub mu_strategy: MuStrategy,
    /// `κ_ε`: the barrier problem counts as solved when `E_μ ≤ κ_ε μ`.
    pub barrier_tol_factor: f64,
    /// `κ_μ`: linear decrease factor of `μ`.
    pub mu_linear_decrease_factor: f64,
    /// `θ_μ`: superlinear decrease exponent of `μ`.
    pub mu_superlinear_decrease_power: f64,
    /// Adaptive strategy: `μ ≤ mu_max_fact ·` (average complementarity at the start).
    pub mu_max_fact: f64,
    /// `τ_min`: the fraction-to-the-boundary parameter is `τ = max(τ_min, 1 − μ)`.
    pub tau_min: f64,
    /// `κ_Σ`: bound multipliers are kept within `[μ/(κ_Σ d), κ_Σ μ/d]` (the paper's eq. 16).
    pub kappa_sigma: f64,
    /// `s_max` of the scaled optimality error.
    pub s_max: f64,
    /// `κ_d`: weight of the linear damping term for variables with only one bound.
    pub kappa_d: f64,
    /// `γ_θ` of the filter margins.
    pub gamma_theta: f64,
    /// `γ_φ` of the filter margins.
    pub gamma_phi: f64,
    /// `δ` of the switching condition.
    pub delta: f64,
    /// `s_θ` of the switching condition.
    pub s_theta: f64,
    /// `s_φ` of the switching condition.
    pub s_phi: f64,
    /// `η_φ`: Armijo constant on the barrier function.
    pub eta_phi: f64,
    /// `κ_soc`: required infeasibility reduction between second-order corrections.
    pub kappa_soc: f64,
    /// `p_max`: largest number of second-order corrections per iteration (0 disables them).
    pub max_soc: usize,
    /// `γ_α`: safety factor of the smallest step length `α_min`.
    pub gamma_alpha: f64,
    /// `θ_max = theta_max_fact · max(1, θ(x₀))` bounds the filter's infeasibility.
    pub theta_max_fact: f64,
    /// `θ_min = theta_min_fact · max(1, θ(x₀))` of the switching rule.
    pub theta_min_fact: f64,
    /// `δ̄_w⁰`: first Hessian perturbation of the inertia correction.
    pub first_hessian_perturbation: f64,
    /// `δ_w^min`.
    pub min_hessian_perturbation: f64,
    /// `δ_w^max`: the inertia correction gives up beyond it.
    pub max_hessian_perturbation: f64,
    /// `κ_w⁻`: decrease factor of `δ_w` from its last value.
    pub perturb_dec_fact: f64,
    /// `κ_w⁺`: increase factor of `δ_w`.
    pub perturb_inc_fact: f64,
    /// `κ̄_w⁺`: increase factor of `δ_w` when no perturbation was needed before.
    pub perturb_inc_fact_first: f64,
    /// `δ̄_c`: `δ_c = δ̄_c μ^κ_c` for a singular Jacobian.
    pub jacobian_regularization_value: f64,
    /// `κ_c`.
    pub jacobian_regularization_exponent: f64,
    /// Enter the feasibility restoration phase when the step size falls below `α_min`.
    pub restoration: bool,
    /// `ρ` of the ℓ1 restoration objective `ρ‖p + n‖₁ + ζ/2‖D_R(x − x_R)‖²`.
    pub resto_penalty: f64,
    /// `κ_resto`: restoration stops once `θ ≤ κ_resto θ(x_R)` at a filter-acceptable point.
    pub resto_infeasibility_reduction: f64,
    /// Print an IPOPT-like iteration log to stderr.
    pub print: bool,
}

impl Default for Settings {
    /// IPOPT's defaults: tol 1e-8, constr_viol_tol 1e-4, dual_inf_tol 1, compl_inf_tol 1e-4,
    /// acceptable level 1e-6 for 15 iterations (1e-2, 1e10, 1e-2 for the absolute ones),
    /// multipliers at most 1e10 (relative) for convergence (not IPOPT's), 3000 iterations, bound push and fraction 1e-2, μ₀ = 0.1, monotone μ with κ_ε = 10,
    /// κ_μ = 0.2, θ_μ = 1.5, τ_min = 0.99, κ_Σ = 1e10, s_max = 100, κ_d = 1e-5; filter
    /// γ_θ = 1e-5, γ_φ = 1e-8, δ = 1, s_θ = 1.1, s_φ = 2.3, η_φ = 1e-8, κ_soc = 0.99,
    /// p_max = 4, γ_α = 0.05, θ_max/θ_min factors 1e4/1e-4; inertia correction δ̄_w⁰ = 1e-4,
    /// δ_w ∈ [1e-20, 1e40], κ_w⁻ = 1/3, κ_w⁺ = 8, κ̄_w⁺ = 100, δ̄_c = 1e-8, κ_c = 1/4;
    /// restoration with ρ = 1000, κ_resto = 0.9; no printing.
    fn default() -> Self {
        Self {
            tol: 1e-8,
            constr_viol_tol: 1e-4,
            dual_inf_tol: 1.0,
            compl_inf_tol: 1e-4,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            acceptable_constr_viol_tol: 1e-2,
            acceptable_dual_inf_tol: 1e10,
            acceptable_compl_inf_tol: 1e-2,
            multiplier_max: 1e10,
            max_iter: 3000,
            bound_push: 1e-2,
            bound_frac: 1e-2,
            bound_mult_init: 1.0,
            constr_mult_init_max: 1e3,
            mu_init: 0.1,
            mu_strategy: MuStrategy::Monotone,
            barrier_tol_factor: 10.0,
            mu_linear_decrease_factor: 0.2,
            mu_superlinear_decrease_power: 1.5,
            mu_max_fact: 1e3,
            tau_min: 0.99,
            kappa_sigma: 1e10,
            s_max: 100.0,
            kappa_d: 1e-5,
            gamma_theta: 1e-5,
            gamma_phi: 1e-8,
            delta: 1.0,
            s_theta: 1.1,
            s_phi: 2.3,
            eta_phi: 1e-8,
            kappa_soc: 0.99,
            max_soc: 4,
            gamma_alpha: 0.05,
            theta_max_fact: 1e4,
            theta_min_fact: 1e-4,
            first_hessian_perturbation: 1e-4,
            min_hessian_perturbation: 1e-20,
            max_hessian_perturbation: 1e40,
            perturb_dec_fact: 1.0 / 3.0,
            perturb_inc_fact: 8.0,
            perturb_inc_fact_first: 100.0,
            jacobian_regularization_value: 1e-8,
            jacobian_regularization_exponent: 0.25,
            restoration: true,
            resto_penalty: 1000.0,
            resto_infeasibility_reduction: 0.9,
            print: false,
        }
    }
}

impl Settings {
    /// The settings of our IPOPT comparison: the defaults with `tol = 1e-10` and
    /// `constr_viol_tol = 1e-9` (IPOPT there runs with `bound_relax_factor = 0`; this solver
    /// never relaxes bounds).
    pub fn ipopt_peer() -> Self {
        Self {
            tol: 1e-10,
            constr_viol_tol: 1e-9,
            ..Self::default()
        }
    }

    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.validate_termination()?;
        self.validate_initial_point()?;
        self.validate_barrier()?;
        self.validate_filter()?;
        self.validate_inertia_correction()?;
        self.validate_restoration()
    }

    /// Termination: the tolerance of the scaled test, the absolute and acceptable levels, the
    /// multiplier bound.
    fn validate_termination(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check("tol", self.tol, pos(self.tol), POSITIVE)?;
        check(
            "constr_viol_tol",
            self.constr_viol_tol,
            pos(self.constr_viol_tol),
            POSITIVE,
        )?;
        check(
            "dual_inf_tol",
            self.dual_inf_tol,
            pos(self.dual_inf_tol),
            POSITIVE,
        )?;
        check(
            "compl_inf_tol",
            self.compl_inf_tol,
            pos(self.compl_inf_tol),
            POSITIVE,
        )?;
        check(
            "acceptable_tol",
            self.acceptable_tol,
            pos(self.acceptable_tol),
            POSITIVE,
        )?;
        let a = self.acceptable_constr_viol_tol;
        check("acceptable_constr_viol_tol", a, pos(a), POSITIVE)?;
        let a = self.acceptable_dual_inf_tol;
        check("acceptable_dual_inf_tol", a, pos(a), POSITIVE)?;
        let a = self.acceptable_compl_inf_tol;
        check("acceptable_compl_inf_tol", a, pos(a), POSITIVE)?;
        let b = self.multiplier_max;
        check("multiplier_max", b, b > 0.0, "positive")?;
        Ok(())
    }

    /// The initial point: bound push and fraction, initial multipliers.
    fn validate_initial_point(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        let b = self.bound_push;
        check("bound_push", b, pos(b), POSITIVE)?;
        let b = self.bound_frac;
        check("bound_frac", b, b > 0.0 && b <= 0.5, "in (0, 0.5]")?;
        let b = self.bound_mult_init;
        check("bound_mult_init", b, pos(b), POSITIVE)?;
        let b = self.constr_mult_init_max;
        check("constr_mult_init_max", b, nonneg(b), "non-negative")?;
        Ok(())
    }

    /// The barrier parameter and the step: the `μ` updates, the fraction to the boundary, the
    /// multiplier safeguard `κ_Σ`, the scaling bound `s_max` and the damping `κ_d`.
    fn validate_barrier(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check("mu_init", self.mu_init, pos(self.mu_init), POSITIVE)?;
        let k = self.barrier_tol_factor;
        check("barrier_tol_factor", k, pos(k), POSITIVE)?;
        let k = self.mu_linear_decrease_factor;
        check("mu_linear_decrease_factor", k, unit_open(k), "in (0, 1)")?;
        let k = self.mu_superlinear_decrease_power;
        check(
            "mu_superlinear_decrease_power",
            k,
            k > 1.0 && k < 2.0,
            "in (1, 2)",
        )?;
        check(
            "mu_max_fact",
            self.mu_max_fact,
            pos(self.mu_max_fact),
            POSITIVE,
        )?;
        check(
            "tau_min",
            self.tau_min,
            unit_open(self.tau_min),
            "in (0, 1)",
        )?;
        check(
            "kappa_sigma",
            self.kappa_sigma,
            ge1(self.kappa_sigma),
            "at least 1",
        )?;
        check("s_max", self.s_max, ge1(self.s_max), "at least 1")?;
        check(
            "kappa_d",
            self.kappa_d,
            nonneg(self.kappa_d),
            "non-negative",
        )?;
        Ok(())
    }

    /// The filter line search: margins, switching condition, Armijo, second-order
    /// corrections, `θ_max` and `θ_min`.
    fn validate_filter(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check(
            "gamma_theta",
            self.gamma_theta,
            unit_open(self.gamma_theta),
            "in (0, 1)",
        )?;
        check(
            "gamma_phi",
            self.gamma_phi,
            unit_open(self.gamma_phi),
            "in (0, 1)",
        )?;
        check("delta", self.delta, pos(self.delta), POSITIVE)?;
        check(
            "s_theta",
            self.s_theta,
            self.s_theta > 1.0,
            "greater than 1",
        )?;
        check("s_phi", self.s_phi, self.s_phi >= 1.0, "at least 1")?;
        check(
            "eta_phi",
            self.eta_phi,
            self.eta_phi > 0.0 && self.eta_phi < 0.5,
            "in (0, 0.5)",
        )?;
        check(
            "kappa_soc",
            self.kappa_soc,
            unit_open(self.kappa_soc),
            "in (0, 1)",
        )?;
        check(
            "gamma_alpha",
            self.gamma_alpha,
            unit_open(self.gamma_alpha),
            "in (0, 1)",
        )?;
        let t = self.theta_max_fact;
        check("theta_max_fact", t, pos(t), POSITIVE)?;
        let t = self.theta_min_fact;
        check(
            "theta_min_fact",
            t,
            pos(t) && t < self.theta_max_fact,
            "in (0, theta_max_fact)",
        )?;
        Ok(())
    }

    /// The inertia correction: the Hessian perturbations and the Jacobian regularisation.
    fn validate_inertia_correction(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        let d0 = self.first_hessian_perturbation;
        check("first_hessian_perturbation", d0, pos(d0), POSITIVE)?;
        let dmin = self.min_hessian_perturbation;
        check(
            "min_hessian_perturbation",
            dmin,
            pos(dmin) && dmin <= d0,
            "in (0, first]",
        )?;
        let dmax = self.max_hessian_perturbation;
        check(
            "max_hessian_perturbation",
            dmax,
            dmax >= d0,
            "at least the first perturbation",
        )?;
        let k = self.perturb_dec_fact;
        check("perturb_dec_fact", k, unit_open(k), "in (0, 1)")?;
        let k = self.perturb_inc_fact;
        check(
            "perturb_inc_fact",
            k,
            k > 1.0 && k.is_finite(),
            "greater than 1",
        )?;
        let k = self.perturb_inc_fact_first;
        check(
            "perturb_inc_fact_first",
            k,
            k > 1.0 && k.is_finite(),
            "greater than 1",
        )?;
        let d = self.jacobian_regularization_value;
        check("jacobian_regularization_value", d, pos(d), POSITIVE)?;
        let k = self.jacobian_regularization_exponent;
        check(
            "jacobian_regularization_exponent",
            k,
            nonneg(k),
            "non-negative",
        )?;
        Ok(())
    }

    /// The restoration phase.
    fn validate_restoration(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        let r = self.resto_penalty;
        check("resto_penalty", r, pos(r), POSITIVE)?;
        let r = self.resto_infeasibility_reduction;
        check(
            "resto_infeasibility_reduction",
            r,
            unit_open(r),
            "in (0, 1)",
        )?;
        Ok(())
    }
}

/// Positive and finite.
fn pos(v: f64) -> bool {
    v > 0.0 && v.is_finite()
}

/// In `(0, 1)`.
fn unit_open(v: f64) -> bool {
    v > 0.0 && v < 1.0
}

/// In `[1, ∞)`.
fn ge1(v: f64) -> bool {
    (1.0..f64::INFINITY).contains(&v)
}

/// In `[0, ∞)`.
fn nonneg(v: f64) -> bool {
    (0.0..f64::INFINITY).contains(&v)
}

/// The message of a failed [`pos`].
const POSITIVE: &str = "positive and finite";

/// Termination status of [`super::solve`].
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// The scaled error `E_0 ≤ tol` and the absolute tolerances hold.
    Converged,
    /// The acceptable level held for `acceptable_iter` consecutive iterations.
    Acceptable,
    /// Iteration limit reached.
    MaxIterations,
    /// The restoration phase failed to find a point acceptable to the filter.
    RestorationFailed,
    /// Locally infeasible: the restoration phase converged to a stationary point of the
    /// infeasibility with nonzero violation.
    Infeasible,
    /// The problem functions returned non-finite values at the start or where the solver
    /// could not avoid them.
    NonFinite,
    /// Inconsistent problem data or settings.
    InvalidInput(String),
    /// The inertia correction exceeded `δ_w^max` or the linear solve failed.
    SearchDirectionFailed,
}

impl Status {
    /// Whether the solve ended at a solution: [`Status::Converged`], or [`Status::Acceptable`]
    /// (the reduced `acceptable_*` tolerances).
    pub fn is_converged(&self) -> bool {
        matches!(self, Status::Converged | Status::Acceptable)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Converged => write!(f, "converged"),
            Status::Acceptable => write!(f, "converged to an acceptable level"),
            Status::MaxIterations => write!(f, "iteration limit reached"),
            Status::RestorationFailed => write!(f, "restoration phase failed"),
            Status::Infeasible => write!(f, "locally infeasible"),
            Status::NonFinite => write!(f, "non-finite function values"),
            Status::InvalidInput(why) => write!(f, "invalid input: {why}"),
            Status::SearchDirectionFailed => write!(f, "search direction computation failed"),
        }
    }
}

/// Which kind of step an iteration took.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// No step (the solver stopped at this iterate).
    None,
    /// Newton step accepted by the filter line search.
    Normal,
    /// Second-order correction accepted.
    SecondOrderCorrection,
    /// The point returned by the feasibility restoration phase.
    Restoration,
}

/// What happened in one iteration: point quantities at the iterate `k`, step quantities for
/// the step taken from it (zero when the solver stopped there).
#[derive(Clone, Debug, PartialEq)]
pub struct IterationLog {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `f(x_k)`.
    pub objective: f64,
    /// Unscaled primal residual `‖c(x) − s‖∞` (IPOPT's `inf_pr`).
    pub constraint_violation: f64,
    /// Unscaled dual residual `‖∇f − Jᵀλ − z‖∞` over `x` and the slacks (`inf_du`).
    pub stationarity: f64,
    /// Unscaled complementarity `max |z|·distance` (at `μ = 0`).
    pub complementarity: f64,
    /// Barrier parameter used for the step.
    pub mu: f64,
    /// Max-norm of the primal search direction (of the step taken: SOC or Newton).
    pub step_norm: f64,
    /// Primal step length.
    pub alpha_primal: f64,
    /// Dual (bound-multiplier) step length.
    pub alpha_dual: f64,
    /// Hessian perturbation `δ_w`.
    pub delta_w: f64,
    /// Jacobian perturbation `δ_c`.
    pub delta_c: f64,
    /// Numeric factorisations of the KKT matrix in this iteration.
    pub factorizations: usize,
    /// Trial points of the line search (second-order corrections included).
    pub line_search_trials: usize,
    /// Inner iterations of the restoration phase (0 unless `kind` is `Restoration`).
    pub restoration_iterations: usize,
    /// Kind of the step.
    pub kind: StepKind,
    /// Wall time of function and derivative evaluations, in seconds.
    pub eval_time_s: f64,
    /// Wall time of the KKT factorisations and solves, in seconds.
    pub factor_time_s: f64,
}

/// Result of [`super::solve`].
#[derive(Clone, Debug)]
pub struct Solution {
    /// Termination status.
    pub status: Status,
    /// Final iterate (strictly inside the finite bounds unless a variable is fixed).
    pub x: Vec<f64>,
    /// Constraint multipliers, `L = f − λᵀc − zᵀx`: `λ_i ≥ 0` on the lower side of row `i`,
    /// `λ_i ≤ 0` on the upper side, any sign for equalities, 0 for free rows.
    pub lambda: Vec<f64>,
    /// Bound multipliers `z = z_L − z_U`: `z_j ≥ 0` on a lower bound, `≤ 0` on an upper one.
    pub z: Vec<f64>,
    /// `f(x)`.
    pub objective: f64,
    /// Max-norm violation of the rows `lo ≤ c(x) ≤ hi` (the bounds hold by construction).
    pub constraint_violation: f64,
    /// Relative stationarity `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)` (as [`crate::sqp`] reports).
    pub stationarity: f64,
    /// Unscaled stationarity `‖∇f − Jᵀλ − z‖∞`.
    pub stationarity_abs: f64,
    /// IPOPT's multiplier-scaled stationarity `‖∇f − Jᵀλ − z‖∞ / s_d`.
    pub stationarity_ipopt: f64,
    /// Unscaled complementarity `max |z|·distance` over the bounds of `x` and the slacks.
    pub complementarity: f64,
    /// Steps taken (IPOPT's count): `log.len() − 1`, the last entry being the final iterate.
    pub iterations: usize,
    /// One entry per iteration.
    pub log: Vec<IterationLog>,
    /// Total wall time of function and derivative evaluations, in seconds.
    pub eval_time_s: f64,
    /// Total wall time of KKT factorisations and solves, in seconds.
    pub factor_time_s: f64,
    /// Total wall time of [`super::solve`], in seconds.
    pub wall_time_s: f64,
}

/// Header of the iteration log, matching [`log_line`].
pub fn log_header() -> String {
    format!(
        "{:>4} {:>14} {:>8} {:>8} {:>5} {:>8} {:>5} {:>8} {:>8} {:>3}",
        "iter",
        "objective",
        "inf_pr",
        "inf_du",
        "lg(mu)",
        "||d||",
        "lg(rg)",
        "alpha_du",
        "alpha_pr",
        "ls"
    )
}

/// One IPOPT-like log line: iteration (with `r` after a restoration step, `s` after an
/// accepted second-order correction), objective, `inf_pr`, `inf_du`, `log₁₀ μ`, `‖d‖∞`,
/// `log₁₀ δ_w` (`-` when zero), dual and primal step lengths and line-search trials.
pub fn log_line(l: &IterationLog) -> String {
    let lg = |v: f64| {
        if v > 0.0 {
            format!("{:.1}", v.log10())
        } else {
            "-".to_string()
        }
    };
    let mark = match l.kind {
        StepKind::Restoration => "r",
        StepKind::SecondOrderCorrection => "s",
        StepKind::Normal | StepKind::None => " ",
    };
    format!(
        "{:>3}{mark} {:>14.7e} {:>8.2e} {:>8.2e} {:>5} {:>8.2e} {:>5} {:>8.2e} {:>8.2e} {:>3}",
        l.iteration,
        l.objective,
        l.constraint_violation,
        l.stationarity,
        lg(l.mu),
        l.step_norm,
        lg(l.delta_w),
        l.alpha_dual,
        l.alpha_primal,
        l.line_search_trials
    )
}
