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
use globalisation::{line_search, Correction, Merit, Point, StepModel, Trials};
use hessian::HessianModel;
use problem::{all_finite, dot, norm_inf, validate, Problem, RowType};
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

/// The solver proper: problem, workspaces, accumulated log and timers.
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

    /// The main loop.
    fn run(mut self, it: &mut Iterate, start: Instant) -> Solution {
        let settings = self.settings;
        let mut merit = Merit::new(settings.merit);
        let mut have_active_set = false;
        // Proximal term `δ_p I` of the QP: grows when steps are cut back, shrinks when full
        // steps are accepted (a Levenberg–Marquardt-like step-size control).
        let mut prox: f64 = 0.0;
        // The first QP has no multiplier estimate (λ = 0) to stay close to: full stabilisation.
        let mut mu = settings.stabilization_max;
        let mut skip = 0;
        let (mut stalled, mut restarted) = (0usize, false);
        // After a failed local phase, skip it for `local_wait` iterations, doubling the wait
        // (up to LOCAL_MAX_WAIT) while it keeps failing: a failed attempt costs up to
        // MAX_PASSES factorisations and two evaluations.
        let (mut local_wait, mut local_backoff) = (0usize, 1usize);
        for iteration in 0..settings.max_iterations {
            if skip > 0 {
                skip -= 1;
                continue;
            }
            let (eval0, factor0) = (self.eval_time_s, self.factor_time_s);
            let kkt = self.kkt(it);
            let mut entry = IterationLog {
                iteration,
                objective: it.f,
                constraint_violation: kkt.violation,
                stationarity: kkt.stationarity,
                complementarity: kkt.complementarity,
                multiplier_norm: norm_inf(&it.lambda).max(norm_inf(&it.z)),
                step_norm: 0.0,
                alpha: 0.0,
                kind: StepKind::None,
                stabilization: mu,
                qp_iterations: 0,
                qp_time_s: 0.0,
                qp_solves: 0,
                qp_rebuilds: 0,
                qp_acceptable: 0,
                eval_time_s: 0.0,
                factor_time_s: 0.0,
                penalty: merit.penalty,
                regularization: 0.0,
            };
            let mut stats = QpStats::default();
            self.qp_tolerance = if kkt.residual().is_finite() {
                (0.01 * kkt.residual()).clamp(settings.qp_tolerance, settings.qp_tolerance_loose)
            } else {
                settings.qp_tolerance_loose
            };
            if kkt.converged(settings) {
                self.push_log(entry, &stats, eval0, factor0);
                return self.finish(Status::Converged, it, start);
            }
            if let Err(status) = self.eval_hessian(&it.x, &it.lambda) {
                self.push_log(entry, &stats, eval0, factor0);
                return self.finish(status, it, start);
            }

            // Local phase: up to two Newton–KKT steps, accepted if the last halves the KKT
            // residual (the first may raise it: a long, exact step onto a curved manifold).
            let try_local = settings.local_phase
                && have_active_set
                && kkt.residual() <= settings.local_threshold;
            if try_local && local_wait > 0 {
                local_wait -= 1;
            } else if try_local {
                let res0 = kkt.residual();
                let mut chain: Vec<(Iterate, f64, f64)> = Vec::new();
                if let Some(first) = self.newton_point(it, mu) {
                    let res1 = self.kkt(&first.0).residual();
                    chain.push(first);
                    if res1 > 0.5 * res0 && res1 < 1e3 * res0 {
                        let from = &chain[0].0;
                        let mu1 = self.stabilization(&self.kkt(from));
                        if self.eval_hessian(&from.x, &from.lambda).is_ok() {
                            if let Some(second) = self.newton_point(from, mu1) {
                                chain.push(second);
                            }
                        }
                    }
                }
                let accepted = chain
                    .last()
                    .is_some_and(|(next, _, _)| self.kkt(next).residual() <= 0.5 * res0);
                if accepted {
                    let n_steps = chain.len();
                    for (k, (next, delta, d_norm)) in chain.into_iter().enumerate() {
                        let mut e = entry.clone();
                        if k > 0 {
                            let at = self.kkt(it);
                            e.iteration = iteration + k;
                            e.objective = it.f;
                            e.constraint_violation = at.violation;
                            e.stationarity = at.stationarity;
                            e.complementarity = at.complementarity;
                            e.multiplier_norm = norm_inf(&it.lambda).max(norm_inf(&it.z));
                        }
                        e.kind = StepKind::Newton;
                        e.alpha = 1.0;
                        e.step_norm = d_norm;
                        e.regularization = delta;
                        if k + 1 == n_steps {
                            self.push_log(e, &stats, eval0, factor0);
                        } else {
                            self.log.push(e);
                        }
                        *it = next;
                        self.observe(iteration + k + 1, it);
                    }
                    mu = self.stabilization(&self.kkt(it));
                    skip = n_steps - 1;
                    stalled = 0;
                    local_backoff = 1;
                    continue;
                }
                local_wait = local_backoff;
                local_backoff = (2 * local_backoff).min(LOCAL_MAX_WAIT);
                if chain.len() > 1 {
                    // The Hessian was re-evaluated at the rejected trial point.
                    if let Err(status) = self.eval_hessian(&it.x, &it.lambda) {
                        self.push_log(entry, &stats, eval0, factor0);
                        return self.finish(status, it, start);
                    }
                }
            }

            // Stabilised QP with line search; μ shrinks when the step is unusable.
            let mut outcome = None;
            let mut mu_try = mu;
            let mut qp_failures = 0;
            loop {
                let rho = 1.0 / mu_try;
                let t = Instant::now();
                let conv = match self.hm.convexify(&it.jv, rho, prox, settings) {
                    Ok(c) => c,
                    Err(status) => {
                        self.factor_time_s += t.elapsed().as_secs_f64();
                        self.push_log(entry, &stats, eval0, factor0);
                        return self.finish(status, it, start);
                    }
                };
                self.factor_time_s += t.elapsed().as_secs_f64();
                entry.regularization = conv.delta;
                entry.stabilization = mu_try;
                let q_d = self.q_d(it, &it.c, rho);
                let sol = match self.solve_qp(it, &conv.p_vals, &q_d, &it.c, rho, &mut stats) {
                    Ok(s) => s,
                    Err(e) => {
                        // A badly conditioned QP: more stabilisation and regularisation.
                        qp_failures += 1;
                        if qp_failures > 3 {
                            self.push_log(entry, &stats, eval0, factor0);
                            return self.finish(Status::QpFailed(e.to_string()), it, start);
                        }
                        mu_try = (mu_try * 100.0).min(settings.stabilization_max);
                        prox = (100.0 * conv.delta).max(1e4 * settings.regularization_min);
                        continue;
                    }
                };
                let d = &sol.d;
                let jd = self.prob.jac_times(&it.jv, d);
                let c_lin: Vec<f64> = it.c.iter().zip(&jd).map(|(a, b)| a + b).collect();
                let model = StepModel {
                    gd: dot(&it.g, d),
                    dpd: quad_form(&self.hm.p_colptr, &self.hm.p_rowval, &conv.p_vals, d),
                    viol1: kkt.violation_l1,
                    lin1: self.prob.violation(&c_lin).0,
                    multiplier_norm: norm_inf(&sol.lambda).max(norm_inf(&sol.z)),
                    lambda: &sol.lambda,
                    c: &it.c,
                    jd: &jd,
                };
                let mut trial_merit = merit.clone();
                let dphi = trial_merit.update(self.prob, &model, settings);
                let at_min = mu_try <= settings.stabilization_min;
                let step_norm = norm_inf(d);
                entry.step_norm = step_norm;
                let tiny = step_norm <= 1e-15 * (1.0 + norm_inf(&it.x));
                if tiny {
                    // The QP stays at x_k: adopt its multipliers.
                    outcome = Some((it.x.clone(), it.f, it.c.clone(), 1.0, false, sol));
                    merit = trial_merit;
                    break;
                }
                // (The violation must clearly exceed the tolerance: near a feasible point the
                // stabilised QP may trade a tiny violation for multiplier accuracy.)
                let no_reduction = model.viol1 - model.lin1 <= 1e-6 * model.viol1
                    && kkt.violation > 1e3 * settings.tol_constraint;
                if no_reduction && at_min {
                    // Even the plain SQP subproblem cannot reduce the linearised violation:
                    // x_k is a stationary point of the infeasibility.
                    entry.penalty = trial_merit.penalty;
                    self.push_log(entry, &stats, eval0, factor0);
                    return self.finish(Status::Infeasible, it, start);
                }
                if dphi < 0.0 && !no_reduction {
                    let phi0 = trial_merit.value(self.prob, it.f, &it.c);
                    let mut trials = StepTrials {
                        sqp: &mut self,
                        merit: &trial_merit,
                        it,
                        d: &sol.d,
                        jd: &jd,
                        p_d: &conv.p_vals,
                        rho,
                        stats: &mut stats,
                        qp_lambda: &sol.lambda,
                        qp_z: &sol.z,
                    };
                    let accepted = line_search(phi0, dphi, settings, &mut trials);
                    if let Some(acc) = accepted {
                        merit = trial_merit;
                        outcome = Some((acc.x, acc.f, acc.c, acc.alpha, acc.soc, sol));
                        break;
                    }
                }
                if at_min {
                    break;
                }
                mu_try = (mu_try / 10.0).max(settings.stabilization_min);
            }
            entry.penalty = merit.penalty;
            let Some((x_new, f_new, c_new, alpha, soc, sol)) = outcome else {
                self.push_log(entry, &stats, eval0, factor0);
                return self.finish(Status::LineSearchFailed, it, start);
            };
            entry.alpha = alpha;
            if alpha < 1.0 {
                prox = 4.0 * entry.regularization.max(settings.regularization_min);
            } else {
                prox = if prox > 4.0 * settings.regularization_min {
                    prox / 4.0
                } else {
                    0.0
                };
            }
            entry.kind = if soc {
                StepKind::SecondOrderCorrection
            } else {
                StepKind::Qp
            };
            self.push_log(entry, &stats, eval0, factor0);

            let Some((g_new, jv_new)) = self.eval_derivatives(&x_new) else {
                return self.finish(Status::NonFinite, it, start);
            };
            if self.hm.is_bfgs() {
                let s: Vec<f64> = x_new.iter().zip(&it.x).map(|(a, b)| a - b).collect();
                let jtl_new = self.prob.jac_transpose_times(&jv_new, &sol.lambda);
                let jtl_old = self.prob.jac_transpose_times(&it.jv, &sol.lambda);
                let y: Vec<f64> = (0..self.prob.n)
                    .map(|j| (g_new[j] - jtl_new[j]) - (it.g[j] - jtl_old[j]))
                    .collect();
                if all_finite(&y) {
                    self.hm.bfgs_update(&s, &y);
                }
            }
            let moved = x_new
                .iter()
                .zip(&it.x)
                .any(|(a, b)| (a - b).abs() > 1e-12 * (1.0 + b.abs()));
            *it = Iterate {
                x: x_new,
                f: f_new,
                g: g_new,
                c: c_new,
                jv: jv_new,
                lambda: sol.lambda,
                z: sol.z,
            };
            self.observe(iteration + 1, it);
            have_active_set = true;
            mu = self.stabilization(&self.kkt(it));
            // Stall guard: if the iterate has not moved for STALL_ITERATIONS iterations (the
            // multiplier estimates cycle), restart the stabilisation from λ = 0 once; after a
            // second stall, stop instead of spending the iteration budget.
            stalled = if moved { 0 } else { stalled + 1 };
            if stalled >= STALL_ITERATIONS {
                if restarted {
                    return self.finish(Status::LineSearchFailed, it, start);
                }
                restarted = true;
                stalled = 0;
                it.lambda.fill(0.0);
                it.z.fill(0.0);
                have_active_set = false;
                mu = settings.stabilization_max;
                prox = 0.0;
                merit = Merit::new(settings.merit);
            }
        }
        let kkt = self.kkt(it);
        if kkt.converged(settings) {
            return self.finish(Status::Converged, it, start);
        }
        self.finish(Status::MaxIterations, it, start)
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
