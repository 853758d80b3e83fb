//! Writers and figures.

pub mod figures;
pub mod plan_figures;
pub mod prototype;
