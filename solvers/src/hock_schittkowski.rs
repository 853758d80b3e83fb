//! A subset of the Hock–Schittkowski test problems with their published optima, as [`Nlp`]s.
//!
//! Source: W. Hock and K. Schittkowski, *Test Examples for Nonlinear Programming Codes*,
//! Lecture Notes in Economics and Mathematical Systems 187, Springer (1981); the numbering,
//! starting points and optimal values are theirs. Each problem is written once, as its
//! objective and constraint functions generic over the scalar ([`Real`]); gradients and
//! Jacobians come from [`FlatDual`], the Lagrangian Hessian from one [`FlatDual2`] pass
//! ([`Problem`] turns a [`TestProblem`] into an [`Nlp`]). Dense patterns: the problems have at
//! most [`MAX_VARIABLES`] variables.
//!
//! Constraints are written `lo ≤ c(x) ≤ hi` as the [`Nlp`] trait wants (the book writes
//! `g(x) ≥ 0` and `h(x) = 0`).

use crate::nlp::Nlp;
use crate::{FlatDual, FlatDual2, Real};

/// Largest number of variables of a problem here.
pub const MAX_VARIABLES: usize = 4;
const PACKED: usize = MAX_VARIABLES * (MAX_VARIABLES + 1) / 2;
const INF: f64 = f64::INFINITY;

/// One test problem: data and its functions, generic over the scalar.
pub trait TestProblem: Sync {
    /// The book's name, e.g. `"HS71"`.
    fn name(&self) -> &'static str;
    /// Number of variables (at most [`MAX_VARIABLES`]).
    fn n(&self) -> usize;
    /// Variable bounds `(x_l, x_u)`.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// Constraint bounds `(lo, hi)`.
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// The book's starting point.
    fn start(&self) -> Vec<f64>;
    /// The published optimal value `f*` (where [`TestProblem::has_kkt_point`] is `false`, the
    /// minimum, attained where the constraint qualification fails).
    fn optimum(&self) -> f64;
    /// `true` if a KKT point exists at the optimum.
    fn has_kkt_point(&self) -> bool {
        true
    }
    /// Values of other local minima known in the literature (a solver may end there from the
    /// book's start and is then not wrong, only elsewhere).
    fn other_local_minima(&self) -> Vec<f64> {
        Vec::new()
    }
    /// `(f(x), c(x))`.
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>);
}

/// A [`TestProblem`] as an [`Nlp`] with exact derivatives by dual numbers.
pub struct Problem<P: TestProblem>(pub P);

impl<P: TestProblem> Problem<P> {
    fn m(&self) -> usize {
        self.0.constraint_bounds().0.len()
    }
}

impl<P: TestProblem> Nlp for Problem<P> {
    fn n(&self) -> usize {
        self.0.n()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.bounds()
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.constraint_bounds()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        self.0.functions(x).0
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        let xd = seeded_first(x);
        let f = self.0.functions(&xd).0;
        g.copy_from_slice(&f.eps[..x.len()]);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c.copy_from_slice(&self.0.functions(x).1);
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.n();
        (0..self.m())
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .collect()
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) {
        let n = x.len();
        let c = self.0.functions(&seeded_first(x)).1;
        for (i, ci) in c.iter().enumerate() {
            vals[i * n..(i + 1) * n].copy_from_slice(&ci.eps[..n]);
        }
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.n();
        (0..n).flat_map(|i| (0..=i).map(move |j| (i, j))).collect()
    }
    fn hessian_values(&self, x: &[f64], obj_factor: f64, weights: &[f64], vals: &mut [f64]) {
        let xd: Vec<FlatDual2<MAX_VARIABLES, PACKED>> = x
            .iter()
            .enumerate()
            .map(|(j, &v)| FlatDual2::variable(v, j))
            .collect();
        let (f, c) = self.0.functions(&xd);
        let lagrangian = c
            .iter()
            .zip(weights)
            .fold(f * obj_factor, |acc, (ci, &w)| acc + *ci * w);
        for (k, (i, j)) in self.hessian_structure().into_iter().enumerate() {
            vals[k] = lagrangian.hessian(i, j);
        }
    }
}

