//! The event loop shared by the hybrid engines ([`super::simulate`], [`super::kneed`],
//! [`super::kneed_flat_foot`]): one step of a walker is a sequence of *phases*, each the
//! integration of the smooth dynamics of one discrete *mode* up to the first of its *guards*
//! that crosses zero; the guard's arm then applies the jump (impact, relabel, controller
//! action, new contact set) and says what comes next.
//!
//! The loop ([`run`]) owns what every engine does alike: building the phase of the current
//! mode, integrating it with [`stride_solvers::ode`] (the step size the integrator proposes at a
//! phase's end starts the next one), reporting each accepted segment to the observer with the
//! mode it belongs to, treating the end of the time span as a failure (no section reached),
//! logging the events and bounding their number. A walker supplies its physics through
//! [`Phases`]: the ODE system and guard list of a mode, the arm of each guard, and the failure
//! of a step that stalls.
//!
//! Times are in seconds; the state `x` is `[S; NX]` with the generalized coordinates `q` in
//! its first `NQ` components and their rates `q̇` in the next `NQ` (see [`split`]).

use super::contact::PostureName;
use serde::Serialize;
use stride_solvers::ode::{self, OdeSystem};
use stride_solvers::{re, Real};

pub use super::failure::Failure;

/// Callback receiving every accepted integrator segment of a step with (a view of) the mode it
/// was integrated in.
pub type SegmentObserver<'a, S, V, const NX: usize> = dyn FnMut(&ode::Segment<S, NX>, &V) + 'a;

/// What happened at an event.
///
/// Serialized (flat-foot event logs) as `{"kind": …, "point": …}`; displayed as in the kneed
/// engines' event logs (`heel1 lift-off`, `knee strike`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", content = "point", rename_all = "snake_case")]
pub enum EventKind {
    /// Normal force at the contact point (`heel1`, `toe1`, `heel2`, `toe2`) reached zero.
    LiftOff(&'static str),
    /// The contact point landed (plastic impact).
    Touchdown(&'static str),
    /// The contact point was armed for touchdown (scuffing rule).
    Armed(&'static str),
    /// The swing leg (foot) passed the stance leg (foot).
    Passing,
    /// Ankle spring of leg 1 / 2 (step frame) changed branch (Eq. 3.1).
    AnkleSwitch(u8),
    /// Hip power changed sign.
    HipPowerZero,
    /// The solenoid pulled the swing knee's latch bolt.
    LatchReleased,
    /// The solenoid released the bolt.
    SolenoidOff,
    /// The hip motor started.
    MotorStart,
    /// The free swing knee struck its stop (plastic knee impact).
    KneeStrike,
    /// The swing knee left its unlatched stop (stop torque zero).
    StopLeft,
    /// The swing foot touched the ground behind the stance foot, which scuffing permits.
    ScuffPermitted,
    /// The swing foot struck the ground ahead of the stance foot: the step's end.
    HeelStrike,
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EventKind::LiftOff(p) => write!(f, "{p} lift-off"),
            EventKind::Touchdown(p) => write!(f, "{p} touchdown"),
            EventKind::Armed(p) => write!(f, "{p} armed"),
            EventKind::Passing => f.write_str("swing foot passes"),
            EventKind::AnkleSwitch(leg) => write!(f, "ankle{leg} switch"),
            EventKind::HipPowerZero => f.write_str("hip power zero"),
            EventKind::LatchReleased => f.write_str("latch released"),
            EventKind::SolenoidOff => f.write_str("solenoid off"),
            EventKind::MotorStart => f.write_str("motor start"),
            EventKind::KneeStrike => f.write_str("knee strike"),
            EventKind::StopLeft => f.write_str("stop left"),
            EventKind::ScuffPermitted => f.write_str("scuff (permitted)"),
            EventKind::HeelStrike => f.write_str("heel strike"),
        }
    }
}

/// Log entry of one event of a step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventRecord {
    /// Time \[s\] (the kneed engines: since heel strike).
    pub t: f64,
    /// The event.
    pub event: EventKind,
    /// Impact name (flat-foot touchdowns only), e.g. `DIP:L1F:L2HS`.
    pub impact: Option<PostureName>,
    /// Posture after the event, e.g. `SSP:L1F:L2S` (flat-foot walker only; the kneed
    /// flat-foot engine logs its postures per step).
    pub posture: Option<PostureName>,
    /// Normal impulses \[N·s\] at heel1, toe1, heel2, toe2 (flat-foot touchdowns only).
    pub impulses: Option<[f64; 4]>,
    /// Kinetic energy lost \[J\] (flat-foot touchdowns only).
    pub energy_loss: Option<f64>,
}

impl EventRecord {
    /// A bare entry: event `event` at time `t` \[s\].
    pub fn at(t: f64, event: EventKind) -> Self {
        EventRecord {
            t,
            event,
            impact: None,
            posture: None,
            impulses: None,
            energy_loss: None,
        }
    }

    /// The events as `(t [s], what)` pairs, for reports.
    pub fn log(events: &[EventRecord]) -> Vec<(f64, String)> {
        events.iter().map(|e| (e.t, e.event.to_string())).collect()
    }

    /// Time of the first event `event` \[s\].
    pub fn first(events: &[EventRecord], event: EventKind) -> Option<f64> {
        events.iter().find(|e| e.event == event).map(|e| e.t)
    }
}

/// What follows a guard's arm.
#[derive(Clone, Debug)]
pub enum Next<D> {
    /// Integrate on in the (updated) mode.
    Continue,
    /// The step is over with `D`.
    Finished(D),
}

