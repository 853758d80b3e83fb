//! Parameter studies: a grid over model parameters, solved by continuation along one axis.
//!
//! The grid is the product of the axes of a problem's `[sweep]` table. The axis named by
//! `sweep.continuation` is swept sequentially: every other combination of values is a *branch*,
//! and along a branch each limit cycle seeds the next (natural-parameter continuation with a
//! secant predictor and step halving where Newton fails, down to `min_step_fraction` of the grid
//! spacing). A branch starts
//! at the grid value nearest the problem's own value of the continuation parameter and is
//! reached from the problem's base point by a homotopy in all swept parameters; it then runs up
//! and down from there. Branches are independent and run in parallel (rayon); each is
//! sequential, so results do not depend on the number of threads.
//!
//! Where Newton fails, the point is classified: a Floquet multiplier of the last converged point
//! near −1 triggers a search for a period-two cycle (a fixed point of the two-step map); a
//! multiplier near +1 signals a fold; a change of the posture sequence between the last good
//! point and the failure is reported as such.

use crate::gait::GaitMetrics;
use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map::{self, has_heel_off, FlatFootMap};
use crate::hybrid::{Failure, ReturnMap};
use crate::studies::boundary_curve::CurveKind;
use crate::studies::family::{settle, Family, Settlement, Verdict};
use crate::studies::limit_cycle::{self, sim_settings, step_metrics, walker};
use crate::studies::spec::FlatFootSpec;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::BTreeMap;
use stride_solvers::newton::Status;
use stride_solvers::Real;

/// One axis of a sweep: either `from`/`to`/`step` or an explicit list of `values`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Dotted parameter name, e.g. `actuation.k_ft` (see [`PARAMETERS`]).
    pub parameter: String,
    /// First value of a range.
    pub from: Option<f64>,
    /// Last value of a range (inclusive, up to rounding).
    pub to: Option<f64>,
    /// Spacing of a range.
    pub step: Option<f64>,
    /// Explicit values (instead of a range).
    pub values: Option<Vec<f64>>,
}

/// The `[sweep]` table of a problem file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The parameter swept by continuation (one of the axes).
    pub continuation: String,
    /// The grid axes.
    pub axes: Vec<AxisSpec>,
    /// Smallest continuation step, as a fraction of the grid spacing, before a point is given
    /// up (default 1/4: two halvings).
    #[serde(default = "default_min_fraction")]
    pub min_step_fraction: f64,
    /// Also write `comparison.md` against published data: `"tables_3_3_3_4"` (needs axes
    /// `actuation.ratio` and `actuation.k_ft`).
    #[serde(default)]
    pub compare: Option<String>,
    /// Boundaries of a two-axis sweep to trace as curves in its plane by two-parameter
    /// continuation (`"fold"`, `"heel_off_onset"`; [`crate::studies::boundary_curve`]); both
    /// axes must be differentiable actuation parameters. A fold-curve point costs about 5 s
    /// of CPU, a heel-off point about 1 s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<CurveKind>,
}

fn default_min_fraction() -> f64 {
    0.25
}

/// Parameters a sweep may vary.
pub const PARAMETERS: [&str; 9] = [
    "actuation.k_ft",
    "actuation.ratio",
    "actuation.k_h",
    "actuation.b_a",
    "actuation.tau_hip",
    "geometry.ankle_to_toe",
    "geometry.ankle_to_heel",
    "geometry.foot_mass",
    "geometry.hip_mass",
];

/// Reads a parameter of a problem by its dotted name.
pub fn get_parameter(p: &FlatFootSpec, name: &str) -> Option<f64> {
    Some(match name {
        "actuation.k_ft" => p.actuation.k_ft,
        "actuation.ratio" => p.actuation.ratio,
        "actuation.k_h" => p.actuation.k_h,
        "actuation.b_a" => p.actuation.b_a,
        "actuation.tau_hip" => p.actuation.tau_hip,
        "geometry.ankle_to_toe" => p.geometry.ankle_to_toe,
        "geometry.ankle_to_heel" => p.geometry.ankle_to_heel,
        "geometry.foot_mass" => p.geometry.foot_mass,
        "geometry.hip_mass" => p.geometry.hip_mass,
        _ => return None,
    })
}

/// Sets a parameter of a problem by its dotted name.
pub fn set_parameter(p: &mut FlatFootSpec, name: &str, v: f64) -> Result<(), String> {
    let slot = match name {
        "actuation.k_ft" => &mut p.actuation.k_ft,
        "actuation.ratio" => &mut p.actuation.ratio,
        "actuation.k_h" => &mut p.actuation.k_h,
        "actuation.b_a" => &mut p.actuation.b_a,
        "actuation.tau_hip" => &mut p.actuation.tau_hip,
        "geometry.ankle_to_toe" => &mut p.geometry.ankle_to_toe,
        "geometry.ankle_to_heel" => &mut p.geometry.ankle_to_heel,
        "geometry.foot_mass" => &mut p.geometry.foot_mass,
        "geometry.hip_mass" => &mut p.geometry.hip_mass,
        other => {
            return Err(format!(
                "unknown parameter `{other}` (known: {})",
                PARAMETERS.join(", ")
            ))
        }
    };
    *slot = v;
    Ok(())
}

