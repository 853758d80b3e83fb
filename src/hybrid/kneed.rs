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
use super::controller::{Controller, TIMER_MOTOR, TIMER_PULL, TIMER_SOLENOID};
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

/// Why a step failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepFailure {
    /// The hip fell below half the leg length.
    #[error("fall at t = {t:.3} s: hip below half the leg length")]
    Fall {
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
    /// No consistent contact set (flat feet).
    #[error("contact failure at t = {t:.3} s in {posture}: {message}")]
    Contact {
        /// Time since heel strike \[s\].
        t: f64,
        /// Posture (Table 3.1 name, step frame).
        posture: String,
        /// Details.
        message: String,
    },
    /// No heel strike within the longest step.
    #[error("no heel strike within {t:.2} s")]
    NoStrike {
        /// Time reached \[s\].
        t: f64,
    },
    /// The section state is not reachable (stance angle beyond what the swing leg can meet).
    #[error("section state not reachable: {0}")]
    Section(String),
    /// Singular constrained dynamics or integrator failure.
    #[error("{0}")]
    Numerics(String),
}

/// Independent states at the section: `(θ1, θ̇1, θ̇2, ψ)` [rad, rad/s, rad/s, rad]; `ψ` is 0
/// and ignored without a hip servo.
pub type Section<S> = [S; 4];

/// What happened at one event of a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Time since heel strike \[s\].
    pub t: f64,
    /// What it was (`latch released`, `knee strike`, `solenoid off`, `motor start`, `stop left`,
    /// `swing foot passes`, `scuff (permitted)`, `heel strike`).
    pub kind: &'static str,
}

impl Event {
    pub(crate) fn at(t: f64, kind: &'static str) -> Self {
        Event { t, kind }
    }

    /// The events as `(t [s], what)` pairs, for reports.
    pub fn log(events: &[Event]) -> Vec<(f64, String)> {
        events.iter().map(|e| (e.t, e.kind.to_string())).collect()
    }

    /// Time of the first event of kind `kind` \[s\].
    pub fn first(events: &[Event], kind: &str) -> Option<f64> {
        events.iter().find(|e| e.kind == kind).map(|e| e.t)
    }
}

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
    pub events: Vec<Event>,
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

/// Callback receiving every accepted integrator segment of a step with its phase.
pub type StepObserver<'a, S> = dyn FnMut(Phase, &ode::Segment<S, NX>) + 'a;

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

