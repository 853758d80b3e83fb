//! Co-optimisation of the walker's springs: the most efficient (or fastest, or most stable)
//! stable limit cycle within bounds on the design variables.
//!
//! * **Evaluation** of a design: its limit cycle by Newton–Poincaré, warm-started from the
//!   nearest design already solved and, failing that, reached by continuation from it; then the
//!   metrics, Floquet multipliers, posture sequence and heel-off flag.
//! * **Gradients**: exact for the cost of transport and the Froude number with respect to actuation
//!   parameters (dual-number sensitivities of the step map and the implicit function theorem, see
//!   [`super::sensitivity`]); the spectral radius (objective `stability`, or an active radius
//!   constraint) needs second derivatives of the map and is differentiated by central differences
//!   of converged cycles.
//! * **Constraints**: spectral radius ≤ `max_spectral_radius` and Froude ≥ `min_froude` by a
//!   quadratic penalty (weight 100 on the relative violation), the heel-off requirement and the
//!   existence of the cycle as hard constraints (a design that violates them is rejected by the
//!   line search).
//! * **Optimiser**: projected quasi-Newton (BFGS) on the box scaled to `[0, 1]ⁿ`, variables at a
//!   bound with the gradient pointing out are frozen; Armijo backtracking. **Multi-start** from the
//!   best points of a coarse grid (`grid_points` per variable), and a derivative-free
//!   Nelder–Mead fallback from a start where the gradient method stalls (posture-sequence changes
//!   make the objective non-smooth).

use super::limit_cycle::{self, Metrics};
use super::sensitivity::{sensitivities, DIFFERENTIABLE};
use super::sweep::{continue_to, get_parameter, problem_at, set_parameter, Anchor, PARAMETERS};
use crate::gait::GaitMetrics;
use crate::problem::FlatFootProblem;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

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
    /// Dotted parameter name (see [`PARAMETERS`]).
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

