//! Globalisation: the merit function, its penalty and the backtracking line search.
//!
//! Two merit functions ([`MeritFunction`]):
//!
//! * **augmented Lagrangian** (default): Rockafellar's `f + Σ_i ψ_i(c_i; λ̂_i, ρ)` with `λ̂` the
//!   QP's new multipliers, `ψ = −λ̂t + ½ρt²` for an equality or an inequality side at distance
//!   `t` while `ρt < λ̂`, else `−λ̂²/(2ρ)`. It is smooth and, with accurate multipliers, accepts
//!   full steps onto a curved constraint manifold. `ρ` is doubled until the slope along `d` is
//!   at most `−½dᵀP_d d` and is never lowered within a solve.
//! * **ℓ1**: `f + ν‖viol(c)‖₁` with slope bound `∇fᵀd + ν(‖viol(c + J d)‖₁ − ‖viol(c)‖₁)`; `ν`
//!   exceeds `factor·‖λ⁺‖∞` and gives descent with a margin, and may fall back to ten times
//!   what is needed. Exact for `ν > ‖λ*‖∞`, but non-smooth (the Maratos effect).
//!
//! Because the stabilised QP keeps `λ⁺` bounded, both penalties stay bounded. When the slope
//! is not negative (the relaxation of the stabilised QP used up the predicted reduction), the
//! caller reduces `μ`.

use super::problem::{Problem, RowType};
use super::settings::{MeritFunction, Settings};

/// Penalty state of the merit function.
#[derive(Clone, Debug)]
pub(super) struct Merit {
    /// Which merit function.
    pub kind: MeritFunction,
    /// Current penalty: `ν` of the ℓ1 merit, `ρ` of the augmented Lagrangian.
    pub penalty: f64,
    /// Multiplier estimate `λ̂` of the augmented Lagrangian (the QP's new multipliers).
    lambda: Vec<f64>,
}

/// Linearised quantities of one step.
pub(super) struct StepModel<'a> {
    /// `∇fᵀd`.
    pub gd: f64,
    /// `dᵀP_d d`.
    pub dpd: f64,
    /// `‖viol(c)‖₁`.
    pub viol1: f64,
    /// `‖viol(c + J d)‖₁`.
    pub lin1: f64,
    /// `‖λ⁺‖∞` (rows and bounds).
    pub multiplier_norm: f64,
    /// New row multipliers `λ⁺`.
    pub lambda: &'a [f64],
    /// Constraint values at `x`.
    pub c: &'a [f64],
    /// `J d`.
    pub jd: &'a [f64],
}

impl Merit {
    pub fn new(kind: MeritFunction) -> Self {
        Self {
            kind,
            penalty: 0.0,
            lambda: Vec::new(),
        }
    }

    /// Updates the penalty (and, for the augmented Lagrangian, `λ̂ = λ⁺`) for the step and
    /// returns the directional derivative bound `Dφ`.
    pub fn update(&mut self, prob: &Problem, model: &StepModel, settings: &Settings) -> f64 {
        match self.kind {
            MeritFunction::L1 => {
                let mut needed = settings.penalty_factor * model.multiplier_norm;
                let reduction = model.viol1 - model.lin1;
                if reduction > 0.0 {
                    let descent = (model.gd + 0.5 * model.dpd.max(0.0)) / (0.9 * reduction);
                    if descent.is_finite() {
                        needed = needed.max(descent);
                    }
                }
                self.penalty = if self.penalty >= needed {
                    self.penalty.min(10.0 * needed)
                } else {
                    needed
                };
                model.gd + self.penalty * (model.lin1 - model.viol1)
            }
            MeritFunction::AugmentedLagrangian => {
                self.lambda = model.lambda.to_vec();
                let target = -0.5 * model.dpd.max(0.0);
                let mut rho = self.penalty.max(1e-8);
                let mut slope = self.slope(prob, model, rho);
                let mut doublings = 0;
                while slope > target && doublings < 60 {
                    rho *= 2.0;
                    slope = self.slope(prob, model, rho);
                    doublings += 1;
                }
                self.penalty = rho;
                slope
            }
        }
    }

    /// Slope of the augmented Lagrangian along `d` at `α = 0` for penalty `rho`.
    fn slope(&self, prob: &Problem, model: &StepModel, rho: f64) -> f64 {
        let mut s = model.gd;
        for i in 0..prob.m {
            s += al_derivative(prob, i, model.c[i], self.lambda[i], rho) * model.jd[i];
        }
        s
    }

    /// The merit function at a point with objective `f` and constraint values `c`.
    pub fn value(&self, prob: &Problem, f: f64, c: &[f64]) -> f64 {
        match self.kind {
            MeritFunction::L1 => f + self.penalty * prob.violation(c).0,
            MeritFunction::AugmentedLagrangian => {
                let rho = self.penalty;
                let mut v = f;
                for (i, &ci) in c.iter().enumerate() {
                    v += al_term(prob, i, ci, self.lambda[i], rho);
                }
                v
            }
        }
    }
}

