//! Evaluation of designs: limit cycle, metrics, feasibility and gradients.
//!
//! Every design is solved by Newton–Poincaré from a *warm start*: a solved design nearby and,
//! when known, its fixed-point sensitivity `du*/dp`, which gives the first-order predictor
//! `u* + du*/dp · Δp`. If Newton fails from a warm start that is far away (more than 5 % of the
//! box in the scaled variables) the design is reached by continuation instead. The evaluator is
//! shared by the parallel starts (its counter is atomic). It keeps no "best design seen": what
//! an optimisation reports is where its optimiser runs ended, judged by the slices.

use super::{Design, HeelOff, Objective, OptimiseSpec};
use crate::gait::GaitMetrics;
use crate::studies::limit_cycle::{self, LimitCycleReport, LimitCycleStatus, Metrics};
use crate::studies::sensitivity::{Sensitivity, SensitivityError, DIFFERENTIABLE};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{problem_at, PointResult};
use std::sync::atomic::{AtomicUsize, Ordering};
use stride_solvers::newton::{self, Status};

/// Newton iterations allowed from a warm start: a neighbouring cycle converges in a handful.
const WARM_ITERATIONS: usize = 8;

/// Step halvings per Newton update from a warm start.
const WARM_HALVINGS: usize = 2;

/// Scaled distance beyond which a failed warm start is retried by continuation.
const FAR: f64 = 0.05;

/// Newton's acceptable residual (`newton::Settings::acceptable_residual`) of the warm solves:
/// a run that hit its iteration limit below it still counts as a limit cycle: near posture-sequence boundaries (events grazing) the step map is only piecewise
/// smooth and its integration noise (rtol 1e-10 over ~10 events) keeps |Δu| from dropping
/// below 1e-10, although the fixed point is found to ~1e-9.
const NOISY_RESIDUAL: f64 = 1e-8;

/// Relative constraint violation still counted as feasible: the SQP meets constraints to an
/// absolute 1e-6 (`tol_constraint`), i.e. to ≤ 1e-5 relative for any ρ_max ≥ 0.1 and
/// Froude bounds ≥ 0.1.
const FEASIBILITY: f64 = 1e-5;

/// Central-difference step in the scaled variables for parameters without exact derivatives.
const FD_STEP: f64 = 1e-4;

/// Where Newton starts: a solved design and, when known, its fixed-point sensitivity.
#[derive(Clone, Debug)]
pub(super) struct Warm {
    /// Design variables (unscaled).
    pub x: Vec<f64>,
    /// Its fixed point.
    pub u: [f64; 3],
    /// `du*/dx_k` per variable.
    pub du_dx: Option<Vec<[f64; 3]>>,
}

impl Warm {
    /// Warm start at a solved design, without sensitivities.
    pub fn at(d: &Design) -> Self {
        Warm {
            x: d.values.clone(),
            u: d.fixed_point,
            du_dx: None,
        }
    }

    /// First-order predictor of the fixed point at `x`.
    fn predict(&self, x: &[f64]) -> [f64; 3] {
        let mut u = self.u;
        if let Some(du) = &self.du_dx {
            for ((col, xi), x0) in du.iter().zip(x).zip(&self.x) {
                for k in 0..3 {
                    u[k] += col[k] * (xi - x0);
                }
            }
        }
        u
    }
}

/// Derivatives of the objective and constraint functions with respect to the unscaled
/// variables.
#[derive(Clone, Debug)]
pub(super) struct Gradients {
    /// Objective (as minimised: −Froude for `speed`).
    pub objective: Vec<f64>,
    /// Spectral radius.
    pub radius: Vec<f64>,
    /// Froude number (thesis convention).
    pub froude: Vec<f64>,
    /// `du*/dx` (exact path only).
    pub du_dx: Option<Vec<[f64; 3]>>,
}

/// Why the gradients at a design could not be computed.
#[derive(Debug, thiserror::Error)]
pub(super) enum GradientError {
    /// The exact (dual-number) sensitivities failed.
    #[error("exact sensitivities failed: {0}")]
    Sensitivity(#[from] SensitivityError),
    /// A central-difference neighbour has no limit cycle reachable from the design.
    #[error("no limit cycle at the central-difference point {variable} = {value}")]
    NoCycle {
        /// Variable moved.
        variable: String,
        /// Its value there.
        value: f64,
    },
}

/// Solves designs of one optimisation problem; shared by all starts.
pub(super) struct Evaluator<'a> {
    /// The problem whose parameters are varied.
    pub base: &'a FlatFootSpec,
    /// Design variable names.
    pub names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Constraints and settings.
    pub spec: &'a OptimiseSpec,
    /// What is minimised.
    pub objective: Objective,
    exact: bool,
    evaluations: AtomicUsize,
}

