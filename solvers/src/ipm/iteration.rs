//! The solver core: the initial point, then one iteration at a time in the steps of the module
//! documentation (stop tests, barrier parameter, factorisation and search direction, filter
//! line search or restoration, the step with its multiplier safeguard).

use std::time::Instant;

use super::barrier::{self, Adaptive};
use super::direction::{self, Direction};
use super::filter::{Acceptance, Filter, Reference};
use super::kkt::Kkt;
use super::problem::{norm_inf, Problem, Target, Values};
use super::restoration;
use super::settings::{log_header, log_line, IterationLog, MuStrategy, Settings, Status, StepKind};
use super::termination::Measures;
use super::{
    evaluate, least_squares_lambda, line_search, safeguard_multipliers, solution, Current, Iterate,
    Options, Run, Start, Trial,
};
use crate::observe::Iteration;

/// The solver core on the slack form `prob`.
pub(super) fn run(prob: &Problem, x0: &[f64], s: &Settings, mut opts: Options) -> Run {
    let mut eval_time = 0.0;
    let start = std::mem::replace(&mut opts.start, Start::Cold);
    let warm = matches!(start, Start::Warm { .. });
    let mut it = initial_iterate(prob, x0, s, start);
    let ended = |solution, it| Run {
        solution,
        it,
        stopped: false,
    };
    let Some(mut cur) = evaluate(prob, &it.y, &mut eval_time) else {
        let sol = solution(
            prob,
            Status::NonFinite,
            &it,
            None,
            Vec::new(),
            eval_time,
            0.0,
            s,
        );
        return ended(sol, it);
    };
    let mut kkt = match Kkt::new(prob) {
        Ok(k) => k,
        Err(why) => {
            let status = Status::InvalidInput(why.to_string());
            let sol = solution(prob, status, &it, Some(&cur), Vec::new(), eval_time, 0.0, s);
            return ended(sol, it);
        }
    };
    let t = Instant::now();
    it.lambda = least_squares_lambda(&mut kkt, prob, &it, &cur, s);
    let factor_time = t.elapsed().as_secs_f64();

    let theta0 = cur.vals.theta();
    let adaptive = (s.mu_strategy == MuStrategy::Adaptive).then(|| {
        let e0 = Measures::new(prob, &it, &cur.g, &cur.jv, &cur.vals.r, 0.0, s.s_max).error();
        let mean = barrier::average_complementarity(prob, &it.y, &it.zl, &it.zu);
        Adaptive::new(e0, mean, s)
    });
    let mut solver = Solver {
        prob,
        s,
        kkt,
        filter: Filter::new(s.theta_max_fact * theta0.max(1.0)),
        theta_min: s.theta_min_fact * theta0.max(1.0),
        mu: opts.mu_init,
        adaptive,
        acceptable_count: 0,
        last_acceptable: None,
        log: Vec::new(),
        eval_time,
        factor_time,
    };
    if s.print && !warm {
        eprintln!("{}", log_header());
    }
    let end = loop {
        if let Some(end) = solver.iteration(&mut it, &mut cur, &mut opts) {
            break end;
        }
    };
    solver.finish(end, it, cur)
}

/// The start: `x₀` with the slacks at `c(x₀)`, pushed into the bounds, and the initial bound
/// multipliers (cold); or the given point (warm). `λ = 0` (the caller estimates it).
fn initial_iterate(prob: &Problem, x0: &[f64], s: &Settings, start: Start) -> Iterate {
    let (y, zl, zu) = match start {
        Start::Warm { y, zl, zu } => (y, zl, zu),
        Start::Cold => {
            let mut y = x0.to_vec();
            y.resize(prob.ny, 0.0);
            let pushed_x = prob.push_inside(y, s.bound_push, s.bound_frac);
            let slack_start = prob.values(&pushed_x).map(|v| v.c);
            let mut y = pushed_x;
            if let Some(c) = &slack_start {
                for (&i, t) in prob.rows.iter().zip(&prob.target) {
                    if let Target::Slack(k) = *t {
                        y[k] = c[i];
                    }
                }
            }
            let y = prob.push_inside(y, s.bound_push, s.bound_frac);
            let init = |has: bool| if has { s.bound_mult_init } else { 0.0 };
            let zl = (0..prob.ny).map(|i| init(prob.has_lower(i))).collect();
            let zu = (0..prob.ny).map(|i| init(prob.has_upper(i))).collect();
            (y, zl, zu)
        }
    };
    Iterate {
        y,
        lambda: vec![0.0; prob.mk()],
        zl,
        zu,
    }
}

/// How the loop ends (the last iteration logged).
enum End {
    /// With this status.
    Status(Status),
    /// By the stop hook: converged.
    Hook,
}

