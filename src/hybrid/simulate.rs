//! Exact event-driven simulation of the flat-foot walker over one step.
//!
//! Between events the state `x = (q, q̇, W)` (with `W` the accumulated active work, Eq. 3.20)
//! is integrated by Dormand–Prince 5(4) in a fixed *mode*: contact set, ankle-spring branch of
//! each leg, swing-leg passing flag, armed touchdown points and the sign of the hip power. The
//! right-hand side is smooth within a mode; every discontinuity is an event located on the dense
//! output to solver tolerance and refined in dual arithmetic, so event-time sensitivities are
//! exact. Events:
//!
//! * **lift-off**: the normal force at an active point falls to zero;
//! * **touchdown**: an armed inactive point reaches the ground moving down → plastic impact. A
//!   point that starts a phase on the ground (just released: a toe rebounding after foot strike,
//!   a heel lifting) fires when it comes back [`TOUCHDOWN_MARGIN`] below its release height, so
//!   that an excursion shorter than one integration step is not lost; an armed point found more
//!   than [`PENETRATION_TOL`] below the ground at an event is a contact failure;
//! * **ankle switch**: `θi − θfi` changes sign (Eq. 3.1);
//! * **passing** / **arming** (the swing-foot scuffing rule, assumption (b) of Section 3.1): a
//!   foot that has left the ground entirely is *disarmed*; its points may land only after its
//!   leg has passed the stance leg (`θ_swing − θ_stance` rising through zero) **and** the point
//!   has been above the ground since that moment (armed at passing if above ground, otherwise
//!   when it next rises through the ground). Points of a foot that still touches the ground are
//!   always armed (heel re-strike, foot strike).
//! * **hip-power zero**: `θ̇_swing − θ̇_stance` changes sign (in the direction opposite to the
//!   current sign), keeping `|τ_hip (θ̇2 − θ̇1)|` smooth;
//! * **fall**: a leg with ground contact passes ±`fall_angle` (60° by default).
//!
//! Running (the vertical ground force vanishing, i.e. no contact left) is a failure too.

use super::contact::{ContactPoint, ContactSet, FootStatus};
use super::dynamics::{accelerations, consistent_contacts, impact, point_index, ContactError};
use super::engine::{
    run, split, EventKind, EventRecord, Failure, Next, Phases, SegmentObserver, Stall, Start,
};
use crate::mechanics::{Kinematics, SolveError};
use crate::models::flat_foot::{Actuation, AnkleBranch, Geometry, Leg, NQ, THETA, THETA_F};
use stride_solvers::ode::{self, Direction, OdeSystem};
use stride_solvers::scalar::provably_identical;
use stride_solvers::{re, Real};

/// State dimension: `q` (6), `q̇` (6), active work `W` \[J\].
pub const NX: usize = 2 * NQ + 1;
/// Index of the active-work component.
pub const WORK: usize = 2 * NQ;

/// A walker ready to simulate: geometry, actuation (possibly dual-valued) and the fall angle.
#[derive(Clone, Debug)]
pub struct Walker<S> {
    /// Masses and lengths.
    pub geometry: Geometry,
    /// Springs, damper, hip torque.
    pub actuation: Actuation<S>,
    /// Stance-leg angle \[rad\] beyond which the walker has fallen (Section 3.4: 60°).
    pub fall_angle: f64,
}

/// Discrete part of the hybrid state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Active contact points.
    pub contacts: ContactSet,
    /// Ankle-spring branch of legs 1 and 2.
    pub branches: [AnkleBranch; 2],
    /// The swing leg has passed the stance leg since its foot left the ground.
    pub passed: bool,
    /// Whether each contact point may land.
    pub armed: [bool; 4],
    /// Sign of the hip power `τ_hip (θ̇_swing − θ̇_stance)` (±1), valid in single support.
    pub power_sign: f64,
}

/// Full hybrid state.
#[derive(Clone, Copy, Debug)]
pub struct HybridState<S> {
    /// Time \[s\].
    pub t: S,
    /// `(q, q̇, W)`.
    pub x: [S; NX],
    /// Discrete mode.
    pub mode: Mode,
}

impl<S: Real> HybridState<S> {
    /// Generalized coordinates.
    pub fn q(&self) -> [S; NQ] {
        std::array::from_fn(|i| self.x[i])
    }
    /// Generalized velocities.
    pub fn qdot(&self) -> [S; NQ] {
        std::array::from_fn(|i| self.x[NQ + i])
    }
}

