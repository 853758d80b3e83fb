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
//!
//! Models whose bodies also carry rotational inertia (rigid links rather than point masses)
//! additionally implement [`Rotations`]: the absolute angles `φ_b(q)` of their bodies with the
//! central moments of inertia `I_b`. The rotational kinetic energy `½ Σ I_b φ̇_b²` contributes
//! `Σ I_b ∇φ_b ∇φ_bᵀ` to `M` and `Σ I_b ∇φ_b (q̇ᵀ ∇²φ_b q̇)` to `h`, derived by the same dual
//! passes ([`angle_states`], [`add_rotational_dynamics`]). Angles are in radians; a positive
//! angle turns `+y` towards `+x`.

pub mod constrained;
pub mod linalg;

use num_dual::{Dual, Dual2};
use stride_solvers::{re, Real};

pub use constrained::{solve_constrained, solve_saddle, ConstraintRows};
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
    /// `p_k` \[m\].
    pub pos: [[S; 2]; P],
    /// `∂p_k/∂q`, indexed `[k][axis][coordinate]`.
    pub jac: [[[S; N]; 2]; P],
    /// `ṗ_k = J_k q̇` [m/s].
    pub vel: [[S; 2]; P],
    /// `J̇_k q̇` [m/s²], the acceleration of point k when `q̈ = 0`.
    pub jdot_qdot: [[S; 2]; P],
}

impl<S: Real, const N: usize, const P: usize> PointStates<S, N, P> {
    /// All entries zero.
    pub fn zeros() -> Self {
        let zero = S::from(0.0);
        Self {
            pos: [[zero; 2]; P],
            jac: [[[zero; N]; 2]; P],
            vel: [[zero; 2]; P],
            jdot_qdot: [[zero; 2]; P],
        }
    }
}

/// Evaluates [`PointStates`] by automatic differentiation of [`Kinematics::points`].
pub fn point_states<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
) -> PointStates<S, N, P> {
    let mut out = PointStates::zeros();
    point_states_into(model, q, qdot, &mut out);
    out
}

/// [`point_states`] written into `out` (every entry is overwritten), for callers that keep the
/// point states inside a larger result and would otherwise copy them there.
pub fn point_states_into<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
    out: &mut PointStates<S, N, P>,
) {
    let zero = S::from(0.0);
    let one = S::from(1.0);
    let along: [Dual2<S>; N] = std::array::from_fn(|i| Dual2::new(q[i], qdot[i], zero));
    let pv = model.points(&along);
    out.jac = [[[zero; N]; 2]; P];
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
}

/// Positions, velocities and accelerations of every point of a model along a motion
/// `(q, q̇, q̈)`.
#[derive(Clone, Copy, Debug)]
pub struct PointMotion<S, const P: usize> {
    /// `p_k` \[m\].
    pub pos: [[S; 2]; P],
    /// `ṗ_k = J_k q̇` [m/s].
    pub vel: [[S; 2]; P],
    /// `p̈_k = J_k q̈ + J̇_k q̇` [m/s²].
    pub acc: [[S; 2]; P],
}

/// [`PointMotion`] by one second-order pass of [`Kinematics::points`] along the curve
/// `q(s) = q + s q̇ + ½ s² q̈` (its second derivative in `s` is `J q̈ + q̇ᵀ∇²p q̇`).
pub fn point_motion<S: Real, K: Kinematics<N, P>, const N: usize, const P: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
    qddot: &[S; N],
) -> PointMotion<S, P> {
    let curve: [Dual2<S>; N] = std::array::from_fn(|i| Dual2::new(q[i], qdot[i], qddot[i]));
    let p = model.points(&curve);
    PointMotion {
        pos: p.map(|pk| pk.map(|c| c.re)),
        vel: p.map(|pk| pk.map(|c| c.v1)),
        acc: p.map(|pk| pk.map(|c| c.v2)),
    }
}

/// Accelerations of the points and bodies of a rigid-body model along a motion `(q, q̇, q̈)`.
#[derive(Clone, Copy, Debug)]
pub struct BodyMotion<S, const P: usize, const B: usize> {
    /// Point positions, velocities, accelerations.
    pub points: PointMotion<S, P>,
    /// Angular accelerations `φ̈_b = ∇φ_b q̈ + q̇ᵀ∇²φ_b q̇` [rad/s²].
    pub angle_acc: [S; B],
}

