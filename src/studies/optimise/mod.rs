//! Co-optimisation of the walker's springs: the most efficient (or fastest, or most stable)
//! stable limit cycle within bounds on the design variables.
//!
//! * **Evaluation** (`evaluate`): a design's limit cycle by Newton–Poincaré, warm-started by
//!   the first-order predictor `u* + du*/dp Δp` from the current iterate and, failing that,
//!   reached by continuation; then metrics, Floquet multipliers, posture sequence, heel-off.
//! * **Gradients**: exact for the cost of transport, the Froude number *and the spectral radius*
//!   with respect to actuation parameters (dual and hyper-dual step maps with the implicit
//!   function theorem, see [`super::sensitivity`]); other parameters (geometry) by central
//!   differences of converged cycles.
//! * **Optimiser** (`design_nlp`): the design problem `min objective s.t. ρ ≤ ρ_max,
//!   Froude ≥ v_min` on the box scaled to `[0, 1]ⁿ` is an [`Nlp`](stride_solvers::nlp::Nlp)
//!   solved by the SQP of `stride_solvers::sqp` (Clarabel QPs, damped BFGS, ℓ1-merit line
//!   search). A design whose cycle does not exist or violates the heel-off requirement evaluates
//!   to NaN, which the line search rejects.
//! * **Multi-start**: a coarse grid (`grid_points` per variable) is solved by continuation, one
//!   branch per combination of the other variables, in parallel; the problem's own design and
//!   the best feasible grid points start independent SQP runs, also in parallel. Where SQP stalls
//!   (posture-sequence changes make the landscape piecewise smooth) a Nelder–Mead fallback on a
//!   penalised merit continues from its last iterate (`simplex`).
//! * **Verdict** (`slices`): the optimiser's own result (the best design where a start
//!   ended) is judged by slices along each variable. If a feasible slice point is better, the
//!   result says so ([`Optimum::slice_better`]), one more start runs from that point
//!   ([`Optimum::restart`]), and both are reported; [`Optimum::best`] is the better of the two
//!   *ends*, never a slice point itself.

pub mod baseline;
mod design_nlp;
mod evaluate;
mod simplex;
mod slices;

pub use design_nlp::sqp_settings;
pub use slices::{Slice, SlicePoint, BETTER};

use super::sweep::{
    check_parameter, check_values, run_branch, set_parameter, Grid, PointResult, VariantError,
};
use crate::check::FieldError;
use crate::gait::GaitMetrics;
use crate::studies::limit_cycle::LimitCycleStatus;
use crate::studies::spec::FlatFootSpec;
use evaluate::Evaluator;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// What to optimise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Minimise the active cost of transport (thesis convention).
    Cot,
    /// Maximise the Froude number (thesis convention).
    Speed,
    /// Minimise the spectral radius of the step map.
    Stability,
}

/// Single-support heel-off requirement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeelOff {
    /// No requirement.
    #[default]
    Any,
    /// The gait must have single-support heel-off.
    Required,
    /// The gait must not have it.
    Forbidden,
}

/// A design variable and its bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variable {
    /// Dotted parameter name (see [`super::sweep::PARAMETERS`]).
    pub parameter: String,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

/// The `[optimise]` table of a problem file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimiseSpec {
    /// Objective (the command line's `--objective` overrides it).
    #[serde(default = "default_objective")]
    pub objective: Objective,
    /// Design variables (default: K_ft ∈ [0.1, 0.4], r ∈ [1, 20], K_h ∈ [5, 30]).
    #[serde(default = "default_variables")]
    pub variables: Vec<Variable>,
    /// Largest admissible spectral radius (stability margin).
    #[serde(default = "default_radius")]
    pub max_spectral_radius: f64,
    /// Smallest admissible Froude number (thesis convention), 0 for none.
    #[serde(default)]
    pub min_froude: f64,
    /// Heel-off requirement.
    #[serde(default)]
    pub heel_off: HeelOff,
    /// Grid points per variable for the multi-start.
    #[serde(default = "default_grid")]
    pub grid_points: usize,
    /// Number of starts (best grid points).
    #[serde(default = "default_starts")]
    pub starts: usize,
    /// Iterations per start.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
}

