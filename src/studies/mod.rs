//! Studies built on the models: limit cycles, calibration, parameter sweeps.

pub mod boundaries;
pub mod boundary_curve;
pub mod calibrate;
pub mod census;
pub mod cycle;
pub mod family;
pub mod journal;
pub mod kneed;
pub mod kneed_calibrate;
pub mod kneed_flat_foot;
pub mod kneed_optimise;
pub mod limit_cycle;
pub mod optimise;
pub mod sensitivity;
pub mod spec;
pub mod sweep;
pub mod thesis_ch2;
pub mod thesis_ch4;
pub mod thesis_tables;
