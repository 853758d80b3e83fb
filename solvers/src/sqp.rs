//! Line-search SQP for [`Nlp`] problems, with Clarabel solving the QP subproblems.
//!
//! Each iteration solves the convex QP
//!
//! ```text
//!     min_d ½ dᵀB d + ∇f(x)ᵀd
//!     s.t.  lo ≤ c(x) + J(x) d ≤ hi,   x_l ≤ x + d ≤ x_u,
//! ```
//!
//! where `B` is the Lagrangian Hessian (exact, made positive definite if necessary) or a
//! Powell-damped BFGS approximation. Its multipliers are the new multiplier estimates, and the
//! step is globalised by an Armijo backtracking line search on the ℓ1 merit function
//! `φ(x) = f(x) + ν Σ_i viol_i(x)` with a second-order correction when the full step is rejected.
//!
//! **QP form.** The QP goes to Clarabel as `min ½dᵀPd + qᵀd s.t. A d + s = b, s ∈ K` with `K` a
//! zero cone (equality rows and fixed variables) followed by a nonnegative cone (one row per
//! finite side of every inequality row and every finite variable bound, so `s = b − A d ≥ 0`).
//! The sparsity patterns of `P` (upper triangle) and `A` are built once with explicit zeros,
//! so later iterations overwrite values in place (`update_P/q/A/b`) instead of rebuilding the
//! solver, unless [`Settings::reuse_qp`] is off or Clarabel refuses the update.
//!
//! **Convexification** (exact Hessian). Clarabel needs `P ⪰ 0`. The Hessian `H` is tested by a
//! sparse `LDLᵀ` factorisation (QDLDL, AMD ordering, no pivoting, which is an exact inertia
//! test for `H + δI`): if it is not positive definite, first `ρ Σ_{i∈W} ∇c_i∇c_iᵀ` is added for
//! a working set `W` (all equality rows and fixed variables, plus inequality rows and bounds
//! that are active at `x` and carried a nonzero multiplier in the previous QP), with the
//! matching linear term so that the QP objective gains `½ρ‖c_W + J_W d − bound_W‖²`. That term
//! vanishes, with zero gradient, wherever the working constraints hold, so the QP solution and
//! multipliers are unchanged when `W` is the QP's active set, and Newton's local convergence is
//! kept for problems whose Hessian is only positive definite on the constraints' tangent space
//! (HS 71, for example). `ρ` is tried at `ρ₀·{1, 10², 10⁴}` with
//! `ρ₀ = max(1, max|H|) / min_W ‖∇c_i‖²`. Rows with more than
//! [`Settings::convexification_max_row_nnz`] nonzeros never enter `W` (their `∇c∇cᵀ` would be
//! dense). If that fails, `δI` is added with `δ` starting at
//! [`Settings::regularization_min`] (or a third of the last successful `δ`) and growing ×10 until
//! the factorisation is positive definite.
//!
//! **BFGS.** With [`Settings::force_bfgs`] or when [`Nlp::has_exact_hessian`] is `false`, `B`
//! is a dense `n × n` damped BFGS matrix (Powell damping with 0.2/0.8, Shanno–Phua scaling of the
//! initial identity). `P` is then dense, so each QP costs `O(n³)`: practical up to a few hundred
//! variables, and refused above [`Settings::max_bfgs_variables`].
//!
//! **Infeasible subproblems.** When Clarabel reports the QP primal infeasible, the step comes
//! from the elastic (Sℓ1QP) problem with the constraints relaxed by `v, w ≥ 0` at cost
//! `ν Σ (v + w)`, with `ν` raised ×100 (up to `1e8·max(1, ‖∇f‖∞)`) until the linearised
//! violation drops by at least 10 %. If even the largest `ν` reduces it by less than a relative
//! `1e-6`, the iterate is a stationary point of the infeasibility and [`Status::Infeasible`] is
//! returned.
//!
//! **Multipliers.** `L = f − λᵀc − zᵀx`; `λ_i ≥ 0` on a lower side, `≤ 0` on an upper side,
//! free for equalities; same for the bound multipliers `z`. Stationarity is
//! `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)`, measured at `x_k` with the multipliers of the QP solved at
//! `x_k`; complementarity is `max |λ_i| · (distance of c_i to the side it is attached to)`, and
//! likewise for `z`.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettings};
use clarabel::solver::traits::Settings as _;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

use crate::nlp::{Nlp, INFINITE_BOUND};

/// Settings of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Maximum number of iterations (QP subproblems at distinct iterates).
    pub max_iterations: usize,
    /// Constraint tolerance: max-norm of the constraint-row violation.
    pub tol_constraint: f64,
    /// Relative stationarity tolerance on `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)`.
    pub tol_stationarity: f64,
    /// Absolute complementarity tolerance on `max |λ_i|·gap_i` (see the module documentation).
    pub tol_complementarity: f64,
    /// Penalty safety factor: the ℓ1 penalty is kept at `ν ≥ penalty_factor · ‖λ‖∞`.
    pub penalty_factor: f64,
    /// Armijo sufficient-decrease constant η.
    pub armijo: f64,
    /// Backtracking factor applied to the step length after a rejected trial.
    pub backtrack: f64,
    /// Smallest step length tried before giving up with [`Status::LineSearchFailed`].
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected.
    pub second_order_correction: bool,
    /// Use damped BFGS even if the problem provides an exact Hessian.
    pub force_bfgs: bool,
    /// Largest `n` accepted in BFGS mode (dense `n × n` Hessian approximation).
    pub max_bfgs_variables: usize,
    /// Add `ρ ∇c_W ∇c_Wᵀ` on the working set before resorting to `δI` (exact Hessian only).
    pub working_set_convexification: bool,
    /// Rows with more nonzeros than this are left out of the working-set convexification.
    pub convexification_max_row_nnz: usize,
    /// First `δ` of the `δI` Hessian regularisation.
    pub regularization_min: f64,
    /// Largest `δ` tried before giving up with [`Status::QpFailed`].
    pub regularization_max: f64,
    /// Overwrite the data of the existing Clarabel solver (same pattern) instead of rebuilding.
    pub reuse_qp: bool,
    /// Clarabel `direct_solve_method`: `"auto"`, `"qdldl"` or `"faer"`.
    pub qp_direct_solve_method: String,
    /// Clarabel feasibility and (absolute and relative) gap tolerance.
    pub qp_tolerance: f64,
    /// Clarabel iteration limit.
    pub qp_max_iterations: u32,
}

impl Default for Settings {
    /// 200 iterations; constraint tolerance 1e-8 (max-norm), stationarity 1e-6 (relative),
    /// complementarity 1e-6; penalty factor 1.1; Armijo η = 1e-4, backtracking ×0.5 down to a
    /// step of 1e-10; second-order correction on; exact Hessian when available; BFGS up to
    /// 2000 variables; working-set convexification on, rows up to 64 nonzeros; δ from 1e-8 to
    /// 1e12; QP reuse on; Clarabel `"auto"` with tolerance 1e-9 and 200 iterations.
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tol_constraint: 1e-8,
            tol_stationarity: 1e-6,
            tol_complementarity: 1e-6,
            penalty_factor: 1.1,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            second_order_correction: true,
            force_bfgs: false,
            max_bfgs_variables: 2000,
            working_set_convexification: true,
            convexification_max_row_nnz: 64,
            regularization_min: 1e-8,
            regularization_max: 1e12,
            reuse_qp: true,
            qp_direct_solve_method: "auto".to_string(),
            qp_tolerance: 1e-9,
            qp_max_iterations: 200,
        }
    }
}

/// Termination status of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Constraint, stationarity and complementarity tolerances met.
    Converged,
    /// Iteration limit reached; the last iterate is returned.
    MaxIterations,
    /// No step length down to [`Settings::min_step`] decreased the merit function enough.
    LineSearchFailed,
    /// A QP subproblem could not be solved (Clarabel status or reason attached).
    QpFailed(String),
    /// The iterate is a stationary point of the constraint violation: the linearised
    /// constraints are inconsistent and the elastic QP cannot reduce the violation.
    Infeasible,
    /// The problem functions returned non-finite values at the start or at an accepted point.
    NonFinite,
    /// Inconsistent problem data or settings (lengths, crossed bounds, indices out of range).
    InvalidInput(String),
}

/// What happened in one SQP iteration. Point quantities refer to the iterate `x_k` at which
/// the QP was solved; `step_norm` and `alpha` to the step taken from it (`alpha = 0` when the
/// solver stopped at `x_k`).
#[derive(Clone, Debug, PartialEq)]
pub struct IterationLog {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `f(x_k)`.
    pub objective: f64,
    /// Max-norm constraint violation at `x_k`.
    pub constraint_violation: f64,
    /// Relative stationarity at `x_k` with the QP multipliers.
    pub stationarity: f64,
    /// Complementarity at `x_k` with the QP multipliers.
    pub complementarity: f64,
    /// Max-norm of the QP step `d`.
    pub step_norm: f64,
    /// Accepted step length (0 if no step was taken).
    pub alpha: f64,
    /// Clarabel iterations summed over all QPs of this iteration.
    pub qp_iterations: u32,
    /// Wall time of all QP setups, updates and solves of this iteration, in seconds.
    pub qp_time_s: f64,
    /// Number of QPs solved in this iteration (retries, elastic re-solves and SOC included).
    pub qp_solves: usize,
    /// Number of those that (re)built a Clarabel solver instead of updating one in place.
    pub qp_rebuilds: usize,
    /// ℓ1 merit penalty ν used in the line search.
    pub penalty: f64,
    /// `δ` added to the Hessian diagonal.
    pub regularization: f64,
    /// `ρ` of the working-set convexification (0 if unused).
    pub convexification: f64,
    /// The step came from the elastic QP (linearisation inconsistent).
    pub elastic: bool,
    /// The step is a second-order correction.
    pub second_order_correction: bool,
}

