//! Hybrid dynamics and step map of kneed walkers ([`crate::models::kneed`]): a rolling stance
//! leg with its knee latched, a swing knee that is free, at its stop or latched, knee strike,
//! heel strike and relabelling, with the prototype's controller timers in the state.
//!
//! # Phases and events of one step (from the section right after heel strike)
//! * Continuous motion: stance foot rolling (two rows), stance knee latched (one row), swing knee
//!   at its stop or latched (one row) or free. Multipliers: tangential and normal ground force
//!   \[N\], stance-knee holding torque and swing-knee stop torque \[N·m\] (positive: the joint
//!   pushes towards flexion, which a hyperextension stop can do).
//! * Timers (the clock is a state, reset at heel strike): latch pull (the swing knee becomes
//!   free), solenoid off (a knee resting on its stop latches), motor start.
//! * Knee strike: flexion `κ2` falls to 0 while the knee is free → plastic impact with both knees
//!   held; the knee then latches, or rests on its unlatched stop while the solenoid is on and
//!   leaves it when the stop torque falls to 0.
//! * Heel strike: the swing foot's lowest point reaches the ground ahead of the stance foot →
//!   plastic impact (new foot rolling, both knees held), the old stance foot must separate, then
//!   the legs are relabelled and `ψ → −ψ`.
//! * Failures with their cause: a fall (hip below half the leg), a scuff (the swing foot touches
//!   the ground behind the stance foot; ignored when scuffing is permitted, as it must be for a
//!   compass walker), stance-foot lift-off, heel strike with the swing knee unlatched (the new
//!   stance knee would buckle) or before a timer has run out, an old stance foot that does not
//!   leave the ground, a pulling impulse.
//!
//! # Section
//! Right after heel strike, both knees latched, both feet on the ground: the stance angle `θ1`
//! fixes the swing angle `θ2` (both arc centres at height `r`), so the independent states are
//! `(θ1, θ̇1, θ̇2)` and, with a hip servo, its neutral angle `ψ`. The stance foot's arc centre
//! starts at `t = r θ1` (rolling point at the origin).

pub use super::controller::SwingKnee;
use super::controller::{Controller, Timer};
use super::engine::{
    run, split, EventKind, EventRecord, Failure, Next, Phases, SegmentObserver, Stall, Start,
};
use super::kneed_common::{self, check_heel_strike, knee_row, ControllerGuard, KneeController};
use super::ReturnMap;
use crate::mechanics::{
    add_rotational_dynamics, angle_states, free_dynamics, gravity_energy, kinetic_energy,
    point_states, rotational_energy, solve_saddle, ConstraintRows, FreeDynamics, PointStates,
    SolveError,
};
use crate::models::hip_servo::{work_rates, HipActuation, KneeControl};
use crate::models::kneed::{shank, thigh, KneedBody, Point, StepFrame, NP, NQ, N_H, T_H};
use stride_solvers::ode::{self, Direction, OdeSystem};
use stride_solvers::scalar::provably_identical;
use stride_solvers::{re, Real};

/// Integrated state: `q` (6), `q̇` (6), servo neutral angle `ψ`, controller clock, motor work
/// (signed, positive part, absolute value) \[J\].
pub const NX: usize = 17;
/// Index of the servo neutral angle `ψ` in the integrated state.
pub const PSI: usize = 12;
/// Index of the controller clock (time since heel strike) in the integrated state.
pub const CLOCK: usize = 13;
const W_SIGNED: usize = 14;
/// Index of the motor's positive work so far \[J\] in the integrated state.
pub const W_POSITIVE: usize = 15;
const W_ABS: usize = 16;

/// Relative tolerance in units of the walker's weight below which a force or impulse counts
/// as zero in sign checks.
const FORCE_TOL: f64 = 1e-9;

/// A kneed walker with its actuation, ready to simulate.
#[derive(Clone, Debug)]
pub struct KneedWalker<S> {
    /// Masses and geometry.
    pub body: KneedBody,
    /// Series-elastic hip, if any.
    pub hip: Option<HipActuation<S>>,
    /// Knee latches.
    pub knees: KneeControl<S>,
    /// Whether a swing foot may pass through the ground behind the stance foot (compass
    /// walkers without knees cannot avoid it; Ch. 3 assumption (b) permits the same).
    pub allow_scuffing: bool,
}

