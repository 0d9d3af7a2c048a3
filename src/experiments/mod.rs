//! The library's experiments: one [`Experiment`] trait and the registry of every
//! experiment (the `experiments!` line below), used alike by the examples, the TOML
//! loader ([`crate::config_file`]) and `mixplat run`.
//!
//! Each experiment is one file here holding a plain-data, validated `…Params` struct
//! (every example flag but `--out` and `--threads` is a field, with the flag's default;
//! the fields are also the keys of a TOML file of that `kind`) that implements
//! [`Experiment`]:
//!
//! - [`ego_leader`]: the gaps of V3 and V4 in `-PLPP` (sinusoidal) with and without the
//!   egoLeader election (`kind = "ego_leader"`).
//! - [`beacon_loss`]: the worst {P, L, G} configurations of an exhaustive study under
//!   Bernoulli and Gilbert–Elliott beacon loss (`kind = "beacon_loss"`).
//! - [`stability_report`]: eigenvalues, string stability and predicted against simulated
//!   amplitudes (`kind = "string_stability"`).
//! - [`exhaustive`]: the resumable analytic screen of every configuration of N, then
//!   simulations of the worst (`kind = "exhaustive"`).
//! - [`worst_cases`]: the single-platoon campaigns and their worst configurations on the
//!   sweep engine (`kind = "worst_cases"`).
//!
//! Adding an experiment is one file (a `…Params` type implementing [`Experiment`], its
//! outcome implementing [`Report`]) and one entry in the registry line; the registry
//! expands to [`ExperimentParams`] (one variant per experiment) and the dispatch the
//! loader and the command line use ([`ExperimentParams::deserialize_kind`],
//! [`ExperimentParams::describe`], its `Serialize` impl for `--resolved` files,
//! [`ExperimentParams::run`]) and to [`KINDS`].
//!
//! ```
//! use mixplat::experiments::{Experiment, ExperimentParams, EgoLeaderParams, KINDS};
//!
//! assert!(KINDS.contains(&EgoLeaderParams::KIND));
//! let params = ExperimentParams::deserialize_kind(
//!     "ego_leader",
//!     serde::de::value::MapDeserializer::<_, serde::de::value::Error>::new(
//!         [("seed", 7u64)].into_iter(),
//!     ),
//! );
//! let Some(Ok(ExperimentParams::EgoLeader(p))) = params else { panic!("an ego_leader") };
//! assert_eq!((p.seed, p.config.as_str()), (7, "-PLPP"));
//! assert!(ExperimentParams::deserialize_kind(
//!     "no_such_kind",
//!     serde::de::value::MapDeserializer::<_, serde::de::value::Error>::new(
//!         std::iter::empty::<(&str, u64)>(),
//!     ),
//! )
//! .is_none());
//! ```
//!
//! The runs use the current rayon pool (install one to choose the thread count, as
//! [`crate::campaign::sweep::run_sweep`] does); outputs go through [`crate::output::write_atomic`].

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserializer, Serialize};

use sim_core::FieldError;

use crate::campaign::sweep::SweepError;
use crate::error::SetupError;
use crate::experiments::exhaustive::ExhaustiveParams;
use crate::experiments::stability_report::StringStabilityParams;
use crate::experiments::worst_cases::WorstCasesParams;
use crate::output::OutputError;
use crate::platoon::study::StudyError;

pub mod beacon_loss;
pub mod ego_leader;
pub mod exhaustive;
pub mod stability_report;
pub mod worst_cases;

pub use beacon_loss::{run_beacon_loss, BeaconLossOutcome, BeaconLossParams};
pub use ego_leader::{run_ego_leader, EgoLeaderOutcome, EgoLeaderParams};