/// Limits and tolerances of a simulation.
#[derive(Clone, Debug)]
pub struct SimSettings {
    /// Integrator settings.
    pub ode: ode::Settings,
    /// Longest step \[s\] before giving up.
    pub max_step_time: f64,
    /// Most events per step before giving up.
    pub max_events: usize,
    /// Hold the heel of a flat stance foot in single support bilaterally: its lift-off guard
    /// is dropped, so the heel force may turn negative (a tensile, inadmissible contact). Off
    /// for every walk; on only to continue the heel-force margin through zero, which locates
    /// the onset of single-support heel-off as a smooth zero.
    pub hold_stance_heel: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            ode: ode::Settings::default(),
            max_step_time: 10.0,
            max_events: 200,
            hold_stance_heel: false,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Guard {
    LiftOff(ContactPoint),
    Touchdown(ContactPoint),
    Arm(ContactPoint),
    Passing(Leg),
    AnkleSwitch(Leg),
    Fall(Leg),
    PowerZero(Leg),
}

/// How far \[m\] below the height it starts a phase at a point that starts the phase on or near
/// the ground must return before its touchdown fires (see `touchdown_levels` in this module).
pub const TOUCHDOWN_MARGIN: f64 = 1e-12;

/// The height \[m\] at which each point's touchdown guard fires in a phase that starts at `q`:
/// 0 for a point that starts at least [`TOUCHDOWN_MARGIN`] above the ground, otherwise
/// [`TOUCHDOWN_MARGIN`] below its starting height.
///
/// A point released on the ground (a toe or heel whose normal force has just reached zero, or
/// that a plastic impact has just left at rest) starts its phase at height 0 up to the
/// constraint drift, and a guard `y = 0` that starts at (numerical) zero is disarmed by the
/// integrator until it has reached [`ode::EVENT_ARM_THRESHOLD`] at the end of a step. When the
/// point's whole excursion (rise and return, e.g. the new stance foot's toe rebounding after
/// foot strike) fits within the first integration step, the return was never seen and the
/// point went on through the ground. Measured from the point's own starting height minus a
/// margin, the guard starts at `+TOUCHDOWN_MARGIN` (armed) and fires when the point comes back,
/// whatever the length of the excursion or the integrator's step.
fn touchdown_levels<S: Real>(geo: &Geometry, q: &[S; NQ]) -> [f64; 4] {
    let pts = geo.points(q);
    ContactPoint::all().map(|p| touchdown_level(re(pts[point_index(p)][1])))
}

/// The height \[m\] at which the touchdown guard of a point that starts a phase at height
/// `start` \[m\] fires (see [`touchdown_levels`]; shared with the kneed flat-foot engine).
pub(crate) fn touchdown_level(start: f64) -> f64 {
    (start - TOUCHDOWN_MARGIN).min(0.0)
}

/// Depth \[m\] below the ground at which an armed point off the ground is a failure (a missed
/// touchdown), checked at every event.
pub const PENETRATION_TOL: f64 = 1e-9;

/// The ODE of one mode together with its guards.
struct Phase<'a, S> {
    walker: &'a Walker<S>,
    mode: Mode,
    guards: Vec<(Guard, Direction)>,
    /// Height at which each point's touchdown guard fires ([`touchdown_levels`]).
    levels: [f64; 4],
    /// Normal forces of the last right-hand-side evaluation and its state: the integrator
    /// evaluates the guards at the end of each accepted step, where (FSAL) it has just
    /// evaluated the dynamics.
    last: Option<([S; NX], [S; 4])>,
}

