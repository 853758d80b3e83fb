//! Planar kneed walkers with round (or point) feet: the Ch. 4 prototype and the validation
//! walkers of McGeer (round-foot compass gait) and Chen (kneed, point feet).
//!
//! # Conventions
//! * The ground is a straight slope of angle `γ` (0 on level ground). Positions are written in the
//!   **slope frame** `(t, n)`: `t` along the slope, pointing in the walking direction (downhill),
//!   `n` along the slope normal (up). The world frame used for gravity is `x = t cos γ + n sin γ`,
//!   `y = −t sin γ + n cos γ` (walking forward lowers the walker by `sin γ` per metre).
//! * Generalized coordinates `q = [t_h, n_h, φ1t, φ1s, φ2t, φ2s]` \[m, m, rad ×4\]: the hip in the
//!   slope frame and the absolute angles of thigh and shank of leg 1 (the stance leg of the step
//!   frame) and leg 2 (the swing leg), each measured from the slope normal, **positive when the
//!   segment's upper end is ahead of its lower end** (a leg leaning forward over its foot has a
//!   positive angle). The unit vector from a segment's lower to its upper end is
//!   `e(φ) = (sin φ, cos φ)`; `e⊥(φ) = (cos φ, −sin φ)` points forward, perpendicular to it.
//! * Knee `i` is at `hip − l_t e(φit)`; the centre of the foot arc `i` at
//!   `knee − l_s e(φis)`; the round foot of radius `r` is rigid on the shank, so its lowest point
//!   is `r` below the arc centre. `r = 0` is a point foot.
//! * Knee flexion `κ_i = φis − φit` (≥ 0: the shank trails the thigh; 0 is full extension, where
//!   the hyperextension stop sits).
//! * Rolling without slip: while foot `i` is on the ground its arc centre stays at height `r` and
//!   advances `r dφis` when the shank turns by `dφis`, so `t_C − r φis` is constant. The two
//!   constraint functions are the coordinates of the massless **rolling point**
//!   `(t_C − r φis, n_C)` (slope frame), whose Jacobian rows and `J̇ q̇` come from
//!   [`crate::mechanics`] like those of every other point.
//! * Every segment's centre of mass sits `along` metres from its upper joint towards its lower end
//!   and `forward` metres ahead of the segment axis (along `e⊥`); `inertia` is the central moment
//!   about the axis normal to the plane.
//! * The optional boom (Sec. 4.2.4) adds the effective masses it moves with the hip: `horizontal`
//!   (boom yaw inertia over the boom radius squared plus the carriage) and `vertical` (the sliding
//!   parts that follow the hip up and down and whose weight the hip carries).

use crate::mechanics::{Kinematics, Rotations};
use serde::{Deserialize, Serialize};
use stride_solvers::Real;

/// Number of generalized coordinates.
pub const NQ: usize = 6;
/// Index of `t_h` in `q`.
pub const T_H: usize = 0;
/// Index of `n_h` in `q`.
pub const N_H: usize = 1;

/// Index in `q` of the thigh angle of step-frame leg `leg` (0: stance, 1: swing).
pub const fn thigh(leg: usize) -> usize {
    2 + 2 * leg
}

/// Index in `q` of the shank angle of step-frame leg `leg` (0: stance, 1: swing).
pub const fn shank(leg: usize) -> usize {
    3 + 2 * leg
}

/// Number of points of the kinematic model (see [`Point`]).
pub const NP: usize = 13;

/// The points of [`StepFrame`]'s kinematics, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    /// Hip point mass (world frame).
    Hip,
    /// Centre of mass of the thigh of step-frame leg 0 or 1 (world frame).
    Thigh(usize),
    /// Centre of mass of the shank of step-frame leg 0 or 1 (world frame).
    Shank(usize),
    /// Boom's horizontal effective mass: `(x_hip, 0)` (world frame).
    BoomHorizontal,
    /// Boom's vertical effective mass: `(0, y_hip)` (world frame).
    BoomVertical,
    /// Knee of leg 0 or 1 (massless, world frame).
    Knee(usize),
    /// Centre of the foot arc of leg 0 or 1 (massless, **slope frame**).
    ArcCentre(usize),
    /// Rolling point `(t_C − r φs, n_C)` of leg 0 or 1 (massless, **slope frame**).
    Rolling(usize),
}

