//! Why a step of a hybrid engine failed: one type for the flat-foot walker
//! ([`super::simulate`]) and the kneed walkers ([`super::kneed`], [`super::kneed_flat_foot`]).
//! Times are in seconds: from the start of the simulation for the flat-foot walker, since heel
//! strike for the kneed walkers. Postures are Table 3.1 names in the step frame.

use super::controller::SwingKnee;
use serde::Serialize;

/// Why a step stopped early.
#[derive(Clone, Debug, PartialEq, thiserror::Error, Serialize)]
#[serde(tag = "failure", rename_all = "snake_case")]
pub enum Failure {
    /// A leg in contact passed the fall angle (flat-foot walker).
    #[error("fall at t = {t:.4} s (leg {leg} beyond the fall angle) in {posture}")]
    Fall {
        /// Time \[s\].
        t: f64,
        /// Physical leg number.
        leg: u8,
        /// Posture at the fall.
        posture: String,
    },
    /// No contact left: the walker would run (flat-foot walker).
    #[error("running at t = {t:.4} s (total vertical ground force reached zero) after {posture}")]
    Running {
        /// Time \[s\].
        t: f64,
        /// Last posture with contact.
        posture: String,
    },
    /// No consistent contact set or a singular contact problem (flat-foot walker).
    #[error("contact failure at t = {t:.4} s in {posture}: {message}")]
    Contact {
        /// Time \[s\].
        t: f64,
        /// Posture.
        posture: String,
        /// Details.
        message: String,
    },
    /// The integrator failed (flat-foot walker).
    #[error("integration failure at t = {t:.4} s in {posture}: {message}")]
    Integration {
        /// Time \[s\] at the start of the phase.
        t: f64,
        /// Posture.
        posture: String,
        /// Details.
        message: String,
    },
    /// The step did not end within the time or event budget (flat-foot walker).
    #[error("no foot-strike within {t:.2} s / {events} events (last posture {posture})")]
    NoSection {
        /// Time reached \[s\].
        t: f64,
        /// Events processed.
        events: usize,
        /// Last posture.
        posture: String,
    },
    /// The hip fell below half the leg length (kneed walkers).
    #[error("fall at t = {t:.3} s: hip below half the leg length")]
    HipFall {
        /// Time since heel strike \[s\].
        t: f64,
    },
    /// The swing foot touched the ground behind the stance foot, or grazed it ahead of the
    /// stance foot between two integrator steps without a heel strike being located.
    #[error("scuffing at t = {t:.3} s: the swing foot touches the ground {}", if *ahead { "ahead of the stance foot and leaves it again (a grazing contact)" } else { "behind the stance foot" })]
    Scuff {
        /// Time since heel strike \[s\].
        t: f64,
        /// Whether the swing foot was already ahead of the stance foot.
        ahead: bool,
    },
    /// The normal force of the stance foot (on flat feet: of every contact) fell to zero.
    #[error("stance foot lifts off at t = {t:.3} s (normal force 0)")]
    LiftOff {
        /// Time since heel strike \[s\].
        t: f64,
    },
    /// Heel strike while the swing knee was not latched.
    #[error(
        "knee buckling: heel strike at t = {t:.3} s with the swing knee {knee:?} (not latched)"
    )]
    KneeUnlatched {
        /// Time since heel strike \[s\].
        t: f64,
        /// The knee's state.
        knee: SwingKnee,
    },
    /// Heel strike before a controller timer ran out.
    #[error(
        "heel strike at t = {t:.3} s before the {timer} (the controller would be re-triggered)"
    )]
    EarlyStrike {
        /// Time since heel strike \[s\].
        t: f64,
        /// Which timer.
        timer: &'static str,
    },
    /// The old stance foot would not leave the ground at heel strike.
    #[error("double support at heel strike (t = {t:.3} s): the trailing foot does not leave the ground (normal velocity {velocity:.3e} m/s); this model has no double-support phase")]
    DoubleSupport {
        /// Time since heel strike \[s\].
        t: f64,
        /// Post-impact normal velocity of the trailing foot \[m/s\].
        velocity: f64,
    },
    /// An impact would need a pulling ground impulse.
    #[error("{impact} at t = {t:.3} s needs a pulling ground impulse ({impulse:.3e} N·s)")]
    PullingImpulse {
        /// Which impact.
        impact: &'static str,
        /// Time since heel strike \[s\].
        t: f64,
        /// Normal impulse \[N·s\].
        impulse: f64,
    },
    /// No consistent contact set (kneed flat-foot walker).
    #[error("contact failure at t = {t:.3} s in {posture}: {message}")]
    KneedContact {
        /// Time since heel strike \[s\].
        t: f64,
        /// Posture.
        posture: String,
        /// Details.
        message: String,
    },
    /// No heel strike within the longest step (kneed walkers).
    #[error("no heel strike within {t:.2} s")]
    NoStrike {
        /// Time reached \[s\].
        t: f64,
    },
    /// The section state is not reachable (stance angle beyond what the swing leg can meet).
    #[error("section state not reachable: {message}")]
    Section {
        /// Why.
        message: String,
    },
    /// Singular constrained dynamics, integrator failure or too many events (kneed walkers).
    #[error("{message}")]
    Numerics {
        /// Details.
        message: String,
    },
}

impl Failure {
    /// A [`Failure::Numerics`] with the message of `e`.
    pub fn numerics(e: impl std::fmt::Display) -> Self {
        Failure::Numerics {
            message: e.to_string(),
        }
    }
}
