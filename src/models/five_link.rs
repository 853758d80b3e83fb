//! The five-link planar biped of Chapter 2 (Fig. 2.1, Table 2.2), in the conventions of the
//! gait-planning benchmark (`docs/five_link_nlp.md`, Sections 1–2).
//!
//! # Conventions
//! * Plane x–z: x forward (walking direction), z up, origin at the **stance ankle**, gravity
//!   `(0, −g)`. A positive angle, angular velocity or moment is about +y (`y = z × x`), which
//!   turns +z towards +x; moments are `(r × F)_y = r_z F_x − r_x F_z`.
//! * `θ_i` is the **absolute** angle of link i from the upward vertical, with unit vector
//!   `e_i = (sin θ_i, cos θ_i)`. Links: 1 stance shank (ankle → knee), 2 stance thigh
//!   (knee → hip), 3 torso (hip → head), 4 swing thigh (hip → swing knee), 5 swing shank
//!   (swing knee → swing ankle). Links 4 and 5 point down, so `θ_4, θ_5 ≈ −π` (this branch, no
//!   wrapping).
//! * `d_i` is the distance of link i's centre of mass from its proximal joint, `I_i` the
//!   central moment of inertia.
//! * Joint torques `τ = (τ_1 … τ_5)` = (stance ankle, stance knee, stance hip, swing hip,
//!   swing knee); `τ_j` acts on link j, `−τ_j` on link j−1 (the ground for j = 1). Generalized
//!   forces `Q = B τ` (Eq. 2.4), relative joint rates `q̇ = Bᵀ θ̇`, joint powers `τ_j q̇_j`.
//! * The feet are massless points in the dynamics; for the ZMP the stance foot is flat, from
//!   `x = −heel` to `x = +toe` (0.10 m and 0.15 m).
//!
//! # Derivation
//! Nothing here is transcribed from Appendix A. The model states where its five centres of
//! mass (and the hip and swing ankle) are and that its bodies rotate with `θ`; the mass matrix
//! `D(θ)` and bias `h(θ, θ̇)` of `D θ̈ + h = B τ` come from [`crate::mechanics`] by automatic
//! differentiation ([`Kinematics`] + [`Rotations`]), generic over the scalar so that the same
//! code yields exact first and second derivatives for the gait-planning NLP. Appendix A and the
//! benchmark's closed form serve as test oracles only.

use crate::mechanics::{
    add_rotational_dynamics, angle_states, body_motion, free_dynamics, gravity_energy,
    inertial_virtual_work, kinetic_energy, point_states, rotational_energy, virtual_displacement,
    Kinematics, PointMotion, Rotations, SolveError, Square,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use stride_solvers::Real;

/// Number of links (and of joint torques).
pub const NL: usize = 5;
/// Number of states `x = (θ, θ̇)`.
pub const NX: usize = 10;
/// Number of kinematic points: five centres of mass, hip, swing ankle.
pub const NP: usize = 7;
/// Index of the hip among the points.
pub const HIP: usize = 5;
/// Index of the swing ankle among the points.
pub const SWING_ANKLE: usize = 6;

/// Names of the five links, in order.
pub const LINK_NAMES: [&str; NL] = [
    "stance shank",
    "stance thigh",
    "torso",
    "swing thigh",
    "swing shank",
];
/// Names of the five link angles, in order.
pub const ANGLE_NAMES: [&str; NL] = ["θ1", "θ2", "θ3", "θ4", "θ5"];
/// Names of the five angular rates, in order.
pub const RATE_NAMES: [&str; NL] = ["θ̇1", "θ̇2", "θ̇3", "θ̇4", "θ̇5"];
/// Names of the five joint torques, in order.
pub const TORQUE_NAMES: [&str; NL] = [
    "stance_ankle",
    "stance_knee",
    "stance_hip",
    "swing_hip",
    "swing_knee",
];

/// Geometry and mass of the five-link biped (Table 2.2), SI units, plus the support-foot
/// extent used for the ZMP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FiveLink {
    /// Link lengths `l_i` \[m\].
    pub length: [f64; NL],
    /// Distances `d_i` \[m\] of the centres of mass from the proximal joints.
    pub com: [f64; NL],
    /// Link masses `m_i` \[kg\].
    pub mass: [f64; NL],
    /// Central moments of inertia `I_i` [kg·m²].
    pub inertia: [f64; NL],
    /// Gravitational acceleration `g` [m/s²].
    pub gravity: f64,
    /// Distance from the stance ankle back to the heel \[m\] (the sole spans `[−heel, toe]`).
    pub heel: f64,
    /// Distance from the stance ankle forward to the toe \[m\].
    pub toe: f64,
}

impl Default for FiveLink {
    /// Table 2.2, g = 9.81 m/s², foot from −0.10 m to +0.15 m.
    fn default() -> Self {
        Self {
            length: [0.4, 0.3, 0.4, 0.3, 0.4],
            com: [0.2, 0.15, 0.2, 0.15, 0.2],
            mass: [0.5, 0.5, 3.0, 0.5, 0.5],
            inertia: [0.002, 0.001, 0.01, 0.001, 0.002],
            gravity: 9.81,
            heel: 0.10,
            toe: 0.15,
        }
    }
}

/// The torque map `B` of Eq. 2.4 (`Q = B τ`).
pub const B: [[f64; NL]; NL] = [
    [1.0, -1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, -1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, -1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, -1.0],
    [0.0, 0.0, 0.0, 0.0, 1.0],
];

/// Generalized forces `Q = B τ` [N·m].
pub fn generalized_forces<S: Real>(tau: &[S; NL]) -> [S; NL] {
    std::array::from_fn(|j| {
        if j + 1 < NL {
            tau[j] - tau[j + 1]
        } else {
            tau[j]
        }
    })
}

/// Joint torques from generalized forces, `τ = B⁻¹ Q` (`τ_j = Σ_{k ≥ j} Q_k`) [N·m].
pub fn joint_torques<S: Real>(q: &[S; NL]) -> [S; NL] {
    let mut tau = [S::from(0.0); NL];
    let mut acc = S::from(0.0);
    for j in (0..NL).rev() {
        acc += q[j];
        tau[j] = acc;
    }
    tau
}

/// Relative joint rates `q̇ = Bᵀ θ̇ = (θ̇_1, θ̇_2 − θ̇_1, …, θ̇_5 − θ̇_4)` [rad/s].
pub fn joint_rates<S: Real>(omega: &[S; NL]) -> [S; NL] {
    std::array::from_fn(|j| {
        if j == 0 {
            omega[0]
        } else {
            omega[j] - omega[j - 1]
        }
    })
}

