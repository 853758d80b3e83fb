//! Numerics for `stride` that know nothing about legs.
//!
//! * [`scalar`]: the [`Real`] scalar abstraction (`f64` or a `num-dual` number over `f64`), so
//!   that every routine can also propagate forward-mode sensitivities.
//! * [`flat_dual`]: [`FlatDual`], a first-order dual number with an always-present `[f64; N]`
//!   derivative (no `Option` branch per operation, unlike `DualSVec64<N>`).
//! * [`flat_dual2`]: [`FlatDual2`], its second-order sibling: gradient and packed symmetric
//!   Hessian in fixed arrays, for one-pass Hessians of small scalar functions.
//! * [`ode`]: Dormand–Prince 8(5,3) (default) or 5(4) integration of fixed-size systems with
//!   dense output and exact, sensitivity-aware event location.
//! * [`return_map`]: the [`return_map::ReturnMap`] trait (a Poincaré map generic over the
//!   scalar) and its value and Jacobian by forward-mode AD.
//! * [`newton`]: Newton iteration for fixed points of (Poincaré) maps and Floquet multipliers.
//! * [`least_squares`]: Levenberg–Marquardt for small, expensive parameter-identification fits.
//! * [`nlp`]: the [`nlp::Nlp`] trait for sparse constrained NLPs and a derivative checker.
//! * [`performance_profile`]: Dolan–Moré performance profiles and geometric-mean ratios for
//!   comparing solvers over a problem set.
//! * [`hock_schittkowski`]: a subset of the Hock–Schittkowski test problems with their
//!   published optima, as `Nlp`s with dual-number derivatives.
//! * [`sqp`]: stabilised SQP for degenerate constraints: primal–dual regularised QPs solved by
//!   Clarabel, augmented-Lagrangian line search, Newton–KKT local phase.
//! * [`root`]: damped Newton for square sparse systems (faer sparse LU), e.g. collocated BVPs.
//! * [`continuation`]: pseudo-arclength continuation of map fixed points with fold, flip (and
//!   period-two branch switching) and Neimark–Sacker detection.
//! * [`collocation`]: trapezoidal and Hermite–Simpson transcription of `ẋ = f(x, u, p)`.
//! * [`compass`]: derivative-free compass (pattern) search in a box.
//!
//! One vocabulary across the solvers (after Clarabel.rs, argmin and diffsol): each returns a
//! result with its `status` (every `Status` implements `Display` and `is_converged()`), the
//! solution, the iteration count and a log; each `Settings` has a public `validate()` that
//! names the offending field in a [`SettingsError`]; errors are typed, gathered in [`Error`];
//! and the iterative solvers report each iteration to an [`observe::Observer`].
//!
//! Conventions: time is in seconds (or whatever unit the model's right-hand side uses
//! consistently); tolerances are absolute in that unit unless stated otherwise; all decisions
//! (step control, root bracketing, convergence tests) are taken on real parts only.

#![warn(missing_docs)]

#[macro_use]
mod status;

pub mod collocation;
pub mod compass;
pub mod continuation;
mod dop853;
#[macro_use]
mod dual_plumbing;
mod dopri5;
pub mod error;
pub mod flat_dual;
pub mod flat_dual2;
pub mod hock_schittkowski;
pub mod ipm;
pub mod least_squares;
pub mod newton;
pub mod nlp;
pub mod observe;
pub mod ode;
pub mod performance_profile;
pub mod return_map;
#[cfg(feature = "ripopt")]
pub mod ripopt_nlp;
pub mod root;
pub mod scalar;
pub mod sqp;
mod tableau;

pub use error::{Error, SettingsError};
pub use flat_dual::FlatDual;
pub use flat_dual2::FlatDual2;
pub use scalar::{re, Real};
