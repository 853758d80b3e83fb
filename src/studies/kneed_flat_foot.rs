//! Limit cycles of the prototype on flat feet (thesis Sec. 5.2, future work item 5): the
//! round-foot twin's knees, hip and controller ([`super::kneed`]) with the compliant-ankle flat
//! foot of Ch. 3 ([`crate::hybrid::kneed_flat_foot`]).
//!
//! Conventions are those of [`super::kneed`] (step, stride, weight, motor and solenoid energy,
//! cost of transport), with two differences that follow from the foot: the **leg length** for
//! the Froude number is thigh + shank + ankle height (hip to sole), and the **step length** is
//! the advance of the heel-strike point (the striking heel minus the previous one).

use super::cycle::{StepReport, Walker};
use super::kneed::{mean_over_steps, ode_settings, report_parameters, EnergyBudget};
use super::limit_cycle::{newton_settings, solve_with, FixedPointValues, Metrics};
use crate::hybrid::kneed_flat_foot::{
    FlatKneedMap, FlatKneedStep, FlatKneedWalker, Mode, Section, SectionKind, NX, PSI,
};
use crate::hybrid::{EventKind, EventRecord, Failure};
use crate::mechanics::Kinematics;
use crate::models::flat_foot::Leg;
use crate::models::kneed_flat_foot::{Point, NQ};
use crate::studies::spec::KneedSpec;
use serde::Serialize;
use std::collections::BTreeMap;
use stride_solvers::newton::{self, FixedPoint};
use stride_solvers::ode;

/// Metrics of one step on flat feet.
#[derive(Clone, Debug, Serialize)]
pub struct FlatStepMetrics {
    /// Physical stance leg (0: the leg carrying the motor housing).
    pub stance_leg: usize,
    /// Step period \[s\].
    pub period_s: f64,
    /// Step length: heel-strike point to heel-strike point \[m\].
    pub length_m: f64,
    /// Mean speed \[m/s\].
    pub speed_m_s: f64,
    /// Froude number `v/√(g l)`.
    pub froude: f64,
    /// Postures and impacts (Table 3.1 names in the step frame: `L1` is the landing leg).
    pub postures: Vec<String>,
    /// Whether the stance foot is on its toe in single support (`SSP:L1HO:L2S`).
    pub heel_off: bool,
    /// Events `(t [s], what)`.
    pub events: Vec<(f64, String)>,
    /// Knee-strike time after heel strike \[s\].
    pub knee_strike_s: Option<f64>,
    /// Motor mechanical work on the spring: signed, positive part, absolute \[J\].
    pub motor_work_j: [f64; 3],
    /// Electrical energy and cost of transport.
    #[serde(flatten)]
    pub energy: EnergyBudget,
    /// Kinetic energy lost at heel strike, at knee strike and at the other impacts (foot flat,
    /// heel re-strike) \[J\].
    pub impact_loss_j: [f64; 3],
    /// Energy dissipated by the ankle dampers and hip friction \[J\].
    pub damping_loss_j: f64,
    /// Deepest point of the swinging foot below the ground \[m\] (0: no scuffing; > 0 only
    /// where scuffing is permitted), sampled at 8 points per integrator step.
    pub scuff_depth_m: f64,
    /// Time the swinging foot spends below the ground \[s\] (to the sampling).
    pub scuff_time_s: f64,
}

/// Metrics of a limit cycle on flat feet.
#[derive(Clone, Debug, Serialize)]
pub struct FlatKneedMetrics {
    /// Walker mass (feet included, boom excluded) \[kg\].
    pub mass_kg: f64,
    /// Leg length used for the Froude number \[m\].
    pub leg_length_m: f64,
    /// The stance foot's posture at the section.
    pub section: SectionKind,
    /// The steps of one return (one step for equal legs, two otherwise).
    pub steps: Vec<FlatStepMetrics>,
    /// Stride (two steps) period \[s\].
    pub stride_period_s: f64,
    /// Stride length \[m\].
    pub stride_length_m: f64,
}

impl FlatKneedMetrics {
    /// The mean of `f` over the return map's steps (one or two).
    pub fn mean(&self, f: impl Fn(&FlatStepMetrics) -> f64) -> f64 {
        mean_over_steps(&self.steps, f)
    }
}

/// A kneed walker on flat feet of a spec as a [`Walker`]: the section right after the
/// trailing foot lifts off, with the stance foot flat or on its toe (`kind`).
pub struct FlatKneedCycle<'a> {
    /// The problem.
    pub spec: &'a KneedSpec,
    /// Its walker.
    pub walker: FlatKneedWalker<f64>,
    /// The stance foot's posture at the section.
    pub kind: SectionKind,
}

impl<'a> FlatKneedCycle<'a> {
    /// The walker of `spec`, `None` when it has no flat feet.
    pub fn new(spec: &'a KneedSpec) -> Option<Self> {
        let (walker, kind) = spec.flat_walker()?;
        Some(FlatKneedCycle { spec, walker, kind })
    }

