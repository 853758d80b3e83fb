//! The fold curve of flat-foot limit cycles in a plane of two actuation parameters, traced by
//! two-parameter pseudo-arclength continuation.
//!
//! A fold (saddle-node of the step map) of the family in `x` at fixed `y` is a zero of
//! `R(w, y) = (f(u, x, y) − u, det(I − ∂f/∂u))` with `w = (u, x)`: a cycle with a Floquet
//! multiplier at +1. Along `y` these zeros form a curve, continued here as the fixed points of
//! `F(w, y) = w − R(w, y)` with [`stride_solvers::continuation`] (only the zero set of `F − w`
//! matters: the multipliers of this auxiliary map, and the flip and Neimark–Sacker events the
//! continuation reports for it, mean nothing and are ignored; a fold of `F` in `y` is a cusp
//! of the curve). `∂R/∂(w, y)` needs the second derivatives of the step map: one step on
//! hyper-dual numbers whose first part carries the three state directions (giving `H = ∂f/∂u`)
//! and whose second part the states and both parameters (giving `∂f/∂(u, x, y)` and
//! `∂H/∂(u, x, y)`), with Jacobi's formula `d det A = tr(adj(A) dA)`.

use crate::hybrid::simulate::{SimSettings, Walker};
use crate::hybrid::step_map;
use crate::problem::FlatFootProblem;
use crate::studies::family::{trace, Family, Settlement};
use crate::studies::limit_cycle::sim_settings;
use crate::studies::sensitivity::seeded;
use crate::studies::sweep::{problem_at, PointResult};
use nalgebra::{Const, DMatrix, DVector, Matrix3, RowSVector, Vector3};
use num_dual::{Derivative, HyperDualSVec64};
use stride_solvers::continuation::{
    continue_branch, BifurcationKind, Evaluation, ParametrisedMap, Settings, Stop,
};

/// State directions × (states, x, y).
type Hd = HyperDualSVec64<3, 5>;

/// The fold condition of a problem's cycles in the parameters `x` (the family's) and `y`.
pub struct FoldCondition<'a> {
    problem: &'a FlatFootProblem,
    names: [String; 2],
    settings: SimSettings,
}

/// Adjugate of a 3 × 3 matrix (transposed cofactors; defined also where `a` is singular).
fn adjugate(a: &Matrix3<f64>) -> Matrix3<f64> {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        a[(r0, c0)] * a[(r1, c1)] - a[(r0, c1)] * a[(r1, c0)]
    };
    Matrix3::from_fn(|i, j| c(j, i))
}

impl<'a> FoldCondition<'a> {
    /// The condition for `problem` with free parameters `x` (continued family) and `y`.
    pub fn new(problem: &'a FlatFootProblem, x: &str, y: &str) -> Result<Self, String> {
        let names = [x.to_string(), y.to_string()];
        seeded::<f64>(&problem.actuation.actuation(), &names, |_, v| v)
            .map_err(|e| e.to_string())?;
        Ok(Self {
            problem,
            names,
            settings: sim_settings(&problem.solver),
        })
    }

    /// `R`, `∂R/∂w` (4 × 4) and `∂R/∂y` at `w = (u, x)`, `y` (as `value`, `jac_u`, `jac_lambda`).
    fn residual(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, String> {
        let p = problem_at(self.problem, &self.names, &[w[3], y]).map_err(|e| e.to_string())?;
        let act = seeded(&p.actuation.actuation(), &self.names, |k, v| {
            Hd::from_re(v).derivative2(3 + k)
        })
        .map_err(|e| e.to_string())?;
        let walker = Walker {
            geometry: p.geometry.clone(),
            actuation: act,
            fall_angle: p.fall_angle_deg.to_radians(),
        };
        let us: [Hd; 3] = std::array::from_fn(|i| {
            Hd::new(
                w[i],
                Derivative::some(Vector3::ith(i, 1.0)),
                Derivative::some(RowSVector::<f64, 5>::from_fn(|_, j| f64::from(j == i))),
                Derivative::none(),
            )
        });
        let st = step_map::step(&walker, &us, &self.settings, None).map_err(|e| e.to_string())?;
        // H, ∂f/∂(u, x, y) and ∂H/∂(u, x, y)_j.
        let mut h = Matrix3::zeros();
        let mut df = [[0.0; 5]; 3];
        let mut dh = [Matrix3::<f64>::zeros(); 5];
        for (r, v) in st.u_next.iter().enumerate() {
            let e1 = v.eps1.unwrap_generic(Const::<3>, Const::<1>);
            let e2 = v.eps2.unwrap_generic(Const::<1>, Const::<5>);
            let e12 = v.eps1eps2.unwrap_generic(Const::<3>, Const::<5>);
            for c in 0..3 {
                h[(r, c)] = e1[c];
                for (j, d) in dh.iter_mut().enumerate() {
                    d[(r, c)] = e12[(c, j)];
                }
            }
            for (j, d) in df[r].iter_mut().enumerate() {
                *d = e2[j];
            }
        }
        let a = Matrix3::identity() - h;
        let adj = adjugate(&a);
        // d det(I − H)/dz_j = tr(adj(A) · (−∂H/∂z_j)).
        let ddet: Vec<f64> = dh.iter().map(|d| -(adj * d).trace()).collect();
        let mut value = DVector::zeros(4);
        let mut jac = DMatrix::zeros(4, 4);
        let mut jac_y = DVector::zeros(4);
        for r in 0..3 {
            value[r] = st.u_next[r].re - w[r];
            for j in 0..4 {
                jac[(r, j)] = df[r][j] - f64::from(r == j);
            }
            jac_y[r] = df[r][4];
        }
        value[3] = a.determinant();
        for j in 0..4 {
            jac[(3, j)] = ddet[j];
        }
        jac_y[3] = ddet[4];
        Ok(Evaluation {
            value,
            jac_u: jac,
            jac_lambda: jac_y,
        })
    }
}

impl ParametrisedMap for FoldCondition<'_> {
    /// `F(w, y) = w − R(w, y)` (see the module documentation).
    fn evaluate(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, String> {
        let r = self.residual(w, y)?;
        Ok(Evaluation {
            value: w - r.value,
            jac_u: DMatrix::identity(4, 4) - r.jac_u,
            jac_lambda: -r.jac_lambda,
        })
    }
}

/// A point of the fold curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoldPoint {
    /// The second parameter `y`.
    pub y: f64,
    /// The family parameter `x` of the fold.
    pub x: f64,
    /// The cycle at the fold `(θ1, θ2, θ̇1)`.
    pub u: [f64; 3],
}

