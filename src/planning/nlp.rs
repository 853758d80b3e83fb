//! The benchmark NLP (`docs/five_link_nlp.md`, Sections 3–5) as a [`stride_solvers::nlp::Nlp`].
//!
//! # Variables (Section 3)
//! Node block `z_k = (θ_k[5], ω_k[5], τ_k[5], p_k[5], n_k[5])`; trap: `w = (z_0 … z_N)`;
//! hs: `w = (z_0, m_0, z_1, …, m_{N−1}, z_N)` with midpoint blocks
//! `m_k = (τ_{m,k}[5], p_{m,k}[5], n_{m,k}[5])` (the layout of
//! [`stride_solvers::collocation::Transcription`] with 10 states, 5 controls, 10 node extras
//! and 10 midpoint extras). Bounds: `p, n ≥ 0`; everything else free.
//!
//! # Rows (Section 4, in this order)
//! 1. defects (10 per interval, `defect[k=K,θi]`, `defect[k=K,θ̇i]`);
//! 2. torso: `torso_theta3[k=0]`, `torso_omega3[k=0]`, `torso_accel[k=K]` for K = 0..N, then
//!    (hs) `torso_accel[m=K]` at the midpoints;
//! 3. boundary posture: `boundary_swing_x`, `boundary_swing_z`, `boundary_hip_x`,
//!    `boundary_hip_z`;
//! 4. periodicity: `periodic[θ1]`, `periodic[θ2]`, `periodic[θ4]`, `periodic[θ5]`,
//!    `periodic[θ̇1]` … `periodic[θ̇5]`;
//! 5. impact cone: `impact_cone_back` (`μΛ_z − Λ_x ≥ 0`), `impact_cone_front`
//!    (`μΛ_z + Λ_x ≥ 0`);
//! 6. path rows, six per point, node-major: `zmp_heel`, `zmp_toe`, `cmp_ahead`
//!    (`c F_z − Ḣ ≥ 0`), `cmp_behind` (`c F_z + Ḣ ≥ 0`), `friction_fwd` (`μF_z − F_x ≥ 0`),
//!    `friction_bwd` (`μF_z + F_x ≥ 0`), at nodes `[k=K]`, then (hs) at midpoints `[m=K]`;
//! 7. clearance `clearance[k=K]` for K = 1..N−1 (`≥ H_m` at K = N/2), then (hs)
//!    `clearance[m=K]`;
//! 8. knee ranges, two per point: `stance_knee[k=K]`, `swing_knee[k=K]` for K = 1..N−1, then
//!    (hs) at midpoints;
//! 9. work slacks `work[k=K,τj]` (five per point), then (hs) `work[m=K,τj]`.
//!
//! Within items with midpoint rows, all node rows come first, then all midpoint rows (the
//! benchmark fixes the item order and the counts; this is the order inside an item).
//!
//! # Derivatives
//! Every row is an affine combination of the variables and of *atoms*: the outputs of one of
//! three smooth functions, each evaluated on num-dual numbers:
//! * node function at `(θ_k, ω_k, τ_k)` ([`node_function`], 17 outputs);
//! * the same function at the HS midpoint `(x_{m,k}, τ_{m,k})`, a function of 35 variables
//!   through `x_m = (x_k + x_{k+1})/2 + (h/8)(f_k − f_{k+1})`;
//! * the impact map at `(θ_N, ω_N)` ([`impact_function`], 7 outputs).
//!
//! So the Jacobian is the affine part plus atom Jacobians (`DualSVec64`), and the Lagrangian
//! Hessian `Σ wᵢ∇²cᵢ` is the sum of per-node (15 × 15), per-interval (35 × 35, by the chain
//! rule through `x_m`) and impact (10 × 10) blocks of weighted atom Hessians (`Dual2SVec64`),
//! plus the constant objective Hessian. Sparsity patterns are fixed at construction: the
//! structural zeros of each atom kind are found by evaluating its derivatives at random points.

use crate::mechanics::Square;
use crate::models::five_link::{FiveLink, NodeOutputs, ANGLE_NAMES, NL, RATE_NAMES};
use crate::planning::{GaitSpec, Objective, Scheme};
use num_dual::{Dual2SVec64, DualSVec64};
use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::PI;
use stride_solvers::collocation::{self, Transcription};
use stride_solvers::nlp::Nlp;
use stride_solvers::{FlatDual, FlatDual2, Real};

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
fn split_node_input<S: Real>(z: &[S; NZ]) -> ([S; NL], [S; NL], [S; NL]) {
    (
        std::array::from_fn(|i| z[i]),
        std::array::from_fn(|i| z[NL + i]),
        std::array::from_fn(|i| z[2 * NL + i]),
    )
}

