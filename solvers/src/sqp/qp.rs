//! The stabilised QP subproblem and its Clarabel workspace.
//!
//! At `(x, λ)` with stabilisation `μ > 0` (`ρ = 1/μ`) the subproblem is the primal–dual
//! regularised QP of stabilised SQP (Wright 1998; Hager 1999; Gill and Robinson 2013):
//!
//! ```text
//!     min_{d, π}  ∇fᵀd + ½ dᵀH d + ½ μ‖π‖²
//!     s.t.        lo ≤ c + J d + μ(π − λ) ≤ hi,     x_l ≤ x + d ≤ x_u,
//! ```
//!
//! whose optimal `π` is the new multiplier estimate. Every row can be met by moving `π`, so
//! the QP has a strict interior at every iterate even where the linearised constraints pin a
//! variable to a single point (the vertex of a friction cone met by an equality row). Its
//! dual is regularised by `½μ‖π‖²`, so among a ray of valid multipliers it picks the one
//! nearest to `λ`, a bounded one. As `μ → 0` it becomes the ordinary SQP subproblem.
//!
//! Equality rows are eliminated, `π_E = λ_E − ρ(c_E + J_E d − lo_E)`, which turns their part
//! into the augmented-Lagrangian quadratic `−λ_Eᵀ J_E d + ½ρ‖c_E + J_E d − lo_E‖²` (the
//! `ρ J_EᵀJ_E` block of `sqp/hessian.rs`). Inequality rows keep a relaxation
//! `r_i = μ(π_i − λ_i)` as a QP variable with cost `λ_i r_i + ½ρ r_i²`. So Clarabel sees
//!
//! ```text
//!     min  ½ dᵀP_d d + q_dᵀd + λ_Iᵀr + ½ρ‖r‖²
//!     s.t. −(J_i d + r_i) ≤ c_i − lo_i,  J_i d + r_i ≤ hi_i − c_i   (finite sides, i ∈ I)
//!          −d_j ≤ x_j − x_l,j,  d_j ≤ x_u,j − x_j,  d_j = x_l,j − x_j (fixed j)
//! ```
//!
//! with `q_d = ∇f − J_Eᵀλ_E + ρ J_Eᵀ(c_E − lo_E)`, as `A X + s = b, s ∈ K` with a zero cone
//! (fixed variables) and a nonnegative cone. The patterns of `P` and `A` are built once with
//! explicit zeros, so later QPs overwrite values in place (`update_P/q/A/b`).

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::problem::{all_finite, assemble, Problem, RowType};
use super::settings::Settings;

/// The reduced tolerance of an acceptable QP solution: a QP that Clarabel ends short of its
/// own tolerances (`AlmostSolved`, `MaxIterations`, `MaxTime`, `InsufficientProgress`,
/// `NumericalError`) is still used when its primal and dual residuals are both at most this
/// and its solution is finite; each such QP is counted in
/// [`super::IterationLog::qp_acceptable`].
pub const QP_ACCEPTABLE_RESIDUAL: f64 = 1e-7;

/// Why a QP subproblem could not be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum QpError {
    /// Clarabel refused the problem data (its message).
    #[error("Clarabel setup: {0}")]
    Setup(String),
    /// No Clarabel solver to solve with (a failed setup).
    #[error("Clarabel solver missing")]
    Missing,
    /// Clarabel's solution is neither solved nor acceptable.
    #[error("Clarabel status {status:?} (primal residual {primal:.1e}, dual residual {dual:.1e})")]
    Unusable {
        /// Clarabel's status.
        status: SolverStatus,
        /// Its primal residual.
        primal: f64,
        /// Its dual residual.
        dual: f64,
    },
}

/// One row of the QP's `A X + s = b`.
#[derive(Clone, Copy, Debug)]
enum QpRow {
    /// Lower side of inequality row `i` (relaxation `r` index attached).
    Lo(usize, usize),
    /// Upper side of inequality row `i`.
    Up(usize, usize),
    /// Fixed variable `d_j = x_l − x_j`.
    Fix(usize),
    /// Lower bound `−d_j ≤ x_j − x_l`.
    LoVar(usize),
    /// Upper bound `d_j ≤ x_u − x_j`.
    UpVar(usize),
}

/// Source of an `A` entry's value.
#[derive(Clone, Copy)]
enum ASource {
    /// `sign · J[k]`.
    Jac(usize, f64),
    /// A constant.
    Const(f64),
}

/// The solution of one QP.
pub(super) struct QpSolution {
    /// Step `d`.
    pub d: Vec<f64>,
    /// New multipliers of the inequality rows (`0` for other rows; equality rows are filled in
    /// by the caller from the elimination formula).
    pub lambda: Vec<f64>,
    /// New bound multipliers.
    pub z: Vec<f64>,
}