/// `x` seeded for first derivatives in every direction.
fn seeded_first(x: &[f64]) -> Vec<FlatDual<MAX_VARIABLES>> {
    x.iter()
        .enumerate()
        .map(|(j, &v)| FlatDual::variable(v, j))
        .collect()
}

/// `S::from(v)`.
fn k<S: Real>(v: f64) -> S {
    S::from(v)
}

/// HS1: Rosenbrock's function with a lower bound on `x₂`; `f* = 0` at `(1, 1)`.
pub struct Hs1;
impl TestProblem for Hs1 {
    fn name(&self) -> &'static str {
        "HS1"
    }
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF, -1.5], vec![INF; 2])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (Vec::new(), Vec::new())
    }
    fn start(&self) -> Vec<f64> {
        vec![-2.0, 1.0]
    }
    fn optimum(&self) -> f64 {
        0.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let a = x[1] - x[0] * x[0];
        let b = k::<S>(1.0) - x[0];
        (a * a * 100.0 + b * b, Vec::new())
    }
}

/// HS6: `(1 − x₁)²` on the curve `10(x₂ − x₁²) = 0`; `f* = 0` at `(1, 1)`.
pub struct Hs6;
impl TestProblem for Hs6 {
    fn name(&self) -> &'static str {
        "HS6"
    }
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 2], vec![INF; 2])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![0.0])
    }
    fn start(&self) -> Vec<f64> {
        vec![-1.2, 1.0]
    }
    fn optimum(&self) -> f64 {
        0.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let b = k::<S>(1.0) - x[0];
        (b * b, vec![(x[1] - x[0] * x[0]) * 10.0])
    }
}

/// HS13: `(x₁ − 2)² + x₂²` with `(1 − x₁)³ − x₂ ≥ 0`, `x ≥ 0`; the minimiser `(1, 0)` (`f = 1`)
/// is a cusp where the constraint qualification fails: no KKT point.
pub struct Hs13;
impl TestProblem for Hs13 {
    fn name(&self) -> &'static str {
        "HS13"
    }
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 2], vec![INF; 2])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![INF])
    }
    fn start(&self) -> Vec<f64> {
        vec![-2.0, -2.0]
    }
    fn optimum(&self) -> f64 {
        1.0
    }
    fn has_kkt_point(&self) -> bool {
        false
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let a = x[0] - 2.0;
        let b = k::<S>(1.0) - x[0];
        (a * a + x[1] * x[1], vec![b * b * b - x[1]])
    }
}

/// HS15: Rosenbrock's function with `x₁x₂ ≥ 1`, `x₁ + x₂² ≥ 0`, `x₁ ≤ 0.5`; `f* = 306.5` at
/// `(0.5, 2)`.
pub struct Hs15;
impl TestProblem for Hs15 {
    fn name(&self) -> &'static str {
        "HS15"
    }
    fn n(&self) -> usize {
        2
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 2], vec![0.5, INF])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![1.0, 0.0], vec![INF; 2])
    }
    fn start(&self) -> Vec<f64> {
        vec![-2.0, 1.0]
    }
    fn optimum(&self) -> f64 {
        306.5
    }
    /// The local minimum near `(−0.79212, −1.26243)` on `x₁x₂ = 1`.
    fn other_local_minima(&self) -> Vec<f64> {
        vec![360.379_767]
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let a = x[1] - x[0] * x[0];
        let b = k::<S>(1.0) - x[0];
        (a * a * 100.0 + b * b, vec![x[0] * x[1], x[0] + x[1] * x[1]])
    }
}

/// HS35 (Beale): a convex quadratic with `x₁ + x₂ + 2x₃ ≤ 3`, `x ≥ 0`; `f* = 1/9` at
/// `(4/3, 7/9, 4/9)`.
pub struct Hs35;
impl TestProblem for Hs35 {
    fn name(&self) -> &'static str {
        "HS35"
    }
    fn n(&self) -> usize {
        3
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![INF; 3])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![INF])
    }
    fn start(&self) -> Vec<f64> {
        vec![0.5; 3]
    }
    fn optimum(&self) -> f64 {
        1.0 / 9.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let (a, b, c) = (x[0], x[1], x[2]);
        let f = k::<S>(9.0) - a * 8.0 - b * 6.0 - c * 4.0
            + a * a * 2.0
            + b * b * 2.0
            + c * c
            + a * b * 2.0
            + a * c * 2.0;
        (f, vec![k::<S>(3.0) - a - b - c * 2.0])
    }
}