fn knee_row<S: Real>(leg: usize) -> [S; NQ] {
    let mut a = [S::from(0.0); NQ];
    a[shank(leg)] = S::from(1.0);
    a[thigh(leg)] = S::from(-1.0);
    a
}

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
        let q: [S; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [S; NQ] = std::array::from_fn(|i| y[NQ + i]);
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
        let q: [S; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [S; NQ] = std::array::from_fn(|i| y[NQ + i]);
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
    pub fn section_state(&self, stance: usize, u: &Section<S>) -> Result<[S; NX], StepFailure> {
        let frame = self.body.step_frame(stance);
        let (l1, l2) = (frame.leg(0).length(), frame.leg(1).length());
        let r = self.body.foot_radius;
        let (th1, w1, w2) = (u[0], u[1], u[2]);
        let c = th1.cos() * (l1 / l2);
        if re(c).abs() >= 1.0 || !re(c).is_finite() || re(th1) >= 0.0 {
            return Err(StepFailure::Section(format!(
                "stance angle θ1 = {:.4} rad must be negative (the landed foot ahead) and the trailing foot must reach the ground",
                re(th1)
            )));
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

    /// The solenoid pulls the swing knee's latch bolt: the knee is free if, held at its stop,
    /// it would flex (stop torque ≤ 0).
    fn pull_latch(
        &self,
        frame: &StepFrame<'_>,
        y: &[S; NX],
        mode: &mut Mode,
    ) -> Result<(), StepFailure> {
        let held = Mode {
            ctl: Controller {
                knee: SwingKnee::AtStop,
                ..mode.ctl
            },
            ..*mode
        };
        let d = self
            .dynamics(frame, y, &held)
            .map_err(|e| StepFailure::Numerics(e.to_string()))?;
        mode.ctl.pull(&self.knees, re(d.forces[3]) > 0.0);
        Ok(())
    }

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
    ) -> Result<([S; NQ], f64), StepFailure> {
        let q: [S; NQ] = std::array::from_fn(|i| y[i]);
        let qd: [S; NQ] = std::array::from_fn(|i| y[NQ + i]);
        let (pts, free) = self.free(frame, &q, &[S::from(0.0); NQ]);
        let f: [S; NQ] = std::array::from_fn(|i| {
            (0..NQ).fold(S::from(0.0), |acc, j| acc + free.mass[i][j] * qd[j])
        });
        let mut r = rows(&pts, foot, false, true);
        r.rows.push(knee_row(1), S::from(0.0));
        let (plus, lambda) = solve_saddle(&free.mass, &f, &r.rows)
            .map_err(|e| StepFailure::Numerics(e.to_string()))?;
        let weight = self.body.walker_mass() * self.body.gravity;
        if re(lambda[ROW_NORMAL]) < -FORCE_TOL * weight {
            return Err(StepFailure::PullingImpulse {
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
        observer: Option<&mut StepObserver<'_, S>>,
    ) -> Result<KneedStep<S>, StepFailure> {
        let frame = self.body.step_frame(stance);
        let mut y = self.section_state(stance, u)?;
        let start_contact = u[0] * self.body.foot_radius;
        let mut mode = self.initial_mode();
        let mut t = S::from(0.0);
        let mut events = Vec::new();
        let mut losses = [0.0; 2];
        let weight = self.body.walker_mass() * self.body.gravity;
        let mut observer = observer;
        let mut h_init = ode.h_init;
        let (pull, motor) = mode.ctl.due_at_start(&self.knees, self.hip.as_ref());
        if pull {
            self.pull_latch(&frame, &y, &mut mode)?;
            events.push(Event::at(0.0, "latch released"));
        }
        if motor {
            mode.ctl.motor = true;
            events.push(Event::at(0.0, "motor start"));
        }
        for _ in 0..64 {
            let mut sys = System {
                walker: self,
                frame,
                mode,
                weight,
                last: None,
            };
            let settings = ode::Settings { h_init, ..*ode };
            let phase = Phase {
                knee: mode.ctl.knee,
                motor: mode.ctl.motor,
            };
            let out = match observer.as_deref_mut() {
                Some(obs) => {
                    let mut each = |seg: &ode::Segment<S, NX>| obs(phase, seg);
                    ode::integrate(&mut sys, t, y, max_time, &settings, Some(&mut each))
                }
                None => ode::integrate(&mut sys, t, y, max_time, &settings, None),
            }
            .map_err(|e| StepFailure::Numerics(e.to_string()))?;
            h_init = out.next_h_init().or(ode.h_init);
            t = out.t;
            y = out.y;
            let tr = re(t);
            let index = match out.stop {
                ode::Stop::EndTime => return Err(StepFailure::NoStrike { t: tr }),
                ode::Stop::Event { index } => index,
            };
            match index {
                EV_PULL => {
                    self.pull_latch(&frame, &y, &mut mode)?;
                    events.push(Event::at(tr, "latch released"));
                }
                EV_SOLENOID => {
                    mode.ctl.solenoid_off();
                    events.push(Event::at(tr, "solenoid off"));
                }
                EV_MOTOR => {
                    mode.ctl.motor = true;
                    events.push(Event::at(tr, "motor start"));
                }
                EV_KNEE => {
                    let (plus, loss) = self.impact(&frame, &y, 0, "knee strike", tr)?;
                    y[NQ..2 * NQ].copy_from_slice(&plus);
                    losses[0] += loss;
                    mode.ctl.knee_strike();
                    events.push(Event::at(tr, "knee strike"));
                }
                EV_STOP => {
                    mode.ctl.knee = SwingKnee::Free;
                    events.push(Event::at(tr, "stop left"));
                }
                EV_PASS => {
                    mode.passed = true;
                    events.push(Event::at(tr, "swing foot passes"));
                }
                EV_GROUND if !mode.passed => {
                    if !self.allow_scuffing {
                        return Err(StepFailure::Scuff {
                            t: tr,
                            ahead: false,
                        });
                    }
                    events.push(Event::at(tr, "scuff (permitted)"));
                }
                EV_GROUND => {
                    mode.ctl.check_heel_strike(tr)?;
                    events.push(Event::at(tr, "heel strike"));
                    return self.finish(&frame, y, t, start_contact, losses, events);
                }
                EV_DIP => {
                    let frame_pts = point_states(
                        &frame,
                        &std::array::from_fn(|i| y[i]),
                        &std::array::from_fn(|i| y[NQ + i]),
                    );
                    let clearance =
                        re(frame_pts.pos[Point::ArcCentre(1).index()][1]) - self.body.foot_radius;
                    if clearance < 0.0 && !self.allow_scuffing {
                        return Err(StepFailure::Scuff {
                            t: tr,
                            ahead: mode.passed,
                        });
                    }
                }
                EV_LIFT => return Err(StepFailure::LiftOff { t: tr }),
                _ => return Err(StepFailure::Fall { t: tr }),
            }
        }
        Err(StepFailure::Numerics(
            "more than 64 events in one step".into(),
        ))
    }

    /// Heel-strike impact, checks and relabelling.
    fn finish(
        &self,
        frame: &StepFrame<'_>,
        y: [S; NX],
        t: S,
        start_contact: S,
        mut losses: [f64; 2],
        events: Vec<Event>,
    ) -> Result<KneedStep<S>, StepFailure> {
        let tr = re(t);
        let (plus, loss) = self.impact(frame, &y, 1, "heel strike", tr)?;
        let q: [S; NQ] = std::array::from_fn(|i| y[i]);
        let pts = point_states(frame, &q, &plus);
        let trailing = re(pts.vel[Point::Rolling(0).index()][1]);
        if trailing < -1e-9 {
            return Err(StepFailure::DoubleSupport {
                t: tr,
                velocity: trailing,
            });
        }
        losses[1] = loss;
        let new_contact = pts.pos[Point::ArcCentre(1).index()][0];
        let next = [q[shank(1)], plus[shank(1)], plus[shank(0)], -y[PSI]];
        Ok(KneedStep {
            next,
            period: t,
            length: new_contact - start_contact,
            motor_work: [y[W_SIGNED], y[W_POSITIVE], y[W_ABS]],
            impact_losses: losses,
            events,
            pre_strike: y,
        })
    }
}

const EV_PULL: usize = 0;
const EV_SOLENOID: usize = 1;
const EV_MOTOR: usize = 2;
const EV_KNEE: usize = 3;
const EV_STOP: usize = 4;
const EV_PASS: usize = 5;
const EV_GROUND: usize = 6;
const EV_LIFT: usize = 7;
const EV_FALL: usize = 8;
/// The swing foot's lowest point stops descending (a local minimum of its height): a ground
/// contact whose two crossings fall inside one integrator step would escape `EV_GROUND`, so the
/// height is checked at every such minimum.
const EV_DIP: usize = 9;
const N_EVENTS: usize = 10;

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
        N_EVENTS
    }

    fn events(&mut self, _t: S, y: &[S; NX], out: &mut [S]) -> Result<(), SolveError> {
        let one = S::from(1.0);
        let timers =
            self.mode
                .ctl
                .timer_guards(y[CLOCK], &self.walker.knees, self.walker.hip.as_ref());
        out[EV_PULL] = timers[TIMER_PULL];
        out[EV_SOLENOID] = timers[TIMER_SOLENOID];
        out[EV_MOTOR] = timers[TIMER_MOTOR];
        out[EV_KNEE] = if self.mode.ctl.knee == SwingKnee::Free {
            y[shank(1)] - y[thigh(1)]
        } else {
            one
        };
        let d = self.dynamics(y)?;
        out[EV_STOP] = if self.mode.ctl.knee == SwingKnee::AtStop {
            d.forces[3]
        } else {
            one
        };
        let arc1 = d.pts.pos[Point::ArcCentre(0).index()];
        let arc2 = d.pts.pos[Point::ArcCentre(1).index()];
        out[EV_PASS] = if self.mode.passed {
            one
        } else {
            arc2[0] - arc1[0]
        };
        out[EV_GROUND] = arc2[1] - self.walker.body.foot_radius;
        out[EV_LIFT] = d.forces[1] / self.weight;
        let l = self.frame.leg(0).length();
        out[EV_FALL] = y[N_H] - (self.walker.body.foot_radius + 0.5 * l);
        out[EV_DIP] = d.pts.vel[Point::ArcCentre(1).index()][1];
        Ok(())
    }

    fn direction(&self, index: usize) -> Direction {
        match index {
            EV_PULL | EV_SOLENOID | EV_MOTOR | EV_PASS | EV_DIP => Direction::Rising,
            _ => Direction::Falling,
        }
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
    pub fn steps<S: Real>(&self, u: &Section<S>) -> Result<Vec<KneedStep<S>>, StepFailure> {
        let walker = self.walker.lift::<S>();
        let first = walker.step(0, u, &self.ode, self.max_time, None)?;
        if walker.body.symmetric() {
            return Ok(vec![first]);
        }
        let second = walker.step(1, &first.next, &self.ode, self.max_time, None)?;
        Ok(vec![first, second])
    }

    fn next<S: Real>(&self, u: Section<S>) -> Result<Section<S>, StepFailure> {
        let steps = self.steps(&u)?;
        Ok(steps[steps.len() - 1].next)
    }
}

impl ReturnMap<3> for KneedMap<'_> {
    type Failure = StepFailure;
    fn apply<S: Real>(&self, u: [S; 3]) -> Result<[S; 3], StepFailure> {
        let n = self.next([u[0], u[1], u[2], S::from(0.0)])?;
        Ok([n[0], n[1], n[2]])
    }
}

impl ReturnMap<4> for KneedMap<'_> {
    type Failure = StepFailure;
    fn apply<S: Real>(&self, u: [S; 4]) -> Result<[S; 4], StepFailure> {
        self.next(u)
    }
}
