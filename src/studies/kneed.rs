//! Limit cycles of kneed walkers with their gait and energy metrics (Sec. 4.4.5's measures).
//!
//! # Conventions (documented choices)
//! * **Step**: heel strike to the next heel strike (of the other foot). **Stride**: two steps.
//!   Step length is the advance of the contact point along the ground.
//! * **Leg length** for the Froude number `v/√(g l)` (Sec. 4.4.5 footnote): hip to sole with the
//!   knee extended, `thigh + shank + r` (0.5 m on the prototype).
//! * **Weight** in the cost of transport: the walker without the boom, `m g`.
//! * **Motor energy** (Eqs. 4.1–4.2): the mechanical work the motor does on the spring, counted
//!   positive only (the motor is not backdrivable, so negative work is not recovered); the
//!   electrical input is that work over the motor × gearbox efficiency. The solenoid draws
//!   `V I t_on` per step. Mechanical CoT = mechanical motor work / (m g · step length), total
//!   CoT = (electrical motor input + solenoid) / (m g · step length), as Sec. 4.4.5 combines them.

use super::limit_cycle::{solve, FixedPointValues, LimitCycleReport, LimitCycleStatus, Metrics};
use crate::hybrid::kneed::{KneedMap, KneedStep, KneedWalker, Phase, NX, PSI, W_POSITIVE};
use crate::hybrid::{EventKind, EventRecord, Failure};
use crate::models::hip_servo::KneeControl;
use crate::studies::spec::KneedSpec;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;
use stride_solvers::newton::{FixedPoint, Status};
use stride_solvers::ode;

/// Names of the section states of a walker with a hip servo, in order (without one the first
/// three).
pub const STATES: [&str; 4] = ["theta1", "dtheta1", "dtheta2", "psi"];

/// Metrics of one step of a kneed walker.
#[derive(Clone, Debug, Serialize)]
pub struct StepMetrics {
    /// Physical stance leg (0: the leg carrying the motor housing).
    pub stance_leg: usize,
    /// Step period \[s\].
    pub period_s: f64,
    /// Step length along the ground \[m\].
    pub length_m: f64,
    /// Mean speed \[m/s\].
    pub speed_m_s: f64,
    /// Froude number `v/√(g l)`.
    pub froude: f64,
    /// Events `(t [s], what)`.
    pub events: Vec<(f64, String)>,
    /// Knee-strike time after heel strike \[s\].
    pub knee_strike_s: Option<f64>,
    /// Motor mechanical work on the spring: signed, positive part, absolute \[J\].
    pub motor_work_j: [f64; 3],
    /// Electrical motor input: positive work / (motor × gearbox efficiency) \[J\].
    pub motor_electrical_j: f64,
    /// Solenoid energy `V I t_on` \[J\].
    pub solenoid_j: f64,
    /// Mechanical cost of transport.
    pub cot_mechanical: f64,
    /// Total (electrical) cost of transport, motor and solenoid.
    pub cot_total: f64,
    /// Kinetic energy lost at knee strike and heel strike \[J\].
    pub impact_loss_j: [f64; 2],
    /// Range of the stance-knee holding torque \[N·m\] (positive: the latch pushes towards
    /// flexion, as a hyperextension stop can; negative needs a latch that holds both ways).
    pub stance_knee_torque_nm: [f64; 2],
    /// Intervals `[from, to]` \[s\] in which the stance knee needs a negative holding torque: there
    /// a one-sided hyperextension stop would let the knee buckle, and only a latch that holds
    /// both ways keeps the model valid (to the sampling: 8 points per integrator step).
    pub stance_knee_buckling_s: Vec<[f64; 2]>,
    /// Smallest normal force of the stance foot \[N\].
    pub min_normal_force_n: f64,
    /// Largest |tangential / normal| ground force: the friction coefficient the gait needs.
    pub friction_needed: f64,
    /// Largest motor mechanical power \[W\].
    pub peak_motor_power_w: f64,
    /// Share of the step by whose end the motor has done 98 % of its positive work.
    pub motor_work_done_at: Option<f64>,
}

/// Metrics of a kneed-walker limit cycle.
#[derive(Clone, Debug, Serialize)]
pub struct KneedMetrics {
    /// Walker mass without the boom \[kg\].
    pub mass_kg: f64,
    /// Leg length used for the Froude number \[m\].
    pub leg_length_m: f64,
    /// The steps of one return (one step for equal legs, two otherwise).
    pub steps: Vec<StepMetrics>,
    /// Stride (two steps; for equal legs twice the step) period \[s\] and length \[m\].
    pub stride_period_s: f64,
    /// Stride length \[m\].
    pub stride_length_m: f64,
}