/// Result of [`solve`].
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
    /// Relative stationarity `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)` at `x`.
    pub stationarity: f64,
    /// Complementarity at `x`.
    pub complementarity: f64,
    /// Iterations performed (equals `log.len()`).
    pub iterations: usize,
    /// One entry per iteration.
    pub log: Vec<IterationLog>,
    /// Total wall time spent in Clarabel (setup, updates and solves), in seconds.
    pub qp_time_s: f64,
    /// Total wall time of [`solve`], in seconds.
    pub wall_time_s: f64,
}

/// Kind of a constraint row.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RowType {
    Free,
    Eq,
    Lo,
    Up,
    Range,
}

/// One row of the QP's `A d + s = b`.
#[derive(Clone, Copy, Debug)]
enum QpRow {
    /// Equality row `J_i d (+ v − w) = lo_i − c_i`.
    Eq(usize),
    /// Lower side `−J_i d (− v + w) ≤ c_i − lo_i`.
    Lo(usize),
    /// Upper side `J_i d (+ v − w) ≤ hi_i − c_i`.
    Up(usize),
    /// Fixed variable `d_j = x_l − x_j`.
    Fix(usize),
    /// Lower bound `−d_j ≤ x_j − x_l`.
    LoVar(usize),
    /// Upper bound `d_j ≤ x_u − x_j`.
    UpVar(usize),
    /// Elastic variable `−v_e ≤ 0`.
    ElV(usize),
    /// Elastic variable `−w_e ≤ 0`.
    ElW(usize),
}

/// Validated problem data.
struct Problem {
    n: usize,
    m: usize,
    xl: Vec<f64>,
    xu: Vec<f64>,
    cl: Vec<f64>,
    cu: Vec<f64>,
    row_type: Vec<RowType>,
    jac: Vec<(usize, usize)>,
    /// Jacobian triplets of each row.
    row_entries: Vec<Vec<usize>>,
    hess: Vec<(usize, usize)>,
    exact: bool,
}

impl Problem {
    fn is_fixed(&self, j: usize) -> bool {
        self.xl[j] == self.xu[j]
    }

    /// ℓ1 and max-norm violation of constraint values `c`.
    fn violation(&self, c: &[f64]) -> (f64, f64) {
        let mut l1 = 0.0;
        let mut linf: f64 = 0.0;
        for (i, &ci) in c.iter().enumerate().take(self.m) {
            let (lo, hi) = (self.cl[i], self.cu[i]);
            let v = match self.row_type[i] {
                RowType::Free => 0.0,
                RowType::Eq => (ci - lo).abs(),
                RowType::Lo => (lo - ci).max(0.0),
                RowType::Up => (ci - hi).max(0.0),
                RowType::Range => (lo - ci).max(ci - hi).max(0.0),
            };
            let v = if v.is_nan() { f64::INFINITY } else { v };
            l1 += v;
            linf = linf.max(v);
        }
        (l1, linf)
    }

    /// `J d` for Jacobian values `jv`.
    fn jac_times(&self, jv: &[f64], d: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        for (&(r, c), v) in self.jac.iter().zip(jv) {
            out[r] += v * d[c];
        }
        out
    }

    /// `Jᵀ λ` for Jacobian values `jv`.
    fn jac_transpose_times(&self, jv: &[f64], lambda: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        for (&(r, c), v) in self.jac.iter().zip(jv) {
            out[c] += v * lambda[r];
        }
        out
    }

    /// (stationarity, complementarity) at `x`.
    fn kkt(
        &self,
        x: &[f64],
        g: &[f64],
        jv: &[f64],
        c: &[f64],
        lambda: &[f64],
        z: &[f64],
    ) -> (f64, f64) {
        let jtl = self.jac_transpose_times(jv, lambda);
        let gnorm = norm_inf(g);
        let mut stat: f64 = 0.0;
        for j in 0..self.n {
            stat = stat.max((g[j] - jtl[j] - z[j]).abs());
        }
        let stat = stat / gnorm.max(1.0);
        let comp_term = |mult: f64, val: f64, lo: f64, hi: f64| {
            if mult > 0.0 {
                if lo.is_finite() {
                    mult * (val - lo).abs()
                } else {
                    mult
                }
            } else if mult < 0.0 {
                if hi.is_finite() {
                    -mult * (hi - val).abs()
                } else {
                    -mult
                }
            } else {
                0.0
            }
        };
        let mut comp: f64 = 0.0;
        for i in 0..self.m {
            if matches!(self.row_type[i], RowType::Lo | RowType::Up | RowType::Range) {
                comp = comp.max(comp_term(lambda[i], c[i], self.cl[i], self.cu[i]));
            }
        }
        for j in 0..self.n {
            if !self.is_fixed(j) {
                comp = comp.max(comp_term(z[j], x[j], self.xl[j], self.xu[j]));
            }
        }
        (nan_to_inf(stat), nan_to_inf(comp))
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}

fn nan_to_inf(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|a| a.is_finite())
}

/// Assembles `(row, column)` entries into a CSC pattern; returns `(colptr, rowval, map)` with
/// `map[k]` the position of entry `k` (duplicates share a position).
fn assemble(ncols: usize, entries: &[(usize, usize)]) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..entries.len()).collect();
    order.sort_by_key(|&k| (entries[k].1, entries[k].0));
    let mut colptr = vec![0usize; ncols + 1];
    let mut rowval = Vec::with_capacity(entries.len());
    let mut map = vec![0usize; entries.len()];
    let mut last: Option<(usize, usize)> = None;
    for &k in &order {
        let (r, c) = entries[k];
        if last != Some((r, c)) {
            rowval.push(r);
            colptr[c + 1] += 1;
            last = Some((r, c));
        }
        map[k] = rowval.len() - 1;
    }
    for c in 0..ncols {
        colptr[c + 1] += colptr[c];
    }
    (colptr, rowval, map)
}

/// Position of `(row, col)` in a CSC pattern.
fn csc_index(colptr: &[usize], rowval: &[usize], row: usize, col: usize) -> Option<usize> {
    let (a, b) = (colptr[col], colptr[col + 1]);
    rowval[a..b].binary_search(&row).ok().map(|p| a + p)
}

/// Source of an `A` entry's value.
#[derive(Clone, Copy)]
enum ASource {
    /// `sign · J[k]`.
    Jac(usize, f64),
    /// A constant.
    Const(f64),
}

/// Result of one QP solve.
struct QpResult {
    /// Primal solution (`d`, then elastic variables if any).
    x: Vec<f64>,
    /// Clarabel duals, one per QP row.
    duals: Vec<f64>,
}

/// Outcome class of a QP solve.
enum QpOutcome {
    Ok(QpResult),
    Infeasible,
    Failed(String),
}

/// A QP with a fixed pattern and its (cached) Clarabel solver.
struct QpWorkspace {
    nvar: usize,
    rows: Vec<QpRow>,
    n_zero: usize,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_sources: Vec<(usize, ASource)>,
    a_nnz: usize,
    solver: Option<DefaultSolver<f64>>,
}

/// Timing and counters of QP work within one iteration.
#[derive(Default)]
struct QpStats {
    iterations: u32,
    time_s: f64,
    solves: usize,
    rebuilds: usize,
}

impl QpWorkspace {
    /// Builds the QP structure; with `elastic`, every non-free row gets elastic variables.
    fn new(prob: &Problem, p_colptr: &[usize], p_rowval: &[usize], elastic: bool) -> Self {
        let n = prob.n;
        let mut elastic_index = vec![None; prob.m];
        let mut n_elastic = 0;
        if elastic {
            for (slot, &kind) in elastic_index.iter_mut().zip(&prob.row_type) {
                if kind != RowType::Free {
                    *slot = Some(n_elastic);
                    n_elastic += 1;
                }
            }
        }
        let nvar = n + 2 * n_elastic;
        let mut zero_rows = Vec::new();
        let mut pos_rows = Vec::new();
        for i in 0..prob.m {
            match prob.row_type[i] {
                RowType::Free => {}
                RowType::Eq => zero_rows.push(QpRow::Eq(i)),
                RowType::Lo => pos_rows.push(QpRow::Lo(i)),
                RowType::Up => pos_rows.push(QpRow::Up(i)),
                RowType::Range => {
                    pos_rows.push(QpRow::Lo(i));
                    pos_rows.push(QpRow::Up(i));
                }
            }
        }
        for j in 0..n {
            if prob.is_fixed(j) {
                zero_rows.push(QpRow::Fix(j));
            } else {
                if prob.xl[j].is_finite() {
                    pos_rows.push(QpRow::LoVar(j));
                }
                if prob.xu[j].is_finite() {
                    pos_rows.push(QpRow::UpVar(j));
                }
            }
        }
        for e in 0..n_elastic {
            pos_rows.push(QpRow::ElV(e));
        }
        for e in 0..n_elastic {
            pos_rows.push(QpRow::ElW(e));
        }
        let n_zero = zero_rows.len();
        let rows: Vec<QpRow> = zero_rows.into_iter().chain(pos_rows).collect();

        let mut entries = Vec::new();
        let mut sources = Vec::new();
        for (r, row) in rows.iter().enumerate() {
            let mut constraint_row = |i: usize, sign: f64| {
                for &k in &prob.row_entries[i] {
                    entries.push((r, prob.jac[k].1));
                    sources.push(ASource::Jac(k, sign));
                }
                if let Some(e) = elastic_index[i] {
                    entries.push((r, n + e));
                    sources.push(ASource::Const(sign));
                    entries.push((r, n + n_elastic + e));
                    sources.push(ASource::Const(-sign));
                }
            };
            match *row {
                QpRow::Eq(i) | QpRow::Up(i) => constraint_row(i, 1.0),
                QpRow::Lo(i) => constraint_row(i, -1.0),
                QpRow::Fix(j) | QpRow::UpVar(j) => {
                    entries.push((r, j));
                    sources.push(ASource::Const(1.0));
                }
                QpRow::LoVar(j) => {
                    entries.push((r, j));
                    sources.push(ASource::Const(-1.0));
                }
                QpRow::ElV(e) => {
                    entries.push((r, n + e));
                    sources.push(ASource::Const(-1.0));
                }
                QpRow::ElW(e) => {
                    entries.push((r, n + n_elastic + e));
                    sources.push(ASource::Const(-1.0));
                }
            }
        }
        let (a_colptr, a_rowval, map) = assemble(nvar, &entries);
        let a_nnz = a_rowval.len();
        let a_sources = map.into_iter().zip(sources).collect();

        let mut pc = p_colptr.to_vec();
        let last = *pc.last().unwrap_or(&0);
        pc.resize(nvar + 1, last);
        Self {
            nvar,
            rows,
            n_zero,
            p_colptr: pc,
            p_rowval: p_rowval.to_vec(),
            a_colptr,
            a_rowval,
            a_sources,
            a_nnz,
            solver: None,
        }
    }

