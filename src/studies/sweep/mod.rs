//! Parameter studies: a grid over model parameters, solved by continuation along one axis.
//!
//! The grid is the product of the axes of a problem's `[sweep]` table. The axis named by
//! `sweep.continuation` is swept sequentially: every other combination of values is a *branch*,
//! and along a branch each limit cycle seeds the next (natural-parameter continuation with a
//! secant predictor and step halving where Newton fails, down to `min_step_fraction` of the grid
//! spacing). A branch starts
//! at the grid value nearest the problem's own value of the continuation parameter and is
//! reached from the problem's base point by a homotopy in all swept parameters; it then runs up
//! and down from there. Branches are independent and run in parallel (rayon); each is
//! sequential, so results do not depend on the number of threads.
//!
//! Where Newton fails, the point is classified: a Floquet multiplier of the last converged point
//! near −1 triggers a search for a period-two cycle (a fixed point of the two-step map); a
//! multiplier near +1 signals a fold; a change of the posture sequence between the last good
//! point and the failure is reported as such.

mod branch;
mod classify;
mod continuation;
mod grid;
mod parallel;
mod point;
mod spec;

pub use branch::run_branch;
pub use grid::{Grid, MAX_GRID_POINTS};
pub use parallel::{run_branches, BranchSelection};
pub use point::PointResult;
pub use spec::{
    check_parameter, check_values, get_parameter, problem_at, set_parameter, AxisSpec, SweepSpec,
    VariantError, PARAMETERS,
};