/// What one [`run`] carries from iteration to iteration beyond the iterate.
struct Solver<'a, 'p> {
    prob: &'a Problem<'p>,
    s: &'a Settings,
    kkt: Kkt,
    filter: Filter,
    /// `θ_min` of the switching condition.
    theta_min: f64,
    /// Barrier parameter.
    mu: f64,
    /// The adaptive strategy's state, if it is the one in use.
    adaptive: Option<Adaptive>,
    /// Consecutive iterates at the acceptable level, and the last such iterate.
    acceptable_count: usize,
    last_acceptable: Option<(Iterate, Current)>,
    log: Vec<IterationLog>,
    eval_time: f64,
    factor_time: f64,
}

impl Solver<'_, '_> {
    /// One iteration from `it` (values `cur`): `Some` if the loop ends here.
    fn iteration(
        &mut self,
        it: &mut Iterate,
        cur: &mut Current,
        opts: &mut Options,
    ) -> Option<End> {
        let (prob, s) = (self.prob, self.s);
        let k = self.log.len();
        let m0 = Measures::new(prob, it, &cur.g, &cur.jv, &cur.vals.r, 0.0, s.s_max);
        let mut entry = IterationLog {
            iteration: k,
            objective: cur.vals.f,
            constraint_violation: m0.primal,
            stationarity: m0.dual,
            complementarity: m0.compl,
            mu: self.mu,
            step_norm: 0.0,
            alpha_primal: 0.0,
            alpha_dual: 0.0,
            delta_w: 0.0,
            delta_c: 0.0,
            factorizations: 0,
            line_search_trials: 0,
            restoration_iterations: 0,
            kind: StepKind::None,
            eval_time_s: 0.0,
            factor_time_s: 0.0,
        };
        opts.observer.observe(&Iteration {
            iteration: k,
            x: &it.y[..prob.n],
            objective: entry.objective,
            residual: entry.constraint_violation,
        });
        let timers0 = (self.eval_time, self.factor_time);
        if let Some(status) = self.stop_test(&m0, k, it, cur) {
            self.log.push(entry);
            return Some(End::Status(status));
        }
        if k > 0 {
            if let Some(hook) = opts.stop.as_mut() {
                if hook(&it.y) {
                    self.log.push(entry);
                    return Some(End::Hook);
                }
            }
        }
        self.update_barrier(&m0, it, cur);
        let (dir, grad_phi) = match self.search_direction(it, cur, &mut entry) {
            Ok(d) => d,
            Err(status) => {
                self.log.push(entry);
                return Some(End::Status(status));
            }
        };
        let tau = barrier::tau(self.mu, s);
        let reference = Reference {
            theta: cur.vals.theta(),
            phi: prob.barrier(cur.vals.f, &it.y, self.mu, s.kappa_d),
            slope: grad_phi.iter().zip(&dir.dy).map(|(a, b)| a * b).sum(),
            theta_min: self.theta_min,
        };

        // Filter line search with second-order corrections.
        let trial = line_search(
            prob,
            s,
            (&mut self.kkt, &mut self.filter),
            (&*it, &*cur, &grad_phi, dir),
            (self.mu, tau, &reference),
            (&mut entry, &mut self.eval_time, &mut self.factor_time),
        );
        let next = match trial {
            Some(trial) => Ok(self.take_trial(it, trial, tau, &reference, &mut entry)),
            None if !opts.restoration => Err(Status::RestorationFailed),
            None => self.restore(it, cur, &reference, &mut entry),
        };
        match next {
            Ok((next, vals)) => self.advance(it, cur, (next, vals), entry, timers0),
            Err(status) => {
                self.log_timed(entry, timers0);
                Some(End::Status(status))
            }
        }
    }

    /// Stop tests at iteration `k` (measures `m0`), keeping count of the acceptable iterates.
    fn stop_test(
        &mut self,
        m0: &Measures,
        k: usize,
        it: &Iterate,
        cur: &Current,
    ) -> Option<Status> {
        let s = self.s;
        if m0.converged(s) {
            return Some(Status::Converged);
        }
        self.acceptable_count = if m0.acceptable(s) {
            self.last_acceptable = Some((it.clone(), cur.clone()));
            self.acceptable_count + 1
        } else {
            0
        };
        if self.acceptable_count >= s.acceptable_iter {
            Some(Status::Acceptable)
        } else if k >= s.max_iter {
            Some(Status::MaxIterations)
        } else {
            None
        }
    }