/// The node outputs in `OUT_*` order.
fn pack_outputs<S: Real>(o: &NodeOutputs<S>) -> [S; NO] {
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

/// Packed upper-triangle length of the node Hessian (15 × 15).
const NZ_PACKED: usize = NZ * (NZ + 1) / 2;
/// Packed upper-triangle length of the impact Hessian (10 × 10).
const NIMP_PACKED: usize = NIMP_IN * (NIMP_IN + 1) / 2;

/// The weighted node Lagrangian of the adjoint Hessian (module documentation),
/// `ℒ(z, a) = Σ_o w_o y_o(z, a) − μᵀ(D(θ) a + h(θ, ω) − B τ)`, with the accelerations `a`
/// given rather than solved and `μ` the adjoint of the equations of motion.
fn node_lagrangian<S: Real>(
    model: &FiveLink,
    z: &[S; NZ],
    accel: &[S; NL],
    mu: &[f64; NL],
    w: &[f64; NO],
) -> S {
    let (th, om, tau) = split_node_input(z);
    let mu = mu.map(S::from);
    let (out, work) = model.motion_and_residual_work(&th, &om, &tau, accel, &mu);
    let y = pack_outputs(&out);
    let mut l = -work;
    for (o, &wo) in w.iter().enumerate() {
        if wo != 0.0 {
            l += y[o] * wo;
        }
    }
    l
}

/// Gradient `Jᵀw` and Hessian (full, row-major `NZ × NZ`) of the weighted node outputs
/// `L(z) = wᵀ y(z)` at `z0`, by the adjoint form: `μ = D⁻¹ ∂ℒ/∂a` from one first-order pass in
/// the accelerations, then one [`FlatDual2`] pass of `ℒ(z, a₀ + A (z − z₀))`, where `a₀` and
/// `A = ∂a/∂z` are the accelerations and their Jacobian at `z0` (`y0`, `jac0`: the node
/// function's value and row-major Jacobian there). `None` if `D` is not positive definite.
fn node_hessian_adjoint(
    model: &FiveLink,
    z0: &[f64; NZ],
    y0: &[f64],
    jac0: &[f64],
    w: &[f64; NO],
) -> Option<([f64; NZ], Vec<f64>)> {
    let (th, om, _) = split_node_input(z0);
    let a0: [f64; NL] = std::array::from_fn(|i| y0[OUT_ACCEL + i]);
    // ∂Φ/∂a with z fixed (Φ = wᵀy, the residual term vanishes at μ = 0).
    let zc: [FlatDual<NL>; NZ] = z0.map(FlatDual::constant);
    let ad: [FlatDual<NL>; NL] = std::array::from_fn(|i| FlatDual::variable(a0[i], i));
    let phi_a = node_lagrangian(model, &zc, &ad, &[0.0; NL], w).eps;
    let (mass, _) = model.dynamics(&th, &om);
    let mut chol = Square::<f64, NL> { n: NL, a: mass };
    chol.cholesky_in_place().ok()?;
    let mut mu = phi_a;
    chol.cholesky_solve(&mut mu);
    type H = FlatDual2<NZ, NZ_PACKED>;
    let zd: [H; NZ] = std::array::from_fn(|i| H::variable(z0[i], i));
    let ad: [H; NL] = std::array::from_fn(|i| {
        let row = &jac0[(OUT_ACCEL + i) * NZ..(OUT_ACCEL + i + 1) * NZ];
        H::affine(a0[i], std::array::from_fn(|p| row[p]))
    });
    let l = node_lagrangian(model, &zd, &ad, &mu, w);
    let mut hess = vec![0.0; NZ * NZ];
    for p in 0..NZ {
        for q in 0..NZ {
            hess[p * NZ + q] = l.hessian(p, q);
        }
    }
    Some((l.grad, hess))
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

/// Value, Jacobian (row-major `nout × nin`) and optionally per-output Hessians
/// (`nout × nin × nin`, row-major) of a vector function.
#[derive(Clone, Debug, Default)]
struct Derivs {
    val: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
}

/// First-order evaluation with [`FlatDual`].
fn first_order_flat<const N: usize, const M: usize>(
    x: &[f64],
    f: impl Fn(&[FlatDual<N>; N]) -> Option<[FlatDual<N>; M]>,
) -> Option<Derivs> {
    let xd: [FlatDual<N>; N] = std::array::from_fn(|i| FlatDual::variable(x[i], i));
    let y = f(&xd)?;
    let mut out = Derivs {
        val: vec![0.0; M],
        jac: vec![0.0; M * N],
        hess: Vec::new(),
    };
    for (o, v) in y.iter().enumerate() {
        out.val[o] = v.re;
        out.jac[o * N..(o + 1) * N].copy_from_slice(&v.eps);
    }
    Some(out)
}

/// Hessian (full, row-major `NIMP_IN × NIMP_IN`) of the weighted impact outputs `wᵀ y(z)` by
/// one [`FlatDual2`] pass of the weighted sum.
fn impact_hessian_flat(model: &FiveLink, z: &[f64; NIMP_IN], w: &[f64]) -> Option<Vec<f64>> {
    type H = FlatDual2<NIMP_IN, NIMP_PACKED>;
    let zd: [H; NIMP_IN] = std::array::from_fn(|i| H::variable(z[i], i));
    let y = impact_function(model, &zd)?;
    let mut l = H::constant(0.0);
    for (yo, &wo) in y.iter().zip(w) {
        if wo != 0.0 {
            l += *yo * wo;
        }
    }
    let mut hess = vec![0.0; NIMP_IN * NIMP_IN];
    for p in 0..NIMP_IN {
        for q in 0..NIMP_IN {
            hess[p * NIMP_IN + q] = l.hessian(p, q);
        }
    }
    Some(hess)
}

/// First-order evaluation with `DualSVec64<N>`.
fn first_order<const N: usize, const M: usize>(
    x: &[f64],
    f: impl Fn(&[DualSVec64<N>; N]) -> Option<[DualSVec64<N>; M]>,
) -> Option<Derivs> {
    let xd: [DualSVec64<N>; N] = std::array::from_fn(|i| DualSVec64::from_re(x[i]).derivative(i));
    let y = f(&xd)?;
    let mut out = Derivs {
        val: vec![0.0; M],
        jac: vec![0.0; M * N],
        hess: Vec::new(),
    };
    for (o, v) in y.iter().enumerate() {
        out.val[o] = v.re;
        if let Some(g) = &v.eps.0 {
            out.jac[o * N..(o + 1) * N].copy_from_slice(g.as_slice());
        }
    }
    Some(out)
}

/// Second-order evaluation with `Dual2SVec64<N>`.
fn second_order<const N: usize, const M: usize>(
    x: &[f64],
    f: impl Fn(&[Dual2SVec64<N>; N]) -> Option<[Dual2SVec64<N>; M]>,
) -> Option<Derivs> {
    let xd: [Dual2SVec64<N>; N] = std::array::from_fn(|i| Dual2SVec64::from_re(x[i]).derivative(i));
    let y = f(&xd)?;
    let mut out = Derivs {
        val: vec![0.0; M],
        jac: vec![0.0; M * N],
        hess: vec![0.0; M * N * N],
    };
    for (o, v) in y.iter().enumerate() {
        out.val[o] = v.re;
        if let Some(g) = &v.v1.0 {
            // A 1 × N row: its column-major storage is the gradient in order.
            out.jac[o * N..(o + 1) * N].copy_from_slice(g.as_slice());
        }
        if let Some(h) = &v.v2.0 {
            // Column-major storage of a symmetric matrix: same as row-major.
            out.hess[o * N * N..(o + 1) * N * N].copy_from_slice(h.as_slice());
        }
    }
    Some(out)
}

/// How [`GaitNlp`] computes its Jacobian and Lagrangian Hessian. Both give the same numbers
/// to round-off (tested); only their cost differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DerivativePath {
    /// Per group: Jacobians on [`FlatDual`], the weighted Hessian of each node and midpoint by
    /// the adjoint form on [`FlatDual2`] (no linear solve inside the second-order pass), the
    /// impact's weighted Hessian by one [`FlatDual2`] pass of its weighted outputs.
    #[default]
    Staged,
    /// Per group: Jacobians on `DualSVec64`, every output's Hessian on `Dual2SVec64` through
    /// the whole node function (Cholesky solve included), then weighted: the first
    /// implementation, kept as a test oracle and bench alternative.
    Dense,
}

/// Which function an atom group evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Node,
    Mid,
    Impact,
}

impl Kind {
    fn index(self) -> usize {
        match self {
            Kind::Node => 0,
            Kind::Mid => 1,
            Kind::Impact => 2,
        }
    }
    fn inputs(self) -> usize {
        match self {
            Kind::Node => NZ,
            Kind::Mid => NMID_IN,
            Kind::Impact => NIMP_IN,
        }
    }
    fn outputs(self) -> usize {
        match self {
            Kind::Node | Kind::Mid => NO,
            Kind::Impact => NIMP_OUT,
        }
    }
}

/// One atom group: a function evaluation with its input variables.
#[derive(Clone, Debug)]
struct Group {
    kind: Kind,
    /// Interval / node index (0 for the impact).
    k: usize,
    inputs: Vec<usize>,
}

/// An affine row `lo ≤ constant + Σ lin + Σ coef·atom ≤ hi`.
#[derive(Clone, Debug)]
struct RowDef {
    name: String,
    lo: f64,
    hi: f64,
    constant: f64,
    lin: Vec<(usize, f64)>,
    /// `(group, output, coefficient)`.
    atoms: Vec<(usize, usize, f64)>,
}