/// The default objective of every `[optimise]` table: the cost of transport.
pub(crate) fn default_objective() -> Objective {
    Objective::Cot
}
/// The default stability margin of every `[optimise]` table: ρ ≤ 0.9.
pub(crate) fn default_radius() -> f64 {
    0.9
}
fn default_grid() -> usize {
    3
}
fn default_starts() -> usize {
    3
}
fn default_iterations() -> usize {
    40
}
fn default_variables() -> Vec<Variable> {
    vec![
        Variable {
            parameter: "actuation.k_ft".into(),
            lower: 0.1,
            upper: 0.4,
        },
        Variable {
            parameter: "actuation.ratio".into(),
            lower: 1.0,
            upper: 20.0,
        },
        Variable {
            parameter: "actuation.k_h".into(),
            lower: 5.0,
            upper: 30.0,
        },
    ]
}

impl Default for OptimiseSpec {
    fn default() -> Self {
        Self {
            objective: default_objective(),
            variables: default_variables(),
            max_spectral_radius: default_radius(),
            min_froude: 0.0,
            heel_off: HeelOff::Any,
            grid_points: default_grid(),
            starts: default_starts(),
            max_iterations: default_iterations(),
        }
    }
}

/// Largest coarse start grid (points in all).
const MAX_GRID: usize = 4096;

/// Largest number of starts.
const MAX_STARTS: usize = 64;

/// Checks a list of design variables: at least one, none twice, each name accepted by
/// `check_name(field, name)`, finite bounds with `lower < upper` and `lower > 0` (or `≥ 0`
/// where `zero_lower` allows it). Errors name the field (`optimise.variables[i].…`).
pub fn check_variables(
    variables: &[Variable],
    zero_lower: bool,
    mut check_name: impl FnMut(&str, &str) -> Result<(), FieldError>,
) -> Result<(), FieldError> {
    if variables.is_empty() {
        return Err(FieldError::new(
            "optimise.variables".into(),
            "must list at least one variable".into(),
        ));
    }
    for (i, v) in variables.iter().enumerate() {
        let f = format!("optimise.variables[{i}]");
        if variables[..i].iter().any(|w| w.parameter == v.parameter) {
            return Err(FieldError::new(
                format!("{f}.parameter"),
                format!("`{}` is listed twice", v.parameter),
            ));
        }
        check_name(&format!("{f}.parameter"), &v.parameter)?;
        let lower_ok = if zero_lower {
            v.lower >= 0.0
        } else {
            v.lower > 0.0
        };
        if !(v.lower.is_finite() && v.upper.is_finite() && lower_ok) || v.upper <= v.lower {
            return Err(FieldError::new(
                format!("{f}.lower"),
                format!(
                    "infeasible bounds [{}, {}] (need 0 {} lower < upper, finite)",
                    v.lower,
                    v.upper,
                    if zero_lower { "≤" } else { "<" }
                ),
            ));
        }
    }
    Ok(())
}

/// Checks the spectral-radius bound and the iteration budget shared by every `[optimise]`
/// table.
pub fn check_radius_and_iterations(
    max_spectral_radius: f64,
    max_iterations: usize,
) -> Result<(), FieldError> {
    if !(max_spectral_radius > 0.0 && max_spectral_radius <= 1.0) {
        return Err(FieldError::new(
            "optimise.max_spectral_radius".into(),
            format!("must lie in (0, 1], got {max_spectral_radius}"),
        ));
    }
    if max_iterations == 0 {
        return Err(FieldError::new(
            "optimise.max_iterations".into(),
            "must be at least 1".into(),
        ));
    }
    Ok(())
}

impl OptimiseSpec {
    /// Checks names and bounds; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_variables(&self.variables, false, |field, name| {
            check_parameter(field, name)
        })?;
        check_radius_and_iterations(self.max_spectral_radius, self.max_iterations)?;
        if !(self.min_froude >= 0.0 && self.min_froude.is_finite()) {
            return Err(FieldError::new(
                "optimise.min_froude".into(),
                format!("must be ≥ 0, got {}", self.min_froude),
            ));
        }
        let grid_size = (self.grid_points as f64).powi(self.variables.len() as i32);
        if self.grid_points < 2 || grid_size > MAX_GRID as f64 {
            return Err(FieldError::new(
                "optimise.grid_points".into(),
                format!(
                    "need grid_points ≥ 2 and at most {MAX_GRID} grid points in all ({} per variable, {} variables give {grid_size})",
                    self.grid_points,
                    self.variables.len()
                ),
            ));
        }
        if self.starts == 0 || self.starts > MAX_STARTS {
            return Err(FieldError::new(
                "optimise.starts".into(),
                format!("need 1 ≤ starts ≤ {MAX_STARTS}, got {}", self.starts),
            ));
        }
        Ok(())
    }

    /// Checks that both bounds of every variable, set into `base`, give a valid problem (then
    /// every design in the box does: each check is an interval on one parameter); errors name
    /// the bound, `optimise.variables[i].lower` or `.upper`.
    pub fn check_against(&self, base: &FlatFootSpec) -> Result<(), FieldError> {
        for (i, v) in self.variables.iter().enumerate() {
            for (end, x) in [("lower", v.lower), ("upper", v.upper)] {
                let field = format!("optimise.variables[{i}].{end}");
                check_values(base, &field, &v.parameter, &[x])?;
            }
        }
        Ok(())
    }
}