/// [`BodyMotion`] by one second-order pass of the points and one of the angles.
pub fn body_motion<S, K, const N: usize, const P: usize, const B: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
    qddot: &[S; N],
) -> BodyMotion<S, P, B>
where
    S: Real,
    K: Kinematics<N, P> + Rotations<N, B>,
{
    let curve: [Dual2<S>; N] = std::array::from_fn(|i| Dual2::new(q[i], qdot[i], qddot[i]));
    BodyMotion {
        points: point_motion(model, q, qdot, qddot),
        angle_acc: model.angles(&curve).map(|phi| phi.v2),
    }
}

/// A virtual displacement `δq` seen by the points (`δp_k = J_k δq`) and bodies
/// (`δφ_b = ∇φ_b δq`) of a model.
#[derive(Clone, Copy, Debug)]
pub struct VirtualDisplacement<S, const P: usize, const B: usize> {
    /// `δp_k` \[m\] per unit of `δq`.
    pub points: [[S; 2]; P],
    /// `δφ_b` \[rad\] per unit of `δq`.
    pub angles: [S; B],
}

/// [`VirtualDisplacement`] by one first-order pass of the points and of the angles along `δq`.
pub fn virtual_displacement<S, K, const N: usize, const P: usize, const B: usize>(
    model: &K,
    q: &[S; N],
    dq: &[S; N],
) -> VirtualDisplacement<S, P, B>
where
    S: Real,
    K: Kinematics<N, P> + Rotations<N, B>,
{
    let along: [Dual<S>; N] = std::array::from_fn(|i| Dual::new(q[i], dq[i]));
    VirtualDisplacement {
        points: model.points(&along).map(|pk| pk.map(|c| c.eps)),
        angles: model.angles(&along).map(|phi| phi.eps),
    }
}

