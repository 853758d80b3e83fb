//! Writers and figures.

pub mod figures;
