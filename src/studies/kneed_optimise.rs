//! Co-optimisation of the prototype's hip spring and controller timing (thesis Sec. 5.2,
//! future work item 3: "tune the hip spring"): the cheapest (or fastest, or most stable)
//! stable cycle of a kneed walker with a series-elastic hip within bounds on the spring
//! stiffness, the set point of its neutral angle and the controller's delays.
//!
//! * **Evaluation**: a design's cycle by Newton–Poincaré on the return map (the stride map when
//!   the legs differ), started at the nearest cycle found so far and, failing that, reached by
//!   natural-parameter continuation from it in [`SUBSTEPS`] substeps, each Newton solve capped
//!   at [`NEWTON_ITERATIONS`] iterations (a warm start converges in 3–5; a design without a
//!   cycle would otherwise cost the file's full iteration limit). A design without a cycle
//!   evaluates to +∞.
//! * **Why derivative-free**: the timers (solenoid off, motor start) are events whose order
//!   relative to knee strike and to the end of the servo's motion changes inside the box, and
//!   the solenoid's energy is linear in its on-time up to the point where the knee no longer
//!   unlatches and the swing foot scuffs. The cost is piecewise smooth with kinks and a cliff,
//!   so each start runs a compass search ([`stride_solvers::compass`], a generalised pattern
//!   search: poll ± the step along each variable, clamped to the box, move to the first point
//!   that lowers the merit, halve the step when none does) on the penalised merit
//!   `objective + 100·|objective|·v²` in the box scaled to `[0, 1]ⁿ`, `v` the largest relative
//!   violation of `ρ ≤ ρ_max` and `speed ≥ v_min`. Pattern search needs no gradient, treats a
//!   design without a cycle as merely worse, and stops at bound-constrained optima (most of
//!   this problem's variables end on a bound) where a simplex method collapses against the box.
//! * **Multi-start**: a grid of `grid_points` per variable (cell centres) is solved in parallel,
//!   each point reached from the file's own design; the file's design and the best feasible
//!   grid points start independent searches, also in parallel.
//! * **Verdict**: the best end is checked by slices along each variable (±[`SLICE_HALF_WIDTH`]
//!   of the box, continuation outward from the optimum) and by central differences of the
//!   objective (the projected gradient, a first-order optimality check where the cost is
//!   smooth). A feasible slice point better than the optimum starts one more search, up to
//!   [`ROUNDS`] times; the best end is the result, and a slice point still better is reported.

use super::cycle::Walker;
use super::kneed::{KneedCycle, KneedMetrics};
use super::limit_cycle::floquet;
use super::optimise::{
    check_radius_and_iterations, check_variables, default_objective, default_radius, Objective,
    Variable,
};
use crate::check::FieldError;
use crate::hybrid::Failure;
use crate::studies::spec::KneedSpec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use stride_solvers::compass;
use stride_solvers::newton::Status;

/// The design variables a kneed walker offers, with their units.
pub const PARAMETERS: [(&str, &str); 5] = [
    ("hip.stiffness", "N·m/rad"),
    ("hip.amplitude", "rad"),
    ("hip.motor_delay", "s"),
    ("knees.solenoid_time", "s"),
    ("knees.release_delay", "s"),
];

/// Half-width of the verification slices, in the scaled box.
pub const SLICE_HALF_WIDTH: f64 = 0.1;

/// Points per side of a verification slice.
const SLICE_SIDE: usize = 5;

/// Continuation substeps when a design is not reached directly.
pub const SUBSTEPS: usize = 4;

/// Newton iteration cap of the search's limit-cycle solves.
pub const NEWTON_ITERATIONS: usize = 10;

/// Searches from better slice points, at most.
pub const ROUNDS: usize = 3;

/// Initial step of the compass search in the scaled variables.
const FIRST_STEP: f64 = 0.25;

/// The compass search stops when its step falls below this (in the scaled variables).
pub const LAST_STEP: f64 = 1e-3;

