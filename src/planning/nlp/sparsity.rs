//! Sparsity patterns, fixed at construction: the structural zeros of each atom kind, found by
//! evaluating its derivatives at random points (probe masks), and from them the Jacobian and
//! Hessian patterns with the map from atom derivatives to pattern slots.

use super::atoms::{
    impact_function, mid_input, mid_jacobian, node_function, AtomGroups, Kind, NIMP_IN, NIMP_OUT,
    NMID_IN, NO, NZ,
};
use super::derivatives::{congruence, matmul, second_order, Derivs};
use super::rows::RowDef;
use crate::models::five_link::{FiveLink, NL};
use std::collections::HashMap;

/// Tiny deterministic generator for the structural probes.
pub(super) struct Probe(pub(super) u64);

impl Probe {
    /// The next number, uniform in `[−1, 1)`.
    pub(super) fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Structural sparsity of one atom kind: Jacobian `[output][input]`, Hessian lower triangle
/// `(p, q)` with `p ≥ q` in local input order.
#[derive(Clone, Debug)]
struct Mask {
    jac: Vec<Vec<bool>>,
    hess: Vec<(usize, usize)>,
}

/// The nonzeros seen so far of one atom kind: Jacobian `[output][input]`, Hessian
/// `[p][q]` (lower triangle).
struct MaskProbe {
    jac: Vec<Vec<bool>>,
    hess: Vec<Vec<bool>>,
}

impl MaskProbe {
    fn new(kind: Kind) -> Self {
        let nin = kind.inputs();
        MaskProbe {
            jac: vec![vec![false; nin]; kind.outputs()],
            hess: vec![vec![false; nin]; nin],
        }
    }

    /// Marks the nonzeros of `d` (derivatives in `nin` inputs; Hessians if present).
    fn mark(&mut self, d: &Derivs, nin: usize) {
        for (o, row) in self.jac.iter_mut().enumerate() {
            for (p, flag) in row.iter_mut().enumerate() {
                if d.jac[o * nin + p] != 0.0 {
                    *flag = true;
                }
            }
        }
        if !d.hess.is_empty() {
            let nout = self.jac.len();
            for o in 0..nout {
                for p in 0..nin {
                    for q in 0..=p {
                        if d.hess[o * nin * nin + p * nin + q] != 0.0 {
                            self.hess[p][q] = true;
                        }
                    }
                }
            }
        }
    }

