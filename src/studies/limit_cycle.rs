//! Newton–Poincaré limit cycles with Floquet multipliers, metrics and posture sequence.

use super::cycle::{self, StepReport, Walker};
use crate::gait::{GaitMetrics, Normalization, StepMeasures};
use crate::hybrid::simulate::{self, SimSettings};
use crate::hybrid::step_map::{self, has_heel_off, FlatFootMap, Step};
use crate::hybrid::{value_and_jacobian, EventRecord, ReturnMap};
use crate::models::flat_foot::Geometry;
use crate::models::simplest::SimplestWalker;
use crate::studies::spec::{FlatFootSpec, SimplestSpec, SolverSpec};
use nalgebra::DVector;
use serde::Serialize;
use std::collections::BTreeMap;
use stride_solvers::newton::{self, FixedPoint, Status};
use stride_solvers::ode;

/// Everything `stride limit-cycle` reports.
#[derive(Clone, Debug, Serialize)]
pub struct LimitCycleReport {
    /// Model name.
    pub model: String,
    /// Newton converged to `|Δu| < newton_tol`.
    pub converged: bool,
    /// Newton status, and the reason when it failed (written as text, e.g. `"converged"`).
    pub status: LimitCycleStatus,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// `‖f(u) − u‖∞` at the returned point.
    pub residual: f64,
    /// Residual and step norm per iteration.
    pub history: Vec<[f64; 2]>,
    /// Independent section states (named, in the model's order).
    pub fixed_point: FixedPointValues,
    /// Full state at the section: `q`, `qdot`.
    pub state: BTreeMap<String, Vec<f64>>,
    /// Eigenvalues of the step-map Jacobian as `[re, im]`, by decreasing modulus.
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Largest Floquet modulus.
    pub spectral_radius: f64,
    /// Spectral radius below 1.
    pub stable: bool,
    /// Posture sequence of one step.
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
    /// Gait metrics of the model.
    pub metrics: Option<Metrics>,
    /// Every model parameter used.
    pub parameters: serde_json::Value,
    /// Solver wall time \[s\].
    pub wall_time_s: f64,
    /// Event log of the converged step (flat-foot walker).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventRecord>,
}

impl LimitCycleReport {
    /// The parts of a report that follow from a Newton–Poincaré result: status, iterations,
    /// residual history, fixed point and Floquet multipliers; the rest empty (no state,
    /// postures, metrics, parameters or events, zero wall time), for the caller to fill in.
    pub fn from_newton(model: &str, fp: &FixedPoint, fixed_point: FixedPointValues) -> Self {
        let (floquet_multipliers, spectral_radius) = floquet(fp);
        LimitCycleReport {
            model: model.to_string(),
            converged: fp.status == Status::Converged,
            status: LimitCycleStatus::of_newton(&fp.status),
            newton_iterations: fp.iterations,
            residual: fp.residual,
            history: fp
                .history
                .iter()
                .map(|h| [h.residual_norm, h.step_norm])
                .collect(),
            fixed_point,
            state: BTreeMap::new(),
            floquet_multipliers,
            spectral_radius,
            stable: spectral_radius < 1.0,
            postures: Vec::new(),
            heel_off: false,
            metrics: None,
            parameters: serde_json::Value::Null,
            wall_time_s: 0.0,
            events: Vec::new(),
        }
    }
}

/// Names of the flat-foot walker's section states `(θ1, θ2, θ̇1)`, in order.
pub const FLAT_FOOT_STATES: [&str; 3] = ["theta1", "theta2", "dtheta1"];

/// Named independent section states, in order.
#[derive(Clone, Debug, Default)]
pub struct FixedPointValues(pub Vec<(String, f64)>);

/// A name that a [`FixedPointValues`] does not hold.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown section state `{name}` (known: {})", known.join(", "))]
pub struct UnknownName {
    /// The name asked for.
    pub name: String,
    /// The names present, in order.
    pub known: Vec<String>,
}