impl<'a, S: Real> Phase<'a, S> {
    /// The phase of `mode` starting at configuration `q`; `hold_stance_heel` as in
    /// [`SimSettings`].
    fn new(walker: &'a Walker<S>, mode: Mode, q: &[S; NQ], hold_stance_heel: bool) -> Self {
        let mut guards = Vec::with_capacity(16);
        let c = mode.contacts;
        let swing = c.swing_leg();
        let held = swing
            .map(|l| l.other())
            .filter(|&stance| hold_stance_heel && c.foot(stance) == FootStatus::Flat)
            .map(ContactPoint::heel);
        for p in ContactPoint::all() {
            if held == Some(p) {
                continue;
            }
            if c.contains(p) {
                guards.push((Guard::LiftOff(p), Direction::Falling));
            } else if mode.armed[p.index()] {
                guards.push((Guard::Touchdown(p), Direction::Falling));
            } else if mode.passed && swing == Some(p.leg()) {
                guards.push((Guard::Arm(p), Direction::Rising));
            }
        }
        if let Some(leg) = swing {
            if !mode.passed {
                guards.push((Guard::Passing(leg), Direction::Rising));
            }
            // Directional: `power_sign` is the sign of θ̇_swing − θ̇_stance, so its next zero
            // crosses the other way. A two-sided guard re-fired at the same instant when the
            // located zero left the rate a few 1e-14 on the old side, flipping the sign back and
            // forth until the event budget ran out.
            let dir = if mode.power_sign > 0.0 {
                Direction::Falling
            } else {
                Direction::Rising
            };
            guards.push((Guard::PowerZero(leg), dir));
        }
        for leg in [Leg::One, Leg::Two] {
            let dir = match mode.branches[leg.index()] {
                AnkleBranch::Front => Direction::Falling,
                AnkleBranch::Back => Direction::Rising,
            };
            guards.push((Guard::AnkleSwitch(leg), dir));
            if c.touches(leg) {
                guards.push((Guard::Fall(leg), Direction::Falling));
            }
        }
        Self {
            walker,
            mode,
            guards,
            levels: touchdown_levels(&walker.geometry, q),
            last: None,
        }
    }
}

impl<S: Real> Phase<'_, S> {
    /// Constrained accelerations `q̈` and normal forces \[N\] of the phase's mode at `(q, q̇)`.
    fn accelerations(&self, q: &[S; NQ], qd: &[S; NQ]) -> Result<([S; NQ], [S; 4]), SolveError> {
        let w = self.walker;
        accelerations(
            &w.geometry,
            &w.actuation,
            q,
            qd,
            self.mode.contacts,
            self.mode.branches,
        )
    }
}

impl<S: Real> OdeSystem<S, NX> for Phase<'_, S> {
    type Error = ContactError;

    fn rhs(&mut self, _t: S, y: &[S; NX]) -> Result<[S; NX], ContactError> {
        let (q, qd) = split(y);
        let w = self.walker;
        let (qddot, normal) = self.accelerations(&q, &qd)?;
        self.last = Some((*y, normal));
        let mut dx = [S::from(0.0); NX];
        dx[..NQ].copy_from_slice(&qd);
        dx[NQ..2 * NQ].copy_from_slice(&qddot);
        if let Some(sw) = self.mode.contacts.swing_leg() {
            let rel = qd[THETA + sw.index()] - qd[THETA + sw.other().index()];
            dx[WORK] = w.actuation.tau_hip * rel * self.mode.power_sign;
        }
        Ok(dx)
    }

    fn event_count(&self) -> usize {
        self.guards.len()
    }

    fn events(&mut self, _t: S, y: &[S; NX], out: &mut [S]) -> Result<(), ContactError> {
        let (q, qd) = split(y);
        let w = self.walker;
        let needs_forces = self
            .guards
            .iter()
            .any(|(g, _)| matches!(g, Guard::LiftOff(_)));
        // Reuse the forces only for the very same state in every part: num-dual's `==` sees
        // real parts only, and a state with the same real parts but other derivative parts
        // (the dual refinement of an event time) needs its own force derivatives.
        let cached = match &self.last {
            Some((ly, n)) if provably_identical(ly, y) => Some(*n),
            _ => None,
        };
        let normal = if let Some(n) = cached.filter(|_| needs_forces) {
            n
        } else if needs_forces {
            self.accelerations(&q, &qd)?.1
        } else {
            [S::from(0.0); 4]
        };
        let pts = w.geometry.points(&q);
        for (o, (g, _)) in out.iter_mut().zip(&self.guards) {
            *o = match *g {
                Guard::LiftOff(p) => normal[p.index()],
                Guard::Touchdown(p) => pts[point_index(p)][1] - S::from(self.levels[p.index()]),
                Guard::Arm(p) => pts[point_index(p)][1],
                Guard::Passing(l) => q[THETA + l.index()] - q[THETA + l.other().index()],
                Guard::AnkleSwitch(l) => q[THETA + l.index()] - q[THETA_F + l.index()],
                Guard::Fall(l) => {
                    let t = q[THETA + l.index()];
                    S::from(w.fall_angle * w.fall_angle) - t * t
                }
                Guard::PowerZero(l) => qd[THETA + l.index()] - qd[THETA + l.other().index()],
            };
        }
        Ok(())
    }

    fn direction(&self, index: usize) -> Direction {
        self.guards[index].1
    }
}