impl Point {
    /// Index into the point arrays.
    pub const fn index(self) -> usize {
        match self {
            Point::Hip => 0,
            Point::Thigh(l) => 1 + l,
            Point::Shank(l) => 3 + l,
            Point::BoomHorizontal => 5,
            Point::BoomVertical => 6,
            Point::Knee(l) => 7 + l,
            Point::ArcCentre(l) => 9 + l,
            Point::Rolling(l) => 11 + l,
        }
    }
}

/// One rigid segment (thigh or shank) of a leg.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Joint-to-joint length \[m\] (for the shank: knee to the centre of the foot arc; unused
    /// for an attachment, where it may be omitted).
    #[serde(default)]
    pub length: f64,
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass from the upper joint along the segment towards its lower end \[m\].
    pub along: f64,
    /// Centre of mass ahead of the segment axis \[m\] (default 0).
    #[serde(default)]
    pub forward: f64,
    /// Central moment of inertia about the axis normal to the plane \[kg·m²\].
    pub inertia: f64,
}

impl Segment {
    /// The segment carrying `other` rigidly as well (masses add, centre of mass by the lever
    /// rule, inertia by the parallel-axis theorem). `other`'s length is ignored.
    pub fn with_attachment(&self, other: &Segment) -> Segment {
        let mass = self.mass + other.mass;
        if mass == 0.0 {
            return *self;
        }
        let along = (self.mass * self.along + other.mass * other.along) / mass;
        let forward = (self.mass * self.forward + other.mass * other.forward) / mass;
        let d2 = |s: &Segment| (s.along - along).powi(2) + (s.forward - forward).powi(2);
        Segment {
            length: self.length,
            mass,
            along,
            forward,
            inertia: self.inertia + self.mass * d2(self) + other.inertia + other.mass * d2(other),
        }
    }
}

/// Thigh and shank of one physical leg.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegBody {
    /// Hip to knee.
    pub thigh: Segment,
    /// Knee to the centre of the foot arc.
    pub shank: Segment,
}

impl LegBody {
    /// Hip to the centre of the foot arc with the knee extended \[m\].
    pub fn length(&self) -> f64 {
        self.thigh.length + self.shank.length
    }
    /// Mass of the leg \[kg\].
    pub fn mass(&self) -> f64 {
        self.thigh.mass + self.shank.mass
    }
}

/// Effective masses the boom adds at the hip (Sec. 4.2.4); zero without a boom.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boom {
    /// Effective mass for horizontal hip motion \[kg\] (yaw inertia / radius² + carriage).
    pub horizontal: f64,
    /// Effective mass for vertical hip motion \[kg\], whose weight the hip carries.
    pub vertical: f64,
}

/// Mass and geometry of a kneed walker, SI units. `legs[0]` and `legs[1]` are the *physical*
/// legs (on the prototype: the right leg, carrying the motor housing, and the left leg).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneedBody {
    /// Hip point mass \[kg\].
    pub hip_mass: f64,
    /// The two physical legs.
    pub legs: [LegBody; 2],
    /// Foot radius `r` \[m\] (0: point feet).
    pub foot_radius: f64,
    /// Boom effective masses.
    #[serde(default)]
    pub boom: Boom,
    /// Gravitational acceleration \[m/s²\].
    pub gravity: f64,
    /// Slope `γ` \[rad\], positive downhill in the walking direction.
    pub slope: f64,
}

impl KneedBody {
    /// Mass of the walker without the boom \[kg\].
    pub fn walker_mass(&self) -> f64 {
        self.hip_mass + self.legs[0].mass() + self.legs[1].mass()
    }
    /// Whether both legs have the same segments (then the step map is the return map; otherwise
    /// the stride of two steps is).
    pub fn symmetric(&self) -> bool {
        self.legs[0] == self.legs[1]
    }
    /// The kinematics with physical leg `stance` as the step frame's leg 0.
    pub fn step_frame(&self, stance: usize) -> StepFrame<'_> {
        StepFrame { body: self, stance }
    }
}

/// A [`KneedBody`] seen in the step frame: physical leg `stance` is leg 0 of `q`.
#[derive(Clone, Copy, Debug)]
pub struct StepFrame<'a> {
    /// The walker.
    pub body: &'a KneedBody,
    /// Physical index of the stance leg.
    pub stance: usize,
}

/// `e(φ) = (sin φ, cos φ)` and `e⊥(φ) = (cos φ, −sin φ)`.
fn axes<S: Real>(phi: S) -> ([S; 2], [S; 2]) {
    let (s, c) = phi.sin_cos();
    ([s, c], [c, -s])
}