impl FixedPointValues {
    /// Value by name (`theta1`, `theta2`, `dtheta1` for the flat-foot walker [rad, rad,
    /// rad/s]; `theta`, `dtheta` for the simplest walker); an error naming the known states if
    /// `name` is not one of them.
    ///
    /// ```
    /// use stride::studies::limit_cycle::FixedPointValues;
    /// let u = FixedPointValues(vec![("theta".into(), 0.2), ("dtheta".into(), -0.2)]);
    /// assert_eq!(u.get("theta"), Ok(0.2));
    /// let err = u.get("theta1").unwrap_err();
    /// assert_eq!(err.to_string(), "unknown section state `theta1` (known: theta, dtheta)");
    /// ```
    pub fn get(&self, name: &str) -> Result<f64, UnknownName> {
        self.0
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| *v)
            .ok_or_else(|| UnknownName {
                name: name.to_string(),
                known: self.0.iter().map(|(k, _)| k.clone()).collect(),
            })
    }
    /// The flat-foot walker's section state `(θ1, θ2, θ̇1)` [rad, rad, rad/s], read by name;
    /// NaN entries in a report of another model (use [`get`](Self::get) for the error).
    pub fn flat_foot_state(&self) -> [f64; 3] {
        FLAT_FOOT_STATES.map(|n| self.get(n).unwrap_or(f64::NAN))
    }
    /// The values in order.
    pub fn values(&self) -> Vec<f64> {
        self.0.iter().map(|(_, v)| *v).collect()
    }
    fn new(names: &[&str], values: &[f64]) -> Self {
        FixedPointValues(
            names
                .iter()
                .zip(values)
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
        )
    }
}

impl Serialize for FixedPointValues {
    fn serialize<Ser: serde::Serializer>(&self, s: Ser) -> Result<Ser::Ok, Ser::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// Gait metrics of either model.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Metrics {
    /// Flat-foot walker: thesis and plain conventions.
    FlatFoot(GaitMetrics),
    /// Simplest walker: the metrics that apply to a passive point-foot walker.
    Simplest(SimplestMetrics),
    /// Kneed walker: per-step gait and energy metrics.
    Kneed(super::kneed::KneedMetrics),
    /// Kneed walker on flat feet: per-step gait, posture and energy metrics.
    FlatKneed(super::kneed_flat_foot::FlatKneedMetrics),
}

/// Metrics of the simplest walker, lengths in leg lengths and times in `√(l/g)`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SimplestMetrics {
    /// Distance between the feet at heel strike `2 sin|θ⁻|` (along the slope).
    pub step_length: f64,
    /// Step period.
    pub step_period: f64,
    /// Froude number `step_length / step_period`.
    pub froude: f64,
    /// Cost of transport of a passive walker: the slope's `sin γ` (gravity supplies the work).
    pub cot: f64,
}

/// Simulation settings from a problem's solver table.
pub fn sim_settings(s: &SolverSpec) -> SimSettings {
    SimSettings {
        ode: ode_settings(s),
        max_step_time: s.max_step_time,
        max_events: 200,
        hold_stance_heel: false,
    }
}

fn ode_settings(s: &SolverSpec) -> ode::Settings {
    ode::Settings {
        rtol: s.rtol,
        atol: s.atol,
        ..ode::Settings::default()
    }
}

/// Newton settings of a problem's solver table (library defaults for what it does not set).
pub fn newton_settings(s: &SolverSpec) -> newton::Settings {
    newton::Settings {
        step_tol: s.newton_tol,
        max_iterations: s.max_iterations,
        ..newton::Settings::default()
    }
}

/// Newton–Poincaré on any return map.
pub fn solve<M: ReturnMap<D>, const D: usize>(
    map: &M,
    guess: [f64; D],
    settings: &SolverSpec,
) -> FixedPoint {
    solve_with(map, guess, &newton_settings(settings))
}

/// Newton–Poincaré on any return map with explicit Newton settings.
pub fn solve_with<M: ReturnMap<D>, const D: usize>(
    map: &M,
    guess: [f64; D],
    settings: &newton::Settings,
) -> FixedPoint {
    newton::solve_fixed_point(
        |u: &DVector<f64>, with_jacobian: bool| {
            if with_jacobian {
                value_and_jacobian(map, u).map(|(v, h)| (v, Some(h)))
            } else {
                let x: [f64; D] = std::array::from_fn(|i| u[i]);
                map.apply(x).map(|y| (DVector::from_column_slice(&y), None))
            }
        },
        DVector::from_column_slice(&guess),
        settings,
    )
}

/// Outcome of a limit-cycle solve.
#[derive(Clone, Debug)]
pub enum LimitCycleStatus {
    /// Newton converged and the converged step simulates.
    Converged,
    /// Newton stopped at its iteration limit with the residual `‖f(u) − u‖∞` below the noise
    /// floor that the optimiser's warm solves accept (Newton's [`Status::Acceptable`]), and
    /// the step simulates.
    ConvergedAtIterationLimit {
        /// Residual at the last iterate.
        residual: f64,
    },
    /// Newton did not converge (never [`Status::Converged`]).
    NotConverged(Status),
    /// Newton converged, but simulating the step from the fixed point failed (the model's
    /// message: fall, running, contact or integration failure).
    StepFailed(String),
}

impl LimitCycleStatus {
    /// Whether a limit cycle was found (either converged variant).
    pub fn is_converged(&self) -> bool {
        matches!(
            self,
            LimitCycleStatus::Converged | LimitCycleStatus::ConvergedAtIterationLimit { .. }
        )
    }

