//! The step (stride) map of the flat-foot walker and its Poincaré section (Section 3.4.1).
//!
//! The section is right after foot-strike: foot 1 flat and at rest, foot 2 on its toe (the
//! thesis's `DSP:L1F:L2HO`; the contact forces may release foot 1's heel or toe at once, and the
//! step then starts in that posture). Its independent states are `u = (θ1, θ2, θ̇1)`; the rest follow from the five
//! contact constraints (Eq. 3.21): `θf1 = 0`, `y_h = l cos θ1 + h_a` (flat foot 1), `θf2` from toe
//! 2 on the ground (`l_f sin θf2 − h_a cos θf2 = l cos θ2 − y_h`, the root with |θf2| < π/2), and
//! the velocities from `A(q) q̇ = 0` given θ̇1. The hip starts above the origin (`x_h = 0`).
//! One step runs to the next foot-strike of leg 2; the legs are then relabelled so that the
//! landing leg becomes leg 1.

use super::contact::{ContactPoint, ContactSet, FootStatus, PostureName};
use super::dynamics::{consistent_contacts, point_index};
use super::engine::{EventRecord, Failure, SegmentObserver};
use super::simulate::{initial_mode, run_step, HybridState, Mode, SimSettings, Walker, NX, WORK};
use super::ReturnMap;
use crate::mechanics::{point_states, Kinematics, Square};
use crate::models::flat_foot::{Geometry, Leg, NQ, THETA, THETA_F, X_H, Y_H};
use stride_solvers::{ode, re, Real};

/// Contact set at the section: heel 1, toe 1, toe 2.
pub fn section_contacts() -> ContactSet {
    ContactSet::default()
        .with(ContactPoint::heel(Leg::One))
        .with(ContactPoint::toe(Leg::One))
        .with(ContactPoint::toe(Leg::Two))
}

/// Full configuration and velocity at the section from the independent states `u`.
pub fn section_state<S: Real>(geo: &Geometry, u: &[S; 3]) -> Result<([S; NQ], [S; NQ]), Failure> {
    let fail = |message: String| Failure::Contact {
        t: 0.0,
        posture: "DSP:L1F:L2HO".into(),
        message,
    };
    let zero = S::from(0.0);
    let (t1, t2, w1) = (u[0], u[1], u[2]);
    let yh = t1.cos() * geo.leg_length + geo.ankle_height;
    let rhs = t2.cos() * geo.leg_length - yh;
    let radius = geo.ankle_to_toe.hypot(geo.ankle_height);
    let ratio = rhs / radius;
    if re(ratio).abs() >= 1.0 || re(ratio).is_nan() {
        return Err(fail(format!(
            "toe 2 cannot reach the ground with θ1 = {:.4}, θ2 = {:.4}",
            re(t1),
            re(t2)
        )));
    }
    let tf2 = ratio.asin() + geo.ankle_height.atan2(geo.ankle_to_toe);
    let mut q = [zero; NQ];
    q[X_H] = zero;
    q[Y_H] = yh;
    q[THETA] = t1;
    q[THETA + 1] = t2;
    q[THETA_F] = zero;
    q[THETA_F + 1] = tf2;
    // Velocity constraints: heel1 x, y; toe1 y; toe2 x, y. Unknowns: all of q̇ except θ̇1.
    let pts = point_states(geo, &q, &[zero; NQ]);
    let rows = [
        (ContactPoint::heel(Leg::One), 0),
        (ContactPoint::heel(Leg::One), 1),
        (ContactPoint::toe(Leg::One), 1),
        (ContactPoint::toe(Leg::Two), 0),
        (ContactPoint::toe(Leg::Two), 1),
    ];
    let unknowns = [X_H, Y_H, THETA + 1, THETA_F, THETA_F + 1];
    let mut a = Square::<S, 5>::zeros(5);
    let mut b = [zero; 5];
    for (r, (p, axis)) in rows.iter().enumerate() {
        let jac = &pts.jac[point_index(*p)][*axis];
        for (c, &k) in unknowns.iter().enumerate() {
            a.a[r][c] = jac[k];
        }
        b[r] = -jac[THETA] * w1;
    }
    a.lu_solve(&mut b).map_err(|e| fail(e.to_string()))?;
    let mut qd = [zero; NQ];
    qd[THETA] = w1;
    for (c, &k) in unknowns.iter().enumerate() {
        qd[k] = b[c];
    }
    Ok((q, qd))
}