/// `Err((field, message))` unless `name` is one of [`PARAMETERS`].
pub fn check_parameter(field: &str, name: &str) -> Result<(), (String, String)> {
    if PARAMETERS.contains(&name) {
        return Ok(());
    }
    Err((
        field.to_string(),
        format!(
            "unknown parameter `{name}` (known: {})",
            PARAMETERS.join(", ")
        ),
    ))
}

/// Largest grid a sweep may have, in points (all axes together, and so also per axis): a
/// larger grid would take days and its values alone could exhaust memory, so a tiny `step` is
/// rejected before any value is built.
pub const MAX_GRID_POINTS: usize = 100_000;

/// Why a problem variant (a sweep grid point, an optimiser's trial design) is not a valid
/// problem: the same checks as a problem file ([`FlatFootSpec::validate`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VariantError {
    /// A parameter name that is not one of [`PARAMETERS`].
    #[error("unknown parameter `{0}` (known: {list})", list = PARAMETERS.join(", "))]
    UnknownParameter(String),
    /// The variant fails validation.
    #[error("{assignment} gives an invalid problem: {field} {message}")]
    Invalid {
        /// The values set, as `name = value, …`.
        assignment: String,
        /// Dotted field that fails.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

/// A validated grid.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Axis names, continuation axis last.
    pub names: Vec<String>,
    /// Values per axis, in the same order.
    pub values: Vec<Vec<f64>>,
    /// Smallest continuation step fraction.
    pub min_step_fraction: f64,
    /// Published data to compare with, if any.
    pub compare: Option<String>,
    /// Boundaries to trace as curves in the plane (two-axis grids).
    pub curves: Vec<CurveKind>,
}

impl Grid {
    /// Validates a sweep table against the known parameters; errors name the field.
    pub fn new(spec: &SweepSpec) -> Result<Grid, (String, String)> {
        if spec.axes.is_empty() {
            return Err(("sweep.axes".into(), "must list at least one axis".into()));
        }
        let mut names = Vec::new();
        let mut values = Vec::new();
        for (i, a) in spec.axes.iter().enumerate() {
            let field = format!("sweep.axes[{i}]");
            check_parameter(&format!("{field}.parameter"), &a.parameter)?;
            if names.contains(&a.parameter) {
                return Err((
                    format!("{field}.parameter"),
                    format!("`{}` appears twice", a.parameter),
                ));
            }
            let vals = match (&a.values, a.from, a.to, a.step) {
                (Some(v), None, None, None) => v.clone(),
                (None, Some(from), Some(to), Some(step)) => {
                    if !(step.is_finite() && step > 0.0) {
                        return Err((format!("{field}.step"), format!("must be > 0, got {step}")));
                    }
                    if !(from.is_finite() && to.is_finite()) || to < from {
                        return Err((
                            format!("{field}.to"),
                            format!("empty range from {from} to {to}"),
                        ));
                    }
                    // Count in floating point first (finite or +inf: from, to, step are finite and step > 0):
                    // a tiny step must not reach the allocator.
                    let n = ((to - from) / step + 1e-9).floor();
                    if n >= MAX_GRID_POINTS as f64 {
                        return Err((
                            format!("{field}.step"),
                            format!(
                                "step {step} from {from} to {to} gives {} values, more than the limit of {MAX_GRID_POINTS} grid points",
                                n + 1.0
                            ),
                        ));
                    }
                    (0..=n as usize)
                        .map(|k| round12(from + k as f64 * step))
                        .collect()
                }
                _ => {
                    return Err((
                        field,
                        "give either `values` or all of `from`, `to`, `step`".into(),
                    ))
                }
            };
            if vals.is_empty() {
                return Err((format!("{field}.values"), "empty list of values".into()));
            }
            if vals.len() > MAX_GRID_POINTS {
                return Err((
                    format!("{field}.values"),
                    format!(
                        "{} values, more than the limit of {MAX_GRID_POINTS} grid points",
                        vals.len()
                    ),
                ));
            }
            if let Some(v) = vals.iter().find(|v| !v.is_finite() || **v < 0.0) {
                let end = if a.values.is_some() { "values" } else { "from" };
                return Err((
                    format!("{field}.{end}"),
                    format!("values must be finite and ≥ 0, got {v}"),
                ));
            }
            names.push(a.parameter.clone());
            values.push(vals);
        }
        let points = values
            .iter()
            .try_fold(1_usize, |acc, v| acc.checked_mul(v.len()))
            .filter(|&n| n <= MAX_GRID_POINTS);
        if points.is_none() {
            let sizes: Vec<String> = values.iter().map(|v| v.len().to_string()).collect();
            return Err((
                "sweep.axes".into(),
                format!(
                    "the grid has {} points, more than the limit of {MAX_GRID_POINTS}",
                    sizes.join(" × ")
                ),
            ));
        }
        let Some(ci) = names.iter().position(|n| *n == spec.continuation) else {
            return Err((
                "sweep.continuation".into(),
                format!("`{}` is not one of the axes {:?}", spec.continuation, names),
            ));
        };
        let c = names.remove(ci);
        let cv = values.remove(ci);
        names.push(c);
        values.push(cv);
        if !(spec.min_step_fraction > 0.0 && spec.min_step_fraction <= 1.0) {
            return Err((
                "sweep.min_step_fraction".into(),
                format!("must lie in (0, 1], got {}", spec.min_step_fraction),
            ));
        }
        if let Some(c) = &spec.compare {
            let has = |n: &str| names.iter().any(|x| x == n);
            if c != "tables_3_3_3_4" {
                return Err((
                    "sweep.compare".into(),
                    format!("unknown reference `{c}` (known: \"tables_3_3_3_4\")"),
                ));
            }
            if !(has("actuation.ratio") && has("actuation.k_ft")) {
                return Err((
                    "sweep.compare".into(),
                    "tables_3_3_3_4 needs the axes actuation.ratio and actuation.k_ft".into(),
                ));
            }
        }
        if !spec.curves.is_empty() {
            let differentiable =
                |n: &String| crate::studies::sensitivity::DIFFERENTIABLE.contains(&n.as_str());
            if names.len() != 2 || !names.iter().all(differentiable) {
                return Err((
                    "sweep.curves".into(),
                    format!(
                        "needs exactly two axes, both among {}",
                        crate::studies::sensitivity::DIFFERENTIABLE.join(", ")
                    ),
                ));
            }
        }
        Ok(Grid {
            names,
            values,
            min_step_fraction: spec.min_step_fraction,
            compare: spec.compare.clone(),
            curves: spec.curves.clone(),
        })
    }

