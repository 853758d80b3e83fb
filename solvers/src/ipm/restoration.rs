//! The feasibility restoration phase: the paper's ℓ1 restoration NLP (Section 3.3), solved by
//! this same interior-point method.
//!
//! From the iterate `x_R` (with slacks `s_R`) where the line search failed, with `μ` the
//! current barrier parameter,
//!
//! ```text
//!     min  ρ Σ (p_i + n_i) + ζ/2 ‖D_R (x − x_R)‖²
//!     s.t. lo ≤ c(x) − p + n ≤ hi,   x_l ≤ x ≤ x_u,   p, n ≥ 0,
//! ```
//!
//! with `ρ = resto_penalty`, `ζ = √μ`, `D_R = diag(min(1, 1/|x_R,i|))`. The inner solve starts
//! at `x_R`, the outer slacks (which the inner slack form reuses row by row), the closed-form
//! `p, n` of the paper's eq. (33) for the residuals `r = c(x_R) − s_R` with
//! `μ_R = max(μ, ‖r‖∞)`, bound multipliers `min(ρ, z)` for `x` and the slacks and `μ_R/p`,
//! `μ_R/n` for `p, n`. It stops as soon as its iterate, read as an outer one, has
//! `θ ≤ κ_resto θ(x_R)` and is acceptable to the outer filter (already augmented with the
//! current iterate). If instead the inner problem converges with a residual above
//! `constr_viol_tol`, the point is a stationary point of the infeasibility: the problem is
//! locally infeasible. The inner run never enters a restoration phase of its own.

use super::filter::Filter;
use super::problem::{norm_inf, Problem};
use super::settings::{Settings, Status};
use super::{run, Current, Iterate, Options, Start};
use crate::nlp::Nlp;
use crate::observe::Quiet;

/// Result of [`restore`].
pub(super) struct Outcome {
    /// The new outer iterate (with `λ = 0`, to be re-estimated) or the failure status.
    pub result: Result<Iterate, Status>,
    /// The stationary point of the infeasibility when the result is [`Status::Infeasible`].
    pub infeasible_point: Option<Iterate>,
    /// Inner iterations.
    pub iterations: usize,
    /// Evaluation time of the inner solve, in seconds.
    pub eval_time_s: f64,
    /// Factorisation time of the inner solve, in seconds.
    pub factor_time_s: f64,
}

/// The restoration NLP over `(x, p, n)` (see the module documentation).
struct RestorationNlp<'a> {
    orig: &'a dyn Nlp,
    n: usize,
    m: usize,
    x_ref: Vec<f64>,
    /// `D_R²`.
    d2: Vec<f64>,
    zeta: f64,
    rho: f64,
}

impl Nlp for RestorationNlp<'_> {
    fn n(&self) -> usize {
        self.n + 2 * self.m
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut lo, mut hi) = self.orig.bounds();
        lo.resize(self.n + 2 * self.m, 0.0);
        hi.resize(self.n + 2 * self.m, f64::INFINITY);
        (lo, hi)
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.orig.constraint_bounds()
    }
    fn objective(&self, v: &[f64]) -> f64 {
        let prox: f64 = (0..self.n)
            .map(|j| self.d2[j] * (v[j] - self.x_ref[j]).powi(2))
            .sum();
        self.rho * v[self.n..].iter().sum::<f64>() + 0.5 * self.zeta * prox
    }
    fn gradient(&self, v: &[f64], g: &mut [f64]) {
        for j in 0..self.n {
            g[j] = self.zeta * self.d2[j] * (v[j] - self.x_ref[j]);
        }
        g[self.n..].fill(self.rho);
    }
    fn constraints(&self, v: &[f64], c: &mut [f64]) {
        self.orig.constraints(&v[..self.n], c);
        for i in 0..self.m {
            c[i] += v[self.n + self.m + i] - v[self.n + i];
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = self.orig.jacobian_structure();
        s.extend((0..self.m).map(|i| (i, self.n + i)));
        s.extend((0..self.m).map(|i| (i, self.n + self.m + i)));
        s
    }
    fn jacobian_values(&self, v: &[f64], vals: &mut [f64]) {
        let k = vals.len() - 2 * self.m;
        self.orig.jacobian_values(&v[..self.n], &mut vals[..k]);
        vals[k..k + self.m].fill(-1.0);
        vals[k + self.m..].fill(1.0);
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = self.orig.hessian_structure();
        s.extend((0..self.n).map(|j| (j, j)));
        s
    }
    fn hessian_values(&self, v: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]) {
        let k = vals.len() - self.n;
        self.orig
            .hessian_values(&v[..self.n], 0.0, weights, &mut vals[..k]);
        for j in 0..self.n {
            vals[k + j] = obj_factor * self.zeta * self.d2[j];
        }
    }
}