/// One step from the section, with what the metrics need.
#[derive(Clone, Debug)]
pub struct Step<S> {
    /// Independent states at the next section, legs relabelled.
    pub u_next: [S; 3],
    /// Step period \[s\].
    pub period: S,
    /// Active work of the hip actuator over the step \[J\] (Eq. 3.20).
    pub work: S,
    /// Forward advance per step \[m\]: heel of the landing foot minus heel of the stance foot.
    pub advance: S,
    /// Section state at the start (q, q̇).
    pub start: ([S; NQ], [S; NQ]),
    /// State right after the final foot-strike, before relabelling.
    pub end: HybridState<S>,
    /// Event log.
    pub events: Vec<EventRecord>,
    /// Posture sequence of the step (postures and impacts, step-frame names).
    pub postures: Vec<PostureName>,
}

/// Postures and impacts in order, from the start posture and the event log; `stance` is the
/// step frame's leg 1.
pub fn posture_sequence(
    start: ContactSet,
    stance: Leg,
    events: &[EventRecord],
) -> Vec<PostureName> {
    let mut seq = vec![start.posture_name(stance)];
    for e in events {
        if let Some(imp) = &e.impact {
            seq.push(imp.clone());
        }
        if let Some(posture) = e.posture.as_ref().filter(|&p| seq.last() != Some(p)) {
            seq.push(posture.clone());
        }
    }
    seq
}

/// Whether single-support heel-off (`SSP:L1HO:L2S` or its mirror `SSP:L1S:L2HO`) occurs.
pub fn has_heel_off(postures: &[PostureName]) -> bool {
    postures
        .iter()
        .any(|p| p.0 == "SSP:L1HO:L2S" || p.0 == "SSP:L1S:L2HO")
}

/// Simulates one step from the section state `u`.
pub fn step<S: Real>(
    walker: &Walker<S>,
    u: &[S; 3],
    settings: &SimSettings,
    observer: Option<&mut SegmentObserver<'_, S, Mode, NX>>,
) -> Result<Step<S>, Failure> {
    let geo = &walker.geometry;
    let (q, qd) = section_state(geo, u)?;
    let contacts = section_contacts();
    let (set, _) = consistent_contacts(
        geo,
        &walker.actuation,
        &q,
        &qd,
        contacts,
        initial_mode(geo, contacts, &q, &qd).branches,
    )
    .map_err(|e| Failure::Contact {
        t: 0.0,
        posture: "DSP:L1F:L2HO".into(),
        message: e.to_string(),
    })?;
    // The section is "right after foot strike": foot 1 flat and at rest on the ground, foot 2 on
    // its toe. The contact forces then decide the posture the step starts in: DSP:L1F:L2HO in
    // the thesis's gaits, or a subset (e.g. DSP:L1TD:L2HO when the rear ankle's torque tips the
    // new stance foot onto its heel). The rear toe must stay on the ground, since θf2 is
    // reconstructed from it.
    if !set.contains(ContactPoint::toe(Leg::Two)) || !set.touches(Leg::One) {
        return Err(Failure::Contact {
            t: 0.0,
            posture: "DSP:L1F:L2HO".into(),
            message: format!(
                "the section state is not consistent: right after foot strike the contact forces release it to {}",
                set.posture_name(Leg::One)
            ),
        });
    }
    let mut x = [S::from(0.0); NX];
    x[..NQ].copy_from_slice(&q);
    x[NQ..2 * NQ].copy_from_slice(&qd);
    let start = HybridState {
        t: S::from(0.0),
        x,
        mode: initial_mode(geo, set, &q, &qd),
    };
    let run = run_step(walker, start, Leg::One, settings, observer)?;
    let end = run.end;
    let postures = posture_sequence(set, Leg::One, &run.events);
    if end.mode.contacts.foot(Leg::One) != FootStatus::HeelOff {
        return Err(Failure::Contact {
            t: re(end.t),
            posture: end.mode.contacts.posture_name(Leg::One).0,
            message: format!(
                "step ended in {}: the rear foot is not on its toe at foot strike, so the section (θ1, θ2, θ̇1) is not reached",
                end.mode.contacts.posture_name(Leg::One)
            ),
        });
    }
    let qe = end.q();
    let qde = end.qdot();
    let heel = |q: &[S; NQ], leg: Leg| geo.points(q)[point_index(ContactPoint::heel(leg))][0];
    let advance = heel(&qe, Leg::Two) - heel(&q, Leg::One);
    Ok(Step {
        u_next: [qe[THETA + 1], qe[THETA], qde[THETA + 1]],
        period: end.t,
        work: end.x[WORK],
        advance,
        start: (q, qd),
        end,
        events: run.events,
        postures,
    })
}

