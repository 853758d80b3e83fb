//! One-dimensional slices of the landscape through a design (the optimiser's result): each
//! design variable is moved across its bounds with the others held at the design, the limit
//! cycle followed by natural continuation (secant predictor, step halved up to three times on
//! failure) from the design outwards in both directions until it is lost.
//!
//! The slices *judge* the design: a feasible slice point with a lower objective (by more than
//! [`BETTER`] relative) shows that it is not even coordinate-wise optimal. The judged design is
//! never replaced here; [`Judgement::better`] hands the better point back to the caller.

use super::evaluate::{Evaluator, Warm};
use super::Design;
use rayon::prelude::*;
use serde::Serialize;

/// One point of a slice.
#[derive(Clone, Debug, Serialize)]
pub struct SlicePoint {
    /// Variable value.
    pub value: f64,
    /// Objective (as minimised).
    pub objective: f64,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// All constraints met.
    pub feasible: bool,
}

/// The slice along one variable, by increasing value (the optimum included).
#[derive(Clone, Debug, Serialize)]
pub struct Slice {
    /// Variable name.
    pub variable: String,
    /// Points with a limit cycle.
    pub points: Vec<SlicePoint>,
    /// Where the cycle was lost going down and up (`None`: reached the bound).
    pub lost_below: Option<f64>,
    /// See `lost_below`.
    pub lost_above: Option<f64>,
}

impl Slice {
    /// The best feasible slice point.
    pub fn best_feasible(&self) -> Option<&SlicePoint> {
        self.points
            .iter()
            .filter(|p| p.feasible)
            .min_by(|a, b| a.objective.total_cmp(&b.objective))
    }
}

/// Relative objective decrease below which a slice point does not count as better: the
/// objective of a limit cycle carries integration noise of order 1e-10 relative (rtol 1e-10 over
/// about ten events), so smaller differences say nothing about optimality.
pub const BETTER: f64 = 1e-8;

/// The slices through a design and their verdict.
pub(super) struct Judgement {
    /// One slice per variable.
    pub slices: Vec<Slice>,
    /// The best feasible slice point whose objective is lower than the judged design's by more
    /// than [`BETTER`] relative (any feasible one if the judged design is infeasible), with the
    /// index of the variable moved; `None` when there is none (the design is coordinate-wise
    /// optimal at the slices' resolution).
    pub better: Option<(usize, Design)>,
}

/// Slices through `at` along every variable, `steps` steps across each bound interval,
/// variables in parallel, and the verdict on `at`.
pub(super) fn judge(ev: &Evaluator<'_>, at: &Design, steps: usize) -> Judgement {
    let marched: Vec<(Slice, Vec<Design>)> = (0..at.values.len())
        .into_par_iter()
        .map(|k| {
            let (mut below, lost_below) = march(ev, at, k, -1.0, steps);
            let (above, lost_above) = march(ev, at, k, 1.0, steps);
            below.reverse();
            let points = below
                .iter()
                .chain(std::iter::once(at))
                .chain(&above)
                .map(|d| point(d, k))
                .collect();
            below.extend(above);
            let slice = Slice {
                variable: ev.names[k].clone(),
                points,
                lost_below,
                lost_above,
            };
            (slice, below)
        })
        .collect();
    let threshold = at.objective - BETTER * at.objective.abs();
    let better = marched
        .iter()
        .enumerate()
        .flat_map(|(k, (_, designs))| designs.iter().map(move |d| (k, d)))
        .filter(|(_, d)| d.feasible && (!at.feasible || d.objective < threshold))
        .min_by(|a, b| a.1.objective.total_cmp(&b.1.objective))
        .map(|(k, d)| (k, d.clone()));
    Judgement {
        slices: marched.into_iter().map(|(s, _)| s).collect(),
        better,
    }
}

/// The slice point of design `d` along variable `k`.
fn point(d: &Design, k: usize) -> SlicePoint {
    SlicePoint {
        value: d.values[k],
        objective: d.objective,
        spectral_radius: d.spectral_radius,
        feasible: d.feasible,
    }
}

