//! Hybrid dynamics and step map of the prototype on compliant-ankle flat feet
//! ([`crate::models::kneed_flat_foot`]): the contact sets of Ch. 3 (heel and toe of each foot,
//! [`super::dynamics`]) with the prototype's knees, series-elastic hip and controller timers
//! ([`super::controller`]).
//!
//! # Phases and events
//! * Continuous motion in a mode: the active contact points (no slip, the independent rows of
//!   [`super::dynamics`]), the stance knee latched, the swing knee free, at its stop or latched,
//!   the ankle-spring branch of each leg. The step frame's leg 0 (`L1` in posture names) is the
//!   leg that landed at the step's heel strike; leg 1 is the trailing, then swinging leg.
//! * Contact events as in Ch. 3: lift-off (a normal force falls to zero), touchdown of an armed
//!   point (plastic impact, then the consistent posture), ankle-branch switches. The swinging
//!   foot's points are armed once its ankle has passed the stance ankle; a swinging point that
//!   touches the ground before (or grazes it after, between two integrator steps) is a scuff,
//!   a failure unless scuffing is permitted. As in the flat-foot engine ([`super::simulate`]),
//!   a point that starts a phase on the ground (just released) fires its touchdown when it
//!   comes back just below its release height, so a rebound within one integration step is
//!   not lost, and an armed point found below the ground at an event is a contact failure.
//! * The controller's timers (latch pull, solenoid off, motor start), knee strike (a plastic
//!   impact with the knee held, in whatever contact set is active) and the swing knee leaving
//!   its stop, as on the round-foot prototype.
//! * Failures with their cause: a fall, the landed foot leaving the ground, no consistent
//!   contact set, heel strike with the knee unlatched or before a timer ran out, and a heel
//!   strike that does not reach the section (below).
//!
//! # Section
//! **Right before heel strike** (the swing heel reaching the ground, the foot-contact switch
//! that resets the timers): single support, both knees latched, the stance toe at the origin,
//! the stance foot either flat ([`SectionKind::Flat`]) or on its toe
//! ([`SectionKind::HeelOff`], single-support heel-off). The states are
//! `u = (θ1, φ1f, φ2f, θ̇1, φ̇1f, θ̇2, φ̇2f, ψ)`: the stance leg's angle (thigh and shank
//! together), the stance and swing feet's angles, their rates, the swing leg's rate and the
//! servo's neutral angle; the swing leg's angle `θ2 < 0` follows from the heel on the ground.
//! On a flat stance foot `φ1f = φ̇1f = 0` and the independent states are the other six. Every
//! step begins with the heel-strike impact and ends right before the next one; a step whose
//! stance foot is in the other posture at heel strike, or whose swing foot lands toe first,
//! does not reach the section and is reported as such.

use super::contact::{ContactPoint, ContactSet, PostureName};
use super::controller::{Controller, SwingKnee, Timer};
use super::dynamics::{
    consistent_posture, plastic_impact, posture_dynamics, ContactBody, ContactError, Evaluation,
};
use super::engine::{
    run, split, EventKind, EventRecord, Failure, Next, Phases, SegmentObserver, Stall, Start,
};
use super::kneed::KneedWalker;
use super::kneed_common::{self, check_heel_strike, knee_row, ControllerGuard, KneeController};
use super::simulate::{touchdown_level, PENETRATION_TOL};
use super::ReturnMap;
use crate::mechanics::{
    add_rotational_dynamics, angle_states, constrained::MAX_ROWS, free_dynamics, gravity_energy,
    kinetic_energy, point_states, point_states_into, rotational_energy, solve_saddle,
    ConstraintRows, FreeDynamics, PointStates, SolveError,
};
use crate::models::flat_foot::{AnkleBranch, Leg};
use crate::models::hip_servo::{work_rates, HipActuation, KneeControl};
use crate::models::kneed::{shank, thigh, N_H, T_H};
use crate::models::kneed_flat_foot::{
    foot, AnkleSprings, FlatFoot, FlatFootFrame, Point, FIRST_CONTACT_POINT, NP, NQ,
};
use stride_solvers::ode::{self, Direction, OdeSystem};
use stride_solvers::{re, Real};

/// Integrated state: `q` (8), `q̇` (8), servo neutral angle `ψ`, controller clock, motor work
/// (signed, positive part, absolute value) \[J\], energy dissipated by the ankle and hip
/// dampers \[J\].
pub const NX: usize = 2 * NQ + 6;
/// Index of `ψ` in the integrated state.
pub const PSI: usize = 2 * NQ;
/// Index of the controller clock (time since heel strike).
pub const CLOCK: usize = 2 * NQ + 1;
const W_SIGNED: usize = 2 * NQ + 2;
const W_ABS: usize = 2 * NQ + 4;
const DAMPED: usize = 2 * NQ + 5;

/// States at the section, `(θ1, φ1f, φ2f, θ̇1, φ̇1f, θ̇2, φ̇2f, ψ)` [rad ×3, rad/s ×4, rad].
pub type Section<S> = [S; 8];

/// Names of the section states, in order.
pub const STATES: [&str; 8] = [
    "theta1", "phi1f", "phi2f", "dtheta1", "dphi1f", "dtheta2", "dphi2f", "psi",
];

/// Indices of the independent section states of each kind.
const FLAT_STATES: [usize; 6] = [0, 2, 3, 5, 6, 7];

/// The stance foot's posture at the section.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SectionKind {
    /// Flat on the ground (`φ1f = φ̇1f = 0`).
    Flat,
    /// On its toe (single-support heel-off).
    HeelOff,
}

impl SectionKind {
    /// The stance foot's contact set (step frame).
    pub fn contacts(self) -> ContactSet {
        let toe = ContactSet::default().with(ContactPoint::toe(Leg::One));
        match self {
            SectionKind::Flat => toe.with(ContactPoint::heel(Leg::One)),
            SectionKind::HeelOff => toe,
        }
    }

