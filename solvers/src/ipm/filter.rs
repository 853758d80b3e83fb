//! The filter and the acceptance tests of the line search (the paper's Section 2.3–2.4).
//!
//! The filter stores pairs `((1 − γ_θ)θ_j, φ_j − γ_φ θ_j)` and forbids the region they
//! dominate, plus `θ ≥ θ_max`. A trial point `(θ, φ)` from an iterate `(θ_k, φ_k)` with
//! directional derivative `∇φ_kᵀd` is accepted at step `α` if it is acceptable to the filter
//! and
//!
//! * Case I: `θ_k ≤ θ_min` and the switching condition `m(α) < 0`,
//!   `(−m(α))^s_φ α^(1−s_φ) > δ θ_k^s_θ` with `m(α) = α ∇φ_kᵀd` holds: then Armijo
//!   `φ ≤ φ_k + η_φ m(α)` decides (an "f-type" step, which does not augment the filter);
//! * Case II: otherwise sufficient reduction `θ ≤ (1 − γ_θ)θ_k` or `φ ≤ φ_k − γ_φ θ_k`
//!   decides (the filter is then augmented with `(θ_k, φ_k)`).

use super::settings::Settings;

/// The filter.
pub(super) struct Filter {
    entries: Vec<(f64, f64)>,
    theta_max: f64,
}

/// Data of the current iterate for the acceptance tests.
#[derive(Clone, Copy, Debug)]
pub(super) struct Reference {
    /// `θ_k`.
    pub theta: f64,
    /// `φ_k`.
    pub phi: f64,
    /// `∇φ_kᵀ d`.
    pub slope: f64,
    /// `θ_min`.
    pub theta_min: f64,
}

/// How a trial point was accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Acceptance {
    /// Switching condition and Armijo (no filter augmentation).
    FType,
    /// Sufficient reduction of `θ` or `φ` (filter augmented).
    HType,
}

impl Filter {
    /// The empty filter `{θ ≥ θ_max}`.
    pub fn new(theta_max: f64) -> Self {
        Self {
            entries: Vec::new(),
            theta_max,
        }
    }

    /// Back to `{θ ≥ θ_max}` (after a change of `μ`).
    pub fn reset(&mut self) {
        self.entries.clear();
    }

    /// `(θ, φ)` lies outside the forbidden region.
    pub fn acceptable(&self, theta: f64, phi: f64) -> bool {
        theta < self.theta_max && !self.entries.iter().any(|&(t, p)| theta >= t && phi >= p)
    }

    /// Adds the margin pair of `(θ, φ)` and drops the entries it dominates.
    pub fn augment(&mut self, theta: f64, phi: f64, s: &Settings) {
        let t = (1.0 - s.gamma_theta) * theta;
        let p = phi - s.gamma_phi * theta;
        self.entries.retain(|&(te, pe)| te < t || pe < p);
        self.entries.push((t, p));
    }
}

impl Reference {
    /// The switching condition at step `alpha`.
    pub fn switching(&self, alpha: f64, s: &Settings) -> bool {
        let m = alpha * self.slope;
        m < 0.0
            && (-m).powf(s.s_phi) * alpha.powf(1.0 - s.s_phi) > s.delta * self.theta.powf(s.s_theta)
    }

    /// Whether the trial `(θ, φ)` at step `alpha` is accepted, and how.
    pub fn accept(
        &self,
        filter: &Filter,
        theta: f64,
        phi: f64,
        alpha: f64,
        s: &Settings,
    ) -> Option<Acceptance> {
        if !(theta.is_finite() && phi.is_finite() && filter.acceptable(theta, phi)) {
            return None;
        }
        if self.theta <= self.theta_min && self.switching(alpha, s) {
            let armijo = phi <= self.phi + s.eta_phi * alpha * self.slope;
            return armijo.then_some(Acceptance::FType);
        }
        let reduced = theta <= (1.0 - s.gamma_theta) * self.theta
            || phi <= self.phi - s.gamma_phi * self.theta;
        reduced.then_some(Acceptance::HType)
    }

    /// The smallest step `α_min` before restoration (the paper's eq. 23).
    pub fn alpha_min(&self, s: &Settings) -> f64 {
        let mut a = s.gamma_theta;
        if self.slope < 0.0 {
            a = a.min(s.gamma_phi * self.theta / -self.slope);
            if self.theta <= self.theta_min {
                a = a.min(s.delta * self.theta.powf(s.s_theta) / (-self.slope).powf(s.s_phi));
            }
        }
        s.gamma_alpha * a
    }
}
