//! # stride
//!
//! A research toolkit for bipedal walking: exact hybrid simulation of contact-rich walkers,
//! Newton–Poincaré limit cycles with dual-number Jacobians, gait metrics and the studies of the
//! thesis in `shared/seed` (Chapters 2–4).
//!
//! Layers (dependencies flow downwards only): [`mechanics`] (point-mass Lagrangian mechanics
//! by automatic differentiation) → [`models`] → [`hybrid`] (contact sets, events, impacts, step
//! maps) → [`gait`] (metrics) → [`studies`] (limit cycles, calibration) → [`commands`] (CLI).

// Index loops are the clearest form for small dense matrix kernels.
#![allow(clippy::needless_range_loop)]

pub mod commands;
pub mod gait;
pub mod hybrid;
pub mod mechanics;
pub mod models;
pub mod planning;
pub mod problem;
pub mod report;
pub mod studies;
