//! The fold curve: cycles with a Floquet multiplier at +1, `g = det(I − ∂f/∂u)`.
//!
//! `∂R/∂(w, y)` needs the second derivatives of the step map: one step on hyper-dual numbers
//! whose first part carries the three state directions (giving `H = ∂f/∂u`) and whose second
//! part the states and both parameters (giving `∂f/∂(u, x, y)` and `∂H/∂(u, x, y)`), with
//! Jacobi's formula `d det A = tr(adj(A) dA)`.

use super::{Condition, CurveError, Plane, Start};
use crate::hybrid::step_map;
use crate::studies::family::{trace, Family, Settlement};
use crate::studies::limit_cycle::sim_settings;
use crate::studies::sensitivity::SensitivityError;
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{problem_at, PointResult};
use nalgebra::{Const, DMatrix, DVector, Matrix3, RowSVector, Vector3};
use num_dual::{Derivative, HyperDualSVec64};
use stride_solvers::continuation::{BifurcationKind, Evaluation, Settings};

/// State directions × (states, x, y).
type Hd = HyperDualSVec64<3, 5>;

/// The fold condition of a problem's cycles in the parameters `x` (the family's) and `y`.
pub struct FoldCondition<'a>(Plane<'a>);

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
    pub fn new(problem: &'a FlatFootSpec, x: &str, y: &str) -> Result<Self, SensitivityError> {
        Plane::new(problem, x, y, sim_settings(&problem.solver)).map(Self)
    }
}

impl Condition for FoldCondition<'_> {
    fn residual(&self, w: &DVector<f64>, y: f64) -> Result<Evaluation, CurveError> {
        let walker = self
            .0
            .walker((w[3], y), |k, v| Hd::from_re(v).derivative2(3 + k))?;
        let us: [Hd; 3] = std::array::from_fn(|i| {
            Hd::new(
                w[i],
                Derivative::some(Vector3::ith(i, 1.0)),
                Derivative::some(RowSVector::<f64, 5>::from_fn(|_, j| f64::from(j == i))),
                Derivative::none(),
            )
        });
        let st = step_map::step(&walker, &us, &self.0.settings, None)?;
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
        let mut jac_u = DMatrix::zeros(4, 4);
        let mut jac_lambda = DVector::zeros(4);
        for r in 0..3 {
            value[r] = st.u_next[r].re - w[r];
            for j in 0..4 {
                jac_u[(r, j)] = df[r][j] - f64::from(r == j);
            }
            jac_lambda[r] = df[r][4];
        }
        value[3] = a.determinant();
        for j in 0..4 {
            jac_u[(3, j)] = ddet[j];
        }
        jac_lambda[3] = ddet[4];
        Ok(Evaluation {
            value,
            jac_u,
            jac_lambda,
        })
    }
}

/// Where a sweep shows a fold: the settled fold at `y` closest to `middle`, reached from the
/// converged neighbour at `from` (the fold at `at`).
struct FoldSeed {
    y: f64,
    from: f64,
    at: f64,
    u: [f64; 3],
}

/// The settled fold nearest `middle` in `y` and its converged neighbour.
fn seed(points: &[PointResult], middle: f64) -> Option<FoldSeed> {
    let y_of = |p: &PointResult| p.parameters[0].1;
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
    Some(FoldSeed {
        y,
        from,
        at,
        u: neighbour.fixed_point,
    })
}

/// The first point of the fold curve of a sweep: its settled fold nearest `middle` in `y`,
/// located again by one-parameter continuation from its converged neighbour.
pub(crate) fn start<'a>(
    base: &'a FlatFootSpec,
    [x_name, y_name]: &[String; 2],
    points: &[PointResult],
    middle: f64,
) -> Option<Result<Start<'a>, CurveError>> {
    let FoldSeed { y, from, at, u } = seed(points, middle)?;
    Some((|| {
        let p = problem_at(base, &[y_name.clone(), x_name.clone()], &[y, from])?;
        let family = Family::new(&p, x_name)?;
        let settings = Settings {
            initial_step: 0.25 * (at - from).abs(),
            max_step: 0.2 * (at - from).abs(),
            min_step: 1e-6 * (at - from).abs(),
            tolerance: 1e-9,
            stop_at_fold: true,
            ..Settings::default()
        };
        let tr = trace(&family, u, from, at > from, &settings);
        let fold = tr
            .bifurcations
            .iter()
            .find(|b| b.kind == BifurcationKind::Fold)
            .ok_or_else(|| CurveError::FoldLost {
                parameter: x_name.clone(),
                at,
            })?;
        Ok(Start {
            condition: Box::new(FoldCondition::new(base, x_name, y_name)?),
            u: [fold.u[0], fold.u[1], fold.u[2]],
            x: fold.lambda,
            y,
        })
    })())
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
