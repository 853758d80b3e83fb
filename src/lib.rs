//! # stride
//!
//! A research toolkit for bipedal walking: exact hybrid simulation of contact-rich walkers,
//! Newton–Poincaré limit cycles with dual-number Jacobians, gait metrics and the studies of
//! Chapters 2–4 of the doctoral thesis *On Exploration of Mechanical Insights into Bipedal
//! Walking: Gait Characteristics, Energy Efficiency, and Experimentation* (full citation in
//! the repository's `docs/README.md`).
//!
//! ## Layers
//!
//! Dependencies flow downwards only: a module uses modules on lower floors, never one on its
//! own floor or above (`tests/layering.rs` reads every `crate::` path and keeps this true).
//! Bottom first:
//!
//! 1. [`check`], [`gait`], [`mechanics`]: input checks that name the field; gait metrics;
//!    point-mass Lagrangian mechanics by automatic differentiation.
//! 2. [`models`]: the walkers' bodies (kinematics, parameters, actuators).
//! 3. [`hybrid`], [`planning`]: contact sets, events, impacts and step maps; the Chapter 2
//!    gait-planning NLP and the thesis's GCIPM framework.
//! 4. [`studies`]: limit cycles, sweeps, continuation, calibration, co-optimisation, the
//!    thesis's tables; they run on typed specs ([`studies::spec`]), never on files.
//! 5. [`problem`]: the file layer: TOML schema and validation, read into the specs.
//! 6. [`solver_suite`], [`walker`]: the NLP solver benchmark; the Chapter 3 walker as a library
//!    facade.
//! 7. [`report`]: CSV, JSON, Markdown and figures.
//! 8. [`error`]: [`Error`], every error of the floors below (and of [`solvers`]) in one type,
//!    telling bad input from failures.
//!
//! The command line (the `stride` binary) sits on top and is not part of the library; tests
//! may use any floor. The numerics that know nothing about legs are the [`solvers`] crate
//! (re-exported), below every floor.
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

pub mod check;
pub mod error;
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

pub use error::Error;
pub use stride_solvers as solvers;
pub use walker::{FlatFootWalker, LimitCycle, Parameter};
