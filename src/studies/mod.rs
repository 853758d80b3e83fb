//! Studies built on the models: limit cycles, calibration.

pub mod calibrate;
pub mod limit_cycle;