/// Timing and counters of QP work within one iteration.
#[derive(Default)]
pub(super) struct QpStats {
    pub iterations: u32,
    pub time_s: f64,
    pub solves: usize,
    pub rebuilds: usize,
    /// Solutions used at the reduced tolerance [`QP_ACCEPTABLE_RESIDUAL`].
    pub acceptable: usize,
}

/// The QP data of one solve (everything but the pattern).
pub(super) struct QpData<'a> {
    /// `P_d` values (pattern of the Hessian model).
    pub p_d: &'a [f64],
    /// `q_d`.
    pub q_d: &'a [f64],
    /// Current multipliers (inequality entries are the linear cost of `r`).
    pub lambda: &'a [f64],
    /// `ρ = 1/μ`.
    pub rho: f64,
    /// Jacobian values.
    pub jv: &'a [f64],
    /// Constraint values.
    pub c: &'a [f64],
    /// Current point.
    pub x: &'a [f64],
    /// Clarabel's feasibility and gap tolerance for this QP.
    pub tolerance: f64,
}

/// A QP with a fixed pattern and its (cached) Clarabel solver.
pub(super) struct QpWorkspace {
    n: usize,
    nvar: usize,
    /// Inequality rows in relaxation order.
    ineq_rows: Vec<usize>,
    rows: Vec<QpRow>,
    n_zero: usize,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    /// Number of `P_d` entries (the `r` diagonal follows).
    p_d_nnz: usize,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_sources: Vec<(usize, ASource)>,
    a_nnz: usize,
    solver: Option<DefaultSolver<f64>>,
    /// The tolerance the cached solver was set up or last updated with.
    solver_tolerance: f64,
}