    /// [`Grid::new`], and every value of every axis checked against `base`: set alone into
    /// the base problem, each must give a valid problem ([`check_values`]). Every check of
    /// [`FlatFootSpec::validate`] on a sweepable parameter is an interval on that one
    /// parameter (the others fixed), so then every grid point, and every point on the
    /// continuation paths between them and the base, is a valid problem too.
    pub fn for_problem(spec: &SweepSpec, base: &FlatFootSpec) -> Result<Grid, (String, String)> {
        let grid = Grid::new(spec)?;
        for (i, axis) in spec.axes.iter().enumerate() {
            let k = grid
                .names
                .iter()
                .position(|n| *n == axis.parameter)
                .expect("Grid::new keeps every axis");
            check_values(
                base,
                &format!("sweep.axes[{i}]"),
                &axis.parameter,
                &grid.values[k],
            )?;
        }
        Ok(grid)
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.values.iter().map(Vec::len).product()
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The branches: every combination of the non-continuation axes.
    pub fn branches(&self) -> Vec<Vec<f64>> {
        let fixed = &self.values[..self.values.len() - 1];
        let mut out = vec![Vec::new()];
        for axis in fixed {
            out = out
                .into_iter()
                .flat_map(|prefix| {
                    axis.iter().map(move |v| {
                        let mut p = prefix.clone();
                        p.push(*v);
                        p
                    })
                })
                .collect();
        }
        out
    }

    /// Values of the continuation axis.
    pub fn continuation_values(&self) -> &[f64] {
        self.values.last().map(Vec::as_slice).unwrap_or(&[])
    }
}

fn round12(x: f64) -> f64 {
    (x * 1e12).round() / 1e12
}

/// Result at one grid point.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PointResult {
    /// Branch number (order of [`Grid::branches`]).
    pub branch: usize,
    /// Index along the continuation axis.
    pub index: usize,
    /// Parameter values (grid axes, in grid order).
    pub parameters: Vec<(String, f64)>,
    /// A limit cycle was found (of period `period`).
    pub converged: bool,
    /// `converged`, or why not (fold, posture-sequence change, fall, …).
    pub status: String,
    /// 1 for a period-one gait, 2 for a period-two (asymmetric) gait.
    pub period: usize,
    /// Section states `(θ1, θ2, θ̇1)` (of the first step for period two).
    pub fixed_point: [f64; 3],
    /// Floquet multipliers `[re, im]` (of the `period`-step map).
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Largest Floquet modulus (NaN, written as `null`, when there is no cycle).
    #[serde(deserialize_with = "null_as_nan")]
    pub spectral_radius: f64,
    /// Spectral radius below 1.
    pub stable: bool,
    /// Posture sequence of one step.
    pub postures: Vec<String>,
    /// Single-support heel-off occurs.
    pub heel_off: bool,
    /// Metrics (thesis and plain conventions; averaged over the steps of a period-two gait).
    pub metrics: Option<GaitMetrics>,
    /// Newton iterations at this point (summed over continuation sub-steps).
    pub newton_iterations: usize,
    /// Smallest stance-heel force in flat-foot single support (period-one gaits).
    pub heel_margin: Option<step_map::HeelMargin>,
    /// Where natural-parameter continuation failed: what arclength continuation from the
    /// converged neighbours along the continuation axis found (one entry per neighbour traced).
    #[serde(default)]
    pub settled: Vec<Settlement>,
}

/// Secant `(du/dσ, direction)` between two converged points (None if they coincide).
fn secant_between(
    p0: &[f64],
    u0: &[f64; 3],
    p1: &[f64],
    u1: &[f64; 3],
) -> Option<([f64; 3], Vec<f64>)> {
    let d = p0
        .iter()
        .zip(p1)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    (d > 0.0).then(|| {
        (
            std::array::from_fn(|k| (u1[k] - u0[k]) / d),
            p1.iter().zip(p0).map(|(a, b)| (a - b) / d).collect(),
        )
    })
}