fn default_objective() -> Objective {
    Objective::Cot
}
fn default_radius() -> f64 {
    0.9
}
fn default_grid() -> usize {
    3
}
fn default_starts() -> usize {
    3
}
fn default_iterations() -> usize {
    25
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

impl OptimiseSpec {
    /// Checks names and bounds; errors name the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.variables.is_empty() {
            return Err((
                "optimise.variables".into(),
                "must list at least one variable".into(),
            ));
        }
        for (i, v) in self.variables.iter().enumerate() {
            let f = format!("optimise.variables[{i}]");
            if !PARAMETERS.contains(&v.parameter.as_str()) {
                return Err((
                    format!("{f}.parameter"),
                    format!(
                        "unknown parameter `{}` (known: {})",
                        v.parameter,
                        PARAMETERS.join(", ")
                    ),
                ));
            }
            if !(v.lower.is_finite() && v.upper.is_finite()) || v.lower <= 0.0 || v.upper <= v.lower
            {
                return Err((
                    format!("{f}.lower"),
                    format!(
                        "infeasible bounds [{}, {}] (need 0 < lower < upper, finite)",
                        v.lower, v.upper
                    ),
                ));
            }
        }
        if !(self.max_spectral_radius > 0.0 && self.max_spectral_radius <= 1.0) {
            return Err((
                "optimise.max_spectral_radius".into(),
                format!("must lie in (0, 1], got {}", self.max_spectral_radius),
            ));
        }
        if !(self.min_froude >= 0.0 && self.min_froude.is_finite()) {
            return Err((
                "optimise.min_froude".into(),
                format!("must be ≥ 0, got {}", self.min_froude),
            ));
        }
        if self.grid_points < 2 || self.starts == 0 || self.max_iterations == 0 {
            return Err((
                "optimise.grid_points".into(),
                "need grid_points ≥ 2, starts ≥ 1, max_iterations ≥ 1".into(),
            ));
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
    /// Penalised objective minimised.
    pub merit: f64,
    /// Fixed point.
    pub fixed_point: [f64; 3],
    /// Metrics.
    pub metrics: GaitMetrics,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// Floquet multipliers.
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Posture sequence.
    pub postures: Vec<String>,
    /// Heel-off.
    pub heel_off: bool,
    /// All constraints met.
    pub feasible: bool,
}

/// One optimiser iteration.
#[derive(Clone, Debug, Serialize)]
pub struct IterationRecord {
    /// Start number.
    pub start: usize,
    /// Iteration within the start.
    pub iteration: usize,
    /// Objective.
    pub objective: f64,
    /// Penalised objective.
    pub merit: f64,
    /// Projected-gradient norm (scaled variables).
    pub gradient_norm: f64,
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
    /// Iterations.
    pub iterations: usize,
    /// `gradient` or `nelder_mead` (fallback).
    pub method: String,
    /// Why it stopped.
    pub status: String,
}

/// Outcome of an optimisation.
#[derive(Clone, Debug, Serialize)]
pub struct Optimum {
    /// `optimal`, or why not.
    pub status: String,
    /// Objective.
    pub objective: Objective,
    /// Variable names.
    pub names: Vec<String>,
    /// Best design.
    pub best: Design,
    /// Every start.
    pub starts: Vec<StartResult>,
    /// Iteration history of all starts.
    pub history: Vec<IterationRecord>,
    /// Limit-cycle evaluations (Newton solves).
    pub evaluations: usize,
    /// Whether all starts reached the best design (within 1 % in every scaled variable and 1e-4
    /// relative in the objective).
    pub starts_agree: bool,
}

/// Why an optimisation could not run.
#[derive(Debug, thiserror::Error)]
pub enum OptimiseError {
    /// The problem has no limit cycle at its own parameters.
    #[error("no limit cycle at the problem's own parameters: {0}")]
    NoBase(String),
    /// No design of the start grid has a feasible stable cycle.
    #[error("no stable gait satisfying the constraints on the {0}-point start grid")]
    NoFeasibleStart(usize),
}

/// The evaluator: solved designs are cached and warm-start their neighbours.
struct Evaluator<'a> {
    base: &'a FlatFootProblem,
    names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    spec: &'a OptimiseSpec,
    objective: Objective,
    solved: RefCell<Vec<(Vec<f64>, [f64; 3])>>,
    evaluations: RefCell<usize>,
    /// Best feasible design evaluated anywhere (grid, line searches, simplex).
    best: RefCell<Option<Design>>,
}

