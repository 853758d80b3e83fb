//! A primal–dual interior-point method for [`Nlp`]s: the algorithm of A. Wächter and
//! L. T. Biegler, *On the implementation of an interior-point filter line-search algorithm for
//! large-scale nonlinear programming*, Math. Program. 106 (2006) 25–57 (IPOPT), implemented
//! from the paper.
//!
//! * **Reformulation** (`ipm/problem.rs`): inequality rows get slacks, `c(x) − s = 0` with
//!   `lo ≤ s ≤ hi`; a log barrier on every finite bound of `x` and `s`, with primal–dual bound
//!   multipliers `z_L, z_U > 0`. Bounds are never relaxed. Fixed variables (`x_l = x_u`) are
//!   held at their value.
//! * **Barrier parameter** (`ipm/barrier.rs`): monotone Fiacco–McCormick (default) or adaptive
//!   Mehrotra probing ([`MuStrategy`]).
//! * **Step** (`ipm/kkt.rs`, `ipm/direction.rs`): one sparse `LDLᵀ` (QDLDL, ordering once per
//!   solve) of `[[W + Σ + δ_w I, J̃ᵀ], [J̃, −δ_c I]]` with the slacks kept in the system, and the
//!   paper's inertia correction. Fraction to the boundary `τ = max(τ_min, 1 − μ)` separately
//!   for the primal and the bound-multiplier steps; `λ` takes the primal step length. After
//!   each step the bound multipliers are projected into `[μ/(κ_Σ d), κ_Σ μ/d]` (eq. 16).
//! * **Globalisation** (`ipm/filter.rs`): the filter line search on `(θ, φ_μ)` with
//!   `θ = ‖c(x) − s̃‖₁`, the switching condition, Armijo on the barrier function, up to
//!   `max_soc` second-order corrections on the first trial step, and the restoration phase
//!   (`ipm/restoration.rs`: the paper's ℓ1 restoration NLP solved by this same method) when
//!   the step falls below `α_min`. A step with `max |Δy_i|/(1 + |y_i|) < 10 ε` is taken
//!   without line search (a "tiny step", which `α_min = 0` at `θ = 0` would otherwise loop on).
//! * **Initial point**: `x₀` and the slacks at `c(x₀)` pushed into their bounds by
//!   `κ₁ max(1, |b|)` (`bound_push`), capped at `κ₂ (u − l)` (`bound_frac`) for two-sided
//!   bounds; `z = bound_mult_init`; `λ` the least-squares estimate from `[[I, J̃ᵀ], [J̃, 0]]`,
//!   discarded (set to 0) if its max-norm exceeds `constr_mult_init_max`.
//!
//! **Termination** (IPOPT's scaled test): with `s_max = 100`,
//! `s_d = max(s_max, (‖λ‖₁ + ‖z‖₁)/(m + n_b))/s_max`, `s_c = max(s_max, ‖z‖₁/n_b)/s_max`
//! (`n_b` the number of finite bounds, `z` all of `z_L, z_U`),
//!
//! ```text
//!     E_0 = max( ‖∇f − J̃ᵀλ − z_L + z_U‖∞ / s_d,  ‖c(x) − s̃‖∞,  ‖Z D e‖∞ / s_c )
//! ```
//!
//! (`D` the distances to the bounds); converged when `E_0 ≤ tol` and the unscaled primal
//! residual, dual residual and complementarity are below `constr_viol_tol`, `dual_inf_tol` and
//! `compl_inf_tol`, and (our addition, not IPOPT's) the multipliers are bounded,
//! `max(‖λ‖∞, ‖z‖∞) ≤ multiplier_max · max(1, ‖∇f‖∞)`: dividing by `s_d` alone certifies limits
//! where the multipliers diverge and no KKT point exists (HS13 ends with `λ ≈ 7e13` and all
//! scaled residuals below 1e-8). [`Status::Acceptable`] when the looser `acceptable_*` levels
//! (with the same bound on the multipliers) hold for `acceptable_iter` consecutive iterates, or (as IPOPT does) when the search
//! direction, the restoration phase or an evaluation fails after some iterate met them: the
//! last such iterate is returned. The barrier problem's error `E_μ` is the same with
//! `Z D e − μ e`.
//!
//! Sign conventions: as the library's, `L = f − λᵀc − zᵀx`; the returned `λ_i ≥ 0` on an active
//! lower side, `≤ 0` on an upper side, and `z = z_L − z_U`.

mod barrier;
mod direction;
mod filter;
mod iteration;
mod kkt;
mod problem;
mod restoration;
mod settings;
mod termination;
#[cfg(test)]
mod tests;

