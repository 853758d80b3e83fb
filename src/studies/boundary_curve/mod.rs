//! Boundaries in the plane of two actuation parameters `(x, y)` traced as curves by
//! two-parameter pseudo-arclength continuation: the fold curve of the cycles ([`fold`]) and
//! the onset of single-support heel-off ([`heel_off`]).
//!
//! A boundary point is a zero of `R(w, y) = (f(u, x, y) − u, g(u, x, y))` with `w = (u, x)`:
//! a cycle of the step map `f` where the boundary's scalar condition `g` vanishes. Along `y`
//! these zeros form a curve, continued as the fixed points of `F(w, y) = w − R(w, y)` with
//! [`stride_solvers::continuation`]. Only the zero set of `F − w` matters: the multipliers of
//! this auxiliary map, and the flip and Neimark–Sacker events reported for it, mean nothing
//! and are ignored; a fold of `F` in `y` is a turning point of the curve in `y`.

pub mod fold;
pub mod heel_off;

use crate::hybrid::simulate::Walker;
use crate::problem::FlatFootProblem;
use crate::studies::sensitivity::seeded;
use crate::studies::sweep::{problem_at, PointResult};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use stride_solvers::continuation::{continue_branch, Evaluation, ParametrisedMap, Settings, Stop};
use stride_solvers::Real;

/// A boundary condition `R(w, y)` (see the module documentation).
pub trait Condition: Sync {
    /// `R`, `∂R/∂w` (4 × 4) and `∂R/∂y` at `w = (u, x)`, `y`, as `value`, `jac_u`,
    /// `jac_lambda`.
    fn residual(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, String>;
}

/// The map `F(w, y) = w − R(w, y)` whose fixed points are a condition's zeros.
pub struct Zeros<'c, C: ?Sized>(pub &'c C);

impl<C: Condition + ?Sized> ParametrisedMap for Zeros<'_, C> {
    fn evaluate(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, String> {
        let r = self.0.residual(w, y)?;
        Ok(Evaluation {
            value: w - r.value,
            jac_u: DMatrix::identity(w.len(), w.len()) - r.jac_u,
            jac_lambda: -r.jac_lambda,
        })
    }
}

/// The boundaries that can be traced as curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveKind {
    /// The fold curve: a Floquet multiplier at +1 (`g = det(I − ∂f/∂u)`).
    Fold,
    /// The onset of single-support heel-off (`g` = least stance-heel force in `SSP:L1F:L2S`).
    HeelOffOnset,
}

impl CurveKind {
    /// File stem and name.
    pub fn name(self) -> (&'static str, &'static str) {
        match self {
            CurveKind::Fold => ("fold_curve", "fold curve"),
            CurveKind::HeelOffOnset => ("heel_off_curve", "heel-off onset curve"),
        }
    }
}

/// The walker of `problem` at `(x, y)` (the parameters `names`), its actuation seeded by
/// `seed(k, value)` for parameter `k` (0: `x`, 1: `y`).
pub(crate) fn walker_at<S: Real>(
    problem: &FlatFootProblem,
    names: &[String; 2],
    (x, y): (f64, f64),
    seed: impl Fn(usize, f64) -> S,
) -> Result<Walker<S>, String> {
    let p = problem_at(problem, names, &[x, y]).map_err(|e| e.to_string())?;
    let actuation = seeded(&p.actuation.actuation(), names, seed).map_err(|e| e.to_string())?;
    Ok(Walker {
        geometry: p.geometry.clone(),
        actuation,
        fall_angle: p.fall_angle_deg.to_radians(),
    })
}

/// A point of a boundary curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// The second parameter `y`.
    pub y: f64,
    /// The first parameter `x` (the sweep's continuation axis).
    pub x: f64,
    /// The cycle there `(θ1, θ2, θ̇1)`.
    pub u: [f64; 3],
}

/// A traced boundary curve.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Points by increasing `y`.
    pub points: Vec<CurvePoint>,
    /// Why the continuation stopped towards decreasing and increasing `y`.
    pub stops: [Stop; 2],
}

/// The curve of `condition`'s zeros through `(u, x)` at `y0`, continued in `y` over
/// `[y_min, y_max]` both ways (in parallel).
pub fn trace_curve<C: Condition + ?Sized>(
    condition: &C,
    u: [f64; 3],
    x: f64,
    y0: f64,
    (y_min, y_max): (f64, f64),
) -> Curve {
    let map = Zeros(condition);
    let w0 = DVector::from_row_slice(&[u[0], u[1], u[2], x]);
    let span = y_max - y_min;
    let settings = Settings {
        initial_step: 0.05 * span,
        max_step: 0.1 * span,
        min_step: 1e-4 * span,
        max_points: 100,
        tolerance: 1e-9,
        lambda_min: y_min,
        lambda_max: y_max,
        ..Settings::default()
    };
    let (down, up) = rayon::join(
        || continue_branch(&map, &w0, y0, false, &settings),
        || continue_branch(&map, &w0, y0, true, &settings),
    );
    // Both directions start at the corrected seed: keep it once.
    let skip = usize::from(!down.points.is_empty());
    let mut points: Vec<CurvePoint> = down
        .points
        .iter()
        .chain(up.points.iter().skip(skip))
        .map(|p| CurvePoint {
            y: p.lambda,
            x: p.u[3],
            u: [p.u[0], p.u[1], p.u[2]],
        })
        .collect();
    points.sort_by(|a, b| a.y.total_cmp(&b.y));
    Curve {
        points,
        stops: [down.stop, up.stop],
    }
}

/// The `kind` curve of a two-axis sweep (`names` = [y, x], x the continuation axis) of `base`,
/// seeded at the boundary point nearest the middle of the grid's `y` range and traced over
/// that range. `None` when the sweep shows no such boundary.
pub fn from_sweep(
    kind: CurveKind,
    base: &FlatFootProblem,
    names: &[String],
    points: &[PointResult],
) -> Option<Result<Curve, String>> {
    let [y_name, x_name] = names else {
        return None;
    };
    let (y_min, y_max) = points
        .iter()
        .map(|p| p.parameters[0].1)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let middle = 0.5 * (y_min + y_max);
    let xy = [x_name.clone(), y_name.clone()];
    let start = match kind {
        CurveKind::Fold => fold::start(base, &xy, points, middle)?,
        CurveKind::HeelOffOnset => heel_off::start(base, &xy, points, middle)?,
    };
    Some(start.map(|s| trace_curve(s.condition.as_ref(), s.u, s.x, s.y, (y_min, y_max))))
}

/// A first point of a curve, located from a sweep.
pub(crate) struct Start<'a> {
    condition: Box<dyn Condition + 'a>,
    u: [f64; 3],
    x: f64,
    y: f64,
}

/// The curve as CSV (columns `y`, `x`, the cycle), stamped with `command` and the stops.
pub fn csv(curve: &Curve, names: &[String], command: &str) -> String {
    let stops = &curve.stops;
    let mut s = format!(
        "# generated by `{command}`; two-parameter continuation, stopped: {:?} (down), {:?} (up)\n{},{},theta1,theta2,dtheta1\n",
        stops[0], stops[1], names[0], names[1]
    );
    for p in &curve.points {
        s += &format!(
            "{},{:.10},{:.10},{:.10},{:.10}\n",
            p.y, p.x, p.u[0], p.u[1], p.u[2]
        );
    }
    s
}
