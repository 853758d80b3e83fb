//! Newton–Poincaré limit cycles with Floquet multipliers, metrics and posture sequence.

use crate::gait::{GaitMetrics, Normalization, StepMeasures};
use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map::{self, has_heel_off, FlatFootMap, Step};
use crate::hybrid::{value_and_jacobian, EventRecord, ReturnMap};
use crate::models::flat_foot::Geometry;
use crate::models::simplest::SimplestWalker;
use crate::studies::spec::{FlatFootSpec, SimplestSpec, SolverSpec};
use nalgebra::DVector;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;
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
pub fn walker(p: &FlatFootSpec) -> Walker<f64> {
    Walker {
        geometry: p.geometry.clone(),
        actuation: p.actuation.actuation(),
        fall_angle: p.fall_angle_deg.to_radians(),
    }
}

/// Limit cycle of the flat-foot walker from `guess`.
pub fn flat_foot(p: &FlatFootSpec, guess: [f64; 3]) -> LimitCycleReport {
    flat_foot_with(p, guess, &newton_settings(&p.solver))
}

/// [`flat_foot`] with explicit Newton settings (the problem's solver table sets only the
/// integration).
pub fn flat_foot_with(
    p: &FlatFootSpec,
    guess: [f64; 3],
    newton: &newton::Settings,
) -> LimitCycleReport {
    let start = Instant::now();
    let w = walker(p);
    let settings = sim_settings(&p.solver);
    let map = FlatFootMap {
        walker: &w,
        settings: &settings,
    };
    let fp = solve_with(&map, guess, newton);
    let u = [fp.u[0], fp.u[1], fp.u[2]];
    let step = step_map::step(&w, &u, &settings, None);
    let wall = start.elapsed().as_secs_f64();
    let mut report = LimitCycleReport {
        parameters: serde_json::json!({
            "geometry": p.geometry,
            "actuation": p.actuation,
            "fall_angle_deg": p.fall_angle_deg,
            "solver": p.solver,
        }),
        wall_time_s: wall,
        ..LimitCycleReport::from_newton(
            "flat_foot",
            &fp,
            FixedPointValues::new(&FLAT_FOOT_STATES, &u),
        )
    };
    match step {
        Ok(s) => {
            report.state.insert("q".into(), s.start.0.to_vec());
            report.state.insert("qdot".into(), s.start.1.to_vec());
            report.postures = s.postures.iter().map(|p| p.0.clone()).collect();
            report.heel_off = has_heel_off(&s.postures);
            report.metrics = Some(Metrics::FlatFoot(step_metrics(&p.geometry, &s)));
            report.events = s.events;
        }
        Err(e) => {
            if report.converged {
                report.converged = false;
                report.status = LimitCycleStatus::StepFailed(e.to_string());
            }
        }
    }
    report
}

/// Limit cycle of the simplest walker.
pub fn simplest(p: &SimplestSpec) -> LimitCycleReport {
    let start = Instant::now();
    let w = SimplestWalker {
        slope: p.slope,
        ode: ode_settings(&p.solver),
        max_step_time: p.solver.max_step_time,
    };
    let fp = solve(&w, [p.guess.theta, p.guess.dtheta], &p.solver);
    let u = [fp.u[0], fp.u[1]];
    let step = w.step(&u);
    let wall = start.elapsed().as_secs_f64();
    let fixed = FixedPointValues::new(&["theta", "dtheta"], &u);
    let mut state = BTreeMap::new();
    state.insert("q".to_string(), vec![u[0], 2.0 * u[0]]);
    state.insert(
        "qdot".to_string(),
        vec![u[1], (1.0 - (2.0 * u[0]).cos()) * u[1]],
    );
    let mut converged = fp.status == Status::Converged;
    let mut status = LimitCycleStatus::of_newton(&fp.status);
    let metrics = match step {
        Ok(s) => {
            let step_length = 2.0 * s.theta_minus.abs().sin();
            Some(Metrics::Simplest(SimplestMetrics {
                step_length,
                step_period: s.period,
                froude: step_length / s.period,
                cot: p.slope.sin(),
            }))
        }
        Err(e) => {
            if converged {
                converged = false;
                status = LimitCycleStatus::StepFailed(e.to_string());
            }
            None
        }
    };
    LimitCycleReport {
        converged,
        status,
        state,
        postures: vec!["SSP".into(), "HS".into()],
        metrics,
        parameters: serde_json::json!({ "slope": p.slope, "solver": p.solver }),
        wall_time_s: wall,
        ..LimitCycleReport::from_newton("simplest_walker", &fp, fixed)
    }
}
