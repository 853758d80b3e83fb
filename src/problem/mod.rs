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

pub mod calibration;
pub mod kneed;
pub mod parameters;

pub use kneed::KneedProblem;

use crate::check::{Checker, FieldError};
use crate::models::five_link::FiveLink;
use crate::models::flat_foot::Geometry;
use crate::planning::{default_settings, gcipm, ClearanceProfile, GaitSpec, Objective, Scheme};
use crate::studies::calibrate::CalibrationRecord;
use crate::studies::limit_cycle::{self, LimitCycleReport};
use crate::studies::optimise::OptimiseSpec;
use crate::studies::spec::{
    ActuationSpec, FlatFootGuess, FlatFootSpec, SimplestGuess, SimplestSpec, SolverSpec,
};
use crate::studies::sweep::SweepSpec;
use serde::{Deserialize, Serialize};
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

/// A flat-foot walker problem file (`model = "flat_foot"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "FlatFootFile", into = "FlatFootFile")]
pub struct FlatFootProblem {
    /// Must be `"flat_foot"`.
    pub model: String,
    /// Free text.
    pub title: String,
    /// The walker: the file's `[geometry]`, `[actuation]`, `fall_angle_deg`, `[guess]` and
    /// `[solver]`.
    pub spec: FlatFootSpec,
    /// How the unknown parameters were identified, if they were.
    pub calibration: Option<CalibrationRecord>,
    /// A parameter study (`stride sweep`).
    pub sweep: Option<SweepSpec>,
    /// A design optimisation (`stride optimise`); defaults apply without it.
    pub optimise: Option<OptimiseSpec>,
}

/// The file's layout: the walker's fields at the top level beside `model`, `title` and the
/// study tables (each documented on [`FlatFootSpec`]).
#[derive(Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FlatFootFile {
    model: String,
    #[serde(default)]
    title: String,
    #[serde(default)]
    geometry: Geometry,
    actuation: ActuationSpec,
    #[serde(default = "fall_angle_deg")]
    fall_angle_deg: f64,
    guess: FlatFootGuess,
    #[serde(default)]
    solver: SolverSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    calibration: Option<CalibrationRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sweep: Option<SweepSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    optimise: Option<OptimiseSpec>,
}

fn fall_angle_deg() -> f64 {
    FlatFootSpec::FALL_ANGLE_DEG
}

impl From<FlatFootFile> for FlatFootProblem {
    fn from(f: FlatFootFile) -> Self {
        FlatFootProblem {
            model: f.model,
            title: f.title,
            spec: FlatFootSpec {
                geometry: f.geometry,
                actuation: f.actuation,
                fall_angle_deg: f.fall_angle_deg,
                guess: f.guess,
                solver: f.solver,
            },
            calibration: f.calibration,
            sweep: f.sweep,
            optimise: f.optimise,
        }
    }
}

impl From<FlatFootProblem> for FlatFootFile {
    fn from(p: FlatFootProblem) -> Self {
        let w = p.spec;
        FlatFootFile {
            model: p.model,
            title: p.title,
            geometry: w.geometry,
            actuation: w.actuation,
            fall_angle_deg: w.fall_angle_deg,
            guess: w.guess,
            solver: w.solver,
            calibration: p.calibration,
            sweep: p.sweep,
            optimise: p.optimise,
        }
    }
}

/// The simplest walking model of Garcia et al. (1998) (`model = "simplest_walker"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "SimplestFile", into = "SimplestFile")]
pub struct SimplestProblem {
    /// Must be `"simplest_walker"`.
    pub model: String,
    /// Free text.
    pub title: String,
    /// The walker: the file's `slope`, `[guess]` and `[solver]`.
    pub spec: SimplestSpec,
}

/// The file's layout (fields documented on [`SimplestSpec`]).
#[derive(Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SimplestFile {
    model: String,
    #[serde(default)]
    title: String,
    slope: f64,
    guess: SimplestGuess,
    #[serde(default)]
    solver: SolverSpec,
}

impl From<SimplestFile> for SimplestProblem {
    fn from(f: SimplestFile) -> Self {
        SimplestProblem {
            model: f.model,
            title: f.title,
            spec: SimplestSpec {
                slope: f.slope,
                guess: f.guess,
                solver: f.solver,
            },
        }
    }
}