/// Independent states at the section: `(θ1, θ̇1, θ̇2, ψ)` [rad, rad/s, rad/s, rad]; `ψ` is 0
/// and ignored without a hip servo.
pub type Section<S> = [S; 4];

/// One step from the section.
#[derive(Clone, Debug)]
pub struct KneedStep<S> {
    /// Section states after the step (legs relabelled).
    pub next: Section<S>,
    /// Step period \[s\].
    pub period: S,
    /// Step length: the new contact point minus the old one along the slope \[m\].
    pub length: S,
    /// Motor work over the step: signed, positive part, absolute value \[J\].
    pub motor_work: [S; 3],
    /// Kinetic energy lost in the knee strike and in the heel strike \[J\] (real parts).
    pub impact_losses: [f64; 2],
    /// Events in time order.
    pub events: Vec<EventRecord>,
    /// State right before heel strike (`q`, `q̇`, `ψ`, clock, works).
    pub pre_strike: [S; NX],
}

/// Forces and energies at one state of a step.
#[derive(Clone, Copy, Debug)]
pub struct Observation<S> {
    /// Tangential and normal ground force \[N\], stance-knee holding torque and swing-knee stop
    /// torque \[N·m\] (positive: towards flexion).
    pub forces: [S; 4],
    /// Motor mechanical power into the spring \[W\].
    pub motor_power: S,
    /// Height of the swing foot's lowest point above the ground \[m\].
    pub swing_clearance: S,
    /// Swing arc centre ahead of the stance arc centre along the ground \[m\].
    pub swing_ahead: S,
    /// Total mechanical energy \[J\].
    pub energy: S,
}

/// What an observer of a step needs to evaluate forces along a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Phase {
    /// State of the swing knee.
    pub knee: SwingKnee,
    /// Whether the hip motor runs.
    pub motor: bool,
}

/// Discrete mode of the step.
#[derive(Clone, Copy, Debug)]
struct Mode {
    ctl: Controller,
    passed: bool,
}

/// Contact and knee rows of one mode, with the index of each multiplier.
struct Rows<S> {
    rows: ConstraintRows<S, NQ>,
    swing_knee_row: Option<usize>,
}

const ROW_TANGENT: usize = 0;
const ROW_NORMAL: usize = 1;
const ROW_STANCE_KNEE: usize = 2;

/// Rolling rows of foot `leg` (tangential, normal), then both knee rows or the stance one.
fn rows<S: Real>(
    pts: &PointStates<S, NQ, NP>,
    foot: usize,
    swing_knee_held: bool,
    impact: bool,
) -> Rows<S> {
    let mut rows = ConstraintRows::empty();
    let k = Point::Rolling(foot).index();
    for axis in 0..2 {
        let b = if impact {
            S::from(0.0)
        } else {
            -pts.jdot_qdot[k][axis]
        };
        rows.push(pts.jac[k][axis], b);
    }
    rows.push(knee_row(0), S::from(0.0));
    let swing_knee_row = swing_knee_held.then(|| {
        rows.push(knee_row(1), S::from(0.0));
        ROW_STANCE_KNEE + 1
    });
    Rows {
        rows,
        swing_knee_row,
    }
}

/// Accelerations and multipliers of one mode at one state.
#[derive(Clone, Copy)]
struct Dynamics<S> {
    pts: PointStates<S, NQ, NP>,
    qddot: [S; NQ],
    /// Tangential force, normal force, stance-knee torque, swing-knee stop torque (0 if free).
    forces: [S; 4],
    psi_rate: S,
    /// Motor mechanical power into the spring \[W\] (0 without a servo).
    power: S,
}

impl<S: Real> KneedWalker<S> {
    fn free(
        &self,
        frame: &StepFrame<'_>,
        q: &[S; NQ],
        qd: &[S; NQ],
    ) -> (PointStates<S, NQ, NP>, FreeDynamics<S, NQ>) {
        let pts = point_states(frame, q, qd);
        let angles = angle_states(frame, q, qd);
        let mut dynamics = free_dynamics(frame, &pts);
        add_rotational_dynamics(frame, &angles, &mut dynamics);
        (pts, dynamics)
    }

