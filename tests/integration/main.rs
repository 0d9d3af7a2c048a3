//! The facade's integration tests, one module per scenario family.

mod channels;
mod determinism;
mod physics;
mod sweep;
