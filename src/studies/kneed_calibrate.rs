//! Identifying the prototype's unknown parameters from the measured gait (Sec. 4.4.5): least
//! squares on the relative errors of the mean step period and step length of the cycle, under
//! either reading of the thesis's "step" (per step, or per stride of two steps).
//!
//! Fitted: the hip spring stiffness `k`, the set point `A` and the hip mass, with the thighs
//! taking up the difference so that the walker's mass stays the file's (mass moved between the
//! hip and the legs; the shanks and the housing are kept). Each residual evaluation finds the
//! cycle by Newton–Poincaré warm-started at the nearest cycle found so far; parameters outside
//! their bounds, without a cycle or with an unstable one (the robot walks, so its cycle is
//! stable) are rejected steps of Levenberg–Marquardt.

use super::cycle::Walker;
use super::kneed::KneedCycle;
use super::limit_cycle::floquet;
use crate::hybrid::Failure;
use crate::studies::spec::KneedSpec;
use nalgebra::DMatrix;
use serde::Serialize;
use stride_solvers::least_squares::{self, Fit, Status as FitStatus};
use stride_solvers::newton::Status;

/// Names of the fitted parameters, in order.
pub const FITTED: [&str; 3] = ["hip.stiffness", "hip.amplitude", "hip_mass"];

/// The outcome of one fit.
#[derive(Clone, Debug, Serialize)]
pub struct PrototypeFit {
    /// Which reading of the measured numbers.
    pub reading: &'static str,
    /// Target mean step period \[s\] and step length \[m\].
    pub target: [f64; 2],
    /// Starting parameters (as [`FITTED`]).
    pub start: [f64; 3],
    /// Fitted parameters (as [`FITTED`]).
    pub fitted: [f64; 3],
    /// Relative residuals of period and length at the fit.
    pub residuals: [f64; 2],
    /// Mean step period \[s\] and length \[m\] at the fit.
    pub reached: [f64; 2],
    /// Spectral radius of the fitted cycle.
    pub spectral_radius: f64,
    /// Levenberg–Marquardt status (text).
    pub status: String,
    /// Iterations.
    pub iterations: usize,
    /// Singular values of the residual Jacobian with respect to the parameters scaled by their
    /// starting values, largest first (two for three parameters: at least one direction of
    /// parameters leaves both numbers unchanged to first order, a family of fits).
    pub singular_values: Vec<f64>,
    /// Central-difference columns that could not be evaluated (no cycle at a shifted point;
    /// left zero).
    pub jacobian_failures: usize,
}

/// Bounds of [`FITTED`]: a stiffness of 0.5–50 N·m/rad, a set point of 0.05–1 rad, a hip
/// assembly of 1–3.5 kg (the hip shaft, spring, bearings and couplings weigh at least about
/// 1 kg; above 3.5 kg the legs would be lighter than their tubes, latch and foot).
pub const BOUNDS: [[f64; 2]; 3] = [[0.5, 50.0], [0.05, 1.0], [1.0, 3.5]];

/// The problem with fitted parameters `x` (as [`FITTED`]); `None` outside [`BOUNDS`].
pub fn with_parameters(base: &KneedSpec, x: &[f64]) -> Option<KneedSpec> {
    let mut p = base.clone();
    let hip = p.hip.as_mut()?;
    if x.iter()
        .zip(BOUNDS)
        .any(|(v, [lo, hi])| !(lo..=hi).contains(v))
    {
        return None;
    }
    hip.stiffness = x[0];
    hip.amplitude = x[1];
    let thigh = base.leg.thigh.mass + 0.5 * (base.hip_mass - x[2]);
    if thigh <= 0.0 {
        return None;
    }
    p.hip_mass = x[2];
    p.leg.thigh.mass = thigh;
    p.guess.psi = Some(-x[1]);
    Some(p)
}

