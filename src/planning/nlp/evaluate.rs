//! Evaluation at a point: the atom groups (cached per point), and from them the constraint
//! values, the Jacobian values and the Lagrangian Hessian, whole or block by block.

use super::atoms::{
    impact_function, mid_input, mid_jacobian, node_function, Kind, NMID_IN, NO, NZ, OUT_ACCEL,
};
use super::derivatives::{congruence, matmul, Derivs};
use super::sparsity::Contrib;
use super::GaitNlp;
use crate::models::five_link::NL;

/// Cached evaluation at one point.
#[derive(Clone, Debug, Default)]
pub(super) struct Cache {
    x: Vec<f64>,
    /// 0: nothing, 1: values, 2: values and Jacobians.
    level: u8,
    ok: bool,
    /// Per atom group: values (level 1), with Jacobians in the group's inputs (level 2).
    pub(super) groups: Vec<Derivs>,
    /// Midpoint inputs `z_m` and `G = ∂z_m/∂(mid inputs)` (row-major 15 × 35), per interval.
    mid_point: Vec<[f64; NZ]>,
    mid_g: Vec<Vec<f64>>,
    /// Node-function value and Jacobian (in `z_m`) at each midpoint (level 2).
    mid_inner: Vec<Derivs>,
}

impl GaitNlp {
    /// Evaluates all groups at `x` to `level` (1: values, 2: with Jacobians).
    fn evaluate(&self, x: &[f64], level: u8) {
        let mut cache = self.cache.borrow_mut();
        if cache.level >= level && cache.x == x {
            return;
        }
        let mut next = Cache {
            x: x.to_vec(),
            level,
            ok: true,
            groups: vec![Derivs::default(); self.atoms.groups.len()],
            ..Cache::default()
        };
        for (gi, g) in self.atoms.groups.iter().enumerate() {
            let res = match g.kind {
                Kind::Node => self.node_derivatives(x, g.k, level),
                Kind::Mid => self.mid_derivatives(x, g.k, level, &mut next),
                Kind::Impact => self.impact_derivatives(x, level),
            };
            match res {
                Some(d) if d.val.iter().all(|v| v.is_finite()) => next.groups[gi] = d,
                _ => {
                    next.ok = false;
                    break;
                }
            }
        }
        *cache = next;
    }

    /// Node `k`'s atom to `level`.
    fn node_derivatives(&self, x: &[f64], k: usize, level: u8) -> Option<Derivs> {
        let model = &self.spec.model;
        let z = self.layout.node_input(x, k);
        if level >= 2 {
            self.derivatives.node_jacobian(model, &z)
        } else {
            node_function(model, &z).map(|v| Derivs::values(&v))
        }
    }

    /// The midpoint atom of interval `k` to `level`, from its end nodes already in `cache`
    /// (Jacobian in the 35 midpoint inputs, by the chain rule through `z_m`, whose point and
    /// derivatives `cache` keeps for the Hessian).
    fn mid_derivatives(&self, x: &[f64], k: usize, level: u8, cache: &mut Cache) -> Option<Derivs> {
        let model = &self.spec.model;
        let lay = &self.layout;
        let (yk, yk1) = (&cache.groups[k], &cache.groups[k + 1]);
        let zm = mid_input(
            lay.h,
            &lay.node_input(x, k),
            &lay.node_input(x, k + 1),
            &yk.val,
            &yk1.val,
            &lay.mid_torques(x, k),
        );
        cache.mid_point.push(zm);
        if level < 2 {
            return node_function(model, &zm).map(|v| Derivs::values(&v));
        }
        let (yk, yk1) = (&cache.groups[k], &cache.groups[k + 1]);
        let gm = mid_jacobian(lay.h, &yk.jac, &yk1.jac);
        let inner = self.derivatives.node_jacobian(model, &zm);
        let out = inner.as_ref().map(|d| Derivs {
            val: d.val.clone(),
            jac: matmul(&d.jac, &gm, NO, NZ, NMID_IN),
            hess: Vec::new(),
        });
        cache.mid_g.push(gm);
        cache.mid_inner.push(inner.unwrap_or_default());
        out
    }

    /// The impact atom to `level`.
    fn impact_derivatives(&self, x: &[f64], level: u8) -> Option<Derivs> {
        let model = &self.spec.model;
        let z = self.layout.impact_input(x);
        if level < 2 {
            impact_function(model, &z).map(|v| Derivs::values(&v))
        } else {
            self.derivatives.impact_jacobian(model, &z)
        }
    }

    /// Constraint values at `w` (NaN-filled if an evaluation failed).
    pub(super) fn fill_constraints(&self, w: &[f64], c: &mut [f64]) {
        self.evaluate(w, 1);
        let cache = self.cache.borrow();
        if !cache.ok {
            c.fill(f64::NAN);
            return;
        }
        for (ci, row) in c.iter_mut().zip(&self.rows) {
            *ci = row.value(w, &cache);
        }
    }