impl StepFrame<'_> {
    /// The physical leg in step-frame slot `leg`.
    pub fn leg(&self, leg: usize) -> &LegBody {
        &self.body.legs[if leg == 0 {
            self.stance
        } else {
            1 - self.stance
        }]
    }
}

/// Slope-frame to world-frame coordinates on a slope of angle `slope`.
pub(crate) fn slope_to_world<S: Real>(slope: f64, p: [S; 2]) -> [S; 2] {
    let (s, c) = slope.sin_cos();
    [p[0] * c + p[1] * s, p[1] * c - p[0] * s]
}

/// Where the parts of one leg are, in the slope frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LegPoints<S> {
    /// The knee.
    pub knee: [S; 2],
    /// The lower end of the shank (centre of the foot arc, or the ankle).
    pub end: [S; 2],
    /// Centre of mass of the thigh.
    pub thigh: [S; 2],
    /// Centre of mass of the shank.
    pub shank: [S; 2],
}

/// The point `dist` below `base` along a segment with axis `e` and forward normal `p`, moved
/// `forward` ahead of the axis.
fn below<S: Real>(base: [S; 2], (e, p): ([S; 2], [S; 2]), dist: f64, forward: f64) -> [S; 2] {
    [
        base[0] - e[0] * dist + p[0] * forward,
        base[1] - e[1] * dist + p[1] * forward,
    ]
}

/// Slope-frame points of leg `body` with its hip at `hip` and thigh and shank angles
/// `phi_thigh`, `phi_shank`.
pub(crate) fn leg_points<S: Real>(
    body: &LegBody,
    hip: [S; 2],
    phi_thigh: S,
    phi_shank: S,
) -> LegPoints<S> {
    let (thigh, shank) = (axes(phi_thigh), axes(phi_shank));
    let knee = below(hip, thigh, body.thigh.length, 0.0);
    LegPoints {
        knee,
        end: below(knee, shank, body.shank.length, 0.0),
        thigh: below(hip, thigh, body.thigh.along, body.thigh.forward),
        shank: below(knee, shank, body.shank.along, body.shank.forward),
    }
}

/// The point of a rigid attachment `part` fixed below `base` on a body at angle `phi`
/// (its `along` and `forward` offsets).
pub(crate) fn attached<S: Real>(base: [S; 2], phi: S, part: &Segment) -> [S; 2] {
    below(base, axes(phi), part.along, part.forward)
}

impl Kinematics<NQ, NP> for StepFrame<'_> {
    fn masses(&self) -> [f64; NP] {
        let mut m = [0.0; NP];
        m[Point::Hip.index()] = self.body.hip_mass;
        for leg in 0..2 {
            m[Point::Thigh(leg).index()] = self.leg(leg).thigh.mass;
            m[Point::Shank(leg).index()] = self.leg(leg).shank.mass;
        }
        m[Point::BoomHorizontal.index()] = self.body.boom.horizontal;
        m[Point::BoomVertical.index()] = self.body.boom.vertical;
        m
    }

    fn gravity(&self) -> f64 {
        self.body.gravity
    }

    fn points<S: Real>(&self, q: &[S; NQ]) -> [[S; 2]; NP] {
        let zero = S::from(0.0);
        let mut p = [[zero; 2]; NP];
        let world = |x| slope_to_world(self.body.slope, x);
        let hip = world([q[T_H], q[N_H]]);
        p[Point::Hip.index()] = hip;
        p[Point::BoomHorizontal.index()] = [hip[0], zero];
        p[Point::BoomVertical.index()] = [zero, hip[1]];
        let r = self.body.foot_radius;
        for leg in 0..2 {
            let lp = leg_points(
                self.leg(leg),
                [q[T_H], q[N_H]],
                q[thigh(leg)],
                q[shank(leg)],
            );
            p[Point::Thigh(leg).index()] = world(lp.thigh);
            p[Point::Shank(leg).index()] = world(lp.shank);
            p[Point::Knee(leg).index()] = world(lp.knee);
            p[Point::ArcCentre(leg).index()] = lp.end;
            p[Point::Rolling(leg).index()] = [lp.end[0] - q[shank(leg)] * r, lp.end[1]];
        }
        p
    }
}

