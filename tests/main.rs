//! The integration tests, one module per subject, in one test binary: each binary links the
//! whole library and its dependencies (clarabel, faer, plotters, resvg, argmin), so one binary
//! instead of twenty cuts the build of `cargo test` by minutes. Cargo's automatic test
//! discovery is off (`autotests = false` in Cargo.toml); a new file here needs a `mod` line.
//! Run one subject with `cargo test --test it sweep::`.

mod common;

mod boundary_curve;
mod cli;
mod gcipm;
// Index loops are the clearest form for the small dense matrix kernels of the oracles.
#[allow(clippy::needless_range_loop)]
mod invariants;
mod kneed_walkers;
mod layering;
mod library;
mod limit_cycle;
mod malformed;
mod optimise;
mod optimise_report;
mod plan_solve;
mod postures;
mod prototype_flat_foot;
mod prototype_optimise;
mod prototype_report;
mod repository_stands_alone;
mod results_claims;
mod second_foot_slap;
mod settle;
mod shard;
mod sweep;
