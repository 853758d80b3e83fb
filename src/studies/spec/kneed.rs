//! A kneed walker as a study sees it (the Ch. 4 prototype and the validation walkers: McGeer's
//! round-foot compass gait, Chen's kneed walker), and the engines it builds.
//!
//! Angles and sign conventions are those of [`crate::models::kneed`]: leg angles from the slope
//! normal, positive when a segment's upper end is ahead of its lower end, so right after heel
//! strike the stance angle `theta1` is negative.

use super::SolverSpec;
use crate::check::{Checker, FieldError};
use crate::hybrid::kneed::KneedWalker;
use crate::hybrid::kneed_flat_foot::{FlatKneedWalker, Section, SectionKind};
use crate::models::hip_servo::{HipActuation, KneeControl};
use crate::models::kneed::{Boom, KneedBody, LegBody, Segment};
use crate::models::kneed_flat_foot::{AnkleSprings, FlatFoot};
use serde::{Deserialize, Serialize};

/// A kneed walker: body, feet, knees, hip actuation, electrical bookkeeping, the Newton guess
/// and the solver settings.
/// Serialized (for the `parameters` of a report) with the field names of a problem file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KneedSpec {
    /// Ground and gravity.
    pub ground: GroundSpec,
    /// Hip point mass \[kg\].
    pub hip_mass: f64,
    /// Foot radius \[m\] (0: point feet); the arc centre is at the end of the shank. Required
    /// for round feet, absent with `[flat_foot]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_radius: Option<f64>,
    /// Flat feet on compliant ankles at the ends of the shanks instead of round feet (the Ch. 3
    /// foot on the prototype, Sec. 5.2 future work item 5); needs `[ankle]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flat_foot: Option<FlatFoot>,
    /// Ankle springs, damper and section of a walker on flat feet.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ankle: Option<AnkleSpec>,
    /// Both legs (thigh, shank).
    pub leg: LegBody,
    /// A rigid attachment on physical leg 0's thigh (the prototype's motor, gearbox and encoder
    /// housing on the right thigh, Sec. 4.2.1); makes the legs differ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_housing: Option<Segment>,
    /// The boom's effective masses at the hip (Sec. 4.2.4).
    pub boom: Boom,
    /// Knee latches.
    pub knees: KneesSpec,
    /// Series-elastic hip (Sec. 4.2.1); absent for passive walkers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hip: Option<HipSpec>,
    /// Energy bookkeeping of the electrical parts (Sec. 4.4).
    pub electrical: ElectricalSpec,
    /// Whether the swing foot may pass through the ground behind the stance foot.
    pub allow_scuffing: bool,
    /// Newton starting point.
    pub guess: KneedGuess,
    /// Solver settings.
    pub solver: SolverSpec,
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

/// Two-sided ankle springs and damper (Eqs. 3.1, 3.10) and the Poincaré section of a walker on
/// flat feet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnkleSpec {
    /// Frontside stiffness `K_ft` \[N·m/rad\].
    pub stiffness: f64,
    /// Ratio `r = K_bk / K_ft` (default 1: uniform).
    #[serde(default = "one")]
    pub ratio: f64,
    /// Damping `B_a` \[N·m·s/rad\].
    pub damping: f64,
    /// The stance foot's posture at heel strike, where the section is: `"flat"` (default) or
    /// `"heel_off"` (on its toe).
    #[serde(default = "flat_section")]
    pub section: SectionKind,
}

fn one() -> f64 {
    1.0
}