/// Mode bookkeeping after the contact set changed from `old` to `new` at state `q`.
fn update_mode<S: Real>(
    geo: &Geometry,
    mode: &mut Mode,
    new: ContactSet,
    q: &[S; NQ],
    qd: &[S; NQ],
) {
    let old = mode.contacts;
    mode.contacts = new;
    for leg in [Leg::One, Leg::Two] {
        let (h, t) = (ContactPoint::heel(leg), ContactPoint::toe(leg));
        if new.touches(leg) {
            mode.armed[h.index()] = true;
            mode.armed[t.index()] = true;
        } else if old.touches(leg) {
            // The foot just left the ground: disarm until it has passed the stance leg.
            mode.armed[h.index()] = false;
            mode.armed[t.index()] = false;
            mode.passed = false;
        }
    }
    if let Some(sw) = new.swing_leg() {
        let rel = re(qd[THETA + sw.index()]) - re(qd[THETA + sw.other().index()]);
        mode.power_sign = if rel >= 0.0 { 1.0 } else { -1.0 };
        if mode.passed {
            let pts = geo.points(q);
            for p in [ContactPoint::heel(sw), ContactPoint::toe(sw)] {
                if re(pts[point_index(p)][1]) > 0.0 {
                    mode.armed[p.index()] = true;
                }
            }
        }
    }
}

/// Initial mode for a state: ankle branches from the deflections, all points of feet on the
/// ground armed, swing feet (if any) not yet passed.
pub fn initial_mode<S: Real>(
    geo: &Geometry,
    contacts: ContactSet,
    q: &[S; NQ],
    qd: &[S; NQ],
) -> Mode {
    let branches = [0, 1].map(|i| AnkleBranch::of(re(q[THETA + i]) - re(q[THETA_F + i])));
    let mut mode = Mode {
        contacts: ContactSet::default(),
        branches,
        passed: false,
        armed: [false; 4],
        power_sign: 1.0,
    };
    // Start from "all feet touching" so that feet in the air count as just lifted.
    mode.contacts = ContactSet(0b1111);
    update_mode(geo, &mut mode, contacts, q, qd);
    mode
}

/// Result of simulating one step up to the Poincaré section.
#[derive(Clone, Debug)]
pub struct StepRun<S> {
    /// State right after the foot-strike that ends the step (before relabelling).
    pub end: HybridState<S>,
    /// Every event of the step, in order.
    pub events: Vec<EventRecord>,
}

/// Simulates from `start` until the foot of `stance.other()` strikes flat: the Poincaré section
/// (right after foot-strike). `stance` is the step frame's leg 1, used for posture names.
pub fn run_step<S: Real>(
    walker: &Walker<S>,
    start: HybridState<S>,
    stance: Leg,
    settings: &SimSettings,
    observer: Option<&mut SegmentObserver<'_, S, Mode, NX>>,
) -> Result<StepRun<S>, Failure> {
    let t_start = re(start.t);
    let mut stepping = Stepping {
        walker,
        stance,
        hold_stance_heel: settings.hold_stance_heel,
        t_start,
    };
    let first = Start {
        mode: start.mode,
        t: start.t,
        x: start.x,
        log: Vec::new(),
    };
    let t_end = t_start + settings.max_step_time;
    let (end, events) = run(
        &mut stepping,
        first,
        t_end,
        &settings.ode,
        settings.max_events,
        observer,
    )?;
    Ok(StepRun { end, events })
}

/// One step of the flat-foot walker, for [`run`].
struct Stepping<'a, S> {
    walker: &'a Walker<S>,
    /// The step frame's leg 1 (posture names).
    stance: Leg,
    /// As in [`SimSettings`].
    hold_stance_heel: bool,
    /// Time at the start of the step \[s\].
    t_start: f64,
}

impl<S> Stepping<'_, S> {
    fn posture(&self, mode: &Mode) -> String {
        mode.contacts.posture_name(self.stance).0
    }
}