impl QpWorkspace {
    /// Builds the QP structure for the `P_d` pattern `(p_colptr, p_rowval)` over `d`.
    pub fn new(prob: &Problem, p_colptr: &[usize], p_rowval: &[usize]) -> Self {
        let n = prob.n;
        let ineq_rows: Vec<usize> = (0..prob.m)
            .filter(|&i| prob.row_type[i].is_inequality())
            .collect();
        let nvar = n + ineq_rows.len();
        let mut zero_rows = Vec::new();
        let mut pos_rows = Vec::new();
        for (e, &i) in ineq_rows.iter().enumerate() {
            match prob.row_type[i] {
                RowType::Lo => pos_rows.push(QpRow::Lo(i, e)),
                RowType::Up => pos_rows.push(QpRow::Up(i, e)),
                _ => {
                    pos_rows.push(QpRow::Lo(i, e));
                    pos_rows.push(QpRow::Up(i, e));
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
        let n_zero = zero_rows.len();
        let rows: Vec<QpRow> = zero_rows.into_iter().chain(pos_rows).collect();

        let mut entries = Vec::new();
        let mut sources = Vec::new();
        for (r, row) in rows.iter().enumerate() {
            let mut constraint_row = |i: usize, e: usize, sign: f64| {
                for &k in &prob.row_entries[i] {
                    entries.push((r, prob.jac[k].1));
                    sources.push(ASource::Jac(k, sign));
                }
                entries.push((r, n + e));
                sources.push(ASource::Const(sign));
            };
            match *row {
                QpRow::Up(i, e) => constraint_row(i, e, 1.0),
                QpRow::Lo(i, e) => constraint_row(i, e, -1.0),
                QpRow::Fix(j) | QpRow::UpVar(j) => {
                    entries.push((r, j));
                    sources.push(ASource::Const(1.0));
                }
                QpRow::LoVar(j) => {
                    entries.push((r, j));
                    sources.push(ASource::Const(-1.0));
                }
            }
        }
        let (a_colptr, a_rowval, map) = assemble(nvar, &entries);
        let a_nnz = a_rowval.len();
        let a_sources = map.into_iter().zip(sources).collect();

        // P = blkdiag(P_d, ρ I).
        let p_d_nnz = p_rowval.len();
        let mut pc = p_colptr.to_vec();
        let mut pr = p_rowval.to_vec();
        for e in 0..ineq_rows.len() {
            pr.push(n + e);
            pc.push(p_d_nnz + e + 1);
        }
        Self {
            n,
            nvar,
            ineq_rows,
            rows,
            n_zero,
            p_colptr: pc,
            p_rowval: pr,
            p_d_nnz,
            a_colptr,
            a_rowval,
            a_sources,
            a_nnz,
            solver: None,
            solver_tolerance: f64::NAN,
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

    fn b_values(&self, prob: &Problem, x: &[f64], c: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|row| match *row {
                QpRow::Lo(i, _) => c[i] - prob.cl[i],
                QpRow::Up(i, _) => prob.cu[i] - c[i],
                QpRow::Fix(j) => prob.xl[j] - x[j],
                QpRow::LoVar(j) => x[j] - prob.xl[j],
                QpRow::UpVar(j) => prob.xu[j] - x[j],
            })
            .collect()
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

    /// Solves the QP; `fresh` forces a rebuild of the Clarabel solver. Errors carry the
    /// reason (Clarabel status and residuals); a solution accepted at the reduced tolerance
    /// [`QP_ACCEPTABLE_RESIDUAL`] is counted in `stats.acceptable`.
    pub fn solve(
        &mut self,
        prob: &Problem,
        data: &QpData,
        settings: &Settings,
        fresh: bool,
        stats: &mut QpStats,
    ) -> Result<QpSolution, QpError> {
        let start = Instant::now();
        let mut p_vals = data.p_d.to_vec();
        debug_assert_eq!(p_vals.len(), self.p_d_nnz);
        p_vals.resize(self.p_d_nnz + self.ineq_rows.len(), data.rho);
        let mut q = data.q_d.to_vec();
        q.extend(self.ineq_rows.iter().map(|&i| data.lambda[i]));
        let a_vals = self.a_values(data.jv);
        let b = self.b_values(prob, data.x, data.c);
        let mut updated = false;
        if !fresh && settings.reuse_qp {
            if let Some(solver) = self.solver.as_mut() {
                if solver.is_data_update_allowed() {
                    updated = solver.update_P(&p_vals).is_ok()
                        && solver.update_A(&a_vals).is_ok()
                        && solver.update_q(&q).is_ok()
                        && solver.update_b(&b).is_ok();
                    if updated && data.tolerance != self.solver_tolerance {
                        updated = solver
                            .update_settings(clarabel_settings(settings, data.tolerance))
                            .is_ok();
                        self.solver_tolerance = data.tolerance;
                    }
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
                p_vals,
            );
            let a = CscMatrix::new(
                self.rows.len(),
                self.nvar,
                self.a_colptr.clone(),
                self.a_rowval.clone(),
                a_vals,
            );
            stats.rebuilds += 1;
            let clarabel = clarabel_settings(settings, data.tolerance);
            match DefaultSolver::new(&p, &q, &a, &b, &self.cones(), clarabel) {
                Ok(s) => {
                    self.solver = Some(s);
                    self.solver_tolerance = data.tolerance;
                }
                Err(e) => {
                    stats.time_s += start.elapsed().as_secs_f64();
                    stats.solves += 1;
                    return Err(QpError::Setup(e.to_string()));
                }
            }
        }
        let Some(solver) = self.solver.as_mut() else {
            return Err(QpError::Missing);
        };
        solver.solve();
        stats.time_s += start.elapsed().as_secs_f64();
        stats.solves += 1;
        let sol = &solver.solution;
        stats.iterations += sol.iterations;
        let finite = all_finite(&sol.x) && all_finite(&sol.z);
        let accurate = sol.r_prim <= QP_ACCEPTABLE_RESIDUAL && sol.r_dual <= QP_ACCEPTABLE_RESIDUAL;
        let usable = match sol.status {
            SolverStatus::Solved => finite,
            SolverStatus::AlmostSolved
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress
            | SolverStatus::NumericalError => {
                let acceptable = finite && accurate;
                stats.acceptable += usize::from(acceptable);
                acceptable
            }
            _ => false,
        };
        if !usable {
            return Err(QpError::Unusable {
                status: sol.status,
                primal: sol.r_prim,
                dual: sol.r_dual,
            });
        }
        let mut lambda = vec![0.0; prob.m];
        let mut z = vec![0.0; prob.n];
        for (row, &y) in self.rows.iter().zip(&sol.z) {
            match *row {
                QpRow::Up(i, _) => lambda[i] -= y,
                QpRow::Lo(i, _) => lambda[i] += y,
                QpRow::Fix(j) | QpRow::UpVar(j) => z[j] -= y,
                QpRow::LoVar(j) => z[j] += y,
            }
        }
        Ok(QpSolution {
            d: sol.x[..self.n].to_vec(),
            lambda,
            z,
        })
    }
}

/// Clarabel settings of the QP subproblems, solved to feasibility and gap tolerance `tol`.
pub(super) fn clarabel_settings(settings: &Settings, tol: f64) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter: settings.qp_max_iterations,
        tol_feas: tol,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        direct_solve_method: settings.qp_direct_solve_method.clone(),
        iterative_refinement_max_iter: settings.qp_refinement_max_iterations,
        iterative_refinement_reltol: settings.qp_refinement_tolerance,
        iterative_refinement_abstol: 0.1 * settings.qp_refinement_tolerance,
        ..DefaultSettings::default()
    }
}
