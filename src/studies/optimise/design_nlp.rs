//! The design problem as a nonlinear program for the SQP of `stride_solvers`.
//!
//! Variables are the design variables scaled to `[0, 1]ⁿ` by their bounds. The objective is
//! scaled by a constant chosen at the start so that its gradient there has max-norm
//! [`FIRST_STEP`]: the first SQP step (identity BFGS matrix) then moves at most that fraction of
//! the box, and the Shanno–Phua scaling takes over from the second. Constraint rows, each with
//! its exact gradient: `ρ ≤ ρ_max` (unless ρ is the objective) and `Froude ≥ v_min` (when set).
//! A design without a limit cycle, or violating the heel-off requirement, evaluates to NaN,
//! which the SQP line search rejects by backtracking.
//!
//! The SQP asks for objective, constraints, gradient and Jacobian separately at the same point,
//! so solved designs and their gradients are cached by point. Newton at a trial point starts from
//! the first-order predictor of the current iterate (the last point whose gradient was taken).

use super::evaluate::{Evaluator, GradientError, Gradients, Warm};
use super::{Design, IterationRecord, Objective};
use std::cell::RefCell;
use stride_solvers::nlp::Nlp;
use stride_solvers::observe::Iteration;
use stride_solvers::sqp::{self, Status};

/// Max-norm of the scaled objective gradient at the start (fraction of the box of a first step).
const FIRST_STEP: f64 = 0.05;

/// Smallest SQP step length tried: each trial is a limit-cycle solve.
const MIN_STEP: f64 = 1.0 / 256.0;

/// Constraint rows of the design problem.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Row {
    Radius,
    Froude,
}

/// The design NLP of one start.
struct DesignNlp<'e, 'a> {
    ev: &'e Evaluator<'a>,
    scale: f64,
    rows: Vec<Row>,
    designs: RefCell<Vec<(Vec<f64>, Option<Design>)>>,
    gradients: RefCell<Vec<(Vec<f64>, Option<Gradients>)>>,
    warm: RefCell<Warm>,
    /// Designs at which the gradient was taken (the SQP iterates, in order).
    iterates: RefCell<Vec<Design>>,
    /// Why the last gradient that failed could not be computed (the cause of a NaN gradient).
    gradient_failure: RefCell<Option<String>>,
}

impl DesignNlp<'_, '_> {
    fn design(&self, y: &[f64]) -> Option<Design> {
        if let Some((_, d)) = self.designs.borrow().iter().find(|(z, _)| z == y) {
            return d.clone();
        }
        let d = self.ev.solve(&self.ev.unscale(y), &self.warm.borrow());
        self.designs.borrow_mut().push((y.to_vec(), d.clone()));
        d
    }

    fn gradients(&self, y: &[f64]) -> Option<Gradients> {
        if let Some((_, g)) = self.gradients.borrow().iter().find(|(z, _)| z == y) {
            return g.clone();
        }
        let d = self.design(y)?;
        let g = self
            .ev
            .gradients(&d)
            .map_err(|e| self.gradient_failed(&d, &e))
            .ok();
        if let Some(g) = &g {
            *self.warm.borrow_mut() = Warm {
                x: d.values.clone(),
                u: d.fixed_point,
                du_dx: g.du_dx.clone(),
            };
            self.iterates.borrow_mut().push(d);
        }
        self.gradients.borrow_mut().push((y.to_vec(), g.clone()));
        g
    }

    /// Records why the gradient at `d` failed.
    fn gradient_failed(&self, d: &Design, e: &GradientError) {
        let at: Vec<String> = self
            .ev
            .names
            .iter()
            .zip(&d.values)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        *self.gradient_failure.borrow_mut() = Some(format!("at {}: {e}", at.join(", ")));
    }

    /// Row gradient in the scaled variables.
    fn row_gradient(&self, row: Row, g: &Gradients) -> Vec<f64> {
        let v = match row {
            Row::Radius => &g.radius,
            Row::Froude => &g.froude,
        };
        v.iter().zip(self.ev.width()).map(|(a, w)| a * w).collect()
    }
}