/// Weight of the squared relative constraint violation, relative to |objective|.
const PENALTY: f64 = 100.0;

/// Largest start grid (points in all).
const MAX_GRID: usize = 1024;

/// Which energy the cost of transport counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CotKind {
    /// Electrical motor input plus the solenoid's energy (what the batteries pay, Sec. 4.4.5).
    #[default]
    Total,
    /// The motor's positive mechanical work only.
    Mechanical,
}

/// The `[optimise]` table of a kneed problem file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneedOptimiseSpec {
    /// Objective (the command line's `--objective` overrides it).
    #[serde(default = "default_objective")]
    pub objective: Objective,
    /// Which cost of transport `cot` minimises.
    #[serde(default)]
    pub cot: CotKind,
    /// Design variables (default: `hip.stiffness` ∈ [0.5, 20] N·m/rad, `hip.amplitude` ∈
    /// [0.05, 0.8] rad, `hip.motor_delay` ∈ [0, 0.3] s, `knees.solenoid_time` ∈ [0.05, 0.3] s
    /// (the model has no solenoid dynamics, and a small pull-type solenoid needs some
    /// 20–50 ms to stroke and release a latch), `knees.release_delay` ∈ [0, 0.2] s).
    #[serde(default = "default_variables")]
    pub variables: Vec<Variable>,
    /// Largest admissible spectral radius of the return map.
    #[serde(default = "default_radius")]
    pub max_spectral_radius: f64,
    /// Smallest admissible mean speed \[m/s\], 0 for none.
    #[serde(default)]
    pub min_speed: f64,
    /// Grid points per variable for the multi-start.
    #[serde(default = "default_grid")]
    pub grid_points: usize,
    /// Searches started from the best grid points (besides the file's design).
    #[serde(default = "default_starts")]
    pub starts: usize,
    /// Polls (of up to two points per variable) per search.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
}

fn default_grid() -> usize {
    2
}
fn default_starts() -> usize {
    2
}
fn default_iterations() -> usize {
    100
}
fn default_variables() -> Vec<Variable> {
    [
        ("hip.stiffness", 0.5, 20.0),
        ("hip.amplitude", 0.05, 0.8),
        ("hip.motor_delay", 0.0, 0.3),
        ("knees.solenoid_time", 0.05, 0.3),
        ("knees.release_delay", 0.0, 0.2),
    ]
    .into_iter()
    .map(|(parameter, lower, upper)| Variable {
        parameter: parameter.into(),
        lower,
        upper,
    })
    .collect()
}

impl Default for KneedOptimiseSpec {
    fn default() -> Self {
        Self {
            objective: default_objective(),
            cot: CotKind::Total,
            variables: default_variables(),
            max_spectral_radius: default_radius(),
            min_speed: 0.0,
            grid_points: default_grid(),
            starts: default_starts(),
            max_iterations: default_iterations(),
        }
    }
}

/// A design variable that a kneed walker does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DesignVariableError {
    /// A hip variable of a walker without a series-elastic hip.
    #[error("`{0}` needs a [hip] table (a series-elastic hip)")]
    NoHip(String),
    /// A solenoid timing of knees that are not latched.
    #[error("`{0}` needs knees.control = \"latched\"")]
    NotLatched(String),
    /// A name that is not one of [`PARAMETERS`].
    #[error("unknown design variable `{0}` (kneed walkers offer {list})", list = PARAMETERS.map(|(n, _)| n).join(", "))]
    Unknown(String),
}