/// Defines the registry: the [`ExperimentParams`] enum (one variant per experiment, named
/// like its `…Params` type without the suffix) and its dispatch.
macro_rules! experiments {
    ($($variant:ident($params:ty)),+ $(,)?) => {
        /// The parameters of one experiment of the registry, by kind.
        #[derive(Debug, Clone, PartialEq)]
        #[non_exhaustive]
        pub enum ExperimentParams {
            $(
                #[doc = concat!("[`", stringify!($params), "`].")]
                $variant($params),
            )+
        }

        /// The `kind` of every registered experiment, in registry order.
        pub const KINDS: &[&str] = &[$(<$params as Experiment>::KIND),+];

        impl ExperimentParams {
            /// Its `kind` ([`Experiment::KIND`]).
            pub fn kind(&self) -> &'static str {
                match self {
                    $(Self::$variant(_) => <$params as Experiment>::KIND,)+
                }
            }

            /// The parameters of the experiment `kind` from `de` (the keys of a file of
            /// that kind); `None` if no registered experiment has that kind.
            pub fn deserialize_kind<'de, D: Deserializer<'de>>(
                kind: &str,
                de: D,
            ) -> Option<Result<Self, D::Error>> {
                $(
                    if kind == <$params as Experiment>::KIND {
                        return Some(<$params as serde::Deserialize>::deserialize(de).map(Self::$variant));
                    }
                )+
                None
            }

            /// Checks every field ([`Experiment::validate`]).
            pub fn validate(&self) -> Result<(), FieldError> {
                match self {
                    $(Self::$variant(p) => Experiment::validate(p),)+
                }
            }

            /// One paragraph for `mixplat validate` ([`Experiment::describe`]).
            pub fn describe(&self, name: &str) -> String {
                match self {
                    $(Self::$variant(p) => Experiment::describe(p, name),)+
                }
            }

            /// Sets the master seed ([`Experiment::set_seed`]).
            pub fn set_seed(&mut self, seed: u64) -> Result<(), String> {
                match self {
                    $(Self::$variant(p) => Experiment::set_seed(p, seed),)+
                }
            }

            /// Runs the experiment ([`Experiment::run`]).
            pub fn run(
                &self,
                out: &Path,
                log: &mut (dyn FnMut(&str) + Send),
            ) -> Result<Box<dyn Report>, ExperimentError> {
                match self {
                    $(Self::$variant(p) => Ok(Box::new(Experiment::run(p, out, log)?)),)+
                }
            }

            /// Runs the experiment as its example does ([`run_printing`]).
            pub fn run_printing(&self, out: &Path) -> Result<(), ExperimentError> {
                match self {
                    $(Self::$variant(p) => run_printing(p, out).map(drop),)+
                }
            }
        }

        /// The parameters alone (the keys of a file of their kind, without `kind`).
        impl Serialize for ExperimentParams {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                match self {
                    $(Self::$variant(p) => p.serialize(s),)+
                }
            }
        }

        $(
            impl From<$params> for ExperimentParams {
                fn from(p: $params) -> Self {
                    Self::$variant(p)
                }
            }
        )+
    };
}

// The registry: one entry per experiment.
experiments! {
    EgoLeader(EgoLeaderParams), BeaconLoss(BeaconLossParams), StringStability(StringStabilityParams), Exhaustive(ExhaustiveParams), WorstCases(WorstCasesParams)
}

/// One experiment of the library: its parameters (plain data, a TOML file's keys) and how
/// it runs. Modelled on [`crate::campaign::chunked::ChunkedJob`]: a constant naming it,
/// an associated outcome type and a few small methods; the registry does the rest.
pub trait Experiment:
    Serialize + DeserializeOwned + Default + Clone + fmt::Debug + PartialEq + Send + Sync
{
    /// The TOML `kind` (and the example's name, but for `exhaustive16`).
    const KIND: &'static str;
    /// What a run returns.
    type Outcome: Report + 'static;

    /// Checks every field; the error names the field (also the file's key).
    fn validate(&self) -> Result<(), FieldError>;

    /// One paragraph for `mixplat validate` about the experiment called `name`.
    fn describe(&self, name: &str) -> String;

    /// Sets the master seed (`mixplat run --seed`); an experiment without one says why
    /// not (the default).
    fn set_seed(&mut self, _seed: u64) -> Result<(), String> {
        Err(format!("a {} file has no seed", Self::KIND))
    }

    /// Runs on the current rayon pool, writing only into `out`, each file atomically.
    /// `log` receives the progress text as it is known, in pieces printed verbatim (the
    /// example's output before [`Report::report`]).
    fn run(
        &self,
        out: &Path,
        log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<Self::Outcome, ExperimentError>;
}

/// The outcome of an [`Experiment`], as the example and `mixplat run` report it.
pub trait Report: fmt::Debug {
    /// The text printed after the run's log (the files written, a summary); may be empty.
    fn report(&self) -> String;

    /// The experiment's own verdict, checked after the report is printed (the files are
    /// written either way). Default: none.
    fn check(&self) -> Result<(), ExperimentError> {
        Ok(())
    }
}

/// Runs `params` as its example does: the log and then the report to stdout, then the
/// check (what the thin example wrappers and `mixplat run` call).
pub fn run_printing<E: Experiment>(params: &E, out: &Path) -> Result<E::Outcome, ExperimentError> {
    let outcome = params.run(out, &mut |piece| print_piece(piece))?;
    print_piece(&outcome.report());
    outcome.check()?;
    Ok(outcome)
}

/// `print!` that ignores a closed stdout (`… | head` must not panic).
fn print_piece(piece: &str) {
    use std::io::Write as _;
    let _ = std::io::stdout().write_all(piece.as_bytes());
}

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
    /// A campaign on the sweep engine failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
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