    /// Names of the independent states.
    pub fn states(self) -> Vec<&'static str> {
        match self {
            SectionKind::Flat => FLAT_STATES.iter().map(|&i| STATES[i]).collect(),
            SectionKind::HeelOff => STATES.to_vec(),
        }
    }
}

/// The prototype's knees, hip and controller on flat feet with ankle springs.
#[derive(Clone, Debug)]
pub struct FlatKneedWalker<S> {
    /// Body, hip and knees (the body's `foot_radius` is unused).
    pub kneed: KneedWalker<S>,
    /// Both feet.
    pub foot: FlatFoot,
    /// Ankle springs and dampers.
    pub ankles: AnkleSprings<S>,
}

/// Discrete part of the hybrid state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Active contact points (step frame: `heel1` is leg 0's).
    pub contacts: ContactSet,
    /// Ankle-spring branch of legs 0 and 1.
    pub branches: [AnkleBranch; 2],
    /// Swing knee and timers.
    pub ctl: Controller,
    /// The swing ankle has passed the stance ankle since the swing foot left the ground.
    pub passed: bool,
    /// Whether each contact point may land.
    pub armed: [bool; 4],
}

/// One step: heel strike to right before the next heel strike.
#[derive(Clone, Debug)]
pub struct FlatKneedStep<S> {
    /// Section states right before the next heel strike (in the frame of this step's stance
    /// leg, which is the next step's trailing leg).
    pub next: Section<S>,
    /// Step period \[s\].
    pub period: S,
    /// Step length: the next heel-strike point minus this one, along the ground \[m\].
    pub length: S,
    /// Motor work: signed, positive part, absolute value \[J\].
    pub motor_work: [S; 3],
    /// Kinetic energy lost at heel strike, at knee strike and at the other impacts (foot flat,
    /// heel re-strike) \[J\] (real parts).
    pub impact_losses: [f64; 3],
    /// Energy dissipated by the ankle and hip dampers \[J\].
    pub damping_loss: S,
    /// Events in time order.
    pub events: Vec<EventRecord>,
    /// Postures and impacts in order (Table 3.1 names, step frame).
    pub postures: Vec<PostureName>,
    /// State right after the heel-strike impact and relabelling.
    pub start: [S; NX],
    /// State right before the next heel strike.
    pub pre_strike: [S; NX],
}

/// Forces and energy at one state of a step.
#[derive(Clone, Copy, Debug)]
pub struct Observation<S> {
    /// Normal ground force at heel 1, toe 1, heel 2, toe 2 \[N\] (step frame).
    pub normal: [S; 4],
    /// Tangential ground force carried by each foot \[N\] (see [`Evaluation::tangential`]).
    pub tangential: [S; 4],
    /// Stance-knee holding torque and swing-knee stop torque \[N·m\].
    pub knees: [S; 2],
    /// Motor mechanical power \[W\].
    pub motor_power: S,
    /// Total mechanical energy \[J\].
    pub energy: S,
}

/// The body in one mode, as the contact-set dynamics see it.
struct Body<'a> {
    frame: FlatFootFrame<'a>,
    swing_knee_held: bool,
}

impl<S: Real> ContactBody<S, NQ, NP> for Body<'_> {
    fn weight(&self) -> f64 {
        self.frame.walker_mass() * self.frame.legs.body.gravity
    }
    fn first_contact_point(&self) -> usize {
        FIRST_CONTACT_POINT
    }
    fn free(
        &self,
        q: &[S; NQ],
        qdot: &[S; NQ],
        pts: &mut PointStates<S, NQ, NP>,
    ) -> FreeDynamics<S, NQ> {
        point_states_into(&self.frame, q, qdot, pts);
        let angles = angle_states(&self.frame, q, qdot);
        let mut free = free_dynamics(&self.frame, pts);
        add_rotational_dynamics(&self.frame, &angles, &mut free);
        free
    }
    /// The stance knee's latch, then the swing knee's stop or latch when it holds.
    fn joint_rows(&self, rows: &mut ConstraintRows<S, NQ>) {
        rows.push(knee_row(0), S::from(0.0));
        if self.swing_knee_held {
            rows.push(knee_row(1), S::from(0.0));
        }
    }
    fn solve(
        &self,
        mass: &[[S; NQ]; NQ],
        f: &[S; NQ],
        rows: &ConstraintRows<S, NQ>,
    ) -> Result<([S; NQ], [S; MAX_ROWS]), SolveError> {
        solve_saddle(mass, f, rows)
    }
}

/// Accelerations, forces and servo of one mode at one state.
#[derive(Clone, Copy)]
struct Dynamics<S> {
    ev: Evaluation<S, NQ, NP>,
    psi_rate: S,
    power: S,
}

/// The contact set with the legs' roles swapped (relabelling at heel strike).
fn swap_legs(set: ContactSet) -> ContactSet {
    ContactSet(((set.0 & 0b0011) << 2) | ((set.0 & 0b1100) >> 2))
}

/// The state with the legs' roles swapped and `ψ → −ψ`; clock and works reset.
fn relabel<S: Real>(y: &[S; NX]) -> [S; NX] {
    let mut out = *y;
    for base in [0, NQ] {
        for (a, b) in [
            (thigh(0), thigh(1)),
            (shank(0), shank(1)),
            (foot(0), foot(1)),
        ] {
            out[base + a] = y[base + b];
            out[base + b] = y[base + a];
        }
    }
    out[PSI] = -y[PSI];
    for v in &mut out[CLOCK..] {
        *v = S::from(0.0);
    }
    out
}

