//! Barrier-parameter strategies.
//!
//! * **Monotone** (Fiacco–McCormick, the paper's A-3): `μ` is kept until the barrier
//!   problem is solved to `E_μ ≤ κ_ε μ`, then `μ ← max(tol/10, min(κ_μ μ, μ^θ_μ))`
//!   (repeatedly, within one iteration, while the test still holds), and the filter is reset.
//! * **Adaptive** (Mehrotra probing, Nocedal, Wächter & Waltz, *Adaptive barrier update
//!   strategies for nonlinear interior methods*, SIAM J. Optim. 19 (2009)): in *free mode*
//!   each iteration solves the KKT system once more with `μ = 0` (same factorisation), takes
//!   the largest steps `α_aff^p`, `α_aff^d` to the boundary (`τ = 1`), and sets
//!   `μ = σ μ̄` with `μ̄ = (zᵀd)/n_b` the average complementarity, `σ = (μ_aff/μ̄)³` and
//!   `μ_aff` the average complementarity after the affine step; `μ` is kept in
//!   `[tol/10, mu_max_fact · μ̄₀]`. Globalisation by the KKT error: a free-mode iterate must
//!   have `E_0 ≤ 0.9999 · max` of the last four reference values; if not, the solver switches
//!   to *fixed mode* (the monotone rule from `μ = 0.8 μ̄`) and returns to free mode at the first
//!   iterate that meets the same test. The filter is reset whenever `μ` changes.

use super::direction::{dual_step, primal_step, Direction};
use super::problem::Problem;
use super::settings::Settings;
use super::Iterate;

/// `τ = max(τ_min, 1 − μ)`.
pub(super) fn tau(mu: f64, s: &Settings) -> f64 {
    s.tau_min.max(1.0 - mu)
}

/// Smallest barrier parameter, `tol/10`.
pub(super) fn mu_min(s: &Settings) -> f64 {
    s.tol / 10.0
}

/// The monotone decrease `max(tol/10, min(κ_μ μ, μ^θ_μ))`.
pub(super) fn decrease(mu: f64, s: &Settings) -> f64 {
    mu_min(s).max((s.mu_linear_decrease_factor * mu).min(mu.powf(s.mu_superlinear_decrease_power)))
}

/// Average complementarity `μ̄ = Σ z d / n_b` (0 without bounds).
pub(super) fn average_complementarity(prob: &Problem, y: &[f64], zl: &[f64], zu: &[f64]) -> f64 {
    let nb = prob.bound_count();
    if nb == 0 {
        return 0.0;
    }
    let (dl, du) = prob.distances(y);
    let sum: f64 = (0..prob.ny).map(|i| zl[i] * dl[i] + zu[i] * du[i]).sum();
    sum / nb as f64
}

/// Mehrotra's probing value `σ μ̄` from the affine-scaling direction `aff` (computed with
/// `μ = 0`).
pub(super) fn probing(prob: &Problem, it: &Iterate, aff: &Direction) -> f64 {
    let nb = prob.bound_count();
    let mean = average_complementarity(prob, &it.y, &it.zl, &it.zu);
    if nb == 0 || mean <= 0.0 {
        return 0.0;
    }
    let ap = primal_step(prob, &it.y, &aff.dy, 1.0);
    let ad = dual_step(prob, it, aff, 1.0);
    let y: Vec<f64> = it.y.iter().zip(&aff.dy).map(|(y, d)| y + ap * d).collect();
    let zl: Vec<f64> = it
        .zl
        .iter()
        .zip(&aff.dzl)
        .map(|(z, d)| z + ad * d)
        .collect();
    let zu: Vec<f64> = it
        .zu
        .iter()
        .zip(&aff.dzu)
        .map(|(z, d)| z + ad * d)
        .collect();
    let mu_aff = average_complementarity(prob, &y, &zl, &zu).max(0.0);
    (mu_aff / mean).powi(3) * mean
}

/// State of the adaptive strategy's globalisation.
pub(super) struct Adaptive {
    /// In free mode (Mehrotra probing) rather than fixed (monotone) mode.
    pub free: bool,
    /// Reference values of `E_0`.
    refs: Vec<f64>,
    /// Upper bound on `μ`.
    pub mu_max: f64,
}

/// Reference values kept by [`Adaptive`].
const KKT_REFERENCES: usize = 4;
/// Required reduction of the KKT error against the references.
const KKT_REDUCTION: f64 = 0.9999;
/// Fixed-mode `μ` as a fraction of the average complementarity.
const FIXED_MODE_FRACTION: f64 = 0.8;

impl Adaptive {
    /// Starts in free mode with the reference `E_0(x₀)`.
    pub fn new(e0: f64, mean0: f64, s: &Settings) -> Self {
        Self {
            free: true,
            refs: vec![e0],
            mu_max: (s.mu_max_fact * mean0).max(s.mu_init),
        }
    }

    /// Checks the KKT-error test at an iterate with error `e0` and average complementarity
    /// `mean`, switches mode if needed, and returns the `μ` to start a fixed mode with when
    /// it switches to one.
    pub fn update(&mut self, e0: f64, mean: f64, s: &Settings) -> Option<f64> {
        let reference = self.refs.iter().fold(0.0f64, |a, &b| a.max(b));
        let progress = e0 <= KKT_REDUCTION * reference;
        if progress {
            self.refs.push(e0);
            if self.refs.len() > KKT_REFERENCES {
                self.refs.remove(0);
            }
        }
        match (self.free, progress) {
            (true, false) => {
                self.free = false;
                Some((FIXED_MODE_FRACTION * mean).clamp(mu_min(s), self.mu_max))
            }
            (false, true) => {
                self.free = true;
                None
            }
            _ => None,
        }
    }
}
