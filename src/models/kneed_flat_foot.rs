//! The Ch. 4 prototype on the compliant-ankle flat feet of Ch. 3 (thesis Sec. 5.2, future work
//! item 5): the kneed body of [`crate::models::kneed`] with each round foot replaced by a rigid
//! flat foot on a two-sided ankle spring and damper.
//!
//! # Conventions (those of [`crate::models::kneed`], extended)
//! * `q = [t_h, n_h, φ1t, φ1s, φ2t, φ2s, φ1f, φ2f]` \[m, m, rad ×6\]: the kneed walker's six
//!   coordinates and the absolute angles of the two feet. A foot's angle is that of its sole's
//!   normal from the slope normal, with the same sense as the leg angles: the sole runs from heel
//!   to toe along `e⊥(φf) = (cos φf, −sin φf)`, so `φf = 0` is a foot flat on the ground and
//!   `φf > 0` lowers the toe.
//! * The shank's lower end is the **ankle**; the sole is `h_a` below it along `−e(φf)`, the heel
//!   `l_b` behind and the toe `l_f` ahead of the ankle's sole point. Heel and toe are the contact
//!   points (slope frame, height `n` above the ground); the foot's centre of mass sits
//!   `com_below_ankle` below the ankle and `com_ahead` ahead of it, in the foot's frame.
//! * Ankle spring and damper (Eq. 3.1, 3.10) on the angle between shank and sole normal. Every
//!   angle here is the mirror image of Ch. 3's (Ch. 3 measures counter-clockwise with the walker
//!   facing +x, this model clockwise), so Ch. 3's deflection `θi − θfi` is `φif − φis` here: the
//!   **frontside** stiffness `K_ft` acts while `φif > φis` (the hip behind the ankle), the
//!   backside `r K_ft` otherwise, exactly as in Ch. 3.

use super::flat_foot::{ankle_torque, AnkleBranch};
use super::kneed::{
    attached, leg_points, shank, slope_to_world, thigh, KneedBody, Segment, StepFrame, N_H, T_H,
};
use crate::mechanics::{Kinematics, Rotations};
use serde::{Deserialize, Serialize};
use stride_solvers::Real;

/// Number of generalized coordinates.
pub const NQ: usize = 8;

/// Index in `q` of the foot angle of step-frame leg `leg` (0: stance, 1: swing).
pub const fn foot(leg: usize) -> usize {
    6 + leg
}

/// Number of points of the kinematic model (see [`Point`]).
pub const NP: usize = 15;

/// Index of the first contact point (heel of leg 0); toe 0, heel 1, toe 1 follow.
pub const FIRST_CONTACT_POINT: usize = 11;

/// The points of [`FlatFootFrame`]'s kinematics, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    /// Hip point mass (world frame).
    Hip,
    /// Centre of mass of the thigh of step-frame leg 0 or 1 (world frame).
    Thigh(usize),
    /// Centre of mass of the shank (world frame).
    Shank(usize),
    /// Centre of mass of the foot (world frame).
    Foot(usize),
    /// Boom's horizontal effective mass (world frame).
    BoomHorizontal,
    /// Boom's vertical effective mass (world frame).
    BoomVertical,
    /// Ankle (massless, **slope frame**).
    Ankle(usize),
    /// Heel (massless, slope frame).
    Heel(usize),
    /// Toe (massless, slope frame).
    Toe(usize),
}

impl Point {
    /// Index into the point arrays.
    pub const fn index(self) -> usize {
        match self {
            Point::Hip => 0,
            Point::Thigh(l) => 1 + l,
            Point::Shank(l) => 3 + l,
            Point::Foot(l) => 5 + l,
            Point::BoomHorizontal => 7,
            Point::BoomVertical => 8,
            Point::Ankle(l) => 9 + l,
            Point::Heel(l) => FIRST_CONTACT_POINT + 2 * l,
            Point::Toe(l) => FIRST_CONTACT_POINT + 2 * l + 1,
        }
    }
}

