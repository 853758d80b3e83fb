//! Writers and figures.

pub mod figures;
pub mod gallery;
pub mod gcipm;
pub mod plan_figures;
pub mod prototype;
pub mod prototype_flat_foot;
pub mod solver_suite;
pub mod study;