impl Evaluator<'_> {
    fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (l, u))| (v - l) / (u - l))
            .collect()
    }
    fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (l, u))| l + v.clamp(0.0, 1.0) * (u - l))
            .collect()
    }

    /// Limit cycle at design `x` (unscaled).
    fn cycle(
        &self,
        x: &[f64],
    ) -> Option<(FlatFootProblem, [f64; 3], limit_cycle::LimitCycleReport)> {
        let mut p = problem_at(self.base, &self.names, x);
        // From a neighbouring cycle Newton needs a handful of iterations; more means the design
        // is too far and continuation takes over.
        p.solver.max_iterations = p.solver.max_iterations.min(8);
        let nearest = {
            let solved = self.solved.borrow();
            solved
                .iter()
                .min_by(|a, b| {
                    dist(&self.scale(&a.0), &self.scale(x))
                        .total_cmp(&dist(&self.scale(&b.0), &self.scale(x)))
                })
                .cloned()
        }?;
        *self.evaluations.borrow_mut() += 1;
        let mut r = limit_cycle::flat_foot(&p, nearest.1);
        accept_noisy(&mut r);
        // Continuation only for designs far from every solved one (the start grid); a failing
        // neighbour of a solved design is simply infeasible for the line search.
        if !r.converged && dist(&self.scale(&nearest.0), &self.scale(x)) > 0.05 {
            let from = Anchor::new(nearest.0.clone(), nearest.1);
            let (a, _) = continue_to(self.base, &self.names, &from, x, 0.125).ok()?;
            *self.evaluations.borrow_mut() += 1;
            r = limit_cycle::flat_foot(&p, a.u);
            accept_noisy(&mut r);
            if !r.converged {
                return None;
            }
        }
        let u = [
            r.fixed_point["theta1"],
            r.fixed_point["theta2"],
            r.fixed_point["dtheta1"],
        ];
        self.solved.borrow_mut().push((x.to_vec(), u));
        Some((p, u, r))
    }

    fn objective_of(&self, m: &GaitMetrics, rho: f64) -> f64 {
        match self.objective {
            Objective::Cot => m.cot,
            Objective::Speed => -m.froude,
            Objective::Stability => rho,
        }
    }

    /// Design record and penalised merit at `x`, or `None` when infeasible (no cycle, heel-off).
    fn design(&self, x: &[f64]) -> Option<Design> {
        let (_, u, r) = self.cycle(x)?;
        let Some(Metrics::FlatFoot(m)) = r.metrics else {
            return None;
        };
        match self.spec.heel_off {
            HeelOff::Required if !r.heel_off => return None,
            HeelOff::Forbidden if r.heel_off => return None,
            _ => {}
        }
        let obj = self.objective_of(&m, r.spectral_radius);
        let (pen_r, pen_v) = self.violations(&m, r.spectral_radius);
        let merit = obj + 100.0 * obj.abs().max(1e-3) * (pen_r * pen_r + pen_v * pen_v);
        let design = Design {
            values: x.to_vec(),
            objective: obj,
            merit,
            fixed_point: u,
            metrics: m,
            spectral_radius: r.spectral_radius,
            floquet_multipliers: r.floquet_multipliers.clone(),
            postures: r.postures.clone(),
            heel_off: r.heel_off,
            feasible: pen_r <= 0.0 && pen_v <= 0.0,
        };
        if design.feasible {
            let mut best = self.best.borrow_mut();
            if best.as_ref().is_none_or(|b| design.merit < b.merit) {
                *best = Some(design.clone());
            }
        }
        Some(design)
    }

    /// Relative violations of the radius and Froude constraints (0 when met).
    fn violations(&self, m: &GaitMetrics, rho: f64) -> (f64, f64) {
        let r = if self.objective == Objective::Stability {
            0.0
        } else {
            ((rho - self.spec.max_spectral_radius) / self.spec.max_spectral_radius).max(0.0)
        };
        let v = if self.spec.min_froude > 0.0 {
            ((self.spec.min_froude - m.froude) / self.spec.min_froude).max(0.0)
        } else {
            0.0
        };
        (r, v)
    }

    /// Gradient of the merit with respect to the *scaled* variables at a solved design.
    fn gradient(&self, d: &Design) -> Option<Vec<f64>> {
        let x = &d.values;
        let n = x.len();
        let width: Vec<f64> = self
            .lower
            .iter()
            .zip(&self.upper)
            .map(|(l, u)| u - l)
            .collect();
        let exact = self.objective != Objective::Stability
            && self
                .names
                .iter()
                .all(|n| DIFFERENTIABLE.contains(&n.as_str()));
        let mut g = vec![0.0; n];
        let (pen_r, pen_v) = self.violations(&d.metrics, d.spectral_radius);
        let weight = 100.0 * d.objective.abs().max(1e-3);
        // Objective and Froude penalty.
        if exact {
            let p = problem_at(self.base, &self.names, x);
            let s = sensitivities(
                &p.geometry,
                &p.actuation.actuation(),
                p.fall_angle_deg.to_radians(),
                &d.fixed_point,
                &self.names,
                &limit_cycle::sim_settings(&p.solver),
            )
            .ok()?;
            let dobj = match self.objective {
                Objective::Cot => s.cot.1.clone(),
                Objective::Speed => s.froude.1.iter().map(|v| -v).collect(),
                Objective::Stability => unreachable!("stability gradients are finite differences"),
            };
            for k in 0..n {
                g[k] = dobj[k] * width[k];
                if pen_v > 0.0 {
                    g[k] +=
                        weight * 2.0 * pen_v * (-s.froude.1[k] / self.spec.min_froude) * width[k];
                }
            }
        }
        // Spectral radius (and, without exact derivatives, everything) by central differences.
        let need_fd = !exact || pen_r > 0.0 || self.objective == Objective::Stability;
        if need_fd {
            for k in 0..n {
                let h = 1e-4;
                let mut yp = self.scale(x);
                let mut ym = yp.clone();
                yp[k] = (yp[k] + h).min(1.0);
                ym[k] = (ym[k] - h).max(0.0);
                let (dp, dm) = (
                    self.design(&self.unscale(&yp))?,
                    self.design(&self.unscale(&ym))?,
                );
                let dy = yp[k] - ym[k];
                if exact {
                    // Only the radius penalty is missing.
                    let pr = |d: &Design| self.violations(&d.metrics, d.spectral_radius).0;
                    g[k] += weight * (pr(&dp).powi(2) - pr(&dm).powi(2)) / dy;
                } else {
                    g[k] = (dp.merit - dm.merit) / dy;
                }
            }
        }
        Some(g)
    }
}