/// The step map as a [`ReturnMap`] on `(θ1, θ2, θ̇1)`.
pub struct FlatFootMap<'a> {
    /// Walker (f64 actuation).
    pub walker: &'a Walker<f64>,
    /// Simulation settings.
    pub settings: &'a SimSettings,
}

impl ReturnMap<3> for FlatFootMap<'_> {
    type Failure = Failure;

    fn apply<S: Real>(&self, u: [S; 3]) -> Result<[S; 3], Failure> {
        let w = Walker {
            geometry: self.walker.geometry.clone(),
            actuation: self.walker.actuation.lift(),
            fall_angle: self.walker.fall_angle,
        };
        step(&w, &u, self.settings, None).map(|s| s.u_next)
    }
}

/// One step of a multi-step walk, in physical leg numbering.
#[derive(Clone, Debug)]
pub struct WalkStep {
    /// The step frame's leg 1 (stance at the step's start).
    pub stance: Leg,
    /// Postures and impacts of the step (step-frame names).
    pub postures: Vec<PostureName>,
    /// Event log.
    pub events: Vec<EventRecord>,
}

/// Result of [`walk`]: the completed steps and, if the walk ended early, why.
#[derive(Clone, Debug)]
pub struct Walk {
    /// Completed steps in order.
    pub steps: Vec<WalkStep>,
    /// The failure that ended the walk, if any (completed steps are kept).
    pub failure: Option<Failure>,
}

/// Observer of a walk: `(segment, mode, stance leg of the current step)`.
pub type WalkObserver<'o> = &'o mut dyn FnMut(&ode::Segment<f64, NX>, &Mode, Leg);

/// Walks up to `steps` steps from the section state `u` without relabelling legs, so that
/// trajectories stay in physical coordinates; stops at the first failure.
pub fn walk(
    walker: &Walker<f64>,
    u: &[f64; 3],
    steps: usize,
    settings: &SimSettings,
    mut observer: Option<WalkObserver<'_>>,
) -> Walk {
    let mut out = Walk {
        steps: Vec::new(),
        failure: None,
    };
    let geo = &walker.geometry;
    let (q, qd) = match section_state(geo, u) {
        Ok(s) => s,
        Err(e) => {
            out.failure = Some(e);
            return out;
        }
    };
    let mut x = [0.0; NX];
    x[..NQ].copy_from_slice(&q);
    x[NQ..2 * NQ].copy_from_slice(&qd);
    let contacts = section_contacts();
    let mut state = HybridState {
        t: 0.0,
        x,
        mode: initial_mode(geo, contacts, &q, &qd),
    };
    let mut stance = Leg::One;
    for _ in 0..steps {
        let start = state.mode.contacts;
        let result = match observer.as_mut() {
            Some(o) => {
                let mut obs = |seg: &ode::Segment<f64, NX>, m: &Mode| o(seg, m, stance);
                run_step(walker, state, stance, settings, Some(&mut obs))
            }
            None => run_step(walker, state, stance, settings, None),
        };
        match result {
            Ok(run) => {
                out.steps.push(WalkStep {
                    stance,
                    postures: posture_sequence(start, stance, &run.events),
                    events: run.events,
                });
                state = run.end;
                stance = stance.other();
            }
            Err(e) => {
                out.failure = Some(e);
                break;
            }
        }
    }
    out
}

/// How close single support comes to lifting the stance heel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeelMargin {
    /// Smallest normal force at the stance heel during `SSP:L1F:L2S`, divided by the total
    /// weight (0 at single-support heel-off).
    pub min_force_ratio: f64,
    /// Stance-leg angle θ1 \[rad\] where it occurs.
    pub theta1: f64,
    /// Stance ankle spring torque `K (θ1 − θf1)` [N·m] there.
    pub ankle_torque: f64,
    /// Sample instants (of the 41 per segment and the golden-section search) where the
    /// contact forces could not be evaluated: left out of the minimum, so a nonzero count
    /// means the minimum may be missed.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub failed_samples: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// The least normal force at the stance heel during single support on the flat stance foot
/// (`SSP:L1F:L2S`) of one step, over the total weight, with the state there.
#[derive(Clone, Copy, Debug)]
pub struct HeelForceMinimum<S> {
    /// Normal force at the stance heel over the total weight (0 at single-support heel-off).
    pub force_ratio: S,
    /// Sample instants where the contact forces failed (left out of the search).
    pub failed_samples: usize,
    /// Configuration there.
    pub q: [S; NQ],
    /// Mode there.
    pub mode: Mode,
}