/// Geometry and mass of one rigid flat foot, SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFoot {
    /// Ankle to sole `h_a` \[m\].
    pub ankle_height: f64,
    /// Ankle to toe along the sole `l_f` \[m\].
    pub ankle_to_toe: f64,
    /// Ankle to heel along the sole `l_b` \[m\].
    pub ankle_to_heel: f64,
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass below the ankle, towards the sole \[m\].
    pub com_below_ankle: f64,
    /// Centre of mass ahead of the ankle, along the sole \[m\].
    pub com_ahead: f64,
    /// Central moment of inertia \[kg·m²\].
    pub inertia: f64,
}

impl FlatFoot {
    /// The foot as a rigid part hanging below the ankle.
    fn part(&self) -> Segment {
        Segment {
            length: 0.0,
            mass: self.mass,
            along: self.com_below_ankle,
            forward: self.com_ahead,
            inertia: self.inertia,
        }
    }

    /// The point of the sole `s` ahead of the ankle's sole point.
    fn sole(&self, s: f64) -> Segment {
        Segment {
            length: 0.0,
            mass: 0.0,
            along: self.ankle_height,
            forward: s,
            inertia: 0.0,
        }
    }
}

/// Two-sided ankle spring and damper of both feet (Eqs. 3.1, 3.10), generic over the scalar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnkleSprings<S> {
    /// Frontside stiffness `K_ft` \[N·m/rad\].
    pub stiffness: S,
    /// Ratio `r = K_bk / K_ft`.
    pub ratio: S,
    /// Damping `B_a` \[N·m·s/rad\].
    pub damping: S,
}

impl<S: Real> AnkleSprings<S> {
    /// Ch. 3's ankle deflection `θi − θfi` of step-frame leg `leg`, `φif − φis` here, and its
    /// rate.
    pub fn deflection(q: &[S; NQ], qdot: &[S; NQ], leg: usize) -> (S, S) {
        (
            q[foot(leg)] - q[shank(leg)],
            qdot[foot(leg)] - qdot[shank(leg)],
        )
    }

    /// Adds the ankle torques of both legs to the generalized forces `f`.
    pub fn add_forces(
        &self,
        q: &[S; NQ],
        qdot: &[S; NQ],
        branches: [AnkleBranch; 2],
        f: &mut [S; NQ],
    ) {
        for (leg, branch) in branches.iter().enumerate() {
            let (d, rate) = Self::deflection(q, qdot, leg);
            let tau = ankle_torque(self.stiffness, self.ratio, self.damping, *branch, d, rate);
            f[shank(leg)] += tau;
            f[foot(leg)] -= tau;
        }
    }

    /// Elastic energy of both ankle springs \[J\].
    pub fn energy(&self, q: &[S; NQ]) -> S {
        let zero = [S::from(0.0); NQ];
        (0..2).fold(S::from(0.0), |acc, leg| {
            let d = Self::deflection(q, &zero, leg).0;
            let branch = AnkleBranch::of(stride_solvers::re(d));
            acc + ankle_torque(
                self.stiffness,
                self.ratio,
                S::from(0.0),
                branch,
                d,
                S::from(0.0),
            ) * d
                * 0.5
        })
    }
}

impl AnkleSprings<f64> {
    /// The same springs on scalar `T` (as constants).
    pub fn lift<T: Real>(&self) -> AnkleSprings<T> {
        AnkleSprings {
            stiffness: T::from(self.stiffness),
            ratio: T::from(self.ratio),
            damping: T::from(self.damping),
        }
    }
}

/// A kneed body on flat feet seen in the step frame: physical leg `legs.stance` is leg 0.
#[derive(Clone, Copy, Debug)]
pub struct FlatFootFrame<'a> {
    /// The kneed body in the step frame (its `foot_radius` is unused).
    pub legs: StepFrame<'a>,
    /// Both feet.
    pub foot: &'a FlatFoot,
}