pub use settings::{
    log_header, log_line, IterationLog, MuStrategy, Settings, Solution, Status, StepKind,
};

use std::time::Instant;

use crate::error::Error;
use crate::nlp::Nlp;
use crate::observe::{Observer, Quiet};
use direction::Direction;
use filter::{Acceptance, Filter, Reference};
use iteration::run;
use kkt::Kkt;
use problem::{norm_inf, Problem, Values};
use termination::Measures;

/// A primal–dual iterate of the slack form: `y = (x, s)`, the kept rows' `λ` and the bound
/// multipliers (0 where the bound is absent).
#[derive(Clone, Debug)]
struct Iterate {
    y: Vec<f64>,
    lambda: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
}

/// Solves `nlp` from `x0`; never panics on a solver failure (the status says what happened and
/// the last iterate is returned with the log).
pub fn solve<P: Nlp + ?Sized>(nlp: &P, x0: &[f64], settings: &Settings) -> Solution {
    solve_observed(nlp, x0, settings, &mut Quiet)
}

/// [`solve`], telling `observer` of every iterate (iteration 0 the start point, as in the log;
/// `x` the NLP variables, `residual` the logged constraint violation). The restoration
/// phase's inner iterates are not observed.
pub fn solve_observed<P: Nlp + ?Sized>(
    nlp: &P,
    x0: &[f64],
    settings: &Settings,
    observer: &mut dyn Observer,
) -> Solution {
    let wall = Instant::now();
    // `&P` is a sized `Nlp` (the blanket impl in `crate::nlp`), so it becomes a `&dyn Nlp`
    // even for an unsized `P`: the solver core works on trait objects (the restoration phase
    // wraps the problem once more).
    let wrapped = nlp;
    let prob = settings
        .validate()
        .map_err(Error::from)
        .and_then(|()| Problem::new(&wrapped, x0).map_err(Error::from));
    let mut sol = match prob {
        Err(why) => invalid_input(x0, nlp, why.to_string()),
        Ok(prob) => {
            let opts = Options {
                mu_init: settings.mu_init,
                start: Start::Cold,
                stop: None,
                restoration: settings.restoration,
                observer,
            };
            run(&prob, x0, settings, opts).solution
        }
    };
    sol.wall_time_s = wall.elapsed().as_secs_f64();
    if settings.print {
        eprintln!("ipm: {} after {} iterations", sol.status, sol.iterations);
    }
    sol
}

fn invalid_input<P: Nlp + ?Sized>(x0: &[f64], nlp: &P, why: String) -> Solution {
    let m = nlp.constraint_bounds().0.len();
    Solution {
        status: Status::InvalidInput(why),
        x: x0.to_vec(),
        lambda: vec![0.0; m],
        z: vec![0.0; x0.len()],
        objective: f64::NAN,
        constraint_violation: f64::NAN,
        stationarity: f64::NAN,
        stationarity_abs: f64::NAN,
        stationarity_ipopt: f64::NAN,
        complementarity: f64::NAN,
        iterations: 0,
        log: Vec::new(),
        eval_time_s: 0.0,
        factor_time_s: 0.0,
        wall_time_s: 0.0,
    }
}

/// How [`run`] starts.
enum Start {
    /// From `x₀` as the module documentation describes.
    Cold,
    /// From a given `y` (not pushed) and bound multipliers (the restoration phase).
    Warm {
        y: Vec<f64>,
        zl: Vec<f64>,
        zu: Vec<f64>,
    },
}

/// The restoration phase's stop test on an inner iterate `y`.
type StopHook<'h> = &'h mut dyn FnMut(&[f64]) -> bool;

/// Options of one [`run`] beyond the settings.
struct Options<'h> {
    mu_init: f64,
    start: Start,
    /// Checked at every iterate after the first: stop (successfully) when it returns `true`.
    stop: Option<StopHook<'h>>,
    /// Whether a failed line search may enter the restoration phase.
    restoration: bool,
    /// Told of every iterate.
    observer: &'h mut dyn Observer,
}

/// Result of [`run`]: the solution in the original problem's terms, the final iterate, and
/// whether the stop hook ended the run.
struct Run {
    solution: Solution,
    it: Iterate,
    stopped: bool,
}

/// Function and derivative values at the current iterate.
#[derive(Clone)]
struct Current {
    vals: Values,
    g: Vec<f64>,
    jv: Vec<f64>,
}

