//! The facade's integration tests, one module per scenario family.

mod analysis;
mod channels;
mod cli;
mod cli_ring;
mod collision;
mod common;
mod determinism;
mod experiments_analysis;
mod experiments_registry;
mod golden;
mod kernel;
mod merge;
mod overrides;
mod physics;
mod reference;
mod rerun;
mod ring;
mod sweep;
mod user_law;