impl<S: Real> FlatKneedWalker<S> {
    /// The kinematics with physical leg `stance` as leg 0.
    pub fn frame(&self, stance: usize) -> FlatFootFrame<'_> {
        FlatFootFrame::new(&self.kneed.body, &self.foot, stance)
    }

    fn body<'a>(&'a self, frame: FlatFootFrame<'a>, mode: &Mode) -> Body<'a> {
        Body {
            frame,
            swing_knee_held: mode.ctl.knee != SwingKnee::Free,
        }
    }

    /// Generalized forces of ankles and hip, servo rate and motor power.
    fn drive(&self, y: &[S; NX], mode: &Mode) -> ([S; NQ], S, S) {
        let (q, qd) = split(y);
        let zero = S::from(0.0);
        let mut f = [zero; NQ];
        self.ankles.add_forces(&q, &qd, mode.branches, &mut f);
        let Some(hip) = &self.kneed.hip else {
            return (f, zero, zero);
        };
        let delta = q[thigh(0)] - q[thigh(1)];
        let rate = qd[thigh(0)] - qd[thigh(1)];
        let d = hip.drive(delta, rate, y[PSI], mode.ctl.motor);
        f[thigh(0)] += d.torque;
        f[thigh(1)] -= d.torque;
        (f, d.psi_rate, d.power)
    }

    fn dynamics(
        &self,
        frame: FlatFootFrame<'_>,
        y: &[S; NX],
        mode: &Mode,
    ) -> Result<Dynamics<S>, SolveError> {
        let (q, qd) = split(y);
        let (f, psi_rate, power) = self.drive(y, mode);
        let ev = posture_dynamics(&self.body(frame, mode), &q, &qd, mode.contacts, &f)?;
        Ok(Dynamics {
            ev,
            psi_rate,
            power,
        })
    }

    /// Forces, motor power and energy at state `y` of mode `mode`, physical leg `stance` in
    /// stance.
    pub fn observe(
        &self,
        stance: usize,
        mode: &Mode,
        y: &[S; NX],
    ) -> Result<Observation<S>, SolveError> {
        let frame = self.frame(stance);
        let d = self.dynamics(frame, y, mode)?;
        Ok(Observation {
            normal: d.ev.normal,
            tangential: d.ev.tangential,
            knees: d.ev.joint,
            motor_power: d.power,
            energy: self.energy(frame, y),
        })
    }

    /// Total mechanical energy (kinetic, gravity, hip and ankle springs) \[J\].
    pub fn energy(&self, frame: FlatFootFrame<'_>, y: &[S; NX]) -> S {
        let (q, qd) = split(y);
        let pts = point_states(&frame, &q, &qd);
        let angles = angle_states(&frame, &q, &qd);
        let mut e = kinetic_energy(&frame, &pts)
            + rotational_energy(&frame, &angles)
            + gravity_energy(&frame, &pts)
            + self.ankles.energy(&q);
        if let Some(hip) = &self.kneed.hip {
            e += hip.spring_energy(q[thigh(0)] - q[thigh(1)], y[PSI]);
        }
        e
    }

    /// Full state right before heel strike from the section states, physical leg `stance` on
    /// the ground (toe at the origin), both knees latched.
    pub fn section_state(&self, stance: usize, u: &Section<S>) -> Result<[S; NX], Failure> {
        let frame = self.frame(stance);
        let (l1, l2) = (frame.leg_length(0), frame.leg_length(1));
        let f = &self.foot;
        let (th1, phi1, phi2, w1, wf1, w2, wf) = (u[0], u[1], u[2], u[3], u[4], u[5], u[6]);
        if re(phi1) < -1e-9 {
            return Err(Failure::Section {
                message: format!(
                    "stance foot angle φ1f = {:.4} rad: the heel would be below the ground",
                    re(phi1)
                ),
            });
        }
        // Ankle of a foot pivoting on its toe at the origin, and its velocity.
        let (sp, cp) = phi1.sin_cos();
        let ankle = [
            sp * f.ankle_height - cp * f.ankle_to_toe,
            cp * f.ankle_height + sp * f.ankle_to_toe,
        ];
        let ankle_rate = [
            (cp * f.ankle_height + sp * f.ankle_to_toe) * wf1,
            (cp * f.ankle_to_toe - sp * f.ankle_height) * wf1,
        ];
        let (s1, c1) = th1.sin_cos();
        let hip = [ankle[0] + s1 * l1, ankle[1] + c1 * l1];
        // Swing heel on the ground: ankle height h_a cos φ2f − l_b sin φ2f.
        let (sf, cf) = phi2.sin_cos();
        let ankle2 = cf * f.ankle_height - sf * f.ankle_to_heel;
        let c2 = (hip[1] - ankle2) / l2;
        let toe2 = ankle2 - cf * f.ankle_height - sf * f.ankle_to_toe;
        if re(c2).abs() >= 1.0 || !re(c2).is_finite() || re(toe2) <= 0.0 {
            return Err(Failure::Section { message: format!(
                "no heel strike with θ1 = {:.4} rad and swing-foot angle φ2f = {:.4} rad: the swing heel cannot reach the ground, or the toe would be below it",
                re(th1),
                re(phi2)
            ) });
        }
        let th2 = -c2.acos();
        let zero = S::from(0.0);
        let mut y = [zero; NX];
        y[T_H] = hip[0];
        y[N_H] = hip[1];
        y[thigh(0)] = th1;
        y[shank(0)] = th1;
        y[thigh(1)] = th2;
        y[shank(1)] = th2;
        y[foot(0)] = phi1;
        y[foot(1)] = phi2;
        y[NQ + T_H] = ankle_rate[0] + c1 * w1 * l1;
        y[NQ + N_H] = ankle_rate[1] - s1 * w1 * l1;
        y[NQ + thigh(0)] = w1;
        y[NQ + shank(0)] = w1;
        y[NQ + thigh(1)] = w2;
        y[NQ + shank(1)] = w2;
        y[NQ + foot(0)] = wf1;
        y[NQ + foot(1)] = wf;
        y[PSI] = if self.kneed.hip.is_some() { u[7] } else { zero };
        Ok(y)
    }

    /// Mode bookkeeping after the contact set became `new` at state `y`.
    fn update_mode(&self, frame: FlatFootFrame<'_>, mode: &mut Mode, new: ContactSet, y: &[S; NX]) {
        let old = mode.contacts;
        mode.contacts = new;
        // The landed foot may always land again; the trailing foot, once it has left the
        // ground, is disarmed until it has passed the stance foot.
        let points = [ContactPoint::heel(Leg::Two), ContactPoint::toe(Leg::Two)];
        if new.touches(Leg::Two) {
            points.iter().for_each(|p| mode.armed[p.index()] = true);
        } else if old.touches(Leg::Two) {
            points.iter().for_each(|p| mode.armed[p.index()] = false);
            mode.passed = false;
        }
        if mode.passed && !new.touches(Leg::Two) {
            let (q, _) = split(y);
            let pos = crate::mechanics::Kinematics::points(&frame, &q);
            for p in [ContactPoint::heel(Leg::Two), ContactPoint::toe(Leg::Two)] {
                if re(pos[FIRST_CONTACT_POINT + p.index()][1]) > 0.0 {
                    mode.armed[p.index()] = true;
                }
            }
        }
    }

    /// The consistent posture among `candidates` at `y`; some foot must stay down.
    /// An armed point off the ground must not be found more than
    /// [`PENETRATION_TOL`] below it at an event: its
    /// touchdown would have fired (the flat-foot engine's rule, see `simulate.rs`). Disarmed
    /// points of a swinging foot may scuff.
    fn check_no_missed_touchdown(
        &self,
        frame: FlatFootFrame<'_>,
        mode: &Mode,
        y: &[S; NX],
        t: f64,
    ) -> Result<(), Failure> {
        let (q, _) = split(y);
        let pos = crate::mechanics::Kinematics::points(&frame, &q);
        let depth = |p: ContactPoint| -re(pos[FIRST_CONTACT_POINT + p.index()][1]);
        match ContactPoint::all().into_iter().find(|&p| {
            mode.armed[p.index()] && !mode.contacts.contains(p) && depth(p) > PENETRATION_TOL
        }) {
            Some(p) => Err(Failure::KneedContact {
                t,
                posture: mode.contacts.posture_name(Leg::One).0,
                message: format!(
                    "{} is {:.3e} m below the ground: its touchdown was not detected",
                    p.name(),
                    depth(p)
                ),
            }),
            None => Ok(()),
        }
    }

    fn settle(
        &self,
        frame: FlatFootFrame<'_>,
        mode: &mut Mode,
        candidates: ContactSet,
        y: &[S; NX],
        t: f64,
    ) -> Result<(), Failure> {
        let (q, qd) = split(y);
        let (f, _, _) = self.drive(y, mode);
        let (set, _) = consistent_posture(&self.body(frame, mode), &q, &qd, candidates, |_| f)
            .map_err(|e| contact_failure(e, t, mode))?;
        if set.is_empty() {
            return Err(Failure::LiftOff { t });
        }
        self.update_mode(frame, mode, set, y);
        Ok(())
    }

    /// Plastic impact in mode `mode` (knees as held there), with `striker` landing or, without
    /// one, a knee lock engaging; then the consistent posture. Returns the energy lost and the
    /// contact set right after the impact.
    fn impact(
        &self,
        frame: FlatFootFrame<'_>,
        mode: &mut Mode,
        y: &mut [S; NX],
        striker: Option<ContactPoint>,
        t: f64,
    ) -> Result<(f64, ContactSet), Failure> {
        let (q, qd) = split(y);
        let imp = plastic_impact(&self.body(frame, mode), &q, &qd, mode.contacts, striker)
            .map_err(|e| contact_failure(e, t, mode))?;
        y[NQ..2 * NQ].copy_from_slice(&imp.qdot);
        let candidates = imp.contacts.with_set(resting(frame, y, mode.contacts));
        self.settle(frame, mode, candidates, y, t)?;
        Ok((imp.energy_loss, imp.contacts))
    }

    /// One step from the section state `u` of kind `kind` taken with physical leg `1 − landing`
    /// in stance: physical leg `landing` strikes at the start and is the stance leg of the step,
    /// which must end in a section of the same kind.
    pub fn step(
        &self,
        landing: usize,
        kind: SectionKind,
        u: &Section<S>,
        ode: &ode::Settings,
        max_time: f64,
        observer: Option<&mut SegmentObserver<'_, S, Mode, NX>>,
    ) -> Result<FlatKneedStep<S>, Failure> {
        let before = self.frame(1 - landing);
        let pre = self.section_state(1 - landing, u)?;
        let stance_foot = kind.contacts();
        let held = Controller::at_heel_strike(&self.kneed.knees, self.kneed.hip.is_some());
        let mut mode = Mode {
            contacts: stance_foot,
            branches: self.branches(&pre),
            ctl: held,
            passed: true,
            armed: [true; 4],
        };
        // The heel-strike impact in the old frame, then relabelling.
        let (q, qd) = split(&pre);
        let imp = plastic_impact(
            &self.body(before, &mode),
            &q,
            &qd,
            stance_foot,
            Some(ContactPoint::heel(Leg::Two)),
        )
        .map_err(|e| contact_failure(e, 0.0, &mode))?;
        let mut y = pre;
        y[NQ..2 * NQ].copy_from_slice(&imp.qdot);
        let y = relabel(&y);
        let frame = self.frame(landing);
        let released = resting(before, &pre_after(&pre, &imp.qdot), stance_foot);
        mode = Mode {
            contacts: ContactSet(0b1111),
            branches: self.branches(&y),
            ctl: held,
            passed: false,
            armed: [true, true, false, false],
        };
        let candidates = swap_legs(imp.contacts.with_set(released));
        self.settle(frame, &mut mode, candidates, &y, 0.0)?;
        let mut stepping = Stepping {
            walker: self,
            frame,
            stance_foot,
            losses: [imp.energy_loss, 0.0, 0.0],
            postures: vec![
                swap_legs(imp.contacts).impact_name(Leg::One, Leg::One),
                mode.contacts.posture_name(Leg::One),
            ],
            start: y,
            start_heel: heel_x(frame, &y, 0),
        };
        let log = kneed_common::at_heel_strike(&stepping, &mut mode, &y)?;
        let start = Start {
            mode,
            t: S::from(0.0),
            x: y,
            log,
        };
        let (next, events) = run(&mut stepping, start, max_time, ode, MAX_EVENTS, observer)?;
        let (t, y) = next;
        let Stepping {
            losses,
            postures,
            start,
            start_heel,
            ..
        } = stepping;
        Ok(FlatKneedStep {
            next: section_of(&y),
            period: t,
            length: heel_x(frame, &y, 1) - start_heel,
            motor_work: [y[W_SIGNED], y[W_SIGNED + 1], y[W_ABS]],
            impact_losses: losses,
            damping_loss: y[DAMPED],
            events,
            postures,
            start,
            pre_strike: y,
        })
    }

    /// Power dissipated by the ankle dampers and the hip's viscous friction at `y` \[W\].
    fn damping_power(&self, y: &[S; NX]) -> S {
        let (q, qd) = split(y);
        let mut p = S::from(0.0);
        for leg in 0..2 {
            let rate = AnkleSprings::deflection(&q, &qd, leg).1;
            p += self.ankles.damping * rate * rate;
        }
        if let Some(hip) = &self.kneed.hip {
            let rate = qd[thigh(0)] - qd[thigh(1)];
            p += hip.damping * rate * rate;
        }
        p
    }

    /// Ankle branches from the deflections of state `y`.
    fn branches(&self, y: &[S; NX]) -> [AnkleBranch; 2] {
        let (q, qd) = split(y);
        [0, 1].map(|leg| AnkleBranch::of(re(AnkleSprings::deflection(&q, &qd, leg).0)))
    }
}

