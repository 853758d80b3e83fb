//! The parts of the kneed engines ([`super::kneed`] on round feet, [`super::kneed_flat_foot`]
//! on flat feet) that are the same on either foot: the knee rows, the controller's guards
//! (timers, knee strike, swing knee leaving its stop) and their arms, and the heel-strike
//! check. The controller itself is [`super::controller`].
//!
//! Conventions: the step frame's leg 0 is the stance leg, leg 1 the swing leg; knee flexion is
//! `κ = φ_shank − φ_thigh` \[rad\] (0 at full extension, the hyperextension stop); knee torques
//! are \[N·m\], positive towards flexion; times are seconds since heel strike.

use super::controller::{Controller, SwingKnee, Timer};
use super::engine::{EventKind, EventRecord, Failure, Phases, Stall};
use crate::models::hip_servo::{HipActuation, KneeControl};
use crate::models::kneed::{shank, thigh};
use stride_solvers::ode::Direction;
use stride_solvers::{re, Real};

/// The constraint row `κ = φ_shank − φ_thigh = 0` of the knee of step-frame leg `leg` (the
/// knee held at full extension), over `NQ` generalized coordinates.
pub fn knee_row<S: Real, const NQ: usize>(leg: usize) -> [S; NQ] {
    let mut a = [S::from(0.0); NQ];
    a[shank(leg)] = S::from(1.0);
    a[thigh(leg)] = S::from(-1.0);
    a
}

/// A guard of the controller and the swing knee.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerGuard {
    /// A timer runs out (rising through zero).
    Timer(Timer),
    /// The free swing knee reaches full extension: flexion `κ2` falls to zero.
    KneeStrike,
    /// The swing knee resting on its unlatched stop leaves it: the stop torque falls to zero.
    StopLeft,
}

impl ControllerGuard {
    /// Crossing direction of the guard function.
    pub fn direction(self) -> Direction {
        match self {
            ControllerGuard::Timer(_) => Direction::Rising,
            ControllerGuard::KneeStrike | ControllerGuard::StopLeft => Direction::Falling,
        }
    }

    /// Value of the guard function at state `x` (`q` first) with timer guards `timers`
    /// ([`Controller::timer_guards`]) and swing-knee stop torque `stop_torque` \[N·m\].
    pub fn value<S: Real, const NX: usize>(
        self,
        timers: &[S; 3],
        x: &[S; NX],
        stop_torque: S,
    ) -> S {
        match self {
            ControllerGuard::Timer(timer) => timers[timer as usize],
            ControllerGuard::KneeStrike => x[shank(1)] - x[thigh(1)],
            ControllerGuard::StopLeft => stop_torque,
        }
    }
}

/// A kneed walker's side of its controller: where the controller sits in a mode, the walker's
/// knees and hip, and the physics of the swing knee's stop and knee strike.
pub trait KneeController<S: Real, const NX: usize>: Phases<S, NX> {
    /// The controller of `mode`.
    fn controller(mode: &mut Self::Mode) -> &mut Controller;

    /// The knee latches.
    fn knees(&self) -> &KneeControl<S>;

    /// The series-elastic hip, if any.
    fn hip(&self) -> Option<&HipActuation<S>>;

    /// Swing-knee stop torque \[N·m\] at state `x` in `mode` (whose swing knee is held).
    fn stop_torque(&self, mode: &Self::Mode, x: &[S; NX]) -> Result<S, Failure>;

    /// The plastic knee impact of the swing knee at time `t` \[s\]: the post-impact state in `x`
    /// (and the contact set in `mode`), the energy lost booked; the controller is updated by
    /// the caller.
    fn knee_impact(
        &mut self,
        mode: &mut Self::Mode,
        t: f64,
        x: &mut [S; NX],
    ) -> Result<(), Failure>;
}

/// The solenoid pulls the swing knee's latch bolt: the knee is free if, held at its stop, it
/// would flex (stop torque ≤ 0).
fn pull_latch<S: Real, const NX: usize, W: KneeController<S, NX>>(
    walker: &W,
    mode: &mut W::Mode,
    x: &[S; NX],
) -> Result<(), Failure> {
    let mut held = *mode;
    W::controller(&mut held).knee = SwingKnee::AtStop;
    let torque = walker.stop_torque(&held, x)?;
    W::controller(mode).pull(walker.knees(), re(torque) > 0.0);
    Ok(())
}

/// The controller actions due at heel strike itself (delays ≤ 0) at state `x`, applied to
/// `mode`; their log entries (time 0).
pub fn at_heel_strike<S: Real, const NX: usize, W: KneeController<S, NX>>(
    walker: &W,
    mode: &mut W::Mode,
    x: &[S; NX],
) -> Result<Vec<EventRecord>, Failure> {
    let mut log = Vec::new();
    let (pull, motor) = W::controller(mode).due_at_start(walker.knees(), walker.hip());
    if pull {
        pull_latch(walker, mode, x)?;
        log.push(EventRecord::at(0.0, EventKind::LatchReleased));
    }
    if motor {
        W::controller(mode).motor = true;
        log.push(EventRecord::at(0.0, EventKind::MotorStart));
    }
    Ok(log)
}

/// The arm of controller guard `guard` fired at time `t` \[s\] and state `x`.
pub fn arm<S: Real, const NX: usize, W: KneeController<S, NX>>(
    walker: &mut W,
    guard: ControllerGuard,
    mode: &mut W::Mode,
    t: f64,
    x: &mut [S; NX],
    log: &mut Vec<EventRecord>,
) -> Result<(), Failure> {
    let event = match guard {
        ControllerGuard::Timer(Timer::Pull) => {
            pull_latch(walker, mode, x)?;
            EventKind::LatchReleased
        }
        ControllerGuard::Timer(Timer::SolenoidOff) => {
            W::controller(mode).solenoid_off();
            EventKind::SolenoidOff
        }
        ControllerGuard::Timer(Timer::MotorStart) => {
            W::controller(mode).motor = true;
            EventKind::MotorStart
        }
        ControllerGuard::KneeStrike => {
            walker.knee_impact(mode, t, x)?;
            W::controller(mode).knee_strike();
            EventKind::KneeStrike
        }
        ControllerGuard::StopLeft => {
            W::controller(mode).knee = SwingKnee::Free;
            EventKind::StopLeft
        }
    };
    log.push(EventRecord::at(t, event));
    Ok(())
}

/// A heel strike at time `t` \[s\] is valid only with the swing knee latched (otherwise the
/// new stance knee would buckle) and every timer run out (otherwise the controller would be
/// re-triggered).
pub fn check_heel_strike(ctl: &Controller, t: f64) -> Result<(), Failure> {
    if ctl.knee != SwingKnee::Latched {
        return Err(Failure::KneeUnlatched { t, knee: ctl.knee });
    }
    if ctl.solenoid || !ctl.pulled {
        return Err(Failure::EarlyStrike {
            t,
            timer: "latch solenoid was off again",
        });
    }
    if !ctl.motor {
        return Err(Failure::EarlyStrike {
            t,
            timer: "motor started",
        });
    }
    Ok(())
}

/// The failure of a kneed step that stalled: the integrator's message, no heel strike within
/// the longest step, or more than `max_events` events.
pub fn stalled(stall: Stall, max_events: usize) -> Failure {
    match stall {
        Stall::Integration { message, .. } => Failure::Numerics { message },
        Stall::EndTime { t, .. } => Failure::NoStrike { t },
        Stall::MaxEvents { .. } => {
            Failure::numerics(format!("more than {max_events} events in one step"))
        }
    }
}