    fn a_values(&self, jv: &[f64]) -> Vec<f64> {
        let mut vals = vec![0.0; self.a_nnz];
        for &(idx, src) in &self.a_sources {
            vals[idx] += match src {
                ASource::Jac(k, s) => s * jv[k],
                ASource::Const(v) => v,
            };
        }
        vals
    }

    /// Right-hand side `b` for constraint values `c` at `x`.
    fn b_values(&self, prob: &Problem, x: &[f64], c: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|row| match *row {
                QpRow::Eq(i) => prob.cl[i] - c[i],
                QpRow::Lo(i) => c[i] - prob.cl[i],
                QpRow::Up(i) => prob.cu[i] - c[i],
                QpRow::Fix(j) => prob.xl[j] - x[j],
                QpRow::LoVar(j) => x[j] - prob.xl[j],
                QpRow::UpVar(j) => prob.xu[j] - x[j],
                QpRow::ElV(_) | QpRow::ElW(_) => 0.0,
            })
            .collect()
    }

    /// Multipliers `(λ, z)` from the QP duals.
    fn multipliers(&self, prob: &Problem, duals: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut lambda = vec![0.0; prob.m];
        let mut z = vec![0.0; prob.n];
        for (row, &y) in self.rows.iter().zip(duals) {
            match *row {
                QpRow::Eq(i) | QpRow::Up(i) => lambda[i] -= y,
                QpRow::Lo(i) => lambda[i] += y,
                QpRow::Fix(j) | QpRow::UpVar(j) => z[j] -= y,
                QpRow::LoVar(j) => z[j] += y,
                QpRow::ElV(_) | QpRow::ElW(_) => {}
            }
        }
        (lambda, z)
    }

    fn cones(&self) -> Vec<SupportedConeT<f64>> {
        let mut cones = Vec::new();
        if self.n_zero > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.n_zero));
        }
        let npos = self.rows.len() - self.n_zero;
        if npos > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(npos));
        }
        cones
    }

    /// Solves the QP with the given data; `fresh` forces a rebuild of the Clarabel solver.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        p_vals: &[f64],
        q: &[f64],
        a_vals: &[f64],
        b: &[f64],
        settings: &Settings,
        fresh: bool,
        stats: &mut QpStats,
    ) -> QpOutcome {
        let start = Instant::now();
        let mut updated = false;
        if !fresh && settings.reuse_qp {
            if let Some(solver) = self.solver.as_mut() {
                if solver.is_data_update_allowed() {
                    let pv = p_vals.to_vec();
                    let av = a_vals.to_vec();
                    let qv = q.to_vec();
                    let bv = b.to_vec();
                    updated = solver.update_P(&pv).is_ok()
                        && solver.update_A(&av).is_ok()
                        && solver.update_q(&qv).is_ok()
                        && solver.update_b(&bv).is_ok();
                }
            }
        }
        if !updated {
            self.solver = None;
            let p = CscMatrix::new(
                self.nvar,
                self.nvar,
                self.p_colptr.clone(),
                self.p_rowval.clone(),
                p_vals.to_vec(),
            );
            let a = CscMatrix::new(
                self.rows.len(),
                self.nvar,
                self.a_colptr.clone(),
                self.a_rowval.clone(),
                a_vals.to_vec(),
            );
            stats.rebuilds += 1;
            match DefaultSolver::new(&p, q, &a, b, &self.cones(), clarabel_settings(settings)) {
                Ok(s) => self.solver = Some(s),
                Err(e) => {
                    stats.time_s += start.elapsed().as_secs_f64();
                    stats.solves += 1;
                    return QpOutcome::Failed(format!("Clarabel setup: {e}"));
                }
            }
        }
        let Some(solver) = self.solver.as_mut() else {
            return QpOutcome::Failed("Clarabel solver missing".to_string());
        };
        solver.solve();
        stats.time_s += start.elapsed().as_secs_f64();
        stats.solves += 1;
        let sol = &solver.solution;
        stats.iterations += sol.iterations;
        let finite = all_finite(&sol.x) && all_finite(&sol.z);
        let result = || QpResult {
            x: sol.x.clone(),
            duals: sol.z.clone(),
        };
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved if finite => QpOutcome::Ok(result()),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpOutcome::Infeasible
            }
            SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
                if finite && sol.r_prim <= 1e-6 && sol.r_dual <= 1e-6 =>
            {
                QpOutcome::Ok(result())
            }
            status => QpOutcome::Failed(format!("Clarabel status {status:?}")),
        }
    }
}

fn clarabel_settings(settings: &Settings) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter: settings.qp_max_iterations,
        tol_feas: settings.qp_tolerance,
        tol_gap_abs: settings.qp_tolerance,
        tol_gap_rel: settings.qp_tolerance,
        direct_solve_method: settings.qp_direct_solve_method.clone(),
        ..DefaultSettings::default()
    }
}

/// Hessian model: the pattern of the QP's `P` block over `d` and how to fill it.
struct HessianModel {
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    /// Position of each NLP Hessian triplet in `P` (exact mode).
    hess_map: Vec<usize>,
    /// Position of each diagonal entry.
    diag_map: Vec<usize>,
    /// Whether each constraint row may enter the working-set convexification.
    row_convexifiable: Vec<bool>,
    /// Sparse `LDLᵀ` used as a positive-definiteness test (exact mode).
    ldl: Option<QDLDLFactorisation<f64>>,
    /// Dense BFGS matrix (BFGS mode).
    bfgs: Option<DMatrix<f64>>,
    bfgs_scaled: bool,
    last_delta: f64,
}

impl HessianModel {
    fn new(prob: &Problem, settings: &Settings) -> Result<Self, String> {
        let n = prob.n;
        let mut entries: Vec<(usize, usize)> = Vec::new();
        let mut row_convexifiable = vec![false; prob.m];
        if prob.exact {
            for &(r, c) in &prob.hess {
                entries.push((r.min(c), r.max(c)));
            }
            if settings.working_set_convexification {
                for (i, flag) in row_convexifiable.iter_mut().enumerate() {
                    if prob.row_type[i] == RowType::Free {
                        continue;
                    }
                    let mut cols: Vec<usize> =
                        prob.row_entries[i].iter().map(|&k| prob.jac[k].1).collect();
                    cols.sort_unstable();
                    cols.dedup();
                    if cols.len() > settings.convexification_max_row_nnz {
                        continue;
                    }
                    *flag = true;
                    for (a, &ca) in cols.iter().enumerate() {
                        for &cb in &cols[a..] {
                            entries.push((ca, cb));
                        }
                    }
                }
            }
        } else {
            for j in 0..n {
                for i in 0..j {
                    entries.push((i, j));
                }
            }
        }
        let n_hess = if prob.exact { prob.hess.len() } else { 0 };
        for j in 0..n {
            entries.push((j, j));
        }
        let (p_colptr, p_rowval, map) = assemble(n, &entries);
        let hess_map = map[..n_hess].to_vec();
        let diag_map = (0..n)
            .map(|j| csc_index(&p_colptr, &p_rowval, j, j).unwrap_or(0))
            .collect();
        let mut model = Self {
            p_colptr,
            p_rowval,
            hess_map,
            diag_map,
            row_convexifiable,
            ldl: None,
            bfgs: None,
            bfgs_scaled: false,
            last_delta: 0.0,
        };
        if prob.exact {
            if n > 0 {
                let mut vals = vec![0.0; model.p_rowval.len()];
                for &k in &model.diag_map {
                    vals[k] = 1.0;
                }
                let mat =
                    CscMatrix::new(n, n, model.p_colptr.clone(), model.p_rowval.clone(), vals);
                let opts = QDLDLSettings {
                    regularize_enable: false,
                    ..QDLDLSettings::default()
                };
                model.ldl = Some(
                    QDLDLFactorisation::new(&mat, Some(opts))
                        .map_err(|e| format!("LDL setup failed: {e}"))?,
                );
            }
        } else {
            model.bfgs = Some(DMatrix::identity(n, n));
        }
        Ok(model)
    }

    fn nnz(&self) -> usize {
        self.p_rowval.len()
    }

    /// `true` if the matrix with values `vals` is positive definite.
    fn is_positive_definite(&mut self, vals: &[f64]) -> bool {
        let n = self.diag_map.len();
        let Some(ldl) = self.ldl.as_mut() else {
            return true;
        };
        let idx: Vec<usize> = (0..vals.len()).collect();
        ldl.update_values(&idx, vals);
        ldl.refactor().is_ok() && ldl.positive_inertia() == n && all_finite(&ldl.D)
    }

