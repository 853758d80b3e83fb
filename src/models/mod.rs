//! Walking models: geometry, parameters and forces. Nothing here knows about a CLI.

pub mod flat_foot;
pub mod simplest;