fn flat_section() -> SectionKind {
    SectionKind::Flat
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

/// Section state guess: right after heel strike on round feet, right before it on flat feet
/// (see [`crate::hybrid::kneed_flat_foot`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneedGuess {
    /// Stance angle \[rad\] (round feet: negative, the landed foot ahead of the hip; flat
    /// feet: the stance leg before heel strike, usually positive).
    pub theta1: f64,
    /// Stance rate \[rad/s\].
    pub dtheta1: f64,
    /// Swing rate \[rad/s\].
    pub dtheta2: f64,
    /// Servo neutral angle \[rad\] (with a hip servo; round feet: default `−amplitude`, flat
    /// feet: `+amplitude`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi: Option<f64>,
    /// Flat feet: stance foot angle \[rad\] (0 on a flat foot; > 0 on its toe).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi1f: Option<f64>,
    /// Flat feet: swing foot angle at heel strike \[rad\] (< 0: toe up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi2f: Option<f64>,
    /// Flat feet: stance foot rate \[rad/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dphi1f: Option<f64>,
    /// Flat feet: swing foot rate \[rad/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dphi2f: Option<f64>,
}

impl KneedSpec {
    /// The walker the file describes.
    pub fn walker(&self) -> KneedWalker<f64> {
        let mut legs = [self.leg, self.leg];
        if let Some(housing) = &self.motor_housing {
            legs[0].thigh = self.leg.thigh.with_attachment(housing);
        }
        let body = KneedBody {
            hip_mass: self.hip_mass,
            legs,
            foot_radius: self.foot_radius.unwrap_or(0.0),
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

    /// The walker on flat feet the file describes, with its section kind (`None` on round
    /// feet).
    pub fn flat_walker(&self) -> Option<(FlatKneedWalker<f64>, SectionKind)> {
        let (foot, ankle) = (self.flat_foot?, self.ankle.as_ref()?);
        let walker = FlatKneedWalker {
            kneed: self.walker(),
            foot,
            ankles: AnkleSprings {
                stiffness: ankle.stiffness,
                ratio: ankle.ratio,
                damping: ankle.damping,
            },
        };
        Some((walker, ankle.section))
    }

    /// Hip to sole with the knee extended \[m\]: thigh, shank and the foot radius or the
    /// ankle height.
    pub fn leg_length(&self) -> f64 {
        self.leg.length()
            + self
                .flat_foot
                .map_or(self.foot_radius.unwrap_or(0.0), |f| f.ankle_height)
    }

    /// The Newton guess on flat feet `(θ1, φ1f, φ2f, θ̇1, φ̇1f, θ̇2, φ̇2f, ψ)`.
    pub fn flat_guess(&self) -> Section<f64> {
        let g = &self.guess;
        let psi = g
            .psi
            .or(self.hip.as_ref().map(|h| h.amplitude))
            .unwrap_or(0.0);
        [
            g.theta1,
            g.phi1f.unwrap_or(0.0),
            g.phi2f.unwrap_or(0.0),
            g.dtheta1,
            g.dphi1f.unwrap_or(0.0),
            g.dtheta2,
            g.dphi2f.unwrap_or(0.0),
            psi,
        ]
    }

    /// An error naming the command if the walker is on flat feet, which `what` does not
    /// support yet.
    pub fn require_round_feet(&self, what: &str) -> Result<(), FlatFeetUnsupported> {
        match self.flat_foot {
            Some(_) => Err(FlatFeetUnsupported {
                command: what.to_string(),
            }),
            None => Ok(()),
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

    /// Physical checks; `Err(FieldError)` names the first offending field.
    pub fn validate(&self) -> Result<(), FieldError> {
        let mut c = Checker::default();
        c.positive("ground.gravity", self.ground.gravity);
        c.range("ground.slope", self.ground.slope, -0.3, 0.3);
        c.non_negative("hip_mass", self.hip_mass);
        if let Some(r) = self.foot_radius {
            c.non_negative("foot_radius", r);
        }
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
        if let Some(r) = self.foot_radius.filter(|r| *r >= self.leg.length()) {
            c.fail(
                "foot_radius",
                format!(
                    "must be shorter than the leg ({} m), got {r}",
                    self.leg.length()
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
        self.check_feet(&mut c);
        if self.flat_foot.is_some() {
            c.range("guess.theta1", self.guess.theta1, -1.5, 1.5);
        } else {
            c.range("guess.theta1", self.guess.theta1, -1.5, -1e-6);
        }
        c.finite("guess.dtheta1", self.guess.dtheta1);
        c.finite("guess.dtheta2", self.guess.dtheta2);
        if let Some(p) = self.guess.psi {
            c.finite("guess.psi", p);
        }
        self.solver.check(&mut c);
        c.result()
    }

    /// Checks of the feet: round (`foot_radius`) or flat (`[flat_foot]` and `[ankle]`).
    fn check_feet(&self, c: &mut Checker) {
        let Some(f) = &self.flat_foot else {
            if self.foot_radius.is_none() {
                c.fail(
                    "foot_radius",
                    "round feet need foot_radius (0 for point feet); flat feet need [flat_foot]"
                        .into(),
                );
            }
            if self.ankle.is_some() {
                c.fail("ankle", "ankle springs need [flat_foot]".into());
            }
            for (name, v) in [
                ("guess.phi1f", self.guess.phi1f),
                ("guess.phi2f", self.guess.phi2f),
                ("guess.dphi1f", self.guess.dphi1f),
                ("guess.dphi2f", self.guess.dphi2f),
            ] {
                if v.is_some() {
                    c.fail(
                        name,
                        "is a flat-foot state; this walker has round feet".into(),
                    );
                }
            }
            return;
        };
        if let Some(r) = self.foot_radius {
            c.fail(
                "foot_radius",
                format!(
                    "a walker has round feet (foot_radius) or [flat_foot], not both; got foot_radius = {r}"
                ),
            );
        }
        c.positive("flat_foot.ankle_height", f.ankle_height);
        c.positive("flat_foot.ankle_to_toe", f.ankle_to_toe);
        c.non_negative("flat_foot.ankle_to_heel", f.ankle_to_heel);
        // A massless foot on an ankle spring has no dynamics of its own (zero inertia).
        c.positive("flat_foot.mass", f.mass);
        c.finite("flat_foot.com_below_ankle", f.com_below_ankle);
        c.finite("flat_foot.com_ahead", f.com_ahead);
        c.positive("flat_foot.inertia", f.inertia);
        let Some(a) = &self.ankle else {
            c.fail(
                "ankle",
                "a walker on flat feet needs an [ankle] table (stiffness, damping)".into(),
            );
            return;
        };
        c.non_negative("ankle.stiffness", a.stiffness);
        c.non_negative("ankle.ratio", a.ratio);
        c.non_negative("ankle.damping", a.damping);
        let g = &self.guess;
        match g.phi2f {
            None => c.fail(
                "guess.phi2f",
                "a walker on flat feet needs the swing foot's angle at heel strike".into(),
            ),
            Some(v) => {
                c.range("guess.phi2f", v, -1.5, 1.5);
            }
        }
        let heel_off = a.section == SectionKind::HeelOff;
        for (name, v, needed) in [
            ("guess.phi1f", g.phi1f, heel_off),
            ("guess.dphi1f", g.dphi1f, heel_off),
            ("guess.dphi2f", g.dphi2f, false),
        ] {
            match v {
                Some(x) => {
                    c.finite(name, x);
                }
                None if needed => c.fail(name, "a heel-off section needs it".into()),
                None => {}
            }
        }
        if let Some(x) = g.phi1f {
            if heel_off {
                c.range("guess.phi1f", x, 1e-6, 1.5);
            } else if x != 0.0 {
                c.fail(
                    "guess.phi1f",
                    format!("must be 0 with a flat stance foot (section = \"flat\"), got {x}"),
                );
            }
        }
    }
}

/// A command that does not support a kneed walker on flat feet yet
/// ([`KneedSpec::require_round_feet`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{command} is not available for a kneed walker on flat feet yet (limit-cycle is)")]
pub struct FlatFeetUnsupported {
    /// The command asked for (`optimise`, `calibrate`).
    pub command: String,
}