    /// Relative thigh angle `δ = φ1t − φ2t` and its rate.
    fn delta(q: &[S; NQ], qd: &[S; NQ]) -> (S, S) {
        (q[thigh(0)] - q[thigh(1)], qd[thigh(0)] - qd[thigh(1)])
    }

    fn dynamics(
        &self,
        frame: &StepFrame<'_>,
        y: &[S; NX],
        mode: &Mode,
    ) -> Result<Dynamics<S>, SolveError> {
        let (q, qd) = split(y);
        let (pts, free) = self.free(frame, &q, &qd);
        let mut f: [S; NQ] = std::array::from_fn(|i| -free.bias[i]);
        let mut psi_rate = S::from(0.0);
        let mut power = S::from(0.0);
        if let Some(hip) = &self.hip {
            let (delta, rate) = Self::delta(&q, &qd);
            let drive = hip.drive(delta, rate, y[PSI], mode.ctl.motor);
            f[thigh(0)] += drive.torque;
            f[thigh(1)] -= drive.torque;
            psi_rate = drive.psi_rate;
            power = drive.power;
        }
        let r = rows(&pts, 0, mode.ctl.knee != SwingKnee::Free, false);
        let (qddot, lambda) = solve_saddle(&free.mass, &f, &r.rows)?;
        let stop = r.swing_knee_row.map_or(S::from(0.0), |i| lambda[i]);
        Ok(Dynamics {
            pts,
            qddot,
            forces: [
                lambda[ROW_TANGENT],
                lambda[ROW_NORMAL],
                lambda[ROW_STANCE_KNEE],
                stop,
            ],
            psi_rate,
            power,
        })
    }

    /// Forces, motor power and clearances at state `y` of phase `phase`, with physical leg
    /// `stance` in stance.
    pub fn observe(
        &self,
        stance: usize,
        phase: Phase,
        y: &[S; NX],
    ) -> Result<Observation<S>, SolveError> {
        let frame = self.body.step_frame(stance);
        let mode = Mode {
            ctl: Controller {
                knee: phase.knee,
                pulled: true,
                solenoid: false,
                motor: phase.motor,
            },
            passed: false,
        };
        let d = self.dynamics(&frame, y, &mode)?;
        let arc1 = d.pts.pos[Point::ArcCentre(0).index()];
        let arc2 = d.pts.pos[Point::ArcCentre(1).index()];
        Ok(Observation {
            forces: d.forces,
            motor_power: d.power,
            swing_clearance: arc2[1] - self.body.foot_radius,
            swing_ahead: arc2[0] - arc1[0],
            energy: self.energy(&frame, y),
        })
    }

    /// Total mechanical energy (kinetic, gravity, hip spring) of state `y` \[J\].
    pub fn energy(&self, frame: &StepFrame<'_>, y: &[S; NX]) -> S {
        let (q, qd) = split(y);
        let pts = point_states(frame, &q, &qd);
        let angles = angle_states(frame, &q, &qd);
        let mut e = kinetic_energy(frame, &pts)
            + rotational_energy(frame, &angles)
            + gravity_energy(frame, &pts);
        if let Some(hip) = &self.hip {
            e += hip.spring_energy(Self::delta(&q, &qd).0, y[PSI]);
        }
        e
    }

