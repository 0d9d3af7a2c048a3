//! The facade's integration tests, one module per scenario family.

mod determinism;
mod physics;
