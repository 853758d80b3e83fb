//! The atoms: the three smooth functions whose outputs the rows combine (node function, the
//! same at the HS midpoint, impact map), their input and output indices, and the atom groups of
//! one NLP (which variables feed each evaluation).

use super::layout::Layout;
use crate::models::five_link::{FiveLink, NodeOutputs, NL};
use stride_solvers::Real;

/// Inputs of the node function: `(θ[5], ω[5], τ[5])`.
pub const NZ: usize = 15;
/// Outputs of the node function (see the `OUT_*` indices).
pub const NO: usize = 17;
/// Output index of `θ̈_1` (`θ̈_i` at `OUT_ACCEL + i − 1`) [rad/s²].
pub const OUT_ACCEL: usize = 0;
/// Output index of `F_x` \[N\].
pub const OUT_FX: usize = 5;
/// Output index of `F_z` \[N\].
pub const OUT_FZ: usize = 6;
/// Output index of `Ḣ` [N·m].
pub const OUT_HDOT: usize = 7;
/// Output index of `p_sw,x` \[m\].
pub const OUT_SWING_X: usize = 8;
/// Output index of `p_sw,z` \[m\].
pub const OUT_SWING_Z: usize = 9;
/// Output index of `p_hip,x` \[m\].
pub const OUT_HIP_X: usize = 10;
/// Output index of `p_hip,z` \[m\].
pub const OUT_HIP_Z: usize = 11;
/// Output index of the joint power `τ_1 q̇_1` (`τ_j q̇_j` at `OUT_POWER + j − 1`) \[W\].
pub const OUT_POWER: usize = 12;
/// Inputs of the impact function `(θ_N, ω_N)`.
pub const NIMP_IN: usize = 10;
/// Outputs of the impact function: `θ̇⁺[5]`, then `Λ_x`, `Λ_z`.
pub const NIMP_OUT: usize = 7;
/// Inputs of a midpoint atom: `z_k[15], τ_m[5], z_{k+1}[15]`.
pub const NMID_IN: usize = 35;

/// Node function `(θ, ω, τ) ↦ (θ̈[5], F_x, F_z, Ḣ, p_sw,x, p_sw,z, p_hip,x, p_hip,z, τ∘q̇[5])`,
/// generic over the scalar; `None` if the mass matrix is not positive definite (non-finite
/// input).
pub fn node_function<S: Real>(model: &FiveLink, z: &[S; NZ]) -> Option<[S; NO]> {
    let (th, om, tau) = split_node_input(z);
    model.node(&th, &om, &tau).ok().map(|o| pack_outputs(&o))
}

/// `(θ, ω, τ)` of a node input `z`.
pub(super) fn split_node_input<S: Real>(z: &[S; NZ]) -> ([S; NL], [S; NL], [S; NL]) {
    (
        std::array::from_fn(|i| z[i]),
        std::array::from_fn(|i| z[NL + i]),
        std::array::from_fn(|i| z[2 * NL + i]),
    )
}

/// The node outputs in `OUT_*` order.
pub(super) fn pack_outputs<S: Real>(o: &NodeOutputs<S>) -> [S; NO] {
    let mut y = [S::from(0.0); NO];
    y[OUT_ACCEL..OUT_ACCEL + NL].copy_from_slice(&o.accel);
    y[OUT_FX] = o.grf[0];
    y[OUT_FZ] = o.grf[1];
    y[OUT_HDOT] = o.hdot;
    y[OUT_SWING_X] = o.swing_ankle[0];
    y[OUT_SWING_Z] = o.swing_ankle[1];
    y[OUT_HIP_X] = o.hip[0];
    y[OUT_HIP_Z] = o.hip[1];
    y[OUT_POWER..OUT_POWER + NL].copy_from_slice(&o.power);
    y
}

/// Impact function `(θ_N, ω_N) ↦ (θ̇⁺[5], Λ_x, Λ_z)` (before relabelling), generic over the
/// scalar; `None` if the impact system is singular.
pub fn impact_function<S: Real>(model: &FiveLink, z: &[S; NIMP_IN]) -> Option<[S; NIMP_OUT]> {
    let th: [S; NL] = std::array::from_fn(|i| z[i]);
    let om: [S; NL] = std::array::from_fn(|i| z[NL + i]);
    let imp = model.impact(&th, &om).ok()?;
    let mut y = [S::from(0.0); NIMP_OUT];
    y[..NL].copy_from_slice(&imp.rates);
    y[NL] = imp.impulse[0];
    y[NL + 1] = imp.impulse[1];
    Some(y)
}

