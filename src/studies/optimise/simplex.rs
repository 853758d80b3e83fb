//! Derivative-free fallback: Nelder–Mead on the scaled box, minimising the penalised merit
//! (objective plus 100·|objective| times the squared relative constraint violations; designs
//! without a cycle count as +∞). Used from where SQP stalls on a kink of the landscape.

use super::evaluate::{Evaluator, Warm};
use super::{Design, IterationRecord};

/// Initial simplex edge in the scaled variables.
const EDGE: f64 = 0.1;

/// Nelder–Mead from the solved design `start` for at most `iterations` iterations; returns the
/// best vertex, the iterations done and one history record per iteration.
pub(super) fn nelder_mead(
    ev: &Evaluator<'_>,
    start: &Design,
    iterations: usize,
    start_no: usize,
    first_iteration: usize,
) -> (Design, usize, Vec<IterationRecord>) {
    let n = start.values.len();
    let y0: Vec<f64> = ev.scale(&start.values);
    let warm = std::cell::RefCell::new(Warm::at(start));
    let f = |y: &[f64]| -> (f64, Option<Design>) {
        let d = ev.solve(&ev.unscale(y), &warm.borrow());
        if let Some(d) = &d {
            if d.merit < start.merit {
                *warm.borrow_mut() = Warm::at(d);
            }
        }
        (d.as_ref().map_or(f64::INFINITY, |d| d.merit), d)
    };
    let mut simplex: Vec<(Vec<f64>, f64, Option<Design>)> = (0..=n)
        .map(|k| {
            let mut y = y0.clone();
            if k > 0 {
                y[k - 1] += if y[k - 1] > 1.0 - EDGE { -EDGE } else { EDGE };
            }
            if k == 0 {
                return (y, start.merit, Some(start.clone()));
            }
            let (v, d) = f(&y);
            (y, v, d)
        })
        .collect();
    let mut history = Vec::new();
    let mut it = 0;
    while it < iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[n].1 - simplex[0].1).abs() < 1e-9 * simplex[0].1.abs().max(1e-9) {
            break;
        }
        it += 1;
        let centroid: Vec<f64> = (0..n)
            .map(|i| simplex[..n].iter().map(|p| p.0[i]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|i| (centroid[i] + t * (simplex[n].0[i] - centroid[i])).clamp(0.0, 1.0))
                .collect()
        };
        let r = along(-1.0);
        let (fr, dr) = f(&r);
        if fr < simplex[0].1 {
            let e = along(-2.0);
            let (fe, de) = f(&e);
            simplex[n] = if fe < fr { (e, fe, de) } else { (r, fr, dr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (r, fr, dr);
        } else {
            let c = along(0.5);
            let (fc, dc) = f(&c);
            if fc < simplex[n].1 {
                simplex[n] = (c, fc, dc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    p.0 = (0..n).map(|i| best[i] + 0.5 * (p.0[i] - best[i])).collect();
                    (p.1, p.2) = f(&p.0);
                }
            }
        }
        let best = simplex.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((_, _, Some(d))) = best {
            let (vr, vf) = ev.violations(&d.metrics, d.spectral_radius);
            history.push(IterationRecord {
                start: start_no,
                iteration: first_iteration + it - 1,
                method: "nelder_mead".into(),
                objective: d.objective,
                constraint_violation: vr.max(vf),
                stationarity: None,
                values: d.values.clone(),
            });
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let end = simplex
        .into_iter()
        .find_map(|(_, _, d)| d)
        .unwrap_or_else(|| start.clone());
    (end, it, history)
}
