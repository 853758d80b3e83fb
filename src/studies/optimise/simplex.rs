//! Derivative-free fallback: argmin's Nelder–Mead on the scaled box, minimising the penalised
//! merit (objective plus 100·|objective| times the squared relative constraint violations;
//! designs without a cycle count as +∞, points outside the box pay a quadratic penalty on their
//! distance to it and are evaluated at their projection). Used from where SQP stalls on a kink
//! of the landscape.

use super::evaluate::{Evaluator, Warm};
use super::{Design, IterationRecord};
use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{CostFunction, Error, Executor, IterState, State, KV};
use argmin::solver::neldermead::NelderMead;
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

/// Initial simplex edge in the scaled variables.
const EDGE: f64 = 0.1;

/// Weight of the squared distance outside the box, relative to |merit|.
const OUTSIDE: f64 = 100.0;

/// Every design solved, by the simplex vertex (scaled, possibly outside the box) it was
/// solved for.
type Solved = Rc<RefCell<Vec<(Vec<f64>, Design)>>>;

/// The penalised merit, with every design solved kept for the history.
struct Merit<'e, 'a> {
    ev: &'e Evaluator<'a>,
    /// Where Newton starts (the best design so far) and its merit.
    warm: RefCell<(Warm, f64)>,
    solved: Solved,
}

impl CostFunction for Merit<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, y: &Vec<f64>) -> Result<f64, Error> {
        let inside: Vec<f64> = y.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let outside: f64 = y.iter().zip(&inside).map(|(a, b)| (a - b) * (a - b)).sum();
        let d = self
            .ev
            .solve(&self.ev.unscale(&inside), &self.warm.borrow().0);
        let Some(d) = d else {
            return Ok(f64::INFINITY);
        };
        let merit = d.merit + OUTSIDE * d.merit.abs() * outside;
        if d.merit < self.warm.borrow().1 {
            *self.warm.borrow_mut() = (Warm::at(&d), d.merit);
        }
        self.solved.borrow_mut().push((y.clone(), d));
        Ok(merit)
    }
}

/// Records the best vertex after every iteration.
struct BestVertex(Arc<Mutex<Vec<Vec<f64>>>>);

impl Observe<IterState<Vec<f64>, (), (), (), (), f64>> for BestVertex {
    fn observe_iter(
        &mut self,
        state: &IterState<Vec<f64>, (), (), (), (), f64>,
        _: &KV,
    ) -> Result<(), Error> {
        if let (Some(p), Ok(mut v)) = (state.get_best_param(), self.0.lock()) {
            v.push(p.clone());
        }
        Ok(())
    }
}

/// Nelder–Mead from the solved design `start` for at most `iterations` iterations; returns the
/// best design, the iterations done and one history record per iteration.
pub(super) fn nelder_mead(
    ev: &Evaluator<'_>,
    start: &Design,
    iterations: usize,
    start_no: usize,
    first_iteration: usize,
) -> (Design, usize, Vec<IterationRecord>) {
    let y0 = ev.scale(&start.values);
    let simplex: Vec<Vec<f64>> = (0..=y0.len())
        .map(|k| {
            let mut y = y0.clone();
            if k > 0 {
                y[k - 1] += if y[k - 1] > 1.0 - EDGE { -EDGE } else { EDGE };
            }
            y
        })
        .collect();
    let solved: Solved = Rc::new(RefCell::new(vec![(y0.clone(), start.clone())]));
    let merit = Merit {
        ev,
        warm: RefCell::new((Warm::at(start), start.merit)),
        solved: solved.clone(),
    };
    let best_vertices = Arc::new(Mutex::new(Vec::new()));
    let run = NelderMead::new(simplex)
        .with_sd_tolerance(1e-9 * start.merit.abs().max(1e-9))
        .and_then(|solver| {
            Executor::new(merit, solver)
                .configure(|state| state.max_iters(iterations as u64))
                .add_observer(BestVertex(best_vertices.clone()), ObserverMode::Always)
                .run()
        });
    let done = run.map_or(0, |r| r.state().get_iter() as usize);
    let solved = solved.borrow();
    let design_at = |y: &[f64]| solved.iter().find(|(z, _)| z == y).map(|(_, d)| d.clone());
    let vertices = best_vertices.lock().map(|v| v.clone()).unwrap_or_default();
    let history = vertices
        .iter()
        .enumerate()
        .filter_map(|(i, y)| {
            let d = design_at(y)?;
            let (vr, vf) = ev.violations(&d.metrics, d.spectral_radius);
            Some(IterationRecord {
                start: start_no,
                iteration: first_iteration + i,
                method: "nelder_mead".into(),
                objective: d.objective,
                constraint_violation: vr.max(vf),
                stationarity: None,
                values: d.values.clone(),
            })
        })
        .collect();
    let end = solved
        .iter()
        .map(|(_, d)| d)
        .min_by(|a, b| a.merit.total_cmp(&b.merit))
        .cloned()
        .unwrap_or_else(|| start.clone());
    (end, done, history)
}
