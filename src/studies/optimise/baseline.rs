//! The gaits an optimum is compared with: the walker's own gait from the problem's guess, and
//! the best stable point of a parameter grid solved for the same walker (the Section 3.5.2
//! grid in `stride optimise --report`).

use crate::studies::limit_cycle::{self, LimitCycleReport};
use crate::studies::spec::FlatFootSpec;
use crate::studies::sweep::{run_branch, Grid, PointResult};
use rayon::prelude::*;
use std::sync::Mutex;

/// The gaits beside an optimum.
#[derive(Clone, Debug)]
pub struct Baselines {
    /// The walker's cycle at its own parameters, by Newton from the problem's guess.
    pub reference: LimitCycleReport,
    /// The converged, stable point of the grid with the lowest cost of transport (`None` when
    /// no point has a stable cycle).
    pub grid: Option<PointResult>,
}

/// The baselines of walker `base`: its own cycle, and `grid` solved for it (its parameters
/// other than the grid's axes) by the sweep's continuation, one branch per combination of the
/// other axes, in parallel.
pub fn baselines(base: &FlatFootSpec, grid: &Grid) -> Baselines {
    Baselines {
        grid: best_grid_point(base, grid),
        reference: limit_cycle::flat_foot(base, base.guess.state()),
    }
}

/// The converged, stable point of `grid` (solved for `base`) with the lowest cost of transport.
fn best_grid_point(base: &FlatFootSpec, grid: &Grid) -> Option<PointResult> {
    let points = Mutex::new(Vec::new());
    let emit = |r: PointResult| {
        if let Ok(mut v) = points.lock() {
            v.push(r);
        }
    };
    grid.branches()
        .par_iter()
        .enumerate()
        .for_each(|(b, fixed)| run_branch(base, grid, b, fixed, &|_| None, &emit));
    let cot = |q: &PointResult| q.metrics.as_ref().map_or(f64::INFINITY, |m| m.cot);
    points
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .filter(|q| q.converged && q.stable && q.metrics.is_some())
        .min_by(|a, b| cot(a).total_cmp(&cot(b)))
}
