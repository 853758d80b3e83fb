//! Levenberg–Marquardt nonlinear least squares with a central-difference Jacobian.
//!
//! Minimizes `½ Σ r_i(x)²` for a residual function that may fail at some points (the step is
//! then rejected and the damping increased). Intended for small problems (a handful of
//! parameters) whose residuals are expensive, e.g. identifying unknown model parameters from
//! published reference values.

use crate::error::{positive, SettingsError, POSITIVE};
use nalgebra::{DMatrix, DVector};

/// Settings of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Iteration limit (accepted or rejected steps).
    pub max_iterations: usize,
    /// Absolute finite-difference step in `x` for the Jacobian.
    pub fd_step: f64,
    /// Stop when the accepted step's max-norm falls below this.
    pub step_tol: f64,
    /// Stop when the gradient's max-norm `‖Jᵀr‖∞` falls below this.
    pub gradient_tol: f64,
    /// Initial damping λ (relative to the Gauss–Newton matrix diagonal).
    pub initial_damping: f64,
}

impl Default for Settings {
    /// 60 iterations, fd step 1e-5, step tolerance 1e-9, gradient tolerance 1e-12, λ₀ = 1e-3.
    fn default() -> Self {
        Self {
            max_iterations: 60,
            fd_step: 1e-5,
            step_tol: 1e-9,
            gradient_tol: 1e-12,
            initial_damping: 1e-3,
        }
    }
}

impl Settings {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let fields = [
            ("fd_step", self.fd_step),
            ("step_tol", self.step_tol),
            ("gradient_tol", self.gradient_tol),
            ("initial_damping", self.initial_damping),
        ];
        for (field, v) in fields {
            SettingsError::check(field, v, positive(v), POSITIVE)?;
        }
        Ok(())
    }
}

/// Why the residuals could not be used at a point.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ResidualError {
    /// The residual function failed (its message).
    #[error("{0}")]
    Model(String),
    /// A residual is not finite.
    #[error("non-finite residuals")]
    NonFinite,
}

/// Termination status.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Step or gradient tolerance reached.
    Converged,
    /// Iteration limit reached (the best point found is returned).
    MaxIterations,
    /// No trial step decreased the cost even with the damping raised to 1e12: the point is a
    /// minimum to the precision of the residuals (noisy residuals end here), but neither the
    /// step nor the gradient tolerance was met.
    NoDecrease,
    /// The residual function failed at the starting point.
    Failed(String),
}

status_vocabulary!(Status, Status::Converged);

/// Result of [`levenberg_marquardt`].
#[derive(Clone, Debug)]
pub struct Fit {
    /// Termination status.
    pub status: Status,
    /// Best parameters found.
    pub x: Vec<f64>,
    /// Residuals at `x`.
    pub residuals: Vec<f64>,
    /// `½ Σ r²` at `x`.
    pub cost: f64,
    /// Iterations performed.
    pub iterations: usize,
    /// Residual evaluations performed (including those of the Jacobian).
    pub evaluations: usize,
    /// Cost after each iteration.
    pub history: Vec<f64>,
}

