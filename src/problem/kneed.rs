//! Problem files of kneed walkers (`model = "kneed"`): the Ch. 4 prototype and the validation
//! walkers (McGeer's round-foot compass gait, Chen's kneed walker).
//!
//! Angles and sign conventions are those of [`crate::models::kneed`]: leg angles from the slope
//! normal, positive when a segment's upper end is ahead of its lower end, so right after heel
//! strike the stance angle `theta1` is negative.

use super::{check_solver, Checker, SolverSpec};
use crate::hybrid::kneed::KneedWalker;
use crate::models::hip_servo::{HipActuation, KneeControl};
use crate::models::kneed::{Boom, KneedBody, LegBody, Segment};
use serde::{Deserialize, Serialize};

/// A kneed-walker problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneedProblem {
    /// Must be `"kneed"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Ground and gravity.
    pub ground: GroundSpec,
    /// Hip point mass \[kg\].
    pub hip_mass: f64,
    /// Foot radius \[m\] (0: point feet); the arc centre is at the end of the shank.
    pub foot_radius: f64,
    /// Both legs (thigh, shank).
    pub leg: LegBody,
    /// A rigid attachment on physical leg 0's thigh (the prototype's motor, gearbox and encoder
    /// housing on the right thigh, Sec. 4.2.1); makes the legs differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_housing: Option<Segment>,
    /// The boom's effective masses at the hip (Sec. 4.2.4).
    #[serde(default)]
    pub boom: Boom,
    /// Knee latches.
    pub knees: KneesSpec,
    /// Series-elastic hip (Sec. 4.2.1); absent for passive walkers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip: Option<HipSpec>,
    /// Energy bookkeeping of the electrical parts (Sec. 4.4).
    #[serde(default)]
    pub electrical: ElectricalSpec,
    /// Whether the swing foot may pass through the ground behind the stance foot.
    #[serde(default)]
    pub allow_scuffing: bool,
    /// Newton starting point.
    pub guess: KneedGuess,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// A design optimisation (`stride optimise`); defaults apply without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimise: Option<crate::studies::kneed_optimise::KneedOptimiseSpec>,
}

/// Ground and gravity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundSpec {
    /// Gravitational acceleration \[m/s²\].
    pub gravity: f64,
    /// Slope \[rad\], positive downhill.
    pub slope: f64,
}

/// Knee control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneesSpec {
    /// `"locked"` (compass walker) or `"latched"` (spring-loaded latches).
    pub control: String,
    /// Latch pull after heel strike \[s\].
    #[serde(default)]
    pub release_delay: f64,
    /// Solenoid on-time \[s\] (0: the bolt is out again at once).
    #[serde(default)]
    pub solenoid_time: f64,
}

/// Series-elastic hip and its servo.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HipSpec {
    /// Spring stiffness \[N·m/rad\].
    pub stiffness: f64,
    /// Neutral-angle set point in the step frame \[rad\].
    pub amplitude: f64,
    /// Viscous hip friction \[N·m·s/rad\].
    #[serde(default)]
    pub damping: f64,
    /// Servo time constant \[s\] (2 % settling in 4 time constants without the power limit).
    pub time_constant: f64,
    /// Motor rating \[W\] (electrical input limit; 0 or absent: no limit).
    #[serde(default)]
    pub motor_power: f64,
    /// Motor start after heel strike \[s\].
    pub motor_delay: f64,
}

/// Efficiencies and the solenoid's electrical rating (Sec. 4.4.1–4.4.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElectricalSpec {
    /// Motor efficiency.
    pub motor_efficiency: f64,
    /// Gearbox efficiency.
    pub gearbox_efficiency: f64,
    /// Solenoid voltage \[V\].
    pub solenoid_voltage: f64,
    /// Solenoid current \[A\].
    pub solenoid_current: f64,
}

impl Default for ElectricalSpec {
    /// The thesis's values: 0.88, 0.60, 12 V, 1.4 A.
    fn default() -> Self {
        Self {
            motor_efficiency: 0.88,
            gearbox_efficiency: 0.60,
            solenoid_voltage: 12.0,
            solenoid_current: 1.4,
        }
    }
}

impl ElectricalSpec {
    /// Motor and gearbox efficiency (their product, Sec. 4.4.5).
    pub fn drive_efficiency(&self) -> f64 {
        self.motor_efficiency * self.gearbox_efficiency
    }
}

/// Section state guess right after heel strike.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneedGuess {
    /// Stance angle \[rad\] (negative: the landed foot ahead of the hip).
    pub theta1: f64,
    /// Stance rate \[rad/s\].
    pub dtheta1: f64,
    /// Swing rate \[rad/s\].
    pub dtheta2: f64,
    /// Servo neutral angle \[rad\] (with a hip servo; default `−amplitude`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi: Option<f64>,
}