/// Residual below which a Newton run that hit its iteration limit still counts as a limit
/// cycle here: near posture-sequence boundaries (events grazing) the step map is only piecewise
/// smooth and its integration noise (rtol 1e-10 over ~10 events) keeps |Δu| from dropping
/// below 1e-10, although the fixed point is found to ~1e-9.
const NOISY_RESIDUAL: f64 = 1e-8;

fn accept_noisy(r: &mut limit_cycle::LimitCycleReport) {
    if !r.converged
        && r.residual < NOISY_RESIDUAL
        && r.status.starts_with("max_iterations")
        && r.metrics.is_some()
    {
        r.converged = true;
        r.status = format!("converged to residual {:.1e} (iteration limit)", r.residual);
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn projected_norm(y: &[f64], g: &[f64]) -> f64 {
    y.iter()
        .zip(g)
        .map(|(&yi, &gi)| {
            if (yi <= 0.0 && gi > 0.0) || (yi >= 1.0 && gi < 0.0) {
                0.0
            } else {
                gi.abs()
            }
        })
        .fold(0.0, f64::max)
}

/// Projected BFGS from the scaled start `y0`.
fn quasi_newton(
    ev: &Evaluator<'_>,
    start_no: usize,
    y0: &[f64],
    history: &mut Vec<IterationRecord>,
) -> Option<(Design, usize, String)> {
    let n = y0.len();
    let mut y = y0.to_vec();
    let mut d = ev.design(&ev.unscale(&y))?;
    let mut g = ev.gradient(&d)?;
    let mut b = nalgebra::DMatrix::<f64>::identity(n, n) * 0.05
        / g.iter().fold(1e-12_f64, |m, v| m.max(v.abs()));
    for it in 0..ev.spec.max_iterations {
        let pg = projected_norm(&y, &g);
        history.push(IterationRecord {
            start: start_no,
            iteration: it,
            objective: d.objective,
            merit: d.merit,
            gradient_norm: pg,
            values: d.values.clone(),
        });
        if pg < 1e-7 * d.merit.abs().max(1e-3) {
            return Some((d, it, "converged: projected gradient vanishes".into()));
        }
        let free: Vec<bool> = (0..n)
            .map(|i| !((y[i] <= 0.0 && g[i] > 0.0) || (y[i] >= 1.0 && g[i] < 0.0)))
            .collect();
        let gv =
            nalgebra::DVector::from_iterator(n, (0..n).map(|i| if free[i] { g[i] } else { 0.0 }));
        let mut dir = -(&b * &gv);
        for i in 0..n {
            if !free[i] {
                dir[i] = 0.0;
            }
        }
        if dir.dot(&gv) >= 0.0 {
            dir = -gv.clone();
            b = nalgebra::DMatrix::identity(n, n) * 0.05
                / g.iter().fold(1e-12_f64, |m, v| m.max(v.abs()));
        }
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha > 1e-6 {
            let yt: Vec<f64> = (0..n)
                .map(|i| (y[i] + alpha * dir[i]).clamp(0.0, 1.0))
                .collect();
            let step: f64 = (0..n).map(|i| (yt[i] - y[i]) * g[i]).sum();
            if let Some(dt) = ev.design(&ev.unscale(&yt)) {
                if dt.merit <= d.merit + 1e-4 * step.min(0.0) {
                    accepted = Some((yt, dt));
                    break;
                }
            }
            alpha *= 0.5;
        }
        let Some((yt, dt)) = accepted else {
            return Some((
                d,
                it,
                "line search failed (non-smooth objective or infeasible neighbourhood)".into(),
            ));
        };
        let s: Vec<f64> = (0..n).map(|i| yt[i] - y[i]).collect();
        let gt = ev.gradient(&dt)?;
        let sv = nalgebra::DVector::from_column_slice(&s);
        let rv = nalgebra::DVector::from_iterator(n, (0..n).map(|i| gt[i] - g[i]));
        let sr = sv.dot(&rv);
        if sr > 1e-12 {
            let rho = 1.0 / sr;
            let i = nalgebra::DMatrix::<f64>::identity(n, n);
            let left = &i - &sv * rv.transpose() * rho;
            b = &left * &b * left.transpose() + &sv * sv.transpose() * rho;
        }
        let small = s.iter().fold(0.0_f64, |m, v| m.max(v.abs())) < 1e-7;
        let flat = (d.merit - dt.merit).abs() < 1e-7 * d.merit.abs();
        y = yt;
        d = dt;
        g = gt;
        if small {
            return Some((d, it + 1, "converged: step below 1e-7 (scaled)".into()));
        }
        if flat {
            return Some((
                d,
                it + 1,
                "converged: objective change below 1e-7 relative".into(),
            ));
        }
    }
    Some((d, ev.spec.max_iterations, "iteration limit".into()))
}

/// Nelder–Mead on the scaled box (fallback where gradients mislead).
fn nelder_mead(ev: &Evaluator<'_>, y0: &[f64], iterations: usize) -> Option<(Design, usize)> {
    let n = y0.len();
    let f = |y: &[f64]| ev.design(&ev.unscale(y)).map_or(f64::INFINITY, |d| d.merit);
    let mut simplex: Vec<(Vec<f64>, f64)> = (0..=n)
        .map(|k| {
            let mut y = y0.to_vec();
            if k > 0 {
                y[k - 1] = if y[k - 1] > 0.9 {
                    y[k - 1] - 0.1
                } else {
                    y[k - 1] + 0.1
                };
            }
            let v = f(&y);
            (y, v)
        })
        .collect();
    let mut it = 0;
    while it < iterations {
        it += 1;
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[n].1 - simplex[0].1).abs() < 1e-9 * simplex[0].1.abs().max(1e-9) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|i| simplex[..n].iter().map(|p| p.0[i]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|i| (centroid[i] + t * (simplex[n].0[i] - centroid[i])).clamp(0.0, 1.0))
                .collect()
        };
        let r = along(-1.0);
        let fr = f(&r);
        if fr < simplex[0].1 {
            let e = along(-2.0);
            let fe = f(&e);
            simplex[n] = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (r, fr);
        } else {
            let c = along(0.5);
            let fc = f(&c);
            if fc < simplex[n].1 {
                simplex[n] = (c, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    p.0 = (0..n).map(|i| best[i] + 0.5 * (p.0[i] - best[i])).collect();
                    p.1 = f(&p.0);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    ev.design(&ev.unscale(&simplex[0].0)).map(|d| (d, it))
}

/// Runs the optimisation of problem `p` (its own parameters seed the first limit cycle).
pub fn optimise(
    p: &FlatFootProblem,
    spec: &OptimiseSpec,
    objective: Objective,
) -> Result<Optimum, OptimiseError> {
    let names: Vec<String> = spec.variables.iter().map(|v| v.parameter.clone()).collect();
    let ev = Evaluator {
        base: p,
        names: names.clone(),
        lower: spec.variables.iter().map(|v| v.lower).collect(),
        upper: spec.variables.iter().map(|v| v.upper).collect(),
        spec,
        objective,
        solved: RefCell::new(Vec::new()),
        evaluations: RefCell::new(0),
        best: RefCell::new(None),
    };
    let base = limit_cycle::flat_foot(p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
    if !base.converged {
        return Err(OptimiseError::NoBase(base.status));
    }
    let x_base: Vec<f64> = names
        .iter()
        .map(|n| get_parameter(p, n).unwrap_or(f64::NAN))
        .collect();
    ev.solved.borrow_mut().push((
        x_base,
        [
            base.fixed_point["theta1"],
            base.fixed_point["theta2"],
            base.fixed_point["dtheta1"],
        ],
    ));
    // Coarse grid, visited in order of distance from the base so continuation stays short.
    let n = names.len();
    let k = spec.grid_points;
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for _ in 0..n {
        grid = grid
            .into_iter()
            .flat_map(|g| {
                (0..k).map(move |j| {
                    let mut h = g.clone();
                    h.push(j as f64 / (k - 1) as f64);
                    h
                })
            })
            .collect();
    }
    let y_base = ev.scale(&ev.solved.borrow()[0].0);
    grid.sort_by(|a, b| dist(a, &y_base).total_cmp(&dist(b, &y_base)));
    let mut candidates: Vec<Design> = grid
        .iter()
        .filter_map(|y| ev.design(&ev.unscale(y)))
        .filter(|d| d.feasible)
        .collect();
    candidates.sort_by(|a, b| a.merit.total_cmp(&b.merit));
    // The problem's own design (inside the box and feasible) is always the first start: its
    // limit cycle is known exactly, and the gradient there is the user's local answer.
    if y_base.iter().all(|v| (0.0..=1.0).contains(v)) {
        if let Some(d) = ev.design(&ev.unscale(&y_base)).filter(|d| d.feasible) {
            candidates.insert(0, d);
        }
    }
    if candidates.is_empty() {
        return Err(OptimiseError::NoFeasibleStart(grid.len()));
    }
    let mut history = Vec::new();
    let mut starts = Vec::new();
    for (s, c) in candidates.iter().take(spec.starts).enumerate() {
        let y0 = ev.scale(&c.values);
        let (mut end, mut its, mut status) = quasi_newton(&ev, s, &y0, &mut history).unwrap_or((
            c.clone(),
            0,
            "gradient unavailable".into(),
        ));
        let mut method = "gradient".to_string();
        if status.starts_with("line search") || status.starts_with("gradient unavailable") {
            if let Some((d, i)) = nelder_mead(&ev, &ev.scale(&end.values), 30) {
                if d.merit < end.merit {
                    end = d;
                    method = "nelder_mead (fallback after gradient stall)".into();
                    status = format!("{status}; Nelder–Mead fallback");
                }
                its += i;
            }
        }
        starts.push(StartResult {
            start: c.values.clone(),
            end,
            iterations: its,
            method,
            status,
        });
    }
    // The best feasible design seen anywhere: at least as good as every start's end.
    let best = ev
        .best
        .borrow()
        .clone()
        .or_else(|| {
            starts
                .iter()
                .min_by(|a, b| a.end.merit.total_cmp(&b.end.merit))
                .map(|s| s.end.clone())
        })
        .expect("at least one start");
    let yb = ev.scale(&best.values);
    let starts_agree = starts.iter().all(|s| {
        let ys = ev.scale(&s.end.values);
        ys.iter().zip(&yb).all(|(a, b)| (a - b).abs() < 0.01)
            && (s.end.objective - best.objective).abs() <= 1e-4 * best.objective.abs()
    });
    let status = if best.feasible {
        "optimal".to_string()
    } else {
        "infeasible: constraints violated at the best design".to_string()
    };
    let evaluations = *ev.evaluations.borrow();
    Ok(Optimum {
        status,
        objective,
        names,
        best,
        starts,
        history,
        evaluations,
        starts_agree,
    })
}

/// Checks that every named variable exists and sets it (used by tests and commands).
pub fn apply(p: &mut FlatFootProblem, names: &[String], x: &[f64]) -> Result<(), String> {
    for (n, v) in names.iter().zip(x) {
        set_parameter(p, n, *v)?;
    }
    Ok(())
}
