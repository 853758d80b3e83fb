//! Stabilised SQP for [`Nlp`] problems, with Clarabel solving the QP subproblems.
//!
//! Built for the degenerate constraints of contact-rich trajectory optimisation: active rows
//! whose gradients are linearly dependent (a friction cone's vertex pinned by an equality row,
//! redundant periodicity rows, complementarity corners), where multipliers are not unique and
//! the ordinary SQP subproblem has no interior. One iteration at `(x_k, λ_k, z_k)`:
//!
//! 1. **Termination** (`termination.rs`): violation, relative stationarity and complementarity of
//!    the current primal–dual point against [`Settings`].
//! 2. **Local phase** (`eqp.rs`): once the KKT residual is below
//!    [`Settings::local_threshold`], a Newton step on the KKT system of the active set that the
//!    last subproblem identified, with one sparse `LDLᵀ`; accepted if it halves the KKT
//!    residual. This gives fast local convergence and accurate multipliers.
//! 3. **Stabilised QP** (`qp.rs`): otherwise the primal–dual regularised QP with stabilisation
//!    `μ_k = clamp(KKT residual, μ_min, μ_max)`, solved by Clarabel. Its multipliers are the
//!    new estimates; they stay bounded where bounded multipliers exist, because the QP's dual
//!    is regularised towards `λ_k`. The Hessian block is convexified in `hessian.rs`.
//! 4. **Globalisation** (`globalisation.rs`): Armijo backtracking on the augmented-Lagrangian
//!    (or ℓ1) merit function with a second-order correction (first the least-norm projection
//!    onto the linearised active set, one `LDLᵀ`; if the merit function rejects it, the QP
//!    again with the full step's constraint values), and a proximal term `δ_p I` that
//!    grows when steps are cut back. If the QP step is not a descent direction of the merit function
//!    (the relaxation ate the predicted violation reduction) or the line search fails, `μ` is
//!    divided by 10 and the QP solved again, down to [`Settings::stabilization_min`].
//! 5. **Safeguards**: the first QP (no multiplier estimate yet) uses `μ_max`; a QP that Clarabel
//!    cannot solve accurately is retried with 100× the stabilisation and regularisation; if the
//!    iterate stops moving for eight iterations the multiplier estimates restart
//!    from zero once, and a second stall ends the solve with [`Status::LineSearchFailed`].
//!
//! Sign conventions: `L = f − λᵀc − zᵀx`; `λ_i ≥ 0` on a lower side, `≤ 0` on an upper side,
//! free for equalities; the same for the bound multipliers `z`.
//!
//! References: S. J. Wright, "Superlinear convergence of a stabilized SQP method to a
//! degenerate solution", Comput. Optim. Appl. 11 (1998); W. W. Hager, "Stabilized sequential
//! quadratic programming", Comput. Optim. Appl. 12 (1999); P. E. Gill and D. P. Robinson,
//! "A globally convergent stabilized SQP method", SIAM J. Optim. 23 (2013). The code follows
//! the published methods, not any implementation.

mod eqp;
mod globalisation;
mod hessian;
mod iteration;
mod problem;
mod qp;
mod settings;
mod termination;
#[cfg(test)]
mod tests;

pub use qp::{QpError, QP_ACCEPTABLE_RESIDUAL};
pub use settings::{
    Convexification, IterationLog, MeritFunction, Settings, Solution, Status, StepKind,
};

use std::time::Instant;

use crate::nlp::Nlp;
use crate::observe::{Iteration, Observer, Quiet};
use eqp::{newton_step, projection_correction, NewtonInput};
use globalisation::{Correction, Merit, Point, Trials};
use hessian::HessianModel;
use problem::{all_finite, norm_inf, validate, Problem, RowType};
use qp::{QpData, QpSolution, QpStats, QpWorkspace};
use termination::Kkt;

/// Iterations without movement of `x` after which the solver restarts its multiplier
/// estimates (once) or stops.
const STALL_ITERATIONS: usize = 8;

/// Longest wait (iterations) between attempts of a failing local phase.
const LOCAL_MAX_WAIT: usize = 4;

/// Primal–dual iterate with its function values.
struct Iterate {
    x: Vec<f64>,
    f: f64,
    g: Vec<f64>,
    c: Vec<f64>,
    jv: Vec<f64>,
    lambda: Vec<f64>,
    z: Vec<f64>,
}

