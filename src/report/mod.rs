//! Writers and figures.

pub mod figures;
pub mod prototype;
pub mod plan_figures;