/// Rockafellar's augmented-Lagrangian term of one side `t = distance to the side ≥ 0` with
/// multiplier `l ≥ 0`, and its derivative with respect to `t`.
fn side_term(t: f64, l: f64, rho: f64) -> (f64, f64) {
    if rho * t < l {
        (-l * t + 0.5 * rho * t * t, -l + rho * t)
    } else {
        (-l * l / (2.0 * rho), 0.0)
    }
}

/// Augmented-Lagrangian term of row `i` at value `c` with multiplier `l`.
fn al_term(prob: &Problem, i: usize, c: f64, l: f64, rho: f64) -> f64 {
    let (lo, hi) = (prob.cl[i], prob.cu[i]);
    match prob.row_type[i] {
        RowType::Free => 0.0,
        RowType::Eq => -l * (c - lo) + 0.5 * rho * (c - lo) * (c - lo),
        RowType::Lo => side_term(c - lo, l.max(0.0), rho).0,
        RowType::Up => side_term(hi - c, (-l).max(0.0), rho).0,
        RowType::Range => {
            side_term(c - lo, l.max(0.0), rho).0 + side_term(hi - c, (-l).max(0.0), rho).0
        }
    }
}

/// `∂/∂c` of [`al_term`].
fn al_derivative(prob: &Problem, i: usize, c: f64, l: f64, rho: f64) -> f64 {
    let (lo, hi) = (prob.cl[i], prob.cu[i]);
    match prob.row_type[i] {
        RowType::Free => 0.0,
        RowType::Eq => -l + rho * (c - lo),
        RowType::Lo => side_term(c - lo, l.max(0.0), rho).1,
        RowType::Up => -side_term(hi - c, (-l).max(0.0), rho).1,
        RowType::Range => {
            side_term(c - lo, l.max(0.0), rho).1 - side_term(hi - c, (-l).max(0.0), rho).1
        }
    }
}

/// An accepted trial point.
pub(super) struct Accepted {
    pub x: Vec<f64>,
    pub f: f64,
    pub c: Vec<f64>,
    /// Step length.
    pub alpha: f64,
    /// The point came from the second-order correction.
    pub soc: bool,
}

/// How a second-order correction is computed; the line search tries them in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Correction {
    /// Least-norm projection onto the linearised active set (one `LDLᵀ`).
    Projection,
    /// The stabilised QP again, with the constraint values of the full step.
    Qp,
}

/// A trial point `(x, f(x), c(x))`.
pub(super) type Point = (Vec<f64>, f64, Vec<f64>);

/// What the line search needs from the solver: trial points along the step and the
/// second-order correction.
pub(super) trait Trials {
    /// `(x + αd, f, c)` with `x + αd` clipped to the bounds.
    fn trial(&mut self, alpha: f64) -> Point;
    /// The second-order-corrected point of the given kind for the constraint values
    /// `c(x + d)`.
    fn soc(&mut self, c_full: &[f64], kind: Correction) -> Option<Point>;
    /// The merit function at `(f, c)`.
    fn merit(&self, f: f64, c: &[f64]) -> f64;
}

/// Armijo backtracking on `φ` from `φ(x) = phi0` with slope bound `dphi < 0`; the
/// second-order correction is tried once when the full step is rejected.
pub(super) fn line_search(
    phi0: f64,
    dphi: f64,
    settings: &Settings,
    trials: &mut impl Trials,
) -> Option<Accepted> {
    let slack = 10.0 * f64::EPSILON * phi0.abs().max(1.0);
    let mut alpha = 1.0;
    let mut tried_soc = false;
    while alpha >= settings.min_step {
        let (x, f, c) = trials.trial(alpha);
        let phi = trials.merit(f, &c);
        if phi.is_finite() && phi <= phi0 + settings.armijo * alpha * dphi + slack {
            return Some(Accepted {
                x,
                f,
                c,
                alpha,
                soc: false,
            });
        }
        if alpha == 1.0
            && settings.second_order_correction
            && !tried_soc
            && c.iter().all(|v| v.is_finite())
        {
            tried_soc = true;
            for kind in [Correction::Projection, Correction::Qp] {
                if let Some((xs, fs, cs)) = trials.soc(&c, kind) {
                    let phis = trials.merit(fs, &cs);
                    if phis.is_finite() && phis <= phi0 + settings.armijo * dphi + slack {
                        return Some(Accepted {
                            x: xs,
                            f: fs,
                            c: cs,
                            alpha: 1.0,
                            soc: true,
                        });
                    }
                }
            }
        }
        alpha *= settings.backtrack;
    }
    None
}
