//! Problem files: TOML descriptions of a model, its parameters, the task and solver settings.
//!
//! Every table rejects unknown fields; after parsing, every number is checked for physical
//! sense, and errors name the offending field (`actuation.k_ft must be > 0, got -1`). Units are
//! SI throughout (kg, m, s, rad, N·m); angles in files are radians unless the field name ends in
//! `_deg`.
//!
//! Two families: walker problems ([`Problem`]: `model = "flat_foot"`, `"simplest_walker"` or
//! `"kneed"`,
//! for `limit-cycle`, `simulate`, `sweep`, `optimise` and `calibrate`) and gait-planning
//! problems ([`PlanProblem`]: `model = "five_link"`, for `plan`). Each loader refuses the other
//! family's files, naming the command that takes them.

pub mod kneed;
pub mod parameters;

pub use kneed::KneedProblem;

use crate::models::five_link::FiveLink;
use crate::models::flat_foot::{Actuation, Geometry};
use crate::planning::{default_settings, gcipm, ClearanceProfile, GaitSpec, Objective, Scheme};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use stride_solvers::sqp::Settings;

/// The reference gait of Section 3.5.1, embedded as the default problem.
pub const REFERENCE_GAIT: &str = include_str!("../../problems/reference_gait.toml");

/// The gait-planning case `ref_T1.5` (`problems/five_link_ch2.toml`), the default of
/// `stride plan`.
pub const FIVE_LINK_CH2: &str = include_str!("../../problems/five_link_ch2.toml");

/// How messages name the embedded [`FIVE_LINK_CH2`].
pub const FIVE_LINK_CH2_ORIGIN: &str = "<embedded five_link_ch2.toml>";
/// The shipped `problems/five_link_fast.toml` (the fast_T1.0 case of the benchmark NLP).
pub const FIVE_LINK_FAST: &str = include_str!("../../problems/five_link_fast.toml");

/// The `model` of gait-planning files.
pub const PLAN_MODEL: &str = "five_link";

/// Why a problem could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Not valid TOML for the schema (unknown field, wrong type, missing field).
    #[error("{origin}: {message}")]
    Parse {
        /// File name or `<embedded>`.
        origin: String,
        /// Parser message (names the field and position).
        message: String,
    },
    /// A value is non-physical or out of range.
    #[error("{origin}: {field} {message}")]
    Invalid {
        /// File name or `<embedded>`.
        origin: String,
        /// Dotted field path.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Integration and Newton settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// Relative tolerance of the Runge–Kutta integrator.
    pub rtol: f64,
    /// Absolute tolerance of the integrator.
    pub atol: f64,
    /// Newton convergence threshold on `|Δu|∞`.
    pub newton_tol: f64,
    /// Newton iteration limit.
    pub max_iterations: usize,
    /// Longest simulated step \[s\] before the step map gives up.
    pub max_step_time: f64,
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: 1e-12,
            newton_tol: 1e-10,
            max_iterations: 30,
            max_step_time: 10.0,
        }
    }
}

/// Spring, damper and torque parameters as written in a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationSpec {
    /// Frontside ankle stiffness `K_ft` [N·m/rad].
    pub k_ft: f64,
    /// Backside-to-frontside stiffness ratio `r` [-] (1: uniform ankle stiffness).
    #[serde(default = "one")]
    pub ratio: f64,
    /// Hip spring stiffness `K_h` [N·m/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub k_h: f64,
    /// Ankle damping `B_a` [N·m·s/rad] (not in Table 3.2: identified by `stride calibrate`).
    pub b_a: f64,
    /// Hip torque `τ_hip` [N·m] applied in single support.
    pub tau_hip: f64,
}

fn one() -> f64 {
    1.0
}

impl ActuationSpec {
    /// As model parameters.
    pub fn actuation(&self) -> Actuation<f64> {
        Actuation {
            k_ft: self.k_ft,
            ratio: self.ratio,
            k_h: self.k_h,
            b_a: self.b_a,
            tau_hip: self.tau_hip,
        }
    }
}