    fn finish(self) -> Mask {
        let mut hess = Vec::new();
        for (p, row) in self.hess.iter().enumerate() {
            for (q, &flag) in row.iter().enumerate().take(p + 1) {
                if flag {
                    hess.push((p, q));
                }
            }
        }
        Mask {
            jac: self.jac,
            hess,
        }
    }
}

/// Per-kind structural masks (in [`Kind::index`] order) from derivatives at three random
/// points (interval length `h` \[s\] for the midpoint chain rule).
fn probe_masks(model: &FiveLink, h: f64) -> [Mask; 3] {
    let mut rng = Probe(0x9e37_79b9_7f4a_7c15);
    let base = [0.2, -0.5, 0.05, -3.4, -2.7];
    let random_z = |rng: &mut Probe| -> [f64; NZ] {
        std::array::from_fn(|i| {
            if i < NL {
                base[i] + 0.3 * rng.next()
            } else {
                2.0 * rng.next()
            }
        })
    };
    let [mut node, mut mid, mut impact] = Kind::ALL.map(MaskProbe::new);
    for _ in 0..3 {
        let zk = random_z(&mut rng);
        let zk1 = random_z(&mut rng);
        let tm: [f64; NL] = std::array::from_fn(|_| 2.0 * rng.next());
        let (Some(dk), Some(dk1)) = (
            second_order::<NZ, NO>(&zk, |z| node_function(model, z)),
            second_order::<NZ, NO>(&zk1, |z| node_function(model, z)),
        ) else {
            continue;
        };
        node.mark(&dk, NZ);
        if let Some(d) = mid_derivatives(model, h, (&zk, &dk), (&zk1, &dk1), &tm) {
            mid.mark(&d, NMID_IN);
        }
        let zi: [f64; NIMP_IN] = std::array::from_fn(|i| zk[i]);
        if let Some(di) = second_order::<NIMP_IN, NIMP_OUT>(&zi, |z| impact_function(model, z)) {
            impact.mark(&di, NIMP_IN);
        }
    }
    [node.finish(), mid.finish(), impact.finish()]
}

/// Value, Jacobian and per-output Hessians of the midpoint atom in its 35 inputs, by the chain
/// rule through `z_m` from the end nodes' inputs and second-order derivatives.
fn mid_derivatives(
    model: &FiveLink,
    h: f64,
    (zk, dk): (&[f64; NZ], &Derivs),
    (zk1, dk1): (&[f64; NZ], &Derivs),
    tau_m: &[f64; NL],
) -> Option<Derivs> {
    let zm = mid_input(h, zk, zk1, &dk.val, &dk1.val, tau_m);
    let gm = mid_jacobian(h, &dk.jac, &dk1.jac);
    let dm = second_order::<NZ, NO>(&zm, |z| node_function(model, z))?;
    let jac = matmul(&dm.jac, &gm, NO, NZ, NMID_IN);
    let mut hess = vec![0.0; NO * NMID_IN * NMID_IN];
    for o in 0..NO {
        let hm = &dm.hess[o * NZ * NZ..(o + 1) * NZ * NZ];
        let full = congruence(hm, &gm, NZ, NMID_IN);
        hess[o * NMID_IN * NMID_IN..(o + 1) * NMID_IN * NMID_IN].copy_from_slice(&full);
    }
    Some(Derivs {
        val: dm.val,
        jac,
        hess,
    })
}

/// One term of a Jacobian value.
#[derive(Clone, Copy, Debug)]
pub(super) enum Contrib {
    Lin {
        slot: usize,
        coef: f64,
    },
    Atom {
        slot: usize,
        group: usize,
        idx: usize,
        coef: f64,
    },
}

/// The Jacobian and Hessian patterns and where each derivative goes in them.
#[derive(Clone, Debug)]
pub(super) struct Patterns {
    /// Jacobian nonzeros `(row, column)`, row by row.
    pub(super) jac: Vec<(usize, usize)>,
    /// The terms of every Jacobian value.
    pub(super) jac_contrib: Vec<Contrib>,
    pub(super) hess: HessianPattern,
}

/// The Hessian pattern and where the entries of the group blocks and of the objective go.
#[derive(Clone, Debug)]
pub(super) struct HessianPattern {
    /// Nonzeros, lower triangle `(i, j)` with `i ≥ j`.
    pub(super) entries: Vec<(usize, usize)>,
    /// Per group: `(p, q, slot)` of its Hessian entries.
    pub(super) group_slots: Vec<Vec<(usize, usize, usize)>>,
    /// The objective Hessian's entries `(slot, value)`.
    pub(super) obj_slots: Vec<(usize, f64)>,
}

impl Patterns {
    /// The patterns of `rows` on `atoms` and of the objective Hessian `obj_hess` (lower
    /// triangle `(i, j, value)`), with the atoms' masks probed on `model` (interval `h` \[s\]).
    pub(super) fn new(
        model: &FiveLink,
        h: f64,
        atoms: &AtomGroups,
        rows: &[RowDef],
        obj_hess: &[(usize, usize, f64)],
    ) -> Self {
        let masks = probe_masks(model, h);
        let (jac, jac_contrib) = jacobian_pattern(&masks, atoms, rows);
        Patterns {
            jac,
            jac_contrib,
            hess: hessian_pattern(&masks, atoms, obj_hess),
        }
    }
}

/// The Jacobian pattern (each row's columns in order of first appearance: linear terms, then
/// atom inputs) and the terms of its values.
fn jacobian_pattern(
    masks: &[Mask; 3],
    atoms: &AtomGroups,
    rows: &[RowDef],
) -> (Vec<(usize, usize)>, Vec<Contrib>) {
    let mut pattern = Vec::new();
    let mut contrib = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let mut slots: HashMap<usize, usize> = HashMap::new();
        let mut slot_of = |col: usize, pattern: &mut Vec<(usize, usize)>| {
            *slots.entry(col).or_insert_with(|| {
                pattern.push((i, col));
                pattern.len() - 1
            })
        };
        for &(col, coef) in &row.lin {
            let slot = slot_of(col, &mut pattern);
            contrib.push(Contrib::Lin { slot, coef });
        }
        for &(g, o, coef) in &row.atoms {
            let group = &atoms.groups[g];
            let mask = &masks[group.kind.index()];
            let nin = group.kind.inputs();
            for (p, &col) in group.inputs.iter().enumerate() {
                if mask.jac[o][p] {
                    let slot = slot_of(col, &mut pattern);
                    contrib.push(Contrib::Atom {
                        slot,
                        group: g,
                        idx: o * nin + p,
                        coef,
                    });
                }
            }
        }
    }
    (pattern, contrib)
}

/// The Hessian pattern (lower triangle, in order of first appearance: the groups', then the
/// objective's entries).
fn hessian_pattern(
    masks: &[Mask; 3],
    atoms: &AtomGroups,
    obj_hess: &[(usize, usize, f64)],
) -> HessianPattern {
    let mut slots: HashMap<(usize, usize), usize> = HashMap::new();
    let mut hpat: Vec<(usize, usize)> = Vec::new();
    let mut slot_of = |a: usize, b: usize| {
        let key = (a.max(b), a.min(b));
        *slots.entry(key).or_insert_with(|| {
            hpat.push(key);
            hpat.len() - 1
        })
    };
    let group_slots = atoms
        .groups
        .iter()
        .map(|g| {
            masks[g.kind.index()]
                .hess
                .iter()
                .map(|&(p, q)| (p, q, slot_of(g.inputs[p], g.inputs[q])))
                .collect()
        })
        .collect();
    let obj_slots = obj_hess
        .iter()
        .map(|&(i, j, v)| (slot_of(i, j), v))
        .collect();
    HessianPattern {
        entries: hpat,
        group_slots,
        obj_slots,
    }
}