/// The solver proper: problem, workspaces, accumulated log and timers (its main loop is in
/// `iteration.rs`).
struct Sqp<'a, P: Nlp + ?Sized> {
    nlp: &'a P,
    prob: &'a Problem,
    settings: &'a Settings,
    hm: HessianModel,
    qp: QpWorkspace,
    log: Vec<IterationLog>,
    qp_time_s: f64,
    eval_time_s: f64,
    factor_time_s: f64,
    /// Clarabel tolerance of this iteration's QPs (see [`Settings::qp_tolerance_loose`]).
    qp_tolerance: f64,
    /// Told of every new iterate.
    observer: &'a mut dyn Observer,
}

/// Solves `nlp` by stabilised SQP from `x0` (projected onto the bounds). Never panics on bad
/// input: inconsistent data or settings ([`Settings::validate`]) give
/// [`Status::InvalidInput`], and non-finite function values at `x0` give
/// [`Status::NonFinite`].
pub fn solve<P: Nlp + ?Sized>(nlp: &P, x0: &[f64], settings: &Settings) -> Solution {
    solve_observed(nlp, x0, settings, &mut Quiet)
}

/// [`solve`], telling `observer` of every new iterate once its derivatives are evaluated:
/// iteration 0 the (projected) start, then each accepted step's end, numbered as the log
/// numbers the iteration that starts there.
pub fn solve_observed<P: Nlp + ?Sized>(
    nlp: &P,
    x0: &[f64],
    settings: &Settings,
    observer: &mut dyn Observer,
) -> Solution {
    let start = Instant::now();
    let fail_early = |status: Status| Solution {
        status,
        x: x0.to_vec(),
        lambda: Vec::new(),
        z: vec![0.0; x0.len()],
        objective: f64::NAN,
        constraint_violation: f64::NAN,
        stationarity: f64::NAN,
        stationarity_abs: f64::NAN,
        stationarity_ipopt: f64::NAN,
        complementarity: f64::NAN,
        iterations: 0,
        log: Vec::new(),
        qp_acceptable: 0,
        qp_time_s: 0.0,
        eval_time_s: 0.0,
        factor_time_s: 0.0,
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    let prob = match validate(nlp, x0, settings) {
        Ok(p) => p,
        Err(e) => return fail_early(Status::InvalidInput(e.to_string())),
    };
    let hm = match HessianModel::new(&prob) {
        Ok(h) => h,
        Err(e) => return fail_early(Status::QpFailed(e.to_string())),
    };
    let qp = QpWorkspace::new(&prob, &hm.p_colptr, &hm.p_rowval);
    let mut sqp = Sqp {
        nlp,
        prob: &prob,
        settings,
        hm,
        qp,
        log: Vec::new(),
        qp_time_s: 0.0,
        eval_time_s: 0.0,
        factor_time_s: 0.0,
        qp_tolerance: settings.qp_tolerance_loose,
        observer,
    };
    let x: Vec<f64> = (0..prob.n)
        .map(|j| x0[j].clamp(prob.xl[j], prob.xu[j]))
        .collect();
    let (f, c) = sqp.eval_fc(&x);
    let Some((g, jv)) = sqp.eval_derivatives(&x) else {
        let it = Iterate {
            f,
            g: vec![f64::NAN; prob.n],
            c,
            jv: vec![0.0; prob.jac.len()],
            lambda: vec![0.0; prob.m],
            z: vec![0.0; prob.n],
            x,
        };
        return sqp.finish(Status::NonFinite, &it, start);
    };
    let mut it = Iterate {
        x,
        f,
        g,
        c,
        jv,
        lambda: vec![0.0; prob.m],
        z: vec![0.0; prob.n],
    };
    if !(it.f.is_finite() && all_finite(&it.c)) {
        return sqp.finish(Status::NonFinite, &it, start);
    }
    sqp.observe(0, &it);
    sqp.run(&mut it, start)
}

impl<P: Nlp + ?Sized> Sqp<'_, P> {
    /// Tells the observer of iterate `iteration`.
    fn observe(&mut self, iteration: usize, it: &Iterate) {
        self.observer.observe(&Iteration {
            iteration,
            x: &it.x,
            objective: it.f,
            residual: self.prob.violation(&it.c).1,
        });
    }

    fn eval_fc(&mut self, x: &[f64]) -> (f64, Vec<f64>) {
        let t = Instant::now();
        let f = self.nlp.objective(x);
        let mut c = vec![0.0; self.prob.m];
        self.nlp.constraints(x, &mut c);
        self.eval_time_s += t.elapsed().as_secs_f64();
        (f, c)
    }

    /// Gradient and Jacobian values at `x`; `None` if any is non-finite.
    fn eval_derivatives(&mut self, x: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let t = Instant::now();
        let mut g = vec![0.0; self.prob.n];
        let mut jv = vec![0.0; self.prob.jac.len()];
        self.nlp.gradient(x, &mut g);
        self.nlp.jacobian_values(x, &mut jv);
        self.eval_time_s += t.elapsed().as_secs_f64();
        (all_finite(&g) && all_finite(&jv)).then_some((g, jv))
    }

    /// The Lagrangian Hessian at `(x, λ)` into the Hessian model (exact mode).
    fn eval_hessian(&mut self, x: &[f64], lambda: &[f64]) -> Result<(), Status> {
        let t = Instant::now();
        let r = self.hm.evaluate(self.nlp, x, lambda);
        self.eval_time_s += t.elapsed().as_secs_f64();
        r
    }

    fn clip(&self, x: &[f64], d: &[f64], alpha: f64) -> Vec<f64> {
        (0..self.prob.n)
            .map(|j| (x[j] + alpha * d[j]).clamp(self.prob.xl[j], self.prob.xu[j]))
            .collect()
    }

    fn kkt(&self, it: &Iterate) -> Kkt {
        Kkt::measure(self.prob, &it.x, &it.g, &it.jv, &it.c, &it.lambda, &it.z)
    }

    fn stabilization(&self, kkt: &Kkt) -> f64 {
        let s = self.settings;
        let r = kkt.residual();
        if r.is_finite() {
            r.clamp(s.stabilization_min, s.stabilization_max)
        } else {
            s.stabilization_max
        }
    }

    fn finish(self, status: Status, it: &Iterate, start: Instant) -> Solution {
        let kkt = self.kkt(it);
        Solution {
            status,
            x: it.x.clone(),
            lambda: it.lambda.clone(),
            z: it.z.clone(),
            objective: it.f,
            constraint_violation: kkt.violation,
            stationarity: kkt.stationarity,
            stationarity_abs: kkt.stationarity_abs,
            stationarity_ipopt: kkt.stationarity_ipopt,
            complementarity: kkt.complementarity,
            iterations: self.log.len(),
            qp_acceptable: self.log.iter().map(|l| l.qp_acceptable).sum(),
            log: self.log,
            qp_time_s: self.qp_time_s,
            eval_time_s: self.eval_time_s,
            factor_time_s: self.factor_time_s,
            wall_time_s: start.elapsed().as_secs_f64(),
        }
    }

    /// `q_d = ∇f − J_Eᵀλ_E + ρ J_Eᵀ(c_E − lo_E)` for constraint values `c`.
    fn q_d(&self, it: &Iterate, c: &[f64], rho: f64) -> Vec<f64> {
        let prob = self.prob;
        let mut w = vec![0.0; prob.m];
        for (i, wi) in w.iter_mut().enumerate() {
            if prob.row_type[i] == RowType::Eq {
                *wi = it.lambda[i] - rho * (c[i] - prob.cl[i]);
            }
        }
        let jtw = prob.jac_transpose_times(&it.jv, &w);
        it.g.iter().zip(&jtw).map(|(g, v)| g - v).collect()
    }

    /// Solves the stabilised QP for constraint values `c`; fills in the equality multipliers
    /// `λ_E⁺ = λ_E − ρ(c_E + J_E d − lo_E)`.
    fn solve_qp(
        &mut self,
        it: &Iterate,
        p_d: &[f64],
        q_d: &[f64],
        c: &[f64],
        rho: f64,
        stats: &mut QpStats,
    ) -> Result<QpSolution, QpError> {
        let data = QpData {
            p_d,
            q_d,
            lambda: &it.lambda,
            rho,
            jv: &it.jv,
            c,
            x: &it.x,
            tolerance: self.qp_tolerance,
        };
        let before = stats.time_s;
        let mut res = self.qp.solve(self.prob, &data, self.settings, false, stats);
        if res.is_err() {
            // One retry with a fresh Clarabel solver.
            res = self.qp.solve(self.prob, &data, self.settings, true, stats);
        }
        self.qp_time_s += stats.time_s - before;
        let mut sol = res?;
        let jd = self.prob.jac_times(&it.jv, &sol.d);
        for i in 0..self.prob.m {
            if self.prob.row_type[i] == RowType::Eq {
                sol.lambda[i] = it.lambda[i] - rho * (c[i] + jd[i] - self.prob.cl[i]);
            }
        }
        Ok(sol)
    }

    /// One Newton–KKT step from `it` (Hessian already evaluated there): the new iterate,
    /// `δ` and `‖d‖∞`.
    fn newton_point(&mut self, it: &Iterate, mu: f64) -> Option<(Iterate, f64, f64)> {
        let t = Instant::now();
        let hessian = self.hm.triplets(self.prob);
        let step = newton_step(
            self.prob,
            &NewtonInput {
                x: &it.x,
                g: &it.g,
                c: &it.c,
                jv: &it.jv,
                lambda: &it.lambda,
                z: &it.z,
                hessian: &hessian,
                mu,
            },
            self.settings,
        );
        self.factor_time_s += t.elapsed().as_secs_f64();
        let step = step?;
        let (f, c) = self.eval_fc(&step.x);
        if !(f.is_finite() && all_finite(&c)) {
            return None;
        }
        let (g, jv) = self.eval_derivatives(&step.x)?;
        let d_norm = norm_inf(&step.d);
        let next = Iterate {
            x: step.x,
            f,
            g,
            c,
            jv,
            lambda: step.lambda,
            z: step.z,
        };
        Some((next, step.delta, d_norm))
    }

    fn push_log(&mut self, mut entry: IterationLog, stats: &QpStats, eval0: f64, factor0: f64) {
        entry.qp_iterations = stats.iterations;
        entry.qp_time_s = stats.time_s;
        entry.qp_solves = stats.solves;
        entry.qp_rebuilds = stats.rebuilds;
        entry.qp_acceptable = stats.acceptable;
        entry.eval_time_s = self.eval_time_s - eval0;
        entry.factor_time_s = self.factor_time_s - factor0;
        self.log.push(entry);
    }
}