impl<'a> FlatFootFrame<'a> {
    /// The frame with physical leg `stance` as leg 0.
    pub fn new(body: &'a KneedBody, foot: &'a FlatFoot, stance: usize) -> Self {
        FlatFootFrame {
            legs: body.step_frame(stance),
            foot,
        }
    }

    /// The walker's mass without the boom \[kg\].
    pub fn walker_mass(&self) -> f64 {
        self.legs.body.walker_mass() + 2.0 * self.foot.mass
    }

    /// Hip to ankle with the knee extended of step-frame leg `leg` \[m\].
    pub fn leg_length(&self, leg: usize) -> f64 {
        self.legs.leg(leg).length()
    }
}

impl Kinematics<NQ, NP> for FlatFootFrame<'_> {
    fn masses(&self) -> [f64; NP] {
        let body = self.legs.body;
        let mut m = [0.0; NP];
        m[Point::Hip.index()] = body.hip_mass;
        for leg in 0..2 {
            m[Point::Thigh(leg).index()] = self.legs.leg(leg).thigh.mass;
            m[Point::Shank(leg).index()] = self.legs.leg(leg).shank.mass;
            m[Point::Foot(leg).index()] = self.foot.mass;
        }
        m[Point::BoomHorizontal.index()] = body.boom.horizontal;
        m[Point::BoomVertical.index()] = body.boom.vertical;
        m
    }

    fn gravity(&self) -> f64 {
        self.legs.body.gravity
    }

    fn points<S: Real>(&self, q: &[S; NQ]) -> [[S; 2]; NP] {
        let zero = S::from(0.0);
        let mut p = [[zero; 2]; NP];
        let world = |x| slope_to_world(self.legs.body.slope, x);
        let hip = [q[T_H], q[N_H]];
        let hip_world = world(hip);
        p[Point::Hip.index()] = hip_world;
        p[Point::BoomHorizontal.index()] = [hip_world[0], zero];
        p[Point::BoomVertical.index()] = [zero, hip_world[1]];
        let f = self.foot;
        for leg in 0..2 {
            let lp = leg_points(self.legs.leg(leg), hip, q[thigh(leg)], q[shank(leg)]);
            let phi = q[foot(leg)];
            p[Point::Thigh(leg).index()] = world(lp.thigh);
            p[Point::Shank(leg).index()] = world(lp.shank);
            p[Point::Foot(leg).index()] = world(attached(lp.end, phi, &f.part()));
            p[Point::Ankle(leg).index()] = lp.end;
            p[Point::Heel(leg).index()] = attached(lp.end, phi, &f.sole(-f.ankle_to_heel));
            p[Point::Toe(leg).index()] = attached(lp.end, phi, &f.sole(f.ankle_to_toe));
        }
        p
    }
}