/// A traced fold curve.
#[derive(Clone, Debug)]
pub struct FoldCurve {
    /// Points by increasing `y`.
    pub points: Vec<FoldPoint>,
    /// Why the continuation stopped towards decreasing and increasing `y`.
    pub stops: [Stop; 2],
}

/// The fold curve through the fold `(u, x)` at `y0`, continued in `y` over `[y_min, y_max]`
/// both ways (in parallel).
pub fn fold_curve(
    condition: &FoldCondition<'_>,
    u: [f64; 3],
    x: f64,
    y0: f64,
    (y_min, y_max): (f64, f64),
) -> FoldCurve {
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
        || continue_branch(condition, &w0, y0, false, &settings),
        || continue_branch(condition, &w0, y0, true, &settings),
    );
    // Both directions start at the corrected seed: keep it once.
    let skip = usize::from(!down.points.is_empty());
    let mut points: Vec<FoldPoint> = down
        .points
        .iter()
        .chain(up.points.iter().skip(skip))
        .map(|p| FoldPoint {
            y: p.lambda,
            x: p.u[3],
            u: [p.u[0], p.u[1], p.u[2]],
        })
        .collect();
    points.sort_by(|a, b| a.y.total_cmp(&b.y));
    FoldCurve {
        points,
        stops: [down.stop, up.stop],
    }
}

/// The fold curve of a two-axis sweep (`names` = [y, x], x the continuation axis) of `base`,
/// seeded at the settled fold nearest the middle of the `y` range: the fold is located again
/// by one-parameter continuation from its converged neighbour, then continued in `y` over the
/// grid's range. `None` without a settled fold.
pub fn from_sweep(
    base: &FlatFootProblem,
    names: &[String],
    points: &[PointResult],
) -> Option<Result<FoldCurve, String>> {
    let [y_name, x_name] = names else {
        return None;
    };
    let y_of = |p: &PointResult| p.parameters[0].1;
    let (y_min, y_max) = points
        .iter()
        .map(y_of)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let middle = 0.5 * (y_min + y_max);
    let (y, from, at) = points
        .iter()
        .flat_map(|p| {
            p.settled.iter().filter_map(move |s| match s {
                Settlement::Fold { from, at } => Some((y_of(p), *from, *at)),
                _ => None,
            })
        })
        .min_by(|a, b| (a.0 - middle).abs().total_cmp(&(b.0 - middle).abs()))?;
    let neighbour = points
        .iter()
        .find(|p| p.converged && p.period == 1 && y_of(p) == y && p.parameters[1].1 == from)?;
    Some((|| {
        let p = problem_at(base, names, &[y, from]).map_err(|e| e.to_string())?;
        let family = Family::new(&p, x_name)?;
        let settings = Settings {
            initial_step: 0.25 * (at - from).abs(),
            max_step: 0.2 * (at - from).abs(),
            min_step: 1e-6 * (at - from).abs(),
            tolerance: 1e-9,
            stop_at_fold: true,
            ..Settings::default()
        };
        let tr = trace(&family, neighbour.fixed_point, from, at > from, &settings);
        let fold = tr
            .bifurcations
            .iter()
            .find(|b| b.kind == BifurcationKind::Fold)
            .ok_or_else(|| format!("the fold at {x_name} = {at} was not found again"))?;
        let condition = FoldCondition::new(&p, x_name, y_name)?;
        let u = [fold.u[0], fold.u[1], fold.u[2]];
        Ok(fold_curve(&condition, u, fold.lambda, y, (y_min, y_max)))
    })())
}

/// `fold_curve.csv` (columns `y`, `x`, the cycle).
pub fn csv(curve: &FoldCurve, names: &[String], command: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjugate_times_matrix_is_the_determinant() {
        let a = Matrix3::new(2.0, -1.0, 0.5, 0.3, 1.5, -2.0, 1.0, 0.2, 0.7);
        let p = adjugate(&a) * a;
        let d = a.determinant();
        assert!((p - Matrix3::identity() * d).abs().max() < 1e-12, "{p}");
        // Singular: adj(A) A = 0, and adj ≠ 0 for rank 2.
        let s = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.1, 0.0, 1.0, 1.0);
        let s = Matrix3::from_columns(&[
            s.column(0).into(),
            s.column(1).into(),
            s.column(0) + s.column(1),
        ]);
        assert!((adjugate(&s) * s).abs().max() < 1e-12);
        assert!(adjugate(&s).abs().max() > 1e-3);
    }
}