/// Initial guess of the section state `(θ1, θ2, θ̇1)` [rad, rad, rad/s].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFootGuess {
    /// Leg 1 (front, flat foot) angle \[rad\].
    pub theta1: f64,
    /// Leg 2 (rear, on its toe) angle \[rad\].
    pub theta2: f64,
    /// Leg 1 angular velocity [rad/s].
    pub dtheta1: f64,
}

/// Record of a `stride calibrate` run, kept in the problem file it produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRecord {
    /// Method and settings, in words.
    pub method: String,
    /// Command that regenerates it.
    pub command: String,
    /// Parameters fitted (dotted names).
    pub fitted: Vec<String>,
    /// Weighted least-squares cost `½ Σ r_i²` at the optimum.
    pub cost: f64,
    /// Relative residual (ours − thesis) / thesis per target.
    pub residuals: BTreeMap<String, f64>,
    /// Optimiser iterations.
    pub iterations: usize,
}

impl CalibrationRecord {
    /// Checks the record: fitted names are parameters, the cost is finite and ≥ 0, residuals
    /// are finite and named after calibration targets; errors name the field.
    fn validate(&self) -> Result<(), (String, String)> {
        use crate::studies::calibrate::REFERENCE_TARGETS;
        for (i, name) in self.fitted.iter().enumerate() {
            crate::studies::sweep::check_parameter(&format!("calibration.fitted[{i}]"), name)?;
        }
        let mut c = Checker::default();
        c.non_negative("calibration.cost", self.cost);
        for (name, v) in &self.residuals {
            let field = format!("calibration.residuals.{name}");
            if REFERENCE_TARGETS.iter().any(|t| t.name == name) {
                c.finite(&field, *v);
            } else {
                let known: Vec<&str> = REFERENCE_TARGETS.iter().map(|t| t.name).collect();
                c.fail(
                    &field,
                    format!("is not a calibration target (known: {})", known.join(", ")),
                );
            }
        }
        c.result()
    }
}

/// A flat-foot walker problem (`model = "flat_foot"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatFootProblem {
    /// Must be `"flat_foot"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Masses and lengths (defaults: Table 3.2).
    #[serde(default)]
    pub geometry: Geometry,
    /// Springs, damper and hip torque.
    pub actuation: ActuationSpec,
    /// Stance-leg angle beyond which the walker has fallen \[deg\].
    #[serde(default = "sixty")]
    pub fall_angle_deg: f64,
    /// Newton starting point.
    pub guess: FlatFootGuess,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// How the unknown parameters were identified, if they were.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationRecord>,
    /// A parameter study (`stride sweep`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<crate::studies::sweep::SweepSpec>,
    /// A design optimisation (`stride optimise`); defaults apply without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimise: Option<crate::studies::optimise::OptimiseSpec>,
}

fn sixty() -> f64 {
    60.0
}

/// Guess for the simplest walker's section state `(θ, θ̇)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplestGuess {
    /// Stance-leg angle from the slope normal right after heel strike \[rad\].
    pub theta: f64,
    /// Its rate [rad/s, in units of √(g/l)].
    pub dtheta: f64,
}

/// The simplest walking model of Garcia et al. (1998) (`model = "simplest_walker"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimplestProblem {
    /// Must be `"simplest_walker"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Slope angle γ \[rad\].
    pub slope: f64,
    /// Newton starting point.
    pub guess: SimplestGuess,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSpec,
}

/// Any problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// Chapter 3 walker.
    FlatFoot(Box<FlatFootProblem>),
    /// Garcia's simplest walker.
    Simplest(SimplestProblem),
    /// A kneed walker (Ch. 4 prototype, McGeer's and Chen's walkers).
    Kneed(Box<KneedProblem>),
}