/// The state `y` with velocities `qdot`.
fn pre_after<S: Real>(y: &[S; NX], qdot: &[S; NQ]) -> [S; NX] {
    let mut out = *y;
    out[NQ..2 * NQ].copy_from_slice(qdot);
    out
}

/// The points of `was` that are on the ground and not moving off it at state `y` (after an
/// impact released them with zero normal velocity): whether they stay is decided by their
/// accelerations, as for any point at rest on the ground.
fn resting<S: Real>(frame: FlatFootFrame<'_>, y: &[S; NX], was: ContactSet) -> ContactSet {
    let (q, qd) = split(y);
    let pts = point_states(&frame, &q, &qd);
    was.points()
        .filter(|p| {
            let k = FIRST_CONTACT_POINT + p.index();
            re(pts.pos[k][1]).abs() < 1e-9 && re(pts.vel[k][1]) < 1e-7
        })
        .fold(ContactSet::default(), ContactSet::with)
}

fn contact_failure(e: ContactError, t: f64, mode: &Mode) -> Failure {
    Failure::KneedContact {
        t,
        posture: mode.contacts.posture_name(Leg::One).0,
        message: e.to_string(),
    }
}

#[derive(Clone, Copy, Debug)]
enum Guard {
    LiftOff(ContactPoint),
    Touchdown(ContactPoint),
    /// A swinging point reaches the ground before its foot has passed the stance foot.
    Scuff(ContactPoint),
    /// A swinging point that was below the ground rises through it (scuffing permitted).
    Arm(ContactPoint),
    /// A swinging armed point stops descending: a contact inside one integrator step would
    /// escape its touchdown guard, so its height is checked at every such minimum.
    Dip(ContactPoint),
    Passing,
    AnkleSwitch(usize),
    Controller(ControllerGuard),
    Fall,
}

