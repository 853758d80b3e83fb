//! Optimality measures and the termination tests (see the [module documentation](super)).

use super::problem::{norm_1, norm_inf, Problem};
use super::settings::Settings;
use super::Iterate;

/// Unscaled residuals of the barrier problem at one iterate and the scaling factors.
#[derive(Clone, Copy, Debug)]
pub(super) struct Measures {
    /// `‖c(x) − s̃‖∞`.
    pub primal: f64,
    /// `‖∇f − J̃ᵀλ − z_L + z_U‖∞` over the free (non-fixed) entries of `y`.
    pub dual: f64,
    /// `max |z_L (y − l) − μ|, |z_U (u − y) − μ|`.
    pub compl: f64,
    /// `s_d = max(s_max, (‖λ‖₁ + ‖z‖₁)/(m + n_b))/s_max`.
    pub s_d: f64,
    /// `s_c = max(s_max, ‖z‖₁/n_b)/s_max`.
    pub s_c: f64,
    /// `max(‖λ‖∞, ‖z‖∞) / max(1, ‖∇f‖∞)`.
    pub multiplier_ratio: f64,
}

impl Measures {
    /// Measures at `it` for barrier parameter `mu` (`0` for the optimality error `E_0`),
    /// with gradient `g` (length `n_y`), Jacobian values `jv` and residuals `r`.
    pub fn new(
        prob: &Problem,
        it: &Iterate,
        g: &[f64],
        jv: &[f64],
        r: &[f64],
        mu: f64,
        s_max: f64,
    ) -> Self {
        let jtl = prob.jac_transpose_times(jv, &it.lambda);
        let (dl, du) = prob.distances(&it.y);
        let mut dual: f64 = 0.0;
        let mut compl: f64 = 0.0;
        for i in 0..prob.ny {
            if prob.fixed[i] {
                continue;
            }
            dual = dual.max((g[i] - jtl[i] - it.zl[i] + it.zu[i]).abs());
            if prob.has_lower(i) {
                compl = compl.max((it.zl[i] * dl[i] - mu).abs());
            }
            if prob.has_upper(i) {
                compl = compl.max((it.zu[i] * du[i] - mu).abs());
            }
        }
        let nb = prob.bound_count();
        let z1 = norm_1(&it.zl) + norm_1(&it.zu);
        let s_d = (norm_1(&it.lambda) + z1) / ((prob.mk() + nb).max(1) as f64);
        let s_c = z1 / (nb.max(1) as f64);
        let multipliers = norm_inf(&it.lambda)
            .max(norm_inf(&it.zl))
            .max(norm_inf(&it.zu));
        Self {
            multiplier_ratio: multipliers / norm_inf(g).max(1.0),
            primal: norm_inf(r),
            dual,
            compl,
            s_d: s_d.max(s_max) / s_max,
            s_c: s_c.max(s_max) / s_max,
        }
    }

    /// The scaled error `E_μ = max(dual/s_d, primal, compl/s_c)`.
    pub fn error(&self) -> f64 {
        (self.dual / self.s_d)
            .max(self.primal)
            .max(self.compl / self.s_c)
    }

    /// The convergence test (measures taken at `μ = 0`), with bounded multipliers.
    pub fn converged(&self, s: &Settings) -> bool {
        self.error() <= s.tol
            && self.multiplier_ratio <= s.multiplier_max
            && self.primal <= s.constr_viol_tol
            && self.dual <= s.dual_inf_tol
            && self.compl <= s.compl_inf_tol
    }

    /// The acceptable level (measures taken at `μ = 0`), also with bounded multipliers: a
    /// limit without a KKT point is never reported as any kind of convergence.
    pub fn acceptable(&self, s: &Settings) -> bool {
        self.error() <= s.acceptable_tol
            && self.multiplier_ratio <= s.multiplier_max
            && self.primal <= s.acceptable_constr_viol_tol
            && self.dual <= s.acceptable_dual_inf_tol
            && self.compl <= s.acceptable_compl_inf_tol
    }
}
