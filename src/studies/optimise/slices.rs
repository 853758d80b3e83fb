//! One-dimensional slices of the landscape through the optimum: each design variable is moved
//! across its bounds with the others held at the optimum, the limit cycle followed by natural
//! continuation (secant predictor, step halved up to three times on failure) from the optimum
//! outwards in both directions until it is lost.
//! A slice point better than the optimum and feasible would show that the optimum is not even
//! coordinate-wise optimal; the report says whether any is.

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

/// Slices through `best` along every variable, `steps` steps across each bound interval,
/// variables in parallel.
pub(super) fn slices(ev: &Evaluator<'_>, best: &Design, steps: usize) -> Vec<Slice> {
    (0..best.values.len())
        .into_par_iter()
        .map(|k| {
            let (mut below, lost_below) = march(ev, best, k, -1.0, steps);
            let (above, lost_above) = march(ev, best, k, 1.0, steps);
            below.reverse();
            below.push(point(best, k));
            below.extend(above);
            Slice {
                variable: ev.names[k].clone(),
                points: below,
                lost_below,
                lost_above,
            }
        })
        .collect()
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

/// From `best` along variable `k` in direction `sign` to the bound; the points and where the
/// cycle was lost.
fn march(
    ev: &Evaluator<'_>,
    best: &Design,
    k: usize,
    sign: f64,
    steps: usize,
) -> (Vec<SlicePoint>, Option<f64>) {
    let h0 = 1.0 / steps as f64;
    let mut h = h0;
    let mut y = ev.scale(&best.values);
    let mut prev: Option<Design> = None;
    let mut last = best.clone();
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
                out.push(point(&d, k));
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