/// Relabelled angles after touchdown (Section 2.5 of the benchmark, Eq. 2.7 with the 2π branch
/// fixed): `(θ_5 + π, θ_4 + π, θ_3, θ_2 − π, θ_1 − π)`.
pub fn relabel_angles<S: Real>(theta: &[S; NL]) -> [S; NL] {
    [
        theta[4] + PI,
        theta[3] + PI,
        theta[2],
        theta[1] - PI,
        theta[0] - PI,
    ]
}

/// Everything the planner needs at one state and torque, in one scalar type.
#[derive(Clone, Copy, Debug)]
pub struct NodeOutputs<S> {
    /// Angular accelerations `θ̈ = D⁻¹(B τ − h)` [rad/s²].
    pub accel: [S; NL],
    /// Ground reaction force on the stance foot `(F_x, F_z)` \[N\].
    pub grf: [S; 2],
    /// Rate of centroidal angular momentum `Ḣ = τ_1 + x_G F_z − z_G F_x` [N·m].
    pub hdot: S,
    /// Swing-ankle position `p_sw` \[m\].
    pub swing_ankle: [S; 2],
    /// Hip position `p_hip` \[m\].
    pub hip: [S; 2],
    /// Whole-body centre of mass `(x_G, z_G)` \[m\].
    pub com: [S; 2],
    /// Joint powers `τ_j q̇_j` \[W\].
    pub power: [S; NL],
    /// Stance-ankle torque `τ_1` [N·m]: the ground moment about the ankle.
    pub ankle_torque: S,
}

impl<S: Real> NodeOutputs<S> {
    /// Zero-moment point (centre of pressure) `x_zmp = −τ_1 / F_z` \[m\], measured along x from
    /// the stance ankle (benchmark Section 2.3; exact for the massless flat foot with its sole
    /// at ankle height).
    pub fn zmp(&self) -> S {
        -self.ankle_torque / self.grf[1]
    }

    /// Centroidal moment pivot `x_cmp = x_zmp + Ḣ / F_z` \[m\] from the stance ankle
    /// (Appendix B).
    pub fn cmp(&self) -> S {
        self.zmp() + self.hdot / self.grf[1]
    }
}

/// Result of the plastic touchdown of the swing foot (Section 2.4 of the benchmark).
#[derive(Clone, Copy, Debug)]
pub struct Impact<S> {
    /// Post-impact angular rates `θ̇⁺` (before relabelling) [rad/s].
    pub rates: [S; NL],
    /// Velocity of the old stance ankle right after impact `v_old` [m/s].
    pub old_stance_velocity: [S; 2],
    /// Velocity of the landing ankle right after impact (zero up to round-off) [m/s].
    pub landing_velocity: [S; 2],
    /// Velocity of the landing (swing) ankle right before impact [m/s].
    pub touchdown_velocity: [S; 2],
    /// Impulse `Λ = (Λ_x, Λ_z)` of the ground on the landing foot [N·s].
    pub impulse: [S; 2],
    /// Kinetic energy before impact \[J\].
    pub energy_before: S,
    /// Kinetic energy after impact \[J\].
    pub energy_after: S,
}

/// The chain of links in single support (stance ankle fixed at the origin), `q = θ`.
#[derive(Clone, Copy, Debug)]
pub struct SingleSupport<'a>(pub &'a FiveLink);

/// The chain with a free stance ankle `b`, `q_e = (θ, b)` (the impact model of Section 2.4).
#[derive(Clone, Copy, Debug)]
pub struct Floating<'a>(pub &'a FiveLink);

impl FiveLink {
    /// Total mass `M` \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Weight `M g` \[N\].
    pub fn weight(&self) -> f64 {
        self.total_mass() * self.gravity
    }

    /// Foot length `heel + toe` \[m\].
    pub fn foot_length(&self) -> f64 {
        self.heel + self.toe
    }

    /// Leg length `l_1 + l_2` \[m\].
    pub fn leg_length(&self) -> f64 {
        self.length[0] + self.length[1]
    }

    /// Coefficients `r_ij` of the centre of mass of link i along the unit vector of link j
    /// (benchmark Section 2.1): every link contributes its full length up to the link's own
    /// proximal joint along the chain, and `d_i` for itself.
    pub fn com_coefficients(&self) -> [[f64; NL]; NL] {
        let (l, d) = (&self.length, &self.com);
        [
            [d[0], 0.0, 0.0, 0.0, 0.0],
            [l[0], d[1], 0.0, 0.0, 0.0],
            [l[0], l[1], d[2], 0.0, 0.0],
            [l[0], l[1], 0.0, d[3], 0.0],
            [l[0], l[1], 0.0, l[3], d[4]],
        ]
    }

    /// Points (five centres of mass, hip, swing ankle) for link angles `theta` and stance
    /// ankle position `base`.
    fn chain_points<S: Real>(&self, theta: &[S], base: [S; 2]) -> [[S; 2]; NP] {
        let e: [(S, S); NL] = std::array::from_fn(|j| theta[j].sin_cos());
        let (l, d) = (&self.length, &self.com);
        let add = |p: [S; 2], j: usize, r: f64| [p[0] + e[j].0 * r, p[1] + e[j].1 * r];
        let knee = add(base, 0, l[0]);
        let hip = add(knee, 1, l[1]);
        let swing_knee = add(hip, 3, l[3]);
        [
            add(base, 0, d[0]),
            add(knee, 1, d[1]),
            add(hip, 2, d[2]),
            add(hip, 3, d[3]),
            add(swing_knee, 4, d[4]),
            hip,
            add(swing_knee, 4, l[4]),
        ]
    }

    /// Joint positions for drawing, stance ankle at the origin: stance ankle, stance knee,
    /// hip, head, swing knee, swing ankle \[m\].
    pub fn joint_positions(&self, theta: &[f64; NL]) -> [[f64; 2]; 6] {
        let l = &self.length;
        let add =
            |p: [f64; 2], j: usize| [p[0] + theta[j].sin() * l[j], p[1] + theta[j].cos() * l[j]];
        let ankle = [0.0, 0.0];
        let knee = add(ankle, 0);
        let hip = add(knee, 1);
        let head = add(hip, 2);
        let swing_knee = add(hip, 3);
        let swing_ankle = add(swing_knee, 4);
        [ankle, knee, hip, head, swing_knee, swing_ankle]
    }

    /// Swing-ankle position `p_sw(θ)` \[m\].
    pub fn swing_ankle<S: Real>(&self, theta: &[S; NL]) -> [S; 2] {
        self.chain_points(theta, [S::from(0.0); 2])[SWING_ANKLE]
    }

    /// Hip position `p_hip(θ)` \[m\].
    pub fn hip<S: Real>(&self, theta: &[S; NL]) -> [S; 2] {
        self.chain_points(theta, [S::from(0.0); 2])[HIP]
    }

