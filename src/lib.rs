//! # mixplat: mixed-platoon simulation
//!
//! Strings of connected vehicles where each car may run a different cooperative adaptive
//! cruise control (ACC, PLOEG, PATH, GSBL), simulated with SUMO/Plexe's discretisation.
//!
//! A tour:
//! - [`PlatoonSetup`] describes a single-platoon experiment (docs/model.md, *Single-platoon scenarios*): the manoeuvre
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
//! - `campaign` (feature `files`) runs large campaigns (many (scenario, N) groups, or ring grids) in
//!   resumable, shardable chunks; [`ring`] is the multi-lane ring road (docs/model.md, *Ring road*).
//! - `experiments` (features `files` and `plots`) and [`analysis`] hold the reference study's other experiments
//!   (egoLeader, beacon loss, string stability, the exhaustive N = 16 screen) behind
//!   validated parameter structs; `config_file` (feature `cli`) reads every kind from TOML for the
//!   `mixplat` command line.
//!
//! Cargo features: the simulator needs none. `parallel` spreads runs over a rayon pool
//! (same results, same order, without it); `files` adds `campaign` and the CSV schemas
//! and tables of [`output`]; `plots` adds the SVG figures; `files` and `plots` together add
//! `experiments`; `cli` (the default) adds `cli`, `config_file`, progress bars and the
//! `mixplat` binary, and turns on the other three. The README's *Embedding the library*
//! lists them.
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
#[cfg(feature = "files")]
pub mod campaign;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "cli")]
pub mod config_file;
mod error;
#[cfg(all(feature = "files", feature = "plots"))]
pub mod experiments;
pub mod kernel;
pub mod metrics;
pub mod output;
mod par;
pub mod platoon;
pub mod ring;
pub mod stop;

pub use error::{exit_code, SetupError, StudyError};
pub use net_models;
pub use platoon::scenario::{
    BrakingParams, CommMode, CommSettings, PlatoonSetup, Scenario, ScenarioKind, SinusoidLeader,
    SinusoidalParams, KMH,
};
pub use platoon::{Event, PlatoonSimulation, RunOutcome, Trace};
pub use sim_core;
pub use sim_core::FieldError;
pub use vehicles;
/// The configuration and law types an embedding program names most (also under
/// [`vehicles`]).
pub use vehicles::{
    Configuration, ControlInputs, Controller, ControllerKind, DataNeeds, EquilibriumGap,
};

/// The README's Rust snippets, compiled and run as doc-tests.
#[cfg(all(doctest, feature = "cli"))]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