/// Runs the restoration phase from `it` (see the module documentation).
pub(super) fn restore(
    prob: &Problem,
    s: &Settings,
    it: &Iterate,
    cur: &Current,
    mu: f64,
    filter: &Filter,
) -> Outcome {
    let (n, m) = (prob.n, prob.m);
    let fail = |result| Outcome {
        result,
        infeasible_point: None,
        iterations: 0,
        eval_time_s: 0.0,
        factor_time_s: 0.0,
    };
    let rho = s.resto_penalty;
    let theta_r = cur.vals.theta();
    let mu_r = mu.max(norm_inf(&cur.vals.r));
    let mut residual = vec![0.0; m];
    for (&i, &r) in prob.rows.iter().zip(&cur.vals.r) {
        residual[i] = r;
    }
    // Eq. (33): the minimiser of ρ(p + n) − μ_R ln p − μ_R ln n subject to p − n = r.
    let nn: Vec<f64> = residual
        .iter()
        .map(|&c| {
            let a = (mu_r - rho * c) / (2.0 * rho);
            a + (a * a + mu_r * c / (2.0 * rho)).sqrt()
        })
        .collect();
    let pp: Vec<f64> = residual.iter().zip(&nn).map(|(c, n)| c + n).collect();
    let x_ref = it.y[..n].to_vec();
    let rnlp = RestorationNlp {
        orig: prob.nlp,
        n,
        m,
        d2: x_ref
            .iter()
            .map(|x| (1.0 / x.abs()).min(1.0).powi(2))
            .collect(),
        x_ref,
        zeta: mu.sqrt(),
        rho,
    };
    let mut y: Vec<f64> = it.y[..n].to_vec();
    y.extend(&pp);
    y.extend(&nn);
    y.extend(&it.y[n..]);
    let inner = match Problem::new(&rnlp, &y[..n + 2 * m]) {
        Ok(p) => p,
        Err(_) => return fail(Err(Status::RestorationFailed)),
    };
    let outer_z = |z: &[f64], j: usize| z[j].min(rho);
    let mut zl = vec![0.0; inner.ny];
    let mut zu = vec![0.0; inner.ny];
    for j in 0..inner.ny {
        let outer = if j < n {
            Some(j)
        } else if j >= n + 2 * m {
            Some(j - 2 * m)
        } else {
            None
        };
        if inner.has_lower(j) {
            zl[j] = outer.map_or(mu_r / y[j], |o| outer_z(&it.zl, o));
        }
        if inner.has_upper(j) {
            zu[j] = outer.map_or(0.0, |o| outer_z(&it.zu, o));
        }
    }
    let to_outer = |yi: &[f64]| {
        let mut y = yi[..n].to_vec();
        y.extend(&yi[n + 2 * m..]);
        y
    };
    let kappa = s.resto_infeasibility_reduction;
    let mut hook = |yi: &[f64]| {
        let y = to_outer(yi);
        prob.values(&y).is_some_and(|v| {
            let theta = v.theta();
            theta <= kappa * theta_r
                && filter.acceptable(theta, prob.barrier(v.f, &y, mu, s.kappa_d))
        })
    };
    let opts = Options {
        mu_init: mu_r,
        start: Start::Warm { y, zl, zu },
        stop: Some(&mut hook),
        restoration: false,
        observer: &mut Quiet,
    };
    let out = run(&inner, &[], s, opts);
    let sol = &out.solution;
    let outer = |yi: &[f64]| Iterate {
        y: to_outer(yi),
        lambda: vec![0.0; prob.mk()],
        zl: to_outer(&out.it.zl),
        zu: to_outer(&out.it.zu),
    };
    let mut infeasible_point = None;
    let result = if out.stopped {
        Ok(outer(&out.it.y))
    } else if matches!(sol.status, Status::Converged | Status::Acceptable) {
        let y = to_outer(&out.it.y);
        match prob.values(&y) {
            Some(v) if norm_inf(&v.r) > s.constr_viol_tol => {
                infeasible_point = Some(outer(&out.it.y));
                Err(Status::Infeasible)
            }
            Some(_) => Ok(outer(&out.it.y)),
            None => Err(Status::RestorationFailed),
        }
    } else {
        Err(Status::RestorationFailed)
    };
    Outcome {
        result,
        infeasible_point,
        iterations: sol.iterations,
        eval_time_s: sol.eval_time_s,
        factor_time_s: sol.factor_time_s,
    }
}