/// Sets the design variable `name` of `p` to `v` (the set point also moves the guess of the
/// neutral angle to `−v`).
pub fn set_parameter(p: &mut KneedSpec, name: &str, v: f64) -> Result<(), DesignVariableError> {
    let no_hip = || DesignVariableError::NoHip(name.to_string());
    match name {
        "hip.stiffness" => p.hip.as_mut().ok_or_else(no_hip)?.stiffness = v,
        "hip.amplitude" => {
            p.hip.as_mut().ok_or_else(no_hip)?.amplitude = v;
            p.guess.psi = Some(-v);
        }
        "hip.motor_delay" => p.hip.as_mut().ok_or_else(no_hip)?.motor_delay = v,
        "knees.solenoid_time" | "knees.release_delay" => {
            if p.knees.control != "latched" {
                return Err(DesignVariableError::NotLatched(name.to_string()));
            }
            if name == "knees.solenoid_time" {
                p.knees.solenoid_time = v;
            } else {
                p.knees.release_delay = v;
            }
        }
        _ => return Err(DesignVariableError::Unknown(name.to_string())),
    }
    Ok(())
}

/// The unit of a design variable (empty when unknown).
pub fn unit(name: &str) -> &'static str {
    PARAMETERS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or("", |(_, u)| u)
}

impl KneedOptimiseSpec {
    /// Checks names and bounds against `base`: both bounds of every variable, set into it, must
    /// give a valid problem. Errors name the field.
    pub fn validate(&self, base: &KneedSpec) -> Result<(), FieldError> {
        check_variables(&self.variables, true, |field, name| {
            let mut p = base.clone();
            set_parameter(&mut p, name, file_value(base, name))
                .map_err(|e| FieldError::new(field.into(), e.to_string()))
        })?;
        for (i, v) in self.variables.iter().enumerate() {
            for (end, x) in [("lower", v.lower), ("upper", v.upper)] {
                let mut p = base.clone();
                set_parameter(&mut p, &v.parameter, x).map_err(|e| {
                    FieldError::new(format!("optimise.variables[{i}].parameter"), e.to_string())
                })?;
                p.validate().map_err(|FieldError { field, message: m }| {
                    FieldError::new(
                        format!("optimise.variables[{i}].{end}"),
                        format!(
                            "{} = {x} gives an invalid problem: {field}: {m}",
                            v.parameter
                        ),
                    )
                })?;
            }
        }
        check_radius_and_iterations(self.max_spectral_radius, self.max_iterations)?;
        if !(self.min_speed >= 0.0 && self.min_speed.is_finite()) {
            return Err(FieldError::new(
                "optimise.min_speed".into(),
                format!("must be ≥ 0 and finite, got {}", self.min_speed),
            ));
        }
        let grid = (self.grid_points as f64).powi(self.variables.len() as i32);
        if self.grid_points == 0 || grid > MAX_GRID as f64 {
            return Err(FieldError::new(
                "optimise.grid_points".into(),
                format!(
                    "need grid_points ≥ 1 and at most {MAX_GRID} grid points in all ({} per variable, {} variables give {grid})",
                    self.grid_points,
                    self.variables.len()
                ),
            ));
        }
        if self.starts > 16 {
            return Err(FieldError::new(
                "optimise.starts".into(),
                format!("need starts ≤ 16, got {}", self.starts),
            ));
        }
        Ok(())
    }
}

/// A solved design: its cycle and the numbers the search compares.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Variable values, as the spec lists them.
    pub values: Vec<f64>,
    /// Section state of the cycle `(θ1, θ̇1, θ̇2, ψ)` right after the housing leg's heel strike.
    pub fixed_point: [f64; 4],
    /// Objective (lower is better; `speed` gives −speed in m/s).
    pub objective: f64,
    /// Objective plus the constraint penalty (equal to it when feasible).
    pub merit: f64,
    /// Total cost of transport over the return (electrical motor input and solenoid).
    pub cot_total: f64,
    /// Mechanical cost of transport over the return (motor positive work).
    pub cot_mechanical: f64,
    /// Mean speed \[m/s\].
    pub speed_m_s: f64,
    /// Mean energies per step \[J\]: motor positive mechanical work, electrical motor input,
    /// solenoid, impact losses (knee strike and heel strike).
    pub energy_per_step_j: [f64; 4],
    /// Mean step period \[s\].
    pub step_period_s: f64,
    /// Mean step length \[m\].
    pub step_length_m: f64,
    /// Spectral radius of the return map.
    pub spectral_radius: f64,
    /// ρ ≤ ρ_max and speed ≥ v_min.
    pub feasible: bool,
}