    /// Barrier parameter: the adaptive strategy's mode switch, then the monotone rule (also
    /// the adaptive strategy's fixed mode).
    fn update_barrier(&mut self, m0: &Measures, it: &Iterate, cur: &Current) {
        let (prob, s) = (self.prob, self.s);
        if let Some(ad) = self.adaptive.as_mut() {
            let mean = barrier::average_complementarity(prob, &it.y, &it.zl, &it.zu);
            if let Some(mu_fixed) = ad.update(m0.error(), mean, s) {
                self.mu = mu_fixed;
                self.filter.reset();
            }
        }
        if self.adaptive.as_ref().is_none_or(|ad| !ad.free) {
            while self.mu > barrier::mu_min(s)
                && Measures::new(prob, it, &cur.g, &cur.jv, &cur.vals.r, self.mu, s.s_max).error()
                    <= s.barrier_tol_factor * self.mu
            {
                self.mu = barrier::decrease(self.mu, s);
                self.filter.reset();
            }
        }
    }

    /// Factorisation with inertia correction, the adaptive strategy's probing, and the search
    /// direction with the barrier gradient it was computed for.
    fn search_direction(
        &mut self,
        it: &Iterate,
        cur: &Current,
        entry: &mut IterationLog,
    ) -> Result<(Direction, Vec<f64>), Status> {
        let (prob, s) = (self.prob, self.s);
        let t = Instant::now();
        let hv = prob.hessian(&it.y, &it.lambda);
        self.eval_time += t.elapsed().as_secs_f64();
        let hv = hv.ok_or(Status::NonFinite)?;
        let sigma = barrier_sigma(prob, it);
        let t = Instant::now();
        self.kkt.set_values(Some(&hv), &cur.jv, &sigma);
        let Some(corr) = self.kkt.factor_with_correction(self.mu, s) else {
            self.factor_time += t.elapsed().as_secs_f64();
            return Err(Status::SearchDirectionFailed);
        };
        entry.delta_w = corr.delta_w;
        entry.delta_c = corr.delta_c;
        entry.factorizations = corr.factorizations;
        self.probe_mu(it, cur);
        entry.mu = self.mu;
        let grad_phi = prob.barrier_gradient(&cur.g, &it.y, self.mu, s.kappa_d);
        let dir = direction::solve(
            &mut self.kkt,
            prob,
            it,
            (&grad_phi, &cur.jv),
            &cur.vals.r,
            self.mu,
        );
        self.factor_time += t.elapsed().as_secs_f64();
        let dir = dir.ok_or(Status::SearchDirectionFailed)?;
        Ok((dir, grad_phi))
    }

    /// Adaptive free mode: `μ` by Mehrotra probing with the current factorisation.
    fn probe_mu(&mut self, it: &Iterate, cur: &Current) {
        let (prob, s) = (self.prob, self.s);
        if !self.adaptive.as_ref().is_some_and(|ad| ad.free) {
            return;
        }
        let g0 = prob.barrier_gradient(&cur.g, &it.y, 0.0, 0.0);
        let mu_max = self.adaptive.as_ref().map_or(self.mu, |ad| ad.mu_max);
        if let Some(aff) =
            direction::solve(&mut self.kkt, prob, it, (&g0, &cur.jv), &cur.vals.r, 0.0)
        {
            let probe = barrier::probing(prob, it, &aff).clamp(barrier::mu_min(s), mu_max);
            if probe != self.mu {
                self.mu = probe;
                self.filter.reset();
            }
        }
    }

    /// The next iterate from an accepted trial point (`λ` with the primal step, the bound
    /// multipliers with their own fraction to the boundary `tau`).
    fn take_trial(
        &mut self,
        it: &Iterate,
        trial: Trial,
        tau: f64,
        reference: &Reference,
        entry: &mut IterationLog,
    ) -> (Iterate, Values) {
        let (prob, s) = (self.prob, self.s);
        let alpha_z = direction::dual_step(prob, it, &trial.dir, tau);
        entry.step_norm = norm_inf(&trial.dir.dy);
        entry.alpha_primal = trial.alpha;
        entry.alpha_dual = alpha_z;
        entry.kind = trial.kind;
        if trial.acceptance == Some(Acceptance::HType) {
            self.filter.augment(reference.theta, reference.phi, s);
        }
        let mut next = Iterate {
            y: trial.y,
            lambda: it.lambda.clone(),
            zl: it.zl.clone(),
            zu: it.zu.clone(),
        };
        for (l, d) in next.lambda.iter_mut().zip(&trial.dir.dlambda) {
            *l += trial.alpha * d;
        }
        for i in 0..prob.ny {
            next.zl[i] += alpha_z * trial.dir.dzl[i];
            next.zu[i] += alpha_z * trial.dir.dzu[i];
        }
        (next, trial.vals)
    }