/// Evaluates values and first derivatives at `y`, timing them.
fn evaluate(prob: &Problem, y: &[f64], time: &mut f64) -> Option<Current> {
    let t = Instant::now();
    let out = prob
        .values(y)
        .and_then(|vals| prob.derivatives(y).map(|(g, jv)| Current { vals, g, jv }));
    *time += t.elapsed().as_secs_f64();
    out
}

/// The least-squares multipliers `argmin ‖∇f − J̃ᵀλ − z_L + z_U‖₂` (0 if larger than
/// `constr_mult_init_max` or if the system cannot be solved).
fn least_squares_lambda(
    kkt: &mut Kkt,
    prob: &Problem,
    it: &Iterate,
    cur: &Current,
    s: &Settings,
) -> Vec<f64> {
    let mk = prob.mk();
    if mk == 0 {
        return Vec::new();
    }
    kkt.set_values(None, &cur.jv, &vec![1.0; prob.ny]);
    if !kkt.factor_least_squares() {
        return vec![0.0; mk];
    }
    let mut rhs: Vec<f64> = (0..prob.ny)
        .map(|i| {
            if prob.fixed[i] {
                0.0
            } else {
                -(cur.g[i] - it.zl[i] + it.zu[i])
            }
        })
        .chain(std::iter::repeat_n(0.0, mk))
        .collect();
    if !kkt.solve(&mut rhs) {
        return vec![0.0; mk];
    }
    let lambda: Vec<f64> = rhs[prob.ny..].iter().map(|v| -v).collect();
    if norm_inf(&lambda) > s.constr_mult_init_max {
        vec![0.0; mk]
    } else {
        lambda
    }
}

/// Projects the bound multipliers into `[μ/(κ_Σ d), κ_Σ μ/d]` (the paper's eq. 16).
fn safeguard_multipliers(prob: &Problem, it: &mut Iterate, mu: f64, kappa: f64) {
    let (dl, du) = prob.distances(&it.y);
    for i in 0..prob.ny {
        if prob.has_lower(i) {
            it.zl[i] = it.zl[i].min(kappa * mu / dl[i]).max(mu / (kappa * dl[i]));
        }
        if prob.has_upper(i) {
            it.zu[i] = it.zu[i].min(kappa * mu / du[i]).max(mu / (kappa * du[i]));
        }
    }
}

/// An accepted trial point.
struct Trial {
    y: Vec<f64>,
    vals: Values,
    alpha: f64,
    dir: Direction,
    kind: StepKind,
    acceptance: Option<Acceptance>,
}

/// The backtracking filter line search from `it` along `dir` (the paper's A-5 with the
/// second-order correction A-5.5–A-5.10); `None` when `α` falls below `α_min` (restoration).
fn line_search(
    prob: &Problem,
    s: &Settings,
    (kkt, filter): (&mut Kkt, &mut Filter),
    (it, cur, grad_phi, dir): (&Iterate, &Current, &[f64], Direction),
    (mu, tau, reference): (f64, f64, &Reference),
    (entry, eval_time, factor_time): (&mut IterationLog, &mut f64, &mut f64),
) -> Option<Trial> {
    let alpha_max = direction::primal_step(prob, &it.y, &dir.dy, tau);
    let alpha_min = reference.alpha_min(s);
    let step = |d: &[f64], alpha: f64| -> Vec<f64> {
        it.y.iter().zip(d).map(|(y, d)| y + alpha * d).collect()
    };
    let trial_values = |y: &[f64], trials: &mut usize, eval_time: &mut f64| {
        *trials += 1;
        let t = Instant::now();
        let v = prob.values(y);
        *eval_time += t.elapsed().as_secs_f64();
        v.map(|v| {
            let theta = v.theta();
            let phi = prob.barrier(v.f, y, mu, s.kappa_d);
            (v, theta, phi)
        })
    };
    let tiny =
        it.y.iter()
            .zip(&dir.dy)
            .all(|(y, d)| d.abs() / (1.0 + y.abs()) < 10.0 * f64::EPSILON);
    let mut trials = 0;
    let mut alpha = alpha_max;
    let result = loop {
        if !tiny && alpha < alpha_min {
            break None;
        }
        let y = step(&dir.dy, alpha);
        let values = trial_values(&y, &mut trials, eval_time);
        if let Some((vals, theta, phi)) = values {
            let acceptance = reference.accept(filter, theta, phi, alpha, s);
            if acceptance.is_some() || tiny {
                break Some(Trial {
                    y,
                    vals,
                    alpha,
                    dir,
                    kind: StepKind::Normal,
                    acceptance,
                });
            }
            if trials == 1 && theta >= reference.theta && s.max_soc > 0 {
                let soc = second_order_correction(
                    prob,
                    s,
                    kkt,
                    filter,
                    (it, cur, grad_phi),
                    (mu, tau, reference, alpha),
                    (&vals, theta),
                    (&mut trials, eval_time, factor_time),
                );
                if soc.is_some() {
                    break soc;
                }
            }
        }
        alpha *= 0.5;
    };
    entry.line_search_trials = trials;
    result
}