impl Rotations<NQ, 4> for StepFrame<'_> {
    fn inertias(&self) -> [f64; 4] {
        let (a, b) = (self.leg(0), self.leg(1));
        [
            a.thigh.inertia,
            a.shank.inertia,
            b.thigh.inertia,
            b.shank.inertia,
        ]
    }
    fn angles<S: Real>(&self, q: &[S; NQ]) -> [S; 4] {
        [q[2], q[3], q[4], q[5]]
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mechanics::{
        add_rotational_dynamics, angle_states, free_dynamics, kinetic_energy, point_states,
        rotational_energy,
    };

    pub(crate) fn lopsided() -> KneedBody {
        let seg = |length, mass, along, forward, inertia| Segment {
            length,
            mass,
            along,
            forward,
            inertia,
        };
        KneedBody {
            hip_mass: 1.1,
            legs: [
                LegBody {
                    thigh: seg(0.2, 1.3, 0.07, 0.01, 4e-3),
                    shank: seg(0.25, 0.6, 0.12, -0.005, 3e-3),
                },
                LegBody {
                    thigh: seg(0.2, 1.0, 0.09, 0.0, 3e-3),
                    shank: seg(0.25, 0.7, 0.13, 0.0, 3.5e-3),
                },
            ],
            foot_radius: 0.05,
            boom: Boom {
                horizontal: 0.3,
                vertical: 0.2,
            },
            gravity: 9.81,
            slope: 0.03,
        }
    }

    /// The mass matrix from AD equals the one from the kinetic energy of the rigid bodies
    /// written directly (translational energy of every centre of mass plus ½ I φ̇²), for
    /// random velocities; and it is symmetric positive definite.
    #[test]
    fn mass_matrix_matches_the_kinetic_energy_and_is_spd() {
        let body = lopsided();
        let frame = body.step_frame(1);
        let q = [0.1, 0.47, 0.2, 0.35, -0.3, -0.1];
        let pts = point_states(&frame, &q, &[0.0; NQ]);
        let angles = angle_states(&frame, &q, &[0.0; NQ]);
        let mut dynamics = free_dynamics(&frame, &pts);
        add_rotational_dynamics(&frame, &angles, &mut dynamics);
        let m = dynamics.mass;
        for (seed, qd) in [
            [0.3, -0.2, 1.0, 0.5, -2.0, 0.7],
            [-1.0, 0.4, 0.1, -0.9, 0.3, 2.0],
        ]
        .iter()
        .enumerate()
        {
            let p = point_states(&frame, &q, qd);
            let a = angle_states(&frame, &q, qd);
            let direct = kinetic_energy(&frame, &p) + rotational_energy(&frame, &a);
            let quad: f64 = (0..NQ)
                .map(|i| (0..NQ).map(|j| 0.5 * qd[i] * m[i][j] * qd[j]).sum::<f64>())
                .sum();
            assert!(
                (direct - quad).abs() < 1e-12 * direct,
                "seed {seed}: {direct} vs {quad}"
            );
        }
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert_eq!(*v, m[j][i]);
            }
        }
        let mut chol = crate::mechanics::Square { n: NQ, a: m };
        assert!(chol.cholesky_in_place().is_ok(), "mass matrix not SPD");
    }

    /// The rolling point is fixed when the leg rolls: moving the hip along the rolling motion
    /// of a rigid leg (arc centre advancing `r dφ`) leaves it in place.
    #[test]
    fn rolling_point_is_invariant_under_rolling() {
        let body = lopsided();
        let frame = body.step_frame(0);
        let l = body.legs[0].length();
        let r = body.foot_radius;
        let at = |phi: f64| {
            let arc = [r * phi, r];
            let q = [
                arc[0] + l * phi.sin(),
                arc[1] + l * phi.cos(),
                phi,
                phi,
                -0.2,
                0.1,
            ];
            frame.points(&q)[Point::Rolling(0).index()]
        };
        let (a, b) = (at(-0.3), at(0.25));
        assert!((a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15);
        assert!((a[1] - r).abs() < 1e-15);
    }

    #[test]
    fn attachment_keeps_mass_and_first_moment() {
        let thigh = Segment {
            length: 0.2,
            mass: 1.0,
            along: 0.08,
            forward: 0.0,
            inertia: 3.3e-3,
        };
        let housing = Segment {
            length: 0.0,
            mass: 0.8,
            along: 0.0,
            forward: 0.0,
            inertia: 1.6e-4,
        };
        let s = thigh.with_attachment(&housing);
        assert_eq!(s.mass, 1.8);
        assert!((s.along * 1.8 - 0.08).abs() < 1e-15);
        // Inertia about the hip is additive: I + m d² of each part.
        let about_hip = |s: &Segment| s.inertia + s.mass * s.along * s.along;
        assert!((about_hip(&s) - about_hip(&thigh) - about_hip(&housing)).abs() < 1e-15);
    }
}