/// The `model` string of a problem file (read before the file is parsed against a schema).
pub fn model_name(text: &str, origin: &str) -> Result<String, ProblemError> {
    let parse = |message: String| ProblemError::Parse {
        origin: origin.to_string(),
        message,
    };
    let value: toml::Table = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
    match value.get("model") {
        Some(toml::Value::String(s)) => Ok(s.clone()),
        Some(_) => Err(parse("field `model` must be a string".into())),
        None => Err(parse(format!(
            "missing field `model` (\"flat_foot\", \"simplest_walker\" or \"{PLAN_MODEL}\")"
        ))),
    }
}

/// Reads the file at `path` and parses it with `from_toml`.
fn read_with<T>(
    path: &Path,
    from_toml: fn(&str, &str) -> Result<T, ProblemError>,
) -> Result<T, ProblemError> {
    let origin = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ProblemError::Io {
        path: origin.clone(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| ProblemError::Parse {
        origin: origin.clone(),
        message: not_utf8(e.as_bytes(), e.utf8_error().valid_up_to()),
    })?;
    from_toml(&text, &origin)
}

/// Where the first invalid byte of a file that is not UTF-8 text is (line and column from 1,
/// the column counted in bytes).
fn not_utf8(bytes: &[u8], valid_up_to: usize) -> String {
    let before = &bytes[..valid_up_to];
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    let column = 1 + valid_up_to
        - before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
    format!(
        "not UTF-8 text: invalid byte 0x{:02X} at line {line}, column {column}",
        bytes[valid_up_to]
    )
}

/// A validation failure as a [`ProblemError`].
fn invalid(origin: &str) -> impl Fn((String, String)) -> ProblemError + '_ {
    move |(field, message)| ProblemError::Invalid {
        origin: origin.to_string(),
        field,
        message,
    }
}

impl Problem {
    /// Parses and validates TOML text; `origin` names it in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Problem, ProblemError> {
        let parse = |message: String| ProblemError::Parse {
            origin: origin.to_string(),
            message,
        };
        let model = model_name(text, origin)?;
        let problem = match model.as_str() {
            "flat_foot" => Problem::FlatFoot(Box::new(
                toml::from_str(text).map_err(|e| parse(e.to_string()))?,
            )),
            "simplest_walker" => {
                Problem::Simplest(toml::from_str(text).map_err(|e| parse(e.to_string()))?)
            }
            "kneed" => Problem::Kneed(Box::new(
                toml::from_str(text).map_err(|e| parse(e.to_string()))?,
            )),
            PLAN_MODEL => {
                return Err(parse(format!(
                    "model `{PLAN_MODEL}` is a gait-planning problem: run it with `stride plan {origin}`"
                )))
            }
            other => {
                return Err(parse(format!(
                    "unknown model `{other}` (expected \"flat_foot\", \"simplest_walker\", \"kneed\" or \"{PLAN_MODEL}\")"
                )))
            }
        };
        problem.validate().map_err(invalid(origin))?;
        Ok(problem)
    }

    /// Reads a file, or the embedded reference gait when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Problem, ProblemError> {
        match path {
            None => Problem::from_toml(REFERENCE_GAIT, "<embedded reference_gait.toml>"),
            Some(p) => read_with(p, Problem::from_toml),
        }
    }

    /// Solver settings of either model.
    pub fn solver(&self) -> &SolverSpec {
        match self {
            Problem::FlatFoot(p) => &p.solver,
            Problem::Simplest(p) => &p.solver,
            Problem::Kneed(p) => &p.solver,
        }
    }

    /// Applies the checks of [`Problem::from_toml`] to a problem built in code; `origin` names
    /// it in messages. The error names the offending field as it would be written in a file.
    pub fn check(&self, origin: &str) -> Result<(), ProblemError> {
        self.validate().map_err(invalid(origin))
    }

    fn validate(&self) -> Result<(), (String, String)> {
        match self {
            Problem::FlatFoot(p) => {
                p.validate_model()?;
                p.validate_studies()
            }
            Problem::Simplest(p) => {
                let mut c = Checker::default();
                c.range("slope", p.slope, 0.0, 0.1);
                c.range("guess.theta", p.guess.theta, 0.0, 1.0);
                c.finite("guess.dtheta", p.guess.dtheta);
                check_solver(&mut c, &p.solver);
                c.result()
            }
            Problem::Kneed(p) => p.validate(),
        }
    }
}