    /// Full state at the section from the independent states, in the frame with physical leg
    /// `stance` in stance.
    pub fn section_state(&self, stance: usize, u: &Section<S>) -> Result<[S; NX], Failure> {
        let frame = self.body.step_frame(stance);
        let (l1, l2) = (frame.leg(0).length(), frame.leg(1).length());
        let r = self.body.foot_radius;
        let (th1, w1, w2) = (u[0], u[1], u[2]);
        let c = th1.cos() * (l1 / l2);
        if re(c).abs() >= 1.0 || !re(c).is_finite() || re(th1) >= 0.0 {
            return Err(Failure::Section { message: format!(
                "stance angle θ1 = {:.4} rad must be negative (the landed foot ahead) and the trailing foot must reach the ground",
                re(th1)
            ) });
        }
        let th2 = c.acos();
        let zero = S::from(0.0);
        let mut y = [zero; NX];
        let (s1, c1) = th1.sin_cos();
        y[T_H] = th1 * r + s1 * l1;
        y[N_H] = c1 * l1 + r;
        y[thigh(0)] = th1;
        y[shank(0)] = th1;
        y[thigh(1)] = th2;
        y[shank(1)] = th2;
        y[NQ + T_H] = w1 * r + c1 * w1 * l1;
        y[NQ + N_H] = -(s1 * w1 * l1);
        y[NQ + thigh(0)] = w1;
        y[NQ + shank(0)] = w1;
        y[NQ + thigh(1)] = w2;
        y[NQ + shank(1)] = w2;
        y[PSI] = if self.hip.is_some() { u[3] } else { zero };
        Ok(y)
    }

    /// The controller and flags right after heel strike.
    fn initial_mode(&self) -> Mode {
        Mode {
            ctl: Controller::at_heel_strike(&self.knees, self.hip.is_some()),
            passed: false,
        }
    }

    /// Plastic impact `what` at time `t` with rolling foot `foot` and both knees held:
    /// post-impact `q̇` and the kinetic energy lost (real part); a failure if the new contact
    /// would need a pulling normal impulse.
    fn impact(
        &self,
        frame: &StepFrame<'_>,
        y: &[S; NX],
        foot: usize,
        what: &'static str,
        t: f64,
    ) -> Result<([S; NQ], f64), Failure> {
        let (q, qd) = split(y);
        let (pts, free) = self.free(frame, &q, &[S::from(0.0); NQ]);
        let f: [S; NQ] = std::array::from_fn(|i| {
            (0..NQ).fold(S::from(0.0), |acc, j| acc + free.mass[i][j] * qd[j])
        });
        let mut r = rows(&pts, foot, false, true);
        r.rows.push(knee_row(1), S::from(0.0));
        let (plus, lambda) = solve_saddle(&free.mass, &f, &r.rows).map_err(Failure::numerics)?;
        let weight = self.body.walker_mass() * self.body.gravity;
        if re(lambda[ROW_NORMAL]) < -FORCE_TOL * weight {
            return Err(Failure::PullingImpulse {
                impact: what,
                t,
                impulse: re(lambda[ROW_NORMAL]),
            });
        }
        let ke = |v: &[S; NQ]| -> f64 {
            (0..NQ)
                .map(|i| {
                    (0..NQ)
                        .map(|j| 0.5 * re(free.mass[i][j]) * re(v[i]) * re(v[j]))
                        .sum::<f64>()
                })
                .sum()
        };
        Ok((plus, ke(&qd) - ke(&plus)))
    }

    /// One step from section state `u` with physical leg `stance` in stance.
    pub fn step(
        &self,
        stance: usize,
        u: &Section<S>,
        ode: &ode::Settings,
        max_time: f64,
        observer: Option<&mut SegmentObserver<'_, S, Phase, NX>>,
    ) -> Result<KneedStep<S>, Failure> {
        let mut stepping = Stepping {
            walker: self,
            frame: self.body.step_frame(stance),
            weight: self.body.walker_mass() * self.body.gravity,
            start_contact: u[0] * self.body.foot_radius,
            knee_loss: 0.0,
        };
        let x = self.section_state(stance, u)?;
        let mut mode = self.initial_mode();
        let log = kneed_common::at_heel_strike(&stepping, &mut mode, &x)?;
        let start = Start {
            mode,
            t: S::from(0.0),
            x,
            log,
        };
        let (mut step, events) = run(&mut stepping, start, max_time, ode, MAX_EVENTS, observer)?;
        step.events = events;
        Ok(step)
    }
}

/// Most events in one step.
const MAX_EVENTS: usize = 64;

