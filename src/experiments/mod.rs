//! Experiments of the examples as library calls: each has a plain-data, validated
//! `…Params` struct (every example flag but `--out` and `--threads` is a field, with the
//! flag's default) and a `run_…` function writing its outputs atomically into a folder.
//!
//! - [`ego_leader`]: the gaps of V3 and V4 in `-PLPP` (sinusoidal) with and without the
//!   egoLeader election (the `ego_leader` example; `kind = "ego_leader"` files).
//! - [`beacon_loss`]: the worst {P, L, G} configurations of an exhaustive study under
//!   Bernoulli and Gilbert–Elliott beacon loss (the `beacon_loss` example;
//!   `kind = "beacon_loss"` files).
//!
//! The analysis experiments live in [`crate::analysis`] and are files of the same family:
//! [`crate::experiments::stability_report`] (`kind = "string_stability"`) and
//! [`crate::experiments::exhaustive`] (`kind = "exhaustive"`).
//!
//! The runs use the current rayon pool (install one to choose the thread count, as
//! [`crate::campaign::sweep::run_sweep`] does); outputs go through [`crate::output::write_atomic`].

use sim_core::FieldError;

use crate::error::SetupError;
use crate::experiments::exhaustive::ExhaustiveParams;
use crate::experiments::stability_report::StringStabilityParams;
use crate::output::OutputError;
use crate::platoon::study::StudyError;

pub mod beacon_loss;
pub mod ego_leader;
pub mod exhaustive;
pub mod stability_report;

pub use beacon_loss::{run_beacon_loss, BeaconLossOutcome, BeaconLossParams};
pub use ego_leader::{run_ego_leader, EgoLeaderOutcome, EgoLeaderParams};

/// Why an experiment of this module failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A parameter is out of range (nothing ran).
    #[error(transparent)]
    Param(#[from] FieldError),
    /// A run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A study (baselines, metrics) failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// Writing (or drawing) an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The runs produced something the experiment cannot report (a collision where none
    /// is allowed, a non-finite value, nothing left to pick).
    #[error("{0}")]
    Result(String),
    /// The experiment's own check failed (see each experiment's outcome).
    #[error("{0}")]
    Check(String),
    /// The exhaustive screen: a configuration of the local search could not be built.
    #[error("invalid `alphabet`: {0}")]
    Alphabet(vehicles::ConfigError),
    /// The rayon pool of `threads` could not be built.
    #[error("cannot build a pool of `threads` = {threads} workers: {message}")]
    ThreadPool {
        /// The requested worker count.
        threads: usize,
        /// What rayon reported.
        message: String,
    },
    /// The exhaustive screen's checkpoint exists but cannot be read or parsed (the search
    /// can go on with `fresh` or another output folder).
    #[error("reading the checkpoint `{path}`: {message}")]
    Checkpoint {
        /// The checkpoint file.
        path: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The exhaustive screen's checkpoint belongs to another search.
    #[error(
        "{} is of another search (N = {n}, alphabet {alphabet}); use `fresh` (--fresh) or another output folder (--out)",
        path.display()
    )]
    CheckpointMismatch {
        /// The checkpoint file.
        path: std::path::PathBuf,
        /// Its N.
        n: usize,
        /// Its alphabet.
        alphabet: String,
    },
    /// A set of configurations to simulate or refine came out empty.
    #[error("nothing to simulate: the {0} is empty")]
    Empty(&'static str),
    /// The string-stability report: a configuration has no linear model (e.g. no
    /// follower).
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
    /// The simulation returned no trace (an internal error).
    #[error("configuration `{0}`: the simulation recorded no trace")]
    NoTrace(String),
}

/// The parameters of one experiment of this module, by kind.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ExperimentParams {
    /// [`ego_leader`].
    EgoLeader(EgoLeaderParams),
    /// [`beacon_loss`].
    BeaconLoss(BeaconLossParams),
    /// [`crate::experiments::stability_report`].
    StringStability(StringStabilityParams),
    /// [`crate::experiments::exhaustive`].
    Exhaustive(ExhaustiveParams),
}

impl ExperimentParams {
    /// Checks every field (see each `…Params::validate`).
    pub fn validate(&self) -> Result<(), FieldError> {
        match self {
            Self::EgoLeader(p) => p.validate().map(drop),
            Self::BeaconLoss(p) => p.validate(),
            Self::StringStability(p) => p.validate(),
            Self::Exhaustive(p) => p.validate(),
        }
    }
}