/// A solved design.
#[derive(Clone, Debug, Serialize)]
pub struct Design {
    /// Variable values.
    pub values: Vec<f64>,
    /// Objective value (lower is better; `speed` reports −Froude).
    pub objective: f64,
    /// Objective plus the penalty of the Nelder–Mead fallback (equal to it when feasible).
    pub merit: f64,
    /// Fixed point `(θ1, θ2, θ̇1)`.
    pub fixed_point: [f64; 3],
    /// Metrics.
    pub metrics: GaitMetrics,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// Floquet multipliers `[re, im]`.
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Posture sequence.
    pub postures: Vec<String>,
    /// Single-support heel-off.
    pub heel_off: bool,
    /// All constraints met.
    pub feasible: bool,
}

/// One optimiser iteration.
#[derive(Clone, Debug, Serialize)]
pub struct IterationRecord {
    /// Start number (from 0).
    pub start: usize,
    /// Iteration within the start (SQP iterations first, then any Nelder–Mead ones).
    pub iteration: usize,
    /// `sqp` or `nelder_mead`.
    pub method: String,
    /// Objective.
    pub objective: f64,
    /// Largest relative constraint violation (0 when feasible).
    pub constraint_violation: f64,
    /// SQP stationarity `‖∇f − Jᵀλ − z‖∞` of the scaled problem (SQP iterations only).
    pub stationarity: Option<f64>,
    /// Design.
    pub values: Vec<f64>,
}

/// Result of one start.
#[derive(Clone, Debug, Serialize)]
pub struct StartResult {
    /// Where it started.
    pub start: Vec<f64>,
    /// Where it ended.
    pub end: Design,
    /// Iterations (SQP plus Nelder–Mead).
    pub iterations: usize,
    /// `sqp`, or `sqp + nelder_mead` when the fallback improved on the SQP end.
    pub method: String,
    /// Why it stopped.
    pub status: String,
}

/// A feasible slice point better than the design the slices pass through.
#[derive(Clone, Debug, Serialize)]
pub struct SliceImprovement {
    /// The variable moved (the others at the judged design).
    pub variable: String,
    /// The design there (all variables, unscaled).
    pub values: Vec<f64>,
    /// Its objective (as minimised).
    pub objective: f64,
}

/// The start from a better slice point.
#[derive(Clone, Debug, Serialize)]
pub struct Restart {
    /// The start (from the slice point) and where it ended.
    pub result: StartResult,
    /// Slices through its end.
    pub slices: Vec<Slice>,
    /// A feasible slice point better than its end, if any.
    pub slice_better: Option<SliceImprovement>,
}

/// Outcome of an optimisation.
#[derive(Clone, Debug, Serialize)]
pub struct Optimum {
    /// `optimal` (feasible, and no slice point through it is better), or what is wrong.
    pub status: String,
    /// Objective.
    pub objective: Objective,
    /// Variable names.
    pub names: Vec<String>,
    /// The answer: the better of [`Self::starts_best`] and the restart's end (feasible before
    /// infeasible, then by objective). Always a design where an optimiser run ended.
    pub best: Design,
    /// The optimiser's own result: the best design where a start ended.
    pub starts_best: Design,
    /// Every start.
    pub starts: Vec<StartResult>,
    /// Iteration history of all starts.
    pub history: Vec<IterationRecord>,
    /// Designs of the coarse start grid that have a limit cycle (feasible or not).
    pub grid: Vec<Design>,
    /// Points of the coarse start grid.
    pub grid_points: usize,
    /// Limit-cycle solves.
    pub evaluations: usize,
    /// Gradients exact (dual numbers) rather than central differences.
    pub exact_gradients: bool,
    /// Whether all starts reached [`Self::starts_best`] (within 1 % of every bound interval
    /// and 1e-4 relative in the objective).
    pub starts_agree: bool,
    /// Slices of the landscape through [`Self::starts_best`] along each variable.
    pub slices: Vec<Slice>,
    /// A feasible slice point better than [`Self::starts_best`] (by more than [`BETTER`]
    /// relative), if any: then the starts' best is not even coordinate-wise optimal.
    pub slice_better: Option<SliceImprovement>,
    /// The start from that better slice point, if one was found.
    pub restart: Option<Restart>,
}