/// Why a trial of the fit has no gait to compare with the target.
#[derive(Debug, thiserror::Error)]
enum NoGait {
    /// The parameters leave the bounds of [`with_parameters`].
    #[error("outside the parameter bounds")]
    OutOfBounds,
    /// Newton–Poincaré did not converge (its status).
    #[error("no cycle: {0}")]
    Newton(Status),
    /// The step from the fixed point could not be simulated.
    #[error(transparent)]
    Step(#[from] Failure),
    /// The cycle is unstable (spectral radius ≥ 1).
    #[error("unstable cycle (spectral radius {0:.3})")]
    Unstable(f64),
}

/// Mean step period and length of the cycle of `p` found from `guess`; the section state too.
fn gait(p: &KneedSpec, guess: [f64; 4]) -> Result<([f64; 2], [f64; 4], f64), NoGait> {
    let w = KneedCycle::new(p);
    let (fp, u) = w.fixed_point(&guess);
    if fp.status != Status::Converged {
        return Err(NoGait::Newton(fp.status));
    }
    let m = w.metrics(&u)?;
    let (_, rho) = floquet(&fp);
    Ok(([m.mean(|s| s.period_s), m.mean(|s| s.length_m)], u, rho))
}

/// Fits [`FITTED`] to `target` (mean step period, step length) from the problem's values.
pub fn fit(base: &KneedSpec, reading: &'static str, target: [f64; 2]) -> PrototypeFit {
    let start = [
        base.hip.as_ref().map_or(0.0, |h| h.stiffness),
        base.hip.as_ref().map_or(0.0, |h| h.amplitude),
        base.hip_mass,
    ];
    // Every cycle found, by parameters: each evaluation warm-starts from the nearest one.
    let mut found: Vec<([f64; 3], [f64; 4])> = vec![(start, base.guess_state())];
    let nearest = |found: &[([f64; 3], [f64; 4])], x: &[f64]| -> [f64; 4] {
        let d = |a: &[f64; 3]| {
            a.iter()
                .zip(x)
                .zip(start)
                .map(|((a, b), s)| ((a - b) / s).powi(2))
                .sum::<f64>()
        };
        found
            .iter()
            .min_by(|a, b| d(&a.0).total_cmp(&d(&b.0)))
            .map_or(base.guess_state(), |f| f.1)
    };
    let mut residual = |x: &[f64]| -> Result<Vec<f64>, NoGait> {
        let p = with_parameters(base, x).ok_or(NoGait::OutOfBounds)?;
        let ([t, l], u, rho) = gait(&p, nearest(&found, x))?;
        found.push(([x[0], x[1], x[2]], u));
        if rho >= 1.0 {
            return Err(NoGait::Unstable(rho));
        }
        Ok(vec![
            (t - target[0]) / target[0],
            (l - target[1]) / target[1],
        ])
    };
    let settings = least_squares::Settings {
        max_iterations: 40,
        fd_step: 1e-4,
        step_tol: 1e-6,
        gradient_tol: 1e-10,
        initial_damping: 1e-2,
    };
    let result: Fit = least_squares::levenberg_marquardt(&mut residual, &start, &settings);
    let x = [result.x[0], result.x[1], result.x[2]];
    // Scaled Jacobian at the fit by central differences (relative steps of 1e-3).
    let mut jac = DMatrix::zeros(2, 3);
    let mut jacobian_failures = 0;
    for c in 0..3 {
        let h = 1e-3 * start[c].abs().max(1e-3);
        let mut a = x;
        let mut b = x;
        a[c] += h;
        b[c] -= h;
        match (residual(&a), residual(&b)) {
            (Ok(ra), Ok(rb)) => {
                for r in 0..2 {
                    jac[(r, c)] = (ra[r] - rb[r]) / (2.0 * h) * start[c];
                }
            }
            _ => jacobian_failures += 1,
        }
    }
    let mut singular_values: Vec<f64> = jac.singular_values().iter().copied().collect();
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let (reached, rho) = with_parameters(base, &x)
        .and_then(|p| gait(&p, nearest(&found, &x)).ok())
        .map_or(([f64::NAN; 2], f64::NAN), |(g, _, rho)| (g, rho));
    PrototypeFit {
        reading,
        target,
        start,
        fitted: x,
        residuals: [
            result.residuals.first().copied().unwrap_or(f64::NAN),
            result.residuals.get(1).copied().unwrap_or(f64::NAN),
        ],
        reached,
        spectral_radius: rho,
        status: match &result.status {
            FitStatus::Converged => "converged".into(),
            FitStatus::MaxIterations => "iteration limit".into(),
            FitStatus::NoDecrease => {
                "no further decrease (a minimum to the residuals' precision)".into()
            }
            FitStatus::Failed(e) => format!("failed: {e}"),
        },
        iterations: result.iterations,
        singular_values,
        jacobian_failures,
    }
}