/// HS39: `−x₁` with `x₂ − x₁³ − x₃² = 0`, `x₁² − x₂ − x₄² = 0`; `f* = −1` at `(1, 1, 0, 0)`.
pub struct Hs39;
impl TestProblem for Hs39 {
    fn name(&self) -> &'static str {
        "HS39"
    }
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 4], vec![INF; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 2], vec![0.0; 2])
    }
    fn start(&self) -> Vec<f64> {
        vec![2.0; 4]
    }
    fn optimum(&self) -> f64 {
        -1.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        (
            -x[0],
            vec![
                x[1] - x[0] * x[0] * x[0] - x[2] * x[2],
                x[0] * x[0] - x[1] - x[3] * x[3],
            ],
        )
    }
}

/// HS40: `−x₁x₂x₃x₄` with three equalities; `f* = −0.25` at
/// `(2^(−1/3), 2^(−1/2), 2^(−11/12), 2^(−1/4))`.
pub struct Hs40;
impl TestProblem for Hs40 {
    fn name(&self) -> &'static str {
        "HS40"
    }
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 4], vec![INF; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![0.0; 3])
    }
    fn start(&self) -> Vec<f64> {
        vec![0.8; 4]
    }
    fn optimum(&self) -> f64 {
        -0.25
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        (
            -(x[0] * x[1] * x[2] * x[3]),
            vec![
                x[0] * x[0] * x[0] + x[1] * x[1] - 1.0,
                x[0] * x[0] * x[3] - x[2],
                x[3] * x[3] - x[1],
            ],
        )
    }
}

/// HS43 (Rosen–Suzuki): a convex quadratic with three convex quadratic inequalities;
/// `f* = −44` at `(0, 1, 2, −1)`.
pub struct Hs43;
impl TestProblem for Hs43 {
    fn name(&self) -> &'static str {
        "HS43"
    }
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 4], vec![INF; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![INF; 3])
    }
    fn start(&self) -> Vec<f64> {
        vec![0.0; 4]
    }
    fn optimum(&self) -> f64 {
        -44.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let sq: Vec<S> = x.iter().map(|v| *v * *v).collect();
        let f = sq[0] + sq[1] + sq[2] * 2.0 + sq[3] - x[0] * 5.0 - x[1] * 5.0 - x[2] * 21.0
            + x[3] * 7.0;
        let c1 = k::<S>(8.0) - sq[0] - sq[1] - sq[2] - sq[3] - x[0] + x[1] - x[2] + x[3];
        let c2 = k::<S>(10.0) - sq[0] - sq[1] * 2.0 - sq[2] - sq[3] * 2.0 + x[0] + x[3];
        let c3 = k::<S>(5.0) - sq[0] * 2.0 - sq[1] - sq[2] - x[0] * 2.0 + x[1] + x[3];
        (f, vec![c1, c2, c3])
    }
}

/// HS71: `x₁x₄(x₁ + x₂ + x₃) + x₃` with `x₁x₂x₃x₄ ≥ 25`, `Σx² = 40`, `1 ≤ x ≤ 5`;
/// `f* = 17.0140173` at `(1, 4.7429994, 3.8211503, 1.3794082)`.
pub struct Hs71;
impl TestProblem for Hs71 {
    fn name(&self) -> &'static str {
        "HS71"
    }
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![1.0; 4], vec![5.0; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![25.0, 40.0], vec![INF, 40.0])
    }
    fn start(&self) -> Vec<f64> {
        vec![1.0, 5.0, 5.0, 1.0]
    }
    fn optimum(&self) -> f64 {
        17.014_017_3
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
        let sum_sq = x.iter().fold(k::<S>(0.0), |a, v| a + *v * *v);
        (f, vec![x[0] * x[1] * x[2] * x[3], sum_sq])
    }
}