impl KneedProblem {
    /// The walker the file describes.
    pub fn walker(&self) -> KneedWalker<f64> {
        let mut legs = [self.leg, self.leg];
        if let Some(housing) = &self.motor_housing {
            legs[0].thigh = self.leg.thigh.with_attachment(housing);
        }
        let body = KneedBody {
            hip_mass: self.hip_mass,
            legs,
            foot_radius: self.foot_radius,
            boom: self.boom,
            gravity: self.ground.gravity,
            slope: self.ground.slope,
        };
        let eta = self.electrical.drive_efficiency();
        let hip = self.hip.as_ref().map(|h| HipActuation {
            stiffness: h.stiffness,
            amplitude: h.amplitude,
            damping: h.damping,
            time_constant: h.time_constant,
            power_limit: if h.motor_power > 0.0 {
                h.motor_power * eta
            } else {
                f64::INFINITY
            },
            motor_delay: h.motor_delay,
        });
        let knees = if self.knees.control == "locked" {
            KneeControl::Locked
        } else {
            KneeControl::Latched {
                release_delay: self.knees.release_delay,
                solenoid_time: self.knees.solenoid_time,
            }
        };
        KneedWalker {
            body,
            hip,
            knees,
            allow_scuffing: self.allow_scuffing,
        }
    }

    /// The Newton guess `(θ1, θ̇1, θ̇2, ψ)`.
    pub fn guess_state(&self) -> [f64; 4] {
        let psi = self
            .guess
            .psi
            .or(self.hip.as_ref().map(|h| -h.amplitude))
            .unwrap_or(0.0);
        [
            self.guess.theta1,
            self.guess.dtheta1,
            self.guess.dtheta2,
            psi,
        ]
    }

    /// Physical checks; `Err((field, message))` names the first offending field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut c = Checker::default();
        c.positive("ground.gravity", self.ground.gravity);
        c.range("ground.slope", self.ground.slope, -0.3, 0.3);
        c.non_negative("hip_mass", self.hip_mass);
        c.non_negative("foot_radius", self.foot_radius);
        let segment = |c: &mut Checker, name: &str, s: &Segment, needs_length: bool| {
            if needs_length {
                c.positive(&format!("{name}.length"), s.length);
            } else {
                c.non_negative(&format!("{name}.length"), s.length);
            }
            c.non_negative(&format!("{name}.mass"), s.mass);
            c.finite(&format!("{name}.along"), s.along);
            c.finite(&format!("{name}.forward"), s.forward);
            c.non_negative(&format!("{name}.inertia"), s.inertia);
        };
        segment(&mut c, "leg.thigh", &self.leg.thigh, true);
        segment(&mut c, "leg.shank", &self.leg.shank, true);
        if let Some(h) = &self.motor_housing {
            segment(&mut c, "motor_housing", h, false);
        }
        let total =
            self.hip_mass + 2.0 * self.leg.mass() + self.motor_housing.map_or(0.0, |h| h.mass);
        if total <= 0.0 {
            c.fail("hip_mass", "the walker has no mass at all".into());
        }
        if self.foot_radius >= self.leg.length() {
            c.fail(
                "foot_radius",
                format!(
                    "must be shorter than the leg ({} m), got {}",
                    self.leg.length(),
                    self.foot_radius
                ),
            );
        }
        c.non_negative("boom.horizontal", self.boom.horizontal);
        c.non_negative("boom.vertical", self.boom.vertical);
        match self.knees.control.as_str() {
            "locked" | "latched" => {}
            other => c.fail(
                "knees.control",
                format!("must be \"locked\" or \"latched\", got \"{other}\""),
            ),
        }
        c.non_negative("knees.release_delay", self.knees.release_delay);
        c.non_negative("knees.solenoid_time", self.knees.solenoid_time);
        if let Some(h) = &self.hip {
            c.non_negative("hip.stiffness", h.stiffness);
            c.finite("hip.amplitude", h.amplitude);
            c.non_negative("hip.damping", h.damping);
            c.positive("hip.time_constant", h.time_constant);
            c.non_negative("hip.motor_power", h.motor_power);
            c.non_negative("hip.motor_delay", h.motor_delay);
        }
        let e = &self.electrical;
        c.range("electrical.motor_efficiency", e.motor_efficiency, 1e-3, 1.0);
        c.range(
            "electrical.gearbox_efficiency",
            e.gearbox_efficiency,
            1e-3,
            1.0,
        );
        c.non_negative("electrical.solenoid_voltage", e.solenoid_voltage);
        c.non_negative("electrical.solenoid_current", e.solenoid_current);
        c.range("guess.theta1", self.guess.theta1, -1.5, -1e-6);
        c.finite("guess.dtheta1", self.guess.dtheta1);
        c.finite("guess.dtheta2", self.guess.dtheta2);
        if let Some(p) = self.guess.psi {
            c.finite("guess.psi", p);
        }
        check_solver(&mut c, &self.solver);
        c.result()?;
        if let Some(spec) = &self.optimise {
            spec.validate(&self.without_optimise())?;
        }
        Ok(())
    }

    /// A copy without the `[optimise]` table.
    pub fn without_optimise(&self) -> KneedProblem {
        KneedProblem {
            optimise: None,
            ..self.clone()
        }
    }
}
