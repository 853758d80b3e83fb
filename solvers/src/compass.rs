//! Compass search: a derivative-free minimiser of `f(x)` over a box `lower ≤ x ≤ upper`.
//!
//! A generalised pattern search (Kolda, Lewis and Torczon, "Optimization by direct search",
//! SIAM Review 45, 2003) in the box scaled to `[0, 1]ⁿ`: each iteration polls `±step` along
//! each variable in turn, clamped to the box (a poll that the clamp leaves where it is, against
//! a bound, is skipped), starting from the direction of the last success; it moves to the
//! first point that lowers the value by more than `relative_decrease·|f|`, and halves the step
//! when none does. It needs no gradient and treats a failed evaluation (`NaN` or `+∞`) as
//! merely worse, so it suits piecewise-smooth objectives with kinks and cliffs; being
//! bound-aware it stops at optima on the box's faces, where a simplex method collapses.
//!
//! A non-finite start value is never improved on (`NaN` compares false, and `∞ − ∞` is `NaN`):
//! the search then ends with [`Status::NonFinite`].

use crate::error::{positive, Error, SettingsError, POSITIVE};
use crate::nlp::{check_start, ProblemError};

/// Settings of [`minimise`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// First step, in the scaled variables (a fraction of each variable's range).
    pub initial_step: f64,
    /// Converged when the step falls below this (scaled variables).
    pub min_step: f64,
    /// Maximum number of polls (iterations).
    pub max_iterations: usize,
    /// A poll point is better only if it lowers the value by more than this times `|f|`.
    pub relative_decrease: f64,
}

impl Default for Settings {
    /// Step 0.25 down to 1e-3, 100 iterations, relative decrease 1e-12.
    fn default() -> Self {
        Self {
            initial_step: 0.25,
            min_step: 1e-3,
            max_iterations: 100,
            relative_decrease: 1e-12,
        }
    }
}

impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check = SettingsError::check;
        check(
            "initial_step",
            self.initial_step,
            positive(self.initial_step),
            POSITIVE,
        )?;
        let m = self.min_step;
        check("min_step", m, positive(m), POSITIVE)?;
        let r = self.relative_decrease;
        check(
            "relative_decrease",
            r,
            (0.0..f64::INFINITY).contains(&r),
            "non-negative and finite",
        )
    }
}

/// Why the search stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// The step fell below [`Settings::min_step`].
    Converged,
    /// [`Settings::max_iterations`] polls did not bring the step below `min_step`.
    MaxIterations,
    /// The best value found is not finite (the start's value was not, see the
    /// [module documentation](self)).
    NonFinite,
}

status_vocabulary!(Status, Status::Converged);

/// Result of [`minimise`].
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Why the search stopped.
    pub status: Status,
    /// The best point (as the objective handed it back).
    pub x: Vec<f64>,
    /// `f(x)`.
    pub value: f64,
    /// Which objective call (from 0) gave `x`; `None` if `x` is the start.
    pub evaluation: Option<usize>,
    /// Polls.
    pub iterations: usize,
    /// The final step (scaled variables).
    pub step: f64,
    /// The best value after each objective call.
    pub history: Vec<f64>,
}

/// Checks the settings, the bounds (equal lengths, finite, `lower < upper`) and the start.
fn check(x0: &[f64], (lower, upper): (&[f64], &[f64]), settings: &Settings) -> Result<(), Error> {
    settings.validate()?;
    let n = lower.len();
    if upper.len() != n {
        let (lower, upper) = (lower.len(), upper.len());
        return Err(ProblemError::VariableBoundLengths { lower, upper, n }.into());
    }
    if let Some(j) = (0..n).find(|&j| !(lower[j].is_finite() && upper[j] > lower[j])) {
        let (lo, hi) = (lower[j], upper[j]);
        return Err(ProblemError::VariableBounds { index: j, lo, hi }.into());
    }
    Ok(check_start(x0, n)?)
}