/// Why an optimisation could not run.
#[derive(Debug, thiserror::Error)]
pub enum OptimiseError {
    /// The specification does not fit the problem (a bound gives an invalid problem).
    #[error("{field} {message}")]
    Invalid {
        /// Dotted field of the `[optimise]` table.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The problem has no limit cycle at its own parameters.
    #[error("no limit cycle at the problem's own parameters: {0}")]
    NoBase(LimitCycleStatus),
    /// The problem's own limit cycle violates the heel-off requirement.
    #[error("no limit cycle at the problem's own parameters: its limit cycle violates the heel-off requirement")]
    BaseHeelOff,
    /// No design of the start grid has a limit cycle (and the problem's own design is outside
    /// the box or violates the heel-off requirement).
    #[error("no stable gait satisfying the constraints on the {0}-point start grid (no limit cycle with the required heel-off at any grid point)")]
    NoFeasibleStart(usize),
}

/// Iterations of the Nelder–Mead fallback.
const FALLBACK_ITERATIONS: usize = 30;

/// Steps across each bound interval of the slices through the optimum.
pub const SLICE_STEPS: usize = 24;

/// SQP restarts per start.
const RESTARTS: usize = 2;

/// Iterations of one SQP run before it restarts from its last iterate with a fresh BFGS model.
const RUN_ITERATIONS: usize = 20;

/// The coarse start grid, solved by continuation: the last variable is the continuation axis,
/// every combination of the others a branch; branches run in parallel.
fn coarse_grid(ev: &Evaluator<'_>, progress: &(dyn Fn(&str) + Sync)) -> (Vec<Design>, usize) {
    let k = ev.spec.grid_points;
    let grid = Grid {
        names: ev.names.clone(),
        values: ev
            .spec
            .variables
            .iter()
            .map(|v| {
                (0..k)
                    .map(|j| v.lower + (v.upper - v.lower) * j as f64 / (k - 1) as f64)
                    .collect()
            })
            .collect(),
        min_step_fraction: 0.125,
        compare: None,
        curves: Vec::new(),
    };
    let total = grid.len();
    let points = Mutex::new(Vec::new());
    let emit = |r: PointResult| {
        if let Ok(mut v) = points.lock() {
            v.push(r);
            progress(&format!("start grid: {}/{total} points", v.len()));
        }
    };
    grid.branches()
        .par_iter()
        .enumerate()
        .for_each(|(b, fixed)| run_branch(ev.base, &grid, b, fixed, &|_| None, &emit));
    let designs = points
        .into_inner()
        .unwrap_or_default()
        .iter()
        .filter_map(|pt| ev.design_of_point(pt))
        .collect();
    (designs, total)
}

/// The statuses of successive SQP runs, repeated ones counted: `a; restarted: b ×2`.
fn condensed(statuses: &[String]) -> String {
    let mut parts: Vec<(String, usize)> = Vec::new();
    for st in statuses {
        match parts.last_mut() {
            Some((last, n)) if last == st => *n += 1,
            _ => parts.push((st.clone(), 1)),
        }
    }
    parts
        .iter()
        .map(|(st, n)| {
            if *n > 1 {
                format!("{st} ×{n}")
            } else {
                st.clone()
            }
        })
        .collect::<Vec<_>>()
        .join("; restarted: ")
}

/// One start: SQP; where it stops short of a KKT point (a kink of the landscape spoils the
/// BFGS model or the line search) SQP restarts from its last iterate with a fresh model, up to
/// [`RESTARTS`] times within the start's iteration budget (each run at most
/// [`RUN_ITERATIONS`]), and then the Nelder–Mead fallback
/// continues from the last iterate.
fn run_start(
    ev: &Evaluator<'_>,
    start_no: usize,
    start: &Design,
    progress: &(dyn Fn(&str) + Sync),
) -> (StartResult, Vec<IterationRecord>) {
    let budget = ev.spec.max_iterations;
    let mut history = Vec::new();
    let mut end = start.clone();
    let mut iterations = 0;
    let mut statuses = Vec::new();
    let mut converged = false;
    for _ in 0..=RESTARTS {
        if iterations >= budget {
            break;
        }
        let run = design_nlp::sqp_from(
            ev,
            &end,
            (budget - iterations).min(RUN_ITERATIONS),
            (start_no, history.len()),
            progress,
        );
        history.extend(run.history);
        iterations += run.iterations;
        statuses.push(run.status);
        let moved = run.end.values != end.values;
        end = run.end;
        converged = run.converged;
        if converged || !moved {
            break;
        }
    }
    let mut status = condensed(&statuses);
    let mut method = "sqp".to_string();
    if !converged {
        let (d, its, h) =
            simplex::nelder_mead(ev, &end, FALLBACK_ITERATIONS, start_no, history.len());
        iterations += its;
        history.extend(h);
        if d.merit < end.merit {
            end = d;
            method = "sqp + nelder_mead".into();
            status = format!("{status}; Nelder–Mead fallback improved it");
        } else {
            status = format!("{status}; Nelder–Mead fallback found nothing better");
        }
    }
    progress(&format!(
        "start {}: done, objective {:.6} ({status})",
        start_no + 1,
        end.objective
    ));
    (
        StartResult {
            start: start.values.clone(),
            end,
            iterations,
            method,
            status,
        },
        history,
    )
}

/// Hands the design NLP of problem `p` (scaled variables in `[0, 1]ⁿ`, the rows of the
/// module docs), started at the problem's own design, and that start to `solve`: the NLP the
/// optimiser's SQP solves from there ([`sqp_settings`]), without the start grid, the restarts
/// and the fallback. For solver comparisons (`stride bench-solvers`).
///
/// # Errors
/// [`OptimiseError::Invalid`] for a specification that does not fit `p`,
/// [`OptimiseError::NoBase`] if the problem's own design has no limit cycle,
/// [`OptimiseError::BaseHeelOff`] if its cycle violates the heel-off requirement.
pub fn with_design_nlp<R>(
    p: &FlatFootSpec,
    spec: &OptimiseSpec,
    objective: Objective,
    solve: impl FnOnce(&dyn stride_solvers::nlp::Nlp, &[f64]) -> R,
) -> Result<R, OptimiseError> {
    spec.check_against(p)
        .map_err(|FieldError { field, message }| OptimiseError::Invalid { field, message })?;
    let ev = Evaluator::new(p, spec, objective);
    let base = ev
        .base_design()
        .map_err(OptimiseError::NoBase)?
        .ok_or(OptimiseError::BaseHeelOff)?;
    Ok(design_nlp::with_design_nlp(&ev, &base, solve))
}

/// Runs the optimisation of problem `p` (its own parameters seed the first limit cycle);
/// `progress` receives one-line messages as the grid and the starts advance.
pub fn optimise(
    p: &FlatFootSpec,
    spec: &OptimiseSpec,
    objective: Objective,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Optimum, OptimiseError> {
    spec.check_against(p)
        .map_err(|FieldError { field, message }| OptimiseError::Invalid { field, message })?;
    let ev = Evaluator::new(p, spec, objective);
    let base = ev.base_design().map_err(OptimiseError::NoBase)?;
    let (grid, grid_points) = coarse_grid(&ev, progress);
    // Starts: the problem's own design when it lies in the box (its limit cycle is known
    // exactly, and the optimum from there is the user's local answer), then the feasible grid
    // points by objective, then the infeasible ones by penalised merit (SQP can restore
    // feasibility from them when no grid point is feasible or the feasible ones are few).
    let mut candidates: Vec<Design> = grid.iter().filter(|d| d.feasible).cloned().collect();
    candidates.sort_by(|a, b| a.objective.total_cmp(&b.objective));
    let mut infeasible: Vec<Design> = grid.iter().filter(|d| !d.feasible).cloned().collect();
    infeasible.sort_by(|a, b| a.merit.total_cmp(&b.merit));
    candidates.extend(infeasible);
    if let Some(base) = base.filter(|b| ev.scale(&b.values).iter().all(|v| (0.0..=1.0).contains(v)))
    {
        candidates.retain(|c| c.values != base.values);
        candidates.insert(0, base);
    }
    if candidates.is_empty() {
        return Err(OptimiseError::NoFeasibleStart(grid_points));
    }
    let chosen = &candidates[..spec.starts.min(candidates.len())];
    let results: Vec<(StartResult, Vec<IterationRecord>)> = chosen
        .par_iter()
        .enumerate()
        .map(|(s, c)| run_start(&ev, s, c, progress))
        .collect();
    let (starts, histories): (Vec<_>, Vec<_>) = results.into_iter().unzip();
    let mut history: Vec<IterationRecord> = histories.into_iter().flatten().collect();
    let starts_best = best_of(starts.iter().map(|s| &s.end)).clone();
    progress("slices through the optimiser's result");
    let judged = slices::judge(&ev, &starts_best, SLICE_STEPS);
    let slice_better = judged.better.as_ref().map(|b| improvement(&ev, b));
    let restart = judged.better.map(|(_, from)| {
        progress("a slice point is better than the starts' best: one more start from it");
        let (result, h) = run_start(&ev, starts.len(), &from, progress);
        history.extend(h);
        let again = slices::judge(&ev, &result.end, SLICE_STEPS);
        Restart {
            slice_better: again.better.as_ref().map(|b| improvement(&ev, b)),
            slices: again.slices,
            result,
        }
    });
    let best = match &restart {
        Some(r) => best_of([&starts_best, &r.result.end]).clone(),
        None => starts_best.clone(),
    };
    let ys = ev.scale(&starts_best.values);
    let starts_agree = starts.iter().all(|s| {
        let ye = ev.scale(&s.end.values);
        ye.iter().zip(&ys).all(|(a, b)| (a - b).abs() < 0.01)
            && (s.end.objective - starts_best.objective).abs() <= 1e-4 * starts_best.objective.abs()
    });
    let status = status_of(&best, &slice_better, restart.as_ref());
    Ok(Optimum {
        status,
        objective,
        names: ev.names.clone(),
        best,
        starts_best,
        starts,
        history,
        grid,
        grid_points,
        evaluations: ev.evaluations(),
        exact_gradients: ev.exact(),
        starts_agree,
        slices: judged.slices,
        slice_better,
        restart,
    })
}

/// The best of `designs`: feasible before infeasible, then the lowest objective (feasible) or
/// merit (infeasible).
fn best_of<'d>(designs: impl IntoIterator<Item = &'d Design>) -> &'d Design {
    designs
        .into_iter()
        .min_by(|a, b| {
            b.feasible.cmp(&a.feasible).then_with(|| {
                if a.feasible {
                    a.objective.total_cmp(&b.objective)
                } else {
                    a.merit.total_cmp(&b.merit)
                }
            })
        })
        .expect("at least one design")
}