/// The stance heel's normal force over the total weight at `t` within `seg` of single support
/// on a flat stance foot (`None` in other modes or where the contact forces fail).
fn heel_force_ratio<S: Real>(
    walker: &Walker<S>,
    seg: &ode::Segment<S, NX>,
    mode: &Mode,
    t: S,
) -> Option<(S, [S; NQ])> {
    let y = seg.eval(t);
    let q: [S; NQ] = std::array::from_fn(|i| y[i]);
    let qd: [S; NQ] = std::array::from_fn(|i| y[NQ + i]);
    let ev = super::dynamics::evaluate(
        &walker.geometry,
        &walker.actuation,
        &q,
        &qd,
        mode.contacts,
        mode.branches,
    )
    .ok()?;
    let weight = walker.geometry.total_mass() * walker.geometry.gravity;
    Some((ev.normal[ContactPoint::heel(Leg::One).index()] / weight, q))
}

/// The stance heel's least normal force in `SSP:L1F:L2S` of the step from `u`: sampled at 41
/// points per integration segment, then refined by golden-section search on the dense output
/// around the least sample (to 1e-10 of the segment). Instants where the contact forces
/// fail are left out and counted ([`HeelForceMinimum::failed_samples`]). Its derivatives, for dual `S`, are those
/// at that point of the segment (whose ends carry the event times' derivatives): exact where
/// the minimum is interior (the force is stationary there) or at an end of the phase. `None`
/// if the step has no `SSP:L1F:L2S` or fails.
pub fn heel_force_minimum<S: Real>(
    walker: &Walker<S>,
    u: &[S; 3],
    settings: &SimSettings,
) -> Option<HeelForceMinimum<S>> {
    const SAMPLES: usize = 40;
    let single_flat = section_contacts().without(ContactPoint::toe(Leg::Two));
    // Least sample: (segment, mode, fraction of the segment, real force ratio).
    let mut best: Option<(ode::Segment<S, NX>, Mode, f64, f64)> = None;
    let failed = std::cell::Cell::new(0usize);
    let at = |seg: &ode::Segment<S, NX>, s: f64| seg.t0() + (seg.t1() - seg.t0()) * S::from(s);
    let mut observe = |seg: &ode::Segment<S, NX>, mode: &Mode| {
        if mode.contacts != single_flat {
            return;
        }
        for k in 0..=SAMPLES {
            let s = k as f64 / SAMPLES as f64;
            let Some((f, _)) = heel_force_ratio(walker, seg, mode, at(seg, s)) else {
                failed.set(failed.get() + 1);
                continue;
            };
            if best.is_none_or(|b| re(f) < b.3) {
                best = Some((*seg, *mode, s, re(f)));
            }
        }
    };
    step(walker, u, settings, Some(&mut observe)).ok()?;
    let (seg, mode, s, _) = best?;
    let force = |s: f64| heel_force_ratio(walker, &seg, &mode, at(&seg, s)).map(|(f, _)| re(f));
    let half = 1.0 / SAMPLES as f64;
    let s = golden_section_minimum(
        |s| {
            force(s).unwrap_or_else(|| {
                failed.set(failed.get() + 1);
                f64::INFINITY
            })
        },
        ((s - half).max(0.0), (s + half).min(1.0)),
        1e-10,
    );
    let (force_ratio, q) = heel_force_ratio(walker, &seg, &mode, at(&seg, s))?;
    Some(HeelForceMinimum {
        force_ratio,
        failed_samples: failed.get(),
        q,
        mode,
    })
}

/// The minimiser of a unimodal `f` on `[a, b]`, to `tol`, by golden-section search.
fn golden_section_minimum(f: impl Fn(f64) -> f64, (mut a, mut b): (f64, f64), tol: f64) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > tol {
        if fc <= fd {
            (b, d, fd) = (d, c, fc);
            c = b - ratio * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + ratio * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// How close single support comes to lifting the stance heel ([`heel_force_minimum`] in `f64`);
/// `None` if the step has no `SSP:L1F:L2S` or fails.
pub fn heel_margin(
    walker: &Walker<f64>,
    u: &[f64; 3],
    settings: &SimSettings,
) -> Option<HeelMargin> {
    use crate::models::flat_foot::AnkleBranch;
    let m = heel_force_minimum(walker, u, settings)?;
    let act = &walker.actuation;
    let k = match m.mode.branches[0] {
        AnkleBranch::Front => act.k_ft,
        AnkleBranch::Back => act.k_ft * act.ratio,
    };
    Some(HeelMargin {
        min_force_ratio: m.force_ratio,
        theta1: m.q[THETA],
        ankle_torque: k * (m.q[THETA] - m.q[THETA_F]),
        failed_samples: m.failed_samples,
    })
}
