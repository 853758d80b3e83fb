//! The objective (benchmark Section 5, [`crate::planning::Objective`]), a constant quadratic
//! form in the variables: the quadrature of the work slacks and squared torques over the nodes
//! and (HS) midpoints, plus the torque-rate term `ε_r Σ_k h ‖(τ_{k+1} − τ_k)/h‖²` (HS: plus
//! `(4/3) ε_r/h ‖τ_k − 2τ_{m,k} + τ_{k+1}‖²`), all divided by `W·D`.

use super::layout::Layout;
use crate::check::FieldError;
use crate::models::five_link::NL;
use crate::planning::{GaitSpec, Objective};
use std::collections::BTreeMap;

/// `f(w) = Σ c_i w_i + ½ wᵀ Q w`.
#[derive(Clone, Debug)]
pub(super) struct Quadratic {
    /// `(i, c_i)`, possibly several terms per variable.
    pub(super) lin: Vec<(usize, f64)>,
    /// `Q`, lower triangle `(i, j, value)` with `i ≥ j`, sorted by `(i, j)`.
    pub(super) hess: Vec<(usize, usize, f64)>,
}

impl Quadratic {
    /// The objective of `spec` on `layout`; fails only if the quadrature does.
    pub(super) fn new(spec: &GaitSpec, layout: &Layout) -> Result<Self, FieldError> {
        let (lay, h, n_int) = (layout, layout.h, layout.intervals);
        let scale = 1.0 / (spec.model.weight() * spec.distance());
        let (node_q, mid_q) = lay
            .tr
            .quadrature_weights(&vec![h; n_int])
            .map_err(|e| FieldError::new("nodes".to_string(), e.to_string()))?;
        let (work_w, tau_w) = match spec.objective {
            Objective::Cot => (1.0, spec.eps_tau),
            Objective::Torque2 => (crate::planning::TORQUE2_WORK_WEIGHT, 1.0),
        };
        let mut lin = Vec::new();
        let mut quad: BTreeMap<(usize, usize), f64> = BTreeMap::new();
        let mut add_q = |i: usize, j: usize, v: f64| {
            *quad.entry((i.max(j), i.min(j))).or_insert(0.0) += v;
        };
        // Work slacks and squared torques at the nodes and (HS) midpoints.
        for (k, &q) in node_q.iter().enumerate() {
            for j in 0..NL {
                lin.push((lay.pos_work(k, j), scale * q * work_w));
                lin.push((lay.neg_work(k, j), scale * q * work_w));
                add_q(lay.tau(k, j), lay.tau(k, j), 2.0 * scale * q * tau_w);
            }
        }
        for (k, &q) in mid_q.iter().enumerate() {
            for j in 0..NL {
                lin.push((lay.pos_work_mid(k, j), scale * q * work_w));
                lin.push((lay.neg_work_mid(k, j), scale * q * work_w));
                add_q(
                    lay.tau_mid(k, j),
                    lay.tau_mid(k, j),
                    2.0 * scale * q * tau_w,
                );
            }
        }
        // Torque rates.
        let c = scale * spec.eps_rate / h;
        for k in 0..n_int {
            for j in 0..NL {
                let (a, b) = (lay.tau(k, j), lay.tau(k + 1, j));
                add_q(a, a, 2.0 * c);
                add_q(b, b, 2.0 * c);
                add_q(b, a, -2.0 * c);
                if lay.hs {
                    // (4/3)‖τ_k − 2τ_m + τ_{k+1}‖².
                    let m = lay.tau_mid(k, j);
                    let cc = 2.0 * c * 4.0 / 3.0;
                    let idx = [(a, 1.0), (m, -2.0), (b, 1.0)];
                    for (p, (ip, vp)) in idx.iter().enumerate() {
                        for (iq, vq) in &idx[..=p] {
                            add_q(*ip, *iq, cc * vp * vq);
                        }
                    }
                }
            }
        }
        let hess = quad.into_iter().map(|((i, j), v)| (i, j, v)).collect();
        Ok(Self { lin, hess })
    }

    /// `f(w)`.
    pub(super) fn value(&self, w: &[f64]) -> f64 {
        let mut f = 0.0;
        for &(i, c) in &self.lin {
            f += c * w[i];
        }
        for &(i, j, v) in &self.hess {
            f += if i == j {
                0.5 * v * w[i] * w[i]
            } else {
                v * w[i] * w[j]
            };
        }
        f
    }

    /// `∇f(w)` into `g`.
    pub(super) fn gradient(&self, w: &[f64], g: &mut [f64]) {
        g.fill(0.0);
        for &(i, c) in &self.lin {
            g[i] += c;
        }
        for &(i, j, v) in &self.hess {
            g[i] += v * w[j];
            if i != j {
                g[j] += v * w[i];
            }
        }
    }
}