/// The total and mechanical cost of transport of a return (its energies over its distance)
/// under gravity `g`.
fn cost_of_transport(m: &KneedMetrics, g: f64) -> (f64, f64) {
    let weight_distance = m.mass_kg * g * m.steps.iter().map(|s| s.length_m).sum::<f64>();
    let mech: f64 = m.steps.iter().map(|s| s.motor_work_j[1]).sum();
    let total: f64 = m
        .steps
        .iter()
        .map(|s| s.motor_electrical_j + s.solenoid_j)
        .sum();
    (total / weight_distance, mech / weight_distance)
}

/// One search's record: where it started and ended.
#[derive(Clone, Debug, Serialize)]
pub struct SearchRecord {
    /// Where it started from (`file`, `grid`, `slice`).
    pub from: String,
    /// Start design.
    pub start: Evaluation,
    /// Best design it found.
    pub end: Evaluation,
    /// Polls.
    pub iterations: usize,
    /// Final step in the scaled variables (below [`LAST_STEP`]: converged).
    pub last_step: f64,
    /// Best merit after each limit-cycle evaluation.
    pub merit_history: Vec<f64>,
}

/// Points of a verification slice.
#[derive(Clone, Debug, Serialize)]
pub struct KneedSlice {
    /// Variable name.
    pub variable: String,
    /// `(value, objective, feasible)`; designs without a cycle are left out.
    pub points: Vec<(f64, f64, bool)>,
    /// Why the continuation stopped early on either side, if it did.
    pub stops: Vec<String>,
}

/// The result of [`optimise`].
#[derive(Clone, Debug, Serialize)]
pub struct KneedOptimum {
    /// Variable names.
    pub names: Vec<String>,
    /// The file's own design.
    pub base: Evaluation,
    /// The best feasible design found.
    pub best: Evaluation,
    /// The searches, in order (file's design first; a slice restart last).
    pub searches: Vec<SearchRecord>,
    /// Grid points solved and how many had a cycle.
    pub grid: [usize; 2],
    /// Slices through the best design.
    pub slices: Vec<KneedSlice>,
    /// The best feasible slice point, where better than the best search end.
    pub slice_better: Option<Evaluation>,
    /// Central-difference derivative of the objective in the scaled variables at the best
    /// design (one-sided at a bound; `None` where a neighbour has no cycle).
    pub gradient: Vec<Option<f64>>,
    /// Largest projected-gradient component relative to |objective| (0 at a smooth KKT point
    /// of the box; a kink leaves it finite; not a KKT measure when a constraint is active).
    pub projected_gradient: Option<f64>,
    /// The constraints active at the best design (within 1 % of their bound).
    pub active_constraints: Vec<String>,
    /// Limit-cycle solves in all.
    pub evaluations: usize,
}

