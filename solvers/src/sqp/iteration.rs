//! The main loop, one iteration at a time, in the steps of the module documentation:
//! termination test, local phase, stabilised QP with line search, and taking the step (BFGS
//! update, stall guard).

use std::time::Instant;

use super::globalisation::{line_search, Accepted, Merit, StepModel};
use super::problem::{all_finite, dot, norm_inf};
use super::qp::{QpError, QpSolution, QpStats};
use super::settings::{IterationLog, Settings, Solution, Status, StepKind};
use super::termination::Kkt;
use super::{quad_form, Iterate, Sqp, StepTrials, LOCAL_MAX_WAIT, STALL_ITERATIONS};
use crate::nlp::Nlp;

/// What the main loop carries from one iteration to the next.
struct LoopState {
    merit: Merit,
    /// A QP has identified an active set (so the local phase may be tried).
    have_active_set: bool,
    /// Proximal term `δ_p I` of the QP: grows when steps are cut back, shrinks when full
    /// steps are accepted (a Levenberg–Marquardt-like step-size control).
    prox: f64,
    /// Stabilisation `μ` of the next QP.
    mu: f64,
    /// Iterations still to skip: already taken (and logged) by a chain of Newton steps.
    skip: usize,
    /// Iterations without movement of `x`.
    stalled: usize,
    /// The multiplier estimates were restarted after a stall.
    restarted: bool,
    /// After a failed local phase, skip it for `local_wait` iterations, doubling the wait
    /// (`local_backoff`, up to LOCAL_MAX_WAIT) while it keeps failing: a failed attempt costs
    /// up to MAX_PASSES factorisations and two evaluations.
    local_wait: usize,
    local_backoff: usize,
}

impl LoopState {
    fn new(settings: &Settings) -> Self {
        LoopState {
            merit: Merit::new(settings.merit),
            have_active_set: false,
            prox: 0.0,
            // The first QP has no multiplier estimate (λ = 0) to stay close to: full
            // stabilisation.
            mu: settings.stabilization_max,
            skip: 0,
            stalled: 0,
            restarted: false,
            local_wait: 0,
            local_backoff: 1,
        }
    }
}

/// The log entry of the iteration under way, its QP statistics and the evaluation and
/// factorisation timers at its start.
struct Pending {
    entry: IterationLog,
    stats: QpStats,
    eval0: f64,
    factor0: f64,
}

/// One usable QP attempt at one stabilisation.
enum Attempt {
    /// The step (or the QP's multipliers at `x_k`) is taken.
    Accepted(Accepted, QpSolution),
    /// Clarabel could not solve the QP accurately; `δ` of its convexification.
    QpFailed(QpError, f64),
    /// Not a descent direction of the merit function, or the line search failed.
    Rejected,
}