/// The ODE of one mode with its guards.
struct Phase<'a, S> {
    walker: &'a FlatKneedWalker<S>,
    frame: FlatFootFrame<'a>,
    mode: Mode,
    guards: Vec<(Guard, Direction)>,
    /// Height \[m\] at which each contact point's touchdown guard fires: 0, or just below
    /// the height at which a point released on the ground starts the phase (the flat-foot
    /// engine's rule, `simulate::touchdown_levels`), so that a rebound shorter than one
    /// integration step is not lost.
    levels: [f64; 4],
}

impl<'a, S: Real> Phase<'a, S> {
    fn new(
        walker: &'a FlatKneedWalker<S>,
        frame: FlatFootFrame<'a>,
        mode: Mode,
        y: &[S; NX],
    ) -> Self {
        let mut guards = Vec::with_capacity(20);
        let c = mode.contacts;
        let swinging = !c.touches(Leg::Two);
        for p in ContactPoint::all() {
            if c.contains(p) {
                guards.push((Guard::LiftOff(p), Direction::Falling));
            } else if mode.armed[p.index()] {
                guards.push((Guard::Touchdown(p), Direction::Falling));
                if swinging && p.leg() == Leg::Two {
                    guards.push((Guard::Dip(p), Direction::Rising));
                }
            } else if p.leg() == Leg::Two && swinging {
                if mode.passed {
                    guards.push((Guard::Arm(p), Direction::Rising));
                } else if !walker.kneed.allow_scuffing {
                    guards.push((Guard::Scuff(p), Direction::Falling));
                }
            }
        }
        if swinging && !mode.passed {
            guards.push((Guard::Passing, Direction::Rising));
        }
        for (leg, branch) in mode.branches.iter().enumerate() {
            let dir = match branch {
                AnkleBranch::Front => Direction::Falling,
                AnkleBranch::Back => Direction::Rising,
            };
            guards.push((Guard::AnkleSwitch(leg), dir));
        }
        let knee = match mode.ctl.knee {
            SwingKnee::Free => Some(ControllerGuard::KneeStrike),
            SwingKnee::AtStop => Some(ControllerGuard::StopLeft),
            SwingKnee::Latched => None,
        };
        let timers = Timer::ALL.map(ControllerGuard::Timer);
        for g in knee.into_iter().chain(timers) {
            guards.push((Guard::Controller(g), g.direction()));
        }
        guards.push((Guard::Fall, Direction::Falling));
        let (q, _) = split(y);
        let pos = crate::mechanics::Kinematics::points(&frame, &q);
        let levels = ContactPoint::all()
            .map(|p| touchdown_level(re(pos[FIRST_CONTACT_POINT + p.index()][1])));
        Phase {
            walker,
            frame,
            mode,
            guards,
            levels,
        }
    }
}