/// Why optimisation could not run.
#[derive(Debug, thiserror::Error)]
pub enum KneedOptimiseError {
    /// The spec does not fit the problem (prints as "{field}: {message}").
    #[error("{}: {}", .0.field, .0.message)]
    Invalid(#[from] FieldError),
    /// The file's own design has no cycle to start from.
    #[error("the problem's own design has no limit cycle to start from ({0})")]
    NoStart(#[source] NoCycle),
}

/// Why a design has no limit cycle.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NoCycle {
    /// Newton–Poincaré did not converge (its status).
    #[error("no cycle ({0})")]
    Newton(Status),
    /// The step from the fixed point could not be simulated.
    #[error(transparent)]
    Step(#[from] Failure),
}

/// The design space of one optimisation.
struct Space<'a> {
    base: &'a KneedSpec,
    spec: &'a KneedOptimiseSpec,
    objective: Objective,
    solves: AtomicUsize,
}

impl Space<'_> {
    fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.spec.variables)
            .map(|(x, v)| (x - v.lower) / (v.upper - v.lower))
            .collect()
    }

    fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(&self.spec.variables)
            .map(|(y, v)| v.lower + y * (v.upper - v.lower))
            .collect()
    }

    fn problem_at(&self, x: &[f64]) -> KneedSpec {
        let mut p = self.base.clone();
        p.solver.max_iterations = p.solver.max_iterations.min(NEWTON_ITERATIONS);
        for (v, x) in self.spec.variables.iter().zip(x) {
            set_parameter(&mut p, &v.parameter, *x).expect("names checked by validate");
        }
        p
    }

    /// Newton–Poincaré at `x` from the section state `guess`.
    fn solve(&self, x: &[f64], guess: [f64; 4]) -> Result<Evaluation, NoCycle> {
        self.solves.fetch_add(1, Ordering::Relaxed);
        let p = self.problem_at(x);
        let w = KneedCycle::new(&p);
        let (fp, u) = w.fixed_point(&guess);
        if fp.status != Status::Converged {
            return Err(NoCycle::Newton(fp.status));
        }
        let m = w.metrics(&u)?;
        let (_, rho) = floquet(&fp);
        let (cot_total, cot_mechanical) = cost_of_transport(&m, p.ground.gravity);
        let speed = m.stride_length_m / m.stride_period_s;
        let objective = match self.objective {
            Objective::Cot => match self.spec.cot {
                CotKind::Total => cot_total,
                CotKind::Mechanical => cot_mechanical,
            },
            Objective::Speed => -speed,
            Objective::Stability => rho,
        };
        let radius = if self.objective == Objective::Stability {
            0.0
        } else {
            (rho - self.spec.max_spectral_radius) / self.spec.max_spectral_radius
        };
        let slow = if self.spec.min_speed > 0.0 {
            (self.spec.min_speed - speed) / self.spec.min_speed
        } else {
            0.0
        };
        let violation = radius.max(slow).max(0.0);
        Ok(Evaluation {
            values: x.to_vec(),
            fixed_point: u,
            objective,
            merit: objective + PENALTY * objective.abs() * violation * violation,
            cot_total,
            cot_mechanical,
            speed_m_s: speed,
            energy_per_step_j: [
                m.mean(|s| s.motor_work_j[1]),
                m.mean(|s| s.motor_electrical_j),
                m.mean(|s| s.solenoid_j),
                m.mean(|s| s.impact_loss_j[0] + s.impact_loss_j[1]),
            ],
            step_period_s: m.mean(|s| s.period_s),
            step_length_m: m.mean(|s| s.length_m),
            spectral_radius: rho,
            feasible: violation == 0.0 && rho.is_finite(),
        })
    }

    /// The cycle at `x` from the solved design `from`: directly, else by continuation in
    /// [`SUBSTEPS`] substeps.
    fn reach(&self, from: &Evaluation, x: &[f64]) -> Result<Evaluation, NoCycle> {
        if let Ok(e) = self.solve(x, from.fixed_point) {
            return Ok(e);
        }
        let mut at = from.clone();
        for k in 1..=SUBSTEPS {
            let s = k as f64 / SUBSTEPS as f64;
            let xk: Vec<f64> = from
                .values
                .iter()
                .zip(x)
                .map(|(a, b)| a + s * (b - a))
                .collect();
            at = self.solve(&xk, at.fixed_point)?;
        }
        Ok(at)
    }
}