/// JSON writes NaN as `null`; read it back as NaN.
fn null_as_nan<'de, De: serde::Deserializer<'de>>(d: De) -> Result<f64, De::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A converged point of a branch, used to seed the next.
#[derive(Clone, Debug)]
struct Anchor {
    params: Vec<f64>,
    u: [f64; 3],
    /// Secant `du/dσ` per unit parameter distance σ, and the unit direction in parameter space it
    /// was taken along (for the predictor).
    secant: Option<([f64; 3], Vec<f64>)>,
    rho: f64,
    multipliers: Vec<[f64; 2]>,
    postures: Vec<String>,
}

/// The problem `base` with parameters `names` set to `values`, validated like a problem file
/// ([`FlatFootSpec::validate`]; the study tables are not copied into the variant).
pub fn problem_at(
    base: &FlatFootSpec,
    names: &[String],
    values: &[f64],
) -> Result<FlatFootSpec, VariantError> {
    let mut p = base.clone();
    for (n, v) in names.iter().zip(values) {
        set_parameter(&mut p, n, *v).map_err(|_| VariantError::UnknownParameter(n.clone()))?;
    }
    p.validate()
        .map_err(|(field, message)| VariantError::Invalid {
            assignment: names
                .iter()
                .zip(values)
                .map(|(n, v)| format!("{n} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
            field,
            message,
        })?;
    Ok(p)
}

/// `Err((field, message))` naming `field` (a grid axis or a design variable) when setting
/// parameter `name` of `base` to one of `values` gives an invalid problem.
pub fn check_values(
    base: &FlatFootSpec,
    field: &str,
    name: &str,
    values: &[f64],
) -> Result<(), (String, String)> {
    let names = [name.to_string()];
    for v in values {
        problem_at(base, &names, std::slice::from_ref(v))
            .map_err(|e| (field.to_string(), format!("value {v}: {e}")))?;
    }
    Ok(())
}

struct Solved {
    u: [f64; 3],
    rho: f64,
    multipliers: Vec<[f64; 2]>,
    iterations: usize,
}

/// Newton iterations allowed per continuation sub-step: from a neighbouring limit cycle Newton
/// converges in a handful; more means the step was too long.
const CONTINUATION_ITERATIONS: usize = 12;

fn newton_at(p: &FlatFootSpec, guess: [f64; 3]) -> Result<Solved, String> {
    let w = walker(p);
    let s = sim_settings(&p.solver);
    let map = FlatFootMap {
        walker: &w,
        settings: &s,
    };
    let mut solver = p.solver.clone();
    solver.max_iterations = solver.max_iterations.min(CONTINUATION_ITERATIONS);
    let fp = limit_cycle::solve(&map, guess, &solver);
    match fp.status {
        Status::Converged => {
            let (multipliers, rho) = limit_cycle::floquet(&fp);
            Ok(Solved {
                u: [fp.u[0], fp.u[1], fp.u[2]],
                rho,
                multipliers,
                iterations: fp.iterations,
            })
        }
        Status::ModelFailure(m) => Err(m),
        other => Err(other.to_string()),
    }
}

/// Continues from `from` (converged at `from.params`) to `target` along the straight line in
/// parameter space, halving the step when Newton fails. Returns the solution and the Newton
/// iterations spent, or the last good anchor and the failure message.
fn continue_to(
    base: &FlatFootSpec,
    names: &[String],
    from: &Anchor,
    target: &[f64],
    min_fraction: f64,
) -> Result<(Anchor, usize), Box<(Anchor, String)>> {
    let mut anchor = from.clone();
    let mut s = 0.0_f64;
    let mut ds = 1.0_f64;
    let mut iterations = 0;
    let distance = |a: &[f64], b: &[f64]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    };
    while s < 1.0 - 1e-12 {
        let s_next = (s + ds).min(1.0);
        let params: Vec<f64> = from
            .params
            .iter()
            .zip(target)
            .map(|(a, b)| a + s_next * (b - a))
            .collect();
        let p = match problem_at(base, names, &params) {
            Ok(p) => p,
            Err(e) => return Err(Box::new((anchor, e.to_string()))),
        };
        // Secant predictor along the previous direction (none when turning back).
        let d = distance(&params, &anchor.params);
        let dir: Vec<f64> = params
            .iter()
            .zip(&anchor.params)
            .map(|(a, b)| (a - b) / d.max(1e-300))
            .collect();
        let mut guess = anchor.u;
        if let Some((du, old_dir)) = &anchor.secant {
            let cos: f64 = dir.iter().zip(old_dir).map(|(a, b)| a * b).sum();
            if cos > 0.0 {
                for k in 0..3 {
                    guess[k] += du[k] * d * cos;
                }
            }
        }
        match newton_at(&p, guess) {
            Ok(sol) => {
                iterations += sol.iterations;
                anchor = Anchor {
                    secant: secant_between(&anchor.params, &anchor.u, &params, &sol.u),
                    params,
                    u: sol.u,
                    rho: sol.rho,
                    multipliers: sol.multipliers,
                    postures: from.postures.clone(),
                };
                s = s_next;
                ds = (ds * 2.0).min(1.0 - s).max(min_fraction);
            }
            Err(e) => {
                if ds <= min_fraction + 1e-12 {
                    return Err(Box::new((anchor, e)));
                }
                ds = (ds / 2.0).max(min_fraction);
            }
        }
    }
    Ok((anchor, iterations))
}

/// Posture sequence of one step of `p` from `u`, or why the step fails.
fn postures_at(p: &FlatFootSpec, u: &[f64; 3]) -> Result<Vec<String>, Failure> {
    let w = walker(p);
    step_map::step(&w, u, &sim_settings(&p.solver), None)
        .map(|s| s.postures.into_iter().map(|n| n.0).collect())
}

/// The two-step map, for period-two gaits.
struct TwoStep<'a> {
    walker: &'a Walker<f64>,
    settings: &'a SimSettings,
}