impl Rotations<NQ, 6> for FlatFootFrame<'_> {
    fn inertias(&self) -> [f64; 6] {
        let (a, b) = (self.legs.leg(0), self.legs.leg(1));
        [
            a.thigh.inertia,
            a.shank.inertia,
            b.thigh.inertia,
            b.shank.inertia,
            self.foot.inertia,
            self.foot.inertia,
        ]
    }
    fn angles<S: Real>(&self, q: &[S; NQ]) -> [S; 6] {
        [q[2], q[3], q[4], q[5], q[6], q[7]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::{
        add_rotational_dynamics, angle_states, free_dynamics, kinetic_energy, point_states,
        rotational_energy, Square,
    };
    use crate::models::kneed::tests::lopsided;

    pub(crate) fn foot() -> FlatFoot {
        FlatFoot {
            ankle_height: 0.05,
            ankle_to_toe: 0.07,
            ankle_to_heel: 0.03,
            mass: 0.05,
            com_below_ankle: 0.03,
            com_ahead: 0.02,
            inertia: 4e-5,
        }
    }

    /// A flat foot on the ground has heel and toe at height 0 and `l_f + l_b` apart, with the
    /// ankle `h_a` above the sole.
    #[test]
    fn flat_foot_points() {
        let body = lopsided();
        let f = foot();
        let frame = FlatFootFrame::new(&body, &f, 0);
        let l = frame.leg_length(0);
        let th: f64 = 0.2;
        let q = [
            l * th.sin(),
            f.ankle_height + l * th.cos(),
            th,
            th,
            -0.1,
            0.0,
            0.0,
            0.3,
        ];
        let p = frame.points(&q);
        let (heel, toe, ankle) = (
            p[Point::Heel(0).index()],
            p[Point::Toe(0).index()],
            p[Point::Ankle(0).index()],
        );
        assert!(heel[1].abs() < 1e-15 && toe[1].abs() < 1e-15);
        assert!((toe[0] - heel[0] - 0.1).abs() < 1e-15);
        assert!((ankle[0] - heel[0] - f.ankle_to_heel).abs() < 1e-15);
        assert!((ankle[1] - f.ankle_height).abs() < 1e-15);
        // A positive foot angle lowers the toe.
        let tilted = frame.points(&[q[0], q[1], q[2], q[3], q[4], q[5], 0.1, 0.3]);
        assert!(tilted[Point::Toe(0).index()][1] < tilted[Point::Heel(0).index()][1]);
    }

    /// The AD mass matrix equals the one of the kinetic energy of the rigid bodies written
    /// directly, and is symmetric positive definite.
    #[test]
    fn mass_matrix_matches_the_kinetic_energy_and_is_spd() {
        let body = lopsided();
        let f = foot();
        let frame = FlatFootFrame::new(&body, &f, 1);
        let q = [0.1, 0.47, 0.2, 0.35, -0.3, -0.1, 0.05, -0.2];
        let pts = point_states(&frame, &q, &[0.0; NQ]);
        let angles = angle_states(&frame, &q, &[0.0; NQ]);
        let mut dynamics = free_dynamics(&frame, &pts);
        add_rotational_dynamics(&frame, &angles, &mut dynamics);
        let m = dynamics.mass;
        let qd = [0.3, -0.2, 1.0, 0.5, -2.0, 0.7, 1.3, -0.4];
        let p = point_states(&frame, &q, &qd);
        let a = angle_states(&frame, &q, &qd);
        let direct = kinetic_energy(&frame, &p) + rotational_energy(&frame, &a);
        let quad: f64 = (0..NQ)
            .map(|i| (0..NQ).map(|j| 0.5 * qd[i] * m[i][j] * qd[j]).sum::<f64>())
            .sum();
        assert!((direct - quad).abs() < 1e-12 * direct, "{direct} vs {quad}");
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert_eq!(*v, m[j][i]);
            }
        }
        let mut chol = Square { n: NQ, a: m };
        assert!(chol.cholesky_in_place().is_ok(), "mass matrix not SPD");
    }

    /// The ankle torques are minus the gradient of the spring energy (damping off), on both
    /// branches.
    #[test]
    fn ankle_forces_are_the_energy_gradient() {
        let springs = AnkleSprings {
            stiffness: 2.0,
            ratio: 0.3,
            damping: 0.0,
        };
        for q6 in [0.1, -0.15] {
            let q = [0.0, 0.5, 0.1, 0.05, -0.2, -0.1, q6, -0.3];
            let branches =
                [0, 1].map(|l| AnkleBranch::of(AnkleSprings::deflection(&q, &[0.0; NQ], l).0));
            let mut f = [0.0; NQ];
            springs.add_forces(&q, &[0.0; NQ], branches, &mut f);
            for i in 0..NQ {
                let h = 1e-6;
                let (mut a, mut b) = (q, q);
                a[i] += h;
                b[i] -= h;
                let grad = (springs.energy(&a) - springs.energy(&b)) / (2.0 * h);
                assert!((f[i] + grad).abs() < 1e-7, "q{i}: {} vs {}", f[i], -grad);
            }
        }
    }
}
