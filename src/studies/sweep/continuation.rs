//! Natural-parameter continuation between grid points: Newton from a neighbouring cycle with a
//! secant predictor, the step halved where Newton fails.

use super::spec::{problem_at, VariantError};
use crate::hybrid::step_map::FlatFootMap;
use crate::studies::limit_cycle::{self, sim_settings, walker};
use crate::studies::spec::FlatFootSpec;
use stride_solvers::newton::Status;

/// A converged point of a branch, used to seed the next.
#[derive(Clone, Debug)]
pub(super) struct Anchor {
    pub(super) params: Vec<f64>,
    pub(super) u: [f64; 3],
    /// Secant `du/dσ` per unit parameter distance σ, and the unit direction in parameter space it
    /// was taken along (for the predictor).
    pub(super) secant: Option<([f64; 3], Vec<f64>)>,
    pub(super) rho: f64,
    pub(super) multipliers: Vec<[f64; 2]>,
    pub(super) postures: Vec<String>,
}

/// Secant `(du/dσ, direction)` between two converged points (None if they coincide).
pub(super) fn secant_between(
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

/// A limit cycle found by Newton.
pub(super) struct Solved {
    pub(super) u: [f64; 3],
    pub(super) rho: f64,
    pub(super) multipliers: Vec<[f64; 2]>,
    pub(super) iterations: usize,
}

/// Why a point of a branch has no cycle by Newton.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub(super) enum PointError {
    /// The point's parameters do not give a valid problem.
    #[error(transparent)]
    Variant(#[from] VariantError),
    /// The step map failed at a Newton iterate (its message).
    #[error("{0}")]
    Model(String),
    /// Newton ended without converging (its status).
    #[error("{0}")]
    Newton(Status),
}

/// Newton iterations allowed per continuation sub-step: from a neighbouring limit cycle Newton
/// converges in a handful; more means the step was too long.
const CONTINUATION_ITERATIONS: usize = 12;

/// Newton on the step map of `p` from `guess`, at most [`CONTINUATION_ITERATIONS`] iterations:
/// the cycle with its Floquet multipliers, or why Newton failed.
pub(super) fn newton_at(p: &FlatFootSpec, guess: [f64; 3]) -> Result<Solved, PointError> {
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
        Status::ModelFailure(m) => Err(PointError::Model(m)),
        other => Err(PointError::Newton(other)),
    }
}

/// Continues from `from` (converged at `from.params`) to `target` along the straight line in
/// parameter space, halving the step when Newton fails. Returns the solution and the Newton
/// iterations spent, or the last good anchor and the failure.
pub(super) fn continue_to(
    base: &FlatFootSpec,
    names: &[String],
    from: &Anchor,
    target: &[f64],
    min_fraction: f64,
) -> Result<(Anchor, usize), Box<(Anchor, PointError)>> {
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
            Err(e) => return Err(Box::new((anchor, e.into()))),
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