    /// Single-support mass matrix `D(θ)` and bias `h(θ, θ̇)` by automatic differentiation of
    /// the kinematics, rotational inertia included (`D θ̈ + h = B τ`).
    pub fn dynamics<S: Real>(&self, theta: &[S; NL], omega: &[S; NL]) -> ([[S; NL]; NL], [S; NL]) {
        let ss = SingleSupport(self);
        let pts = point_states(&ss, theta, omega);
        let mut dynamics = free_dynamics(&ss, &pts);
        let angles = angle_states(&ss, theta, omega);
        add_rotational_dynamics(&ss, &angles, &mut dynamics);
        (dynamics.mass, dynamics.bias)
    }

    /// Forward dynamics `θ̈ = D(θ)⁻¹ (B τ − h(θ, θ̇))` [rad/s²].
    pub fn acceleration<S: Real>(
        &self,
        theta: &[S; NL],
        omega: &[S; NL],
        tau: &[S; NL],
    ) -> Result<[S; NL], SolveError> {
        Ok(self.node(theta, omega, tau)?.accel)
    }

    /// Inverse dynamics `τ = B⁻¹ (D(θ) θ̈ + h(θ, θ̇))` [N·m].
    pub fn inverse_dynamics<S: Real>(
        &self,
        theta: &[S; NL],
        omega: &[S; NL],
        accel: &[S; NL],
    ) -> [S; NL] {
        let (mass, bias) = self.dynamics(theta, omega);
        let q: [S; NL] = std::array::from_fn(|r| {
            let mut s = bias[r];
            for c in 0..NL {
                s += mass[r][c] * accel[c];
            }
            s
        });
        joint_torques(&q)
    }

    /// Accelerations, ground reaction, centroidal momentum rate, positions and joint powers at
    /// state `(θ, θ̇)` under torques `τ` (benchmark Sections 2.2–2.3).
    ///
    /// `F = Σ m_i c̈_i + (0, M g)` (massless foot), `Ḣ = τ_1 + x_G F_z − z_G F_x`. Fails only
    /// if `D(θ)` is not positive definite (non-finite input).
    pub fn node<S: Real>(
        &self,
        theta: &[S; NL],
        omega: &[S; NL],
        tau: &[S; NL],
    ) -> Result<NodeOutputs<S>, SolveError> {
        let ss = SingleSupport(self);
        let pts = point_states(&ss, theta, omega);
        let mut dynamics = free_dynamics(&ss, &pts);
        let angles = angle_states(&ss, theta, omega);
        add_rotational_dynamics(&ss, &angles, &mut dynamics);
        let q = generalized_forces(tau);
        let mut accel: [S; NL] = std::array::from_fn(|j| q[j] - dynamics.bias[j]);
        let mut chol = Square::<S, NL> {
            n: NL,
            a: dynamics.mass,
        };
        chol.cholesky_in_place()?;
        chol.cholesky_solve(&mut accel);
        let acc = std::array::from_fn(|i| {
            std::array::from_fn(|c| {
                let mut a = pts.jdot_qdot[i][c];
                for j in 0..NL {
                    a += pts.jac[i][c][j] * accel[j];
                }
                a
            })
        });
        let motion = PointMotion {
            pos: pts.pos,
            vel: pts.vel,
            acc,
        };
        Ok(self.outputs_of_motion(omega, tau, accel, &motion))
    }

    /// The [`NodeOutputs`] of a motion `(θ, θ̇, θ̈)` with `θ̈` given rather than solved from the
    /// dynamics, and the virtual work of the equations of motion along `δθ`,
    /// `δθᵀ (D(θ) θ̈ + h(θ, θ̇) − B τ)` [J per unit of δθ], zero for every `δθ` exactly when
    /// `θ̈` is the forward-dynamics acceleration.
    ///
    /// No linear solve: one second-order pass of the kinematics along the motion and one
    /// first-order pass along `δθ` (d'Alembert's principle, [`inertial_virtual_work`]). The
    /// planner differentiates a weighted sum of the two twice (the adjoint form of the node
    /// Hessian, `planning::nlp`).
    pub fn motion_and_residual_work<S: Real>(
        &self,
        theta: &[S; NL],
        omega: &[S; NL],
        tau: &[S; NL],
        accel: &[S; NL],
        virtual_theta: &[S; NL],
    ) -> (NodeOutputs<S>, S) {
        let ss = SingleSupport(self);
        let motion = body_motion(&ss, theta, omega, accel);
        let dq = virtual_displacement(&ss, theta, virtual_theta);
        let q = generalized_forces(tau);
        let mut work = inertial_virtual_work(&ss, &motion, &dq);
        for j in 0..NL {
            work -= virtual_theta[j] * q[j];
        }
        (
            self.outputs_of_motion(omega, tau, *accel, &motion.points),
            work,
        )
    }

    /// Ground reaction `F = Σ m_i c̈_i + (0, M g)`, `Ḣ = τ_1 + x_G F_z − z_G F_x`, positions
    /// and joint powers of a motion given by its point states.
    fn outputs_of_motion<S: Real>(
        &self,
        omega: &[S; NL],
        tau: &[S; NL],
        accel: [S; NL],
        motion: &PointMotion<S, NP>,
    ) -> NodeOutputs<S> {
        let zero = S::from(0.0);
        let total = self.total_mass();
        let mut grf = [zero, S::from(total * self.gravity)];
        let mut com = [zero; 2];
        for (i, &m) in self.mass.iter().enumerate() {
            for c in 0..2 {
                grf[c] += motion.acc[i][c] * m;
                com[c] += motion.pos[i][c] * (m / total);
            }
        }
        let hdot = tau[0] + com[0] * grf[1] - com[1] * grf[0];
        let rates = joint_rates(omega);
        NodeOutputs {
            accel,
            grf,
            hdot,
            swing_ankle: motion.pos[SWING_ANKLE],
            hip: motion.pos[HIP],
            com,
            power: std::array::from_fn(|j| tau[j] * rates[j]),
            ankle_torque: tau[0],
        }
    }

    /// Total mechanical energy `T + V` \[J\] in single support.
    pub fn energy(&self, theta: &[f64; NL], omega: &[f64; NL]) -> f64 {
        let ss = SingleSupport(self);
        let pts = point_states(&ss, theta, omega);
        let angles = angle_states(&ss, theta, omega);
        kinetic_energy(&ss, &pts) + rotational_energy(&ss, &angles) + gravity_energy(&ss, &pts)
    }