impl<S: Real> Phases<S, NX> for Stepping<'_, S> {
    type Mode = Mode;
    type Guard = Guard;
    type View = Mode;
    type Done = HybridState<S>;
    type Phase<'p>
        = Phase<'p, S>
    where
        Self: 'p;

    fn phase(&self, mode: &Mode, x: &[S; NX]) -> Phase<'_, S> {
        Phase::new(self.walker, *mode, &split(x).0, self.hold_stance_heel)
    }

    fn guard(phase: &Phase<'_, S>, index: usize) -> Guard {
        phase.guards[index].0
    }

    fn view(mode: &Mode) -> Mode {
        *mode
    }

    /// An armed point off the ground must not be found below it: its touchdown would have
    /// fired. (Disarmed points of a swinging foot may scuff, assumption (b).)
    fn check(&self, mode: &Mode, t: f64, x: &[S; NX]) -> Result<(), Failure> {
        let pts = self.walker.geometry.points(&split(x).0);
        let height = |p: ContactPoint| re(pts[point_index(p)][1]);
        match ContactPoint::all().into_iter().find(|&p| {
            mode.armed[p.index()] && !mode.contacts.contains(p) && height(p) < -PENETRATION_TOL
        }) {
            Some(p) => Err(Failure::Contact {
                t,
                posture: self.posture(mode),
                message: format!(
                    "{} is {:.3e} m below the ground: its touchdown was not detected",
                    p.name(),
                    -height(p)
                ),
            }),
            None => Ok(()),
        }
    }

    fn handle(
        &mut self,
        guard: Guard,
        mode: &mut Mode,
        t: S,
        x: &mut [S; NX],
        log: &mut Vec<EventRecord>,
    ) -> Result<Next<HybridState<S>>, Failure> {
        let (walker, stance) = (self.walker, self.stance);
        let geo = &walker.geometry;
        let (q, qd) = split(x);
        let tr = re(t);
        let contact_failure = |e: ContactError, m: &Mode| Failure::Contact {
            t: tr,
            posture: self.posture(m),
            message: e.to_string(),
        };
        let running = |m: &Mode| Failure::Running {
            t: tr,
            posture: self.posture(m),
        };
        let mut record = |event, impact, mode: &Mode, imp: Option<([f64; 4], f64)>| {
            log.push(EventRecord {
                t: tr,
                event,
                impact,
                posture: Some(mode.contacts.posture_name(stance)),
                impulses: imp.map(|x| x.0),
                energy_loss: imp.map(|x| x.1),
            })
        };
        match guard {
            Guard::LiftOff(p) => {
                let (set, _) = consistent_contacts(
                    geo,
                    &walker.actuation,
                    &q,
                    &qd,
                    mode.contacts.without(p),
                    mode.branches,
                )
                .map_err(|e| contact_failure(e, mode))?;
                if set.is_empty() {
                    return Err(running(mode));
                }
                update_mode(geo, mode, set, &q, &qd);
                record(EventKind::LiftOff(p.name()), None, mode, None);
            }
            Guard::Touchdown(p) => {
                let imp =
                    impact(geo, &q, &qd, mode.contacts, p).map_err(|e| contact_failure(e, mode))?;
                let impact_name = imp.contacts.impact_name(p.leg(), stance);
                let (set, _) = consistent_contacts(
                    geo,
                    &walker.actuation,
                    &q,
                    &imp.qdot,
                    imp.contacts,
                    mode.branches,
                )
                .map_err(|e| contact_failure(e, mode))?;
                if set.is_empty() {
                    return Err(running(mode));
                }
                x[NQ..2 * NQ].copy_from_slice(&imp.qdot);
                update_mode(geo, mode, set, &q, &imp.qdot);
                let impulses = imp.normal_impulse.map(re);
                record(
                    EventKind::Touchdown(p.name()),
                    Some(impact_name),
                    mode,
                    Some((impulses, imp.energy_loss)),
                );
                let striker_leg = stance.other();
                let struck_flat =
                    imp.contacts.foot(striker_leg) == FootStatus::Flat && p.leg() == striker_leg;
                if struck_flat {
                    return Ok(Next::Finished(HybridState {
                        t,
                        x: *x,
                        mode: *mode,
                    }));
                }
            }
            Guard::Arm(p) => {
                mode.armed[p.index()] = true;
                record(EventKind::Armed(p.name()), None, mode, None);
            }
            Guard::Passing(_) => {
                mode.passed = true;
                let contacts = mode.contacts;
                update_mode(geo, mode, contacts, &q, &qd);
                record(EventKind::Passing, None, mode, None);
            }
            Guard::AnkleSwitch(leg) => {
                let b = &mut mode.branches[leg.index()];
                *b = match *b {
                    AnkleBranch::Front => AnkleBranch::Back,
                    AnkleBranch::Back => AnkleBranch::Front,
                };
                record(
                    EventKind::AnkleSwitch(leg.index() as u8 + 1),
                    None,
                    mode,
                    None,
                );
            }
            Guard::Fall(leg) => {
                return Err(Failure::Fall {
                    t: tr,
                    leg: leg.index() as u8 + 1,
                    posture: self.posture(mode),
                })
            }
            Guard::PowerZero(_) => {
                mode.power_sign = -mode.power_sign;
                record(EventKind::HipPowerZero, None, mode, None);
            }
        }
        Ok(Next::Continue)
    }

    fn stalled(&self, mode: &Mode, stall: Stall) -> Failure {
        let posture = self.posture(mode);
        match stall {
            Stall::Integration { t, message } => Failure::Integration {
                t,
                posture,
                message,
            },
            Stall::EndTime { t, events } | Stall::MaxEvents { t, events } => Failure::NoSection {
                t: t - self.t_start,
                events,
                posture,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hybrid::step_map::{section_contacts, section_state};
    use crate::problem::Problem;
    use crate::studies::limit_cycle;
    use num_dual::Dual64;

    /// The guards of a phase evaluated after a right-hand side at a state with the same real
    /// parts but other derivative parts must carry that state's derivatives, not the cached
    /// ones (num-dual's `==` compares real parts only).
    #[test]
    fn guard_derivatives_are_not_taken_from_a_stale_force_cache() {
        let Ok(Problem::FlatFoot(p)) = Problem::load(None) else {
            panic!("embedded problem must be the flat-foot walker")
        };
        let w = limit_cycle::walker(&p.spec);
        let walker = Walker {
            geometry: w.geometry.clone(),
            actuation: w.actuation.lift::<Dual64>(),
            fall_angle: w.fall_angle,
        };
        let u = [
            p.spec.guess.theta1,
            p.spec.guess.theta2,
            p.spec.guess.dtheta1,
        ];
        let (q, qd) = section_state(&w.geometry, &u).unwrap();
        let mode = initial_mode(&w.geometry, section_contacts(), &q, &qd);
        // The same state seeded along θ1 (a) and along θ̇1 (b).
        let seeded = |k: usize| -> [Dual64; NX] {
            std::array::from_fn(|i| {
                let v = if i < NQ {
                    q[i]
                } else if i < 2 * NQ {
                    qd[i - NQ]
                } else {
                    0.0
                };
                Dual64::new(v, if i == k { 1.0 } else { 0.0 })
            })
        };
        let (a, b) = (seeded(THETA), seeded(NQ + THETA));
        let q0 = a[..NQ].try_into().unwrap();
        let mut warm = Phase::new(&walker, mode, &q0, false);
        warm.rhs(Dual64::from(0.0), &a).unwrap();
        let n = warm.event_count();
        let mut after_a = vec![Dual64::from(0.0); n];
        warm.events(Dual64::from(0.0), &b, &mut after_a).unwrap();
        let mut fresh = vec![Dual64::from(0.0); n];
        Phase::new(&walker, mode, &q0, false)
            .events(Dual64::from(0.0), &b, &mut fresh)
            .unwrap();
        let mut lift_offs = 0;
        for (i, (g, _)) in warm.guards.iter().enumerate() {
            assert_eq!(after_a[i].re, fresh[i].re, "{g:?}");
            assert_eq!(after_a[i].eps, fresh[i].eps, "{g:?}: stale derivative");
            if matches!(g, Guard::LiftOff(_)) {
                lift_offs += 1;
                // The check has teeth: the two seeds give different force derivatives.
                let mut along_a = vec![Dual64::from(0.0); n];
                Phase::new(&walker, mode, &q0, false)
                    .events(Dual64::from(0.0), &a, &mut along_a)
                    .unwrap();
                assert_ne!(along_a[i].eps, fresh[i].eps, "{g:?}");
            }
        }
        assert_eq!(lift_offs, 3, "heel 1, toe 1, toe 2 are in contact");
    }
}
