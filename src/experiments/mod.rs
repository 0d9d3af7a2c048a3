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

use std::path::Path;

use serde::{Deserializer, Serialize};
use sim_core::FieldError;

use crate::experiments::exhaustive::ExhaustiveParams;
use crate::experiments::stability_report::StringStabilityParams;
use crate::experiments::worst_cases::WorstCasesParams;

mod experiment;

pub mod beacon_loss;
pub mod ego_leader;
pub mod exhaustive;
pub mod stability_report;
pub mod worst_cases;

pub use beacon_loss::{run_beacon_loss, BeaconLossOutcome, BeaconLossParams};
pub use ego_leader::{run_ego_leader, EgoLeaderOutcome, EgoLeaderParams};
pub use experiment::{run_printing, Experiment, ExperimentError, Report};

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

            /// Runs the experiment as its example does ([`run_printing`], `fresh`: start
            /// over in `out`).
            pub fn run_printing(&self, out: &Path, fresh: bool) -> Result<(), ExperimentError> {
                match self {
                    $(Self::$variant(p) => run_printing(p, out, fresh).map(drop),)+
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