impl FlatFootProblem {
    /// Checks the model, the guess and the solver settings for physical sense, as when the
    /// problem is read from a file (the study tables are checked separately); `Err((field,
    /// message))` names the first offending field. Every problem variant a study generates
    /// goes through this ([`crate::studies::sweep::problem_at`]).
    pub fn validate_model(&self) -> Result<(), (String, String)> {
        let mut c = Checker::default();
        let g = &self.geometry;
        for (name, v) in [
            ("hip_mass", g.hip_mass),
            ("leg_mass", g.leg_mass),
            ("foot_mass", g.foot_mass),
            ("leg_length", g.leg_length),
            ("ankle_to_toe", g.ankle_to_toe),
            ("ankle_to_heel", g.ankle_to_heel),
            ("ankle_height", g.ankle_height),
            ("gravity", g.gravity),
        ] {
            c.positive(&format!("geometry.{name}"), v);
        }
        c.range("geometry.leg_com", g.leg_com, 0.0, g.leg_length);
        c.range("geometry.foot_com", g.foot_com, 0.0, g.ankle_to_toe);
        let a = &self.actuation;
        c.positive("actuation.k_ft", a.k_ft);
        c.positive("actuation.ratio", a.ratio);
        c.non_negative("actuation.k_h", a.k_h);
        c.non_negative("actuation.b_a", a.b_a);
        c.finite("actuation.tau_hip", a.tau_hip);
        c.range("fall_angle_deg", self.fall_angle_deg, 1.0, 89.0);
        c.range("guess.theta1", self.guess.theta1, -1.5, 1.5);
        c.range("guess.theta2", self.guess.theta2, -1.5, 1.5);
        c.finite("guess.dtheta1", self.guess.dtheta1);
        check_solver(&mut c, &self.solver);
        c.result()
    }

    /// The calibration record, and the `[optimise]` and `[sweep]` tables, each value they generate checked against the
    /// problem: a grid value or a design-variable bound that gives an invalid problem is
    /// rejected here, naming the grid axis or the bound.
    fn validate_studies(&self) -> Result<(), (String, String)> {
        if let Some(record) = &self.calibration {
            record.validate()?;
        }
        if let Some(spec) = &self.optimise {
            spec.validate()?;
            spec.check_against(self)?;
        }
        if let Some(spec) = &self.sweep {
            crate::studies::sweep::Grid::for_problem(spec, self)?;
        }
        Ok(())
    }

    /// A copy without the study tables and calibration record (the model, guess and solver
    /// settings only), cheap to clone however large the `[sweep]` table.
    pub fn model_only(&self) -> FlatFootProblem {
        FlatFootProblem {
            model: self.model.clone(),
            title: self.title.clone(),
            geometry: self.geometry.clone(),
            actuation: self.actuation.clone(),
            fall_angle_deg: self.fall_angle_deg,
            guess: self.guess.clone(),
            solver: self.solver.clone(),
            calibration: None,
            sweep: None,
            optimise: None,
        }
    }
}

/// The solver-table checks shared by both walker models.
fn check_solver(c: &mut Checker, s: &SolverSpec) {
    c.range("solver.rtol", s.rtol, 1e-14, 1e-3);
    c.range("solver.atol", s.atol, 1e-16, 1e-3);
    c.range("solver.newton_tol", s.newton_tol, 1e-15, 1e-2);
    c.positive("solver.max_step_time", s.max_step_time);
    if s.max_iterations == 0 {
        c.fail("solver.max_iterations", "must be at least 1".into());
    }
}