impl ReturnMap<3> for TwoStep<'_> {
    type Failure = Failure;
    fn apply<S: Real>(&self, u: [S; 3]) -> Result<[S; 3], Self::Failure> {
        let one = FlatFootMap {
            walker: self.walker,
            settings: self.settings,
        };
        let v = one.apply(u)?;
        one.apply(v)
    }
}

/// Full record of a converged point (metrics, postures, heel-off) of period `period`.
fn record(
    p: &FlatFootSpec,
    branch: usize,
    index: usize,
    params: Vec<(String, f64)>,
    sol: &Solved,
    period: usize,
    iterations: usize,
) -> PointResult {
    let w = walker(p);
    let s = sim_settings(&p.solver);
    let mut u = sol.u;
    let mut postures = Vec::new();
    let mut sum: Option<GaitMetrics> = None;
    let mut status = "converged".to_string();
    for _ in 0..period {
        match step_map::step(&w, &u, &s, None) {
            Ok(st) => {
                if postures.is_empty() {
                    postures = st.postures.iter().map(|n| n.0.clone()).collect();
                }
                let m = step_metrics(&p.geometry, &st);
                sum = Some(match sum {
                    None => m,
                    Some(a) => average(&a, &m),
                });
                u = st.u_next;
            }
            Err(e) => {
                status = format!("model_failure: {e}");
                sum = None;
                break;
            }
        }
    }
    let names: Vec<crate::hybrid::contact::PostureName> = postures
        .iter()
        .map(|n| crate::hybrid::contact::PostureName(n.clone()))
        .collect();
    PointResult {
        branch,
        index,
        parameters: params,
        converged: sum.is_some(),
        status,
        period,
        fixed_point: sol.u,
        floquet_multipliers: sol.multipliers.clone(),
        spectral_radius: sol.rho,
        stable: sol.rho < 1.0,
        heel_off: has_heel_off(&names),
        postures,
        metrics: sum,
        newton_iterations: iterations,
        heel_margin: if period == 1 {
            step_map::heel_margin(&w, &sol.u, &s)
        } else {
            None
        },
        settled: Vec::new(),
    }
}

fn average(a: &GaitMetrics, b: &GaitMetrics) -> GaitMetrics {
    let m = |x: f64, y: f64| 0.5 * (x + y);
    GaitMetrics {
        step_length: m(a.step_length, b.step_length),
        step_period: m(a.step_period, b.step_period),
        froude: m(a.froude, b.froude),
        w_act: m(a.w_act, b.w_act),
        cot: m(a.cot, b.cot),
        plain: crate::gait::PlainMetrics {
            step_length_m: m(a.plain.step_length_m, b.plain.step_length_m),
            step_length: m(a.plain.step_length, b.plain.step_length),
            step_period_s: m(a.plain.step_period_s, b.plain.step_period_s),
            step_period: m(a.plain.step_period, b.plain.step_period),
            speed: m(a.plain.speed, b.plain.speed),
            froude: m(a.plain.froude, b.plain.froude),
            cot: m(a.plain.cot, b.plain.cot),
        },
    }
}

fn failed_point(
    branch: usize,
    index: usize,
    params: Vec<(String, f64)>,
    status: String,
    last: &Anchor,
) -> PointResult {
    PointResult {
        branch,
        index,
        parameters: params,
        converged: false,
        status,
        period: 0,
        fixed_point: last.u,
        floquet_multipliers: Vec::new(),
        spectral_radius: f64::NAN,
        stable: false,
        postures: Vec::new(),
        heel_off: false,
        metrics: None,
        newton_iterations: 0,
        heel_margin: None,
        settled: Vec::new(),
    }
}

/// Largest imaginary part of a Floquet multiplier `[re, im]` still counted as real.
const REAL_MULTIPLIER_TOL: f64 = 1e-6;
/// A real multiplier of the last converged point within this distance of +1 signals a fold.
const FOLD_WINDOW: f64 = 0.15;
/// A real multiplier of the last converged point below this value signals a flip (period
/// doubling): the multiplier is heading for −1, which a grid step may overshoot by a lot.
const FLIP_BELOW: f64 = -0.7;