    pub(crate) fn of_newton(s: &Status) -> Self {
        match s {
            Status::Converged => LimitCycleStatus::Converged,
            other => LimitCycleStatus::NotConverged(other.clone()),
        }
    }
}

impl std::fmt::Display for LimitCycleStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LimitCycleStatus::Converged => write!(f, "converged"),
            LimitCycleStatus::ConvergedAtIterationLimit { residual } => {
                write!(f, "converged to residual {residual:.1e} (iteration limit)")
            }
            LimitCycleStatus::NotConverged(s) => match s {
                Status::Converged => write!(f, "converged"),
                Status::MaxIterations | Status::Acceptable => {
                    write!(f, "max_iterations: Newton did not converge")
                }
                Status::SingularJacobian => write!(f, "singular_jacobian: I − H is singular"),
                Status::ModelFailure(m) => write!(f, "model_failure: {m}"),
                Status::LineSearchFailed => {
                    write!(f, "line_search_failed: the residual kept growing")
                }
            },
            LimitCycleStatus::StepFailed(e) => write!(f, "model_failure: {e}"),
        }
    }
}

/// Written as its text (`"converged"`, `"max_iterations: …"`, `"model_failure: …"`).
impl Serialize for LimitCycleStatus {
    fn serialize<Ser: serde::Serializer>(&self, s: Ser) -> Result<Ser::Ok, Ser::Error> {
        s.collect_str(self)
    }
}