impl<'a> Evaluator<'a> {
    /// Evaluator of `spec`'s design variables of `base`.
    pub fn new(base: &'a FlatFootSpec, spec: &'a OptimiseSpec, objective: Objective) -> Self {
        let names: Vec<String> = spec.variables.iter().map(|v| v.parameter.clone()).collect();
        Evaluator {
            exact: names.len() <= 5 && names.iter().all(|n| DIFFERENTIABLE.contains(&n.as_str())),
            names,
            lower: spec.variables.iter().map(|v| v.lower).collect(),
            upper: spec.variables.iter().map(|v| v.upper).collect(),
            base,
            spec,
            objective,
            evaluations: AtomicUsize::new(0),
        }
    }

    /// Whether the gradients are exact (all variables are actuation parameters).
    pub fn exact(&self) -> bool {
        self.exact
    }

    /// Bound interval widths.
    pub fn width(&self) -> Vec<f64> {
        self.lower
            .iter()
            .zip(&self.upper)
            .map(|(l, u)| u - l)
            .collect()
    }

    /// Unscaled → scaled `[0, 1]ⁿ`.
    pub fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (l, u))| (v - l) / (u - l))
            .collect()
    }

    /// Scaled → unscaled, clamped to the box.
    pub fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (l, u))| l + v.clamp(0.0, 1.0) * (u - l))
            .collect()
    }

    /// Limit-cycle solves so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The problem's own design, solved from its guess (`None` when it violates the heel-off
    /// requirement); `Err` with the solve's status when it has no limit cycle.
    pub fn base_design(&self) -> Result<Option<Design>, LimitCycleStatus> {
        let p = self.base;
        let r = limit_cycle::flat_foot(p, [p.guess.theta1, p.guess.theta2, p.guess.dtheta1]);
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        if !r.converged {
            return Err(r.status);
        }
        let x: Vec<f64> = self
            .names
            .iter()
            .map(|n| crate::studies::sweep::get_parameter(p, n).unwrap_or(f64::NAN))
            .collect();
        Ok(self.design_of_report(&x, &r))
    }

    /// The design at `x` (unscaled), or `None` when it has no limit cycle reachable from `from`
    /// or violates the heel-off requirement.
    pub fn solve(&self, x: &[f64], from: &Warm) -> Option<Design> {
        let r = self.newton(x, from.predict(x));
        if r.converged {
            return self.design_of_report(x, &r);
        }
        if dist(&self.scale(&from.x), &self.scale(x)) <= FAR {
            return None;
        }
        // One continuation sub-step: the midpoint, then the target by secant extrapolation.
        let mid: Vec<f64> = from.x.iter().zip(x).map(|(a, b)| 0.5 * (a + b)).collect();
        let rm = self.newton(&mid, from.predict(&mid));
        if !rm.converged {
            return None;
        }
        let um = rm.fixed_point.flat_foot_state();
        let guess: [f64; 3] = std::array::from_fn(|k| 2.0 * um[k] - from.u[k]);
        let r = self.newton(x, guess);
        if r.converged {
            self.design_of_report(x, &r)
        } else {
            None
        }
    }

    /// Warm Newton solve at `x` from `guess`: few iterations and halvings, since a failure
    /// here only means that the optimiser backtracks.
    fn newton(&self, x: &[f64], guess: [f64; 3]) -> LimitCycleReport {
        let p = self.problem(x);
        let settings = newton::Settings {
            max_iterations: WARM_ITERATIONS,
            max_halvings: WARM_HALVINGS,
            acceptable_residual: NOISY_RESIDUAL,
            ..limit_cycle::newton_settings(&p.solver)
        };
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let mut r = limit_cycle::flat_foot_with(&p, guess, &settings);
        accept_noisy(&mut r);
        r
    }

    /// The problem at design `x`, validated like a problem file. `optimise` checked both
    /// bounds of every variable ([`super::OptimiseSpec::check_against`]); every check is an
    /// interval on one parameter, so every design in the box is valid and this cannot fail.
    fn problem(&self, x: &[f64]) -> FlatFootSpec {
        problem_at(self.base, &self.names, x)
            .expect("designs in the checked box are valid problems")
    }

    /// The design of a converged period-one grid point.
    pub fn design_of_point(&self, pt: &PointResult) -> Option<Design> {
        if !(pt.converged && pt.period == 1) {
            return None;
        }
        let x: Vec<f64> = self
            .names
            .iter()
            .map(|n| {
                pt.parameters
                    .iter()
                    .find(|(k, _)| k == n)
                    .map_or(f64::NAN, |(_, v)| *v)
            })
            .collect();
        self.finish(Design {
            values: x,
            objective: f64::NAN,
            merit: f64::NAN,
            fixed_point: pt.fixed_point,
            metrics: pt.metrics?,
            spectral_radius: pt.spectral_radius,
            floquet_multipliers: pt.floquet_multipliers.clone(),
            postures: pt.postures.clone(),
            heel_off: pt.heel_off,
            feasible: false,
        })
    }

    fn design_of_report(&self, x: &[f64], r: &LimitCycleReport) -> Option<Design> {
        let Some(Metrics::FlatFoot(m)) = r.metrics else {
            return None;
        };
        self.finish(Design {
            values: x.to_vec(),
            objective: f64::NAN,
            merit: f64::NAN,
            fixed_point: r.fixed_point.flat_foot_state(),
            metrics: m,
            spectral_radius: r.spectral_radius,
            floquet_multipliers: r.floquet_multipliers.clone(),
            postures: r.postures.clone(),
            heel_off: r.heel_off,
            feasible: false,
        })
    }

    /// Fills objective, merit and feasibility; rejects heel-off violations.
    fn finish(&self, mut d: Design) -> Option<Design> {
        match self.spec.heel_off {
            HeelOff::Required if !d.heel_off => return None,
            HeelOff::Forbidden if d.heel_off => return None,
            _ => {}
        }
        d.objective = self.objective_of(&d.metrics, d.spectral_radius);
        let (vr, vf) = self.violations(&d.metrics, d.spectral_radius);
        d.merit = d.objective + 100.0 * d.objective.abs().max(1e-3) * (vr * vr + vf * vf);
        d.feasible = vr <= FEASIBILITY && vf <= FEASIBILITY;
        Some(d)
    }

    fn objective_of(&self, m: &GaitMetrics, rho: f64) -> f64 {
        match self.objective {
            Objective::Cot => m.cot,
            Objective::Speed => -m.froude,
            Objective::Stability => rho,
        }
    }

    /// Relative violations of the radius and Froude constraints (0 when met).
    pub fn violations(&self, m: &GaitMetrics, rho: f64) -> (f64, f64) {
        let r = if self.objective == Objective::Stability {
            0.0
        } else {
            ((rho - self.spec.max_spectral_radius) / self.spec.max_spectral_radius).max(0.0)
        };
        let v = if self.spec.min_froude > 0.0 {
            ((self.spec.min_froude - m.froude) / self.spec.min_froude).max(0.0)
        } else {
            0.0
        };
        (r, v)
    }

    /// Gradients at a solved design: exact when every variable is a differentiable actuation
    /// parameter (central differences for the spectral radius only if its dominant multiplier
    /// is defective), central differences of converged cycles otherwise.
    pub fn gradients(&self, d: &Design) -> Result<Gradients, GradientError> {
        if !self.exact {
            return self.central_differences(d, None);
        }
        let p = self.problem(&d.values);
        let s = Sensitivity::at(&p, &d.fixed_point, &self.names)?;
        let froude = s.froude.1.clone();
        let du_dx = Some(s.du_dp.clone());
        let radius = match s.radius(&p, &d.fixed_point) {
            Ok((_, g)) => g,
            Err(_) => self.central_differences(d, du_dx.clone())?.radius,
        };
        let objective = match self.objective {
            Objective::Cot => s.cot.1,
            Objective::Speed => froude.iter().map(|v| -v).collect(),
            Objective::Stability => radius.clone(),
        };
        Ok(Gradients {
            objective,
            radius,
            froude,
            du_dx,
        })
    }

    /// Central differences (step [`FD_STEP`] of the scaled variables, one-sided at a bound) of
    /// the objective, spectral radius and Froude number of converged cycles near `d`.
    fn central_differences(
        &self,
        d: &Design,
        du_dx: Option<Vec<[f64; 3]>>,
    ) -> Result<Gradients, GradientError> {
        let n = d.values.len();
        let warm = Warm {
            du_dx: du_dx.clone(),
            ..Warm::at(d)
        };
        let (mut go, mut gr, mut gf) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let width = self.width();
        for k in 0..n {
            let mut yp = self.scale(&d.values);
            let mut ym = yp.clone();
            yp[k] = (yp[k] + FD_STEP).min(1.0);
            ym[k] = (ym[k] - FD_STEP).max(0.0);
            let solve = |y: &[f64]| {
                let x = self.unscale(y);
                self.solve(&x, &warm).ok_or_else(|| GradientError::NoCycle {
                    variable: self.names[k].clone(),
                    value: x[k],
                })
            };
            let dp = solve(&yp)?;
            let dm = solve(&ym)?;
            let dx = (yp[k] - ym[k]) * width[k];
            go[k] = (dp.objective - dm.objective) / dx;
            gr[k] = (dp.spectral_radius - dm.spectral_radius) / dx;
            gf[k] = (dp.metrics.froude - dm.metrics.froude) / dx;
        }
        Ok(Gradients {
            objective: go,
            radius: gr,
            froude: gf,
            du_dx,
        })
    }
}

/// Newton's acceptable level (the iteration limit with the residual below
/// [`NOISY_RESIDUAL`]) is a cycle when its step simulates.
fn accept_noisy(r: &mut LimitCycleReport) {
    if matches!(r.status, LimitCycleStatus::NotConverged(Status::Acceptable)) && r.metrics.is_some()
    {
        r.converged = true;
        r.status = LimitCycleStatus::ConvergedAtIterationLimit {
            residual: r.residual,
        };
    }
}

/// Euclidean distance.
pub(super) fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}