/// Whether the multipliers `[re, im]` of the last converged point signal a flip: the one test
/// used both to look for a period-two cycle and to name a failure.
fn flip_signalled(multipliers: &[[f64; 2]]) -> bool {
    multipliers
        .iter()
        .any(|[a, b]| b.abs() < REAL_MULTIPLIER_TOL && *a < FLIP_BELOW)
}

/// Explains a continuation failure from the last converged point; `target_postures` is the
/// posture sequence of one step at the target parameters from the last converged state, or
/// why that step fails.
fn classify(
    last: &Anchor,
    target_postures: &Result<Vec<String>, Failure>,
    message: &str,
) -> String {
    let fold = last
        .multipliers
        .iter()
        .any(|[a, b]| b.abs() < REAL_MULTIPLIER_TOL && (a - 1.0).abs() < FOLD_WINDOW);
    let why = if fold {
        format!(
            "fold: a Floquet multiplier of the last converged point is near +1 (ρ = {:.3})",
            last.rho
        )
    } else if flip_signalled(&last.multipliers) {
        "flip: a Floquet multiplier near −1 (period doubling)".to_string()
    } else {
        match target_postures {
            Ok(t) if t != &last.postures => format!(
                "posture sequence changed from {} to {}",
                last.postures.join("→"),
                t.join("→")
            ),
            Ok(_) => "no limit cycle".to_string(),
            Err(e) => format!(
                "no limit cycle (a step from the last converged state fails at these parameters: {e})"
            ),
        }
    };
    format!("{why}; Newton: {message}")
}

/// Runs one branch; `emit` receives each finished point (in the order they finish).
///
/// Points where natural-parameter continuation fails are held until the branch has been swept
/// both ways and then settled from their converged neighbours by arclength continuation
/// ([`crate::studies::family::settle`]).
pub fn run_branch(
    base: &FlatFootSpec,
    grid: &Grid,
    branch: usize,
    fixed: &[f64],
    done: &dyn Fn(usize) -> Option<PointResult>,
    emit: &(dyn Fn(PointResult) + Sync),
) {
    let converged: RefCell<BTreeMap<usize, [f64; 3]>> = RefCell::default();
    let held: RefCell<Vec<PointResult>> = RefCell::default();
    let resumed = |i: usize| done(i).is_some();
    let emit_in_branch = |r: PointResult| {
        if r.converged && r.period == 1 {
            converged.borrow_mut().insert(r.index, r.fixed_point);
        }
        if r.converged || resumed(r.index) {
            emit(r);
        } else {
            held.borrow_mut().push(r);
        }
    };
    sweep_branch(base, grid, fixed, branch, done, &emit_in_branch);
    let params_of = |i: usize| -> Vec<f64> {
        let mut v = fixed.to_vec();
        v.push(grid.continuation_values()[i]);
        v
    };
    for r in settle_failures(
        base,
        grid,
        branch,
        &params_of,
        &converged.into_inner(),
        held.into_inner(),
    ) {
        emit(r);
    }
}

/// Settles the failed points `held` of a branch: for each, the families through the nearest
/// converged period-one neighbours below and above (`converged`: index → fixed point) are traced
/// by arclength continuation towards it (one trace per neighbour and side, shared by the failed
/// points behind it). A family that passes the point gives its cycle (corrected by Newton
/// there); otherwise the point keeps its failure, prefixed by what each trace found (a fold, a
/// flip, the family's end).
fn settle_failures(
    base: &FlatFootSpec,
    grid: &Grid,
    branch: usize,
    params_of: &dyn Fn(usize) -> Vec<f64>,
    converged: &BTreeMap<usize, [f64; 3]>,
    held: Vec<PointResult>,
) -> Vec<PointResult> {
    let names = &grid.names;
    let cname = names.last().expect("grid has a continuation axis");
    let cvals = grid.continuation_values();
    // Neighbour (index, side) → the failed points it answers for.
    let mut groups: BTreeMap<(usize, bool), Vec<usize>> = BTreeMap::new();
    for r in &held {
        let i = r.index;
        if let Some((&j, _)) = converged.range(..i).next_back() {
            groups.entry((j, true)).or_default().push(i);
        }
        if let Some((&j, _)) = converged.range(i + 1..).next() {
            groups.entry((j, false)).or_default().push(i);
        }
    }
    let mut verdicts: BTreeMap<usize, Vec<Verdict>> = BTreeMap::new();
    // Traces that could not be set up, recorded in the status of the points they answer for.
    let mut unsettled: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for ((j, _), targets) in &groups {
        let mut note = |e: String| {
            let short = cname.rsplit('.').next().unwrap_or(cname);
            for &i in targets {
                unsettled.entry(i).or_default().push(format!(
                    "the family through {short} = {} could not be traced ({e})",
                    cvals[*j]
                ));
            }
        };
        let p = match problem_at(base, names, &params_of(*j)) {
            Ok(p) => p,
            Err(e) => {
                note(e.to_string());
                continue;
            }
        };
        let family = match Family::new(&p, cname) {
            Ok(f) => f,
            Err(e) => {
                note(e);
                continue;
            }
        };
        let lambdas: Vec<f64> = targets.iter().map(|&i| cvals[i]).collect();
        let (found, _) = settle(&family, converged[j], cvals[*j], &lambdas);
        for (&i, v) in targets.iter().zip(found) {
            verdicts.entry(i).or_default().push(v);
        }
    }
    held.into_iter()
        .map(|mut r| {
            let mut notes = unsettled.remove(&r.index).unwrap_or_default();
            for (s, u) in verdicts.remove(&r.index).unwrap_or_default() {
                if let (Settlement::Found { .. }, Some(u)) = (&s, u) {
                    let target = params_of(r.index);
                    let named = names.iter().cloned().zip(target.iter().copied()).collect();
                    let solved = problem_at(base, names, &target)
                        .map_err(|e| e.to_string())
                        .and_then(|p| newton_at(&p, u).map(|sol| (p, sol)));
                    match solved {
                        Ok((p, sol)) => {
                            let mut found =
                                record(&p, branch, r.index, named, &sol, 1, sol.iterations);
                            found.status = format!("converged ({})", s.describe(cname));
                            found.settled = vec![s];
                            return found;
                        }
                        Err(e) => notes.push(format!(
                            "{}, but Newton there fails: {e}",
                            s.describe(cname)
                        )),
                    }
                } else {
                    notes.push(s.describe(cname));
                }
                r.settled.push(s);
            }
            if !notes.is_empty() {
                r.status = format!("{}; natural continuation: {}", notes.join("; "), r.status);
            }
            r
        })
        .collect()
}

