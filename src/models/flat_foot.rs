//! The compliant-ankle flat-foot biped of Chapter 3 (Fig. 3.1a, Table 3.2).
//!
//! # Conventions
//! * Generalized coordinates (Eq. 3.3) `q = [x_h, y_h, θ1, θ2, θf1, θf2]`: hip position \[m\] in a
//!   ground frame (x forward = walking direction, y up, ground at y = 0); leg angles θi \[rad\]
//!   measured counter-clockwise from the downward vertical, so θi > 0 puts foot i ahead of the
//!   hip; foot angles θfi \[rad\] counter-clockwise from +x, so θfi < 0 lowers the toe.
//! * Leg i runs from the hip to ankle i: `a_i = (x_h + l sin θi, y_h − l cos θi)`.
//! * Foot i has the sole direction `u_i = (cos θfi, sin θfi)` (heel → toe) and the sole normal
//!   `n_i = (sin θfi, −cos θfi)` (ankle → sole). The sole is `h_a` below the ankle; the heel is
//!   `l_b` behind and the toe `l_f` ahead of the ankle's foot point; the foot mass sits on the
//!   sole `c_f` ahead of the ankle (see [`FootMassReference`]).
//! * Hip spring `K_h` on `θ1 − θ2` (neutral: legs coincident). Ankle spring on `θi − θfi`
//!   (neutral: leg perpendicular to the foot) with the two-sided stiffness of Eq. 3.1:
//!   frontside `K_ft` while `θi > θfi` (angle between forefoot and leg above 90°, hip behind the
//!   ankle), backside `r·K_ft` otherwise. Ankle damper `B_a` on `θ̇i − θ̇fi` (Eq. 3.10).
//! * Hip torque `τ_hip` only in single support (Eq. 3.11), applied to the swing leg against the
//!   stance leg: generalized force `+τ_hip` on the swing leg's angle, `−τ_hip` on the stance
//!   leg's. With leg 1 in stance this is Eq. 3.11's `[0, 0, −τ, τ, 0, 0]`.

use crate::mechanics::Kinematics;
use serde::{Deserialize, Serialize};
use stride_solvers::Real;

/// Number of generalized coordinates.
pub const NQ: usize = 6;
/// Number of points: hip, leg 1, leg 2, foot 1, foot 2 (masses), heel 1, toe 1, heel 2, toe 2.
pub const NP: usize = 9;
/// Index of `x_h` in `q`.
pub const X_H: usize = 0;
/// Index of `y_h` in `q`.
pub const Y_H: usize = 1;
/// Index of θ1; θ2 is `THETA + 1`.
pub const THETA: usize = 2;
/// Index of θf1; θf2 is `THETA_F + 1`.
pub const THETA_F: usize = 4;
/// Index of the first contact point (heel 1) among the points; order heel 1, toe 1, heel 2, toe 2.
pub const FIRST_CONTACT_POINT: usize = 5;

/// Where Table 3.2's foot-mass distance `l_fc` is measured from.
///
/// The prose says "distance from the toe to the mass center of each foot"; Eq. 3.9 and
/// Appendix C place the foot mass `l_fc` ahead of the ankle. The default is the equations'.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FootMassReference {
    /// `c_f = l_fc` ahead of the ankle (Eq. 3.9, Appendix C).
    #[default]
    Ankle,
    /// `c_f = l_f − l_fc`: `l_fc` behind the toe (the prose of Section 3.1).
    Toe,
}

/// Mass and geometry of the walker (Table 3.2), SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Hip mass `m_h` \[kg\].
    pub hip_mass: f64,
    /// Leg mass `m_l` \[kg\] (each leg).
    pub leg_mass: f64,
    /// Foot mass `m_f` \[kg\] (each foot).
    pub foot_mass: f64,
    /// Leg length `l` \[m\], hip to ankle.
    pub leg_length: f64,
    /// Distance `l_c` \[m\] from the hip to the leg's mass centre.
    pub leg_com: f64,
    /// Foot mass-centre distance `l_fc` \[m\], read according to `foot_mass_from`.
    pub foot_com: f64,
    /// Which point `foot_com` is measured from.
    #[serde(default)]
    pub foot_mass_from: FootMassReference,
    /// Ankle to toe, along the sole, `l_f` \[m\].
    pub ankle_to_toe: f64,
    /// Ankle to heel, along the sole, `l_b` \[m\].
    pub ankle_to_heel: f64,
    /// Ankle to sole `h_a` \[m\].
    pub ankle_height: f64,
    /// Gravitational acceleration `g` [m/s²].
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_gravity() -> f64 {
    9.81
}