/// One term of a Jacobian value.
#[derive(Clone, Copy, Debug)]
enum Contrib {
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

/// Structural sparsity of one atom kind: Jacobian `[output][input]`, Hessian lower triangle
/// `(p, q)` with `p ≥ q` in local input order.
#[derive(Clone, Debug)]
struct Mask {
    jac: Vec<Vec<bool>>,
    hess: Vec<(usize, usize)>,
}

/// Cached evaluation at one point.
#[derive(Clone, Debug, Default)]
struct Cache {
    x: Vec<f64>,
    /// 0: nothing, 1: values, 2: values and Jacobians.
    level: u8,
    ok: bool,
    groups: Vec<Derivs>,
    /// Midpoint inputs `z_m` and `G = ∂z_m/∂(mid inputs)` (row-major 15 × 35), per interval.
    mid_point: Vec<[f64; NZ]>,
    mid_g: Vec<Vec<f64>>,
    /// Node-function value and Jacobian (in `z_m`) at each midpoint (level 2).
    mid_inner: Vec<Derivs>,
}

/// The benchmark gait-planning NLP (see the [module documentation](self)).
#[derive(Debug)]
pub struct GaitNlp {
    spec: GaitSpec,
    tr: Transcription,
    h: f64,
    groups: Vec<Group>,
    rows: Vec<RowDef>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    obj_lin: Vec<(usize, f64)>,
    /// Objective Hessian, lower triangle `(i, j, value)` with `i ≥ j` (constant).
    obj_hess: Vec<(usize, usize, f64)>,
    jac_pattern: Vec<(usize, usize)>,
    jac_contrib: Vec<Contrib>,
    hess_pattern: Vec<(usize, usize)>,
    /// Per group: `(p, q, slot)` of its Hessian entries.
    group_hess_slots: Vec<Vec<(usize, usize, usize)>>,
    obj_hess_slots: Vec<(usize, f64)>,
    derivatives: DerivativePath,
    cache: RefCell<Cache>,
}

/// Tiny deterministic generator for the structural probes.
struct Probe(u64);

impl Probe {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

impl GaitNlp {
    /// Builds the NLP: layout, rows, bounds, objective and derivative patterns. Fails (with the
    /// field name) only for an invalid specification.
    pub fn new(spec: GaitSpec) -> Result<Self, (String, String)> {
        spec.validate()?;
        let n_int = spec.intervals;
        let scheme = match spec.scheme {
            Scheme::Trap => collocation::Scheme::Trapezoidal,
            Scheme::Hs => collocation::Scheme::HermiteSimpson,
        };
        let tr = Transcription::new(scheme, 2 * NL, NL, n_int).with_extras(2 * NL, 2 * NL);
        let h = spec.h();
        let hs = spec.scheme == Scheme::Hs;

        // Atom groups: nodes, midpoints, impact.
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
        if hs {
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
        {
            let s = tr.node_start(n_int);
            groups.push(Group {
                kind: Kind::Impact,
                k: 0,
                inputs: (s..s + NIMP_IN).collect(),
            });
        }
        let node = |k: usize| k;
        let mid = |k: usize| mid_base + k;

        // Variable indices.
        let th = |k: usize, i: usize| tr.state(k).start + i;
        let om = |k: usize, i: usize| tr.state(k).start + NL + i;
        let tau = |k: usize, j: usize| tr.control(k).start + j;
        let pv = |k: usize, j: usize| tr.node_extras(k).start + j;
        let nv = |k: usize, j: usize| tr.node_extras(k).start + NL + j;
        let taum = |k: usize, j: usize| tr.mid_control(k).start + j;
        let pm = |k: usize, j: usize| tr.mid_extras(k).start + j;
        let nm = |k: usize, j: usize| tr.mid_extras(k).start + NL + j;

        let mut rows: Vec<RowDef> = Vec::new();
        let eq = |name: String, constant: f64, lin: Vec<(usize, f64)>, atoms| RowDef {
            name,
            lo: 0.0,
            hi: 0.0,
            constant,
            lin,
            atoms,
        };
        let geq = |name: String, lo: f64, lin: Vec<(usize, f64)>, atoms| RowDef {
            name,
            lo,
            hi: f64::INFINITY,
            constant: 0.0,
            lin,
            atoms,
        };

        // 1. Defects.
        for k in 0..n_int {
            for i in 0..NL {
                let mut lin = vec![(th(k + 1, i), 1.0), (th(k, i), -1.0)];
                lin.push((om(k, i), -h / 2.0));
                lin.push((om(k + 1, i), -h / 2.0));
                let atoms = if hs {
                    let c = h * h / 12.0;
                    vec![
                        (node(k), OUT_ACCEL + i, -c),
                        (node(k + 1), OUT_ACCEL + i, c),
                    ]
                } else {
                    Vec::new()
                };
                rows.push(eq(
                    format!("defect[k={k},{}]", ANGLE_NAMES[i]),
                    0.0,
                    lin,
                    atoms,
                ));
            }
            for j in 0..NL {
                let lin = vec![(om(k + 1, j), 1.0), (om(k, j), -1.0)];
                let atoms = if hs {
                    vec![
                        (node(k), OUT_ACCEL + j, -h / 6.0),
                        (mid(k), OUT_ACCEL + j, -4.0 * h / 6.0),
                        (node(k + 1), OUT_ACCEL + j, -h / 6.0),
                    ]
                } else {
                    vec![
                        (node(k), OUT_ACCEL + j, -h / 2.0),
                        (node(k + 1), OUT_ACCEL + j, -h / 2.0),
                    ]
                };
                rows.push(eq(
                    format!("defect[k={k},{}]", RATE_NAMES[j]),
                    0.0,
                    lin,
                    atoms,
                ));
            }
        }
        // 2. Torso upright.
        rows.push(eq(
            "torso_theta3[k=0]".into(),
            0.0,
            vec![(th(0, 2), 1.0)],
            vec![],
        ));
        rows.push(eq(
            "torso_omega3[k=0]".into(),
            0.0,
            vec![(om(0, 2), 1.0)],
            vec![],
        ));
        for k in 0..=n_int {
            rows.push(eq(
                format!("torso_accel[k={k}]"),
                0.0,
                vec![],
                vec![(node(k), OUT_ACCEL + 2, 1.0)],
            ));
        }
        if hs {
            for k in 0..n_int {
                rows.push(eq(
                    format!("torso_accel[m={k}]"),
                    0.0,
                    vec![],
                    vec![(mid(k), OUT_ACCEL + 2, 1.0)],
                ));
            }
        }
        // 3. Boundary posture at t = 0.
        let sl = spec.step_length;
        for (name, out, target) in [
            ("boundary_swing_x", OUT_SWING_X, -sl),
            ("boundary_swing_z", OUT_SWING_Z, 0.0),
            ("boundary_hip_x", OUT_HIP_X, -sl / 2.0),
            ("boundary_hip_z", OUT_HIP_Z, spec.hip_height),
        ] {
            rows.push(eq(name.into(), -target, vec![], vec![(node(0), out, 1.0)]));
        }
        // 4. Periodicity through impact and relabelling.
        for (i, src, shift) in [(0, 4, PI), (1, 3, PI), (3, 1, -PI), (4, 0, -PI)] {
            rows.push(eq(
                format!("periodic[{}]", ANGLE_NAMES[i]),
                -shift,
                vec![(th(0, i), 1.0), (th(n_int, src), -1.0)],
                vec![],
            ));
        }
        for i in 0..NL {
            rows.push(eq(
                format!("periodic[{}]", RATE_NAMES[i]),
                0.0,
                vec![(om(0, i), 1.0)],
                vec![(impact, NL - 1 - i, -1.0)],
            ));
        }
        // 5. Impact admissibility.
        let mu = spec.impact_friction;
        rows.push(geq(
            "impact_cone_back".into(),
            0.0,
            vec![],
            vec![(impact, NL + 1, mu), (impact, NL, -1.0)],
        ));
        rows.push(geq(
            "impact_cone_front".into(),
            0.0,
            vec![],
            vec![(impact, NL + 1, mu), (impact, NL, 1.0)],
        ));
        // 6. Path constraints.
        let model = &spec.model;
        let c_cmp = spec.cmp_ratio * model.foot_length();
        let fr = spec.friction;
        let path_rows = |label: String, g: usize, tau1: usize| -> Vec<RowDef> {
            vec![
                geq(
                    format!("zmp_heel[{label}]"),
                    0.0,
                    vec![(tau1, -1.0)],
                    vec![(g, OUT_FZ, model.heel)],
                ),
                geq(
                    format!("zmp_toe[{label}]"),
                    0.0,
                    vec![(tau1, 1.0)],
                    vec![(g, OUT_FZ, model.toe)],
                ),
                geq(
                    format!("cmp_ahead[{label}]"),
                    0.0,
                    vec![],
                    vec![(g, OUT_FZ, c_cmp), (g, OUT_HDOT, -1.0)],
                ),
                geq(
                    format!("cmp_behind[{label}]"),
                    0.0,
                    vec![],
                    vec![(g, OUT_FZ, c_cmp), (g, OUT_HDOT, 1.0)],
                ),
                geq(
                    format!("friction_fwd[{label}]"),
                    0.0,
                    vec![],
                    vec![(g, OUT_FZ, fr), (g, OUT_FX, -1.0)],
                ),
                geq(
                    format!("friction_bwd[{label}]"),
                    0.0,
                    vec![],
                    vec![(g, OUT_FZ, fr), (g, OUT_FX, 1.0)],
                ),
            ]
        };
        for k in 0..=n_int {
            rows.extend(path_rows(format!("k={k}"), node(k), tau(k, 0)));
        }
        if hs {
            for k in 0..n_int {
                rows.extend(path_rows(format!("m={k}"), mid(k), taum(k, 0)));
            }
        }
        // 7. Swing-ankle clearance.
        let floor = |t: f64| match &spec.clearance_profile {
            Some(p) => p.fraction * spec.clearance * (PI * t / spec.period).sin(),
            None => 0.0,
        };
        for k in 1..n_int {
            let lo = if 2 * k == n_int {
                spec.clearance
            } else {
                floor(k as f64 * h)
            };
            rows.push(geq(
                format!("clearance[k={k}]"),
                lo,
                vec![],
                vec![(node(k), OUT_SWING_Z, 1.0)],
            ));
        }
        if hs {
            for k in 0..n_int {
                rows.push(geq(
                    format!("clearance[m={k}]"),
                    floor((k as f64 + 0.5) * h),
                    vec![],
                    vec![(mid(k), OUT_SWING_Z, 1.0)],
                ));
            }
        }
        // 8. Knee ranges.
        let range = |name: String, lin: Vec<(usize, f64)>| RowDef {
            name,
            lo: 0.0,
            hi: spec.knee_max,
            constant: 0.0,
            lin,
            atoms: vec![],
        };
        for k in 1..n_int {
            rows.push(range(
                format!("stance_knee[k={k}]"),
                vec![(th(k, 0), 1.0), (th(k, 1), -1.0)],
            ));
            rows.push(range(
                format!("swing_knee[k={k}]"),
                vec![(th(k, 4), 1.0), (th(k, 3), -1.0)],
            ));
        }
        if hs {
            // θ_m = (θ_k + θ_{k+1})/2 + (h/8)(ω_k − ω_{k+1}), linear in w.
            let mid_angle = |k: usize, i: usize, s: f64| {
                vec![
                    (th(k, i), 0.5 * s),
                    (th(k + 1, i), 0.5 * s),
                    (om(k, i), h / 8.0 * s),
                    (om(k + 1, i), -h / 8.0 * s),
                ]
            };
            for k in 0..n_int {
                let mut lin = mid_angle(k, 0, 1.0);
                lin.extend(mid_angle(k, 1, -1.0));
                rows.push(range(format!("stance_knee[m={k}]"), lin));
                let mut lin = mid_angle(k, 4, 1.0);
                lin.extend(mid_angle(k, 3, -1.0));
                rows.push(range(format!("swing_knee[m={k}]"), lin));
            }
        }
        // 9. Work slacks.
        for k in 0..=n_int {
            for j in 0..NL {
                rows.push(eq(
                    format!("work[k={k},τ{}]", j + 1),
                    0.0,
                    vec![(pv(k, j), 1.0), (nv(k, j), -1.0)],
                    vec![(node(k), OUT_POWER + j, -1.0)],
                ));
            }
        }
        if hs {
            for k in 0..n_int {
                for j in 0..NL {
                    rows.push(eq(
                        format!("work[m={k},τ{}]", j + 1),
                        0.0,
                        vec![(pm(k, j), 1.0), (nm(k, j), -1.0)],
                        vec![(mid(k), OUT_POWER + j, -1.0)],
                    ));
                }
            }
        }

        // Bounds.
        let n = tr.num_variables();
        let mut xl = vec![f64::NEG_INFINITY; n];
        let xu = vec![f64::INFINITY; n];
        for k in 0..=n_int {
            for j in 0..NL {
                xl[pv(k, j)] = 0.0;
                xl[nv(k, j)] = 0.0;
            }
        }
        if hs {
            for k in 0..n_int {
                for j in 0..NL {
                    xl[pm(k, j)] = 0.0;
                    xl[nm(k, j)] = 0.0;
                }
            }
        }

        // Objective.
        let scale = 1.0 / (model.weight() * spec.distance());
        let (node_q, mid_q) = tr
            .quadrature_weights(&vec![h; n_int])
            .map_err(|e| ("nodes".to_string(), e.to_string()))?;
        let (work_w, tau_w) = match spec.objective {
            Objective::Cot => (1.0, spec.eps_tau),
            Objective::Torque2 => (super::TORQUE2_WORK_WEIGHT, 1.0),
        };
        let mut obj_lin = Vec::new();
        let mut quad: HashMap<(usize, usize), f64> = HashMap::new();
        let mut add_q = |i: usize, j: usize, v: f64| {
            *quad.entry((i.max(j), i.min(j))).or_insert(0.0) += v;
        };
        for (k, &q) in node_q.iter().enumerate() {
            for j in 0..NL {
                obj_lin.push((pv(k, j), scale * q * work_w));
                obj_lin.push((nv(k, j), scale * q * work_w));
                add_q(tau(k, j), tau(k, j), 2.0 * scale * q * tau_w);
            }
        }
        for (k, &q) in mid_q.iter().enumerate() {
            for j in 0..NL {
                obj_lin.push((pm(k, j), scale * q * work_w));
                obj_lin.push((nm(k, j), scale * q * work_w));
                add_q(taum(k, j), taum(k, j), 2.0 * scale * q * tau_w);
            }
        }
        let c = scale * spec.eps_rate / h;
        for k in 0..n_int {
            for j in 0..NL {
                let (a, b) = (tau(k, j), tau(k + 1, j));
                add_q(a, a, 2.0 * c);
                add_q(b, b, 2.0 * c);
                add_q(b, a, -2.0 * c);
                if hs {
                    // (4/3)‖τ_k − 2τ_m + τ_{k+1}‖².
                    let m = taum(k, j);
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
        let mut obj_hess: Vec<(usize, usize, f64)> =
            quad.into_iter().map(|((i, j), v)| (i, j, v)).collect();
        obj_hess.sort_by_key(|e| (e.0, e.1));

        let mut nlp = Self {
            spec,
            tr,
            h,
            groups,
            rows,
            xl,
            xu,
            obj_lin,
            obj_hess,
            jac_pattern: Vec::new(),
            jac_contrib: Vec::new(),
            hess_pattern: Vec::new(),
            group_hess_slots: Vec::new(),
            obj_hess_slots: Vec::new(),
            derivatives: DerivativePath::default(),
            cache: RefCell::new(Cache::default()),
        };
        nlp.build_patterns();
        Ok(nlp)
    }

    /// The same NLP computing its derivatives by `path`.
    pub fn with_derivatives(mut self, path: DerivativePath) -> Self {
        self.derivatives = path;
        *self.cache.get_mut() = Cache::default();
        self
    }

    /// The derivative path in use.
    pub fn derivatives(&self) -> DerivativePath {
        self.derivatives
    }

    /// The specification.
    pub fn spec(&self) -> &GaitSpec {
        &self.spec
    }

    /// The variable layout.
    pub fn transcription(&self) -> &Transcription {
        &self.tr
    }

    /// Interval length `h` \[s\].
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Number of variables.
    pub fn num_variables(&self) -> usize {
        self.tr.num_variables()
    }

    /// Number of constraint rows.
    pub fn num_rows(&self) -> usize {
        self.rows.len()
    }

    /// Number of equality rows.
    pub fn num_equalities(&self) -> usize {
        self.rows.iter().filter(|r| r.lo == r.hi).count()
    }

    /// Row names, in row order.
    pub fn row_names(&self) -> Vec<&str> {
        self.rows.iter().map(|r| r.name.as_str()).collect()
    }

    /// Index of `θ_{k,i}` (i = 0..5) in `w`.
    pub fn theta(&self, k: usize, i: usize) -> usize {
        self.tr.state(k).start + i
    }
    /// Index of `ω_{k,i}`.
    pub fn omega(&self, k: usize, i: usize) -> usize {
        self.tr.state(k).start + NL + i
    }
    /// Index of `τ_{k,j}`.
    pub fn tau(&self, k: usize, j: usize) -> usize {
        self.tr.control(k).start + j
    }
    /// Index of `p_{k,j}`.
    pub fn pos_work(&self, k: usize, j: usize) -> usize {
        self.tr.node_extras(k).start + j
    }
    /// Index of `n_{k,j}`.
    pub fn neg_work(&self, k: usize, j: usize) -> usize {
        self.tr.node_extras(k).start + NL + j
    }
    /// Index of `τ_{m,k,j}` (HS only).
    pub fn tau_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_control(k).start + j
    }
    /// Index of `p_{m,k,j}` (HS only).
    pub fn pos_work_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_extras(k).start + j
    }
    /// Index of `n_{m,k,j}` (HS only).
    pub fn neg_work_mid(&self, k: usize, j: usize) -> usize {
        self.tr.mid_extras(k).start + NL + j
    }

    /// `(θ, ω, τ)` of node k.
    pub fn node_input(&self, w: &[f64], k: usize) -> [f64; NZ] {
        let s = self.tr.node_start(k);
        std::array::from_fn(|i| w[s + i])
    }

    /// Node-function outputs at every node, `None` if an evaluation failed.
    pub fn node_outputs(&self, w: &[f64]) -> Option<Vec<[f64; NO]>> {
        (0..=self.spec.intervals)
            .map(|k| node_function(&self.spec.model, &self.node_input(w, k)))
            .collect()
    }

    /// HS midpoint inputs `(x_m, τ_m)` and node-function outputs there, per interval (empty
    /// for trap).
    pub fn mid_outputs(&self, w: &[f64]) -> Option<Vec<([f64; NZ], [f64; NO])>> {
        if self.spec.scheme != Scheme::Hs {
            return Some(Vec::new());
        }
        let nodes = self.node_outputs(w)?;
        (0..self.spec.intervals)
            .map(|k| {
                let z = self.mid_input(w, k, &nodes[k], &nodes[k + 1]);
                node_function(&self.spec.model, &z).map(|y| (z, y))
            })
            .collect()
    }

    /// Impact outputs `(θ̇⁺[5], Λ_x, Λ_z)` at the last node.
    pub fn impact_outputs(&self, w: &[f64]) -> Option<[f64; NIMP_OUT]> {
        let s = self.tr.node_start(self.spec.intervals);
        let z: [f64; NIMP_IN] = std::array::from_fn(|i| w[s + i]);
        impact_function(&self.spec.model, &z)
    }

    /// `z_m = (x_m, τ_m)` of interval k from the node outputs (accelerations) of its ends.
    fn mid_input(&self, w: &[f64], k: usize, yk: &[f64], yk1: &[f64]) -> [f64; NZ] {
        let (zk, zk1) = (self.node_input(w, k), self.node_input(w, k + 1));
        let c = self.h / 8.0;
        let mut z = [0.0; NZ];
        for i in 0..NL {
            z[i] = 0.5 * (zk[i] + zk1[i]) + c * (zk[NL + i] - zk1[NL + i]);
            z[NL + i] =
                0.5 * (zk[NL + i] + zk1[NL + i]) + c * (yk[OUT_ACCEL + i] - yk1[OUT_ACCEL + i]);
            z[2 * NL + i] = w[self.tau_mid(k, i)];
        }
        z
    }

    /// `G = ∂z_m/∂(z_k, τ_m, z_{k+1})` (row-major 15 × 35) from the node Jacobians.
    fn mid_g(&self, jac_k: &[f64], jac_k1: &[f64]) -> Vec<f64> {
        let c = self.h / 8.0;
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

    /// Evaluates all groups at `x` to `level` (1: values, 2: with Jacobians).
    fn evaluate(&self, x: &[f64], level: u8) {
        let mut cache = self.cache.borrow_mut();
        if cache.level >= level && cache.x == x {
            return;
        }
        let model = &self.spec.model;
        let n_int = self.spec.intervals;
        let dense = self.derivatives == DerivativePath::Dense;
        let node_jac = |z: &[f64; NZ]| {
            if dense {
                first_order::<NZ, NO>(z, |z| node_function(model, z))
            } else {
                first_order_flat::<NZ, NO>(z, |z| node_function(model, z))
            }
        };
        let values = |v: Option<[f64; NO]>| {
            v.map(|v| Derivs {
                val: v.to_vec(),
                ..Derivs::default()
            })
        };
        let mut groups = vec![Derivs::default(); self.groups.len()];
        let mut ok = true;
        let mut mid_point = Vec::new();
        let mut mid_g = Vec::new();
        let mut mid_inner = Vec::new();
        for (gi, g) in self.groups.iter().enumerate() {
            if !ok {
                break;
            }
            let res = match g.kind {
                Kind::Node => {
                    let z = self.node_input(x, g.k);
                    if level >= 2 {
                        node_jac(&z)
                    } else {
                        values(node_function(model, &z))
                    }
                }
                Kind::Mid => {
                    let k = g.k;
                    let zm = self.mid_input(x, k, &groups[k].val, &groups[k + 1].val);
                    mid_point.push(zm);
                    if level >= 2 {
                        let gm = self.mid_g(&groups[k].jac, &groups[k + 1].jac);
                        let inner = node_jac(&zm);
                        let out = inner.as_ref().map(|d| Derivs {
                            val: d.val.clone(),
                            jac: matmul(&d.jac, &gm, NO, NZ, NMID_IN),
                            hess: Vec::new(),
                        });
                        mid_g.push(gm);
                        mid_inner.push(inner.unwrap_or_default());
                        out
                    } else {
                        values(node_function(model, &zm))
                    }
                }
                Kind::Impact => {
                    let s = self.tr.node_start(n_int);
                    let z: [f64; NIMP_IN] = std::array::from_fn(|i| x[s + i]);
                    if level < 2 {
                        impact_function(model, &z).map(|v| Derivs {
                            val: v.to_vec(),
                            ..Derivs::default()
                        })
                    } else if dense {
                        first_order::<NIMP_IN, NIMP_OUT>(&z, |z| impact_function(model, z))
                    } else {
                        first_order_flat::<NIMP_IN, NIMP_OUT>(&z, |z| impact_function(model, z))
                    }
                }
            };
            match res {
                Some(d) if d.val.iter().all(|v| v.is_finite()) => groups[gi] = d,
                _ => ok = false,
            }
        }
        *cache = Cache {
            x: x.to_vec(),
            level,
            ok,
            groups,
            mid_point,
            mid_g,
            mid_inner,
        };
    }

    /// Gradient `Jᵀw` and Hessian (full, row-major) of the weighted node function `wᵀ y(z)` at
    /// `z` with value and Jacobian `d` there, by the NLP's [`DerivativePath`].
    fn weighted_node_hessian(
        &self,
        z: &[f64; NZ],
        d: &Derivs,
        w: &[f64],
    ) -> Option<([f64; NZ], Vec<f64>)> {
        let model = &self.spec.model;
        match self.derivatives {
            DerivativePath::Staged => {
                let w: [f64; NO] = std::array::from_fn(|o| w[o]);
                node_hessian_adjoint(model, z, &d.val, &d.jac, &w)
            }
            DerivativePath::Dense => {
                let d = second_order::<NZ, NO>(z, |z| node_function(model, z))?;
                Some(weighted_sum::<NZ>(&d, w))
            }
        }
    }

    /// Hessian (full, row-major) of the weighted impact outputs `wᵀ y(z)`.
    fn weighted_impact_hessian(&self, z: &[f64; NIMP_IN], w: &[f64]) -> Option<Vec<f64>> {
        let model = &self.spec.model;
        match self.derivatives {
            DerivativePath::Staged => impact_hessian_flat(model, z, w),
            DerivativePath::Dense => {
                let d = second_order::<NIMP_IN, NIMP_OUT>(z, |z| impact_function(model, z))?;
                Some(weighted_sum::<NIMP_IN>(&d, w).1)
            }
        }
    }

    /// Per-kind structural masks from derivatives at random points.
    fn probe_masks(&self) -> [Mask; 3] {
        let model = &self.spec.model;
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
        let mut masks: [Mask; 3] = std::array::from_fn(|k| {
            let kind = [Kind::Node, Kind::Mid, Kind::Impact][k];
            Mask {
                jac: vec![vec![false; kind.inputs()]; kind.outputs()],
                hess: Vec::new(),
            }
        });
        let mut hess_sets: [Vec<Vec<bool>>; 3] = std::array::from_fn(|k| {
            let n = [NZ, NMID_IN, NIMP_IN][k];
            vec![vec![false; n]; n]
        });
        let mark = |mask: &mut Mask, set: &mut Vec<Vec<bool>>, d: &Derivs, nin: usize| {
            for (o, row) in mask.jac.iter_mut().enumerate() {
                for (p, flag) in row.iter_mut().enumerate() {
                    if d.jac[o * nin + p] != 0.0 {
                        *flag = true;
                    }
                }
            }
            if !d.hess.is_empty() {
                let nout = mask.jac.len();
                for o in 0..nout {
                    for p in 0..nin {
                        for q in 0..=p {
                            if d.hess[o * nin * nin + p * nin + q] != 0.0 {
                                set[p][q] = true;
                            }
                        }
                    }
                }
            }
        };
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
            mark(&mut masks[0], &mut hess_sets[0], &dk, NZ);
            // Midpoint with random output weights.
            let c = self.h / 8.0;
            let mut zm = [0.0; NZ];
            for i in 0..NL {
                zm[i] = 0.5 * (zk[i] + zk1[i]) + c * (zk[NL + i] - zk1[NL + i]);
                zm[NL + i] = 0.5 * (zk[NL + i] + zk1[NL + i])
                    + c * (dk.val[OUT_ACCEL + i] - dk1.val[OUT_ACCEL + i]);
                zm[2 * NL + i] = tm[i];
            }
            let gm = self.mid_g(&dk.jac, &dk1.jac);
            if let Some(dm) = second_order::<NZ, NO>(&zm, |z| node_function(model, z)) {
                let jac = matmul(&dm.jac, &gm, NO, NZ, NMID_IN);
                let mut hess = vec![0.0; NO * NMID_IN * NMID_IN];
                for o in 0..NO {
                    let hm = &dm.hess[o * NZ * NZ..(o + 1) * NZ * NZ];
                    let full = congruence(hm, &gm, NZ, NMID_IN);
                    hess[o * NMID_IN * NMID_IN..(o + 1) * NMID_IN * NMID_IN].copy_from_slice(&full);
                }
                let d = Derivs {
                    val: dm.val,
                    jac,
                    hess,
                };
                mark(&mut masks[1], &mut hess_sets[1], &d, NMID_IN);
            }
            let zi: [f64; NIMP_IN] = std::array::from_fn(|i| zk[i]);
            if let Some(di) = second_order::<NIMP_IN, NIMP_OUT>(&zi, |z| impact_function(model, z))
            {
                mark(&mut masks[2], &mut hess_sets[2], &di, NIMP_IN);
            }
        }
        for (mask, set) in masks.iter_mut().zip(&hess_sets) {
            for (p, row) in set.iter().enumerate() {
                for (q, &flag) in row.iter().enumerate().take(p + 1) {
                    if flag {
                        mask.hess.push((p, q));
                    }
                }
            }
        }
        masks
    }

    /// Builds the Jacobian and Hessian patterns and their value maps.
    fn build_patterns(&mut self) {
        let masks = self.probe_masks();
        // Jacobian.
        let mut pattern = Vec::new();
        let mut contrib = Vec::new();
        for (i, row) in self.rows.iter().enumerate() {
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
                let group = &self.groups[g];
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
        self.jac_pattern = pattern;
        self.jac_contrib = contrib;

        // Hessian.
        let mut slots: HashMap<(usize, usize), usize> = HashMap::new();
        let mut hpat: Vec<(usize, usize)> = Vec::new();
        let mut slot_of = |a: usize, b: usize| {
            let key = (a.max(b), a.min(b));
            *slots.entry(key).or_insert_with(|| {
                hpat.push(key);
                hpat.len() - 1
            })
        };
        let mut group_slots = Vec::with_capacity(self.groups.len());
        for g in &self.groups {
            let mask = &masks[g.kind.index()];
            let list: Vec<(usize, usize, usize)> = mask
                .hess
                .iter()
                .map(|&(p, q)| (p, q, slot_of(g.inputs[p], g.inputs[q])))
                .collect();
            group_slots.push(list);
        }
        let obj_slots: Vec<(usize, f64)> = self
            .obj_hess
            .iter()
            .map(|&(i, j, v)| (slot_of(i, j), v))
            .collect();
        self.hess_pattern = hpat;
        self.group_hess_slots = group_slots;
        self.obj_hess_slots = obj_slots;
    }

    /// Constraint values at `w` (NaN-filled if an evaluation failed).
    fn fill_constraints(&self, w: &[f64], c: &mut [f64]) {
        self.evaluate(w, 1);
        let cache = self.cache.borrow();
        if !cache.ok {
            c.fill(f64::NAN);
            return;
        }
        for (ci, row) in c.iter_mut().zip(&self.rows) {
            let mut v = row.constant;
            for &(col, coef) in &row.lin {
                v += coef * w[col];
            }
            for &(g, o, coef) in &row.atoms {
                v += coef * cache.groups[g].val[o];
            }
            *ci = v;
        }
    }

    /// Per-row violation of the bounds at `w`: `(row name, violation)`, largest first.
    pub fn worst_rows(&self, w: &[f64], count: usize) -> Vec<(String, f64)> {
        let mut c = vec![0.0; self.rows.len()];
        self.fill_constraints(w, &mut c);
        let mut v: Vec<(String, f64)> = self
            .rows
            .iter()
            .zip(&c)
            .map(|(r, &ci)| {
                let viol = if ci.is_nan() {
                    f64::INFINITY
                } else {
                    (r.lo - ci).max(ci - r.hi).max(0.0)
                };
                (r.name.clone(), viol)
            })
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(count);
        v
    }
}

/// `A (r × m) · B (m × c)`, row-major.
fn matmul(a: &[f64], b: &[f64], r: usize, m: usize, c: usize) -> Vec<f64> {
    let mut out = vec![0.0; r * c];
    for i in 0..r {
        for k in 0..m {
            let aik = a[i * m + k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..c {
                out[i * c + j] += aik * b[k * c + j];
            }
        }
    }
    out
}

/// `Gᵀ H G` for symmetric `H` (m × m) and `G` (m × n), row-major.
fn congruence(hm: &[f64], g: &[f64], m: usize, n: usize) -> Vec<f64> {
    let hg = matmul(hm, g, m, m, n);
    let mut out = vec![0.0; n * n];
    for k in 0..m {
        for i in 0..n {
            let gki = g[k * n + i];
            if gki == 0.0 {
                continue;
            }
            for j in 0..n {
                out[i * n + j] += gki * hg[k * n + j];
            }
        }
    }
    out
}

/// `(Σ_o w_o ∇y_o, Σ_o w_o ∇²y_o)` of per-output derivatives `d` in `nin` inputs.
fn weighted_sum<const N: usize>(d: &Derivs, w: &[f64]) -> ([f64; N], Vec<f64>) {
    let nin = N;
    let mut grad = [0.0; N];
    let mut hess = vec![0.0; nin * nin];
    for (o, &wo) in w.iter().enumerate() {
        if wo == 0.0 {
            continue;
        }
        for (a, b) in hess
            .iter_mut()
            .zip(&d.hess[o * nin * nin..(o + 1) * nin * nin])
        {
            *a += wo * b;
        }
        for (p, gp) in grad.iter_mut().enumerate() {
            *gp += wo * d.jac[o * nin + p];
        }
    }
    (grad, hess)
}

impl Nlp for GaitNlp {
    fn n(&self) -> usize {
        self.tr.num_variables()
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.xl.clone(), self.xu.clone())
    }

    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.rows.iter().map(|r| r.lo).collect(),
            self.rows.iter().map(|r| r.hi).collect(),
        )
    }

    fn objective(&self, w: &[f64]) -> f64 {
        let mut f = 0.0;
        for &(i, c) in &self.obj_lin {
            f += c * w[i];
        }
        for &(i, j, v) in &self.obj_hess {
            f += if i == j {
                0.5 * v * w[i] * w[i]
            } else {
                v * w[i] * w[j]
            };
        }
        f
    }

    fn gradient(&self, w: &[f64], g: &mut [f64]) {
        g.fill(0.0);
        for &(i, c) in &self.obj_lin {
            g[i] += c;
        }
        for &(i, j, v) in &self.obj_hess {
            g[i] += v * w[j];
            if i != j {
                g[j] += v * w[i];
            }
        }
    }

    fn constraints(&self, w: &[f64], c: &mut [f64]) {
        self.fill_constraints(w, c);
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_pattern.clone()
    }

    fn jacobian_values(&self, w: &[f64], vals: &mut [f64]) {
        self.evaluate(w, 2);
        let cache = self.cache.borrow();
        if !cache.ok {
            vals.fill(f64::NAN);
            return;
        }
        vals.fill(0.0);
        for c in &self.jac_contrib {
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

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.hess_pattern.clone()
    }

    fn hessian_values(&self, w: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]) {
        vals.fill(0.0);
        let Some(blocks) = self.group_hessians(w, weights) else {
            vals.fill(f64::NAN);
            return;
        };
        for &(slot, v) in &self.obj_hess_slots {
            vals[slot] += obj_factor * v;
        }
        for (gi, (block, g)) in blocks.iter().zip(&self.groups).enumerate() {
            if block.is_empty() {
                continue;
            }
            let nin = g.kind.inputs();
            for &(p, q, slot) in &self.group_hess_slots[gi] {
                vals[slot] += block[p * nin + q];
            }
        }
    }

    /// One block per atom group (node, midpoint, impact) on the group's inputs; the remainder
    /// is the objective's constant Hessian, positive semidefinite (a sum of squares with
    /// nonnegative weights).
    fn hessian_blocks(&self) -> Vec<Vec<usize>> {
        self.groups.iter().map(|g| g.inputs.clone()).collect()
    }

    fn hessian_block_values(
        &self,
        w: &[f64],
        _obj_factor: f64,
        weights: &[f64],
        blocks: &mut [Vec<f64>],
    ) {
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
}

impl GaitNlp {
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
        // Output weights of every group.
        let mut ow: Vec<Vec<f64>> = self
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
        let mut blocks = vec![Vec::new(); self.groups.len()];
        // Midpoints first: their chain rule adds weights on the node accelerations.
        let c = self.h / 8.0;
        let mut mid_index = 0;
        for (gi, g) in self.groups.iter().enumerate() {
            if g.kind != Kind::Mid {
                continue;
            }
            let zm = cache.mid_point[mid_index];
            let gm = &cache.mid_g[mid_index];
            let inner = &cache.mid_inner[mid_index];
            mid_index += 1;
            let (grad, hm) = self.weighted_node_hessian(&zm, inner, &ow[gi])?;
            blocks[gi] = congruence(&hm, gm, NZ, NMID_IN);
            for i in 0..NL {
                ow[g.k][OUT_ACCEL + i] += c * grad[NL + i];
                ow[g.k + 1][OUT_ACCEL + i] -= c * grad[NL + i];
            }
        }
        let n_int = self.spec.intervals;
        for (gi, g) in self.groups.iter().enumerate() {
            if g.kind == Kind::Mid || ow[gi].iter().all(|&v| v == 0.0) {
                continue;
            }
            blocks[gi] = match g.kind {
                Kind::Node => {
                    let z = self.node_input(w, g.k);
                    self.weighted_node_hessian(&z, &cache.groups[gi], &ow[gi])?
                        .1
                }
                _ => {
                    let s = self.tr.node_start(n_int);
                    let z: [f64; NIMP_IN] = std::array::from_fn(|i| w[s + i]);
                    self.weighted_impact_hessian(&z, &ow[gi])?
                }
            };
        }
        Some(blocks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::guess::initial_guess;
    use stride_solvers::nlp::check_derivatives;

    #[test]
    fn counts_match_the_benchmark_table() {
        for (scheme, vars, rows, eqs) in [
            (Scheme::Trap, 525, 526, 16 * 20 + 21),
            (Scheme::Hs, 825, 826, 22 * 20 + 21),
        ] {
            let nlp = GaitNlp::new(GaitSpec::reference(20, scheme)).unwrap();
            assert_eq!(nlp.num_variables(), vars, "{scheme:?} variables");
            assert_eq!(nlp.num_rows(), rows, "{scheme:?} rows");
            assert_eq!(nlp.num_equalities(), eqs, "{scheme:?} equalities");
            let names = nlp.row_names();
            assert_eq!(names[0], "defect[k=0,θ1]");
            assert_eq!(names[8], "defect[k=0,θ̇4]");
            let mut sorted = names.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), names.len(), "row names are unique");
        }
        for n in [40, 80] {
            let t = GaitNlp::new(GaitSpec::reference(n, Scheme::Trap)).unwrap();
            assert_eq!(
                (t.num_variables(), t.num_rows()),
                (25 * (n + 1), 25 * n + 26)
            );
            let h = GaitNlp::new(GaitSpec::reference(n, Scheme::Hs)).unwrap();
            assert_eq!(
                (h.num_variables(), h.num_rows()),
                (40 * n + 25, 40 * n + 26)
            );
        }
        assert!(GaitNlp::new(GaitSpec::reference(21, Scheme::Trap)).is_err());
    }

    /// A deterministic point near `w` (every variable moved) and weights for every row.
    fn random_point_and_weights(nlp: &GaitNlp, w: &[f64], seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Probe(seed);
        let x = w.iter().map(|v| v + 0.05 * rng.next()).collect();
        let lambda = (0..nlp.num_rows()).map(|_| rng.next()).collect();
        (x, lambda)
    }

    /// Largest entry-wise difference relative to `max(|a|, |b|, floor)`.
    fn max_relative_difference(a: &[f64], b: &[f64], floor: f64) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(floor))
            .fold(0.0, f64::max)
    }