/// Trial points along one QP step.
struct StepTrials<'s, 'a, P: Nlp + ?Sized> {
    sqp: &'s mut Sqp<'a, P>,
    merit: &'s Merit,
    it: &'s Iterate,
    d: &'s [f64],
    jd: &'s [f64],
    p_d: &'s [f64],
    rho: f64,
    stats: &'s mut QpStats,
    /// The step's multipliers (they predict the active set of the correction).
    qp_lambda: &'s [f64],
    qp_z: &'s [f64],
}

impl<P: Nlp + ?Sized> Trials for StepTrials<'_, '_, P> {
    fn trial(&mut self, alpha: f64) -> Point {
        let x = self.sqp.clip(&self.it.x, self.d, alpha);
        let (f, c) = self.sqp.eval_fc(&x);
        (x, f, c)
    }

    fn soc(&mut self, c_full: &[f64], kind: Correction) -> Option<Point> {
        if kind == Correction::Qp {
            return self.soc_qp(c_full);
        }
        let sqp = &mut *self.sqp;
        let t = Instant::now();
        let x_full = sqp.clip(&self.it.x, self.d, 1.0);
        let s = projection_correction(
            sqp.prob,
            &x_full,
            c_full,
            &self.it.jv,
            self.qp_lambda,
            self.qp_z,
            sqp.settings,
        );
        sqp.factor_time_s += t.elapsed().as_secs_f64();
        let s = s?;
        let x = sqp.clip(&x_full, &s, 1.0);
        let (f, c) = sqp.eval_fc(&x);
        Some((x, f, c))
    }

    fn merit(&self, f: f64, c: &[f64]) -> f64 {
        self.merit.value(self.sqp.prob, f, c)
    }
}

impl<P: Nlp + ?Sized> StepTrials<'_, '_, P> {
    /// The QP correction: the stabilised QP with `c(x + d) − J d` in place of `c(x)`.
    fn soc_qp(&mut self, c_full: &[f64]) -> Option<Point> {
        let c_soc: Vec<f64> = c_full.iter().zip(self.jd).map(|(a, b)| a - b).collect();
        let q_soc = self.sqp.q_d(self.it, &c_soc, self.rho);
        let s = self
            .sqp
            .solve_qp(self.it, self.p_d, &q_soc, &c_soc, self.rho, self.stats)
            .ok()?;
        let x = self.sqp.clip(&self.it.x, &s.d, 1.0);
        let (f, c) = self.sqp.eval_fc(&x);
        Some((x, f, c))
    }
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