impl<S: Real> OdeSystem<S, NX> for Phase<'_, S> {
    type Error = SolveError;

    fn rhs(&mut self, _t: S, y: &[S; NX]) -> Result<[S; NX], SolveError> {
        let d = self.walker.dynamics(self.frame, y, &self.mode)?;
        let mut out = [S::from(0.0); NX];
        out[..NQ].copy_from_slice(&y[NQ..2 * NQ]);
        out[NQ..2 * NQ].copy_from_slice(&d.ev.qddot);
        out[PSI] = d.psi_rate;
        out[CLOCK] = S::from(1.0);
        out[W_SIGNED..=W_ABS].copy_from_slice(&work_rates(d.power));
        out[DAMPED] = self.walker.damping_power(y);
        Ok(out)
    }

    fn event_count(&self) -> usize {
        self.guards.len()
    }

    fn events(&mut self, _t: S, y: &[S; NX], out: &mut [S]) -> Result<(), SolveError> {
        let w = self.walker;
        let d = w.dynamics(self.frame, y, &self.mode)?;
        let pts = &d.ev.points;
        let (q, qd) = split(y);
        let timers = self
            .mode
            .ctl
            .timer_guards(y[CLOCK], &w.kneed.knees, w.kneed.hip.as_ref());
        let weight = self.frame.walker_mass() * self.frame.legs.body.gravity;
        let ankle = |leg: usize| pts.pos[Point::Ankle(leg).index()];
        for (o, (g, _)) in out.iter_mut().zip(&self.guards) {
            *o = match *g {
                Guard::LiftOff(p) => d.ev.normal[p.index()] / weight,
                Guard::Touchdown(p) => {
                    pts.pos[FIRST_CONTACT_POINT + p.index()][1] - S::from(self.levels[p.index()])
                }
                Guard::Scuff(p) | Guard::Arm(p) => pts.pos[FIRST_CONTACT_POINT + p.index()][1],
                Guard::Dip(p) => pts.vel[FIRST_CONTACT_POINT + p.index()][1],
                Guard::Passing => ankle(1)[0] - ankle(0)[0],
                Guard::AnkleSwitch(leg) => AnkleSprings::deflection(&q, &qd, leg).0,
                Guard::Controller(g) => g.value(&timers, y, d.ev.joint[1]),
                Guard::Fall => q[N_H] - (w.foot.ankle_height + 0.5 * self.frame.leg_length(0)),
            };
        }
        Ok(())
    }

    fn direction(&self, index: usize) -> Direction {
        self.guards[index].1
    }
}

/// Most events in one step.
const MAX_EVENTS: usize = 200;

/// Position along the ground \[m\] of the heel of step-frame leg `leg` at state `y`.
fn heel_x<S: Real>(frame: FlatFootFrame<'_>, y: &[S; NX], leg: usize) -> S {
    let (q, _): ([S; NQ], _) = split(y);
    crate::mechanics::Kinematics::points(&frame, &q)[Point::Heel(leg).index()][0]
}

/// The section states of the state `y` right before heel strike.
fn section_of<S: Real>(y: &[S; NX]) -> Section<S> {
    let (q, qd): ([S; NQ], [S; NQ]) = split(y);
    [
        q[thigh(0)],
        q[foot(0)],
        q[foot(1)],
        qd[thigh(0)],
        qd[foot(0)],
        qd[thigh(1)],
        qd[foot(1)],
        y[PSI],
    ]
}

/// One step of the kneed flat-foot walker in the frame of its landed leg, for [`run`].
struct Stepping<'a, S> {
    walker: &'a FlatKneedWalker<S>,
    frame: FlatFootFrame<'a>,
    /// The stance foot's contact set the section requires at the next heel strike.
    stance_foot: ContactSet,
    /// Kinetic energy lost at heel strike, at knee strike and at the other impacts \[J\].
    losses: [f64; 3],
    /// Postures and impacts so far (Table 3.1 names, step frame).
    postures: Vec<PostureName>,
    /// State right after the heel-strike impact and relabelling.
    start: [S; NX],
    /// Position of the landed heel along the ground at the start \[m\].
    start_heel: S,
}

