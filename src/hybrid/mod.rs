//! Hybrid (contact-set) simulation of the walkers: phases, guards, impacts and relabelling, and
//! the stride maps that the Newton–Poincaré solver works on.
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

/// The return-map abstraction lives in the solvers crate (it knows nothing about legs); the
/// engines here implement it.
pub use stride_solvers::return_map::{value_and_jacobian, ReturnMap};
