//! The Newton direction from the factorised augmented system (`ipm/kkt.rs`), the bound-
//! multiplier steps and the fraction-to-the-boundary step lengths.
//!
//! After solving for `(Δy, −Δλ)` with the right-hand side `−(∇φ_μ − J̃ᵀλ, r)`, the bound
//! multipliers follow from the linearised complementarity:
//! `Δz_L = μ/(y − l) − z_L − Σ_L Δy`, `Δz_U = μ/(u − y) − z_U + Σ_U Δy`.

use super::kkt::Kkt;
use super::problem::Problem;
use super::Iterate;

/// A primal–dual search direction.
#[derive(Clone, Debug)]
pub(super) struct Direction {
    pub dy: Vec<f64>,
    pub dlambda: Vec<f64>,
    pub dzl: Vec<f64>,
    pub dzu: Vec<f64>,
}

/// Solves for the direction with barrier gradient `grad_phi`, Jacobian values `jv`, primal
/// right-hand side `r` (the residuals, or the second-order-correction residuals) and barrier
/// parameter `mu` of the complementarity; `None` if the solution is not finite.
pub(super) fn solve(
    kkt: &mut Kkt,
    prob: &Problem,
    it: &Iterate,
    (grad_phi, jv): (&[f64], &[f64]),
    r: &[f64],
    mu: f64,
) -> Option<Direction> {
    let jtl = prob.jac_transpose_times(jv, &it.lambda);
    let mut rhs: Vec<f64> = (0..prob.ny)
        .map(|i| {
            if prob.fixed[i] {
                0.0
            } else {
                -(grad_phi[i] - jtl[i])
            }
        })
        .chain(r.iter().map(|v| -v))
        .collect();
    if !kkt.solve(&mut rhs) {
        return None;
    }
    let dlambda = rhs[prob.ny..].iter().map(|v| -v).collect();
    rhs.truncate(prob.ny);
    let (dzl, dzu) = bound_steps(prob, it, &rhs, mu);
    Some(Direction {
        dy: rhs,
        dlambda,
        dzl,
        dzu,
    })
}

/// `(Δz_L, Δz_U)` for the primal step `dy` (zero where a bound is absent).
pub(super) fn bound_steps(
    prob: &Problem,
    it: &Iterate,
    dy: &[f64],
    mu: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (dl, du) = prob.distances(&it.y);
    let dzl = (0..prob.ny)
        .map(|i| {
            if prob.has_lower(i) {
                mu / dl[i] - it.zl[i] - it.zl[i] / dl[i] * dy[i]
            } else {
                0.0
            }
        })
        .collect();
    let dzu = (0..prob.ny)
        .map(|i| {
            if prob.has_upper(i) {
                mu / du[i] - it.zu[i] + it.zu[i] / du[i] * dy[i]
            } else {
                0.0
            }
        })
        .collect();
    (dzl, dzu)
}

/// Largest primal step with `y + αΔy` keeping the fraction `1 − τ` of every distance.
pub(super) fn primal_step(prob: &Problem, y: &[f64], dy: &[f64], tau: f64) -> f64 {
    let (dl, du) = prob.distances(y);
    let neg: Vec<f64> = dy.iter().map(|v| -v).collect();
    max_step(&dl, dy, tau, |i| prob.has_lower(i))
        .min(max_step(&du, &neg, tau, |i| prob.has_upper(i)))
}

/// Largest dual step with `z + αΔz ≥ (1 − τ) z`.
pub(super) fn dual_step(prob: &Problem, it: &Iterate, d: &Direction, tau: f64) -> f64 {
    max_step(&it.zl, &d.dzl, tau, |i| prob.has_lower(i))
        .min(max_step(&it.zu, &d.dzu, tau, |i| prob.has_upper(i)))
}

/// Largest `α ∈ [0, 1]` with `v + α Δv ≥ (1 − τ) v` for the entries selected by `mask`.
pub(super) fn max_step(v: &[f64], dv: &[f64], tau: f64, mask: impl Fn(usize) -> bool) -> f64 {
    (0..v.len())
        .filter(|&i| mask(i) && dv[i] < 0.0)
        .fold(1.0, |a: f64, i| a.min(-tau * v[i] / dv[i]))
}
