//! Derivatives of the atoms on num-dual numbers: first order for the Jacobian, the weighted
//! second order for the Lagrangian Hessian, by either [`DerivativePath`]; and the small dense
//! kernels of the midpoint chain rule.

use super::atoms::{
    impact_function, node_function, pack_outputs, split_node_input, NIMP_IN, NIMP_OUT, NO, NZ,
    OUT_ACCEL,
};
use crate::mechanics::Square;
use crate::models::five_link::{FiveLink, NL};
use num_dual::{Dual2SVec64, DualSVec64};
use stride_solvers::{FlatDual, FlatDual2, Real};

/// Packed upper-triangle length of the node Hessian (15 × 15).
const NZ_PACKED: usize = NZ * (NZ + 1) / 2;
/// Packed upper-triangle length of the impact Hessian (10 × 10).
const NIMP_PACKED: usize = NIMP_IN * (NIMP_IN + 1) / 2;

/// The weighted node Lagrangian of the adjoint Hessian (`planning::nlp` documentation),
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

/// Value, Jacobian (row-major `nout × nin`) and optionally per-output Hessians
/// (`nout × nin × nin`, row-major) of a vector function.
#[derive(Clone, Debug, Default)]
pub(super) struct Derivs {
    pub(super) val: Vec<f64>,
    pub(super) jac: Vec<f64>,
    pub(super) hess: Vec<f64>,
}

impl Derivs {
    /// Values only.
    pub(super) fn values(val: &[f64]) -> Self {
        Derivs {
            val: val.to_vec(),
            ..Derivs::default()
        }
    }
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
pub(super) fn second_order<const N: usize, const M: usize>(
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

/// How [`GaitNlp`](super::GaitNlp) computes its Jacobian and Lagrangian Hessian. Both give the
/// same numbers to round-off (tested); only their cost differs.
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

impl DerivativePath {
    /// Value and Jacobian of the node function at `z`.
    pub(super) fn node_jacobian(self, model: &FiveLink, z: &[f64; NZ]) -> Option<Derivs> {
        match self {
            DerivativePath::Staged => first_order_flat::<NZ, NO>(z, |z| node_function(model, z)),
            DerivativePath::Dense => first_order::<NZ, NO>(z, |z| node_function(model, z)),
        }
    }

    /// Value and Jacobian of the impact function at `z`.
    pub(super) fn impact_jacobian(self, model: &FiveLink, z: &[f64; NIMP_IN]) -> Option<Derivs> {
        match self {
            DerivativePath::Staged => {
                first_order_flat::<NIMP_IN, NIMP_OUT>(z, |z| impact_function(model, z))
            }
            DerivativePath::Dense => {
                first_order::<NIMP_IN, NIMP_OUT>(z, |z| impact_function(model, z))
            }
        }
    }

    /// Gradient `Jᵀw` and Hessian (full, row-major) of the weighted node function `wᵀ y(z)` at
    /// `z` with value and Jacobian `d` there.
    pub(super) fn weighted_node_hessian(
        self,
        model: &FiveLink,
        z: &[f64; NZ],
        d: &Derivs,
        w: &[f64],
    ) -> Option<([f64; NZ], Vec<f64>)> {
        match self {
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
    pub(super) fn weighted_impact_hessian(
        self,
        model: &FiveLink,
        z: &[f64; NIMP_IN],
        w: &[f64],
    ) -> Option<Vec<f64>> {
        match self {
            DerivativePath::Staged => impact_hessian_flat(model, z, w),
            DerivativePath::Dense => {
                let d = second_order::<NIMP_IN, NIMP_OUT>(z, |z| impact_function(model, z))?;
                Some(weighted_sum::<NIMP_IN>(&d, w).1)
            }
        }
    }
}

/// `A (r × m) · B (m × c)`, row-major.
pub(super) fn matmul(a: &[f64], b: &[f64], r: usize, m: usize, c: usize) -> Vec<f64> {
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
pub(super) fn congruence(hm: &[f64], g: &[f64], m: usize, n: usize) -> Vec<f64> {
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
