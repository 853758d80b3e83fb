//! KKT measures and the convergence test.
//!
//! With `L = f − λᵀc − zᵀx`, a KKT point has zero violation, `∇f − Jᵀλ − z = 0`, multipliers of
//! the right sign and complementary slackness. The measures:
//!
//! * **violation**: max-norm of the constraint-row violation (bounds hold by construction);
//! * **stationarity** (the test): `‖∇f − Jᵀλ − z‖∞ / max(1, ‖∇f‖∞)`. Unlike IPOPT it is *not*
//!   divided by a multiplier scale `s_d = max(s_max, (‖λ‖₁ + ‖z‖₁)/(m + n))/s_max`: under
//!   degenerate constraints the multipliers of a sequence converging to a non-KKT point grow
//!   without bound (HS 13), and dividing by them would certify such a point. The stabilised QP
//!   keeps multiplier estimates bounded where bounded multipliers exist, so the unscaled test is
//!   attainable there. IPOPT's scaled value is reported beside it ([`Kkt::stationarity_ipopt`]).
//! * **complementarity**: `max_i |λ_i|·|c_i − side_i|` over inequality rows and likewise for the
//!   bounds, where `side_i` is the bound the multiplier's sign attaches it to; a multiplier of the
//!   wrong sign for a one-sided row has no finite side and counts with its full magnitude, so
//!   dual infeasibility shows up here too.

use super::problem::{nan_to_inf, norm_inf, Problem, RowType};
use super::settings::Settings;

/// KKT measures at one primal–dual point.
#[derive(Clone, Copy, Debug)]
pub(super) struct Kkt {
    /// Max-norm violation.
    pub violation: f64,
    /// ℓ1 violation.
    pub violation_l1: f64,
    /// Relative stationarity (the test).
    pub stationarity: f64,
    /// `‖∇f − Jᵀλ − z‖∞`.
    pub stationarity_abs: f64,
    /// IPOPT's multiplier-scaled stationarity.
    pub stationarity_ipopt: f64,
    /// Complementarity including dual infeasibility.
    pub complementarity: f64,
}

impl Kkt {
    /// Measures the KKT conditions at `x` with multipliers `(λ, z)`.
    #[allow(clippy::too_many_arguments)]
    pub fn measure(
        prob: &Problem,
        x: &[f64],
        g: &[f64],
        jv: &[f64],
        c: &[f64],
        lambda: &[f64],
        z: &[f64],
    ) -> Self {
        let (violation_l1, violation) = prob.violation(c);
        let jtl = prob.jac_transpose_times(jv, lambda);
        let mut stat: f64 = 0.0;
        for j in 0..prob.n {
            stat = stat.max((g[j] - jtl[j] - z[j]).abs());
        }
        let stat = nan_to_inf(stat);
        let l1: f64 = lambda.iter().chain(z).map(|v| v.abs()).sum();
        let s_max = 100.0;
        let s_d = (l1 / ((prob.m + prob.n).max(1) as f64)).max(s_max) / s_max;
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
        for i in 0..prob.m {
            if prob.row_type[i].is_inequality() {
                comp = comp.max(comp_term(lambda[i], c[i], prob.cl[i], prob.cu[i]));
            } else if prob.row_type[i] == RowType::Free {
                comp = comp.max(lambda[i].abs());
            }
        }
        for j in 0..prob.n {
            if !prob.is_fixed(j) {
                comp = comp.max(comp_term(z[j], x[j], prob.xl[j], prob.xu[j]));
            }
        }
        Self {
            violation,
            violation_l1,
            stationarity: stat / norm_inf(g).max(1.0),
            stationarity_abs: stat,
            stationarity_ipopt: stat / s_d,
            complementarity: nan_to_inf(comp),
        }
    }

    /// The KKT residual `max(violation, ‖∇L‖∞, complementarity)` that drives the
    /// stabilisation and the local phase.
    pub fn residual(&self) -> f64 {
        self.violation
            .max(self.stationarity_abs)
            .max(self.complementarity)
    }

    /// All three tolerances met.
    pub fn converged(&self, settings: &Settings) -> bool {
        self.violation <= settings.tol_constraint
            && self.stationarity <= settings.tol_stationarity
            && self.complementarity <= settings.tol_complementarity
    }
}