impl StepMetrics {
    /// The stance-knee buckling intervals as text (`0.000–0.197 s, …`), if there are any.
    pub fn buckling_spans(&self) -> Option<String> {
        (!self.stance_knee_buckling_s.is_empty()).then(|| {
            self.stance_knee_buckling_s
                .iter()
                .map(|[a, b]| format!("{a:.3}–{b:.3} s"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    }
}

impl KneedMetrics {
    /// The mean of `f` over the return map's steps (one or two).
    pub fn mean(&self, f: impl Fn(&StepMetrics) -> f64) -> f64 {
        self.steps.iter().map(f).sum::<f64>() / self.steps.len() as f64
    }
}

/// States of one step sampled on its dense output: `(t, phase, state)` in time order.
pub type Samples = Vec<(f64, Phase, [f64; NX])>;

/// One step from section state `u` (physical leg `stance` in stance) with the problem's
/// integrator settings, sampled at `per_segment` evenly spaced points of every accepted
/// integrator step.
pub fn sample_step(
    p: &KneedSpec,
    walker: &KneedWalker<f64>,
    stance: usize,
    u: &[f64; 4],
    per_segment: usize,
) -> Result<(KneedStep<f64>, Samples), Failure> {
    let mut points = Vec::new();
    let mut obs = |seg: &ode::Segment<f64, NX>, phase: &Phase| {
        for k in 0..per_segment {
            let t = seg.t0() + (seg.t1() - seg.t0()) * k as f64 / per_segment as f64;
            points.push((t, *phase, seg.eval(t)));
        }
    };
    let step = walker.step(
        stance,
        u,
        &ode_settings(p),
        p.solver.max_step_time,
        Some(&mut obs),
    )?;
    Ok((step, points))
}

fn step_metrics(
    p: &KneedSpec,
    walker: &KneedWalker<f64>,
    stance: usize,
    u: &[f64; 4],
) -> Result<(StepMetrics, KneedStep<f64>), Failure> {
    let (step, samples) = sample_step(p, walker, stance, u, 8)?;
    let mass = walker.body.walker_mass();
    let g = walker.body.gravity;
    let leg = p.leg_length();
    let speed = step.length / step.period;
    let budget = EnergyBudget::of(p, walker, step.motor_work[1], mass * g * step.length);
    let mut knee = [f64::INFINITY, f64::NEG_INFINITY];
    let mut min_normal = f64::INFINITY;
    let mut friction: f64 = 0.0;
    let mut peak: f64 = 0.0;
    let mut work = Vec::with_capacity(samples.len());
    let mut buckling: Vec<[f64; 2]> = Vec::new();
    let mut open = false;
    for (t, phase, y) in &samples {
        let o = walker
            .observe(stance, *phase, y)
            .map_err(Failure::numerics)?;
        knee[0] = knee[0].min(o.forces[2]);
        knee[1] = knee[1].max(o.forces[2]);
        match (o.forces[2] < 0.0, open) {
            (true, false) => buckling.push([*t, *t]),
            (true, true) => {
                if let Some(last) = buckling.last_mut() {
                    last[1] = *t;
                }
            }
            _ => {}
        }
        open = o.forces[2] < 0.0;
        min_normal = min_normal.min(o.forces[1]);
        if o.forces[1] > 0.0 {
            friction = friction.max((o.forces[0] / o.forces[1]).abs());
        }
        peak = peak.max(o.motor_power);
        work.push((*t, y[W_POSITIVE]));
    }
    let total = step.motor_work[1];
    let done = (total > 0.0).then(|| {
        work.iter()
            .find(|(_, w)| *w >= 0.98 * total)
            .map_or(1.0, |(t, _)| t / step.period)
    });
    let m = StepMetrics {
        stance_leg: stance,
        period_s: step.period,
        length_m: step.length,
        speed_m_s: speed,
        froude: speed / (g * leg).sqrt(),
        events: EventRecord::log(&step.events),
        knee_strike_s: EventRecord::first(&step.events, EventKind::KneeStrike),
        motor_work_j: step.motor_work,
        motor_electrical_j: budget.motor_electrical_j,
        solenoid_j: budget.solenoid_j,
        cot_mechanical: budget.cot_mechanical,
        cot_total: budget.cot_total,
        impact_loss_j: step.impact_losses,
        stance_knee_torque_nm: knee,
        stance_knee_buckling_s: buckling,
        min_normal_force_n: min_normal,
        friction_needed: friction,
        peak_motor_power_w: peak,
        motor_work_done_at: done,
    };
    Ok((m, step))
}

/// Electrical energy and cost of transport of one step (Sec. 4.4.5's measures, see the
/// module docs).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EnergyBudget {
    /// Electrical motor input: positive work / (motor × gearbox efficiency) \[J\].
    pub motor_electrical_j: f64,
    /// Solenoid energy `V I t_on` \[J\] (0 without a hip servo: a passive walker's latches).
    pub solenoid_j: f64,
    /// Mechanical cost of transport.
    pub cot_mechanical: f64,
    /// Total (electrical) cost of transport, motor and solenoid.
    pub cot_total: f64,
}

impl EnergyBudget {
    /// The budget of a step in which the motor did `positive_work` \[J\], over
    /// `weight_distance` = weight × step length \[J\].
    pub fn of(
        p: &KneedSpec,
        walker: &KneedWalker<f64>,
        positive_work: f64,
        weight_distance: f64,
    ) -> Self {
        let electrical = positive_work / p.electrical.drive_efficiency();
        let solenoid = match walker.knees {
            KneeControl::Latched { solenoid_time, .. } if walker.hip.is_some() => {
                p.electrical.solenoid_voltage * p.electrical.solenoid_current * solenoid_time
            }
            _ => 0.0,
        };
        EnergyBudget {
            motor_electrical_j: electrical,
            solenoid_j: solenoid,
            cot_mechanical: positive_work / weight_distance,
            cot_total: (electrical + solenoid) / weight_distance,
        }
    }
}

/// The return map of a problem.
pub fn map<'a>(p: &KneedSpec, walker: &'a KneedWalker<f64>) -> KneedMap<'a> {
    KneedMap {
        walker,
        ode: ode_settings(p),
        max_time: p.solver.max_step_time,
    }
}

/// The problem's integrator settings.
pub fn ode_settings(p: &KneedSpec) -> ode::Settings {
    ode::Settings {
        rtol: p.solver.rtol,
        atol: p.solver.atol,
        ..ode::Settings::default()
    }
}

/// Newton–Poincaré on the problem's return map from `guess` (`ψ` ignored without a servo).
pub fn fixed_point(
    p: &KneedSpec,
    walker: &KneedWalker<f64>,
    guess: [f64; 4],
) -> (FixedPoint, [f64; 4]) {
    let m = map(p, walker);
    if walker.hip.is_some() {
        let fp = solve::<_, 4>(&m, guess, &p.solver);
        let u = [fp.u[0], fp.u[1], fp.u[2], fp.u[3]];
        (fp, u)
    } else {
        let fp = solve::<_, 3>(&m, [guess[0], guess[1], guess[2]], &p.solver);
        let u = [fp.u[0], fp.u[1], fp.u[2], 0.0];
        (fp, u)
    }
}

/// Metrics of the steps of one return from section state `u`.
pub fn metrics(
    p: &KneedSpec,
    walker: &KneedWalker<f64>,
    u: &[f64; 4],
) -> Result<KneedMetrics, Failure> {
    let (first, step) = step_metrics(p, walker, 0, u)?;
    let mut steps = vec![first];
    if !walker.body.symmetric() {
        steps.push(step_metrics(p, walker, 1, &step.next)?.0);
    }
    let (period, length) = match steps.as_slice() {
        [a] => (2.0 * a.period_s, 2.0 * a.length_m),
        [a, b, ..] => (a.period_s + b.period_s, a.length_m + b.length_m),
        [] => (f64::NAN, f64::NAN),
    };
    Ok(KneedMetrics {
        mass_kg: walker.body.walker_mass(),
        leg_length_m: p.leg_length(),
        steps,
        stride_period_s: period,
        stride_length_m: length,
    })
}

/// `stride limit-cycle` on a kneed walker (on round or flat feet).
pub fn limit_cycle(p: &KneedSpec) -> LimitCycleReport {
    if let Some((walker, kind)) = p.flat_walker() {
        return super::kneed_flat_foot::limit_cycle(p, &walker, kind);
    }
    let start = Instant::now();
    let walker = p.walker();
    let (fp, u) = fixed_point(p, &walker, p.guess_state());
    let d = if walker.hip.is_some() { 4 } else { 3 };
    let fixed = FixedPointValues(
        STATES[..d]
            .iter()
            .zip(&u)
            .map(|(k, v)| (k.to_string(), *v))
            .collect(),
    );
    let mut converged = fp.status == Status::Converged;
    let mut status = LimitCycleStatus::of_newton(&fp.status);
    let metrics = match metrics(p, &walker, &u) {
        Ok(m) => Some(m),
        Err(e) => {
            if converged {
                converged = false;
                status = LimitCycleStatus::StepFailed(e.to_string());
            }
            None
        }
    };
    let mut state = BTreeMap::new();
    if let Ok(y) = walker.section_state(0, &u) {
        state.insert("q".to_string(), y[..6].to_vec());
        state.insert("qdot".to_string(), y[6..12].to_vec());
        state.insert("psi".to_string(), vec![y[PSI]]);
        // McGeer's report: stance angle, stance rate, stance minus swing angle and its rate.
        state.insert(
            "stance_minus_swing".to_string(),
            vec![y[2] - y[4], y[8] - y[10]],
        );
    }
    LimitCycleReport {
        converged,
        status,
        state,
        metrics: metrics.map(Metrics::Kneed),
        parameters: serde_json::to_value(p).expect("a problem serializes"),
        wall_time_s: start.elapsed().as_secs_f64(),
        ..LimitCycleReport::from_newton("kneed", &fp, fixed)
    }
}
