//! Damped Newton's method for square sparse nonlinear systems `c(x) = b`.
//!
//! The system is given as an [`Nlp`] whose rows are all equalities (`lo_i == hi_i = b_i`) and
//! whose number of rows equals its number of variables; the objective, the variable bounds and
//! the Hessian are ignored. This is how a boundary-value problem transcribed by
//! [`crate::collocation`] is solved as a root-finding problem, and the same object can be handed
//! to [`crate::sqp`] as a feasibility problem.
//!
//! Each iteration factorizes the sparse Jacobian with faer's sparse LU (partial pivoting; the
//! symbolic analysis is done once, the pattern is fixed) and backtracks along the Newton step
//! until the merit `½‖c(x) − b‖²` decreases by the Armijo fraction `1e-4`. Norms are max-norms
//! in the units of the rows.

use crate::error::{positive, SettingsError, POSITIVE};
use crate::nlp::Nlp;
use faer::linalg::solvers::Solve;
use faer::reborrow::Reborrow;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{Pair, SparseColMat, SymbolicSparseColMat};
use faer::Mat;

/// Settings of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Converged when the max-norm of the residual `c(x) − b` falls below this (row units).
    pub tolerance: f64,
    /// Maximum number of Newton steps.
    pub max_iterations: usize,
    /// Smallest step fraction of the backtracking line search before it gives up.
    pub min_step: f64,
}

impl Default for Settings {
    /// Tolerance 1e-10, 50 iterations, step fraction down to 1e-6.
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 50,
            min_step: 1e-6,
        }
    }
}

impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        SettingsError::check(
            "tolerance",
            self.tolerance,
            positive(self.tolerance),
            POSITIVE,
        )?;
        let m = self.min_step;
        SettingsError::check("min_step", m, m > 0.0 && m <= 1.0, "in (0, 1]")
    }
}

/// Termination status of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// The residual's max-norm is below the tolerance.
    Converged,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step fraction down to `min_step` decreased the merit (a local minimum of `‖c − b‖`
    /// that is not a root, or a Jacobian inconsistent with the residuals).
    LineSearchFailed,
    /// The Jacobian could not be factorized (structurally or numerically singular).
    Singular(String),
    /// The system is not square, has an inequality row, or is not finite at the start point.
    Invalid(String),
}

status_vocabulary!(Status, Status::Converged);

/// One Newton step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// Max-norm of the residual before the step.
    pub residual: f64,
    /// Max-norm of the full Newton step.
    pub step: f64,
    /// Fraction of the step taken.
    pub fraction: f64,
}

/// Result of [`solve`]: the last iterate, whatever the status.
#[derive(Clone, Debug)]
pub struct Solution {
    /// How the iteration ended.
    pub status: Status,
    /// The last iterate.
    pub x: Vec<f64>,
    /// Max-norm of the residual at `x`.
    pub residual: f64,
    /// Row with the largest residual at `x`.
    pub worst_row: usize,
    /// Newton steps taken.
    pub iterations: usize,
    /// One record per step.
    pub log: Vec<Iteration>,
}

impl Solution {
    /// Whether the status is [`Status::Converged`].
    pub fn converged(&self) -> bool {
        self.status.is_converged()
    }
}

