//! The scalar abstraction shared by every numerical routine on the physics path.
//!
//! All routines are written once, generically over [`Real`], and run either on plain `f64`
//! (fast path) or on forward-mode dual numbers from `num-dual` whose real part is `f64`
//! (sensitivity path). The dual parts then carry exact derivatives of every computed quantity
//! with respect to whatever the caller seeded.

use num_dual::{DualNum, DualStruct};

/// Scalar type of every computation on the physics path: f64 or a num-dual number over f64.
///
/// Any `num-dual` type with `f64` as primitive that is `Copy` qualifies, e.g. `f64`, `Dual64`,
/// `DualSVec64<N>`, `HyperDual64`, or nested types such as `DualSVec<DualSVec64<3>, 6>`.
/// `DualNum` supplies arithmetic with `Self` and with `f64` (`S + f64`, `S * f64`, …; note that
/// `f64 * S` is not available, write `S * f64`), `S::from(f64)`, and the elementary functions.
pub trait Real: DualNum<Primitive = f64> + Copy + Send + Sync {}

impl<T: DualNum<Primitive = f64> + Copy + Send + Sync> Real for T {}

/// Real part of `x` as `f64` (for nested duals: the innermost real part), dropping all dual parts.
#[inline]
pub fn re<S: Real>(x: S) -> f64 {
    DualStruct::re(&x)
}