/// Minimises `f` over the box from `x0` (whose value `f0` the caller knows; see
/// [`minimise`] to have it evaluated). `f(x, y)` receives the trial point in the original
/// variables `x` and scaled to the unit box `y`; it may overwrite `x` with the point it
/// actually evaluated (e.g. one that differs from the trial by rounding), from which the search
/// then continues. `x0` may lie outside the box (the polls are clamped to it). Errors: invalid
/// settings, bounds of the wrong length, non-finite or empty (`lower ≥ upper`) bounds, or a
/// start of the wrong length or with non-finite entries.
pub fn minimise_from(
    mut f: impl FnMut(&mut [f64], &[f64]) -> f64,
    (x0, f0): (&[f64], f64),
    (lower, upper): (&[f64], &[f64]),
    settings: &Settings,
) -> Result<Solution, Error> {
    check(x0, (lower, upper), settings)?;
    let n = lower.len();
    let scale = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| (x[j] - lower[j]) / (upper[j] - lower[j]))
            .collect()
    };
    let unscale = |y: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| lower[j] + y[j] * (upper[j] - lower[j]))
            .collect()
    };
    let (mut best, mut value, mut evaluation) = (x0.to_vec(), f0, None);
    let mut history = Vec::new();
    let mut step = settings.initial_step;
    let mut iterations = 0;
    // Directions ±e_j, polled from the last successful one on.
    let directions: Vec<(usize, f64)> = (0..n).flat_map(|j| [(j, 1.0), (j, -1.0)]).collect();
    let mut first = 0;
    while step >= settings.min_step && iterations < settings.max_iterations {
        iterations += 1;
        let y = scale(&best);
        let mut moved = false;
        for k in 0..directions.len() {
            let d = (first + k) % directions.len();
            let (j, sign) = directions[d];
            let mut yk = y.clone();
            yk[j] = (y[j] + sign * step).clamp(0.0, 1.0);
            if yk[j] == y[j] {
                continue;
            }
            let mut x = unscale(&yk);
            let v = f(&mut x, &yk);
            if v < value - settings.relative_decrease * value.abs() {
                (best, value, evaluation) = (x, v, Some(history.len()));
                first = d;
                moved = true;
            }
            history.push(value);
            if moved {
                break;
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    let status = if !value.is_finite() {
        Status::NonFinite
    } else if step < settings.min_step {
        Status::Converged
    } else {
        Status::MaxIterations
    };
    Ok(Solution {
        status,
        x: best,
        value,
        evaluation,
        iterations,
        step,
        history,
    })
}

/// [`minimise_from`] with the start's value evaluated first (that call is not counted in
/// [`Solution::evaluation`]; a start the objective overwrites is kept as it is handed back).
pub fn minimise(
    mut f: impl FnMut(&mut [f64], &[f64]) -> f64,
    x0: &[f64],
    bounds: (&[f64], &[f64]),
    settings: &Settings,
) -> Result<Solution, Error> {
    check(x0, bounds, settings)?;
    let mut start = x0.to_vec();
    let y0: Vec<f64> = (0..x0.len())
        .map(|j| (x0[j] - bounds.0[j]) / (bounds.1[j] - bounds.0[j]))
        .collect();
    let f0 = f(&mut start, &y0);
    minimise_from(f, (&start, f0), bounds, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(f: impl Fn(&[f64]) -> f64) -> impl FnMut(&mut [f64], &[f64]) -> f64 {
        move |x, _| f(x)
    }

    fn fine() -> Settings {
        Settings {
            min_step: 1e-9,
            max_iterations: 10_000,
            ..Settings::default()
        }
    }

    #[test]
    fn a_quadratic_is_minimised_inside_the_box() {
        let q = |x: &[f64]| (x[0] - 0.3).powi(2) + 2.0 * (x[1] + 0.4).powi(2);
        let lo = [-1.0, -1.0];
        let hi = [1.0, 1.0];
        let sol = minimise(plain(q), &[0.9, 0.9], (&lo, &hi), &fine()).unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert!(sol.status.is_converged());
        assert!(
            (sol.x[0] - 0.3).abs() < 1e-8 && (sol.x[1] + 0.4).abs() < 1e-8,
            "{:?}",
            sol.x
        );
        assert_eq!(sol.value, q(&sol.x));
        assert_eq!(sol.history.last(), Some(&sol.value));
        assert!(sol.history.windows(2).all(|w| w[1] <= w[0]));
        assert!(sol.step < 1e-9);
    }

    #[test]
    fn an_active_bound_holds_the_optimum() {
        // Unconstrained minimum at (2, 0.5); the box stops x₀ at 1.
        let q = |x: &[f64]| (x[0] - 2.0).powi(2) + (x[1] - 0.5).powi(2);
        let sol = minimise(plain(q), &[0.0, 0.0], (&[0.0, 0.0], &[1.0, 1.0]), &fine()).unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert_eq!(sol.x[0], 1.0);
        assert!((sol.x[1] - 0.5).abs() < 1e-8, "{:?}", sol.x);
    }

    #[test]
    fn rosenbrock_within_a_tolerance() {
        let r = |x: &[f64]| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2);
        let settings = Settings {
            min_step: 1e-10,
            max_iterations: 200_000,
            ..Settings::default()
        };
        let sol = minimise(
            plain(r),
            &[-1.2, 1.0],
            (&[-2.0, -2.0], &[2.0, 2.0]),
            &settings,
        );
        let sol = sol.unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert!(
            (sol.x[0] - 1.0).abs() < 1e-3 && (sol.x[1] - 1.0).abs() < 1e-3,
            "{:?}",
            sol.x
        );
        assert!(sol.value < 1e-6, "{}", sol.value);
    }

    #[test]
    fn the_iteration_limit_is_reported() {
        let q = |x: &[f64]| x[0] * x[0];
        let few = Settings {
            max_iterations: 3,
            ..fine()
        };
        let sol = minimise(plain(q), &[0.9], (&[-1.0], &[1.0]), &few).unwrap();
        assert_eq!(sol.status, Status::MaxIterations);
        assert_eq!(sol.iterations, 3);
    }

    #[test]
    fn invalid_settings_and_bounds_are_errors() {
        let q = |x: &[f64]| x[0];
        let bad = Settings {
            min_step: 0.0,
            ..Settings::default()
        };
        let e = minimise(plain(q), &[0.5], (&[0.0], &[1.0]), &bad).unwrap_err();
        assert!(
            matches!(e, Error::Settings(ref s) if s.field == "min_step"),
            "{e}"
        );
        let e = minimise(plain(q), &[0.5], (&[1.0], &[1.0]), &Settings::default()).unwrap_err();
        assert!(matches!(
            e,
            Error::Problem(ProblemError::VariableBounds { index: 0, .. })
        ));
        let e = minimise(
            plain(q),
            &[0.5],
            (&[0.0], &[1.0, 2.0]),
            &Settings::default(),
        );
        assert!(matches!(
            e,
            Err(Error::Problem(ProblemError::VariableBoundLengths { .. }))
        ));
        let e = minimise(
            plain(q),
            &[f64::NAN],
            (&[0.0], &[1.0]),
            &Settings::default(),
        );
        assert!(matches!(
            e,
            Err(Error::Problem(ProblemError::StartNotFinite(0)))
        ));
        assert_eq!(Status::NonFinite.to_string(), "NonFinite");
    }

    /// Failed evaluations (NaN, +∞) are merely worse; a non-finite start is never left.
    #[test]
    fn a_non_finite_objective_is_avoided_or_reported() {
        // (x − 0.8)² where x ≤ 0.6 and NaN beyond: the constrained minimum is near 0.6.
        let q = |x: &[f64]| {
            if x[0] > 0.6 {
                f64::NAN
            } else {
                (x[0] - 0.8).powi(2)
            }
        };
        let sol = minimise(plain(q), &[0.0], (&[0.0], &[1.0]), &fine()).unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert!(sol.x[0] <= 0.6 && sol.x[0] > 0.6 - 1e-8, "{:?}", sol.x);
        let inf = |x: &[f64]| if x[0] < 0.5 { f64::INFINITY } else { x[0] };
        let sol = minimise(plain(inf), &[0.1], (&[0.0], &[1.0]), &fine()).unwrap();
        assert_eq!(sol.status, Status::NonFinite);
        assert_eq!(sol.x, vec![0.1]);
        assert_eq!(sol.evaluation, None);
    }

    /// The search continues from the point the objective hands back, and reports which call
    /// gave the best point.
    #[test]
    fn the_search_continues_from_the_point_handed_back() {
        let mut calls = Vec::new();
        let snap = |x: &mut [f64], y: &[f64]| {
            calls.push(y.to_vec());
            x[0] = (x[0] * 8.0).round() / 8.0;
            (x[0] - 0.3).powi(2)
        };
        let sol = minimise_from(snap, (&[0.9], 0.36), (&[0.0], &[1.0]), &Settings::default());
        let sol = sol.unwrap();
        // The points handed back are on the 1/8 grid (without the hand-back the search would
        // end at 0.275); the best, 0.25, came from call `evaluation`.
        assert_eq!(sol.x, vec![0.25]);
        let k = sol.evaluation.unwrap();
        assert!((calls[k][0] * 8.0).round() / 8.0 == 0.25, "{calls:?}");
        assert_eq!(sol.history.len(), calls.len());
    }
}
