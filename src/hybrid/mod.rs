//! Hybrid (contact-set) simulation of the walkers and the return-map abstraction used by the
//! Newton–Poincaré engine.
//!
//! Every engine (the flat-foot walker in [`simulate`], the kneed walkers in [`kneed`] and
//! [`kneed_flat_foot`]) runs its phases through the one event loop of [`engine`]; the two kneed
//! engines share their controller's guards and arms ([`kneed_common`], [`controller`]).

pub mod contact;
pub mod controller;
pub mod dynamics;
pub mod engine;
mod failure;
pub mod kneed;
pub mod kneed_common;
pub mod kneed_flat_foot;
pub mod simulate;
pub mod step_map;

pub use engine::{EventKind, EventRecord, Failure};

use nalgebra::{DMatrix, DVector};
use stride_solvers::{FlatDual, Real};

/// A Poincaré return map on `D` independent states, generic over the scalar so that its
/// Jacobian comes from dual numbers propagated through the integrator and the events.
pub trait ReturnMap<const D: usize> {
    /// Why the map could not be evaluated (fall, running, …).
    type Failure: std::fmt::Display;
    /// `u ↦ f(u)`.
    fn apply<S: Real>(&self, u: [S; D]) -> Result<[S; D], Self::Failure>;
}

/// `f(u)` and its Jacobian `H = ∂f/∂u` by forward-mode AD with `D` directions, on
/// [`FlatDual<D>`] (derivative array always present, no per-operation `Option` branch).
pub fn value_and_jacobian<M: ReturnMap<D>, const D: usize>(
    map: &M,
    u: &DVector<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), M::Failure> {
    let seeded: [FlatDual<D>; D] = std::array::from_fn(|i| FlatDual::variable(u[i], i));
    let out = map.apply(seeded)?;
    let value = DVector::from_iterator(D, out.iter().map(|x| x.re));
    let jac = DMatrix::from_fn(D, D, |r, c| out[r].eps[c]);
    Ok((value, jac))
}
