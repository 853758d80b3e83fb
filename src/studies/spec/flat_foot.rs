//! The flat-foot walker of Chapter 3 as a study sees it.

use super::SolverSpec;
use crate::check::{Checker, FieldError};
use crate::models::flat_foot::{Actuation, Geometry};
use serde::{Deserialize, Serialize};

/// Spring, damper and torque parameters, named as in a problem file's `[actuation]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationSpec {
    /// Frontside ankle stiffness `K_ft` [N·m/rad].
    pub k_ft: f64,
    /// Backside-to-frontside stiffness ratio `r` [-] (1: uniform ankle stiffness).
    #[serde(default = "one")]
    pub ratio: f64,
    /// Hip spring stiffness `K_h` [N·m/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub k_h: f64,
    /// Ankle damping `B_a` [N·m·s/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub b_a: f64,
    /// Hip torque `τ_hip` [N·m] applied in single support.
    pub tau_hip: f64,
}

fn one() -> f64 {
    1.0
}

impl ActuationSpec {
    /// As model parameters.
    pub fn actuation(&self) -> Actuation<f64> {
        Actuation {
            k_ft: self.k_ft,
            ratio: self.ratio,
            k_h: self.k_h,
            b_a: self.b_a,
            tau_hip: self.tau_hip,
        }
    }
}

/// Initial guess of the section state `(θ1, θ2, θ̇1)` [rad, rad, rad/s].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFootGuess {
    /// Leg 1 (front, flat foot) angle \[rad\].
    pub theta1: f64,
    /// Leg 2 (rear, on its toe) angle \[rad\].
    pub theta2: f64,
    /// Leg 1 angular velocity [rad/s].
    pub dtheta1: f64,
}

impl FlatFootGuess {
    /// The guess as a section state `[θ1, θ2, θ̇1]` [rad, rad, rad/s].
    pub fn state(&self) -> [f64; 3] {
        [self.theta1, self.theta2, self.dtheta1]
    }
}

/// The flat-foot walker: masses and lengths, springs and torque, the fall angle, the Newton
/// guess and the solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatFootSpec {
    /// Masses and lengths (defaults: Table 3.2).
    pub geometry: Geometry,
    /// Springs, damper and hip torque.
    pub actuation: ActuationSpec,
    /// Stance-leg angle beyond which the walker has fallen \[deg\].
    pub fall_angle_deg: f64,
    /// Newton starting point.
    pub guess: FlatFootGuess,
    /// Solver settings.
    pub solver: SolverSpec,
}

impl FlatFootSpec {
    /// The default fall angle \[deg\].
    pub const FALL_ANGLE_DEG: f64 = 60.0;

    /// Checks the model, the guess and the solver settings for physical sense, as when a
    /// problem file is read; `Err(FieldError)` names the first offending field. Every
    /// variant a study generates goes through this ([`crate::studies::sweep::problem_at`]).
    pub fn validate(&self) -> Result<(), FieldError> {
        let mut c = Checker::default();
        let g = &self.geometry;
        for (name, v) in [
            ("hip_mass", g.hip_mass),
            ("leg_mass", g.leg_mass),
            ("foot_mass", g.foot_mass),
            ("leg_length", g.leg_length),
            ("ankle_to_toe", g.ankle_to_toe),
            ("ankle_to_heel", g.ankle_to_heel),
            ("ankle_height", g.ankle_height),
            ("gravity", g.gravity),
        ] {
            c.positive(&format!("geometry.{name}"), v);
        }
        c.range("geometry.leg_com", g.leg_com, 0.0, g.leg_length);
        c.range("geometry.foot_com", g.foot_com, 0.0, g.ankle_to_toe);
        let a = &self.actuation;
        c.positive("actuation.k_ft", a.k_ft);
        c.positive("actuation.ratio", a.ratio);
        c.non_negative("actuation.k_h", a.k_h);
        c.non_negative("actuation.b_a", a.b_a);
        c.finite("actuation.tau_hip", a.tau_hip);
        c.range("fall_angle_deg", self.fall_angle_deg, 1.0, 89.0);
        c.range("guess.theta1", self.guess.theta1, -1.5, 1.5);
        c.range("guess.theta2", self.guess.theta2, -1.5, 1.5);
        c.finite("guess.dtheta1", self.guess.dtheta1);
        self.solver.check(&mut c);
        c.result()
    }
}