    /// The return map.
    pub fn map(&self) -> FlatKneedMap<'_> {
        FlatKneedMap {
            walker: &self.walker,
            kind: self.kind,
            ode: ode_settings(self.spec),
            max_time: self.spec.solver.max_step_time,
        }
    }

    /// One step from section state `u` (physical leg `landing` strikes first) with how deep and
    /// how long its swinging foot is below the ground.
    fn observed_step(
        &self,
        landing: usize,
        u: &Section<f64>,
    ) -> Result<(FlatKneedStep<f64>, [f64; 2]), Failure> {
        let (p, walker, kind) = (self.spec, &self.walker, self.kind);
        let frame = walker.frame(landing);
        let mut scuff = [0.0_f64, 0.0];
        let mut obs = |seg: &ode::Segment<f64, NX>, mode: &Mode| {
            if mode.contacts.touches(Leg::Two) {
                return;
            }
            let n = 8;
            let dt = (seg.t1() - seg.t0()) / n as f64;
            for k in 0..n {
                let y = seg.eval(seg.t0() + dt * k as f64);
                let q: [f64; NQ] = std::array::from_fn(|i| y[i]);
                let pts = frame.points(&q);
                let low = pts[Point::Heel(1).index()][1].min(pts[Point::Toe(1).index()][1]);
                if low < 0.0 {
                    scuff[0] = scuff[0].max(-low);
                    scuff[1] += dt;
                }
            }
        };
        let step = walker.step(
            landing,
            kind,
            u,
            &ode_settings(p),
            p.solver.max_step_time,
            Some(&mut obs),
        )?;
        Ok((step, scuff))
    }

    fn step_metrics(
        &self,
        stance: usize,
        step: &FlatKneedStep<f64>,
        scuff: [f64; 2],
    ) -> FlatStepMetrics {
        let (p, walker) = (self.spec, &self.walker);
        let frame = walker.frame(stance);
        let mass = frame.walker_mass();
        let g = walker.kneed.body.gravity;
        let speed = step.length / step.period;
        let postures: Vec<String> = step.postures.iter().map(|n| n.0.clone()).collect();
        FlatStepMetrics {
            stance_leg: stance,
            period_s: step.period,
            length_m: step.length,
            speed_m_s: speed,
            froude: speed / (g * p.leg_length()).sqrt(),
            heel_off: postures.iter().any(|n| n == "SSP:L1HO:L2S"),
            postures,
            events: EventRecord::log(&step.events),
            knee_strike_s: EventRecord::first(&step.events, EventKind::KneeStrike),
            motor_work_j: step.motor_work,
            energy: EnergyBudget::of(p, &walker.kneed, step.motor_work[1], mass * g * step.length),
            impact_loss_j: step.impact_losses,
            damping_loss_j: step.damping_loss,
            scuff_depth_m: scuff[0],
            scuff_time_s: scuff[1],
        }
    }

    /// The steps of one return from section state `u` and their metrics.
    pub fn metrics(
        &self,
        u: &Section<f64>,
    ) -> Result<(FlatKneedMetrics, Vec<FlatKneedStep<f64>>), Failure> {
        let (p, walker, kind) = (self.spec, &self.walker, self.kind);
        // The map lets physical leg 1 land first (leg 0 in stance before the first heel strike).
        let (first, scuff) = self.observed_step(1, u)?;
        let mut metrics = vec![self.step_metrics(1, &first, scuff)];
        let mut steps = vec![first];
        if !walker.kneed.body.symmetric() {
            let (second, scuff) = self.observed_step(0, &steps[0].next)?;
            metrics.push(self.step_metrics(0, &second, scuff));
            steps.push(second);
        }
        let (period, length) = match metrics.as_slice() {
            [a] => (2.0 * a.period_s, 2.0 * a.length_m),
            [a, b, ..] => (a.period_s + b.period_s, a.length_m + b.length_m),
            [] => (f64::NAN, f64::NAN),
        };
        Ok((
            FlatKneedMetrics {
                mass_kg: walker.frame(0).walker_mass(),
                leg_length_m: p.leg_length(),
                section: kind,
                steps: metrics,
                stride_period_s: period,
                stride_length_m: length,
            },
            steps,
        ))
    }
}

impl Walker for FlatKneedCycle<'_> {
    /// The full section state; the Newton unknowns are its projection
    /// ([`FlatKneedMap::project`]).
    type Section = Section<f64>;
    type StepError = Failure;

    fn model(&self) -> &'static str {
        "kneed (flat feet)"
    }
    fn parameters(&self) -> serde_json::Value {
        report_parameters(self.spec)
    }
    fn newton_settings(&self) -> newton::Settings {
        newton_settings(&self.spec.solver)
    }
    /// Newton–Poincaré on the return map from the full section state `guess`; the fixed point
    /// as a full section state.
    fn fixed_point_with(
        &self,
        guess: &Section<f64>,
        settings: &newton::Settings,
    ) -> (FixedPoint, Section<f64>) {
        let m = self.map();
        let g = m.project(guess);
        let fp = match self.kind {
            SectionKind::Flat => solve_with::<_, 6>(&m, std::array::from_fn(|i| g[i]), settings),
            SectionKind::HeelOff => solve_with::<_, 8>(&m, std::array::from_fn(|i| g[i]), settings),
        };
        let u = m.embed(fp.u.as_slice());
        (fp, u)
    }
    fn independent_states(&self, u: &Section<f64>) -> FixedPointValues {
        FixedPointValues(
            self.kind
                .states()
                .iter()
                .zip(self.map().project(u))
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        )
    }
    fn section_state(&self, u: &Section<f64>) -> BTreeMap<String, Vec<f64>> {
        let mut state = BTreeMap::new();
        if let Ok(y) = self.walker.section_state(0, u) {
            state.insert("q".to_string(), y[..NQ].to_vec());
            state.insert("qdot".to_string(), y[NQ..2 * NQ].to_vec());
            state.insert("psi".to_string(), vec![y[PSI]]);
        }
        state
    }
    fn step_report(&self, u: &Section<f64>) -> Result<StepReport, Failure> {
        let (m, _) = self.metrics(u)?;
        Ok(StepReport {
            postures: m.steps[0].postures.clone(),
            heel_off: m.steps.iter().any(|s| s.heel_off),
            metrics: Metrics::FlatKneed(m),
            events: Vec::new(),
        })
    }
}