    /// BFGS matrix as `P` values (upper triangle, column-major).
    fn bfgs_values(&self) -> Vec<f64> {
        let mut vals = vec![0.0; self.nnz()];
        if let Some(b) = &self.bfgs {
            let n = b.nrows();
            for j in 0..n {
                for i in 0..=j {
                    if let Some(k) = csc_index(&self.p_colptr, &self.p_rowval, i, j) {
                        vals[k] = b[(i, j)];
                    }
                }
            }
        }
        vals
    }

    /// Damped BFGS update with step `s` and gradient difference `y`.
    fn bfgs_update(&mut self, s: &[f64], y: &[f64]) {
        let scaled = self.bfgs_scaled;
        let Some(b) = self.bfgs.as_mut() else {
            return;
        };
        let s = DVector::from_column_slice(s);
        let mut y = DVector::from_column_slice(y);
        let ss = s.dot(&s);
        if ss.is_nan() || ss <= 0.0 || !ss.is_finite() {
            return;
        }
        let sy = s.dot(&y);
        if !scaled && sy > 0.0 {
            let yy = y.dot(&y);
            let scale = yy / sy;
            if scale.is_finite() && scale > 0.0 {
                *b = DMatrix::identity(b.nrows(), b.ncols()) * scale;
            }
            self.bfgs_scaled = true;
        }
        let bs = &*b * &s;
        let sbs = s.dot(&bs);
        if sbs.is_nan() || sbs <= 0.0 {
            return;
        }
        let sy = s.dot(&y);
        if sy < 0.2 * sbs {
            let theta = 0.8 * sbs / (sbs - sy);
            y = &y * theta + &bs * (1.0 - theta);
        }
        let sr = s.dot(&y);
        if sr.is_nan() || sr <= 0.0 {
            return;
        }
        let updated = &*b - (&bs * bs.transpose()) / sbs + (&y * y.transpose()) / sr;
        if updated.iter().all(|v| v.is_finite()) {
            *b = updated;
        } else {
            *b = DMatrix::identity(b.nrows(), b.ncols());
            self.bfgs_scaled = false;
        }
    }
}

/// What a working-set entry holds at its bound.
#[derive(Clone, Copy)]
enum Target {
    /// Constraint row `i` at the given side value.
    Row(usize, f64),
    /// Variable `j` at the given bound.
    Var(usize, f64),
}

/// Working set entry for the convexification: the gradient (sparse) and the bound it sits on.
struct WorkingRow {
    /// `(column, value)` pairs with unique columns.
    grad: Vec<(usize, f64)>,
    target: Target,
}

/// Mutable state of one solve.
struct State {
    x: Vec<f64>,
    f: f64,
    g: Vec<f64>,
    c: Vec<f64>,
    jv: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
    penalty: f64,
}

/// A QP step with everything the line search needs.
struct Step {
    d: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
    elastic: bool,
    infeasible: bool,
    penalty_floor: f64,
}

/// Solves `nlp` by SQP from `x0` (projected onto the bounds). Never panics on bad input:
/// inconsistent data gives [`Status::InvalidInput`], and non-finite function values at `x0`
/// give [`Status::NonFinite`].
pub fn solve<P: Nlp + ?Sized>(nlp: &P, x0: &[f64], settings: &Settings) -> Solution {
    let start = Instant::now();
    let n = nlp.n();
    let fail_early = |status: Status| Solution {
        status,
        x: x0.to_vec(),
        lambda: Vec::new(),
        z: vec![0.0; x0.len()],
        objective: f64::NAN,
        constraint_violation: f64::NAN,
        stationarity: f64::NAN,
        complementarity: f64::NAN,
        iterations: 0,
        log: Vec::new(),
        qp_time_s: 0.0,
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    let prob = match validate(nlp, x0, settings) {
        Ok(p) => p,
        Err(msg) => return fail_early(Status::InvalidInput(msg)),
    };
    let mut hm = match HessianModel::new(&prob, settings) {
        Ok(h) => h,
        Err(msg) => return fail_early(Status::QpFailed(msg)),
    };
    let m = prob.m;

    let x: Vec<f64> = (0..n)
        .map(|j| x0[j].clamp(prob.xl[j], prob.xu[j]))
        .collect();
    let mut st = State {
        f: nlp.objective(&x),
        g: vec![0.0; n],
        c: vec![0.0; m],
        jv: vec![0.0; prob.jac.len()],
        lambda: vec![0.0; m],
        z: vec![0.0; n],
        penalty: 0.0,
        x,
    };
    nlp.gradient(&st.x, &mut st.g);
    nlp.constraints(&st.x, &mut st.c);
    nlp.jacobian_values(&st.x, &mut st.jv);
    let mut sqp = Sqp {
        nlp,
        prob: &prob,
        settings,
        normal: QpWorkspace::new(&prob, &hm.p_colptr, &hm.p_rowval, false),
        elastic: None,
        log: Vec::new(),
        qp_time_s: 0.0,
    };
    if !(st.f.is_finite() && all_finite(&st.g) && all_finite(&st.c) && all_finite(&st.jv)) {
        return sqp.finish(Status::NonFinite, &st, start);
    }

    for iteration in 0..settings.max_iterations {
        let mut stats = QpStats::default();
        let (viol1, viol_inf) = prob.violation(&st.c);

        // Hessian model, convexified.
        let conv = match sqp.hessian(&mut hm, &st) {
            Ok(v) => v,
            Err(status) => return sqp.finish(status, &st, start),
        };
        let mut p_vals = conv.p_vals.clone();
        let q_base = conv.q.clone();

        // QP step (normal, else elastic); retries with extra regularisation on failure.
        let mut delta_extra: f64 = 0.0;
        let mut attempt = 0;
        let step = loop {
            match sqp.step(
                &st,
                &p_vals,
                &q_base,
                (viol1, viol_inf),
                &mut stats,
                attempt > 0,
            ) {
                Ok(step) => break step,
                Err(msg) => {
                    attempt += 1;
                    if attempt > 3 {
                        let status = Status::QpFailed(msg);
                        sqp.push_failed_log(iteration, &st, viol_inf, &conv, &stats);
                        return sqp.finish(status, &st, start);
                    }
                    let new_delta = (delta_extra * 100.0).max(1e-6 * norm_inf(&p_vals).max(1.0));
                    for &k in &hm.diag_map {
                        p_vals[k] += new_delta - delta_extra;
                    }
                    delta_extra = new_delta;
                }
            }
        };
        let regularization = conv.delta + delta_extra;

        // KKT measures at x_k with the QP multipliers.
        let (stat, comp) = prob.kkt(&st.x, &st.g, &st.jv, &st.c, &step.lambda, &step.z);
        let step_norm = norm_inf(&step.d);
        let mut entry = IterationLog {
            iteration,
            objective: st.f,
            constraint_violation: viol_inf,
            stationarity: stat,
            complementarity: comp,
            step_norm,
            alpha: 0.0,
            qp_iterations: 0,
            qp_time_s: 0.0,
            qp_solves: 0,
            qp_rebuilds: 0,
            penalty: st.penalty,
            regularization,
            convexification: conv.rho,
            elastic: step.elastic,
            second_order_correction: false,
        };
        if viol_inf <= settings.tol_constraint
            && stat <= settings.tol_stationarity
            && comp <= settings.tol_complementarity
        {
            st.lambda = step.lambda;
            st.z = step.z;
            sqp.push_log(entry, &stats);
            return sqp.finish(Status::Converged, &st, start);
        }
        if step.infeasible {
            st.lambda = step.lambda;
            st.z = step.z;
            sqp.push_log(entry, &stats);
            return sqp.finish(Status::Infeasible, &st, start);
        }

        // Penalty update: ν ≥ factor·‖λ‖∞ and enough for a descent direction.
        let d = &step.d;
        let jd = prob.jac_times(&st.jv, d);
        let c_lin: Vec<f64> = st.c.iter().zip(&jd).map(|(a, b)| a + b).collect();
        let (lin1, _) = prob.violation(&c_lin);
        let gd: f64 = st.g.iter().zip(d).map(|(a, b)| a * b).sum();
        let dbd = quad_form(&hm.p_colptr, &hm.p_rowval, &p_vals, d);
        let mut penalty = st
            .penalty
            .max(settings.penalty_factor * norm_inf(&step.lambda))
            .max(step.penalty_floor);
        let reduction = viol1 - lin1;
        if reduction > 0.0 {
            let needed = (gd + 0.5 * dbd.max(0.0)) / (0.9 * reduction);
            if needed.is_finite() {
                penalty = penalty.max(needed);
            }
        }
        st.penalty = penalty;
        entry.penalty = penalty;
        let dphi = gd + penalty * (lin1 - viol1);
        let phi0 = st.f + penalty * viol1;
        let slack = 10.0 * f64::EPSILON * phi0.abs().max(1.0);

        // Backtracking line search with second-order correction.
        let mut alpha = 1.0;
        let mut accepted: Option<(Vec<f64>, f64, Vec<f64>)> = None;
        let mut tried_soc = false;
        while alpha >= settings.min_step {
            let xt = sqp.clip(&st.x, d, alpha);
            let (ft, ct) = sqp.eval_fc(&xt);
            let phit = ft + penalty * prob.violation(&ct).0;
            if phit.is_finite() && phit <= phi0 + settings.armijo * alpha * dphi + slack {
                accepted = Some((xt, ft, ct));
                break;
            }
            if alpha == 1.0
                && settings.second_order_correction
                && !step.elastic
                && !tried_soc
                && ct.iter().all(|v| v.is_finite())
            {
                tried_soc = true;
                // c_soc = c(x + d) − J d, same P, A and q.
                let c_soc: Vec<f64> = ct.iter().zip(&jd).map(|(a, b)| a - b).collect();
                let q_soc = sqp.q_vector(&conv.working, &st, &c_soc, conv.rho);
                let a_vals = sqp.normal.a_values(&st.jv);
                let b_soc = sqp.normal.b_values(&prob, &st.x, &c_soc);
                if let QpOutcome::Ok(res) = sqp.normal.solve(
                    &p_vals, &q_soc, &a_vals, &b_soc, settings, false, &mut stats,
                ) {
                    let xs = sqp.clip(&st.x, &res.x[..n], 1.0);
                    let (fs, cs) = sqp.eval_fc(&xs);
                    let phis = fs + penalty * prob.violation(&cs).0;
                    if phis.is_finite() && phis <= phi0 + settings.armijo * dphi + slack {
                        entry.second_order_correction = true;
                        accepted = Some((xs, fs, cs));
                        break;
                    }
                }
            }
            alpha *= settings.backtrack;
        }
        let Some((x_new, f_new, c_new)) = accepted else {
            st.lambda = step.lambda;
            st.z = step.z;
            sqp.push_log(entry, &stats);
            return sqp.finish(Status::LineSearchFailed, &st, start);
        };
        entry.alpha = alpha;
        sqp.push_log(entry, &stats);

        // Accept the point and the QP multipliers.
        let mut g_new = vec![0.0; n];
        let mut jv_new = vec![0.0; prob.jac.len()];
        nlp.gradient(&x_new, &mut g_new);
        nlp.jacobian_values(&x_new, &mut jv_new);
        if hm.bfgs.is_some() {
            let s: Vec<f64> = x_new.iter().zip(&st.x).map(|(a, b)| a - b).collect();
            let jtl_new = prob.jac_transpose_times(&jv_new, &step.lambda);
            let jtl_old = prob.jac_transpose_times(&st.jv, &step.lambda);
            let y: Vec<f64> = (0..n)
                .map(|j| (g_new[j] - jtl_new[j]) - (st.g[j] - jtl_old[j]))
                .collect();
            if all_finite(&y) {
                hm.bfgs_update(&s, &y);
            }
        }
        st.x = x_new;
        st.f = f_new;
        st.c = c_new;
        st.g = g_new;
        st.jv = jv_new;
        st.lambda = step.lambda;
        st.z = step.z;
        if !(all_finite(&st.g) && all_finite(&st.jv)) {
            return sqp.finish(Status::NonFinite, &st, start);
        }
    }
    sqp.finish(Status::MaxIterations, &st, start)
}

/// `dᵀ P d` for an upper-triangular CSC `P`.
fn quad_form(colptr: &[usize], rowval: &[usize], vals: &[f64], d: &[f64]) -> f64 {
    let mut s = 0.0;
    for j in 0..colptr.len().saturating_sub(1).min(d.len()) {
        for k in colptr[j]..colptr[j + 1] {
            let i = rowval[k];
            let w = if i == j { 1.0 } else { 2.0 };
            s += w * vals[k] * d[i] * d[j];
        }
    }
    s
}

/// Checks and normalises the problem data.
fn validate<P: Nlp + ?Sized>(nlp: &P, x0: &[f64], settings: &Settings) -> Result<Problem, String> {
    let n = nlp.n();
    if x0.len() != n {
        return Err(format!("x0 has length {} but n = {n}", x0.len()));
    }
    if let Some(j) = x0.iter().position(|v| !v.is_finite()) {
        return Err(format!("x0[{j}] is not finite"));
    }
    if let Err(e) = clarabel_settings(settings).validate() {
        return Err(format!("QP settings: {e}"));
    }
    if !(settings.backtrack > 0.0 && settings.backtrack < 1.0) {
        return Err(format!(
            "backtrack factor {} not in (0, 1)",
            settings.backtrack
        ));
    }
    if settings.min_step.is_nan() || settings.min_step <= 0.0 {
        return Err("min_step must be positive".to_string());
    }
    let normalise = |v: f64| {
        if v >= INFINITE_BOUND {
            f64::INFINITY
        } else if v <= -INFINITE_BOUND {
            f64::NEG_INFINITY
        } else {
            v
        }
    };
    let (xl, xu) = nlp.bounds();
    let (cl, cu) = nlp.constraint_bounds();
    if xl.len() != n || xu.len() != n {
        return Err(format!(
            "variable bounds have lengths {} and {}, expected {n}",
            xl.len(),
            xu.len()
        ));
    }
    let m = cl.len();
    if cu.len() != m {
        return Err(format!(
            "constraint bounds have lengths {m} and {}",
            cu.len()
        ));
    }
    let xl: Vec<f64> = xl.into_iter().map(normalise).collect();
    let xu: Vec<f64> = xu.into_iter().map(normalise).collect();
    let cl: Vec<f64> = cl.into_iter().map(normalise).collect();
    let cu: Vec<f64> = cu.into_iter().map(normalise).collect();
    for j in 0..n {
        if xl[j].is_nan()
            || xu[j].is_nan()
            || xl[j] > xu[j]
            || xl[j] == f64::INFINITY
            || xu[j] == f64::NEG_INFINITY
        {
            return Err(format!(
                "invalid bounds [{}, {}] on variable {j}",
                xl[j], xu[j]
            ));
        }
    }
    let mut row_type = Vec::with_capacity(m);
    for i in 0..m {
        let (lo, hi) = (cl[i], cu[i]);
        if lo.is_nan() || hi.is_nan() || lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
            return Err(format!("invalid bounds [{lo}, {hi}] on constraint row {i}"));
        }
        row_type.push(match (lo.is_finite(), hi.is_finite()) {
            (true, true) if lo == hi => RowType::Eq,
            (true, true) => RowType::Range,
            (true, false) => RowType::Lo,
            (false, true) => RowType::Up,
            (false, false) => RowType::Free,
        });
    }
    let jac = nlp.jacobian_structure();
    if let Some(&(r, c)) = jac.iter().find(|&&(r, c)| r >= m || c >= n) {
        return Err(format!("Jacobian entry ({r}, {c}) outside {m} x {n}"));
    }
    let mut row_entries = vec![Vec::new(); m];
    for (k, &(r, _)) in jac.iter().enumerate() {
        row_entries[r].push(k);
    }
    let exact = nlp.has_exact_hessian() && !settings.force_bfgs;
    let hess = if exact {
        nlp.hessian_structure()
    } else {
        Vec::new()
    };
    if let Some(&(r, c)) = hess.iter().find(|&&(r, c)| r >= n || c >= n) {
        return Err(format!("Hessian entry ({r}, {c}) outside {n} x {n}"));
    }
    if !exact && n > settings.max_bfgs_variables {
        return Err(format!(
            "BFGS mode needs a dense {n} x {n} matrix; more than max_bfgs_variables = {}",
            settings.max_bfgs_variables
        ));
    }
    Ok(Problem {
        n,
        m,
        xl,
        xu,
        cl,
        cu,
        row_type,
        jac,
        row_entries,
        hess,
        exact,
    })
}

