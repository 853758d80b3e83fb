//! The slack reformulation the interior-point method works on.
//!
//! Every row with `lo < hi` (one side may be infinite) gets a slack `s` with `lo ≤ s ≤ hi`
//! and the equality `c(x) − s = 0`; an equality row stays `c(x) − lo = 0`; a row with both
//! sides infinite is dropped (its multiplier is 0). The primal vector is `y = (x, s)` of
//! length `n_y = n + n_s`, all residuals are `r(y) = c(x) − s̃` with `s̃` the slack or `lo`,
//! and `J̃ = ∂r/∂y = [J, −I_s]`. A variable with `x_l = x_u` is fixed: it is held at the bound,
//! carries no barrier term and its Newton row is the identity.
//!
//! With the library's Lagrangian `L = f − λᵀr − z_Lᵀ(y − l) + z_Uᵀ(y − u)`, stationarity is
//! `∇f − J̃ᵀλ − z_L + z_U = 0`; for a slack it reads `λ_i = z_L − z_U`, so `λ_i ≥ 0` on an
//! active lower side as the library's convention wants.

use crate::nlp::{bounds_valid, check_pattern, check_start, read_bounds, Nlp, ProblemError};

/// Validated problem data in the slack form.
pub(super) struct Problem<'a> {
    pub nlp: &'a dyn Nlp,
    /// Original variables.
    pub n: usize,
    /// Original rows.
    pub m: usize,
    /// Original index of each kept row `r`.
    pub rows: Vec<usize>,
    /// Slack index (into `y`, so `≥ n`) of each kept row, or its equality value.
    pub target: Vec<Target>,
    /// `n_y = n + n_s`.
    pub ny: usize,
    /// Lower bounds of `y` (`−∞` where absent).
    pub lower: Vec<f64>,
    /// Upper bounds of `y`.
    pub upper: Vec<f64>,
    /// Fixed variables of `y`.
    pub fixed: Vec<bool>,
    /// Jacobian pattern of the original rows.
    pub jac: Vec<(usize, usize)>,
    /// Kept-row index of each original row.
    pub kept: Vec<Option<usize>>,
    /// Lagrangian-Hessian pattern (original, lower or mirrored triangle).
    pub hess: Vec<(usize, usize)>,
}

/// Right-hand side of a kept row.
#[derive(Clone, Copy, Debug)]
pub(super) enum Target {
    /// Inequality row with its slack at this index of `y`.
    Slack(usize),
    /// Equality row `c = value`.
    Value(f64),
}

/// Function values at one primal point.
#[derive(Clone, Debug)]
pub(super) struct Values {
    pub f: f64,
    /// Original constraint values (length `m`).
    pub c: Vec<f64>,
    /// Residuals `r = c − s̃` of the kept rows.
    pub r: Vec<f64>,
}

impl Values {
    /// `θ = ‖r‖₁`.
    pub fn theta(&self) -> f64 {
        self.r.iter().map(|v| v.abs()).sum()
    }
}

impl<'a> Problem<'a> {
    /// Checks and classifies the problem data.
    pub fn new(nlp: &'a dyn Nlp, x0: &[f64]) -> Result<Self, ProblemError> {
        let n = nlp.n();
        check_start(x0, n)?;
        if !nlp.has_exact_hessian() {
            return Err(ProblemError::NoExactHessian);
        }
        let (xl, xu, cl, cu) = read_bounds(nlp)?;
        let m = cl.len();
        let (mut lower, mut upper) = (xl, xu);
        for j in 0..n {
            if !bounds_valid(lower[j], upper[j]) {
                return Err(ProblemError::VariableBounds {
                    index: j,
                    lo: lower[j],
                    hi: upper[j],
                });
            }
        }
        let mut rows = Vec::new();
        let mut target = Vec::new();
        let mut kept = vec![None; m];
        for i in 0..m {
            let (lo, hi) = (cl[i], cu[i]);
            if !bounds_valid(lo, hi) {
                return Err(ProblemError::RowBounds { index: i, lo, hi });
            }
            if !lo.is_finite() && !hi.is_finite() {
                continue;
            }
            kept[i] = Some(rows.len());
            rows.push(i);
            if lo == hi {
                target.push(Target::Value(lo));
            } else {
                target.push(Target::Slack(lower.len()));
                lower.push(lo);
                upper.push(hi);
            }
        }
        let jac = nlp.jacobian_structure();
        check_pattern(&jac, m, n, |row, col| ProblemError::JacobianEntry {
            row,
            col,
            m,
            n,
        })?;
        let hess = nlp.hessian_structure();
        check_pattern(&hess, n, n, |row, col| ProblemError::HessianEntry {
            row,
            col,
            n,
        })?;
        let fixed = lower.iter().zip(&upper).map(|(l, u)| l == u).collect();
        Ok(Self {
            nlp,
            n,
            m,
            rows,
            target,
            ny: lower.len(),
            lower,
            upper,
            fixed,
            jac,
            kept,
            hess,
        })
    }