/// Up to `max_soc` second-order corrections after the first trial step `alpha` was
/// rejected with values `first` and infeasibility `theta_first`.
#[allow(clippy::too_many_arguments)]
fn second_order_correction(
    prob: &Problem,
    s: &Settings,
    kkt: &mut Kkt,
    filter: &Filter,
    (it, cur, grad_phi): (&Iterate, &Current, &[f64]),
    (mu, tau, reference, alpha): (f64, f64, &Reference, f64),
    (first, theta_first): (&Values, f64),
    (trials, eval_time, factor_time): (&mut usize, &mut f64, &mut f64),
) -> Option<Trial> {
    let mut c_soc: Vec<f64> = cur
        .vals
        .r
        .iter()
        .zip(&first.r)
        .map(|(a, b)| alpha * a + b)
        .collect();
    let mut theta_old = theta_first;
    for _ in 0..s.max_soc {
        let t = Instant::now();
        let d = direction::solve(kkt, prob, it, (grad_phi, &cur.jv), &c_soc, mu);
        *factor_time += t.elapsed().as_secs_f64();
        let d = d?;
        let alpha_soc = direction::primal_step(prob, &it.y, &d.dy, tau);
        let y: Vec<f64> =
            it.y.iter()
                .zip(&d.dy)
                .map(|(y, d)| y + alpha_soc * d)
                .collect();
        *trials += 1;
        let t = Instant::now();
        let vals = prob.values(&y);
        *eval_time += t.elapsed().as_secs_f64();
        let vals = vals?;
        let theta = vals.theta();
        let phi = prob.barrier(vals.f, &y, mu, s.kappa_d);
        if let Some(acceptance) = reference.accept(filter, theta, phi, alpha, s) {
            return Some(Trial {
                y,
                vals,
                alpha: alpha_soc,
                dir: d,
                kind: StepKind::SecondOrderCorrection,
                acceptance: Some(acceptance),
            });
        }
        if theta > s.kappa_soc * theta_old {
            return None;
        }
        theta_old = theta;
        for (c, r) in c_soc.iter_mut().zip(&vals.r) {
            *c = alpha_soc * *c + r;
        }
    }
    None
}

/// The [`Solution`] in the original problem's terms at `it`.
#[allow(clippy::too_many_arguments)]
fn solution(
    prob: &Problem,
    status: Status,
    it: &Iterate,
    cur: Option<&Current>,
    log: Vec<IterationLog>,
    eval_time_s: f64,
    factor_time_s: f64,
    s: &Settings,
) -> Solution {
    let n = prob.n;
    let x = it.y[..n].to_vec();
    let lambda = prob.full_lambda(&it.lambda);
    let mut z: Vec<f64> = (0..n).map(|j| it.zl[j] - it.zu[j]).collect();
    let (objective, violation, stat, grad_norm, m0) = match cur {
        Some(cur) => {
            let jtl = prob.jac_transpose_times(&cur.jv, &it.lambda);
            for j in 0..n {
                if prob.fixed[j] {
                    z[j] = cur.g[j] - jtl[j];
                }
            }
            let stat = (0..n).fold(0.0f64, |a, j| a.max((cur.g[j] - jtl[j] - z[j]).abs()));
            let m0 = Measures::new(prob, it, &cur.g, &cur.jv, &cur.vals.r, 0.0, s.s_max);
            (
                cur.vals.f,
                prob.row_violation(&cur.vals.c),
                stat,
                norm_inf(&cur.g[..n]),
                Some(m0),
            )
        }
        None => (f64::NAN, f64::NAN, f64::NAN, f64::NAN, None),
    };
    Solution {
        status,
        x,
        lambda,
        z,
        objective,
        constraint_violation: violation,
        stationarity: stat / grad_norm.max(1.0),
        stationarity_abs: stat,
        stationarity_ipopt: m0.map_or(f64::NAN, |m| stat / m.s_d),
        complementarity: m0.map_or(f64::NAN, |m| m.compl),
        iterations: log.len().saturating_sub(1),
        log,
        eval_time_s,
        factor_time_s,
        wall_time_s: 0.0,
    }
}
