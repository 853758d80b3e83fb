//! Walking models: geometry, parameters and forces. Nothing here knows about a CLI.

pub mod five_link;
pub mod flat_foot;
pub mod hip_servo;
pub mod kneed;
pub mod kneed_flat_foot;
pub mod simplest;
