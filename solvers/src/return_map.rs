//! Poincaré return maps: the abstraction the Newton–Poincaré fixed-point solver works on.
//!
//! A return map takes the `D` independent states of a Poincaré section to their values one
//! return later. It is generic over the scalar so that its Jacobian comes from dual numbers
//! propagated through whatever evaluates it (an integrator with events, an impact map, a
//! closed-form map), never from finite differences.

use nalgebra::{DMatrix, DVector};

use crate::{FlatDual, Real};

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