/// The improvement of a better slice point along variable `k`.
fn improvement(ev: &Evaluator<'_>, (k, d): &(usize, Design)) -> SliceImprovement {
    SliceImprovement {
        variable: ev.names[*k].clone(),
        values: d.values.clone(),
        objective: d.objective,
    }
}

/// `optimal` only when the answer is feasible and no slice point through it is better.
fn status_of(
    best: &Design,
    better: &Option<SliceImprovement>,
    restart: Option<&Restart>,
) -> String {
    if !best.feasible {
        return "infeasible: constraints violated at the best design".into();
    }
    match (better, restart) {
        (None, _) => "optimal".into(),
        (Some(_), Some(r)) if r.slice_better.is_none() && r.result.end.values == best.values => {
            "optimal after a restart: a slice point beat the starts' best; the start from it ends at the reported design and no slice through it is better".into()
        }
        _ => "not coordinate-wise optimal: a feasible slice point is better than the reported design (see slice_better and restart)".into(),
    }
}

/// Checks that every named variable exists and sets it (used by tests and commands).
pub fn apply(p: &mut FlatFootSpec, names: &[String], x: &[f64]) -> Result<(), VariantError> {
    for (n, v) in names.iter().zip(x) {
        set_parameter(p, n, *v)?;
    }
    Ok(())
}

/// Keeps only the design variables named in `keep` (in the spec's order). A name the spec
/// does not list is an error naming the field `variables`.
pub fn restrict_variables(
    variables: &mut Vec<Variable>,
    keep: &[String],
) -> Result<(), FieldError> {
    if let Some(name) = keep
        .iter()
        .find(|n| !variables.iter().any(|v| &v.parameter == *n))
    {
        let listed: Vec<&str> = variables.iter().map(|v| v.parameter.as_str()).collect();
        return Err(FieldError::new(
            "variables".into(),
            format!(
                "`{name}` is not a design variable of this problem (it lists {})",
                listed.join(", ")
            ),
        ));
    }
    variables.retain(|v| keep.contains(&v.parameter));
    Ok(())
}
