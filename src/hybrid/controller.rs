//! The prototype's controller as a part of the hybrid state (Secs. 4.3, 4.4.2): the swing
//! knee's latch and the timers measured from heel strike, shared by the round-foot and the
//! flat-foot kneed walkers.
//!
//! At heel strike the clock is reset. After `release_delay` the solenoid pulls the swing
//! knee's latch bolt and holds it for `solenoid_time`; after `motor_delay` the hip motor starts.
//! A free swing knee that reaches full extension strikes its stop; it then rests on the
//! unlatched stop while the solenoid is on (leaving it when the stop torque falls to zero) and
//! latches once the bolt is out. The next heel strike is valid only with the swing knee latched
//! and every timer run out.

use crate::models::hip_servo::{HipActuation, KneeControl};
use serde::Serialize;
use stride_solvers::{re, Real};

/// State of the swing knee.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum SwingKnee {
    /// Flexing freely.
    Free,
    /// At full extension on its hyperextension stop, latch bolt held back (one-sided).
    AtStop,
    /// Latched at full extension (two-sided).
    Latched,
}

/// Which of the controller's actions have happened since heel strike, and the swing knee.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Controller {
    /// State of the swing knee.
    pub knee: SwingKnee,
    /// The latch has been pulled (always, for knees locked for good).
    pub pulled: bool,
    /// The solenoid holds the bolt back.
    pub solenoid: bool,
    /// The hip motor runs (always, without a hip servo: there is nothing to start).
    pub motor: bool,
}

/// The controller's timers, measured from heel strike; as an index (`timer as usize`) the
/// position of each in [`Controller::timer_guards`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Timer {
    /// `release_delay` after heel strike: the solenoid pulls the latch bolt.
    Pull,
    /// `release_delay + solenoid_time` after heel strike: the solenoid releases the bolt.
    SolenoidOff,
    /// `motor_delay` after heel strike: the hip motor starts.
    MotorStart,
}

impl Timer {
    /// Every timer, in the order of [`Controller::timer_guards`].
    pub const ALL: [Timer; 3] = [Timer::Pull, Timer::SolenoidOff, Timer::MotorStart];
}

impl Controller {
    /// The controller right after heel strike, before any timer has run.
    pub fn at_heel_strike<S>(knees: &KneeControl<S>, has_hip: bool) -> Self {
        Controller {
            knee: SwingKnee::Latched,
            pulled: matches!(knees, KneeControl::Locked),
            solenoid: false,
            motor: !has_hip,
        }
    }

    /// Whether the latch pull and the motor start are due at once (delays ≤ 0).
    pub fn due_at_start<S: Real>(
        &self,
        knees: &KneeControl<S>,
        hip: Option<&HipActuation<S>>,
    ) -> (bool, bool) {
        let pull = match knees {
            KneeControl::Latched { release_delay, .. } => re(*release_delay) <= 0.0,
            KneeControl::Locked => false,
        };
        let motor = hip.is_some_and(|h| re(h.motor_delay) <= 0.0);
        (pull, motor)
    }

    /// Guard values of the timers at time `clock` since heel strike, each rising through zero
    /// when it runs out (−1 while it cannot fire): latch pull, solenoid off, motor start.
    pub fn timer_guards<S: Real>(
        &self,
        clock: S,
        knees: &KneeControl<S>,
        hip: Option<&HipActuation<S>>,
    ) -> [S; 3] {
        let one = S::from(1.0);
        let (pull, off) = match *knees {
            KneeControl::Latched {
                release_delay,
                solenoid_time,
            } => (release_delay, release_delay + solenoid_time),
            KneeControl::Locked => (S::from(0.0), S::from(0.0)),
        };
        [
            if self.pulled { -one } else { clock - pull },
            if self.solenoid { clock - off } else { -one },
            match (hip, self.motor) {
                (Some(h), false) => clock - h.motor_delay,
                _ => -one,
            },
        ]
    }

    /// The solenoid pulls the swing knee's latch bolt (and holds it for `solenoid_time`). The
    /// knee becomes free if, held at full extension, it would flex (`presses_stop` false);
    /// otherwise it presses into its stop, where it rests while the solenoid holds the bolt
    /// back and latches again once the bolt is out.
    pub fn pull<S: Real>(&mut self, knees: &KneeControl<S>, presses_stop: bool) {
        self.pulled = true;
        self.solenoid = match knees {
            KneeControl::Latched { solenoid_time, .. } => re(*solenoid_time) > 0.0,
            KneeControl::Locked => false,
        };
        self.knee = match (presses_stop, self.solenoid) {
            (false, _) => SwingKnee::Free,
            (true, true) => SwingKnee::AtStop,
            (true, false) => SwingKnee::Latched,
        };
    }

    /// The solenoid releases the bolt: a knee resting on its stop latches.
    pub fn solenoid_off(&mut self) {
        self.solenoid = false;
        if self.knee == SwingKnee::AtStop {
            self.knee = SwingKnee::Latched;
        }
    }

    /// The free swing knee struck its stop (after the plastic knee impact).
    pub fn knee_strike(&mut self) {
        self.knee = if self.solenoid {
            SwingKnee::AtStop
        } else {
            SwingKnee::Latched
        };
    }
}