/// Virtual work of the inertial and gravity forces of a motion along a virtual displacement
/// `δq`:
///
/// ```text
///     δqᵀ (M(q) q̈ + h(q, q̇)) = Σ_k m_k δp_k · (p̈_k + g ŷ) + Σ_b I_b δφ_b φ̈_b
/// ```
///
/// (d'Alembert's principle): the `M` and `h` of [`free_dynamics`] with
/// [`add_rotational_dynamics`], from two passes of the kinematics instead of a full Jacobian,
/// and without forming `M`.
pub fn inertial_virtual_work<S, K, const N: usize, const P: usize, const B: usize>(
    model: &K,
    motion: &BodyMotion<S, P, B>,
    dq: &VirtualDisplacement<S, P, B>,
) -> S
where
    S: Real,
    K: Kinematics<N, P> + Rotations<N, B>,
{
    let g = model.gravity();
    let acc = &motion.points.acc;
    let mut work = S::from(0.0);
    for (k, &m) in model.masses().iter().enumerate() {
        if m != 0.0 {
            let dp = &dq.points[k];
            work += (dp[0] * acc[k][0] + dp[1] * (acc[k][1] + g)) * m;
        }
    }
    for (b, &inertia) in model.inertias().iter().enumerate() {
        if inertia != 0.0 {
            work += dq.angles[b] * motion.angle_acc[b] * inertia;
        }
    }
    work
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
                // Skip zeros (a point depends on few coordinates) for plain numbers only:
                // num-dual compares real parts only, so a dual entry with a zero real part
                // (e.g. sin θ at θ = 0) may still carry derivative parts.
                if S::NDERIV == 0 && re(j[r]) == 0.0 {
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

/// Kinetic energy `½ Σ m_k |ṗ_k|²` \[J\].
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

/// Gravitational potential energy `g Σ m_k y_k` \[J\].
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

/// Rotating bodies of a planar model: absolute body angles as functions of `q` and their central
/// moments of inertia. Combined with [`Kinematics`] (whose points carry the body masses at the
/// centres of mass) this describes a system of rigid bodies.
pub trait Rotations<const N: usize, const B: usize> {
    /// Central moments of inertia `I_b` in kg·m² of the `B` bodies.
    fn inertias(&self) -> [f64; B];
    /// Absolute angles `φ_b(q)` in rad of the bodies at configuration `q`.
    fn angles<S: Real>(&self, q: &[S; N]) -> [S; B];
}

/// Angles, angle Jacobians, angular velocities and convective angular accelerations of the
/// bodies of a [`Rotations`] model.
#[derive(Clone, Copy, Debug)]
pub struct AngleStates<S, const N: usize, const B: usize> {
    /// `φ_b` \[rad\].
    pub angle: [S; B],
    /// `∂φ_b/∂q`, indexed `[b][coordinate]`.
    pub jac: [[S; N]; B],
    /// `φ̇_b = ∇φ_b · q̇` [rad/s].
    pub rate: [S; B],
    /// `q̇ᵀ ∇²φ_b q̇` [rad/s²], the angular acceleration of body `b` when `q̈ = 0`.
    pub jdot_qdot: [S; B],
    /// `nonzero[b][i]`: whether `∂φ_b/∂q_i` may be nonzero (for dual scalars from a probe at a
    /// shifted configuration: num-dual compares real parts only).
    pub nonzero: [[bool; N]; B],
}

/// Evaluates [`AngleStates`] by automatic differentiation of [`Rotations::angles`]: one
/// second-order pass along `q̇` and one first-order pass per coordinate.
pub fn angle_states<S: Real, K: Rotations<N, B>, const N: usize, const B: usize>(
    model: &K,
    q: &[S; N],
    qdot: &[S; N],
) -> AngleStates<S, N, B> {
    let zero = S::from(0.0);
    let one = S::from(1.0);
    let along: [Dual2<S>; N] = std::array::from_fn(|i| Dual2::new(q[i], qdot[i], zero));
    let av = model.angles(&along);
    let mut out = AngleStates {
        angle: [zero; B],
        jac: [[zero; N]; B],
        rate: [zero; B],
        jdot_qdot: [zero; B],
        nonzero: [[true; N]; B],
    };
    for b in 0..B {
        out.angle[b] = av[b].re;
        out.rate[b] = av[b].v1;
        out.jdot_qdot[b] = av[b].v2;
    }
    for i in 0..N {
        let seeded: [Dual<S>; N] =
            std::array::from_fn(|j| Dual::new(q[j], if j == i { one } else { zero }));
        let aj = model.angles(&seeded);
        for b in 0..B {
            out.jac[b][i] = aj[b].eps;
        }
    }
    for i in 0..N {
        if S::NDERIV == 0 {
            for b in 0..B {
                out.nonzero[b][i] = re(out.jac[b][i]) != 0.0;
            }
        } else {
            let seeded: [Dual<f64>; N] = std::array::from_fn(|j| {
                Dual::new(
                    re(q[j]) + 0.371 + 0.113 * j as f64,
                    if j == i { 1.0 } else { 0.0 },
                )
            });
            let aj = model.angles(&seeded);
            for b in 0..B {
                out.nonzero[b][i] = aj[b].eps != 0.0;
            }
        }
    }
    out
}

/// Adds the rotational-inertia terms `Σ I_b ∇φ_b ∇φ_bᵀ` to the mass matrix and
/// `Σ I_b ∇φ_b (q̇ᵀ ∇²φ_b q̇)` to the bias of `dynamics` (see the [module docs](self)).
pub fn add_rotational_dynamics<S: Real, K: Rotations<N, B>, const N: usize, const B: usize>(
    model: &K,
    angles: &AngleStates<S, N, B>,
    dynamics: &mut FreeDynamics<S, N>,
) {
    for (b, &inertia) in model.inertias().iter().enumerate() {
        if inertia == 0.0 {
            continue;
        }
        let j = &angles.jac[b];
        let nz = &angles.nonzero[b];
        let a = angles.jdot_qdot[b] * inertia;
        for r in 0..N {
            if !nz[r] {
                continue;
            }
            let jr = j[r] * inertia;
            dynamics.bias[r] += j[r] * a;
            for s in 0..N {
                if nz[s] {
                    dynamics.mass[r][s] += jr * j[s];
                }
            }
        }
    }
}

/// Rotational kinetic energy `½ Σ I_b φ̇_b²` \[J\].
pub fn rotational_energy<S: Real, K: Rotations<N, B>, const N: usize, const B: usize>(
    model: &K,
    angles: &AngleStates<S, N, B>,
) -> S {
    let mut e = S::from(0.0);
    for (b, &inertia) in model.inertias().iter().enumerate() {
        e += angles.rate[b] * angles.rate[b] * (0.5 * inertia);
    }
    e
}