    /// Jacobian values at `w` in the order of the pattern (NaN-filled if an evaluation failed).
    pub(super) fn fill_jacobian(&self, w: &[f64], vals: &mut [f64]) {
        self.evaluate(w, 2);
        let cache = self.cache.borrow();
        if !cache.ok {
            vals.fill(f64::NAN);
            return;
        }
        vals.fill(0.0);
        for c in &self.patterns.jac_contrib {
            match *c {
                Contrib::Lin { slot, coef } => vals[slot] += coef,
                Contrib::Atom {
                    slot,
                    group,
                    idx,
                    coef,
                } => vals[slot] += coef * cache.groups[group].jac[idx],
            }
        }
    }

    /// Lagrangian Hessian values `obj_factor ∇²f + Σ wᵢ∇²cᵢ` at `w` in the order of the
    /// pattern (NaN-filled if an evaluation failed).
    pub(super) fn fill_hessian(
        &self,
        w: &[f64],
        obj_factor: f64,
        weights: &[f64],
        vals: &mut [f64],
    ) {
        vals.fill(0.0);
        let Some(blocks) = self.group_hessians(w, weights) else {
            vals.fill(f64::NAN);
            return;
        };
        for &(slot, v) in &self.patterns.hess.obj_slots {
            vals[slot] += obj_factor * v;
        }
        for (gi, (block, g)) in blocks.iter().zip(&self.atoms.groups).enumerate() {
            if block.is_empty() {
                continue;
            }
            let nin = g.kind.inputs();
            for &(p, q, slot) in &self.patterns.hess.group_slots[gi] {
                vals[slot] += block[p * nin + q];
            }
        }
    }

    /// The constraint part of the Hessian, one full block per atom group (zero for a group no
    /// weighted row uses; NaN-filled if an evaluation failed).
    pub(super) fn fill_hessian_blocks(&self, w: &[f64], weights: &[f64], blocks: &mut [Vec<f64>]) {
        match self.group_hessians(w, weights) {
            Some(values) => {
                for (out, v) in blocks.iter_mut().zip(values) {
                    if v.is_empty() {
                        out.fill(0.0);
                    } else {
                        out.copy_from_slice(&v);
                    }
                }
            }
            None => blocks.iter_mut().for_each(|b| b.fill(f64::NAN)),
        }
    }

    /// The weighted constraint Hessian of every atom group at `w` for row weights `weights`,
    /// full row-major in the group's inputs (midpoints: `35 × 35`, through the chain rule of
    /// `x_m`; their second-order effect on the node accelerations goes into the node blocks);
    /// empty for a group no weighted row uses. `None` if an evaluation failed.
    fn group_hessians(&self, w: &[f64], weights: &[f64]) -> Option<Vec<Vec<f64>>> {
        self.evaluate(w, 2);
        let cache = self.cache.borrow();
        if !cache.ok {
            return None;
        }
        let model = &self.spec.model;
        let groups = &self.atoms.groups;
        let mut ow = self.output_weights(weights);
        let mut blocks = vec![Vec::new(); groups.len()];
        // Midpoints first: their chain rule adds weights on the node accelerations.
        let c = self.layout.h / 8.0;
        let mut mid_index = 0;
        for (gi, g) in groups.iter().enumerate() {
            if g.kind != Kind::Mid {
                continue;
            }
            let zm = cache.mid_point[mid_index];
            let gm = &cache.mid_g[mid_index];
            let inner = &cache.mid_inner[mid_index];
            mid_index += 1;
            let (grad, hm) = self
                .derivatives
                .weighted_node_hessian(model, &zm, inner, &ow[gi])?;
            blocks[gi] = congruence(&hm, gm, NZ, NMID_IN);
            for i in 0..NL {
                ow[g.k][OUT_ACCEL + i] += c * grad[NL + i];
                ow[g.k + 1][OUT_ACCEL + i] -= c * grad[NL + i];
            }
        }
        for (gi, g) in groups.iter().enumerate() {
            if g.kind == Kind::Mid || ow[gi].iter().all(|&v| v == 0.0) {
                continue;
            }
            blocks[gi] = match g.kind {
                Kind::Node => {
                    let z = self.layout.node_input(w, g.k);
                    self.derivatives
                        .weighted_node_hessian(model, &z, &cache.groups[gi], &ow[gi])?
                        .1
                }
                _ => {
                    let z = self.layout.impact_input(w);
                    self.derivatives
                        .weighted_impact_hessian(model, &z, &ow[gi])?
                }
            };
        }
        Some(blocks)
    }

    /// The weight of every atom output in `Σ wᵢ cᵢ`, per group.
    fn output_weights(&self, weights: &[f64]) -> Vec<Vec<f64>> {
        let mut ow: Vec<Vec<f64>> = self
            .atoms
            .groups
            .iter()
            .map(|g| vec![0.0; g.kind.outputs()])
            .collect();
        for (row, &wi) in self.rows.iter().zip(weights) {
            if wi == 0.0 {
                continue;
            }
            for &(g, o, coef) in &row.atoms {
                ow[g][o] += wi * coef;
            }
        }
        ow
    }
}
