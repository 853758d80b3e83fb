//! Hybrid (contact-set) simulation of the walkers: phases, guards, impacts and relabelling, and
//! the stride maps that the Newton–Poincaré solver works on.

pub mod contact;
pub mod controller;
pub mod dynamics;
pub mod kneed;
pub mod kneed_flat_foot;
pub mod simulate;
pub mod step_map;

/// The return-map abstraction lives in the solvers crate (it knows nothing about legs); the
/// engines here implement it.
pub use stride_solvers::return_map::{value_and_jacobian, ReturnMap};