    /// Number of kept rows.
    pub fn mk(&self) -> usize {
        self.rows.len()
    }

    /// `y_i` has a finite lower bound that carries a barrier term.
    pub fn has_lower(&self, i: usize) -> bool {
        !self.fixed[i] && self.lower[i].is_finite()
    }

    /// `y_i` has a finite upper bound that carries a barrier term.
    pub fn has_upper(&self, i: usize) -> bool {
        !self.fixed[i] && self.upper[i].is_finite()
    }

    /// Number of barrier terms (finite bounds of non-fixed variables).
    pub fn bound_count(&self) -> usize {
        (0..self.ny)
            .map(|i| usize::from(self.has_lower(i)) + usize::from(self.has_upper(i)))
            .sum()
    }

    /// `f`, `c` and the residuals at `y`; `None` if any value is not finite.
    pub fn values(&self, y: &[f64]) -> Option<Values> {
        let x = &y[..self.n];
        let f = self.nlp.objective(x);
        let mut c = vec![0.0; self.m];
        self.nlp.constraints(x, &mut c);
        let r: Vec<f64> = self
            .rows
            .iter()
            .zip(&self.target)
            .map(|(&i, t)| match *t {
                Target::Slack(k) => c[i] - y[k],
                Target::Value(v) => c[i] - v,
            })
            .collect();
        let finite = f.is_finite() && r.iter().all(|v| v.is_finite());
        finite.then_some(Values { f, c, r })
    }

    /// `∇f` (length `n_y`, zero on the slacks) and the Jacobian values at `y`; `None` if not
    /// finite.
    pub fn derivatives(&self, y: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let x = &y[..self.n];
        let mut g = vec![0.0; self.ny];
        self.nlp.gradient(x, &mut g[..self.n]);
        let mut jv = vec![0.0; self.jac.len()];
        self.nlp.jacobian_values(x, &mut jv);
        let finite = g.iter().chain(&jv).all(|v| v.is_finite());
        finite.then_some((g, jv))
    }

    /// Lagrangian-Hessian values `∇²f − Σ λ_i ∇²c_i`; `None` if not finite.
    pub fn hessian(&self, y: &[f64], lambda: &[f64]) -> Option<Vec<f64>> {
        let weights: Vec<f64> = self.full_lambda(lambda).iter().map(|l| -l).collect();
        let mut hv = vec![0.0; self.hess.len()];
        self.nlp
            .hessian_values(&y[..self.n], 1.0, &weights, &mut hv);
        hv.iter().all(|v| v.is_finite()).then_some(hv)
    }

    /// Multipliers of the original rows (0 on dropped rows) from those of the kept rows.
    pub fn full_lambda(&self, lambda: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        for (&i, &l) in self.rows.iter().zip(lambda) {
            out[i] = l;
        }
        out
    }