    /// The restoration phase from `it` (which becomes the restoration's last infeasible point,
    /// if it reports one): the next iterate and its values.
    fn restore(
        &mut self,
        it: &mut Iterate,
        cur: &mut Current,
        reference: &Reference,
        entry: &mut IterationLog,
    ) -> Result<(Iterate, Values), Status> {
        let (prob, s) = (self.prob, self.s);
        self.filter.augment(reference.theta, reference.phi, s);
        let outcome = restoration::restore(prob, s, it, cur, self.mu, &self.filter);
        if let Some(last) = outcome.infeasible_point {
            if let Some(c) = evaluate(prob, &last.y, &mut self.eval_time) {
                *it = last;
                *cur = c;
            }
        }
        entry.restoration_iterations = outcome.iterations;
        self.eval_time += outcome.eval_time_s;
        self.factor_time += outcome.factor_time_s;
        entry.kind = StepKind::Restoration;
        let next = outcome.result?;
        entry.step_norm = next
            .y
            .iter()
            .zip(&it.y)
            .fold(0.0, |a: f64, (p, q)| a.max((p - q).abs()));
        entry.alpha_primal = 1.0;
        entry.alpha_dual = 1.0;
        prob.values(&next.y)
            .map(|v| (next, v))
            .ok_or(Status::RestorationFailed)
    }

    /// Moves to `next` (values `vals`): safeguards its bound multipliers, evaluates its
    /// derivatives (after a restoration, also re-estimates `λ`) and logs the iteration.
    fn advance(
        &mut self,
        it: &mut Iterate,
        cur: &mut Current,
        (mut next, vals): (Iterate, Values),
        entry: IterationLog,
        timers0: (f64, f64),
    ) -> Option<End> {
        let (prob, s) = (self.prob, self.s);
        safeguard_multipliers(prob, &mut next, self.mu, s.kappa_sigma);
        let t = Instant::now();
        let derivs = prob.derivatives(&next.y);
        self.eval_time += t.elapsed().as_secs_f64();
        let Some((g, jv)) = derivs else {
            self.log.push(entry);
            *it = next;
            return Some(End::Status(Status::NonFinite));
        };
        *cur = Current { vals, g, jv };
        if entry.kind == StepKind::Restoration {
            let t = Instant::now();
            next.lambda = least_squares_lambda(&mut self.kkt, prob, &next, cur, s);
            self.factor_time += t.elapsed().as_secs_f64();
        }
        *it = next;
        self.log_timed(entry, timers0);
        None
    }

    /// Logs (and prints) `entry` with the time spent since the timers read `timers0`.
    fn log_timed(&mut self, mut entry: IterationLog, (eval0, factor0): (f64, f64)) {
        entry.eval_time_s = self.eval_time - eval0;
        entry.factor_time_s = self.factor_time - factor0;
        if self.s.print {
            eprintln!("{}", log_line(&entry));
        }
        self.log.push(entry);
    }

    /// The run's result: at the last acceptable iterate if the loop failed after one, else at
    /// `it`.
    fn finish(mut self, end: End, it: Iterate, cur: Current) -> Run {
        let status = match end {
            End::Hook => {
                let solution = self.solution(Status::Converged, &it, &cur);
                return Run {
                    solution,
                    it,
                    stopped: true,
                };
            }
            End::Status(status) => status,
        };
        let failed = matches!(
            status,
            Status::SearchDirectionFailed | Status::RestorationFailed | Status::NonFinite
        );
        let (it, cur, status) = match (failed, self.last_acceptable.take()) {
            (true, Some((a_it, a_cur))) => (a_it, a_cur, Status::Acceptable),
            _ => (it, cur, status),
        };
        let solution = self.solution(status, &it, &cur);
        Run {
            solution,
            it,
            stopped: false,
        }
    }

    /// The [`Solution`](super::Solution) at `it` with the log so far.
    fn solution(&mut self, status: Status, it: &Iterate, cur: &Current) -> super::Solution {
        let log = std::mem::take(&mut self.log);
        let (prob, s) = (self.prob, self.s);
        solution(
            prob,
            status,
            it,
            Some(cur),
            log,
            self.eval_time,
            self.factor_time,
            s,
        )
    }
}

/// `Σ = Z_L D_L⁻¹ + Z_U D_U⁻¹`, the bound terms of the KKT matrix's diagonal.
fn barrier_sigma(prob: &Problem, it: &Iterate) -> Vec<f64> {
    let (dl, du) = prob.distances(&it.y);
    (0..prob.ny)
        .map(|i| {
            let mut v = 0.0;
            if prob.has_lower(i) {
                v += it.zl[i] / dl[i];
            }
            if prob.has_upper(i) {
                v += it.zu[i] / du[i];
            }
            v
        })
        .collect()
}