/// HS76: a convex quadratic with three linear inequalities and `x ≥ 0`; `f* = −4.681818181…`
/// (`−103/22`) at `(3/11, 23/11, 0, 6/11)`.
pub struct Hs76;
impl TestProblem for Hs76 {
    fn name(&self) -> &'static str {
        "HS76"
    }
    fn n(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 4], vec![INF; 4])
    }
    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; 3], vec![INF; 3])
    }
    fn start(&self) -> Vec<f64> {
        vec![0.5; 4]
    }
    fn optimum(&self) -> f64 {
        -103.0 / 22.0
    }
    fn functions<S: Real>(&self, x: &[S]) -> (S, Vec<S>) {
        let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
        let f = a * a + b * b * 0.5 + c * c + d * d * 0.5 - a * c + c * d - a - b * 3.0 + c - d;
        (
            f,
            vec![
                k::<S>(5.0) - a - b * 2.0 - c - d,
                k::<S>(4.0) - a * 3.0 - b - c * 2.0 + d,
                b + c * 4.0 - 1.5,
            ],
        )
    }
}

/// One problem of the subset with its data, ready for a solver.
pub struct Entry {
    /// The book's name.
    pub name: &'static str,
    /// The book's starting point.
    pub start: Vec<f64>,
    /// The published optimal value.
    pub optimum: f64,
    /// `false` where no KKT point exists (a solver must not report convergence there).
    pub has_kkt_point: bool,
    /// Other local minima known in the literature.
    pub other_local_minima: Vec<f64>,
    /// The problem.
    pub nlp: Box<dyn Nlp + Sync>,
}

fn entry<P: TestProblem + 'static>(p: P) -> Entry {
    Entry {
        name: p.name(),
        start: p.start(),
        optimum: p.optimum(),
        has_kkt_point: p.has_kkt_point(),
        other_local_minima: p.other_local_minima(),
        nlp: Box::new(Problem(p)),
    }
}

/// The subset: HS 1, 6, 13, 15, 35, 39, 40, 43, 71, 76.
pub fn subset() -> Vec<Entry> {
    vec![
        entry(Hs1),
        entry(Hs6),
        entry(Hs13),
        entry(Hs15),
        entry(Hs35),
        entry(Hs39),
        entry(Hs40),
        entry(Hs43),
        entry(Hs71),
        entry(Hs76),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::check_derivatives;
    use crate::sqp::{solve, Settings, Status};

    /// The dual-number derivatives agree with central differences at the starting points and
    /// at a shifted point.
    #[test]
    fn derivatives_agree_with_central_differences() {
        for e in subset() {
            for shift in [0.0, 0.37] {
                let x: Vec<f64> = e.start.iter().map(|v| v + shift).collect();
                let c = check_derivatives(e.nlp.as_ref(), &x, 1e-6);
                assert!(c.structure_error.is_none(), "{}: {:?}", e.name, c);
                let worst = c
                    .max_gradient_error
                    .max(c.max_jacobian_error)
                    .max(c.max_hessian_error);
                assert!(worst < 1e-5, "{} at +{shift}: {c:?}", e.name);
            }
        }
    }

    /// Our SQP reaches every published optimum where a KKT point exists (to 1e-6, relative
    /// where `f* ≠ 0`; on HS15 it may end in the known local minimum), and does not report
    /// convergence on HS13.
    #[test]
    fn the_sqp_reaches_the_published_optima() {
        let settings = Settings {
            max_iterations: 300,
            ..Settings::default()
        };
        for e in subset() {
            let sol = solve(e.nlp.as_ref(), &e.start, &settings);
            if !e.has_kkt_point {
                assert_ne!(sol.status, Status::Converged, "{}", e.name);
                continue;
            }
            assert_eq!(
                sol.status,
                Status::Converged,
                "{}: {:?}",
                e.name,
                sol.status
            );
            let near = |f: f64| (sol.objective - f).abs() / f.abs().max(1.0) < 1e-6;
            assert!(
                near(e.optimum) || e.other_local_minima.iter().any(|&f| near(f)),
                "{}: f = {} against {} (or {:?})",
                e.name,
                sol.objective,
                e.optimum,
                e.other_local_minima
            );
        }
    }
}
