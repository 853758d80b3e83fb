//! # stride
//!
//! A research toolkit for bipedal walking: exact hybrid simulation of contact-rich walkers,
//! Newton–Poincaré limit cycles with dual-number Jacobians, gait metrics and the studies of
//! Chapters 2–4 of the doctoral thesis *On Exploration of Mechanical Insights into Bipedal
//! Walking: Gait Characteristics, Energy Efficiency, and Experimentation* (full citation in
//! the repository's `docs/README.md`).
//!
//! Intended layers (dependencies should flow downwards only): [`mechanics`] (point-mass
//! Lagrangian mechanics by automatic differentiation) → [`models`] → [`hybrid`] (contact sets,
//! events, impacts, step maps) → [`studies`] (limit cycles, sweeps, calibration), with [`gait`]
//! (metrics) used by all of them; the command line (the `stride` binary) sits on top and is not
//! part of the library. The code does not keep this rule everywhere yet: `models::simplest`
//! implements a `hybrid` trait, and [`problem`] (the file layer) and [`studies`] import each
//! other (the repository's `docs/architecture.md` lists the exceptions).
//! The numerics that know nothing about legs are the [`solvers`] crate, re-exported.
//!
//! As a library, start from [`walker`] (the Chapter 3 walker: build, limit cycle, Floquet
//! multipliers, one-parameter sweeps) and [`planning`] (the Chapter 2 five-link gait planner):
//!
//! ```no_run
//! use stride::walker::{FlatFootWalker, Parameter};
//!
//! let cycle = FlatFootWalker::reference().limit_cycle()?;
//! println!("Floquet multipliers {:?}", cycle.floquet_multipliers);
//! let stiffer = FlatFootWalker::builder().k_ft(0.3).build()?;
//! let sweep = stiffer.sweep(Parameter::TauHip).range(0.45, 0.55, 0.05).run()?;
//! println!("{} points", sweep.points.len());
//! # Ok::<(), stride::walker::Error>(())
//! ```

// Index loops are the clearest form for small dense matrix kernels.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod gait;
pub mod hybrid;
pub mod mechanics;
pub mod models;
pub mod planning;
pub mod problem;
pub mod report;
pub mod solver_suite;
pub mod studies;
pub mod walker;

pub use stride_solvers as solvers;
pub use walker::{FlatFootWalker, LimitCycle, Parameter};