/// One compass search ([`compass::minimise_from`]) from the solved design `start`, each trial
/// design reached from the nearest design solved so far.
fn search(space: &Space<'_>, start: &Evaluation, from: &str) -> SearchRecord {
    let (lower, upper): (Vec<f64>, Vec<f64>) = space
        .spec
        .variables
        .iter()
        .map(|v| (v.lower, v.upper))
        .unzip();
    let settings = compass::Settings {
        initial_step: FIRST_STEP,
        min_step: LAST_STEP,
        max_iterations: space.spec.max_iterations,
        relative_decrease: 1e-12,
    };
    let mut solved = vec![start.clone()];
    // Per objective call, the index of its design in `solved` (`None`: no cycle there).
    let mut calls: Vec<Option<usize>> = Vec::new();
    let merit = |x: &mut [f64], y: &[f64]| {
        let near = solved
            .iter()
            .min_by(|a, b| {
                let dist = |e: &Evaluation| distance(&space.scale(&e.values), y);
                dist(a).total_cmp(&dist(b))
            })
            .unwrap_or(start);
        match space.reach(near, x) {
            Ok(e) => {
                // The search continues from the design as solved (reached by continuation,
                // its values may differ from the trial's by rounding).
                x.copy_from_slice(&e.values);
                let merit = e.merit;
                calls.push(Some(solved.len()));
                solved.push(e);
                merit
            }
            Err(_) => {
                calls.push(None);
                f64::INFINITY
            }
        }
    };
    let sol = compass::minimise_from(
        merit,
        (&start.values, start.merit),
        (&lower, &upper),
        &settings,
    )
    .expect("bounds checked by validate, the start solved");
    let end = match sol.evaluation {
        Some(k) => solved[calls[k].expect("an improving design was solved")].clone(),
        None => start.clone(),
    };
    SearchRecord {
        from: from.into(),
        start: start.clone(),
        end,
        iterations: sol.iterations,
        last_step: sol.step,
        merit_history: sol.history,
    }
}

/// Euclidean distance.
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt()
}