    /// Plastic impact of the swing foot at pre-impact angles `θ` and rates `θ̇⁻` (Section 2.4
    /// of the benchmark): solves
    /// `[D_e −Eᵀ; E 0] [q̇_e⁺; Λ] = [D_e q̇_e⁻; 0]` with `q̇_e⁻ = (θ̇⁻, 0, 0)`, where `D_e` is
    /// the extended mass matrix (free stance ankle) and `E` the swing-ankle Jacobian, both by
    /// automatic differentiation.
    pub fn impact<S: Real>(
        &self,
        theta: &[S; NL],
        omega: &[S; NL],
    ) -> Result<Impact<S>, SolveError> {
        let fl = Floating(self);
        let zero = S::from(0.0);
        let qe: [S; 7] = std::array::from_fn(|i| if i < NL { theta[i] } else { zero });
        let ve: [S; 7] = std::array::from_fn(|i| if i < NL { omega[i] } else { zero });
        let pts = point_states(&fl, &qe, &ve);
        let mut dynamics = free_dynamics(&fl, &pts);
        let angles = angle_states(&fl, &qe, &ve);
        add_rotational_dynamics(&fl, &angles, &mut dynamics);
        let de = dynamics.mass;
        let e = pts.jac[SWING_ANKLE];
        let mut sys = Square::<S, 9>::zeros(9);
        let mut rhs = [zero; 9];
        for r in 0..7 {
            for c in 0..7 {
                sys.a[r][c] = de[r][c];
                rhs[r] += de[r][c] * ve[c];
            }
            for k in 0..2 {
                sys.a[r][7 + k] = -e[k][r];
                sys.a[7 + k][r] = e[k][r];
            }
        }
        sys.lu_solve(&mut rhs)?;
        let post: [S; 7] = std::array::from_fn(|i| rhs[i]);
        let quad = |v: &[S; 7]| {
            let mut s = zero;
            for r in 0..7 {
                for c in 0..7 {
                    s += v[r] * de[r][c] * v[c];
                }
            }
            s * 0.5
        };
        let velocity = |v: &[S; 7]| -> [S; 2] {
            std::array::from_fn(|k| {
                let mut s = zero;
                for c in 0..7 {
                    s += e[k][c] * v[c];
                }
                s
            })
        };
        Ok(Impact {
            rates: std::array::from_fn(|i| post[i]),
            old_stance_velocity: [post[5], post[6]],
            landing_velocity: velocity(&post),
            touchdown_velocity: velocity(&ve),
            impulse: [rhs[7], rhs[8]],
            energy_before: quad(&ve),
            energy_after: quad(&post),
        })
    }

    /// Knee-forward inverse kinematics of the benchmark (Section 7): the posture with the hip
    /// at `hip`, the torso upright (`θ_3 = 0`), the stance ankle at the origin and the swing
    /// ankle at `swing_ankle` \[m\]. `None` if a leg cannot reach.
    pub fn posture(&self, hip: [f64; 2], swing_ankle: [f64; 2]) -> Option<[f64; NL]> {
        let l = &self.length;
        let (s1, s2) = leg_inverse_kinematics([0.0, 0.0], hip, l[0], l[1])?;
        let (s5, s4) = leg_inverse_kinematics(swing_ankle, hip, l[4], l[3])?;
        Some([s1, s2, 0.0, s4 - PI, s5 - PI])
    }
}

/// Knee-forward inverse kinematics of one leg with shank `ls` from ankle `a` and thigh `lt` to
/// hip `p` (benchmark Section 7): returns the shank and thigh directions `(φ_s, φ_t)` from the
/// upward vertical \[rad\], or `None` if the distance is out of reach.
pub fn leg_inverse_kinematics(a: [f64; 2], p: [f64; 2], ls: f64, lt: f64) -> Option<(f64, f64)> {
    let (dx, dz) = (p[0] - a[0], p[1] - a[1]);
    let r = dx.hypot(dz);
    let phi = dx.atan2(dz);
    let cos_alpha = (ls * ls + r * r - lt * lt) / (2.0 * ls * r);
    if !(r > 0.0 && (-1.0..=1.0).contains(&cos_alpha)) {
        return None;
    }
    let phi_s = phi + cos_alpha.acos();
    let knee = [a[0] + ls * phi_s.sin(), a[1] + ls * phi_s.cos()];
    let phi_t = (p[0] - knee[0]).atan2(p[1] - knee[1]);
    Some((phi_s, phi_t))
}

impl Kinematics<NL, NP> for SingleSupport<'_> {
    fn masses(&self) -> [f64; NP] {
        let m = &self.0.mass;
        [m[0], m[1], m[2], m[3], m[4], 0.0, 0.0]
    }
    fn gravity(&self) -> f64 {
        self.0.gravity
    }
    fn points<S: Real>(&self, q: &[S; NL]) -> [[S; 2]; NP] {
        self.0.chain_points(q, [S::from(0.0); 2])
    }
}

impl Rotations<NL, NL> for SingleSupport<'_> {
    fn inertias(&self) -> [f64; NL] {
        self.0.inertia
    }
    fn angles<S: Real>(&self, q: &[S; NL]) -> [S; NL] {
        *q
    }
}

impl Kinematics<7, NP> for Floating<'_> {
    fn masses(&self) -> [f64; NP] {
        SingleSupport(self.0).masses()
    }
    fn gravity(&self) -> f64 {
        self.0.gravity
    }
    fn points<S: Real>(&self, q: &[S; 7]) -> [[S; 2]; NP] {
        self.0.chain_points(&q[..NL], [q[5], q[6]])
    }
    fn base_translation(&self) -> Option<[usize; 2]> {
        Some([5, 6])
    }
}

