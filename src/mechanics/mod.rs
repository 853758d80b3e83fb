//! Planar point-mass Lagrangian mechanics, generic over the scalar.
//!
//! A model states only *where its points are*: the positions of its point masses and of its
//! contact points as functions of the generalized coordinates `q`, written once for any
//! [`Real`] scalar. Everything else is derived here by automatic differentiation (num-dual):
//!
//! * point Jacobians `J_k = ∂p_k/∂q` from first-order dual passes seeded with the unit
//!   directions of `q`;
//! * point velocities `J_k q̇` and the convective accelerations `J̇_k q̇ = q̇ᵀ ∇²p_k q̇` from one
//!   pass on second-order duals along the direction `q̇` (`p(q + s q̇)`, second derivative in `s`);
//! * the mass matrix `M(q) = Σ m_k J_kᵀ J_k`, the bias `h(q, q̇) = Σ m_k J_kᵀ J̇_k q̇ + ∂V/∂q`
//!   with gravity potential `V = g Σ m_k y_k`.
//!
//! The equations of motion of the free system are `M q̈ + h = Q`. Positions are in metres, `x`
//! forward and `y` up; gravity acts along `−y`.

pub mod constrained;
pub mod linalg;

use num_dual::{Dual, Dual2};
use stride_solvers::{re, Real};

pub use constrained::{solve_constrained, ConstraintRows};
pub use linalg::{SolveError, Square};

/// Geometry of a planar system of `P` points described by `N` generalized coordinates.
///
/// Points with zero mass (contact points, markers) contribute to Jacobians but not to inertia.
pub trait Kinematics<const N: usize, const P: usize> {
    /// Masses of the points in kg (0 for massless contact points).
    fn masses(&self) -> [f64; P];
    /// Gravitational acceleration in m/s² (acting along −y).
    fn gravity(&self) -> f64;
    /// Positions `[x, y]` in m of all points at configuration `q`.
    fn points<S: Real>(&self, q: &[S; N]) -> [[S; 2]; P];
    /// Indices `[i_x, i_y]` of a floating base: coordinates that translate *every* point
    /// rigidly (`∂p_k/∂q_{i_x} = (1, 0)`, `∂p_k/∂q_{i_y} = (0, 1)`), whose Jacobian columns need
    /// no differentiation pass. `None` (the default) differentiates all coordinates.
    fn base_translation(&self) -> Option<[usize; 2]> {
        None
    }
}

/// Positions, Jacobians, velocities and convective accelerations of every point of a model.
#[derive(Clone, Copy, Debug)]
pub struct PointStates<S, const N: usize, const P: usize> {
    /// `p_k` [m].
    pub pos: [[S; 2]; P],
    /// `∂p_k/∂q`, indexed `[k][axis][coordinate]`.
    pub jac: [[[S; N]; 2]; P],
    /// `ṗ_k = J_k q̇` [m/s].
    pub vel: [[S; 2]; P],
    /// `J̇_k q̇` [m/s²], the acceleration of point k when `q̈ = 0`.
    pub jdot_qdot: [[S; 2]; P],
}

/// Evaluates [`PointStates`] by automatic differentiation of [`Kinematics::points`].
pub fn point_states<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
) -> PointStates<S, N, P> {
    let zero = S::from(0.0);
    let one = S::from(1.0);
    let along: [Dual2<S>; N] = std::array::from_fn(|i| Dual2::new(q[i], qdot[i], zero));
    let pv = model.points(&along);
    let mut out = PointStates {
        pos: [[zero; 2]; P],
        jac: [[[zero; N]; 2]; P],
        vel: [[zero; 2]; P],
        jdot_qdot: [[zero; 2]; P],
    };
    for k in 0..P {
        for c in 0..2 {
            out.pos[k][c] = pv[k][c].re;
            out.vel[k][c] = pv[k][c].v1;
            out.jdot_qdot[k][c] = pv[k][c].v2;
        }
    }
    // One first-order pass per coordinate direction: cheaper than a vector dual here, because
    // the scalar may itself be a dual number and `Dual<S>` is a flat pair.
    let base = model.base_translation();
    if let Some([ix, iy]) = base {
        for k in 0..P {
            out.jac[k][0][ix] = one;
            out.jac[k][1][iy] = one;
        }
    }
    for i in (0..N).filter(|i| base.is_none_or(|b| !b.contains(i))) {
        let seeded: [Dual<S>; N] =
            std::array::from_fn(|j| Dual::new(q[j], if j == i { one } else { zero }));
        let pj = model.points(&seeded);
        for k in 0..P {
            for c in 0..2 {
                out.jac[k][c][i] = pj[k][c].eps;
            }
        }
    }
    out
}

/// Mass matrix and bias of the free (unconstrained) system at one state.
#[derive(Clone, Copy, Debug)]
pub struct FreeDynamics<S, const N: usize> {
    /// `M(q)`, symmetric positive definite for a well-posed model.
    pub mass: [[S; N]; N],
    /// `h(q, q̇) = Σ m_k J_kᵀ J̇_k q̇ + ∂V/∂q` (velocity-product and gravity terms).
    pub bias: [S; N],
}

/// Assembles `M` and `h` from point states.
pub fn free_dynamics<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    pts: &PointStates<S, N, P>,
) -> FreeDynamics<S, N> {
    let masses = model.masses();
    let g = model.gravity();
    let zero = S::from(0.0);
    let mut mass = [[zero; N]; N];
    let mut bias = [zero; N];
    for (k, &m) in masses.iter().enumerate() {
        if m == 0.0 {
            continue;
        }
        for c in 0..2 {
            let j = &pts.jac[k][c];
            let a = pts.jdot_qdot[k][c] * m + if c == 1 { S::from(m * g) } else { zero };
            for r in 0..N {
                // Skip structural zeros (a point depends on few coordinates).
                if re(j[r]) == 0.0 && j[r] == zero {
                    continue;
                }
                let jr = j[r] * m;
                bias[r] += j[r] * a;
                for s in r..N {
                    mass[r][s] += jr * j[s];
                }
            }
        }
    }
    for r in 0..N {
        for s in 0..r {
            mass[r][s] = mass[s][r];
        }
    }
    FreeDynamics { mass, bias }
}

/// Kinetic energy `½ Σ m_k |ṗ_k|²` [J].
pub fn kinetic_energy<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    pts: &PointStates<S, N, P>,
) -> S {
    let mut e = S::from(0.0);
    for (k, &m) in model.masses().iter().enumerate() {
        e += (pts.vel[k][0] * pts.vel[k][0] + pts.vel[k][1] * pts.vel[k][1]) * (0.5 * m);
    }
    e
}

/// Gravitational potential energy `g Σ m_k y_k` [J].
pub fn gravity_energy<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    pts: &PointStates<S, N, P>,
) -> S {
    let g = model.gravity();
    let mut e = S::from(0.0);
    for (k, &m) in model.masses().iter().enumerate() {
        e += pts.pos[k][1] * (m * g);
    }
    e
}
