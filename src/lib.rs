//! # mixplat: mixed-platoon simulation
//!
//! Strings of connected vehicles where each car may run a different cooperative adaptive
//! cruise control (ACC, PLOEG, PATH, GSBL), simulated with SUMO/Plexe's discretisation.
//!
//! A tour:
//! - [`PlatoonSetup`] describes a single-platoon experiment (SPEC §5): the manoeuvre
//!   (sinusoidal or braking), speeds, dt, controller parameters, communication.
//! - [`PlatoonSimulation`] runs one configuration (`-PLP`…) on the discrete-event kernel
//!   of `sim-core`, with beacons from `net-models` and the laws of `vehicles`: whole
//!   ([`PlatoonSimulation::run`]) or step by step ([`PlatoonSimulation::run_until`], then
//!   [`PlatoonSimulation::finish`]), with the same outcome bit for bit.
//! - [`metrics`] reduces runs to the study's Δa, Δa⁺, Δd and η against the
//!   [`Baselines`](metrics::Baselines) of the same (scenario, N).
//! - [`platoon::study`] runs a list of configurations with their baselines; [`output`]
//!   prints the table and writes `configs.csv`, `vehicles.csv` and the SVG figure
//!   atomically.
//! - [`campaign`] runs large campaigns (many (scenario, N) groups, or ring grids) in
//!   resumable, shardable chunks; [`ring`] is the multi-lane ring road (SPEC §7).
//! - [`experiments`] and [`analysis`] hold the reference study's other experiments
//!   (egoLeader, beacon loss, string stability, the exhaustive N = 16 screen) behind
//!   validated parameter structs; [`config_file`] reads every kind from TOML for the
//!   `mixplat` command line.
//!
//! ```
//! use mixplat::{metrics, PlatoonSetup, PlatoonSimulation, ScenarioKind};
//! use mixplat::metrics::Baselines;
//!
//! let setup = PlatoonSetup::new(ScenarioKind::Braking);
//! let run = |c: &str| -> Result<_, Box<dyn std::error::Error>> {
//!     Ok(PlatoonSimulation::new(&setup, &c.parse()?)?.run().summary)
//! };
//! let refs = [run("-AAA")?, run("-PPP")?, run("-LLL")?];
//! let baselines = Baselines::from_runs(&refs).expect("-AAA is among them");
//! let m = metrics::config_metrics(&run("-PLP")?, &baselines)?;
//! assert!(m.eta > 1.0, "a CACC platoon is shorter than the ACC string");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

pub mod analysis;
pub mod campaign;
pub mod cli;
pub mod config_file;
mod error;
pub mod experiments;
pub mod kernel;
pub mod metrics;
pub mod output;
pub mod platoon;
pub mod ring;

pub use error::{SetupError, StudyError};
pub use net_models;
pub use platoon::scenario::{
    BrakingParams, CommMode, CommSettings, PlatoonSetup, Scenario, ScenarioKind, SinusoidLeader,
    SinusoidalParams, KMH,
};
pub use platoon::{Event, PlatoonSimulation, RunOutcome, Trace};
pub use sim_core;
pub use sim_core::FieldError;
pub use vehicles;

/// The README's Rust snippets, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