/// A guard of the round-foot kneed walker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Guard {
    /// Timers, knee strike, stop left (each inactive, at +1, outside its knee state).
    Controller(ControllerGuard),
    /// The swing arc centre passes the stance arc centre (once per step).
    Passing,
    /// The swing foot's lowest point reaches the ground: heel strike, or a scuff before
    /// passing.
    Ground,
    /// The stance foot's normal force falls to zero.
    LiftOff,
    /// The hip falls below half the leg length.
    Fall,
    /// The swing foot's lowest point stops descending (a local minimum of its height): a ground
    /// contact whose two crossings fall inside one integrator step would escape
    /// [`Guard::Ground`], so the height is checked at every such minimum.
    Dip,
}

/// Every phase has the same guards, in this order (the integrator's event indices).
const GUARDS: [Guard; 10] = [
    Guard::Controller(ControllerGuard::Timer(Timer::Pull)),
    Guard::Controller(ControllerGuard::Timer(Timer::SolenoidOff)),
    Guard::Controller(ControllerGuard::Timer(Timer::MotorStart)),
    Guard::Controller(ControllerGuard::KneeStrike),
    Guard::Controller(ControllerGuard::StopLeft),
    Guard::Passing,
    Guard::Ground,
    Guard::LiftOff,
    Guard::Fall,
    Guard::Dip,
];

/// The ODE system of one mode.
struct System<'a, S> {
    walker: &'a KneedWalker<S>,
    frame: StepFrame<'a>,
    mode: Mode,
    weight: f64,
    /// The last state whose dynamics were computed, with them: the events at a step's end see
    /// the state of the integrator's last stage (hit only for plain numbers, see
    /// [`provably_identical`]).
    /// Boxed and kept for plain numbers only: dual-number dynamics are large, and no cache
    /// hit is possible for them.
    last: Option<Box<([S; NX], Dynamics<S>)>>,
}

impl<S: Real> System<'_, S> {
    fn dynamics(&mut self, y: &[S; NX]) -> Result<Dynamics<S>, SolveError> {
        if let Some(cached) = &self.last {
            if provably_identical(&cached.0, y) {
                return Ok(cached.1);
            }
        }
        let d = self.walker.dynamics(&self.frame, y, &self.mode)?;
        if S::NDERIV == 0 {
            match self.last.as_mut() {
                Some(cached) => **cached = (*y, d),
                None => self.last = Some(Box::new((*y, d))),
            }
        }
        Ok(d)
    }
}

impl<S: Real> OdeSystem<S, NX> for System<'_, S> {
    type Error = SolveError;

    fn rhs(&mut self, _t: S, y: &[S; NX]) -> Result<[S; NX], SolveError> {
        let d = self.dynamics(y)?;
        let mut out = [S::from(0.0); NX];
        out[..NQ].copy_from_slice(&y[NQ..2 * NQ]);
        out[NQ..2 * NQ].copy_from_slice(&d.qddot);
        out[PSI] = d.psi_rate;
        out[CLOCK] = S::from(1.0);
        out[W_SIGNED..=W_ABS].copy_from_slice(&work_rates(d.power));
        Ok(out)
    }

    fn event_count(&self) -> usize {
        GUARDS.len()
    }

    fn events(&mut self, _t: S, y: &[S; NX], out: &mut [S]) -> Result<(), SolveError> {
        let one = S::from(1.0);
        let ctl = self.mode.ctl;
        let timers = ctl.timer_guards(y[CLOCK], &self.walker.knees, self.walker.hip.as_ref());
        let d = self.dynamics(y)?;
        let arc1 = d.pts.pos[Point::ArcCentre(0).index()];
        let arc2 = d.pts.pos[Point::ArcCentre(1).index()];
        let l = self.frame.leg(0).length();
        for (o, guard) in out.iter_mut().zip(GUARDS) {
            *o = match guard {
                Guard::Controller(ControllerGuard::KneeStrike) if ctl.knee != SwingKnee::Free => {
                    one
                }
                Guard::Controller(ControllerGuard::StopLeft) if ctl.knee != SwingKnee::AtStop => {
                    one
                }
                Guard::Controller(g) => g.value(&timers, y, d.forces[3]),
                Guard::Passing if self.mode.passed => one,
                Guard::Passing => arc2[0] - arc1[0],
                Guard::Ground => arc2[1] - self.walker.body.foot_radius,
                Guard::LiftOff => d.forces[1] / self.weight,
                Guard::Fall => y[N_H] - (self.walker.body.foot_radius + 0.5 * l),
                Guard::Dip => d.pts.vel[Point::ArcCentre(1).index()][1],
            };
        }
        Ok(())
    }

    fn direction(&self, index: usize) -> Direction {
        match GUARDS[index] {
            Guard::Controller(g) => g.direction(),
            Guard::Passing | Guard::Dip => Direction::Rising,
            Guard::Ground | Guard::LiftOff | Guard::Fall => Direction::Falling,
        }
    }
}