impl<S: Real> Phases<S, NX> for Stepping<'_, S> {
    type Mode = Mode;
    type Guard = Guard;
    type View = Mode;
    /// Time of the next heel strike \[s\] and the state right before it.
    type Done = (S, [S; NX]);
    type Phase<'p>
        = Phase<'p, S>
    where
        Self: 'p;

    fn phase(&self, mode: &Mode, x: &[S; NX]) -> Phase<'_, S> {
        Phase::new(self.walker, self.frame, *mode, x)
    }

    fn guard(phase: &Phase<'_, S>, index: usize) -> Guard {
        phase.guards[index].0
    }

    fn view(mode: &Mode) -> Mode {
        *mode
    }

    fn check(&self, mode: &Mode, t: f64, x: &[S; NX]) -> Result<(), Failure> {
        self.walker
            .check_no_missed_touchdown(self.frame, mode, x, t)
    }

    fn handle(
        &mut self,
        guard: Guard,
        mode: &mut Mode,
        t: S,
        y: &mut [S; NX],
        log: &mut Vec<EventRecord>,
    ) -> Result<Next<(S, [S; NX])>, Failure> {
        let (w, frame, tr) = (self.walker, self.frame, re(t));
        let contacts = mode.contacts;
        match guard {
            Guard::LiftOff(p) => {
                w.settle(frame, mode, contacts.without(p), y, tr)?;
                log.push(EventRecord::at(tr, EventKind::LiftOff(p.name())));
            }
            Guard::Touchdown(p)
                if p == ContactPoint::heel(Leg::Two) && !contacts.touches(Leg::Two) =>
            {
                check_heel_strike(&mode.ctl, tr)?;
                if contacts != self.stance_foot {
                    return Err(Failure::Section {
                        message: format!(
                            "heel strike at t = {tr:.3} s in {}, not in the section's {}",
                            contacts.posture_name(Leg::One),
                            self.stance_foot.posture_name(Leg::One)
                        ),
                    });
                }
                log.push(EventRecord::at(tr, EventKind::HeelStrike));
                return Ok(Next::Finished((t, *y)));
            }
            Guard::Touchdown(p) if p.leg() == Leg::Two && !contacts.touches(Leg::Two) => {
                return Err(Failure::Section {
                    message: format!(
                        "the swing foot lands toe first at t = {tr:.3} s: the section (heel strike) is not reached"
                    ),
                });
            }
            Guard::Touchdown(p) => {
                let (loss, after) = w.impact(frame, mode, y, Some(p), tr)?;
                self.losses[2] += loss;
                self.postures.push(after.impact_name(p.leg(), Leg::One));
                log.push(EventRecord::at(tr, EventKind::Touchdown(p.name())));
            }
            Guard::Scuff(_) => {
                return Err(Failure::Scuff {
                    t: tr,
                    ahead: false,
                })
            }
            Guard::Dip(p) => {
                let (q, _) = split(y);
                let pos = crate::mechanics::Kinematics::points(&frame, &q);
                if re(pos[FIRST_CONTACT_POINT + p.index()][1]) < 0.0 && !w.kneed.allow_scuffing {
                    return Err(Failure::Scuff { t: tr, ahead: true });
                }
            }
            Guard::Arm(p) => mode.armed[p.index()] = true,
            Guard::Passing => {
                mode.passed = true;
                w.update_mode(frame, mode, contacts, y);
                log.push(EventRecord::at(tr, EventKind::Passing));
            }
            Guard::AnkleSwitch(leg) => {
                let b = &mut mode.branches[leg];
                *b = match *b {
                    AnkleBranch::Front => AnkleBranch::Back,
                    AnkleBranch::Back => AnkleBranch::Front,
                };
                log.push(EventRecord::at(tr, EventKind::AnkleSwitch(leg as u8 + 1)));
            }
            Guard::Controller(g) => kneed_common::arm(self, g, mode, tr, y, log)?,
            Guard::Fall => return Err(Failure::HipFall { t: tr }),
        }
        let name = mode.contacts.posture_name(Leg::One);
        if self.postures.last() != Some(&name) {
            self.postures.push(name);
        }
        Ok(Next::Continue)
    }

    fn stalled(&self, _mode: &Mode, stall: Stall) -> Failure {
        kneed_common::stalled(stall, MAX_EVENTS)
    }
}

impl<S: Real> KneeController<S, NX> for Stepping<'_, S> {
    fn controller(mode: &mut Mode) -> &mut Controller {
        &mut mode.ctl
    }

    fn knees(&self) -> &KneeControl<S> {
        &self.walker.kneed.knees
    }

    fn hip(&self) -> Option<&HipActuation<S>> {
        self.walker.kneed.hip.as_ref()
    }

    fn stop_torque(&self, mode: &Mode, x: &[S; NX]) -> Result<S, Failure> {
        let d = self
            .walker
            .dynamics(self.frame, x, mode)
            .map_err(Failure::numerics)?;
        Ok(d.ev.joint[1])
    }

    /// The knee lock engages in whatever contact set is active (both knees held).
    fn knee_impact(&mut self, mode: &mut Mode, t: f64, x: &mut [S; NX]) -> Result<(), Failure> {
        mode.ctl.knee = SwingKnee::Latched;
        self.losses[1] += self.walker.impact(self.frame, mode, x, None, t)?.0;
        Ok(())
    }
}

impl FlatKneedWalker<f64> {
    /// The same walker on scalar `T` (parameters as constants).
    pub fn lift<T: Real>(&self) -> FlatKneedWalker<T> {
        FlatKneedWalker {
            kneed: self.kneed.lift(),
            foot: self.foot,
            ankles: self.ankles.lift(),
        }
    }
}

/// The Poincaré return map of the prototype on flat feet: one step when the legs are equal,
/// otherwise one stride (physical leg 1 lands, then leg 0), from right before heel strike with
/// physical leg 0 in stance. Implemented on the 6 independent states of a
/// [`SectionKind::Flat`] section and on the 8 of a [`SectionKind::HeelOff`] one.
#[derive(Clone, Debug)]
pub struct FlatKneedMap<'a> {
    /// The walker.
    pub walker: &'a FlatKneedWalker<f64>,
    /// The stance foot's posture at the section.
    pub kind: SectionKind,
    /// Integrator settings.
    pub ode: ode::Settings,
    /// Longest step \[s\].
    pub max_time: f64,
}