/// Natural-parameter continuation of one branch, up from the start point and then down.
fn sweep_branch(
    base: &FlatFootSpec,
    grid: &Grid,
    fixed: &[f64],
    branch: usize,
    done: &dyn Fn(usize) -> Option<PointResult>,
    emit: &dyn Fn(PointResult),
) {
    let names = &grid.names;
    let cvals = grid.continuation_values();
    let cname = names.last().expect("grid has a continuation axis");
    let base_c = get_parameter(base, cname).unwrap_or(cvals[0]);
    let start = (0..cvals.len())
        .min_by(|&a, &b| {
            (cvals[a] - base_c)
                .abs()
                .total_cmp(&(cvals[b] - base_c).abs())
        })
        .unwrap_or(0);
    let params_of = |i: usize| -> Vec<f64> {
        let mut v = fixed.to_vec();
        v.push(cvals[i]);
        v
    };
    let named = |v: &[f64]| -> Vec<(String, f64)> {
        names.iter().cloned().zip(v.iter().copied()).collect()
    };
    // Seed: the base problem's own limit cycle, then a homotopy to the branch's start point.
    let base_params: Vec<f64> = names
        .iter()
        .map(|n| get_parameter(base, n).expect("validated"))
        .collect();
    let seed = newton_at(
        base,
        [base.guess.theta1, base.guess.theta2, base.guess.dtheta1],
    )
    .and_then(|sol| {
        let postures = postures_at(base, &sol.u)
            .map_err(|e| format!("the step from the fixed point fails: {e}"))?;
        Ok(Anchor {
            params: base_params.clone(),
            u: sol.u,
            secant: None,
            rho: sol.rho,
            multipliers: sol.multipliers,
            postures,
        })
    });
    let seed = match seed {
        Ok(a) => a,
        Err(e) => {
            for i in 0..cvals.len() {
                let v = params_of(i);
                emit(failed_point(
                    branch,
                    i,
                    named(&v),
                    format!("no limit cycle at the problem's base parameters: {e}"),
                    &Anchor {
                        params: v.clone(),
                        u: [base.guess.theta1, base.guess.theta2, base.guess.dtheta1],
                        secant: None,
                        rho: f64::NAN,
                        multipliers: Vec::new(),
                        postures: Vec::new(),
                    },
                ));
            }
            return;
        }
    };
    // Ok: the point converged; Err: it did not, with the anchor to continue from.
    let solve_point = |from: &Anchor, i: usize| -> Result<Anchor, Box<Anchor>> {
        let target = params_of(i);
        if let Some(prev) = done(i) {
            // Resumed: reuse the stored result as the anchor.
            emit(prev.clone());
            return if prev.converged && prev.period == 1 {
                Ok(Anchor {
                    secant: secant_between(&from.params, &from.u, &target, &prev.fixed_point),
                    params: target,
                    u: prev.fixed_point,
                    rho: prev.spectral_radius,
                    multipliers: prev.floquet_multipliers.clone(),
                    postures: prev.postures.clone(),
                })
            } else {
                Err(Box::new(from.clone()))
            };
        }
        let p = match problem_at(base, names, &target) {
            Ok(p) => p,
            Err(e) => {
                emit(failed_point(branch, i, named(&target), e.to_string(), from));
                return Err(Box::new(from.clone()));
            }
        };
        match continue_to(base, names, from, &target, grid.min_step_fraction) {
            Ok((a, it)) => {
                let sol = Solved {
                    u: a.u,
                    rho: a.rho,
                    multipliers: a.multipliers.clone(),
                    iterations: it,
                };
                let r = record(&p, branch, i, named(&target), &sol, 1, it);
                let postures = r.postures.clone();
                emit(r);
                Ok(Anchor { postures, ..a })
            }
            Err(failure) => {
                let (last, msg) = *failure;
                // No cycle at the target: record why (from the last converged point).
                let failed = |last: Anchor| {
                    let target_postures = postures_at(&p, &last.u);
                    emit(failed_point(
                        branch,
                        i,
                        named(&target),
                        classify(&last, &target_postures, &msg),
                        &last,
                    ));
                    Err(Box::new(last))
                };
                if !flip_signalled(&last.multipliers) {
                    return failed(last);
                }
                // Period two: a multiplier approached −1 along the branch.
                let w = walker(&p);
                let s = sim_settings(&p.solver);
                let two = TwoStep {
                    walker: &w,
                    settings: &s,
                };
                let fp = limit_cycle::solve(&two, last.u, &p.solver);
                if fp.status == Status::Converged {
                    let u = [fp.u[0], fp.u[1], fp.u[2]];
                    let period_one = FlatFootMap {
                        walker: &w,
                        settings: &s,
                    }
                    .apply(u)
                    .map(|v| (0..3).all(|k| (v[k] - u[k]).abs() < 1e-6))
                    .unwrap_or(false);
                    if !period_one {
                        let (multipliers, rho) = limit_cycle::floquet(&fp);
                        let sol = Solved {
                            u,
                            rho,
                            multipliers,
                            iterations: fp.iterations,
                        };
                        emit(record(
                            &p,
                            branch,
                            i,
                            named(&target),
                            &sol,
                            2,
                            fp.iterations,
                        ));
                        return Err(Box::new(last));
                    }
                }
                failed(last)
            }
        }
    };
    // Up from the start (including it), then down.
    let mut anchor = seed.clone();
    let mut start_anchor = None;
    for i in start..cvals.len() {
        match solve_point(&anchor, i) {
            Ok(a) => {
                if i == start {
                    start_anchor = Some(a.clone());
                }
                anchor = a;
            }
            Err(last) => anchor = *last,
        }
    }
    let mut anchor = start_anchor.unwrap_or(seed);
    for i in (0..start).rev() {
        match solve_point(&anchor, i) {
            Ok(a) => anchor = a,
            Err(last) => anchor = *last,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A converged point with the given multipliers `[re, im]`.
    fn anchor(multipliers: Vec<[f64; 2]>) -> Anchor {
        Anchor {
            params: vec![0.2],
            u: [0.19, -0.22, -0.71],
            secant: None,
            rho: 0.5,
            multipliers,
            postures: vec!["SSP:L1F".into()],
        }
    }

    /// A converged point with multipliers far from ±1 (neither fold nor flip).
    fn ordinary() -> Anchor {
        anchor(vec![[0.5, 0.0], [0.1, 0.0]])
    }

    /// The period-two search and the failure's name use one flip test: a real multiplier at
    /// −0.75 (which starts the period-two search) is named a flip, and a complex pair or a
    /// multiplier above the threshold is not.
    #[test]
    fn a_flip_is_named_where_the_period_two_search_starts() {
        let same = |a: &Anchor| Ok(a.postures.clone());
        let flip = anchor(vec![[-0.75, 0.0], [0.2, 0.0]]);
        assert!(flip_signalled(&flip.multipliers));
        assert!(classify(&flip, &same(&flip), "x").starts_with("flip"));
        for m in [vec![[-0.65, 0.0]], vec![[-0.75, 0.3], [-0.75, -0.3]]] {
            let other = anchor(m);
            assert!(!flip_signalled(&other.multipliers));
            assert!(classify(&other, &same(&other), "x").starts_with("no limit cycle"));
        }
        let fold = anchor(vec![[0.9, 0.0]]);
        assert!(classify(&fold, &same(&fold), "x").starts_with("fold"));
    }

    #[test]
    fn a_failing_step_at_the_target_is_reported_with_its_cause() {
        let fall = Failure::Fall {
            t: 0.25,
            leg: 2,
            posture: "SSP:L1F".into(),
        };
        let why = classify(&ordinary(), &Err(fall), "max_iterations");
        assert!(why.contains("fall at t = 0.2500 s (leg 2"), "{why}");
        assert!(why.ends_with("Newton: max_iterations"), "{why}");
        let changed = classify(&ordinary(), &Ok(vec!["SSP:L1TD".into()]), "m");
        assert!(changed.starts_with("posture sequence changed from SSP:L1F to SSP:L1TD"));
    }

    #[test]
    fn variants_are_validated_like_files() {
        let crate::problem::Problem::FlatFoot(base) = crate::problem::Problem::load(None).unwrap()
        else {
            unreachable!("the embedded reference gait is a flat-foot problem")
        };
        let names = ["actuation.k_ft".to_string()];
        let err = problem_at(&base.spec, &names, &[0.0]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "actuation.k_ft = 0 gives an invalid problem: actuation.k_ft must be > 0, got 0"
        );
        let ok = problem_at(&base.spec, &names, &[0.3]).unwrap();
        assert_eq!(ok.actuation.k_ft, 0.3);
        let typo = problem_at(&base.spec, &["actuation.kft".to_string()], &[0.3]).unwrap_err();
        assert_eq!(typo, VariantError::UnknownParameter("actuation.kft".into()));
    }
}