/// Convexified Hessian model of one iteration.
struct Convexified {
    p_vals: Vec<f64>,
    q: Vec<f64>,
    delta: f64,
    rho: f64,
    working: Vec<WorkingRow>,
}

/// The solver proper (immutable problem + QP workspaces + log).
struct Sqp<'a, P: Nlp + ?Sized> {
    nlp: &'a P,
    prob: &'a Problem,
    settings: &'a Settings,
    normal: QpWorkspace,
    elastic: Option<QpWorkspace>,
    log: Vec<IterationLog>,
    qp_time_s: f64,
}

impl<P: Nlp + ?Sized> Sqp<'_, P> {
    fn eval_fc(&self, x: &[f64]) -> (f64, Vec<f64>) {
        let f = self.nlp.objective(x);
        let mut c = vec![0.0; self.prob.m];
        self.nlp.constraints(x, &mut c);
        (f, c)
    }

    fn clip(&self, x: &[f64], d: &[f64], alpha: f64) -> Vec<f64> {
        (0..self.prob.n)
            .map(|j| (x[j] + alpha * d[j]).clamp(self.prob.xl[j], self.prob.xu[j]))
            .collect()
    }

    fn push_log(&mut self, mut entry: IterationLog, stats: &QpStats) {
        entry.qp_iterations = stats.iterations;
        entry.qp_time_s = stats.time_s;
        entry.qp_solves = stats.solves;
        entry.qp_rebuilds = stats.rebuilds;
        self.qp_time_s += stats.time_s;
        self.log.push(entry);
    }

    fn push_failed_log(
        &mut self,
        iteration: usize,
        st: &State,
        viol_inf: f64,
        conv: &Convexified,
        stats: &QpStats,
    ) {
        let entry = IterationLog {
            iteration,
            objective: st.f,
            constraint_violation: viol_inf,
            stationarity: f64::NAN,
            complementarity: f64::NAN,
            step_norm: f64::NAN,
            alpha: 0.0,
            qp_iterations: 0,
            qp_time_s: 0.0,
            qp_solves: 0,
            qp_rebuilds: 0,
            penalty: st.penalty,
            regularization: conv.delta,
            convexification: conv.rho,
            elastic: false,
            second_order_correction: false,
        };
        self.push_log(entry, stats);
    }

    fn finish(self, status: Status, st: &State, start: Instant) -> Solution {
        let (_, viol) = self.prob.violation(&st.c);
        let (stat, comp) = self
            .prob
            .kkt(&st.x, &st.g, &st.jv, &st.c, &st.lambda, &st.z);
        Solution {
            status,
            x: st.x.clone(),
            lambda: st.lambda.clone(),
            z: st.z.clone(),
            objective: st.f,
            constraint_violation: viol,
            stationarity: stat,
            complementarity: comp,
            iterations: self.log.len(),
            log: self.log,
            qp_time_s: self.qp_time_s,
            wall_time_s: start.elapsed().as_secs_f64(),
        }
    }

    /// Working set for the convexification at the current iterate.
    fn working_set(&self, hm: &HessianModel, st: &State) -> Vec<WorkingRow> {
        let prob = self.prob;
        let lmax = norm_inf(&st.lambda).max(norm_inf(&st.z)).max(1.0);
        let significant = |v: f64| v.abs() > 1e-10 * lmax;
        let near = |v: f64, b: f64| (v - b).abs() <= 1e-6 * b.abs().max(1.0);
        let mut out = Vec::new();
        for i in 0..prob.m {
            if !hm.row_convexifiable[i] {
                continue;
            }
            let bound = match prob.row_type[i] {
                RowType::Free => continue,
                RowType::Eq => prob.cl[i],
                _ => {
                    let l = st.lambda[i];
                    if l > 0.0 && significant(l) && near(st.c[i], prob.cl[i]) {
                        prob.cl[i]
                    } else if l < 0.0 && significant(l) && near(st.c[i], prob.cu[i]) {
                        prob.cu[i]
                    } else {
                        continue;
                    }
                }
            };
            let mut grad: Vec<(usize, f64)> = Vec::new();
            for &k in &prob.row_entries[i] {
                let col = prob.jac[k].1;
                match grad.iter_mut().find(|(c, _)| *c == col) {
                    Some(e) => e.1 += st.jv[k],
                    None => grad.push((col, st.jv[k])),
                }
            }
            grad.sort_unstable_by_key(|e| e.0);
            out.push(WorkingRow {
                grad,
                target: Target::Row(i, bound),
            });
        }
        for j in 0..prob.n {
            let bound = if prob.is_fixed(j)
                || (st.z[j] > 0.0 && significant(st.z[j]) && near(st.x[j], prob.xl[j]))
            {
                prob.xl[j]
            } else if st.z[j] < 0.0 && significant(st.z[j]) && near(st.x[j], prob.xu[j]) {
                prob.xu[j]
            } else {
                continue;
            };
            out.push(WorkingRow {
                grad: vec![(j, 1.0)],
                target: Target::Var(j, bound),
            });
        }
        out
    }

    /// `q = ∇f + ρ Σ_W a_i r_i` with the residuals `r_i` of the working rows evaluated for
    /// constraint values `c` (the current ones, or the shifted ones of a second-order
    /// correction).
    fn q_vector(&self, working: &[WorkingRow], st: &State, c: &[f64], rho: f64) -> Vec<f64> {
        let mut q = st.g.clone();
        if rho > 0.0 {
            for w in working {
                let r = match w.target {
                    Target::Row(i, bound) => c[i] - bound,
                    Target::Var(j, bound) => st.x[j] - bound,
                };
                for &(col, v) in &w.grad {
                    q[col] += rho * v * r;
                }
            }
        }
        q
    }

    /// Hessian values for this iteration, made positive definite.
    fn hessian(&self, hm: &mut HessianModel, st: &State) -> Result<Convexified, Status> {
        let prob = self.prob;
        let settings = self.settings;
        if !prob.exact {
            return Ok(Convexified {
                p_vals: hm.bfgs_values(),
                q: st.g.clone(),
                delta: 0.0,
                rho: 0.0,
                working: Vec::new(),
            });
        }
        let mut hv = vec![0.0; prob.hess.len()];
        let weights: Vec<f64> = st.lambda.iter().map(|l| -l).collect();
        self.nlp.hessian_values(&st.x, 1.0, &weights, &mut hv);
        if !all_finite(&hv) {
            return Err(Status::NonFinite);
        }
        let mut base = vec![0.0; hm.nnz()];
        for (&k, v) in hm.hess_map.iter().zip(&hv) {
            base[k] += v;
        }
        if hm.is_positive_definite(&base) {
            hm.last_delta = 0.0;
            return Ok(Convexified {
                p_vals: base,
                q: st.g.clone(),
                delta: 0.0,
                rho: 0.0,
                working: Vec::new(),
            });
        }
        let hmax = norm_inf(&base).max(1.0);
        let working = if settings.working_set_convexification {
            self.working_set(hm, st)
        } else {
            Vec::new()
        };
        if !working.is_empty() {
            let mut aug = vec![0.0; hm.nnz()];
            let mut min_norm2 = f64::INFINITY;
            for w in &working {
                let norm2: f64 = w.grad.iter().map(|e| e.1 * e.1).sum();
                if norm2 > 0.0 {
                    min_norm2 = min_norm2.min(norm2);
                }
                for (a, &(ca, va)) in w.grad.iter().enumerate() {
                    for &(cb, vb) in &w.grad[a..] {
                        if let Some(k) = csc_index(&hm.p_colptr, &hm.p_rowval, ca, cb) {
                            aug[k] += va * vb;
                        }
                    }
                }
            }
            if min_norm2.is_finite() {
                let rho0 = hmax / min_norm2.max(1e-12);
                for scale in [1.0, 1e2, 1e4] {
                    let rho = rho0 * scale;
                    let vals: Vec<f64> = base.iter().zip(&aug).map(|(b, a)| b + rho * a).collect();
                    if hm.is_positive_definite(&vals) {
                        hm.last_delta = 0.0;
                        let q = self.q_vector(&working, st, &st.c, rho);
                        return Ok(Convexified {
                            p_vals: vals,
                            q,
                            delta: 0.0,
                            rho,
                            working,
                        });
                    }
                }
            }
        }
        let mut delta = if hm.last_delta > 0.0 {
            (hm.last_delta / 3.0).max(settings.regularization_min)
        } else {
            settings.regularization_min
        };
        while delta <= settings.regularization_max {
            let mut vals = base.clone();
            for &k in &hm.diag_map {
                vals[k] += delta;
            }
            if hm.is_positive_definite(&vals) {
                hm.last_delta = delta;
                return Ok(Convexified {
                    p_vals: vals,
                    q: st.g.clone(),
                    delta,
                    rho: 0.0,
                    working: Vec::new(),
                });
            }
            delta *= 10.0;
        }
        Err(Status::QpFailed(format!(
            "Hessian not positive definite with δ = {}",
            settings.regularization_max
        )))
    }

    /// Solves the QP at the current iterate; falls back to the elastic QP when infeasible.
    fn step(
        &mut self,
        st: &State,
        p_vals: &[f64],
        q: &[f64],
        (viol1, viol_inf): (f64, f64),
        stats: &mut QpStats,
        fresh: bool,
    ) -> Result<Step, String> {
        let prob = self.prob;
        let settings = self.settings;
        let n = prob.n;
        let a_vals = self.normal.a_values(&st.jv);
        let b = self.normal.b_values(prob, &st.x, &st.c);
        match self
            .normal
            .solve(p_vals, q, &a_vals, &b, settings, fresh, stats)
        {
            QpOutcome::Ok(res) => {
                let (lambda, z) = self.normal.multipliers(prob, &res.duals);
                return Ok(Step {
                    d: res.x[..n].to_vec(),
                    lambda,
                    z,
                    elastic: false,
                    infeasible: false,
                    penalty_floor: 0.0,
                });
            }
            QpOutcome::Failed(msg) => return Err(msg),
            QpOutcome::Infeasible => {}
        }

        // Elastic mode.
        if self.elastic.is_none() {
            self.elastic = Some(QpWorkspace::new(
                prob,
                &self.normal.p_colptr[..=n],
                &self.normal.p_rowval,
                true,
            ));
        }
        let Some(ws) = self.elastic.as_mut() else {
            return Err("elastic workspace missing".to_string());
        };
        let mut p_el = p_vals.to_vec();
        p_el.truncate(ws.p_rowval.len());
        let a_vals = ws.a_values(&st.jv);
        let b = ws.b_values(prob, &st.x, &st.c);
        let nu_max = 1e8 * norm_inf(&st.g).max(1.0);
        let mut nu = st
            .penalty
            .max(settings.penalty_factor * norm_inf(&st.lambda))
            .max(1.0)
            .min(nu_max);
        let mut first = true;
        loop {
            let mut q_el = q.to_vec();
            q_el.resize(ws.nvar, nu);
            let res = match ws.solve(&p_el, &q_el, &a_vals, &b, settings, fresh && first, stats) {
                QpOutcome::Ok(res) => res,
                QpOutcome::Infeasible => return Err("elastic QP reported infeasible".to_string()),
                QpOutcome::Failed(msg) => return Err(format!("elastic QP: {msg}")),
            };
            first = false;
            let d = res.x[..n].to_vec();
            let jd = prob.jac_times(&st.jv, &d);
            let c_lin: Vec<f64> = st.c.iter().zip(&jd).map(|(a, b)| a + b).collect();
            let (lin1, _) = prob.violation(&c_lin);
            let reduction = viol1 - lin1;
            if reduction >= 0.1 * viol1 || nu >= nu_max {
                let (lambda, z) = ws.multipliers(prob, &res.duals);
                let infeasible = reduction <= 1e-6 * viol1 && viol_inf > settings.tol_constraint;
                return Ok(Step {
                    d,
                    lambda,
                    z,
                    elastic: true,
                    infeasible,
                    penalty_floor: nu,
                });
            }
            nu = (nu * 100.0).min(nu_max);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::check_derivatives;

    const INF: f64 = f64::INFINITY;

    /// Hock–Schittkowski 71.
    struct Hs71;

    impl Nlp for Hs71 {
        fn n(&self) -> usize {
            4
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![1.0; 4], vec![5.0; 4])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![25.0, 40.0], vec![INF, 40.0])
        }
        fn objective(&self, x: &[f64]) -> f64 {
            x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
            g[1] = x[0] * x[3];
            g[2] = x[0] * x[3] + 1.0;
            g[3] = x[0] * (x[0] + x[1] + x[2]);
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            c[0] = x[0] * x[1] * x[2] * x[3];
            c[1] = x.iter().map(|v| v * v).sum();
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            (0..2).flat_map(|i| (0..4).map(move |j| (i, j))).collect()
        }
        fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
            v[0] = x[1] * x[2] * x[3];
            v[1] = x[0] * x[2] * x[3];
            v[2] = x[0] * x[1] * x[3];
            v[3] = x[0] * x[1] * x[2];
            for j in 0..4 {
                v[4 + j] = 2.0 * x[j];
            }
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            (0..4).flat_map(|i| (0..=i).map(move |j| (i, j))).collect()
        }
        fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
            // Order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
            v[0] = s * 2.0 * x[3] + w[1] * 2.0;
            v[1] = s * x[3] + w[0] * x[2] * x[3];
            v[2] = w[1] * 2.0;
            v[3] = s * x[3] + w[0] * x[1] * x[3];
            v[4] = w[0] * x[0] * x[3];
            v[5] = w[1] * 2.0;
            v[6] = s * (2.0 * x[0] + x[1] + x[2]) + w[0] * x[1] * x[2];
            v[7] = s * x[0] + w[0] * x[0] * x[2];
            v[8] = s * x[0] + w[0] * x[0] * x[1];
            v[9] = w[1] * 2.0;
        }
    }

    /// Hock–Schittkowski 35 (inequality only).
    struct Hs35;

    impl Nlp for Hs35 {
        fn n(&self) -> usize {
            3
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![0.0; 3], vec![INF; 3])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![-INF], vec![3.0])
        }
        fn objective(&self, x: &[f64]) -> f64 {
            9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * x[0] * x[0]
                + 2.0 * x[1] * x[1]
                + x[2] * x[2]
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2]
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
            g[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
            g[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            c[0] = x[0] + x[1] + 2.0 * x[2];
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (0, 1), (0, 2)]
        }
        fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
            v.copy_from_slice(&[1.0, 1.0, 2.0]);
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 0), (1, 1), (2, 0), (2, 2)]
        }
        fn hessian_values(&self, _x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
            v.copy_from_slice(&[4.0 * s, 2.0 * s, 4.0 * s, 2.0 * s, 2.0 * s]);
        }
    }

    /// `min ½‖x‖²  s.t.  x0 + x1 + x2 = 3,  x0 − x1 = 1`: x = (1.5, 0.5, 1), λ = (1, 0.5).
    struct EqQp;

    impl Nlp for EqQp {
        fn n(&self) -> usize {
            3
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![-INF; 3], vec![INF; 3])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![3.0, 1.0], vec![3.0, 1.0])
        }
        fn objective(&self, x: &[f64]) -> f64 {
            0.5 * x.iter().map(|v| v * v).sum::<f64>()
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g.copy_from_slice(x);
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            c[0] = x[0] + x[1] + x[2];
            c[1] = x[0] - x[1];
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (0, 1), (0, 2), (1, 0), (1, 1)]
        }
        fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
            v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0, -1.0]);
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 1), (2, 2)]
        }
        fn hessian_values(&self, _x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
            v.fill(s);
        }
    }

    /// Rosenbrock, unconstrained (no QP rows at all), exact Hessian indefinite at (−1.2, 1).
    struct Rosenbrock;

    impl Nlp for Rosenbrock {
        fn n(&self) -> usize {
            2
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![-INF; 2], vec![INF; 2])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (Vec::new(), Vec::new())
        }
        fn objective(&self, x: &[f64]) -> f64 {
            100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
            g[1] = 200.0 * (x[1] - x[0] * x[0]);
        }
        fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 0), (1, 1)]
        }
        fn hessian_values(&self, x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
            v[0] = s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
            v[1] = s * (-400.0 * x[0]);
            v[2] = s * 200.0;
        }
    }

    /// Infeasible: `x0 + x1 ≥ 3` and `x0 + x1 ≤ 1` (linear, inconsistent) when `linear`,
    /// else `x0² + x1² ≤ 1` and `x0 + x1 ≥ 3`.
    struct Infeasible {
        linear: bool,
    }

    impl Nlp for Infeasible {
        fn n(&self) -> usize {
            2
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![-10.0; 2], vec![10.0; 2])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![3.0, -INF], vec![INF, 1.0])
        }
        fn objective(&self, x: &[f64]) -> f64 {
            (x[0] - 0.3).powi(2) + (x[1] + 0.2).powi(2)
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            g[0] = 2.0 * (x[0] - 0.3);
            g[1] = 2.0 * (x[1] + 0.2);
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            c[0] = x[0] + x[1];
            c[1] = if self.linear {
                x[0] + x[1]
            } else {
                x[0] * x[0] + x[1] * x[1]
            };
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (0, 1), (1, 0), (1, 1)]
        }
        fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
            if self.linear {
                v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]);
            } else {
                v.copy_from_slice(&[1.0, 1.0, 2.0 * x[0], 2.0 * x[1]]);
            }
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 1)]
        }
        fn hessian_values(&self, _x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
            let q = if self.linear { 0.0 } else { 2.0 * w[1] };
            v[0] = 2.0 * s + q;
            v[1] = 2.0 * s + q;
        }
    }

    /// Wraps a problem and hides its Hessian.
    struct NoHessian<P>(P);

    impl<P: Nlp> Nlp for NoHessian<P> {
        fn n(&self) -> usize {
            self.0.n()
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            self.0.bounds()
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            self.0.constraint_bounds()
        }
        fn objective(&self, x: &[f64]) -> f64 {
            self.0.objective(x)
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) {
            self.0.gradient(x, g)
        }
        fn constraints(&self, x: &[f64], c: &mut [f64]) {
            self.0.constraints(x, c)
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            self.0.jacobian_structure()
        }
        fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
            self.0.jacobian_values(x, v)
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn hessian_values(&self, _x: &[f64], _s: f64, _w: &[f64], _v: &mut [f64]) {}
        fn has_exact_hessian(&self) -> bool {
            false
        }
    }

    const HS71_X: [f64; 4] = [1.0, 4.742_999_64, 3.821_149_98, 1.379_408_29];
    const HS71_F: f64 = 17.014_017_3;

    fn assert_hs71(sol: &Solution) {
        assert_eq!(sol.status, Status::Converged, "{sol:#?}");
        for (a, b) in sol.x.iter().zip(HS71_X) {
            assert!((a - b).abs() < 1e-5, "x = {:?}", sol.x);
        }
        assert!(
            (sol.objective - HS71_F).abs() < 1e-6,
            "f = {}",
            sol.objective
        );
        assert!(sol.constraint_violation <= 1e-8);
        assert!(sol.stationarity <= 1e-6);
        // Sign convention: the active `c_0 ≥ 25` has λ_0 > 0, the active `x_0 ≥ 1` has z_0 > 0.
        assert!(
            sol.lambda[0] > 0.0 && sol.z[0] > 0.0,
            "λ = {:?}, z = {:?}",
            sol.lambda,
            sol.z
        );
        assert_eq!(sol.log.len(), sol.iterations);
        for (k, e) in sol.log.iter().enumerate() {
            assert_eq!(e.iteration, k);
        }
    }

    fn print_log(name: &str, sol: &Solution) {
        println!(
            "{name}: {:?} after {} iterations",
            sol.status, sol.iterations
        );
        for e in &sol.log {
            println!(
                "  {:3} f {:+.10e} viol {:.2e} stat {:.2e} comp {:.2e} |d| {:.2e} α {:.3} \
                 qp {:2} it {:.1e}s ({} solves, {} rebuilt) ν {:.2e} δ {:.1e} ρ {:.1e}{}{}",
                e.iteration,
                e.objective,
                e.constraint_violation,
                e.stationarity,
                e.complementarity,
                e.step_norm,
                e.alpha,
                e.qp_iterations,
                e.qp_time_s,
                e.qp_solves,
                e.qp_rebuilds,
                e.penalty,
                e.regularization,
                e.convexification,
                if e.elastic { " elastic" } else { "" },
                if e.second_order_correction {
                    " soc"
                } else {
                    ""
                },
            );
        }
    }

    #[test]
    fn hs71_exact_hessian() {
        let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
        print_log("HS71 exact", &sol);
        println!(
            "  x {:?} λ {:?} z {:?} stat {:.2e} viol {:.2e} comp {:.2e}",
            sol.x,
            sol.lambda,
            sol.z,
            sol.stationarity,
            sol.constraint_violation,
            sol.complementarity
        );
        assert_hs71(&sol);
        // Newton-like: local convergence must not be slowed by the δI fallback.
        assert!(sol.iterations <= 15, "{} iterations", sol.iterations);
    }

    #[test]
    fn hs71_bfgs() {
        let settings = Settings {
            force_bfgs: true,
            ..Settings::default()
        };
        let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &settings);
        print_log("HS71 BFGS", &sol);
        assert_hs71(&sol);
        // Same through `has_exact_hessian() == false`.
        let sol2 = solve(
            &NoHessian(Hs71),
            &[1.0, 5.0, 5.0, 1.0],
            &Settings::default(),
        );
        assert_hs71(&sol2);
        assert_eq!(sol2.iterations, sol.iterations);
    }

    #[test]
    fn hs71_rebuild_matches_update() {
        let rebuild = Settings {
            reuse_qp: false,
            ..Settings::default()
        };
        let a = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &Settings::default());
        let b = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &rebuild);
        assert_hs71(&a);
        assert_hs71(&b);
        let rebuilds = |s: &Solution| s.log.iter().map(|e| e.qp_rebuilds).sum::<usize>();
        let solves = |s: &Solution| s.log.iter().map(|e| e.qp_solves).sum::<usize>();
        assert_eq!(rebuilds(&b), solves(&b));
        assert!(
            rebuilds(&a) < solves(&a),
            "in-place updates were never used"
        );
        println!(
            "HS71 QP time: update {:.3e}s ({} solves, {} rebuilds), rebuild {:.3e}s ({} solves)",
            a.qp_time_s,
            solves(&a),
            rebuilds(&a),
            b.qp_time_s,
            solves(&b)
        );
    }

    #[test]
    fn hs71_derivatives() {
        let chk = check_derivatives(&Hs71, &[1.3, 4.1, 3.7, 1.9], 1e-6);
        assert!(chk.structure_error.is_none());
        assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
        assert!(chk.max_jacobian_error < 1e-7, "{chk:?}");
        assert!(chk.max_hessian_error < 1e-6, "{chk:?}");
    }

    #[test]
    fn derivative_check_detects_errors() {
        /// HS71 with a wrong Hessian entry for the second constraint.
        struct Broken;
        impl Nlp for Broken {
            fn n(&self) -> usize {
                4
            }
            fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
                Hs71.bounds()
            }
            fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
                Hs71.constraint_bounds()
            }
            fn objective(&self, x: &[f64]) -> f64 {
                Hs71.objective(x)
            }
            fn gradient(&self, x: &[f64], g: &mut [f64]) {
                Hs71.gradient(x, g)
            }
            fn constraints(&self, x: &[f64], c: &mut [f64]) {
                Hs71.constraints(x, c)
            }
            fn jacobian_structure(&self) -> Vec<(usize, usize)> {
                Hs71.jacobian_structure()
            }
            fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
                Hs71.jacobian_values(x, v);
                v[5] *= 1.01;
            }
            fn hessian_structure(&self) -> Vec<(usize, usize)> {
                Hs71.hessian_structure()
            }
            fn hessian_values(&self, x: &[f64], s: f64, w: &[f64], v: &mut [f64]) {
                Hs71.hessian_values(x, s, w, v);
                v[9] += w[1];
            }
        }
        let chk = check_derivatives(&Broken, &[1.3, 4.1, 3.7, 1.9], 1e-6);
        assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
        assert!(chk.max_jacobian_error > 1e-3, "{chk:?}");
        assert!(chk.max_hessian_error > 0.1, "{chk:?}");
        let bad = check_derivatives(&Hs71, &[1.0, 2.0], 1e-6);
        assert!(bad.structure_error.is_some());
    }

    #[test]
    fn hs35_inequality_only() {
        let x_star = [4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0];
        for bfgs in [false, true] {
            let settings = Settings {
                force_bfgs: bfgs,
                ..Settings::default()
            };
            let sol = solve(&Hs35, &[0.5, 0.5, 0.5], &settings);
            print_log(if bfgs { "HS35 BFGS" } else { "HS35 exact" }, &sol);
            assert_eq!(sol.status, Status::Converged);
            assert!(
                (sol.objective - 1.0 / 9.0).abs() < 1e-8,
                "{}",
                sol.objective
            );
            for (a, b) in sol.x.iter().zip(x_star) {
                assert!((a - b).abs() < 1e-6, "{:?}", sol.x);
            }
            // Upper-side active constraint: λ ≤ 0 by convention; here λ = −2/9.
            assert!(
                (sol.lambda[0] + 2.0 / 9.0).abs() < 1e-6,
                "λ = {:?}",
                sol.lambda
            );
            assert!(sol.z.iter().all(|z| z.abs() < 1e-6), "z = {:?}", sol.z);
        }
        let chk = check_derivatives(&Hs35, &[0.3, 0.7, 1.1], 1e-6);
        assert!(chk.max_gradient_error.max(chk.max_jacobian_error) < 1e-7);
        assert!(chk.max_hessian_error < 1e-6);
    }

    #[test]
    fn equality_quadratic_known_solution() {
        let sol = solve(&EqQp, &[10.0, -3.0, 7.0], &Settings::default());
        print_log("EqQp", &sol);
        assert_eq!(sol.status, Status::Converged);
        for (a, b) in sol.x.iter().zip([1.5, 0.5, 1.0]) {
            assert!((a - b).abs() < 1e-8, "{:?}", sol.x);
        }
        for (a, b) in sol.lambda.iter().zip([1.0, 0.5]) {
            assert!((a - b).abs() < 1e-7, "λ = {:?}", sol.lambda);
        }
        // A QP is solved by one step; the second iteration only confirms convergence.
        assert_eq!(sol.iterations, 2);
        assert_eq!(sol.log[0].alpha, 1.0);
        assert_eq!(sol.log[1].alpha, 0.0);
    }

    #[test]
    fn rosenbrock_unconstrained() {
        let sol = solve(&Rosenbrock, &[-1.2, 1.0], &Settings::default());
        print_log("Rosenbrock exact", &sol);
        assert_eq!(sol.status, Status::Converged);
        assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
        // From (0.5, 1) the Hessian is indefinite (∂²f/∂x0² = −98): δI must kick in.
        let sol = solve(&Rosenbrock, &[0.5, 1.0], &Settings::default());
        print_log("Rosenbrock exact from (0.5, 1)", &sol);
        assert_eq!(sol.status, Status::Converged);
        assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
        assert!(sol.log[0].regularization > 0.0, "expected a δI fallback");
        let bfgs = solve(
            &Rosenbrock,
            &[-1.2, 1.0],
            &Settings {
                force_bfgs: true,
                ..Settings::default()
            },
        );
        assert_eq!(bfgs.status, Status::Converged, "{:?}", bfgs.status);
        assert!((bfgs.x[0] - 1.0).abs() < 1e-5 && (bfgs.x[1] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn infeasible_problems_do_not_converge() {
        let sol = solve(
            &Infeasible { linear: true },
            &[0.0, 0.0],
            &Settings::default(),
        );
        print_log("Infeasible linear", &sol);
        assert_eq!(sol.status, Status::Infeasible);
        assert!(sol.log.iter().any(|e| e.elastic));
        // The violation was minimised: x0 + x1 ∈ [1, 3] gives total violation 2 (max 2 or 1).
        let s = sol.x[0] + sol.x[1];
        assert!((1.0 - 1e-6..=3.0 + 1e-6).contains(&s), "x = {:?}", sol.x);
        assert_eq!(sol.log.len(), sol.iterations);

        for bfgs in [false, true] {
            let settings = Settings {
                force_bfgs: bfgs,
                max_iterations: 60,
                ..Settings::default()
            };
            let sol = solve(&Infeasible { linear: false }, &[0.1, -0.4], &settings);
            print_log("Infeasible nonlinear", &sol);
            assert_ne!(sol.status, Status::Converged);
            assert!(sol.constraint_violation > 0.1);
            assert_eq!(sol.log.len(), sol.iterations);
        }
    }

    #[test]
    fn bad_input_is_reported() {
        let s = Settings::default();
        let sol = solve(&Hs71, &[1.0, 2.0], &s);
        assert!(
            matches!(sol.status, Status::InvalidInput(_)),
            "{:?}",
            sol.status
        );
        let sol = solve(&Hs71, &[1.0, f64::NAN, 1.0, 1.0], &s);
        assert!(matches!(sol.status, Status::InvalidInput(_)));
        let bad = Settings {
            qp_direct_solve_method: "nonsense".into(),
            ..Settings::default()
        };
        let sol = solve(&Hs71, &[1.0, 5.0, 5.0, 1.0], &bad);
        assert!(
            matches!(sol.status, Status::InvalidInput(_)),
            "{:?}",
            sol.status
        );

        /// Crossed bounds and an out-of-range Jacobian entry.
        struct Crossed(bool);
        impl Nlp for Crossed {
            fn n(&self) -> usize {
                1
            }
            fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
                if self.0 {
                    (vec![1.0], vec![0.0])
                } else {
                    (vec![0.0], vec![1.0])
                }
            }
            fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
                (vec![0.0], vec![1.0])
            }
            fn objective(&self, x: &[f64]) -> f64 {
                x[0]
            }
            fn gradient(&self, _x: &[f64], g: &mut [f64]) {
                g[0] = 1.0;
            }
            fn constraints(&self, x: &[f64], c: &mut [f64]) {
                c[0] = x[0];
            }
            fn jacobian_structure(&self) -> Vec<(usize, usize)> {
                vec![(0, if self.0 { 0 } else { 3 })]
            }
            fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
                v[0] = 1.0;
            }
            fn hessian_structure(&self) -> Vec<(usize, usize)> {
                Vec::new()
            }
            fn hessian_values(&self, _x: &[f64], _s: f64, _w: &[f64], _v: &mut [f64]) {}
        }
        for crossed in [true, false] {
            let sol = solve(&Crossed(crossed), &[0.5], &s);
            assert!(
                matches!(sol.status, Status::InvalidInput(_)),
                "{:?}",
                sol.status
            );
            assert_eq!(sol.iterations, 0);
        }
    }

    #[test]
    fn non_finite_start_is_reported() {
        /// `f = ln x`, evaluated at a point outside its domain.
        struct Log;
        impl Nlp for Log {
            fn n(&self) -> usize {
                1
            }
            fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
                (vec![-INF], vec![INF])
            }
            fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
                (Vec::new(), Vec::new())
            }
            fn objective(&self, x: &[f64]) -> f64 {
                x[0].ln()
            }
            fn gradient(&self, x: &[f64], g: &mut [f64]) {
                g[0] = 1.0 / x[0];
            }
            fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
            fn jacobian_structure(&self) -> Vec<(usize, usize)> {
                Vec::new()
            }
            fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
            fn hessian_structure(&self) -> Vec<(usize, usize)> {
                vec![(0, 0)]
            }
            fn hessian_values(&self, x: &[f64], s: f64, _w: &[f64], v: &mut [f64]) {
                v[0] = -s / (x[0] * x[0]);
            }
        }
        let sol = solve(&Log, &[-1.0], &Settings::default());
        assert_eq!(sol.status, Status::NonFinite);
        // Unbounded below from a valid start: must stop without panicking.
        let sol = solve(
            &Log,
            &[2.0],
            &Settings {
                max_iterations: 30,
                ..Settings::default()
            },
        );
        assert_ne!(sol.status, Status::Converged);
        assert_eq!(sol.log.len(), sol.iterations);
    }
}