/// Levenberg–Marquardt from `x0`.
pub fn levenberg_marquardt<E: std::fmt::Display>(
    mut f: impl FnMut(&[f64]) -> Result<Vec<f64>, E>,
    x0: &[f64],
    settings: &Settings,
) -> Fit {
    let mut evaluations = 0;
    let mut eval = |x: &[f64]| -> Result<Vec<f64>, ResidualError> {
        evaluations += 1;
        match f(x) {
            Ok(r) if r.iter().all(|v| v.is_finite()) => Ok(r),
            Ok(_) => Err(ResidualError::NonFinite),
            Err(e) => Err(ResidualError::Model(e.to_string())),
        }
    };
    let mut x = x0.to_vec();
    let mut r = match eval(&x) {
        Ok(r) => r,
        Err(e) => {
            return Fit {
                status: Status::Failed(format!(
                    "residuals cannot be evaluated at the starting point: {e}"
                )),
                x,
                residuals: Vec::new(),
                cost: f64::INFINITY,
                iterations: 0,
                evaluations: 1,
                history: Vec::new(),
            }
        }
    };
    let cost = |r: &[f64]| 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let mut c = cost(&r);
    let mut lambda = settings.initial_damping;
    let mut history = Vec::new();
    let mut status = Status::MaxIterations;
    let n = x.len();
    let mut iterations = 0;
    let mut jac: Option<DMatrix<f64>> = None;
    while iterations < settings.max_iterations {
        iterations += 1;
        if jac.is_none() {
            let mut j = DMatrix::zeros(r.len(), n);
            for k in 0..n {
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[k] += settings.fd_step;
                xm[k] -= settings.fd_step;
                match (eval(&xp), eval(&xm)) {
                    (Ok(rp), Ok(rm)) => {
                        for i in 0..r.len() {
                            j[(i, k)] = (rp[i] - rm[i]) / (2.0 * settings.fd_step);
                        }
                    }
                    (Ok(rp), Err(_)) => {
                        for i in 0..r.len() {
                            j[(i, k)] = (rp[i] - r[i]) / settings.fd_step;
                        }
                    }
                    (Err(_), Ok(rm)) => {
                        for i in 0..r.len() {
                            j[(i, k)] = (r[i] - rm[i]) / settings.fd_step;
                        }
                    }
                    (Err(e), Err(_)) => {
                        status = Status::Failed(format!(
                            "residuals fail on both sides of parameter {k}: {e}"
                        ));
                        break;
                    }
                }
            }
            if matches!(status, Status::Failed(_)) {
                break;
            }
            jac = Some(j);
        }
        let j = jac.as_ref().expect("Jacobian computed above");
        let rv = DVector::from_column_slice(&r);
        let g = j.transpose() * &rv;
        if g.amax() < settings.gradient_tol {
            status = Status::Converged;
            break;
        }
        let jtj = j.transpose() * j;
        let mut a = jtj.clone();
        for k in 0..n {
            a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
        }
        let step = match a.lu().solve(&(-&g)) {
            Some(s) => s,
            None => {
                lambda *= 10.0;
                continue;
            }
        };
        let trial: Vec<f64> = x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
        match eval(&trial) {
            Ok(rt) if cost(&rt) < c => {
                x = trial;
                r = rt;
                c = cost(&r);
                lambda = (lambda / 3.0).max(1e-12);
                jac = None;
                history.push(c);
                if step.amax() < settings.step_tol {
                    status = Status::Converged;
                    break;
                }
            }
            _ => {
                lambda *= 4.0;
                history.push(c);
                if lambda > 1e12 {
                    status = Status::NoDecrease;
                    break;
                }
            }
        }
    }
    Fit {
        status,
        x,
        residuals: r,
        cost: c,
        iterations,
        evaluations,
        history,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_exactly() {
        // r_i = a·exp(b t_i) − y_i with data from a = 2, b = −0.7.
        let t: Vec<f64> = (0..8).map(|i| i as f64 * 0.3).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.0 * (-0.7 * t).exp()).collect();
        let fit = levenberg_marquardt(
            |x: &[f64]| -> Result<Vec<f64>, &'static str> {
                Ok(t.iter()
                    .zip(&y)
                    .map(|(t, y)| x[0] * (x[1] * t).exp() - y)
                    .collect())
            },
            &[1.0, 0.0],
            &Settings::default(),
        );
        assert_eq!(fit.status, Status::Converged);
        assert!((fit.x[0] - 2.0).abs() < 1e-7 && (fit.x[1] + 0.7).abs() < 1e-7);
        assert!(fit.cost < 1e-14);
    }

    #[test]
    fn rosenbrock_with_a_forbidden_region() {
        // Residuals fail for x1 < -1, where the first damped step from (-1.2, 1) lands (near
        // (-0.13, -1.13)); the minimum (1, 1) is still found, and the region was actually hit
        // on the way (a trial step there is rejected, not fatal).
        let refused = std::cell::Cell::new(0);
        let fit = levenberg_marquardt(
            |x: &[f64]| {
                if x[1] < -1.0 {
                    refused.set(refused.get() + 1);
                    Err("outside")
                } else {
                    Ok(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]])
                }
            },
            &[-1.2, 1.0],
            &Settings::default(),
        );
        assert_eq!(fit.status, Status::Converged);
        assert!((fit.x[0] - 1.0).abs() < 1e-6 && (fit.x[1] - 1.0).abs() < 1e-6);
        assert!(refused.get() > 0, "the forbidden region was never tried");
    }

    #[test]
    fn failure_at_start_is_reported() {
        let fit = levenberg_marquardt(
            |_: &[f64]| Err::<Vec<f64>, _>("the walker falls"),
            &[0.0],
            &Settings::default(),
        );
        // The residual function's own reason reaches the caller.
        assert_eq!(
            fit.status,
            Status::Failed(
                "residuals cannot be evaluated at the starting point: the walker falls".into()
            )
        );
    }

    /// Residuals with a noise floor: `r = x + 1e-3·sign(sin(1e9 x))` has no decreasing step
    /// below the noise, so the damping runs away; that is not convergence (the gradient of the
    /// smooth part stays at about 1e-3, far above the tolerance).
    #[test]
    fn a_noise_floor_is_not_reported_as_converged() {
        let fit = levenberg_marquardt(
            |x: &[f64]| Ok::<_, &'static str>(vec![x[0] + 1e-3 * (1e9 * x[0]).sin().signum()]),
            &[0.5],
            &Settings {
                gradient_tol: 1e-14,
                step_tol: 1e-16,
                ..Settings::default()
            },
        );
        assert_eq!(fit.status, Status::NoDecrease);
        assert!(
            fit.cost < 1e-5,
            "it still ends at the noise floor: {}",
            fit.cost
        );
    }

    #[test]
    fn settings_status_vocabulary() {
        let d = Settings::default();
        assert_eq!(d.validate(), Ok(()));
        let e = Settings {
            fd_step: 0.0,
            ..d.clone()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "fd_step");
        let e = Settings {
            initial_damping: f64::INFINITY,
            ..d
        };
        assert_eq!(e.validate().unwrap_err().field, "initial_damping");
        assert_eq!(Status::NoDecrease.to_string(), "NoDecrease");
        assert_eq!(Status::Failed("x".into()).to_string(), "Failed(\"x\")");
        assert!(Status::Converged.is_converged() && !Status::NoDecrease.is_converged());
    }
}