/// The HS midpoint input `z_m = (x_m, τ_m)` of an interval of length `h` \[s\] from its end
/// nodes' inputs `zk`, `zk1` and node outputs `yk`, `yk1` (for the accelerations):
/// `x_m = (x_k + x_{k+1})/2 + (h/8)(f_k − f_{k+1})`.
pub(super) fn mid_input(
    h: f64,
    zk: &[f64; NZ],
    zk1: &[f64; NZ],
    yk: &[f64],
    yk1: &[f64],
    tau_m: &[f64; NL],
) -> [f64; NZ] {
    let c = h / 8.0;
    let mut z = [0.0; NZ];
    for i in 0..NL {
        z[i] = 0.5 * (zk[i] + zk1[i]) + c * (zk[NL + i] - zk1[NL + i]);
        z[NL + i] = 0.5 * (zk[NL + i] + zk1[NL + i]) + c * (yk[OUT_ACCEL + i] - yk1[OUT_ACCEL + i]);
        z[2 * NL + i] = tau_m[i];
    }
    z
}

/// `G = ∂z_m/∂(z_k, τ_m, z_{k+1})` (row-major 15 × 35) of [`mid_input`] from the node
/// Jacobians `jac_k`, `jac_k1` (row-major `NO × NZ`).
pub(super) fn mid_jacobian(h: f64, jac_k: &[f64], jac_k1: &[f64]) -> Vec<f64> {
    let c = h / 8.0;
    let mut g = vec![0.0; NZ * NMID_IN];
    let off1 = NZ + NL; // start of z_{k+1} among the mid inputs
    for i in 0..NL {
        // θ_m
        g[i * NMID_IN + i] = 0.5;
        g[i * NMID_IN + NL + i] = c;
        g[i * NMID_IN + off1 + i] = 0.5;
        g[i * NMID_IN + off1 + NL + i] = -c;
        // ω_m
        let r = (NL + i) * NMID_IN;
        g[r + NL + i] += 0.5;
        g[r + off1 + NL + i] += 0.5;
        for p in 0..NZ {
            g[r + p] += c * jac_k[(OUT_ACCEL + i) * NZ + p];
            g[r + off1 + p] -= c * jac_k1[(OUT_ACCEL + i) * NZ + p];
        }
        // τ_m
        g[(2 * NL + i) * NMID_IN + NZ + i] = 1.0;
    }
    g
}

/// Which function an atom group evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Node,
    Mid,
    Impact,
}

impl Kind {
    /// The three kinds, in [`Kind::index`] order.
    pub(super) const ALL: [Kind; 3] = [Kind::Node, Kind::Mid, Kind::Impact];

    pub(super) fn index(self) -> usize {
        match self {
            Kind::Node => 0,
            Kind::Mid => 1,
            Kind::Impact => 2,
        }
    }
    pub(super) fn inputs(self) -> usize {
        match self {
            Kind::Node => NZ,
            Kind::Mid => NMID_IN,
            Kind::Impact => NIMP_IN,
        }
    }
    pub(super) fn outputs(self) -> usize {
        match self {
            Kind::Node | Kind::Mid => NO,
            Kind::Impact => NIMP_OUT,
        }
    }
}

/// One atom group: a function evaluation with its input variables.
#[derive(Clone, Debug)]
pub(super) struct Group {
    pub(super) kind: Kind,
    /// Interval / node index (0 for the impact).
    pub(super) k: usize,
    pub(super) inputs: Vec<usize>,
}

/// The atom groups of one NLP, in evaluation order: nodes `0..=N`, then (HS) the midpoints
/// `0..N`, then the impact.
#[derive(Clone, Debug)]
pub(super) struct AtomGroups {
    pub(super) groups: Vec<Group>,
    /// Index of the first midpoint group.
    mid_base: usize,
    /// Index of the impact group.
    impact: usize,
}

impl AtomGroups {
    pub(super) fn new(layout: &Layout) -> Self {
        let (tr, n_int) = (&layout.tr, layout.intervals);
        let mut groups = Vec::new();
        for k in 0..=n_int {
            let s = tr.node_start(k);
            groups.push(Group {
                kind: Kind::Node,
                k,
                inputs: (s..s + NZ).collect(),
            });
        }
        let mid_base = groups.len();
        if layout.hs {
            for k in 0..n_int {
                let (a, b) = (tr.node_start(k), tr.node_start(k + 1));
                let mut inputs: Vec<usize> = (a..a + NZ).collect();
                inputs.extend(tr.mid_control(k));
                inputs.extend(b..b + NZ);
                groups.push(Group {
                    kind: Kind::Mid,
                    k,
                    inputs,
                });
            }
        }
        let impact = groups.len();
        let s = tr.node_start(n_int);
        groups.push(Group {
            kind: Kind::Impact,
            k: 0,
            inputs: (s..s + NIMP_IN).collect(),
        });
        Self {
            groups,
            mid_base,
            impact,
        }
    }

    /// The group of node `k`.
    pub(super) fn node(&self, k: usize) -> usize {
        k
    }

    /// The group of the midpoint of interval `k` (HS only).
    pub(super) fn mid(&self, k: usize) -> usize {
        self.mid_base + k
    }

    /// The impact group.
    pub(super) fn impact(&self) -> usize {
        self.impact
    }
}
