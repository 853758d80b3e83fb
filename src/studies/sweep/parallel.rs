//! All branches of a grid in parallel (rayon), as the `stride sweep` command and the Python
//! package run them: each branch is sequential, so results do not depend on the number of
//! threads; a stop request skips the branches that have not started.

use super::{run_branch, Grid, PointResult};
use crate::studies::spec::FlatFootSpec;
use rayon::prelude::*;

/// Which branches to run and what is already known, for [`run_branches`].
pub struct BranchSelection<'a> {
    /// Whether branch `b` is computed here (a shard owns a share of them).
    pub owns: &'a (dyn Fn(usize) -> bool + Sync),
    /// The finished point `(branch, index)` of an earlier run, if there is one (resume).
    pub done: &'a (dyn Fn(usize, usize) -> Option<PointResult> + Sync),
    /// Checked before each branch starts: `true` skips it (an interrupt).
    pub stop: &'a (dyn Fn() -> bool + Sync),
}

/// Runs the selected branches of `grid` on the current rayon pool; `emit` receives every point
/// as it finishes (from any thread, in the order they finish).
pub fn run_branches(
    base: &FlatFootSpec,
    grid: &Grid,
    select: &BranchSelection<'_>,
    emit: &(dyn Fn(PointResult) + Sync),
) {
    grid.branches()
        .par_iter()
        .enumerate()
        .filter(|&(b, _)| (select.owns)(b))
        .for_each(|(b, fixed)| {
            if (select.stop)() {
                return;
            }
            let done = |i: usize| (select.done)(b, i);
            run_branch(base, grid, b, fixed, &done, emit);
        });
}