impl<P: Nlp + ?Sized> Sqp<'_, P> {
    /// The main loop.
    pub(super) fn run(mut self, it: &mut Iterate, start: Instant) -> Solution {
        let settings = self.settings;
        let mut st = LoopState::new(settings);
        for iteration in 0..settings.max_iterations {
            if st.skip > 0 {
                st.skip -= 1;
                continue;
            }
            if let Some(status) = self.iteration(iteration, it, &mut st) {
                return self.finish(status, it, start);
            }
        }
        let kkt = self.kkt(it);
        if kkt.converged(settings) {
            return self.finish(Status::Converged, it, start);
        }
        self.finish(Status::MaxIterations, it, start)
    }

    /// Iteration `iteration` from `it`: `Some(status)` if the solve ends here.
    fn iteration(
        &mut self,
        iteration: usize,
        it: &mut Iterate,
        st: &mut LoopState,
    ) -> Option<Status> {
        let settings = self.settings;
        let kkt = self.kkt(it);
        let mut pending = Pending {
            entry: IterationLog {
                iteration,
                objective: it.f,
                constraint_violation: kkt.violation,
                stationarity: kkt.stationarity,
                complementarity: kkt.complementarity,
                multiplier_norm: norm_inf(&it.lambda).max(norm_inf(&it.z)),
                step_norm: 0.0,
                alpha: 0.0,
                kind: StepKind::None,
                stabilization: st.mu,
                qp_iterations: 0,
                qp_time_s: 0.0,
                qp_solves: 0,
                qp_rebuilds: 0,
                qp_acceptable: 0,
                eval_time_s: 0.0,
                factor_time_s: 0.0,
                penalty: st.merit.penalty,
                regularization: 0.0,
            },
            stats: QpStats::default(),
            eval0: self.eval_time_s,
            factor0: self.factor_time_s,
        };
        self.qp_tolerance = if kkt.residual().is_finite() {
            (0.01 * kkt.residual()).clamp(settings.qp_tolerance, settings.qp_tolerance_loose)
        } else {
            settings.qp_tolerance_loose
        };
        match self.find_step(iteration, it, &kkt, st, &mut pending) {
            Ok(None) => None,
            Ok(Some((acc, sol))) => self.take_step(iteration, it, st, pending, acc, sol),
            Err(status) => {
                self.log_pending(pending);
                Some(status)
            }
        }
    }

    /// The step of an iteration at `it` (KKT measures `kkt`): `Ok(None)` if the local phase
    /// took it (and logged it), `Ok(Some(..))` for an accepted QP step, `Err(status)` if the
    /// solve ends here (converged, or the step cannot be computed).
    fn find_step(
        &mut self,
        iteration: usize,
        it: &mut Iterate,
        kkt: &Kkt,
        st: &mut LoopState,
        pending: &mut Pending,
    ) -> Result<Option<(Accepted, QpSolution)>, Status> {
        if kkt.converged(self.settings) {
            return Err(Status::Converged);
        }
        self.eval_hessian(&it.x, &it.lambda)?;
        if self.local_phase(iteration, it, kkt, st, pending)? {
            return Ok(None);
        }
        self.qp_step(it, kkt, st, pending).map(Some)
    }

    /// Local phase: up to two Newton–KKT steps, accepted if the last halves the KKT residual
    /// (the first may raise it: a long, exact step onto a curved manifold). `Ok(true)` if
    /// they were taken (and logged); `Err` if the Hessian cannot be evaluated again at `it`
    /// after a rejected chain.
    fn local_phase(
        &mut self,
        iteration: usize,
        it: &mut Iterate,
        kkt: &Kkt,
        st: &mut LoopState,
        pending: &Pending,
    ) -> Result<bool, Status> {
        let settings = self.settings;
        let try_local = settings.local_phase
            && st.have_active_set
            && kkt.residual() <= settings.local_threshold;
        if !try_local {
            return Ok(false);
        }
        if st.local_wait > 0 {
            st.local_wait -= 1;
            return Ok(false);
        }
        let res0 = kkt.residual();
        let chain = self.newton_chain(it, res0, st.mu);
        let accepted = chain
            .last()
            .is_some_and(|(next, _, _)| self.kkt(next).residual() <= 0.5 * res0);
        if accepted {
            let n_steps = chain.len();
            self.take_newton_chain(iteration, it, chain, pending);
            st.mu = self.stabilization(&self.kkt(it));
            st.skip = n_steps - 1;
            st.stalled = 0;
            st.local_backoff = 1;
            return Ok(true);
        }
        st.local_wait = st.local_backoff;
        st.local_backoff = (2 * st.local_backoff).min(LOCAL_MAX_WAIT);
        if chain.len() > 1 {
            // The Hessian was re-evaluated at the rejected trial point.
            self.eval_hessian(&it.x, &it.lambda)?;
        }
        Ok(false)
    }

    /// Up to two Newton–KKT steps from `it` (KKT residual `res0`, stabilisation `mu`): the
    /// second only if the first neither halves the residual nor raises it a thousandfold.
    fn newton_chain(&mut self, it: &Iterate, res0: f64, mu: f64) -> Vec<(Iterate, f64, f64)> {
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
        chain
    }

    /// Takes the accepted Newton steps `chain` from `it`, one log entry and observation each.
    fn take_newton_chain(
        &mut self,
        iteration: usize,
        it: &mut Iterate,
        chain: Vec<(Iterate, f64, f64)>,
        pending: &Pending,
    ) {
        let n_steps = chain.len();
        for (k, (next, delta, d_norm)) in chain.into_iter().enumerate() {
            let mut e = pending.entry.clone();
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
                self.push_log(e, &pending.stats, pending.eval0, pending.factor0);
            } else {
                self.log.push(e);
            }
            *it = next;
            self.observe(iteration + k + 1, it);
        }
    }

    /// Stabilised QP with line search; `μ` shrinks when the step is unusable. `Err` ends the
    /// solve.
    fn qp_step(
        &mut self,
        it: &Iterate,
        kkt: &Kkt,
        st: &mut LoopState,
        pending: &mut Pending,
    ) -> Result<(Accepted, QpSolution), Status> {
        let settings = self.settings;
        let mut mu_try = st.mu;
        let mut qp_failures = 0;
        let outcome = loop {
            match self.qp_attempt(it, kkt, mu_try, st, pending)? {
                Attempt::Accepted(acc, sol) => break Some((acc, sol)),
                Attempt::QpFailed(e, delta) => {
                    // A badly conditioned QP: more stabilisation and regularisation.
                    qp_failures += 1;
                    if qp_failures > 3 {
                        return Err(Status::QpFailed(e.to_string()));
                    }
                    mu_try = (mu_try * 100.0).min(settings.stabilization_max);
                    st.prox = (100.0 * delta).max(1e4 * settings.regularization_min);
                }
                Attempt::Rejected => {
                    if mu_try <= settings.stabilization_min {
                        break None;
                    }
                    mu_try = (mu_try / 10.0).max(settings.stabilization_min);
                }
            }
        };
        pending.entry.penalty = st.merit.penalty;
        outcome.ok_or(Status::LineSearchFailed)
    }

    /// The QP at stabilisation `mu_try` and, if its step is a descent direction of the merit
    /// function, the line search along it. `Err` ends the solve.
    fn qp_attempt(
        &mut self,
        it: &Iterate,
        kkt: &Kkt,
        mu_try: f64,
        st: &mut LoopState,
        pending: &mut Pending,
    ) -> Result<Attempt, Status> {
        let settings = self.settings;
        let rho = 1.0 / mu_try;
        let t = Instant::now();
        let conv = self.hm.convexify(&it.jv, rho, st.prox, settings);
        self.factor_time_s += t.elapsed().as_secs_f64();
        let conv = conv?;
        pending.entry.regularization = conv.delta;
        pending.entry.stabilization = mu_try;
        let q_d = self.q_d(it, &it.c, rho);
        let sol = match self.solve_qp(it, &conv.p_vals, &q_d, &it.c, rho, &mut pending.stats) {
            Ok(s) => s,
            Err(e) => return Ok(Attempt::QpFailed(e, conv.delta)),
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
        let mut trial_merit = st.merit.clone();
        let dphi = trial_merit.update(self.prob, &model, settings);
        let at_min = mu_try <= settings.stabilization_min;
        let step_norm = norm_inf(d);
        pending.entry.step_norm = step_norm;
        let tiny = step_norm <= 1e-15 * (1.0 + norm_inf(&it.x));
        if tiny {
            // The QP stays at x_k: adopt its multipliers.
            st.merit = trial_merit;
            let stay = Accepted {
                x: it.x.clone(),
                f: it.f,
                c: it.c.clone(),
                alpha: 1.0,
                soc: false,
            };
            return Ok(Attempt::Accepted(stay, sol));
        }
        // (The violation must clearly exceed the tolerance: near a feasible point the
        // stabilised QP may trade a tiny violation for multiplier accuracy.)
        let no_reduction = model.viol1 - model.lin1 <= 1e-6 * model.viol1
            && kkt.violation > 1e3 * settings.tol_constraint;
        if no_reduction && at_min {
            // Even the plain SQP subproblem cannot reduce the linearised violation:
            // x_k is a stationary point of the infeasibility.
            pending.entry.penalty = trial_merit.penalty;
            return Err(Status::Infeasible);
        }
        if dphi < 0.0 && !no_reduction {
            let phi0 = trial_merit.value(self.prob, it.f, &it.c);
            let mut trials = StepTrials {
                sqp: self,
                merit: &trial_merit,
                it,
                d: &sol.d,
                jd: &jd,
                p_d: &conv.p_vals,
                rho,
                stats: &mut pending.stats,
                qp_lambda: &sol.lambda,
                qp_z: &sol.z,
            };
            if let Some(acc) = line_search(phi0, dphi, settings, &mut trials) {
                st.merit = trial_merit;
                return Ok(Attempt::Accepted(acc, sol));
            }
        }
        Ok(Attempt::Rejected)
    }

    /// Takes the accepted QP step `acc` (multipliers from `sol`): logs the iteration, moves
    /// `it` there (with a BFGS update of the Hessian model if it is one) and guards against
    /// stalls. `Some(status)` if the solve ends here.
    fn take_step(
        &mut self,
        iteration: usize,
        it: &mut Iterate,
        st: &mut LoopState,
        mut pending: Pending,
        acc: Accepted,
        sol: QpSolution,
    ) -> Option<Status> {
        let settings = self.settings;
        pending.entry.alpha = acc.alpha;
        if acc.alpha < 1.0 {
            st.prox = 4.0
                * pending
                    .entry
                    .regularization
                    .max(settings.regularization_min);
        } else {
            st.prox = if st.prox > 4.0 * settings.regularization_min {
                st.prox / 4.0
            } else {
                0.0
            };
        }
        pending.entry.kind = if acc.soc {
            StepKind::SecondOrderCorrection
        } else {
            StepKind::Qp
        };
        self.log_pending(pending);

        let Some((g_new, jv_new)) = self.eval_derivatives(&acc.x) else {
            return Some(Status::NonFinite);
        };
        if self.hm.is_bfgs() {
            self.bfgs_update(it, &acc.x, &g_new, &jv_new, &sol.lambda);
        }
        let moved = acc
            .x
            .iter()
            .zip(&it.x)
            .any(|(a, b)| (a - b).abs() > 1e-12 * (1.0 + b.abs()));
        *it = Iterate {
            x: acc.x,
            f: acc.f,
            g: g_new,
            c: acc.c,
            jv: jv_new,
            lambda: sol.lambda,
            z: sol.z,
        };
        self.observe(iteration + 1, it);
        st.have_active_set = true;
        st.mu = self.stabilization(&self.kkt(it));
        self.stall_guard(it, st, moved)
    }

    /// BFGS update of the Hessian model for the step from `it` to `x_new` (gradient `g_new`,
    /// Jacobian values `jv_new` there), with the step's multipliers `lambda` in both
    /// Lagrangian gradients.
    fn bfgs_update(
        &mut self,
        it: &Iterate,
        x_new: &[f64],
        g_new: &[f64],
        jv_new: &[f64],
        lambda: &[f64],
    ) {
        let s: Vec<f64> = x_new.iter().zip(&it.x).map(|(a, b)| a - b).collect();
        let jtl_new = self.prob.jac_transpose_times(jv_new, lambda);
        let jtl_old = self.prob.jac_transpose_times(&it.jv, lambda);
        let y: Vec<f64> = (0..self.prob.n)
            .map(|j| (g_new[j] - jtl_new[j]) - (it.g[j] - jtl_old[j]))
            .collect();
        if all_finite(&y) {
            self.hm.bfgs_update(&s, &y);
        }
    }

    /// Stall guard: if the iterate has not moved for STALL_ITERATIONS iterations (the
    /// multiplier estimates cycle), restart the stabilisation from λ = 0 once; after a second
    /// stall, stop instead of spending the iteration budget.
    fn stall_guard(&self, it: &mut Iterate, st: &mut LoopState, moved: bool) -> Option<Status> {
        let settings = self.settings;
        st.stalled = if moved { 0 } else { st.stalled + 1 };
        if st.stalled >= STALL_ITERATIONS {
            if st.restarted {
                return Some(Status::LineSearchFailed);
            }
            st.restarted = true;
            st.stalled = 0;
            it.lambda.fill(0.0);
            it.z.fill(0.0);
            st.have_active_set = false;
            st.mu = settings.stabilization_max;
            st.prox = 0.0;
            st.merit = Merit::new(settings.merit);
        }
        None
    }

    /// Logs the iteration under way.
    fn log_pending(&mut self, pending: Pending) {
        self.push_log(
            pending.entry,
            &pending.stats,
            pending.eval0,
            pending.factor0,
        );
    }
}