    #[test]
    fn staged_derivatives_equal_the_dense_path() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let staged = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let dense = GaitNlp::new(GaitSpec::reference(6, scheme))
                .unwrap()
                .with_derivatives(DerivativePath::Dense);
            assert_eq!(staged.derivatives(), DerivativePath::Staged);
            let w0 = initial_guess(&staged).unwrap();
            let nj = staged.jacobian_structure().len();
            let nh = staged.hessian_structure().len();
            assert_eq!(staged.hessian_structure(), dense.hessian_structure());
            for (i, seed) in [0u64, 0x5eed_1234_abcd_0042].into_iter().enumerate() {
                let (w, lambda) = if i == 0 {
                    (w0.clone(), vec![0.3; staged.num_rows()])
                } else {
                    random_point_and_weights(&staged, &w0, seed)
                };
                let (mut ja, mut jb) = (vec![0.0; nj], vec![0.0; nj]);
                staged.jacobian_values(&w, &mut ja);
                dense.jacobian_values(&w, &mut jb);
                let (mut ha, mut hb) = (vec![0.0; nh], vec![0.0; nh]);
                staged.hessian_values(&w, 0.7, &lambda, &mut ha);
                dense.hessian_values(&w, 0.7, &lambda, &mut hb);
                // Relative to each entry, with a floor of 1e-3 of the largest entry for the
                // entries that cancel to round-off of the large ones.
                let hmax = hb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let jmax = jb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let dj = max_relative_difference(&ja, &jb, 1e-3 * jmax);
                let dh = max_relative_difference(&ha, &hb, 1e-3 * hmax);
                println!("{scheme:?} point {i}: Jacobian {dj:.1e}, Hessian {dh:.1e}");
                assert!(
                    dj <= 1e-12,
                    "{scheme:?} point {i}: Jacobian differs by {dj:e}"
                );
                assert!(
                    dh <= 1e-12,
                    "{scheme:?} point {i}: Hessian differs by {dh:e}"
                );
            }
        }
    }

    #[test]
    fn hessian_blocks_and_the_objective_sum_to_the_hessian() {
        // The split the SQP convexifies block by block: Σ_b E_b B_b E_bᵀ + obj_factor·∇²f.
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let nlp = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let w0 = initial_guess(&nlp).unwrap();
            let (w, lambda) = random_point_and_weights(&nlp, &w0, 0x0b10_c5ed);
            let pattern = nlp.hessian_structure();
            let mut want = vec![0.0; pattern.len()];
            nlp.hessian_values(&w, 0.7, &lambda, &mut want);
            let blocks = nlp.hessian_blocks();
            let mut values: Vec<Vec<f64>> =
                blocks.iter().map(|b| vec![0.0; b.len().pow(2)]).collect();
            nlp.hessian_block_values(&w, 0.7, &lambda, &mut values);
            let mut dense = HashMap::new();
            for (vars, v) in blocks.iter().zip(&values) {
                for (a, &ia) in vars.iter().enumerate() {
                    for (b, &ib) in vars.iter().enumerate() {
                        if ia >= ib {
                            *dense.entry((ia, ib)).or_insert(0.0) += v[a * vars.len() + b];
                        }
                    }
                }
            }
            for &(i, j, v) in &nlp.obj_hess {
                *dense.entry((i, j)).or_insert(0.0) += 0.7 * v;
            }
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (&(i, j), &h) in pattern.iter().zip(&want) {
                let got = dense.remove(&(i.max(j), i.min(j))).unwrap_or(0.0);
                assert!(
                    (got - h).abs() <= 1e-13 * scale,
                    "{scheme:?} ({i},{j}): {got} vs {h}"
                );
            }
            // Whatever lies outside the exact pattern is structurally zero.
            assert!(
                dense.values().all(|v| v.abs() <= 1e-13 * scale),
                "{scheme:?}"
            );
        }
    }

    #[test]
    fn derivatives_match_central_differences_at_the_initial_guess() {
        for scheme in [Scheme::Trap, Scheme::Hs] {
            let nlp = GaitNlp::new(GaitSpec::reference(6, scheme)).unwrap();
            let mut w = initial_guess(&nlp).unwrap();
            // Move off the symmetric guess so that every term is exercised (θ_3 ≠ 0, …).
            for (i, v) in w.iter_mut().enumerate() {
                *v += 0.01 * ((i as f64) * 0.7).sin();
            }
            let chk = check_derivatives(&nlp, &w, 1e-6);
            println!("{scheme:?}: {chk:?}");
            assert!(chk.structure_error.is_none());
            assert!(chk.max_gradient_error < 1e-7, "{chk:?}");
            assert!(chk.max_jacobian_error < 1e-6, "{chk:?}");
            assert!(chk.max_hessian_error < 1e-5, "{chk:?}");
            let w0 = initial_guess(&nlp).unwrap();
            let chk = check_derivatives(&nlp, &w0, 1e-6);
            assert!(chk.max_jacobian_error < 1e-6, "{chk:?}");
            assert!(chk.max_hessian_error < 1e-5, "{chk:?}");
        }
    }
}