/// One step of a round-foot kneed walker in the frame of its stance leg, for [`run`].
struct Stepping<'a, S> {
    walker: &'a KneedWalker<S>,
    frame: StepFrame<'a>,
    /// Walker weight \[N\] (normalizes the lift-off guard).
    weight: f64,
    /// Position of the stance foot's contact point along the slope at the start \[m\].
    start_contact: S,
    /// Kinetic energy lost in knee strikes so far \[J\].
    knee_loss: f64,
}

impl<S: Real> Stepping<'_, S> {
    /// Heel-strike impact at time `t` and state `y`, checks and relabelling.
    fn finish(&self, y: [S; NX], t: S) -> Result<KneedStep<S>, Failure> {
        let frame = &self.frame;
        let tr = re(t);
        let (plus, loss) = self.walker.impact(frame, &y, 1, "heel strike", tr)?;
        let q: [S; NQ] = split(&y).0;
        let pts = point_states(frame, &q, &plus);
        let trailing = re(pts.vel[Point::Rolling(0).index()][1]);
        if trailing < -1e-9 {
            return Err(Failure::DoubleSupport {
                t: tr,
                velocity: trailing,
            });
        }
        let new_contact = pts.pos[Point::ArcCentre(1).index()][0];
        let next = [q[shank(1)], plus[shank(1)], plus[shank(0)], -y[PSI]];
        Ok(KneedStep {
            next,
            period: t,
            length: new_contact - self.start_contact,
            motor_work: [y[W_SIGNED], y[W_POSITIVE], y[W_ABS]],
            impact_losses: [self.knee_loss, loss],
            events: Vec::new(),
            pre_strike: y,
        })
    }
}

impl<S: Real> Phases<S, NX> for Stepping<'_, S> {
    type Mode = Mode;
    type Guard = Guard;
    type View = Phase;
    type Done = KneedStep<S>;
    type Phase<'p>
        = System<'p, S>
    where
        Self: 'p;

    fn phase(&self, mode: &Mode, _x: &[S; NX]) -> System<'_, S> {
        System {
            walker: self.walker,
            frame: self.frame,
            mode: *mode,
            weight: self.weight,
            last: None,
        }
    }

    fn guard(_phase: &System<'_, S>, index: usize) -> Guard {
        GUARDS[index]
    }

    fn view(mode: &Mode) -> Phase {
        Phase {
            knee: mode.ctl.knee,
            motor: mode.ctl.motor,
        }
    }

    fn handle(
        &mut self,
        guard: Guard,
        mode: &mut Mode,
        t: S,
        x: &mut [S; NX],
        log: &mut Vec<EventRecord>,
    ) -> Result<Next<KneedStep<S>>, Failure> {
        let tr = re(t);
        match guard {
            Guard::Controller(g) => kneed_common::arm(self, g, mode, tr, x, log)?,
            Guard::Passing => {
                mode.passed = true;
                log.push(EventRecord::at(tr, EventKind::Passing));
            }
            Guard::Ground if !mode.passed => {
                if !self.walker.allow_scuffing {
                    return Err(Failure::Scuff {
                        t: tr,
                        ahead: false,
                    });
                }
                log.push(EventRecord::at(tr, EventKind::ScuffPermitted));
            }
            Guard::Ground => {
                check_heel_strike(&mode.ctl, tr)?;
                log.push(EventRecord::at(tr, EventKind::HeelStrike));
                return self.finish(*x, t).map(Next::Finished);
            }
            Guard::Dip => {
                let (q, qd) = split(x);
                let frame_pts = point_states(&self.frame, &q, &qd);
                let clearance = re(frame_pts.pos[Point::ArcCentre(1).index()][1])
                    - self.walker.body.foot_radius;
                if clearance < 0.0 && !self.walker.allow_scuffing {
                    return Err(Failure::Scuff {
                        t: tr,
                        ahead: mode.passed,
                    });
                }
            }
            Guard::LiftOff => return Err(Failure::LiftOff { t: tr }),
            Guard::Fall => return Err(Failure::HipFall { t: tr }),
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
        &self.walker.knees
    }

    fn hip(&self) -> Option<&HipActuation<S>> {
        self.walker.hip.as_ref()
    }

    fn stop_torque(&self, mode: &Mode, x: &[S; NX]) -> Result<S, Failure> {
        let d = self
            .walker
            .dynamics(&self.frame, x, mode)
            .map_err(Failure::numerics)?;
        Ok(d.forces[3])
    }

    fn knee_impact(&mut self, _mode: &mut Mode, t: f64, x: &mut [S; NX]) -> Result<(), Failure> {
        let (plus, loss) = self.walker.impact(&self.frame, x, 0, "knee strike", t)?;
        x[NQ..2 * NQ].copy_from_slice(&plus);
        self.knee_loss += loss;
        Ok(())
    }
}