impl Nlp for DesignNlp<'_, '_> {
    fn n(&self) -> usize {
        self.ev.names.len()
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; self.n()], vec![1.0; self.n()])
    }

    fn constraint_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.rows
            .iter()
            .map(|r| match r {
                Row::Radius => (f64::NEG_INFINITY, self.ev.spec.max_spectral_radius),
                Row::Froude => (self.ev.spec.min_froude, f64::INFINITY),
            })
            .unzip()
    }

    fn objective(&self, y: &[f64]) -> f64 {
        self.design(y)
            .map_or(f64::NAN, |d| d.objective * self.scale)
    }

    fn gradient(&self, y: &[f64], g: &mut [f64]) {
        match self.gradients(y) {
            Some(gr) => {
                for ((gi, v), w) in g.iter_mut().zip(&gr.objective).zip(self.ev.width()) {
                    *gi = v * w * self.scale;
                }
            }
            None => g.fill(f64::NAN),
        }
    }

    fn constraints(&self, y: &[f64], c: &mut [f64]) {
        let d = self.design(y);
        for (ci, row) in c.iter_mut().zip(&self.rows) {
            *ci = d.as_ref().map_or(f64::NAN, |d| match row {
                Row::Radius => d.spectral_radius,
                Row::Froude => d.metrics.froude,
            });
        }
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.rows.len())
            .flat_map(|i| (0..self.n()).map(move |j| (i, j)))
            .collect()
    }

    fn jacobian_values(&self, y: &[f64], vals: &mut [f64]) {
        let Some(g) = self.gradients(y) else {
            vals.fill(f64::NAN);
            return;
        };
        let n = self.n();
        for (i, row) in self.rows.iter().enumerate() {
            vals[i * n..(i + 1) * n].copy_from_slice(&self.row_gradient(*row, &g));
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

/// Outcome of one SQP start.
pub(super) struct SqpRun {
    /// Last iterate.
    pub end: Design,
    /// SQP iterations.
    pub iterations: usize,
    /// Converged to a KKT point.
    pub converged: bool,
    /// Why it stopped.
    pub status: String,
    /// One record per iterate.
    pub history: Vec<IterationRecord>,
}

/// The design NLP started at the solved design `start` and its scaled start point.
fn design_nlp<'e, 'a>(ev: &'e Evaluator<'a>, start: &Design) -> (DesignNlp<'e, 'a>, Vec<f64>) {
    let y0: Vec<f64> = ev
        .scale(&start.values)
        .iter()
        .map(|v| v.clamp(0.0, 1.0))
        .collect();
    let g0 = ev.gradients(start);
    let gmax = g0.as_ref().map_or(0.0, |g| {
        g.objective
            .iter()
            .zip(ev.width())
            .fold(0.0_f64, |m, (v, w)| m.max((v * w).abs()))
    });
    let mut rows = Vec::new();
    if ev.objective != Objective::Stability {
        rows.push(Row::Radius);
    }
    if ev.spec.min_froude > 0.0 {
        rows.push(Row::Froude);
    }
    let nlp = DesignNlp {
        ev,
        scale: if gmax > 0.0 && gmax.is_finite() {
            FIRST_STEP / gmax
        } else {
            1.0
        },
        rows,
        designs: RefCell::new(vec![(y0.clone(), Some(start.clone()))]),
        gradients: RefCell::new(Vec::new()),
        warm: RefCell::new(Warm::at(start)),
        iterates: RefCell::new(Vec::new()),
        gradient_failure: RefCell::new(None),
    };
    if let Err(e) = &g0 {
        nlp.gradient_failed(start, e);
    }
    if let Ok(g) = g0 {
        nlp.gradients
            .borrow_mut()
            .push((y0.clone(), Some(g.clone())));
        *nlp.warm.borrow_mut() = Warm {
            du_dx: g.du_dx,
            ..Warm::at(start)
        };
        nlp.iterates.borrow_mut().push(start.clone());
    }
    (nlp, y0)
}

/// The optimiser's SQP settings with at most `max_iterations` iterations.
pub fn sqp_settings(max_iterations: usize) -> sqp::Settings {
    sqp::Settings {
        max_iterations,
        tol_constraint: 1e-6,
        tol_stationarity: 1e-5,
        tol_complementarity: 1e-7,
        min_step: MIN_STEP,
        force_bfgs: true,
        // Every evaluation is a limit-cycle solve, and with a BFGS model the Newton–KKT phase
        // is not quadratic: its trial points cost more than they save (measured: 259 against
        // 195 limit-cycle solves for the default optimisation with it on).
        local_phase: false,
        // Regular constraints with unique multipliers: little stabilisation, close to plain SQP.
        stabilization_max: 1e-6,
        ..sqp::Settings::default()
    }
}

/// Hands the design NLP of `ev`, started at the solved design `start`, and its scaled start
/// point to `solve`.
pub(super) fn with_design_nlp<R>(
    ev: &Evaluator<'_>,
    start: &Design,
    solve: impl FnOnce(&dyn Nlp, &[f64]) -> R,
) -> R {
    let (nlp, y0) = design_nlp(ev, start);
    solve(&nlp, &y0)
}

/// Runs the SQP from the solved design `start` for at most `max_iterations` iterations (start
/// number `start_no` and the number of its earlier iterations `first_iteration`, for the
/// history and the progress lines: one per new iterate, from the SQP's observer).
pub(super) fn sqp_from(
    ev: &Evaluator<'_>,
    start: &Design,
    max_iterations: usize,
    (start_no, first_iteration): (usize, usize),
    progress: &(dyn Fn(&str) + Sync),
) -> SqpRun {
    let (nlp, y0) = design_nlp(ev, start);
    let settings = sqp_settings(max_iterations);
    // The iterates recorded before the solve (the start) are not reported.
    let mut reported = nlp.iterates.borrow().len();
    let mut report = |_: &Iteration<'_>| {
        let iterates = nlp.iterates.borrow();
        for (i, d) in iterates.iter().enumerate().skip(reported) {
            progress(&format!(
                "start {}: iteration {}: objective {:.6}, spectral radius {:.4}",
                start_no + 1,
                first_iteration + i,
                d.objective,
                d.spectral_radius
            ));
        }
        reported = iterates.len();
    };
    let sol = sqp::solve_observed(&nlp, &y0, &settings, &mut report);
    let end = nlp.design(&sol.x).unwrap_or_else(|| start.clone());
    let iterates = nlp.iterates.into_inner();
    let history = iterates
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let (vr, vf) = ev.violations(&d.metrics, d.spectral_radius);
            IterationRecord {
                start: start_no,
                iteration: first_iteration + i,
                method: "sqp".into(),
                objective: d.objective,
                constraint_violation: vr.max(vf),
                stationarity: sol.log.get(i).map(|l| l.stationarity),
                values: d.values.clone(),
            }
        })
        .collect();
    let status = match &sol.status {
        Status::Converged => format!(
            "converged: KKT point (stationarity {:.1e}, constraint violation {:.1e})",
            sol.stationarity, sol.constraint_violation
        ),
        Status::MaxIterations => "iteration limit".into(),
        Status::LineSearchFailed => {
            "line search failed (non-smooth objective or no cycle along the step)".into()
        }
        Status::QpFailed(m) => format!("QP subproblem failed: {m}"),
        Status::Infeasible => "locally infeasible: the constraints cannot be met near here".into(),
        Status::NonFinite => match nlp.gradient_failure.borrow().as_ref() {
            Some(cause) => {
                format!("no limit cycle or no gradient at an iterate (gradient {cause})")
            }
            None => "no limit cycle at an iterate".into(),
        },
        Status::InvalidInput(m) => format!("invalid SQP input: {m}"),
    };
    SqpRun {
        end,
        iterations: sol.iterations,
        converged: sol.status == Status::Converged,
        status,
        history,
    }
}