/// Floquet multipliers `[re, im]` as text: `0.4334, 0.3705+0.1837i, …`.
pub fn format_multipliers(m: &[[f64; 2]]) -> String {
    m.iter()
        .map(|[a, b]| {
            if *b == 0.0 {
                format!("{a:.4}")
            } else {
                format!("{a:.4}{b:+.4}i")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Floquet multipliers `[re, im]` and spectral radius of a Newton result (empty and NaN
/// without a Jacobian).
pub fn floquet(fp: &FixedPoint) -> (Vec<[f64; 2]>, f64) {
    match &fp.jacobian {
        Some(h) => (
            newton::floquet_multipliers(h)
                .into_iter()
                .map(|(a, b)| [a, b])
                .collect(),
            newton::spectral_radius(h),
        ),
        None => (Vec::new(), f64::NAN),
    }
}

/// Normalizations of the flat-foot walker's metrics.
pub fn normalization(g: &Geometry) -> Normalization {
    Normalization {
        leg_length: g.leg_length,
        gravity: g.gravity,
        thesis_mass: g.hip_mass + 2.0 * g.leg_mass,
        total_mass: g.total_mass(),
    }
}

/// Metrics of one simulated step.
pub fn step_metrics(g: &Geometry, s: &Step<f64>) -> GaitMetrics {
    GaitMetrics::new(
        StepMeasures {
            advance: s.advance,
            period: s.period,
            work: s.work,
        },
        normalization(g),
    )
}

/// Builds the f64 walker of a problem.
pub fn walker(p: &FlatFootSpec) -> simulate::Walker<f64> {
    simulate::Walker {
        geometry: p.geometry.clone(),
        actuation: p.actuation.actuation(),
        fall_angle: p.fall_angle_deg.to_radians(),
    }
}

/// The flat-foot walker of a problem (Ch. 3) as a [`Walker`]: section `(θ1, θ2, θ̇1)` right
/// after the trailing toe lifts off.
pub struct FlatFootCycle<'a> {
    /// The problem.
    pub spec: &'a FlatFootSpec,
    /// Its walker.
    pub walker: simulate::Walker<f64>,
    /// Its simulation settings.
    pub settings: SimSettings,
}

impl<'a> FlatFootCycle<'a> {
    /// The walker of `spec` with its simulation settings.
    pub fn new(spec: &'a FlatFootSpec) -> Self {
        FlatFootCycle {
            walker: walker(spec),
            settings: sim_settings(&spec.solver),
            spec,
        }
    }
}

impl Walker for FlatFootCycle<'_> {
    type Section = [f64; 3];
    type StepError = crate::hybrid::Failure;

    fn model(&self) -> &'static str {
        "flat_foot"
    }
    fn parameters(&self) -> serde_json::Value {
        let p = self.spec;
        serde_json::json!({
            "geometry": p.geometry,
            "actuation": p.actuation,
            "fall_angle_deg": p.fall_angle_deg,
            "solver": p.solver,
        })
    }
    fn newton_settings(&self) -> newton::Settings {
        newton_settings(&self.spec.solver)
    }
    fn fixed_point_with(
        &self,
        guess: &[f64; 3],
        settings: &newton::Settings,
    ) -> (FixedPoint, [f64; 3]) {
        let map = FlatFootMap {
            walker: &self.walker,
            settings: &self.settings,
        };
        let fp = solve_with(&map, *guess, settings);
        let u = [fp.u[0], fp.u[1], fp.u[2]];
        (fp, u)
    }
    fn independent_states(&self, u: &[f64; 3]) -> FixedPointValues {
        FixedPointValues::new(&FLAT_FOOT_STATES, u)
    }
    fn section_state(&self, u: &[f64; 3]) -> BTreeMap<String, Vec<f64>> {
        let mut state = BTreeMap::new();
        if let Ok((q, qd)) = step_map::section_state(&self.spec.geometry, u) {
            state.insert("q".into(), q.to_vec());
            state.insert("qdot".into(), qd.to_vec());
        }
        state
    }
    fn step_report(&self, u: &[f64; 3]) -> Result<StepReport, Self::StepError> {
        let s = step_map::step(&self.walker, u, &self.settings, None)?;
        Ok(StepReport {
            postures: s.postures.iter().map(|p| p.0.clone()).collect(),
            heel_off: has_heel_off(&s.postures),
            metrics: Metrics::FlatFoot(step_metrics(&self.spec.geometry, &s)),
            events: s.events,
        })
    }
}

/// Limit cycle of the flat-foot walker from `guess`.
pub fn flat_foot(p: &FlatFootSpec, guess: [f64; 3]) -> LimitCycleReport {
    cycle::limit_cycle(&FlatFootCycle::new(p), &guess)
}

/// [`flat_foot`] with explicit Newton settings (the problem's solver table sets only the
/// integration).
pub fn flat_foot_with(
    p: &FlatFootSpec,
    guess: [f64; 3],
    newton: &newton::Settings,
) -> LimitCycleReport {
    cycle::limit_cycle_with(&FlatFootCycle::new(p), &guess, newton)
}

/// The simplest walker of a problem as a [`Walker`]: section `(θ, θ̇)` of the stance leg
/// right after heel strike.
pub struct SimplestCycle<'a> {
    /// The problem.
    pub spec: &'a SimplestSpec,
    /// Its walker.
    pub walker: SimplestWalker,
}

impl<'a> SimplestCycle<'a> {
    /// The walker of `spec`.
    pub fn new(spec: &'a SimplestSpec) -> Self {
        SimplestCycle {
            walker: SimplestWalker {
                slope: spec.slope,
                ode: ode_settings(&spec.solver),
                max_step_time: spec.solver.max_step_time,
            },
            spec,
        }
    }
}

impl Walker for SimplestCycle<'_> {
    type Section = [f64; 2];
    type StepError = crate::models::simplest::SimplestFailure;

    fn model(&self) -> &'static str {
        "simplest_walker"
    }
    fn parameters(&self) -> serde_json::Value {
        serde_json::json!({ "slope": self.spec.slope, "solver": self.spec.solver })
    }
    fn newton_settings(&self) -> newton::Settings {
        newton_settings(&self.spec.solver)
    }
    fn fixed_point_with(
        &self,
        guess: &[f64; 2],
        settings: &newton::Settings,
    ) -> (FixedPoint, [f64; 2]) {
        let fp = solve_with(&self.walker, *guess, settings);
        let u = [fp.u[0], fp.u[1]];
        (fp, u)
    }
    fn independent_states(&self, u: &[f64; 2]) -> FixedPointValues {
        FixedPointValues::new(&["theta", "dtheta"], u)
    }
    fn section_state(&self, u: &[f64; 2]) -> BTreeMap<String, Vec<f64>> {
        let mut state = BTreeMap::new();
        state.insert("q".to_string(), vec![u[0], 2.0 * u[0]]);
        state.insert(
            "qdot".to_string(),
            vec![u[1], (1.0 - (2.0 * u[0]).cos()) * u[1]],
        );
        state
    }
    fn step_report(&self, u: &[f64; 2]) -> Result<StepReport, Self::StepError> {
        let s = self.walker.step(u)?;
        let step_length = 2.0 * s.theta_minus.abs().sin();
        Ok(StepReport {
            postures: vec!["SSP".into(), "HS".into()],
            heel_off: false,
            metrics: Metrics::Simplest(SimplestMetrics {
                step_length,
                step_period: s.period,
                froude: step_length / s.period,
                cot: self.spec.slope.sin(),
            }),
            events: Vec::new(),
        })
    }
}

/// Limit cycle of the simplest walker.
pub fn simplest(p: &SimplestSpec) -> LimitCycleReport {
    let guess = [p.guess.theta, p.guess.dtheta];
    cycle::limit_cycle(&SimplestCycle::new(p), &guess)
}
