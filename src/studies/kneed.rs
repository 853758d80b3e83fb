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

use super::cycle::{self, StepReport, Walker};
use super::kneed_flat_foot::FlatKneedCycle;
use super::limit_cycle::{
    newton_settings, solve_with, FixedPointValues, LimitCycleReport, Metrics,
};
use crate::hybrid::kneed::{KneedMap, KneedStep, KneedWalker, Phase, NX, PSI, W_POSITIVE};
use crate::hybrid::{EventKind, EventRecord, Failure};
use crate::models::hip_servo::KneeControl;
use crate::studies::spec::KneedSpec;
use serde::Serialize;
use std::collections::BTreeMap;
use stride_solvers::newton::{self, FixedPoint};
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
        mean_over_steps(&self.steps, f)
    }
}

/// The mean of `f` over the steps of one return (round or flat feet).
pub(super) fn mean_over_steps<T>(steps: &[T], f: impl Fn(&T) -> f64) -> f64 {
    steps.iter().map(f).sum::<f64>() / steps.len() as f64
}

/// A kneed walker on round feet (Ch. 4) of a spec as a [`Walker`]: section right after heel
/// strike, `(θ1, θ̇1, θ̇2, ψ)`.
pub struct KneedCycle<'a> {
    /// The problem.
    pub spec: &'a KneedSpec,
    /// Its walker.
    pub walker: KneedWalker<f64>,
}

/// States of one step sampled on its dense output: `(t, phase, state)` in time order.
pub type Samples = Vec<(f64, Phase, [f64; NX])>;

impl<'a> KneedCycle<'a> {
    /// The walker of `spec`.
    pub fn new(spec: &'a KneedSpec) -> Self {
        KneedCycle {
            walker: spec.walker(),
            spec,
        }
    }

    /// The return map.
    pub fn map(&self) -> KneedMap<'_> {
        KneedMap {
            walker: &self.walker,
            ode: ode_settings(self.spec),
            max_time: self.spec.solver.max_step_time,
        }
    }

    /// One step from section state `u` (physical leg `stance` in stance) with the problem's
    /// integrator settings, sampled at `per_segment` evenly spaced points of every accepted
    /// integrator step.
    pub fn sample_step(
        &self,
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
        let step = self.walker.step(
            stance,
            u,
            &ode_settings(self.spec),
            self.spec.solver.max_step_time,
            Some(&mut obs),
        )?;
        Ok((step, points))
    }

    /// Metrics of the steps of one return from section state `u`.
    pub fn metrics(&self, u: &[f64; 4]) -> Result<KneedMetrics, Failure> {
        let (first, step) = self.step_metrics(0, u)?;
        let mut steps = vec![first];
        if !self.walker.body.symmetric() {
            steps.push(self.step_metrics(1, &step.next)?.0);
        }
        let (period, length) = match steps.as_slice() {
            [a] => (2.0 * a.period_s, 2.0 * a.length_m),
            [a, b, ..] => (a.period_s + b.period_s, a.length_m + b.length_m),
            [] => (f64::NAN, f64::NAN),
        };
        Ok(KneedMetrics {
            mass_kg: self.walker.body.walker_mass(),
            leg_length_m: self.spec.leg_length(),
            steps,
            stride_period_s: period,
            stride_length_m: length,
        })
    }

    fn step_metrics(
        &self,
        stance: usize,
        u: &[f64; 4],
    ) -> Result<(StepMetrics, KneedStep<f64>), Failure> {
        let (p, walker) = (self.spec, &self.walker);
        let (step, samples) = self.sample_step(stance, u, 8)?;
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

/// The problem's integrator settings.
pub fn ode_settings(p: &KneedSpec) -> ode::Settings {
    ode::Settings {
        rtol: p.solver.rtol,
        atol: p.solver.atol,
        ..ode::Settings::default()
    }
}

/// The problem's `parameters` in a limit-cycle report (round or flat feet): the whole spec.
pub(super) fn report_parameters(p: &KneedSpec) -> serde_json::Value {
    serde_json::to_value(p).expect("a problem serializes")
}

/// `stride limit-cycle` on a kneed walker (on round or flat feet).
pub fn limit_cycle(p: &KneedSpec) -> LimitCycleReport {
    match FlatKneedCycle::new(p) {
        Some(flat) => cycle::limit_cycle(&flat, &p.flat_guess()),
        None => cycle::limit_cycle(&KneedCycle::new(p), &p.guess_state()),
    }
}

impl Walker for KneedCycle<'_> {
    /// `(θ1, θ̇1, θ̇2, ψ)`; `ψ` (the servo phase) is ignored without a servo.
    type Section = [f64; 4];
    type StepError = Failure;

    fn model(&self) -> &'static str {
        "kneed"
    }
    fn parameters(&self) -> serde_json::Value {
        report_parameters(self.spec)
    }
    fn newton_settings(&self) -> newton::Settings {
        newton_settings(&self.spec.solver)
    }
    fn fixed_point_with(
        &self,
        guess: &[f64; 4],
        settings: &newton::Settings,
    ) -> (FixedPoint, [f64; 4]) {
        let m = self.map();
        if self.walker.hip.is_some() {
            let fp = solve_with::<_, 4>(&m, *guess, settings);
            let u = [fp.u[0], fp.u[1], fp.u[2], fp.u[3]];
            (fp, u)
        } else {
            let fp = solve_with::<_, 3>(&m, [guess[0], guess[1], guess[2]], settings);
            let u = [fp.u[0], fp.u[1], fp.u[2], 0.0];
            (fp, u)
        }
    }
    fn independent_states(&self, u: &[f64; 4]) -> FixedPointValues {
        let d = if self.walker.hip.is_some() { 4 } else { 3 };
        FixedPointValues(
            STATES[..d]
                .iter()
                .zip(u)
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
        )
    }
    fn section_state(&self, u: &[f64; 4]) -> BTreeMap<String, Vec<f64>> {
        let mut state = BTreeMap::new();
        if let Ok(y) = self.walker.section_state(0, u) {
            state.insert("q".to_string(), y[..6].to_vec());
            state.insert("qdot".to_string(), y[6..12].to_vec());
            state.insert("psi".to_string(), vec![y[PSI]]);
            // McGeer's report: stance angle, stance rate, stance minus swing angle and its rate.
            state.insert(
                "stance_minus_swing".to_string(),
                vec![y[2] - y[4], y[8] - y[10]],
            );
        }
        state
    }
    fn step_report(&self, u: &[f64; 4]) -> Result<StepReport, Failure> {
        Ok(StepReport {
            postures: Vec::new(),
            heel_off: false,
            metrics: Metrics::Kneed(self.metrics(u)?),
            events: Vec::new(),
        })
    }
}