/// Optimises `objective` over `spec`'s variables from the problem `base`; `progress` receives
/// one line per stage.
pub fn optimise(
    base: &KneedSpec,
    spec: &KneedOptimiseSpec,
    objective: Objective,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<KneedOptimum, KneedOptimiseError> {
    spec.validate(base)?;
    let space = Space {
        base,
        spec,
        objective,
        solves: AtomicUsize::new(0),
    };
    let x0: Vec<f64> = spec
        .variables
        .iter()
        .map(|v| file_value(base, &v.parameter).clamp(v.lower, v.upper))
        .collect();
    progress("the file's design");
    let first = space
        .solve(&x0, base.guess_state())
        .map_err(KneedOptimiseError::NoStart)?;
    let n = spec.variables.len();
    let g = spec.grid_points;
    let cells: Vec<Vec<f64>> = (0..g.pow(n as u32))
        .map(|mut k| {
            (0..n)
                .map(|_| {
                    let i = k % g;
                    k /= g;
                    (i as f64 + 0.5) / g as f64
                })
                .collect()
        })
        .collect();
    progress(&format!("start grid: {} designs", cells.len()));
    let mut grid: Vec<Evaluation> = cells
        .par_iter()
        .filter_map(|y| space.reach(&first, &space.unscale(y)).ok())
        .collect();
    let grid_count = [cells.len(), grid.len()];
    grid.sort_by(|a, b| a.merit.total_cmp(&b.merit));
    let mut starts: Vec<(Evaluation, &str)> = vec![(first.clone(), "file")];
    starts.extend(
        grid.into_iter()
            .filter(|e| e.feasible)
            .take(spec.starts)
            .map(|e| (e, "grid")),
    );
    progress(&format!("{} compass searches", starts.len()));
    let mut searches: Vec<SearchRecord> = starts
        .par_iter()
        .map(|(e, from)| search(&space, e, from))
        .collect();
    let best_of = |s: &[SearchRecord]| {
        s.iter()
            .map(|r| &r.end)
            .filter(|e| e.feasible)
            .min_by(|a, b| a.objective.total_cmp(&b.objective))
            .cloned()
    };
    let mut best = best_of(&searches).unwrap_or_else(|| first.clone());
    progress("verification slices");
    let (mut slices, mut slice_better) = verify(&space, &best);
    for round in 1..=ROUNDS {
        let Some(better) = &slice_better else { break };
        progress(&format!("search {round} from a better slice point"));
        searches.push(search(&space, better, "slice"));
        best = best_of(&searches).unwrap_or_else(|| first.clone());
        progress("verification slices");
        (slices, slice_better) = verify(&space, &best);
    }
    let gradient = gradient(&space, &best);
    let y = space.scale(&best.values);
    let projected_gradient = gradient
        .iter()
        .zip(&y)
        .map(|(d, y)| {
            d.map(|d| {
                // At a bound a derivative pointing out of the box is optimal.
                if (*y <= 1e-9 && d > 0.0) || (*y >= 1.0 - 1e-9 && d < 0.0) {
                    0.0
                } else {
                    d.abs() / best.objective.abs().max(1e-12)
                }
            })
        })
        .try_fold(0.0_f64, |m, d| d.map(|d| m.max(d)));
    let mut active_constraints = Vec::new();
    if objective != Objective::Stability
        && (best.spectral_radius - spec.max_spectral_radius).abs() < 1e-2 * spec.max_spectral_radius
    {
        active_constraints.push(format!(
            "spectral radius {:.4} at its bound {}",
            best.spectral_radius, spec.max_spectral_radius
        ));
    }
    if spec.min_speed > 0.0 && (best.speed_m_s - spec.min_speed).abs() < 1e-2 * spec.min_speed {
        active_constraints.push(format!(
            "speed {:.4} m/s at its bound {} m/s",
            best.speed_m_s, spec.min_speed
        ));
    }
    Ok(KneedOptimum {
        active_constraints,
        names: spec.variables.iter().map(|v| v.parameter.clone()).collect(),
        base: first,
        best,
        searches,
        grid: grid_count,
        slices,
        slice_better,
        gradient,
        projected_gradient,
        evaluations: space.solves.load(Ordering::Relaxed),
    })
}

/// The file's value of a design variable.
pub fn file_value(p: &KneedSpec, name: &str) -> f64 {
    let hip = p.hip.as_ref();
    match name {
        "hip.stiffness" => hip.map_or(f64::NAN, |h| h.stiffness),
        "hip.amplitude" => hip.map_or(f64::NAN, |h| h.amplitude),
        "hip.motor_delay" => hip.map_or(f64::NAN, |h| h.motor_delay),
        "knees.solenoid_time" => p.knees.solenoid_time,
        "knees.release_delay" => p.knees.release_delay,
        _ => f64::NAN,
    }
}

/// Slices through `best` along each variable, and the best feasible slice point if it beats
/// `best` by more than a relative 1e-6.
fn verify(space: &Space<'_>, best: &Evaluation) -> (Vec<KneedSlice>, Option<Evaluation>) {
    let y = space.scale(&best.values);
    let slices: Vec<KneedSlice> = (0..y.len())
        .into_par_iter()
        .map(|i| {
            let mut points = vec![(best.values[i], best.objective, best.feasible)];
            let mut stops = Vec::new();
            for side in [-1.0, 1.0] {
                let mut at = best.clone();
                for k in 1..=SLICE_SIDE {
                    let yi = y[i] + side * SLICE_HALF_WIDTH * k as f64 / SLICE_SIDE as f64;
                    if !(0.0..=1.0).contains(&yi) {
                        break;
                    }
                    let mut yk = y.clone();
                    yk[i] = yi;
                    match space.reach(&at, &space.unscale(&yk)) {
                        Ok(e) => {
                            points.push((e.values[i], e.objective, e.feasible));
                            at = e;
                        }
                        Err(why) => {
                            stops.push(format!(
                                "{} = {:.4}: {why}",
                                space.spec.variables[i].parameter,
                                space.unscale(&yk)[i]
                            ));
                            break;
                        }
                    }
                }
            }
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            KneedSlice {
                variable: space.spec.variables[i].parameter.clone(),
                points,
                stops,
            }
        })
        .collect();
    let better = slices_better(space, best, &slices);
    (slices, better)
}

/// The best feasible slice point below `best` (re-solved, so that its cycle comes with it).
fn slices_better(
    space: &Space<'_>,
    best: &Evaluation,
    slices: &[KneedSlice],
) -> Option<Evaluation> {
    let threshold = best.objective - 1e-6 * best.objective.abs();
    let (i, value) = slices
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.points.iter().map(move |p| (i, p)))
        .filter(|(_, p)| p.2 && p.1 < threshold)
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(i, p)| (i, p.0))?;
    let mut x = best.values.clone();
    x[i] = value;
    space.reach(best, &x).ok()
}