/// Why a step stopped before any guard ended it; the walker turns it into its [`Failure`].
#[derive(Clone, Debug)]
pub enum Stall {
    /// The integrator failed in the phase that started at time `t` \[s\].
    Integration {
        /// Start of the phase \[s\].
        t: f64,
        /// The integrator's message.
        message: String,
    },
    /// The time span ended at `t` \[s\] without a section, after `events` logged events.
    EndTime {
        /// Time reached \[s\].
        t: f64,
        /// Events logged so far.
        events: usize,
    },
    /// The event budget ran out at time `t` \[s\] after `events` logged events.
    MaxEvents {
        /// Time of the last event \[s\].
        t: f64,
        /// Events logged so far.
        events: usize,
    },
}

/// A walker's hybrid dynamics over one step, for [`run`]: the phases of its modes and the arms
/// of their guards, on scalar `S` with `NX` integrated states.
pub trait Phases<S: Real, const NX: usize> {
    /// Discrete part of the hybrid state (contact set, knee, flags, …).
    type Mode: Copy;
    /// One guard of a phase (which event it detects).
    type Guard: Copy;
    /// What the observer sees of a mode.
    type View;
    /// What a finished step hands back.
    type Done;
    /// The smooth dynamics of one mode with its guard functions.
    type Phase<'p>: OdeSystem<S, NX, Error: std::fmt::Display>
    where
        Self: 'p;

    /// The phase of `mode` starting at state `x`.
    fn phase(&self, mode: &Self::Mode, x: &[S; NX]) -> Self::Phase<'_>;

    /// Guard `index` of `phase` (the integrator's event index).
    fn guard(phase: &Self::Phase<'_>, index: usize) -> Self::Guard;

    /// The observer's view of `mode`.
    fn view(mode: &Self::Mode) -> Self::View;

    /// Checks the state `x` reached at time `t` \[s\] at the end of every phase, before the
    /// end of the time span counts as a failure (e.g. no armed point below the ground).
    fn check(&self, _mode: &Self::Mode, _t: f64, _x: &[S; NX]) -> Result<(), Failure> {
        Ok(())
    }

    /// The arm of guard `guard`, fired at time `t` and state `x`: applies the jump to `mode`
    /// and `x`, logs what happened in `log` and says what comes next.
    fn handle(
        &mut self,
        guard: Self::Guard,
        mode: &mut Self::Mode,
        t: S,
        x: &mut [S; NX],
        log: &mut Vec<EventRecord>,
    ) -> Result<Next<Self::Done>, Failure>;

    /// The failure of a step that stalled in `mode`.
    fn stalled(&self, mode: &Self::Mode, stall: Stall) -> Failure;
}

/// Where and how a step starts for [`run`].
#[derive(Clone, Debug)]
pub struct Start<S, M, const NX: usize> {
    /// Discrete mode.
    pub mode: M,
    /// Time \[s\].
    pub t: S,
    /// Integrated state.
    pub x: [S; NX],
    /// Events logged before the first phase (controller actions due at once).
    pub log: Vec<EventRecord>,
}

/// Runs phases of `walker` from `start` until a guard's arm finishes the step, the real time
/// reaches `t_end` \[s\] (a failure) or `max_events` phases have ended (a failure). Returns what
/// the last arm handed back and the event log.
pub fn run<S: Real, const NX: usize, P: Phases<S, NX>>(
    walker: &mut P,
    start: Start<S, P::Mode, NX>,
    t_end: f64,
    settings: &ode::Settings,
    max_events: usize,
    mut observer: Option<&mut SegmentObserver<'_, S, P::View, NX>>,
) -> Result<(P::Done, Vec<EventRecord>), Failure> {
    let Start {
        mut mode,
        mut t,
        mut x,
        mut log,
    } = start;
    // Each phase starts with the step size the previous one proposed.
    let mut h_init = settings.h_init;
    for _ in 0..max_events {
        let mut phase = walker.phase(&mode, &x);
        let phase_settings = ode::Settings {
            h_init,
            ..*settings
        };
        let out = match observer.as_deref_mut() {
            Some(obs) => {
                let view = P::view(&mode);
                let mut each = |seg: &ode::Segment<S, NX>| obs(seg, &view);
                ode::integrate(&mut phase, t, x, t_end, &phase_settings, Some(&mut each))
            }
            None => ode::integrate(&mut phase, t, x, t_end, &phase_settings, None),
        }
        .map_err(|e| e.to_string());
        let out = match out {
            Ok(out) => out,
            Err(message) => {
                drop(phase);
                let stall = Stall::Integration { t: re(t), message };
                return Err(walker.stalled(&mode, stall));
            }
        };
        h_init = out.next_h_init().or(settings.h_init);
        let guard = match out.stop {
            ode::Stop::EndTime => None,
            ode::Stop::Event { index } => Some(P::guard(&phase, index)),
        };
        drop(phase);
        t = out.t;
        x = out.y;
        walker.check(&mode, re(t), &x)?;
        let Some(guard) = guard else {
            let events = log.len();
            return Err(walker.stalled(&mode, Stall::EndTime { t: re(t), events }));
        };
        if let Next::Finished(done) = walker.handle(guard, &mut mode, t, &mut x, &mut log)? {
            return Ok((done, log));
        }
    }
    let events = log.len();
    Err(walker.stalled(&mode, Stall::MaxEvents { t: re(t), events }))
}

/// Generalized coordinates `q` and velocities `q̇` of the state `x` (its first `2 NQ`
/// components).
pub fn split<S: Copy, const NQ: usize, const NX: usize>(x: &[S; NX]) -> ([S; NQ], [S; NQ]) {
    (
        std::array::from_fn(|i| x[i]),
        std::array::from_fn(|i| x[NQ + i]),
    )
}