impl KneedWalker<f64> {
    /// The same walker on scalar `T` (parameters as constants).
    pub fn lift<T: Real>(&self) -> KneedWalker<T> {
        let c = |x: f64| T::from(x);
        KneedWalker {
            body: self.body.clone(),
            hip: self.hip.map(|h| HipActuation {
                stiffness: c(h.stiffness),
                amplitude: c(h.amplitude),
                damping: c(h.damping),
                time_constant: h.time_constant,
                power_limit: h.power_limit,
                motor_delay: c(h.motor_delay),
            }),
            knees: match self.knees {
                KneeControl::Locked => KneeControl::Locked,
                KneeControl::Latched {
                    release_delay,
                    solenoid_time,
                } => KneeControl::Latched {
                    release_delay: c(release_delay),
                    solenoid_time: c(solenoid_time),
                },
            },
            allow_scuffing: self.allow_scuffing,
        }
    }
}

/// The Poincaré return map of a kneed walker: one step when the legs are equal, otherwise one
/// stride (physical leg 0 in stance, then leg 1), so that a fixed point is a periodic gait.
/// Implemented on 3 section states `(θ1, θ̇1, θ̇2)` (no hip servo) and on 4 (with `ψ`).
#[derive(Clone, Debug)]
pub struct KneedMap<'a> {
    /// The walker.
    pub walker: &'a KneedWalker<f64>,
    /// Integrator settings.
    pub ode: ode::Settings,
    /// Longest step \[s\].
    pub max_time: f64,
}

impl KneedMap<'_> {
    /// Steps of one return (one or two), from section state `u` with physical leg 0 in stance.
    pub fn steps<S: Real>(&self, u: &Section<S>) -> Result<Vec<KneedStep<S>>, Failure> {
        let walker = self.walker.lift::<S>();
        let first = walker.step(0, u, &self.ode, self.max_time, None)?;
        if walker.body.symmetric() {
            return Ok(vec![first]);
        }
        let second = walker.step(1, &first.next, &self.ode, self.max_time, None)?;
        Ok(vec![first, second])
    }

    fn next<S: Real>(&self, u: Section<S>) -> Result<Section<S>, Failure> {
        let steps = self.steps(&u)?;
        Ok(steps[steps.len() - 1].next)
    }
}

impl ReturnMap<3> for KneedMap<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 3]) -> Result<[S; 3], Failure> {
        let n = self.next([u[0], u[1], u[2], S::from(0.0)])?;
        Ok([n[0], n[1], n[2]])
    }
}

impl ReturnMap<4> for KneedMap<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 4]) -> Result<[S; 4], Failure> {
        self.next(u)
    }
}