impl Default for Geometry {
    /// Table 3.2.
    fn default() -> Self {
        Self {
            hip_mass: 1.0,
            leg_mass: 0.3,
            foot_mass: 0.1,
            leg_length: 1.0,
            leg_com: 0.40,
            foot_com: 0.04,
            foot_mass_from: FootMassReference::Ankle,
            ankle_to_toe: 0.07,
            ankle_to_heel: 0.03,
            ankle_height: 0.03,
            gravity: 9.81,
        }
    }
}

impl Geometry {
    /// Foot-mass offset `c_f` \[m\] ahead of the ankle along the sole.
    pub fn foot_mass_offset(&self) -> f64 {
        match self.foot_mass_from {
            FootMassReference::Ankle => self.foot_com,
            FootMassReference::Toe => self.ankle_to_toe - self.foot_com,
        }
    }

    /// Total mass \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.hip_mass + 2.0 * (self.leg_mass + self.foot_mass)
    }
}

/// Spring, damper and actuator parameters: the quantities a study sweeps or optimises.
///
/// Generic over the scalar so that sensitivities with respect to them can be carried by dual
/// numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation<S> {
    /// Frontside ankle stiffness `K_ft` [N·m/rad].
    pub k_ft: S,
    /// Ratio `r = K_bk / K_ft` of backside to frontside ankle stiffness [-].
    pub ratio: S,
    /// Hip spring stiffness `K_h` [N·m/rad].
    pub k_h: S,
    /// Ankle viscous damping `B_a` [N·m·s/rad].
    pub b_a: S,
    /// Constant hip torque `τ_hip` [N·m] in single support.
    pub tau_hip: S,
}

impl Actuation<f64> {
    /// Lifts the parameters into another scalar type (no derivative parts).
    pub fn lift<S: Real>(&self) -> Actuation<S> {
        Actuation {
            k_ft: S::from(self.k_ft),
            ratio: S::from(self.ratio),
            k_h: S::from(self.k_h),
            b_a: S::from(self.b_a),
            tau_hip: S::from(self.tau_hip),
        }
    }
}

/// The walker's two legs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Leg {
    /// Leg 1 (stance leg at the start of a step).
    One,
    /// Leg 2 (swing leg of the step).
    Two,
}

impl Leg {
    /// 0 for leg 1, 1 for leg 2.
    pub fn index(self) -> usize {
        match self {
            Leg::One => 0,
            Leg::Two => 1,
        }
    }
    /// The other leg.
    pub fn other(self) -> Leg {
        match self {
            Leg::One => Leg::Two,
            Leg::Two => Leg::One,
        }
    }
}

/// Which branch of the two-sided ankle spring (Eq. 3.1) is in force at each ankle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnkleBranch {
    /// `θi > θfi`: stiffness `K_ft`.
    Front,
    /// `θi ≤ θfi`: stiffness `r·K_ft`.
    Back,
}

impl AnkleBranch {
    /// The branch that Eq. 3.1 assigns to the ankle deflection `θi − θfi`.
    pub fn of(deflection: f64) -> Self {
        if deflection > 0.0 {
            AnkleBranch::Front
        } else {
            AnkleBranch::Back
        }
    }
}

impl Kinematics<NQ, NP> for Geometry {
    fn masses(&self) -> [f64; NP] {
        let (h, l, f) = (self.hip_mass, self.leg_mass, self.foot_mass);
        [h, l, l, f, f, 0.0, 0.0, 0.0, 0.0]
    }