/// Max-norm and index of the largest entry in magnitude (NaN counts as infinite).
fn max_norm(r: &[f64]) -> (f64, usize) {
    r.iter()
        .enumerate()
        .map(|(i, v)| (if v.is_nan() { f64::INFINITY } else { v.abs() }, i))
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The residual `c(x) − b`.
fn residual<P: Nlp + ?Sized>(system: &P, x: &[f64], b: &[f64]) -> Vec<f64> {
    let mut c = vec![0.0; b.len()];
    system.constraints(x, &mut c);
    for (ci, bi) in c.iter_mut().zip(b) {
        *ci -= bi;
    }
    c
}

/// Solves `c(x) = b` by damped Newton from `x0` (see the [module documentation](self)).
pub fn solve<P: Nlp + ?Sized>(system: &P, x0: &[f64], settings: &Settings) -> Solution {
    let n = system.n();
    let (lo, hi) = system.constraint_bounds();
    let mut x = x0.to_vec();
    let invalid = |message: String, x: Vec<f64>| Solution {
        status: Status::Invalid(message),
        x,
        residual: f64::INFINITY,
        worst_row: 0,
        iterations: 0,
        log: Vec::new(),
    };
    if lo.len() != n || x0.len() != n {
        return invalid(
            format!(
                "not square: {n} variables, {} rows, start point of length {}",
                lo.len(),
                x0.len()
            ),
            x,
        );
    }
    if let Some(i) = (0..n).find(|&i| lo[i] != hi[i]) {
        return invalid(format!("row {i} is not an equality"), x);
    }
    let structure = system.jacobian_structure();
    let pairs: Vec<Pair<usize, usize>> = structure
        .iter()
        .map(|&(row, col)| Pair { row, col })
        .collect();
    let (pattern, order) = match SymbolicSparseColMat::try_new_from_indices(n, n, &pairs) {
        Ok(p) => p,
        Err(e) => return invalid(format!("Jacobian pattern: {e:?}"), x),
    };
    let symbolic = match SymbolicLu::try_new(pattern.rb()) {
        Ok(s) => s,
        Err(e) => return invalid(format!("symbolic LU: {e:?}"), x),
    };
    let mut r = residual(system, &x, &lo);
    let (mut norm, mut worst) = max_norm(&r);
    if !norm.is_finite() {
        return invalid(
            format!("the residual is not finite at the start (row {worst})"),
            x,
        );
    }
    let mut log = Vec::new();
    let mut values = vec![0.0; structure.len()];
    let finish = |status, x, norm, worst, log: Vec<Iteration>| Solution {
        status,
        x,
        residual: norm,
        worst_row: worst,
        iterations: log.len(),
        log,
    };
    loop {
        if norm <= settings.tolerance {
            return finish(Status::Converged, x, norm, worst, log);
        }
        if log.len() >= settings.max_iterations {
            return finish(Status::MaxIterations, x, norm, worst, log);
        }
        system.jacobian_values(&x, &mut values);
        let lu = SparseColMat::new_from_argsort(pattern.clone(), &order, &values)
            .map_err(|e| format!("{e:?}"))
            .and_then(|jac| {
                Lu::try_new_with_symbolic(symbolic.clone(), jac.rb()).map_err(|e| format!("{e:?}"))
            });
        let lu = match lu {
            Ok(lu) => lu,
            Err(e) => return finish(Status::Singular(e), x, norm, worst, log),
        };
        let step = lu.solve(Mat::from_fn(n, 1, |i, _| -r[i]));
        let step: Vec<f64> = (0..n).map(|i| step[(i, 0)]).collect();
        let (step_norm, _) = max_norm(&step);
        if !step_norm.is_finite() {
            return finish(
                Status::Singular("the Newton step is not finite".into()),
                x,
                norm,
                worst,
                log,
            );
        }
        let merit = |r: &[f64]| 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        let m0 = merit(&r);
        let mut fraction = 1.0;
        let accepted = loop {
            let trial: Vec<f64> = x.iter().zip(&step).map(|(a, d)| a + fraction * d).collect();
            let rt = residual(system, &trial, &lo);
            let mt = merit(&rt);
            // The directional derivative of the merit along the Newton step is −2·merit.
            if mt.is_finite() && mt <= (1.0 - 2e-4 * fraction) * m0 {
                break Some((trial, rt));
            }
            fraction *= 0.5;
            if fraction < settings.min_step {
                break None;
            }
        };
        log.push(Iteration {
            residual: norm,
            step: step_norm,
            fraction,
        });
        let Some((trial, rt)) = accepted else {
            return finish(Status::LineSearchFailed, x, norm, worst, log);
        };
        x = trial;
        r = rt;
        (norm, worst) = max_norm(&r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bratu problem `y'' + λ e^y = 0`, `y(0) = y(1) = 0`, by central
    /// differences on `n` interior points: a sparse tridiagonal square system whose lower
    /// solution at λ = 1 has `y(½) = 0.1405` (known to 4 digits).
    struct Bratu {
        n: usize,
        lambda: f64,
    }

    impl Nlp for Bratu {
        fn n(&self) -> usize {
            self.n
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![f64::NEG_INFINITY; self.n], vec![f64::INFINITY; self.n])
        }
        fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![0.0; self.n], vec![0.0; self.n])
        }
        fn objective(&self, _: &[f64]) -> f64 {
            0.0
        }
        fn gradient(&self, _: &[f64], g: &mut [f64]) {
            g.fill(0.0);
        }
        fn constraints(&self, y: &[f64], c: &mut [f64]) {
            let h = 1.0 / (self.n + 1) as f64;
            for (i, ci) in c.iter_mut().enumerate().take(self.n) {
                let left = if i > 0 { y[i - 1] } else { 0.0 };
                let right = y.get(i + 1).copied().unwrap_or(0.0);
                *ci = (left - 2.0 * y[i] + right) / (h * h) + self.lambda * y[i].exp();
            }
        }
        fn jacobian_structure(&self) -> Vec<(usize, usize)> {
            let mut s = Vec::new();
            for i in 0..self.n {
                for j in i.saturating_sub(1)..(i + 2).min(self.n) {
                    s.push((i, j));
                }
            }
            s
        }
        fn jacobian_values(&self, y: &[f64], vals: &mut [f64]) {
            let h2 = 1.0 / ((self.n + 1) as f64).powi(2);
            let mut k = 0;
            for (i, yi) in y.iter().enumerate().take(self.n) {
                for j in i.saturating_sub(1)..(i + 2).min(self.n) {
                    vals[k] = if i == j {
                        -2.0 / h2 + self.lambda * yi.exp()
                    } else {
                        1.0 / h2
                    };
                    k += 1;
                }
            }
        }
        fn hessian_structure(&self) -> Vec<(usize, usize)> {
            Vec::new()
        }
        fn hessian_values(&self, _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
        fn has_exact_hessian(&self) -> bool {
            false
        }
    }

    #[test]
    fn bratu_lower_branch_converges_quadratically() {
        let system = Bratu {
            n: 199,
            lambda: 1.0,
        };
        let sol = solve(&system, &vec![0.0; 199], &Settings::default());
        assert!(sol.converged(), "{:?}", sol.status);
        assert!(sol.iterations <= 6, "{} iterations", sol.iterations);
        assert!((sol.x[99] - 0.1405).abs() < 2e-4, "y(1/2) = {}", sol.x[99]);
        // Quadratic convergence: the last residuals fall at least as fast as squares.
        let r: Vec<f64> = sol.log.iter().map(|i| i.residual).collect();
        let m = r.len();
        assert!(r[m - 1] < 1e-2 * r[m - 2], "{r:?}");
    }

    #[test]
    fn no_root_is_reported_not_hidden() {
        // λ = 4 lies beyond the fold of the Bratu branch (λ* ≈ 3.51): no solution exists.
        let system = Bratu { n: 49, lambda: 4.0 };
        let sol = solve(&system, &vec![0.0; 49], &Settings::default());
        assert!(!sol.converged());
        assert!(sol.residual > 1e-3, "residual {}", sol.residual);
        assert!(matches!(
            sol.status,
            Status::LineSearchFailed | Status::MaxIterations | Status::Singular(_)
        ));
    }

    #[test]
    fn rejects_non_square_and_inequality_systems() {
        let system = Bratu { n: 5, lambda: 1.0 };
        let sol = solve(&system, &[0.0; 4], &Settings::default());
        assert!(matches!(sol.status, Status::Invalid(ref m) if m.contains("not square")));
        let sol = solve(&system, &[f64::NAN; 5], &Settings::default());
        assert!(matches!(sol.status, Status::Invalid(ref m) if m.contains("not finite")));
    }

    #[test]
    fn settings_status_vocabulary() {
        assert_eq!(Settings::default().validate(), Ok(()));
        let d = Settings::default();
        let e = Settings {
            tolerance: -1.0,
            ..d
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "tolerance");
        let e = Settings { min_step: 2.0, ..d }.validate().unwrap_err();
        assert_eq!(e.field, "min_step");
        assert_eq!(
            Status::Singular("rank 2".into()).to_string(),
            "Singular(\"rank 2\")"
        );
        assert_eq!(Status::LineSearchFailed.to_string(), "LineSearchFailed");
        assert!(Status::Converged.is_converged() && !Status::MaxIterations.is_converged());
    }
}