impl Rotations<7, NL> for Floating<'_> {
    fn inertias(&self) -> [f64; NL] {
        self.0.inertia
    }
    fn angles<S: Real>(&self, q: &[S; 7]) -> [S; NL] {
        std::array::from_fn(|i| q[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual2SVec64, DualNum, DualSVec64};

    /// Table 2.4 A (t = 0) and B (t = T⁻) postures for S_L = 0.15 (benchmark Section 4.3).
    const THETA_A: [f64; NL] = [0.197458, -0.537010, 0.0, -3.448850, -2.714382];
    const THETA_B: [f64; NL] = [0.427211, -0.307257, 0.0, -3.678603, -2.944135];

    /// The benchmark's closed form `D_jk = A_jk cos(θ_j − θ_k) + δ_jk I_j`.
    fn closed_form_mass(p: &FiveLink, th: &[f64; NL]) -> [[f64; NL]; NL] {
        let a = a_matrix(p);
        std::array::from_fn(|j| {
            std::array::from_fn(|k| {
                a[j][k] * (th[j] - th[k]).cos() + if j == k { p.inertia[j] } else { 0.0 }
            })
        })
    }

    /// `A = Rᵀ diag(m) R`.
    fn a_matrix(p: &FiveLink) -> [[f64; NL]; NL] {
        let r = p.com_coefficients();
        std::array::from_fn(|j| {
            std::array::from_fn(|k| (0..NL).map(|i| p.mass[i] * r[i][j] * r[i][k]).sum())
        })
    }

    /// `h_j = Σ_k A_jk sin(θ_j − θ_k) θ̇_k² − g sin θ_j μ_j`, `μ = Rᵀ m`.
    fn closed_form_bias(p: &FiveLink, th: &[f64; NL], om: &[f64; NL]) -> [f64; NL] {
        let a = a_matrix(p);
        let r = p.com_coefficients();
        std::array::from_fn(|j| {
            let mu: f64 = (0..NL).map(|i| r[i][j] * p.mass[i]).sum();
            (0..NL)
                .map(|k| a[j][k] * (th[j] - th[k]).sin() * om[k] * om[k])
                .sum::<f64>()
                - p.gravity * th[j].sin() * mu
        })
    }

    /// Appendix A's D, H, G with its two printed typos corrected (D_33 uses d_3, D_55 =
    /// I_5 + m_5 d_5²), written out entry by entry as printed.
    fn appendix_a(p: &FiveLink, th: &[f64; NL], om: &[f64; NL]) -> ([[f64; NL]; NL], [f64; NL]) {
        let (l, d, m, i, g) = (&p.length, &p.com, &p.mass, &p.inertia, p.gravity);
        let c = |a: usize, b: usize| (th[a] - th[b]).cos();
        let s = |a: usize, b: usize| (th[a] - th[b]).sin();
        let mut dm = [[0.0; NL]; NL];
        dm[0][0] = i[0] + l[0] * l[0] * (m[1] + m[2] + m[3] + m[4]) + d[0] * d[0] * m[0];
        dm[0][1] = l[0] * c(0, 1) * (l[1] * (m[2] + m[3] + m[4]) + d[1] * m[1]);
        dm[0][2] = l[0] * d[2] * m[2] * c(0, 2);
        dm[0][3] = l[0] * c(0, 3) * (l[3] * m[4] + d[3] * m[3]);
        dm[0][4] = l[0] * d[4] * m[4] * c(0, 4);
        dm[1][1] = i[1] + l[1] * l[1] * (m[2] + m[3] + m[4]) + d[1] * d[1] * m[1];
        dm[1][2] = l[1] * d[2] * m[2] * c(1, 2);
        dm[1][3] = l[1] * c(1, 3) * (l[3] * m[4] + d[3] * m[3]);
        dm[1][4] = l[1] * d[4] * m[4] * c(1, 4);
        dm[2][2] = m[2] * d[2] * d[2] + i[2]; // printed: m_3 l_3² + I_3 (typo)
        dm[3][3] = m[4] * l[3] * l[3] + m[3] * d[3] * d[3] + i[3];
        dm[3][4] = l[3] * d[4] * m[4] * c(3, 4);
        dm[4][4] = i[4] + m[4] * d[4] * d[4]; // printed: "D_55 = D_55"
        for r in 0..NL {
            for q in 0..r {
                dm[r][q] = dm[q][r];
            }
        }
        let mut h = [[0.0; NL]; NL];
        let k12 = l[1] * (m[2] + m[3] + m[4]) + d[1] * m[1];
        let k14 = l[3] * m[4] + d[3] * m[3];
        h[0][1] = om[1] * l[0] * s(0, 1) * k12;
        h[0][2] = om[2] * l[0] * d[2] * m[2] * s(0, 2);
        h[0][3] = om[3] * l[0] * s(0, 3) * k14;
        h[0][4] = om[4] * l[0] * d[4] * m[4] * s(0, 4);
        h[1][0] = -om[0] * l[0] * s(0, 1) * k12;
        h[1][2] = om[2] * l[1] * d[2] * m[2] * s(1, 2);
        h[1][3] = om[3] * l[1] * s(1, 3) * k14;
        h[1][4] = om[4] * l[1] * d[4] * m[4] * s(1, 4);
        h[2][0] = -om[0] * l[0] * d[2] * m[2] * s(0, 2);
        h[2][1] = -om[1] * l[1] * d[2] * m[2] * s(1, 2);
        h[3][0] = -om[0] * l[0] * s(0, 3) * k14;
        h[3][1] = -om[1] * l[1] * s(1, 3) * k14;
        h[3][4] = om[4] * l[3] * d[4] * m[4] * s(3, 4);
        h[4][0] = -om[0] * l[0] * d[4] * m[4] * s(0, 4);
        h[4][1] = -om[1] * l[1] * d[4] * m[4] * s(1, 4);
        h[4][3] = -om[3] * l[3] * d[4] * m[4] * s(3, 4);
        let gv = [
            -g * th[0].sin() * (l[0] * (m[1] + m[2] + m[3] + m[4]) + d[0] * m[0]),
            -g * th[1].sin() * k12,
            -g * d[2] * m[2] * th[2].sin(),
            -g * th[3].sin() * k14,
            -g * d[4] * m[4] * th[4].sin(),
        ];
        let bias = std::array::from_fn(|r| (0..NL).map(|q| h[r][q] * om[q]).sum::<f64>() + gv[r]);
        (dm, bias)
    }

    fn test_states() -> Vec<([f64; NL], [f64; NL], [f64; NL])> {
        vec![
            (
                THETA_A,
                [-0.01, 0.06, 0.0, -0.26, 0.10],
                [1.0, -2.0, 0.5, 0.3, -0.2],
            ),
            (
                THETA_B,
                [0.10, -0.20, 0.0, -0.18, 0.08],
                [-3.0, 1.0, 2.0, -0.4, 0.1],
            ),
            (
                [0.3, -0.2, 0.15, -3.1, -2.5],
                [0.7, -1.1, 0.4, 2.0, -1.5],
                [0.2, 0.1, -0.3, 0.5, 0.05],
            ),
        ]
    }

    #[test]
    fn mass_matrix_matches_closed_form_and_appendix_a() {
        let p = FiveLink::default();
        // The benchmark's numeric A matrix.
        let a_bench = [
            [0.74, 0.51, 0.24, 0.09, 0.04],
            [0.51, 0.37125, 0.18, 0.0675, 0.03],
            [0.24, 0.18, 0.12, 0.0, 0.0],
            [0.09, 0.0675, 0.0, 0.05625, 0.03],
            [0.04, 0.03, 0.0, 0.03, 0.02],
        ];
        let a = a_matrix(&p);
        for j in 0..NL {
            for k in 0..NL {
                assert!((a[j][k] - a_bench[j][k]).abs() < 1e-12, "A[{j}][{k}]");
            }
        }
        for (th, om, _) in test_states() {
            let (dm, bias) = p.dynamics(&th, &om);
            let dc = closed_form_mass(&p, &th);
            let hc = closed_form_bias(&p, &th, &om);
            let (da, ha) = appendix_a(&p, &th, &om);
            for j in 0..NL {
                assert!(
                    (bias[j] - hc[j]).abs() < 1e-12,
                    "h[{j}] {} vs {}",
                    bias[j],
                    hc[j]
                );
                assert!((bias[j] - ha[j]).abs() < 1e-12, "h[{j}] vs Appendix A");
                for k in 0..NL {
                    assert_eq!(dm[j][k], dm[k][j], "D symmetric");
                    assert!((dm[j][k] - dc[j][k]).abs() < 1e-12, "D[{j}][{k}]");
                    assert!(
                        (dm[j][k] - da[j][k]).abs() < 1e-12,
                        "D[{j}][{k}] vs Appendix A"
                    );
                }
            }
            // Positive definite.
            let mut chol = Square::<f64, NL> { n: NL, a: dm };
            assert!(chol.cholesky_in_place().is_ok());
        }
        // Appendix A as printed is wrong in D_33: m_3 l_3² + I_3 differs from the derivation.
        let (dm, _) = p.dynamics(&THETA_A, &[0.0; NL]);
        let printed = p.mass[2] * p.length[2] * p.length[2] + p.inertia[2];
        assert!((dm[2][2] - printed).abs() > 0.1);
        // μ = Rᵀ m.
        let r = p.com_coefficients();
        let mu: Vec<f64> = (0..NL)
            .map(|j| (0..NL).map(|i| r[i][j] * p.mass[i]).sum())
            .collect();
        for (a, b) in mu.iter().zip([1.9, 1.275, 0.6, 0.225, 0.1]) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn torque_maps_and_power_balance() {
        let tau = [0.3, -1.2, 2.0, 0.7, -0.4];
        let q = generalized_forces(&tau);
        for r in 0..NL {
            let bt: f64 = (0..NL).map(|c| B[r][c] * tau[c]).sum();
            assert!((q[r] - bt).abs() < 1e-15);
        }
        let back = joint_torques(&q);
        for j in 0..NL {
            assert!((back[j] - tau[j]).abs() < 1e-14);
        }
        // Σ τ_j q̇_j = Qᵀ θ̇ = dE/dt along the dynamics.
        let p = FiveLink::default();
        for (th, om, tau) in test_states() {
            let out = p.node(&th, &om, &tau).unwrap();
            let rates = joint_rates(&om);
            let power: f64 = (0..NL).map(|j| tau[j] * rates[j]).sum();
            let qdot: f64 = generalized_forces(&tau)
                .iter()
                .zip(&om)
                .map(|(a, b)| a * b)
                .sum();
            assert!((power - qdot).abs() < 1e-12);
            let sum: f64 = out.power.iter().sum();
            assert!((sum - power).abs() < 1e-12);
            let dt = 1e-6;
            let step = |s: f64| {
                let th2: [f64; NL] = std::array::from_fn(|i| th[i] + s * om[i]);
                let om2: [f64; NL] = std::array::from_fn(|i| om[i] + s * out.accel[i]);
                p.energy(&th2, &om2)
            };
            let de = (step(dt) - step(-dt)) / (2.0 * dt);
            assert!((de - power).abs() < 1e-6, "dE/dt {de} vs power {power}");
        }
    }

    #[test]
    fn ground_reaction_and_centroidal_momentum_are_consistent() {
        let p = FiveLink::default();
        for (th, om, tau) in test_states() {
            let out = p.node(&th, &om, &tau).unwrap();
            // Direct Ḣ = Σ I θ̈ + Σ m [(c_z − z_G) c̈_x − (c_x − x_G) c̈_z] from finite differences
            // of the centre-of-mass velocities along the motion.
            let ss = SingleSupport(&p);
            let vel = |s: f64| {
                let th2: [f64; NL] =
                    std::array::from_fn(|i| th[i] + s * om[i] + 0.5 * s * s * out.accel[i]);
                let om2: [f64; NL] = std::array::from_fn(|i| om[i] + s * out.accel[i]);
                point_states(&ss, &th2, &om2)
            };
            let dt = 1e-6;
            let (pp, pm, p0) = (vel(dt), vel(-dt), vel(0.0));
            let mut h = 0.0;
            let mut f = [0.0, p.weight()];
            for i in 0..NL {
                let acc: [f64; 2] =
                    std::array::from_fn(|c| (pp.vel[i][c] - pm.vel[i][c]) / (2.0 * dt));
                h += p.inertia[i] * out.accel[i];
                h += p.mass[i]
                    * ((p0.pos[i][1] - out.com[1]) * acc[0] - (p0.pos[i][0] - out.com[0]) * acc[1]);
                f[0] += p.mass[i] * acc[0];
                f[1] += p.mass[i] * acc[1];
            }
            assert!((h - out.hdot).abs() < 1e-6, "Ḣ {h} vs {}", out.hdot);
            assert!((f[0] - out.grf[0]).abs() < 1e-6 && (f[1] - out.grf[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn cmp_is_where_the_force_line_through_the_com_meets_the_ground() {
        // x_cmp = x_zmp + Ḣ/F_z must equal x_G − z_G F_x/F_z (Appendix B), and the ZMP is the
        // point about which the ground force has no moment.
        let p = FiveLink::default();
        for (th, om, tau) in test_states() {
            let out = p.node(&th, &om, &tau).unwrap();
            let [fx, fz] = out.grf;
            let line = out.com[0] - out.com[1] * fx / fz;
            assert!((out.cmp() - line).abs() < 1e-12, "{} vs {line}", out.cmp());
            assert!((out.zmp() * fz + tau[0]).abs() < 1e-12);
        }
    }

    #[test]
    fn inverse_dynamics_inverts_forward_dynamics() {
        let p = FiveLink::default();
        for (th, om, tau) in test_states() {
            let acc = p.acceleration(&th, &om, &tau).unwrap();
            let back = p.inverse_dynamics(&th, &om, &acc);
            for j in 0..NL {
                assert!((back[j] - tau[j]).abs() < 1e-11);
            }
        }
    }

    #[test]
    fn residual_work_is_the_equations_of_motion_along_the_virtual_displacement() {
        // δθᵀ(D θ̈ + h − B τ) by d'Alembert's principle against D and h from the Jacobian
        // assembly, for an arbitrary θ̈; zero along every δθ at the forward-dynamics θ̈, where
        // the outputs are those of `node`.
        let p = FiveLink::default();
        let dth = [0.3, -1.2, 0.7, 0.25, -0.9];
        for (th, om, tau) in test_states() {
            let (mass, bias) = p.dynamics(&th, &om);
            let q = generalized_forces(&tau);
            let acc = [0.4, -2.0, 1.1, 3.0, -0.6];
            let mut want = 0.0;
            for r in 0..NL {
                let mut row = bias[r] - q[r];
                for c in 0..NL {
                    row += mass[r][c] * acc[c];
                }
                want += dth[r] * row;
            }
            let (_, work) = p.motion_and_residual_work(&th, &om, &tau, &acc, &dth);
            assert!(
                (work - want).abs() < 1e-12 * want.abs().max(1.0),
                "{work} vs {want}"
            );

            let node = p.node(&th, &om, &tau).unwrap();
            let (out, work) = p.motion_and_residual_work(&th, &om, &tau, &node.accel, &dth);
            assert!(work.abs() < 1e-12, "residual work {work} at the solved θ̈");
            let pairs = [
                (out.grf[0], node.grf[0]),
                (out.grf[1], node.grf[1]),
                (out.hdot, node.hdot),
                (out.swing_ankle[1], node.swing_ankle[1]),
                (out.power[3], node.power[3]),
            ];
            for (a, b) in pairs {
                assert!((a - b).abs() < 1e-12 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn posture_reproduces_table_2_4() {
        let p = FiveLink::default();
        let (sl, zh) = (0.15, 0.65);
        let a = p.posture([-sl / 2.0, zh], [-sl, 0.0]).unwrap();
        let b = p.posture([sl / 2.0, zh], [sl, 0.0]).unwrap();
        for i in 0..NL {
            assert!((a[i] - THETA_A[i]).abs() < 1e-6, "A θ{}: {}", i + 1, a[i]);
            assert!((b[i] - THETA_B[i]).abs() < 1e-6, "B θ{}: {}", i + 1, b[i]);
        }
        let sw = p.swing_ankle(&a);
        let hip = p.hip(&a);
        assert!((sw[0] + sl).abs() < 1e-12 && sw[1].abs() < 1e-12);
        assert!((hip[0] + sl / 2.0).abs() < 1e-12 && (hip[1] - zh).abs() < 1e-12);
        // Relabelling B gives A (B → A without 2π jumps).
        let r = relabel_angles(&b);
        for i in 0..NL {
            assert!((r[i] - a[i]).abs() < 1e-6, "relabelled θ{}", i + 1);
        }
        assert!(p.posture([0.0, 0.9], [0.0, 0.0]).is_none());
        let joints = p.joint_positions(&a);
        assert!((joints[5][0] - sw[0]).abs() < 1e-12 && (joints[2][1] - zh).abs() < 1e-12);
    }

    #[test]
    fn impact_is_plastic_admissible_and_dissipative() {
        let p = FiveLink::default();
        for sl in [0.15, 0.30] {
            let th = p.posture([sl / 2.0, 0.65], [sl, 0.0]).unwrap();
            // Table 2.4 B rates for S_L = 0.15, and a generic forward-downward touchdown.
            let om = [0.10, -0.20, 0.0, -0.18, 0.08];
            let imp = p.impact(&th, &om).unwrap();
            for k in 0..2 {
                assert!(imp.landing_velocity[k].abs() < 1e-12, "landing foot moves");
            }
            assert!(imp.energy_after < imp.energy_before, "energy must be lost");
            // (Cone ⇒ lift-off of the old stance foot is checked below over every direction
            // of the touchdown velocity, with a count of the directions inside the cone.)
            let lam = imp.impulse;
            // Impulse balance: total momentum change equals Λ (the old stance foot is free).
            let ss = SingleSupport(&p);
            let before = point_states(&ss, &th, &om);
            let fl = Floating(&p);
            let qe = [th[0], th[1], th[2], th[3], th[4], 0.0, 0.0];
            let mut ve = [0.0; 7];
            ve[..NL].copy_from_slice(&imp.rates);
            ve[5] = imp.old_stance_velocity[0];
            ve[6] = imp.old_stance_velocity[1];
            let after = point_states(&fl, &qe, &ve);
            for c in 0..2 {
                let dp: f64 = (0..NL)
                    .map(|i| p.mass[i] * (after.vel[i][c] - before.vel[i][c]))
                    .sum();
                assert!((dp - lam[c]).abs() < 1e-12, "momentum balance {c}");
            }
        }
        // Benchmark Section 4.5: at the touchdown posture, for every direction of the touchdown
        // velocity, the friction-cone rows imply v_old,z ≥ 0. Λ and v_old are linear in the
        // touchdown foot velocity, so directions on a circle suffice.
        for sl in [0.15, 0.30] {
            let th = p.posture([sl / 2.0, 0.65], [sl, 0.0]).unwrap();
            let mut checked = 0;
            for k in 0..720 {
                let ang = k as f64 * PI / 360.0;
                let v = [ang.cos(), ang.sin()];
                // Rates that produce this touchdown velocity with the least norm: pick θ̇ = Jᵀ(JJᵀ)⁻¹v.
                let om = least_norm_rates(&p, &th, v);
                let imp = p.impact(&th, &om).unwrap();
                let lam = imp.impulse;
                if 0.7 * lam[1] - lam[0] >= 0.0 && 0.7 * lam[1] + lam[0] >= 0.0 {
                    checked += 1;
                    assert!(
                        imp.old_stance_velocity[1] >= -1e-12,
                        "S_L {sl}: cone holds but v_old,z = {}",
                        imp.old_stance_velocity[1]
                    );
                }
            }
            assert!(checked > 0);
        }
    }

    /// Finding about the benchmark NLP (`docs/five_link_nlp.md`): with the torso rows (θ_3 = θ̇_3 = 0
    /// at t = 0, θ̈_3 = 0 throughout) the rates reach touchdown with θ̇_3 = 0, and periodicity
    /// then demands θ̇⁺_3 = 0 after impact too. The torso-rate jump is linear in the impulse,
    /// Δθ̇_3 = c·Λ, and the only impulse directions with c·Λ = 0 lie *outside* the μ = 0.7
    /// friction cone at both touchdown postures, so every feasible point of the benchmark has
    /// Λ = 0 (a zero-velocity touchdown) with both cone rows active: the multiplier set is
    /// unbounded there (MFCQ fails).
    #[test]
    fn zero_torso_jump_impulses_lie_outside_the_friction_cone() {
        let p = FiveLink::default();
        for sl in [0.15, 0.30] {
            let th = p.posture([sl / 2.0, 0.65], [sl, 0.0]).unwrap();
            let probe = |i: usize| {
                let mut om = [0.0; NL];
                om[i] = 1.0;
                let imp = p.impact(&th, &om).unwrap();
                (imp.impulse, imp.rates[2])
            };
            let ((a, ta), (b, tb)) = (probe(0), probe(1));
            let det = a[0] * b[1] - a[1] * b[0];
            let c = [(ta * b[1] - tb * a[1]) / det, (a[0] * tb - b[0] * ta) / det];
            for i in [3, 4] {
                let (l, t) = probe(i);
                assert!((c[0] * l[0] + c[1] * l[1] - t).abs() < 1e-12, "Δθ̇_3 is c·Λ");
            }
            // Directions with c·Λ = 0: ±(c_z, −c_x); |Λ_x/Λ_z| = |c_z/c_x|.
            let ratio = (c[1] / c[0]).abs();
            println!("S_L {sl}: c = {c:?}, zero-jump |Λx/Λz| = {ratio:.4}");
            assert!(ratio > 0.7, "a zero-torso-jump impulse fits in the cone");
        }
    }

    /// Angular rates with the smallest norm giving swing-ankle velocity `v` at `θ`.
    fn least_norm_rates(p: &FiveLink, th: &[f64; NL], v: [f64; 2]) -> [f64; NL] {
        let pts = point_states(&SingleSupport(p), th, &[0.0; NL]);
        let j = pts.jac[SWING_ANKLE];
        let g = [
            [
                (0..NL).map(|c| j[0][c] * j[0][c]).sum::<f64>(),
                (0..NL).map(|c| j[0][c] * j[1][c]).sum(),
            ],
            [
                (0..NL).map(|c| j[1][c] * j[0][c]).sum::<f64>(),
                (0..NL).map(|c| j[1][c] * j[1][c]).sum(),
            ],
        ];
        let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
        let y = [
            (g[1][1] * v[0] - g[0][1] * v[1]) / det,
            (-g[1][0] * v[0] + g[0][0] * v[1]) / det,
        ];
        std::array::from_fn(|c| j[0][c] * y[0] + j[1][c] * y[1])
    }

    #[test]
    fn table_2_4_impact_cone_and_energy() {
        // Touchdown posture B with Table 2.4's pre-impact rates: impulse inside the μ = 0.7
        // cone, energy lost, landing foot at rest.
        let p = FiveLink::default();
        let om = [0.10, -0.20, 0.0, -0.18, 0.08];
        let imp = p.impact(&THETA_B, &om).unwrap();
        let lam = imp.impulse;
        println!(
            "Λ = {lam:?}, v_old = {:?}, ΔE = {}",
            imp.old_stance_velocity,
            imp.energy_before - imp.energy_after
        );
        assert!(lam[1] > 0.0);
        assert!(
            0.7 * lam[1] - lam[0].abs() >= 0.0,
            "impulse outside the friction cone"
        );
        assert!(imp.energy_before - imp.energy_after > 0.0);
        assert!(imp.landing_velocity.iter().all(|v| v.abs() < 1e-12));
    }

    #[test]
    fn dual_derivatives_match_central_differences() {
        // State 0 has θ_3 = 0 exactly: entries like ∂c_3,z/∂θ_3 = −d_3 sin θ_3 then have a
        // zero real part but nonzero derivative parts, which must not be dropped.
        for (th, om, tau) in test_states() {
            check_dual_derivatives(th, om, tau);
        }
    }

    fn check_dual_derivatives(th: [f64; NL], om: [f64; NL], tau: [f64; NL]) {
        let p = FiveLink::default();
        let z: [f64; 15] = std::array::from_fn(|i| match i / 5 {
            0 => th[i],
            1 => om[i - 5],
            _ => tau[i - 10],
        });
        let outputs = |z: &[f64; 15]| -> Vec<f64> {
            let th = std::array::from_fn(|i| z[i]);
            let om = std::array::from_fn(|i| z[5 + i]);
            let tau = std::array::from_fn(|i| z[10 + i]);
            let o = p.node(&th, &om, &tau).unwrap();
            let mut v = o.accel.to_vec();
            v.extend(o.grf);
            v.push(o.hdot);
            v.extend(o.swing_ankle);
            let imp = p.impact(&th, &om).unwrap();
            v.extend(imp.rates);
            v.extend(imp.impulse);
            v
        };
        // First derivatives with DualSVec64<15>; second with Dual2SVec64<15>.
        let zd: [DualSVec64<15>; 15] =
            std::array::from_fn(|i| DualSVec64::from_re(z[i]).derivative(i));
        let th_d = std::array::from_fn(|i| zd[i]);
        let om_d = std::array::from_fn(|i| zd[5 + i]);
        let tau_d = std::array::from_fn(|i| zd[10 + i]);
        let o = p.node(&th_d, &om_d, &tau_d).unwrap();
        let imp = p.impact(&th_d, &om_d).unwrap();
        let mut dual: Vec<DualSVec64<15>> = o.accel.to_vec();
        dual.extend(o.grf);
        dual.push(o.hdot);
        dual.extend(o.swing_ankle);
        dual.extend(imp.rates);
        dual.extend(imp.impulse);
        let z2: [Dual2SVec64<15>; 15] =
            std::array::from_fn(|i| Dual2SVec64::from_re(z[i]).derivative(i));
        let o2 = p
            .node(
                &std::array::from_fn(|i| z2[i]),
                &std::array::from_fn(|i| z2[5 + i]),
                &std::array::from_fn(|i| z2[10 + i]),
            )
            .unwrap();
        let h = 1e-5;
        let base = outputs(&z);
        for (k, v) in dual.iter().enumerate() {
            assert!((v.re - base[k]).abs() < 1e-12);
        }
        for i in 0..15 {
            let mut zp = z;
            let mut zm = z;
            zp[i] += h;
            zm[i] -= h;
            let (fp, fm) = (outputs(&zp), outputs(&zm));
            for (k, v) in dual.iter().enumerate() {
                let fd = (fp[k] - fm[k]) / (2.0 * h);
                let ad = v.eps.unwrap_generic(nalgebra::Const::<15>, nalgebra::U1)[i];
                assert!(
                    (fd - ad).abs() < 1e-6 * fd.abs().max(1.0),
                    "output {k} var {i}: {ad} vs {fd}"
                );
            }
            // Hessian column i of θ̈_1 and F_z by differences of the dual gradient.
            let grad = |z: &[f64; 15]| {
                let zd: [DualSVec64<15>; 15] =
                    std::array::from_fn(|j| DualSVec64::from_re(z[j]).derivative(j));
                let o = p
                    .node(
                        &std::array::from_fn(|j| zd[j]),
                        &std::array::from_fn(|j| zd[5 + j]),
                        &std::array::from_fn(|j| zd[10 + j]),
                    )
                    .unwrap();
                [o.accel[0], o.grf[1], o.hdot]
                    .map(|v| v.eps.unwrap_generic(nalgebra::Const::<15>, nalgebra::U1))
            };
            let (gp, gm) = (grad(&zp), grad(&zm));
            for (k, out) in [o2.accel[0], o2.grf[1], o2.hdot].iter().enumerate() {
                let hess = out
                    .v2
                    .unwrap_generic(nalgebra::Const::<15>, nalgebra::Const::<15>);
                for j in 0..15 {
                    let fd = (gp[k][j] - gm[k][j]) / (2.0 * h);
                    assert!(
                        (fd - hess[(j, i)]).abs() < 1e-5 * fd.abs().max(1.0),
                        "Hessian of output {k} ({j}, {i}): {} vs {fd}",
                        hess[(j, i)]
                    );
                }
            }
        }
        let _ = o2.accel[0].sin();
    }
}