/// Default number of intervals `N` of a gait-planning problem.
pub const DEFAULT_INTERVALS: usize = 40;

/// The benchmark's values for everything of a gait-planning problem but the gait.
fn benchmark() -> GaitSpec {
    GaitSpec::reference(DEFAULT_INTERVALS, Scheme::Trap)
}

/// The `[gait]` table of a gait-planning problem (benchmark Section 3, Eq. 2.25).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitTable {
    /// Step length `S_L` \[m\]: the swing ankle goes from `−S_L` to `+S_L`.
    pub step_length: f64,
    /// Hip height at touchdown `Z_hip*` \[m\].
    pub hip_height: f64,
    /// Swing-ankle height `H_m` \[m\] demanded at `t = T/2`.
    pub clearance: f64,
    /// Step period `T` \[s\].
    pub period: f64,
}

/// The `[transcription]` table (benchmark Section 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TranscriptionTable {
    /// Number of intervals `N` (even; nodes `t_k = k T/N`, `k = 0..N`).
    pub nodes: usize,
    /// `"trap"` or `"hs"`.
    pub scheme: Scheme,
}

impl Default for TranscriptionTable {
    /// [`DEFAULT_INTERVALS`] intervals, trapezoidal.
    fn default() -> Self {
        let r = benchmark();
        Self {
            nodes: r.intervals,
            scheme: r.scheme,
        }
    }
}

/// The `[objective]` table (benchmark Section 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectiveTable {
    /// `"cot"` (the benchmark's) or `"torque2"`.
    pub kind: Objective,
    /// Torque regularisation `ε_τ` \[1/(N·m·s)\].
    pub eps_tau: f64,
    /// Torque-rate regularisation `ε_r` \[s/(N·m)\].
    pub eps_rate: f64,
}

impl Default for ObjectiveTable {
    /// The benchmark's objective and weights.
    fn default() -> Self {
        let r = benchmark();
        Self {
            kind: r.objective,
            eps_tau: r.eps_tau,
            eps_rate: r.eps_rate,
        }
    }
}

/// The `[constraints]` table (benchmark Section 4, items 5, 6 and 8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintsTable {
    /// Ground friction coefficient of the path rows `|F_x / F_z| ≤ μ` \[-\].
    pub friction: f64,
    /// Friction coefficient of the impact rows `|Λ_x| ≤ μ Λ_z` \[-\].
    pub impact_friction: f64,
    /// Bound on the normalized CMP–ZMP separation `|Ḣ / F_z| / L_f` \[-\].
    pub cmp_ratio: f64,
    /// Upper bound of both knee ranges `θ_1 − θ_2` and `θ_5 − θ_4` \[rad\].
    pub knee_max: f64,
}

impl Default for ConstraintsTable {
    /// The benchmark's limits.
    fn default() -> Self {
        let r = benchmark();
        Self {
            friction: r.friction,
            impact_friction: r.impact_friction,
            cmp_ratio: r.cmp_ratio,
            knee_max: r.knee_max,
        }
    }
}

/// The `[solver]` table of a gait-planning problem: SQP settings (the others are the
/// planner's, [`default_settings`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSolverTable {
    /// SQP iteration limit.
    pub max_iterations: usize,
    /// Constraint tolerance: max-norm of the row violation (each row in its own unit).
    pub tol_constraint: f64,
    /// Relative stationarity tolerance `‖∇L‖∞ / max(1, ‖∇f‖∞)` \[-\].
    pub tol_stationarity: f64,
}

impl Default for PlanSolverTable {
    /// The planner's defaults.
    fn default() -> Self {
        let s = default_settings();
        Self {
            max_iterations: s.max_iterations,
            tol_constraint: s.tol_constraint,
            tol_stationarity: s.tol_stationarity,
        }
    }
}