impl FlatKneedMap<'_> {
    /// Steps of one return (one or two) from section state `u`.
    pub fn steps<S: Real>(&self, u: &Section<S>) -> Result<Vec<FlatKneedStep<S>>, Failure> {
        let walker = self.walker.lift::<S>();
        let first = walker.step(1, self.kind, u, &self.ode, self.max_time, None)?;
        if walker.kneed.body.symmetric() {
            return Ok(vec![first]);
        }
        let second = walker.step(0, self.kind, &first.next, &self.ode, self.max_time, None)?;
        Ok(vec![first, second])
    }

    /// The full section state of the independent states `u` (6 for a flat stance foot, 8 on
    /// its toe).
    pub fn embed<S: Real>(&self, u: &[S]) -> Section<S> {
        match self.kind {
            SectionKind::HeelOff => std::array::from_fn(|i| u[i]),
            SectionKind::Flat => {
                let mut full = [S::from(0.0); 8];
                for (k, &i) in FLAT_STATES.iter().enumerate() {
                    full[i] = u[k];
                }
                full
            }
        }
    }

    /// The independent states of a full section state.
    pub fn project(&self, u: &Section<f64>) -> Vec<f64> {
        match self.kind {
            SectionKind::HeelOff => u.to_vec(),
            SectionKind::Flat => FLAT_STATES.iter().map(|&i| u[i]).collect(),
        }
    }

    fn next<S: Real, const D: usize>(&self, u: [S; D]) -> Result<[S; D], Failure> {
        let dim = self.kind.states().len();
        if D != dim {
            return Err(Failure::Section {
                message: format!(
                    "a {:?} section has {dim} independent states, not {D}",
                    self.kind
                ),
            });
        }
        let steps = self.steps(&self.embed(&u))?;
        let n = steps[steps.len() - 1].next;
        Ok(match self.kind {
            SectionKind::HeelOff => std::array::from_fn(|i| n[i]),
            SectionKind::Flat => std::array::from_fn(|k| n[FLAT_STATES[k]]),
        })
    }
}

impl ReturnMap<6> for FlatKneedMap<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 6]) -> Result<[S; 6], Failure> {
        self.next(u)
    }
}

impl ReturnMap<8> for FlatKneedMap<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 8]) -> Result<[S; 8], Failure> {
        self.next(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{KneedProblem, Problem};

    fn shipped() -> (KneedProblem, FlatKneedWalker<f64>, SectionKind) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/prototype_flat_foot.toml"
        );
        let Ok(Problem::Kneed(p)) = Problem::load(Some(std::path::Path::new(path))) else {
            panic!("the shipped flat-foot prototype loads")
        };
        let (w, kind) = p.spec.flat_walker().expect("it is on flat feet");
        (*p, w, kind)
    }

    fn heights_and_rates(w: &FlatKneedWalker<f64>, stance: usize, y: &[f64; NX]) -> [[f64; 2]; 4] {
        let (q, qd) = split(y);
        let pts = point_states(&w.frame(stance), &q, &qd);
        std::array::from_fn(|i| {
            let k = FIRST_CONTACT_POINT + i;
            [pts.pos[k][1], pts.vel[k][1]]
        })
    }

    /// The section state has the stance foot flat and at rest, the swing heel on the ground
    /// and moving down, the toe above it, both knees straight.
    #[test]
    fn section_state_lies_on_the_constraints() {
        let (p, w, _) = shipped();
        let y = w.section_state(0, &p.spec.flat_guess()).unwrap();
        let c = heights_and_rates(&w, 0, &y);
        for (i, [h, v]) in c.iter().take(2).enumerate() {
            assert!(
                h.abs() < 1e-15 && v.abs() < 1e-14,
                "stance point {i}: {h}, {v}"
            );
        }
        assert!(c[2][0].abs() < 1e-15, "swing heel at {}", c[2][0]);
        assert!(c[2][1] < 0.0, "swing heel approaching");
        assert!(c[3][0] > 0.0, "swing toe above the ground");
        for leg in 0..2 {
            assert_eq!(y[thigh(leg)], y[shank(leg)]);
            assert_eq!(y[NQ + thigh(leg)], y[NQ + shank(leg)]);
        }
    }

    /// Heel strike at the shipped guess: every point in the post-impact set stops, each normal
    /// impulse pushes, released points separate, and kinetic energy is lost, not gained.
    #[test]
    fn heel_strike_obeys_the_impact_laws() {
        let (p, w, kind) = shipped();
        let y = w.section_state(0, &p.spec.flat_guess()).unwrap();
        let frame = w.frame(0);
        let body = Body {
            frame,
            swing_knee_held: true,
        };
        let (q, qd) = split(&y);
        let heel = ContactPoint::heel(Leg::Two);
        let imp = plastic_impact(&body, &q, &qd, kind.contacts(), Some(heel)).unwrap();
        assert!(imp.contacts.contains(heel));
        let pts = point_states(&frame, &q, &imp.qdot);
        for p in ContactPoint::all() {
            let v = pts.vel[FIRST_CONTACT_POINT + p.index()];
            if imp.contacts.contains(p) {
                assert!(
                    v[0].abs() < 1e-12 && v[1].abs() < 1e-12,
                    "{p:?} moves: {v:?}"
                );
                assert!(imp.normal_impulse[p.index()] >= 0.0, "{p:?} pulls");
            } else if kind.contacts().contains(p) {
                assert!(v[1] >= -1e-12, "{p:?} released into the ground");
            }
        }
        assert!(imp.energy_loss > 0.0, "loss {}", imp.energy_loss);
        assert!(imp.normal_impulse[heel.index()] > 0.0);
    }

    /// Relabelling twice is the identity on states and contact sets, and flips `ψ` once.
    #[test]
    fn relabelling_swaps_the_legs() {
        let y: [f64; NX] = std::array::from_fn(|i| i as f64 * 0.1 + 0.05);
        let r = relabel(&y);
        assert_eq!(r[thigh(0)], y[thigh(1)]);
        assert_eq!(r[NQ + foot(1)], y[NQ + foot(0)]);
        assert_eq!(r[PSI], -y[PSI]);
        let rr = relabel(&r);
        assert_eq!(rr[..=PSI], y[..=PSI]);
        for bits in 0..16u8 {
            assert_eq!(swap_legs(swap_legs(ContactSet(bits))), ContactSet(bits));
        }
        assert_eq!(swap_legs(ContactSet(0b0001)), ContactSet(0b0100));
    }
}