    /// `J̃ᵀ λ` (length `n_y`).
    pub fn jac_transpose_times(&self, jv: &[f64], lambda: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.ny];
        for (&(i, j), v) in self.jac.iter().zip(jv) {
            if let Some(r) = self.kept[i] {
                out[j] += v * lambda[r];
            }
        }
        for (r, t) in self.target.iter().enumerate() {
            if let Target::Slack(k) = *t {
                out[k] -= lambda[r];
            }
        }
        out
    }

    /// Distances `(y − l, u − y)` to the finite bounds (0 where absent or fixed).
    pub fn distances(&self, y: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let dl = (0..self.ny)
            .map(|i| {
                if self.has_lower(i) {
                    y[i] - self.lower[i]
                } else {
                    0.0
                }
            })
            .collect();
        let du = (0..self.ny)
            .map(|i| {
                if self.has_upper(i) {
                    self.upper[i] - y[i]
                } else {
                    0.0
                }
            })
            .collect();
        (dl, du)
    }

    /// Weight of the damping term `κ_d μ (y − l)` (`+1`), `κ_d μ (u − y)` (`−1` in the
    /// gradient) for a variable with only one finite bound, 0 otherwise.
    fn damping_sign(&self, i: usize) -> f64 {
        match (self.has_lower(i), self.has_upper(i)) {
            (true, false) => 1.0,
            (false, true) => -1.0,
            _ => 0.0,
        }
    }

    /// Barrier function `φ_μ = f − μ Σ ln(y − l) − μ Σ ln(u − y) + κ_d μ Σ (one-sided
    /// distances)`; `+∞` outside the strict interior.
    pub fn barrier(&self, f: f64, y: &[f64], mu: f64, kappa_d: f64) -> f64 {
        let (dl, du) = self.distances(y);
        let mut phi = f;
        for i in 0..self.ny {
            if self.has_lower(i) {
                if dl[i] <= 0.0 {
                    return f64::INFINITY;
                }
                phi -= mu * dl[i].ln();
            }
            if self.has_upper(i) {
                if du[i] <= 0.0 {
                    return f64::INFINITY;
                }
                phi -= mu * du[i].ln();
            }
            let side = self.damping_sign(i);
            if side > 0.0 {
                phi += kappa_d * mu * dl[i];
            } else if side < 0.0 {
                phi += kappa_d * mu * du[i];
            }
        }
        phi
    }

    /// `∇φ_μ` (length `n_y`) from `∇f` (zero on slacks and fixed variables).
    pub fn barrier_gradient(&self, g: &[f64], y: &[f64], mu: f64, kappa_d: f64) -> Vec<f64> {
        let (dl, du) = self.distances(y);
        (0..self.ny)
            .map(|i| {
                if self.fixed[i] {
                    return 0.0;
                }
                let mut v = g[i] + kappa_d * mu * self.damping_sign(i);
                if self.has_lower(i) {
                    v -= mu / dl[i];
                }
                if self.has_upper(i) {
                    v += mu / du[i];
                }
                v
            })
            .collect()
    }

    /// Max-norm violation of the original rows `lo ≤ c ≤ hi` at the original values `c`.
    pub fn row_violation(&self, c: &[f64]) -> f64 {
        let mut v: f64 = 0.0;
        for (&i, t) in self.rows.iter().zip(&self.target) {
            let (lo, hi) = match *t {
                Target::Value(b) => (b, b),
                Target::Slack(k) => (self.lower[k], self.upper[k]),
            };
            v = v.max(lo - c[i]).max(c[i] - hi);
        }
        v
    }

    /// `y` pushed into its bounds as IPOPT does: a finite bound `b` moves `y` to at least
    /// `κ₁ max(1, |b|)` from it, capped at `κ₂ (u − l)` for two-sided bounds; fixed
    /// variables are set to their value.
    pub fn push_inside(&self, mut y: Vec<f64>, kappa1: f64, kappa2: f64) -> Vec<f64> {
        for (i, v) in y.iter_mut().enumerate() {
            let (l, u) = (self.lower[i], self.upper[i]);
            if self.fixed[i] {
                *v = l;
                continue;
            }
            let pl = if l.is_finite() {
                let p = kappa1 * l.abs().max(1.0);
                if u.is_finite() {
                    p.min(kappa2 * (u - l))
                } else {
                    p
                }
            } else {
                0.0
            };
            let pu = if u.is_finite() {
                let p = kappa1 * u.abs().max(1.0);
                if l.is_finite() {
                    p.min(kappa2 * (u - l))
                } else {
                    p
                }
            } else {
                0.0
            };
            if l.is_finite() {
                *v = v.max(l + pl);
            }
            if u.is_finite() {
                *v = v.min(u - pu);
            }
        }
        y
    }
}

/// `max |v_i|`.
pub(super) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}

/// `Σ |v_i|`.
pub(super) fn norm_1(v: &[f64]) -> f64 {
    v.iter().map(|a| a.abs()).sum()
}