/// The task velocity right before touchdown of the framework planner (`[framework]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PreImpactVelocity {
    /// Given values `(Ẋ_hip, Ż_hip, ẋ_ankle, ż_ankle, θ̇_3)` \[m/s, rad/s\] (Table 2.3's by
    /// default).
    Given([f64; 5]),
    /// `"impact_map"`: derived from the initial velocity through the model's plastic impact
    /// (Eq. 2.23).
    Keyword(String),
}

/// Keyword of [`PreImpactVelocity::Keyword`].
pub const IMPACT_MAP: &str = "impact_map";

/// The `[framework]` table: the thesis's GCIPM planner (`stride plan --method gcipm`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameworkTable {
    /// `𝕏̇(0) = (Ẋ_hip, Ż_hip, ẋ_ankle, ż_ankle, θ̇_3)` \[m/s, rad/s\] (Eq. 2.25).
    pub initial_velocity: [f64; 5],
    /// `𝕏̇(T⁻)`: values, or `"impact_map"`.
    pub pre_impact_velocity: PreImpactVelocity,
    /// Number of Hermite–Simpson intervals of the BVP (even).
    pub nodes: usize,
}

impl Default for FrameworkTable {
    /// Eq. 2.25's initial velocity, Table 2.3's pre-impact velocity, 200 intervals.
    fn default() -> Self {
        Self {
            initial_velocity: gcipm::THESIS_INITIAL_VELOCITY,
            pre_impact_velocity: PreImpactVelocity::Given(gcipm::THESIS_PRE_IMPACT_VELOCITY),
            nodes: gcipm::DEFAULT_INTERVALS,
        }
    }
}

impl FrameworkTable {
    fn validate(&self, c: &mut Checker) {
        let check = |c: &mut Checker, name: &str, v: &[f64; 5]| {
            for (i, x) in v.iter().enumerate() {
                c.finite(&format!("framework.{name}[{i}]"), *x);
            }
            for i in [0, 2] {
                if v[i] == 0.0 {
                    c.fail(
                        &format!("framework.{name}[{i}]"),
                        "must be nonzero: the path slope Ż/Ẋ needs a horizontal velocity".into(),
                    );
                }
            }
            if v[4] != 0.0 {
                c.fail(
                    &format!("framework.{name}[4]"),
                    format!(
                        "(θ̇_3) must be 0: the framework keeps the torso upright (Eq. 2.10), got {}",
                        v[4]
                    ),
                );
            }
        };
        check(c, "initial_velocity", &self.initial_velocity);
        match &self.pre_impact_velocity {
            PreImpactVelocity::Given(v) => check(c, "pre_impact_velocity", v),
            PreImpactVelocity::Keyword(k) if k == IMPACT_MAP => {}
            PreImpactVelocity::Keyword(k) => c.fail(
                "framework.pre_impact_velocity",
                format!("must be five numbers or \"{IMPACT_MAP}\", got \"{k}\""),
            ),
        }
        if self.nodes < 4 || !self.nodes.is_multiple_of(2) || self.nodes > 4000 {
            c.fail(
                "framework.nodes",
                format!("must be even and in [4, 4000], got {}", self.nodes),
            );
        }
    }
}

/// A gait-planning problem for the five-link biped of Chapter 2 (`model = "five_link"`), the
/// input of `stride plan`. Only `[gait]` is required; the other tables default to the
/// benchmark's values (`docs/five_link_nlp.md`). Validation errors name the field
/// as written in the file (`gait.period`, `transcription.nodes`, `geometry.mass[2]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanProblem {
    /// Must be `"five_link"`.
    pub model: String,
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// Case label (e.g. `"ref_T1.5"`).
    #[serde(default)]
    pub case: String,
    /// Masses, lengths, inertias and foot extent (defaults: Table 2.2).
    #[serde(default)]
    pub geometry: FiveLink,
    /// Step length, hip height, clearance and period.
    pub gait: GaitTable,
    /// Number of intervals and scheme.
    #[serde(default)]
    pub transcription: TranscriptionTable,
    /// Objective and regularisation.
    #[serde(default)]
    pub objective: ObjectiveTable,
    /// Friction, CMP and knee limits.
    #[serde(default)]
    pub constraints: ConstraintsTable,
    /// Optional swing-clearance profile (not in the benchmark).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_profile: Option<ClearanceProfile>,
    /// SQP settings.
    #[serde(default)]
    pub solver: PlanSolverTable,
    /// The framework planner's velocities and grid (`stride plan --method gcipm`).
    #[serde(default)]
    pub framework: FrameworkTable,
}

