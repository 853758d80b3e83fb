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

use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::Failure;
use crate::studies::family::FamilyError;
use crate::studies::sensitivity::{seeded, SensitivityError};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{problem_at, PointResult, VariantError};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use stride_solvers::continuation::{
    continue_branch, Evaluation, ParametrisedMap, Settings, Status,
};
use stride_solvers::Real;

/// A boundary condition `R(w, y)` (see the module documentation).
pub trait Condition: Sync {
    /// `R`, `∂R/∂w` (4 × 4) and `∂R/∂y` at `w = (u, x)`, `y`, as `value`, `jac_u`,
    /// `jac_lambda`.
    fn residual(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, CurveError>;
}

/// Why a boundary curve could not be started or a point of it evaluated.
#[derive(Clone, Debug, thiserror::Error)]
pub enum CurveError {
    /// The parameters give an invalid problem.
    #[error(transparent)]
    Variant(#[from] VariantError),
    /// A parameter has no exact derivative.
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    /// The step could not be simulated.
    #[error(transparent)]
    Step(#[from] Failure),
    /// The one-parameter family through the sweep's fold point.
    #[error(transparent)]
    Family(#[from] FamilyError),
    /// The fold seen between two sweep points was not found again by the family's trace.
    #[error("the fold at {parameter} = {at} was not found again")]
    FoldLost {
        /// The continuation parameter `x`.
        parameter: String,
        /// Its value at the sweep's fold point.
        at: f64,
    },
    /// The step has no single support on a flat stance foot, so no heel force.
    #[error("the step has no single support on a flat stance foot")]
    NoFlatStance,
    /// No heel-off onset could be located between any pair of sweep points.
    #[error(
        "no heel-off onset located ({})",
        heel_off::describe(parameter, failures)
    )]
    NoOnset {
        /// The second parameter `y`.
        parameter: String,
        /// Why each pair failed, by its `y`.
        failures: Vec<(f64, heel_off::OnsetError)>,
    },
}

/// The map `F(w, y) = w − R(w, y)` whose fixed points are a condition's zeros.
pub struct Zeros<'c, C: ?Sized>(pub &'c C);

impl<C: Condition + ?Sized> ParametrisedMap for Zeros<'_, C> {
    type Error = CurveError;
    fn evaluate(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, CurveError> {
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

/// A problem's walkers in the plane of two of its actuation parameters `(x, y)`, simulated
/// with `settings`.
pub(crate) struct Plane<'a> {
    problem: &'a FlatFootSpec,
    names: [String; 2],
    settings: SimSettings,
}

impl<'a> Plane<'a> {
    /// The plane of `x` and `y` (differentiable actuation parameters, else an error).
    pub(crate) fn new(
        problem: &'a FlatFootSpec,
        x: &str,
        y: &str,
        settings: SimSettings,
    ) -> Result<Self, SensitivityError> {
        let names = [x.to_string(), y.to_string()];
        seeded::<f64>(&problem.actuation.actuation(), &names, |_, v| v)?;
        Ok(Self {
            problem,
            names,
            settings,
        })
    }

    /// The walker at `(x, y)`, its actuation seeded by `seed(k, value)` for parameter `k`
    /// (0: `x`, 1: `y`).
    pub(crate) fn walker<S: Real>(
        &self,
        (x, y): (f64, f64),
        seed: impl Fn(usize, f64) -> S,
    ) -> Result<Walker<S>, CurveError> {
        let p = problem_at(self.problem, &self.names, &[x, y])?;
        let actuation = seeded(&p.actuation.actuation(), &self.names, seed)?;
        Ok(Walker {
            geometry: p.geometry.clone(),
            actuation,
            fall_angle: p.fall_angle_deg.to_radians(),
        })
    }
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
    pub stops: [Status; 2],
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
        stops: [down.status, up.status],
    }
}

/// The `kind` curve of a two-axis sweep (`names` = [y, x], x the continuation axis) of `base`,
/// seeded at the boundary point nearest the middle of the grid's `y` range and traced over
/// that range. `None` when the sweep shows no such boundary.
pub fn from_sweep(
    kind: CurveKind,
    base: &FlatFootSpec,
    names: &[String],
    points: &[PointResult],
) -> Option<Result<Curve, CurveError>> {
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
        "# generated by `{command}`; two-parameter continuation, stopped: {} (down), {} (up)\n{},{},theta1,theta2,dtheta1\n",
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

/// The curve's `x` values at `y`, one for every segment of the curve that spans `y` (several
/// where the curve turns back in `y`): cubic Lagrange interpolation through the segment's ends
/// and two neighbours, as far as `y` stays monotone along them (down to linear on a lone
/// segment).
pub fn x_at(curve: &Curve, y: f64) -> Vec<f64> {
    let p = &curve.points;
    let monotone = |a: usize, b: usize| {
        let sign = (p[a + 1].y - p[a].y).signum();
        (a..b).all(|k| (p[k + 1].y - p[k].y).signum() == sign && p[k + 1].y != p[k].y)
    };
    (0..p.len().saturating_sub(1))
        .filter(|&i| (p[i].y - y) * (p[i + 1].y - y) <= 0.0 && p[i].y != p[i + 1].y)
        .map(|i| {
            // The most central window of four (else three, else two) points around the
            // segment along which `y` is monotone.
            let (lo, hi) = [(1, 2), (0, 3), (2, 1), (1, 1), (0, 2), (0, 1)]
                .into_iter()
                .filter(|&(before, after)| before <= i && i + after < p.len())
                .map(|(before, after)| (i - before, i + after))
                .find(|&(lo, hi)| monotone(lo, hi))
                .unwrap_or((i, i + 1));
            let nodes = &p[lo..=hi];
            nodes
                .iter()
                .enumerate()
                .map(|(j, pj)| {
                    let weight: f64 = nodes
                        .iter()
                        .enumerate()
                        .filter(|&(k, _)| k != j)
                        .map(|(_, pk)| (y - pk.y) / (pj.y - pk.y))
                        .product();
                    weight * pj.x
                })
                .sum()
        })
        .collect()
}

/// How a grid boundary compares with a traced curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Agreement {
    /// Within the tolerance of the curve.
    OnTheCurve,
    /// Farther than the tolerance: not on the traced curve. (Whether it lies on another
    /// component of the boundary is not known: no curve was traced from it.)
    NotOnTheCurve,
    /// The curve does not reach this `y`.
    NotReached,
}

/// The grid's boundaries of the curve's kind (`grid`: from [`crate::studies::boundaries`])
/// against the curve, as a Markdown table: a fold located along a branch should lie on the
/// fold curve to `tolerance` (the continuation's accuracy plus the curve's interpolation), a
/// heel-off onset between grid points within half a grid step.
pub fn comparison(
    kind: CurveKind,
    curve: &Curve,
    grid: &[crate::studies::boundaries::BoundaryPoint],
    names: &[String],
    tolerance: f64,
    command: &str,
) -> (String, Vec<Agreement>) {
    use crate::studies::boundaries::BoundaryKind;
    let want = match kind {
        CurveKind::Fold => BoundaryKind::Fold,
        CurveKind::HeelOffOnset => BoundaryKind::HeelOffOnset,
    };
    let (_, name) = kind.name();
    let mut s = format!(
        "# The {name} against the grid's boundaries\n\nGenerated by `{command}`. The curve was traced by two-parameter continuation from one boundary point; every {} the grid's branches show is compared with the curve's {} at the same {} (cubic interpolation between curve points), tolerance {tolerance:.1e}.\n\n| {} | grid {} | curve {} | difference | verdict |\n|---|---|---|---|---|\n",
        want.label(),
        names[1],
        names[0],
        names[0],
        names[1],
        names[1]
    );
    let mut verdicts = Vec::new();
    for b in grid.iter().filter(|b| b.kind == want) {
        let nearest = x_at(curve, b.y)
            .into_iter()
            .min_by(|p, q| (p - b.x).abs().total_cmp(&(q - b.x).abs()));
        let (verdict, cells) = match nearest {
            None => (
                Agreement::NotReached,
                "— | — | not reached by the curve".to_string(),
            ),
            Some(x) if (x - b.x).abs() <= tolerance => (
                Agreement::OnTheCurve,
                format!("{x:.5} | {:+.1e} | on the curve", x - b.x),
            ),
            Some(x) => (
                Agreement::NotOnTheCurve,
                format!("{x:.5} | {:+.1e} | **not on the traced curve**", x - b.x),
            ),
        };
        let _ = std::fmt::Write::write_fmt(
            &mut s,
            format_args!("| {} | {:.5} | {cells} |\n", b.y, b.x),
        );
        verdicts.push(verdict);
    }
    (s, verdicts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::boundaries::{BoundaryKind, BoundaryPoint};

    #[test]
    fn grid_boundaries_are_placed_against_the_interpolated_curve() {
        // A curve x = 0.1 + 0.01 y turning back at y = 2 (a second x at y = 1.5).
        let pts = [(0.0, 0.10), (1.0, 0.11), (2.0, 0.12), (1.0, 0.15)];
        let curve = Curve {
            points: pts
                .iter()
                .map(|&(y, x)| CurvePoint { y, x, u: [0.0; 3] })
                .collect(),
            stops: [Status::LambdaRange, Status::LambdaRange],
        };
        let xs = x_at(&curve, 1.5);
        assert_eq!(xs.len(), 2);
        assert!((xs[0] - 0.115).abs() < 1e-12 && (xs[1] - 0.135).abs() < 1e-12);
        // Cubic interpolation is exact on a cubic (linear would be off by 0.375).
        let cubic = Curve {
            points: (0..5)
                .map(|k| CurvePoint {
                    y: f64::from(k),
                    x: f64::from(k).powi(3),
                    u: [0.0; 3],
                })
                .collect(),
            stops: [Status::LambdaRange, Status::LambdaRange],
        };
        assert!((x_at(&cubic, 2.5)[0] - 15.625).abs() < 1e-12);
        assert!((x_at(&cubic, 0.5)[0] - 0.125).abs() < 1e-12);
        let b = |y, x| BoundaryPoint {
            kind: BoundaryKind::Fold,
            x,
            y,
        };
        let grid = [b(0.5, 0.1051), b(1.5, 0.135), b(1.5, 0.2), b(3.0, 0.1)];
        let names = ["a.y".to_string(), "a.x".to_string()];
        let (table, v) = comparison(CurveKind::Fold, &curve, &grid, &names, 1e-3, "cmd");
        use Agreement::*;
        assert_eq!(v, [OnTheCurve, OnTheCurve, NotOnTheCurve, NotReached]);
        assert!(
            table.contains("| 1.5 | 0.20000 | 0.13500 | -6.5e-2 | **not on the traced curve** |")
        );
        // Only boundaries of the curve's kind are compared.
        let (_, v) = comparison(CurveKind::HeelOffOnset, &curve, &grid, &names, 1e-3, "cmd");
        assert!(v.is_empty());
    }
}