/// From `from` along variable `k` in direction `sign` to the bound; the designs passed (in
/// marching order) and where the cycle was lost.
fn march(
    ev: &Evaluator<'_>,
    from: &Design,
    k: usize,
    sign: f64,
    steps: usize,
) -> (Vec<Design>, Option<f64>) {
    let h0 = 1.0 / steps as f64;
    let mut h = h0;
    let mut y = ev.scale(&from.values);
    let mut prev: Option<Design> = None;
    let mut last = from.clone();
    let mut out = Vec::new();
    loop {
        let at_bound = if sign > 0.0 { y[k] >= 1.0 } else { y[k] <= 0.0 };
        if at_bound {
            return (out, None);
        }
        let mut yt = y.clone();
        yt[k] = (y[k] + sign * h).clamp(0.0, 1.0);
        let x = ev.unscale(&yt);
        let du_dx = prev.as_ref().map(|p| {
            let dx = last.values[k] - p.values[k];
            let mut cols = vec![[0.0; 3]; x.len()];
            cols[k] = std::array::from_fn(|j| (last.fixed_point[j] - p.fixed_point[j]) / dx);
            cols
        });
        let warm = Warm {
            du_dx,
            ..Warm::at(&last)
        };
        match ev.solve(&x, &warm) {
            Some(d) => {
                out.push(d.clone());
                prev = Some(std::mem::replace(&mut last, d));
                y = yt;
                h = (2.0 * h).min(h0);
            }
            // Halve the step up to three times before calling the cycle lost.
            None if h > h0 / 8.0 + 1e-12 => h /= 2.0,
            None => return (out, Some(x[k])),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Problem;
    use crate::studies::limit_cycle::{self, Metrics};
    use crate::studies::optimise::{Objective, OptimiseSpec, Variable};

    /// The slices through a design that is not optimal must say so: the reference gait is
    /// judged along K_h alone, and the better slice point they report is confirmed by an
    /// independent cold Newton solve from the reference guess (no continuation, no warm start).
    #[test]
    fn verdict_is_false_at_a_non_optimal_point() {
        let Problem::FlatFoot(p) = Problem::load(None).expect("embedded problem") else {
            panic!("the embedded problem is the flat-foot walker")
        };
        let spec = OptimiseSpec {
            variables: vec![Variable {
                parameter: "actuation.k_h".into(),
                lower: 10.0,
                upper: 22.0,
            }],
            max_spectral_radius: 1.0,
            ..OptimiseSpec::default()
        };
        let ev = Evaluator::new(&p.spec, &spec, Objective::Cot);
        let at = ev
            .base_design()
            .expect("reference gait has a limit cycle")
            .expect("no heel-off requirement");
        let judged = judge(&ev, &at, 8);
        let (k, better) = judged
            .better
            .expect("the reference K_h is not the CoT optimum along K_h");
        assert_eq!(k, 0);
        assert!(better.feasible);
        assert!(
            better.objective < at.objective * (1.0 - BETTER),
            "{} vs {}",
            better.objective,
            at.objective
        );
        let mut q = (*p).clone();
        q.spec.actuation.k_h = better.values[0];
        let cold = limit_cycle::flat_foot(
            &q.spec,
            [
                p.spec.guess.theta1,
                p.spec.guess.theta2,
                p.spec.guess.dtheta1,
            ],
        );
        assert!(cold.converged, "{}", cold.status);
        let Some(Metrics::FlatFoot(m)) = cold.metrics else {
            panic!("flat-foot metrics")
        };
        assert!(
            (m.cot - better.objective).abs() < 1e-8 * m.cot,
            "cold solve {} vs slice {}",
            m.cot,
            better.objective
        );
        assert!(m.cot < at.objective * (1.0 - BETTER));
        // The judged design itself is on its slice, unchanged.
        let sl = &judged.slices[0];
        assert!(sl
            .points
            .iter()
            .any(|pt| pt.value == at.values[0] && pt.objective == at.objective));
    }
}