impl PlanProblem {
    /// Parses and validates TOML text; `origin` names it in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ProblemError> {
        let parse = |message: String| ProblemError::Parse {
            origin: origin.to_string(),
            message,
        };
        let model = model_name(text, origin)?;
        if model != PLAN_MODEL {
            return Err(parse(format!(
                "model `{model}` is not a gait-planning problem: `stride plan` needs model = \"{PLAN_MODEL}\" (limit-cycle, simulate, sweep, optimise and calibrate take `{model}` files)"
            )));
        }
        let problem: Self = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
        problem.validate().map_err(invalid(origin))?;
        Ok(problem)
    }

    /// Reads a file, or the embedded `five_link_ch2.toml` when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Self, ProblemError> {
        match path {
            None => Self::from_toml(FIVE_LINK_CH2, FIVE_LINK_CH2_ORIGIN),
            Some(p) => read_with(p, Self::from_toml),
        }
    }

    /// The planning specification.
    pub fn spec(&self) -> GaitSpec {
        GaitSpec {
            model: self.geometry.clone(),
            step_length: self.gait.step_length,
            hip_height: self.gait.hip_height,
            clearance: self.gait.clearance,
            period: self.gait.period,
            intervals: self.transcription.nodes,
            scheme: self.transcription.scheme,
            objective: self.objective.kind,
            eps_tau: self.objective.eps_tau,
            eps_rate: self.objective.eps_rate,
            friction: self.constraints.friction,
            impact_friction: self.constraints.impact_friction,
            cmp_ratio: self.constraints.cmp_ratio,
            knee_max: self.constraints.knee_max,
            clearance_profile: self.clearance_profile,
        }
    }

    /// The SQP settings.
    pub fn settings(&self) -> Settings {
        Settings {
            max_iterations: self.solver.max_iterations,
            tol_constraint: self.solver.tol_constraint,
            tol_stationarity: self.solver.tol_stationarity,
            ..default_settings()
        }
    }

    /// The framework planner's specification.
    pub fn framework_spec(&self) -> gcipm::FrameworkSpec {
        let f = &self.framework;
        gcipm::FrameworkSpec {
            gait: self.spec(),
            initial_velocity: f.initial_velocity,
            pre_impact_velocity: match f.pre_impact_velocity {
                PreImpactVelocity::Given(v) => Some(v),
                PreImpactVelocity::Keyword(_) => None,
            },
            intervals: f.nodes,
        }
    }

    fn validate(&self) -> Result<(), (String, String)> {
        let mut c = Checker::default();
        if let Err((field, message)) = self.spec().validate() {
            c.fail(&plan_file_field(&field), message);
        }
        let s = &self.solver;
        if s.max_iterations == 0 {
            c.fail("solver.max_iterations", "must be at least 1".into());
        }
        c.positive("solver.tol_constraint", s.tol_constraint);
        c.positive("solver.tol_stationarity", s.tol_stationarity);
        self.framework.validate(&mut c);
        c.result()
    }
}

/// The name in a gait-planning file (`table.field`) of a [`GaitSpec::validate`] field.
pub fn plan_file_field(field: &str) -> String {
    let table = match field {
        "step_length" | "hip_height" | "clearance" | "period" => "gait",
        "nodes" => "transcription",
        "eps_tau" | "eps_rate" => "objective",
        "friction" | "impact_friction" | "cmp_ratio" | "knee_max" => "constraints",
        _ => return field.to_string(),
    };
    format!("{table}.{field}")
}