    fn gravity(&self) -> f64 {
        self.gravity
    }

    fn base_translation(&self) -> Option<[usize; 2]> {
        Some([X_H, Y_H])
    }

    fn points<S: Real>(&self, q: &[S; NQ]) -> [[S; 2]; NP] {
        let (xh, yh) = (q[X_H], q[Y_H]);
        let cf = self.foot_mass_offset();
        let leg = [q[THETA].sin_cos(), q[THETA + 1].sin_cos()];
        let foot = [q[THETA_F].sin_cos(), q[THETA_F + 1].sin_cos()];
        let along_leg = |i: usize, r: f64| [xh + leg[i].0 * r, yh - leg[i].1 * r];
        // Point on the sole of foot i at distance `s` ahead of the ankle.
        let sole = |i: usize, s: f64| {
            let a = along_leg(i, self.leg_length);
            let (sf, cf_) = foot[i];
            [
                a[0] + sf * self.ankle_height + cf_ * s,
                a[1] - cf_ * self.ankle_height + sf * s,
            ]
        };
        [
            [xh, yh],
            along_leg(0, self.leg_com),
            along_leg(1, self.leg_com),
            sole(0, cf),
            sole(1, cf),
            sole(0, -self.ankle_to_heel),
            sole(0, self.ankle_to_toe),
            sole(1, -self.ankle_to_heel),
            sole(1, self.ankle_to_toe),
        ]
    }
}

/// Generalized forces `Q(q, q̇)` of springs, dampers and hip torque (Eqs. 3.8, 3.10, 3.11).
///
/// `branches` fixes the ankle stiffness branch of each leg (decided by the hybrid mode, so the
/// right-hand side stays smooth between located switching events); `swing` is the swing leg in
/// single support (`None`: no hip torque).
pub fn generalized_forces<S: Real>(
    act: &Actuation<S>,
    q: &[S; NQ],
    qdot: &[S; NQ],
    branches: [AnkleBranch; 2],
    swing: Option<Leg>,
) -> [S; NQ] {
    let zero = S::from(0.0);
    let mut f = [zero; NQ];
    let hip = act.k_h * (q[THETA] - q[THETA + 1]);
    f[THETA] -= hip;
    f[THETA + 1] += hip;
    for (i, branch) in branches.iter().enumerate() {
        let torque = ankle_torque(
            act.k_ft,
            act.ratio,
            act.b_a,
            *branch,
            q[THETA + i] - q[THETA_F + i],
            qdot[THETA + i] - qdot[THETA_F + i],
        );
        f[THETA + i] -= torque;
        f[THETA_F + i] += torque;
    }
    if let Some(leg) = swing {
        f[THETA + leg.index()] += act.tau_hip;
        f[THETA + leg.other().index()] -= act.tau_hip;
    }
    f
}

/// Torque of a two-sided ankle spring and damper (Eqs. 3.1, 3.10) at deflection `θ − θf`
/// \[rad\] and its rate \[rad/s\]: `K (θ − θf) + B_a (θ̇ − θ̇f)` \[N·m\], with `K = K_ft` on the
/// frontside branch and `r K_ft` on the backside one.
pub fn ankle_torque<S: Real>(
    k_ft: S,
    ratio: S,
    damping: S,
    branch: AnkleBranch,
    deflection: S,
    rate: S,
) -> S {
    let k = match branch {
        AnkleBranch::Front => k_ft,
        AnkleBranch::Back => k_ft * ratio,
    };
    k * deflection + damping * rate
}

/// Elastic energy of hip and ankle springs \[J\] (Eq. 3.8, two-sided ankle stiffness).
pub fn elastic_energy(act: &Actuation<f64>, q: &[f64; NQ]) -> f64 {
    let hip = q[THETA] - q[THETA + 1];
    let mut e = 0.5 * act.k_h * hip * hip;
    for i in 0..2 {
        let d = q[THETA + i] - q[THETA_F + i];
        e += 0.5 * ankle_torque(act.k_ft, act.ratio, 0.0, AnkleBranch::of(d), d, 0.0) * d;
    }
    e
}