/// Central differences of the objective in the scaled variables at `best` (step 1e-3 of the
/// box; one-sided at a bound).
fn gradient(space: &Space<'_>, best: &Evaluation) -> Vec<Option<f64>> {
    const H: f64 = 1e-3;
    let y = space.scale(&best.values);
    (0..y.len())
        .into_par_iter()
        .map(|i| {
            // At a bound the neighbour on that side is the design itself.
            let f = |yi: f64| {
                if yi == y[i] {
                    return Some(best.objective);
                }
                let mut yk = y.clone();
                yk[i] = yi;
                let e = space.reach(best, &space.unscale(&yk)).ok()?;
                Some(e.objective)
            };
            let (lo, hi) = ((y[i] - H).max(0.0), (y[i] + H).min(1.0));
            Some((f(hi)? - f(lo)?) / (hi - lo))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Problem;

    fn prototype() -> KneedSpec {
        match Problem::load(Some(std::path::Path::new("problems/prototype.toml"))) {
            Ok(Problem::Kneed(p)) => p.spec,
            _ => panic!("problems/prototype.toml is a kneed problem"),
        }
    }

    #[test]
    fn every_parameter_is_set_and_read_back() {
        let mut p = prototype();
        for (k, (name, _)) in PARAMETERS.iter().enumerate() {
            let v = 0.0123 * (k + 1) as f64;
            set_parameter(&mut p, name, v).unwrap();
            assert_eq!(file_value(&p, name), v, "{name}");
        }
        assert_eq!(
            p.guess.psi,
            Some(-0.0246),
            "the set point moves the guess of ψ"
        );
        let err = set_parameter(&mut p, "hip.mass", 1.0).unwrap_err();
        assert_eq!(err, DesignVariableError::Unknown("hip.mass".into()));
        assert!(err.to_string().contains("hip.stiffness"), "{err}");
    }

    #[test]
    fn specs_are_checked_against_the_problem() {
        let p = prototype();
        assert!(KneedOptimiseSpec::default().validate(&p).is_ok());
        let with = |f: &dyn Fn(&mut KneedOptimiseSpec)| {
            let mut s = KneedOptimiseSpec::default();
            f(&mut s);
            s.validate(&p).unwrap_err().field
        };
        assert_eq!(
            with(&|s| s.variables[1].parameter = "hip.stiffness".into()),
            "optimise.variables[1].parameter"
        );
        assert_eq!(
            with(&|s| s.variables[0].upper = 0.1),
            "optimise.variables[0].lower"
        );
        assert_eq!(
            with(&|s| s.variables[0].lower = f64::NAN),
            "optimise.variables[0].lower"
        );
        assert_eq!(
            with(&|s| s.max_spectral_radius = 1.5),
            "optimise.max_spectral_radius"
        );
        assert_eq!(with(&|s| s.min_speed = -1.0), "optimise.min_speed");
        assert_eq!(with(&|s| s.grid_points = 9), "optimise.grid_points");
        assert_eq!(with(&|s| s.max_iterations = 0), "optimise.max_iterations");
        // A walker without a hip has no hip variables.
        let mut locked = p.clone();
        locked.hip = None;
        let FieldError { field, message } =
            KneedOptimiseSpec::default().validate(&locked).unwrap_err();
        assert_eq!(field, "optimise.variables[0].parameter");
        assert!(message.contains("[hip]"), "{message}");
    }
}