/// Collects the first validation failure.
#[derive(Default)]
struct Checker {
    first: Option<(String, String)>,
}

impl Checker {
    fn fail(&mut self, field: &str, message: String) {
        if self.first.is_none() {
            self.first = Some((field.to_string(), message));
        }
    }
    fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(field, format!("must be a finite number, got {v}"));
            return false;
        }
        true
    }
    fn positive(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v <= 0.0 {
            self.fail(field, format!("must be > 0, got {v}"));
        }
    }
    fn non_negative(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v < 0.0 {
            self.fail(field, format!("must be ≥ 0, got {v}"));
        }
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(field, v) && !(lo..=hi).contains(&v) {
            self.fail(field, format!("must lie in [{lo}, {hi}], got {v}"));
        }
    }
    fn result(self) -> Result<(), (String, String)> {
        match self.first {
            None => Ok(()),
            Some(e) => Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_planning_cases_are_the_benchmarks() {
        let p = PlanProblem::load(None).unwrap();
        assert_eq!(p.case, "ref_T1.5");
        assert_eq!(p.spec(), GaitSpec::reference(40, Scheme::Trap));
        assert_eq!(p.settings(), default_settings());
        let fast = PlanProblem::load(Some(Path::new("problems/five_link_fast.toml"))).unwrap();
        assert_eq!(fast.case, "fast_T1.0");
        assert_eq!(fast.spec(), GaitSpec::fast(40, Scheme::Trap));
        // Leaving out every optional table gives the same problem.
        let minimal = "model = \"five_link\"\n[gait]\nstep_length = 0.15\nhip_height = 0.65\nclearance = 0.1\nperiod = 1.5\n";
        let m = PlanProblem::from_toml(minimal, "minimal").unwrap();
        assert_eq!(m.spec(), p.spec());
        assert_eq!(m.settings(), p.settings());
    }

    #[test]
    fn planning_errors_name_the_field_in_the_file() {
        for (from, to, field) in [
            ("period = 1.5", "period = -1.5", "gait.period"),
            ("nodes = 40", "nodes = 41", "transcription.nodes"),
            ("friction = 0.7", "friction = nan", "constraints.friction"),
            ("eps_rate = 1e-3", "eps_rate = -1.0", "objective.eps_rate"),
            (
                "max_iterations = 800",
                "max_iterations = 0",
                "solver.max_iterations",
            ),
            (
                "tol_constraint = 1e-8",
                "tol_constraint = inf",
                "solver.tol_constraint",
            ),
            (
                "inertia = [0.002,",
                "inertia = [-0.002,",
                "geometry.inertia[0]",
            ),
            (
                "# [clearance_profile]\n# fraction = 0.5",
                "[clearance_profile]\nfraction = 1.5",
                "clearance_profile.fraction",
            ),
        ] {
            assert!(FIVE_LINK_CH2.contains(from), "{from}");
            let err = PlanProblem::from_toml(&FIVE_LINK_CH2.replace(from, to), "t").unwrap_err();
            assert!(
                matches!(&err, ProblemError::Invalid { field: f, .. } if f == field),
                "{from} → {to}: {err}"
            );
        }
        let unknown = FIVE_LINK_CH2.replace("period = 1.5", "period = 1.5\nspeed = 2");
        let err = PlanProblem::from_toml(&unknown, "t").unwrap_err();
        assert!(err.to_string().contains("speed"), "{err}");
        // Each family's loader refuses the other's files and names the command to use.
        let err = PlanProblem::from_toml(REFERENCE_GAIT, "flat").unwrap_err();
        assert!(err.to_string().contains("five_link"), "{err}");
        let err = Problem::from_toml(FIVE_LINK_CH2, "plan.toml").unwrap_err();
        assert!(err.to_string().contains("stride plan plan.toml"), "{err}");
    }
}