impl From<SimplestProblem> for SimplestFile {
    fn from(p: SimplestProblem) -> Self {
        SimplestFile {
            model: p.model,
            title: p.title,
            slope: p.spec.slope,
            guess: p.spec.guess,
            solver: p.spec.solver,
        }
    }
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
fn invalid(origin: &str) -> impl Fn(FieldError) -> ProblemError + '_ {
    move |FieldError { field, message }| ProblemError::Invalid {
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

    /// The limit cycle of the problem's walker from the problem's guess (`stride
    /// limit-cycle`).
    pub fn limit_cycle(&self) -> LimitCycleReport {
        match self {
            Problem::FlatFoot(p) => limit_cycle::flat_foot(&p.spec, p.spec.guess.state()),
            Problem::Simplest(p) => limit_cycle::simplest(&p.spec),
            Problem::Kneed(p) => p.limit_cycle(),
        }
    }

    /// Solver settings of either model.
    pub fn solver(&self) -> &SolverSpec {
        match self {
            Problem::FlatFoot(p) => &p.spec.solver,
            Problem::Simplest(p) => &p.spec.solver,
            Problem::Kneed(p) => &p.spec.solver,
        }
    }

    /// Applies the checks of [`Problem::from_toml`] to a problem built in code; `origin` names
    /// it in messages. The error names the offending field as it would be written in a file.
    pub fn check(&self, origin: &str) -> Result<(), ProblemError> {
        self.validate().map_err(invalid(origin))
    }

    fn validate(&self) -> Result<(), FieldError> {
        match self {
            Problem::FlatFoot(p) => {
                p.spec.validate()?;
                p.validate_studies()
            }
            Problem::Simplest(p) => p.spec.validate(),
            Problem::Kneed(p) => p.validate(),
        }
    }
}

impl FlatFootProblem {
    /// The calibration record, and the `[optimise]` and `[sweep]` tables, each value they generate checked against the
    /// problem: a grid value or a design-variable bound that gives an invalid problem is
    /// rejected here, naming the grid axis or the bound.
    fn validate_studies(&self) -> Result<(), FieldError> {
        if let Some(record) = &self.calibration {
            record.validate()?;
        }
        if let Some(spec) = &self.optimise {
            spec.validate()?;
            spec.check_against(&self.spec)?;
        }
        if let Some(spec) = &self.sweep {
            crate::studies::sweep::Grid::for_problem(spec, &self.spec)?;
        }
        Ok(())
    }
}

/// Default number of intervals `N` of a gait-planning problem.
pub const DEFAULT_INTERVALS: usize = 40;

/// Changes to a gait-planning problem's gait and solver settings (the options of `stride plan`
/// and the keywords of the Python `stride.plan`); `None` keeps the file's value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanOverrides {
    /// Collocation intervals `N`.
    pub nodes: Option<usize>,
    /// Transcription scheme.
    pub scheme: Option<Scheme>,
    /// Objective.
    pub objective: Option<Objective>,
    /// Swing-foot clearance profile, as a fraction of the step's clearance.
    pub clearance_profile: Option<f64>,
    /// SQP iteration limit.
    pub max_iterations: Option<usize>,
}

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

    /// The gait and the SQP settings with `o` applied, validated. The error names the field of
    /// the gait spec (`nodes`, `clearance_profile.fraction`, … — [`plan_file_field`] gives the
    /// file's name) or `max_iterations`.
    pub fn configured(&self, o: &PlanOverrides) -> Result<(GaitSpec, Settings), FieldError> {
        let mut spec = self.spec();
        spec.intervals = o.nodes.unwrap_or(spec.intervals);
        spec.scheme = o.scheme.unwrap_or(spec.scheme);
        spec.objective = o.objective.unwrap_or(spec.objective);
        if let Some(fraction) = o.clearance_profile {
            spec.clearance_profile = Some(ClearanceProfile { fraction });
        }
        spec.validate()?;
        let mut settings = self.settings();
        if let Some(n) = o.max_iterations {
            if n == 0 {
                return Err(FieldError::new(
                    "max_iterations".into(),
                    "must be at least 1".into(),
                ));
            }
            settings.max_iterations = n;
        }
        Ok((spec, settings))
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

    /// The framework planner's specification with `nodes` Hermite–Simpson intervals (`None`:
    /// the file's); the framework's BVP needs an even number in [4, 4000] (the error names
    /// `nodes`).
    pub fn framework_with(&self, nodes: Option<usize>) -> Result<gcipm::FrameworkSpec, FieldError> {
        let mut spec = self.framework_spec();
        if let Some(n) = nodes {
            if n < 4 || !n.is_multiple_of(2) || n > 4000 {
                return Err(FieldError::new(
                    "nodes".into(),
                    format!("must be even and in [4, 4000] for the framework BVP, got {n}"),
                ));
            }
            spec.intervals = n;
        }
        Ok(spec)
    }

    /// The framework planner's specification for another gait (the NLP's, to start it from the
    /// framework's solution).
    pub fn framework_for(&self, gait: &GaitSpec) -> gcipm::FrameworkSpec {
        gcipm::FrameworkSpec {
            gait: gait.clone(),
            ..self.framework_spec()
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

    fn validate(&self) -> Result<(), FieldError> {
        let mut c = Checker::default();
        if let Err(FieldError { field, message }) = self.spec().validate() {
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
