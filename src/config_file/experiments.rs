//! Files of the library's experiments ([`crate::experiments`], [`crate::analysis`]):
//! `kind = "ego_leader"`, `"beacon_loss"`, `"string_stability"` and `"exhaustive"`.
//!
//! Every field of the experiment's parameters is a top-level key with the same name,
//! meaning and default ([`EgoLeaderParams`]: `seed`, `config`; [`BeaconLossParams`]: `n`,
//! `seeds`; [`StringStabilityParams`]: `configs`, `amplitude_kmh`, `duration_s`, `points`;
//! [`ExhaustiveParams`]: `n`, `alphabet`, `limit`, `threads`, `chunk`, `top`, `sample`,
//! `seed`, `comm`, `fresh`, `no_sim`, `refine`, `refine_starts`), next to `kind` and
//! `name` (default: the file name; the output folder is `results/<name>/`). `mixplat run`
//! runs them ([`run_ego_leader`](crate::experiments::run_ego_leader),
//! [`run_beacon_loss`](crate::experiments::run_beacon_loss),
//! [`stability_report::run`](crate::experiments::stability_report::run),
//! [`exhaustive::run`](crate::experiments::exhaustive::run)); `--seed` overrides the `seed`
//! of an `ego_leader` or `exhaustive` file.
//!
//! ```
//! use mixplat::config_file::{parse_str, ScenarioFile};
//! use mixplat::experiments::ExperimentParams;
//!
//! let file = parse_str("kind = \"beacon_loss\"\nn = 4\nseeds = 2\n", "bl.toml")?;
//! let ScenarioFile::Named(exp) = &file else { panic!("a named experiment") };
//! assert_eq!(exp.name, "bl");
//! let ExperimentParams::BeaconLoss(p) = &exp.params else { panic!("beacon_loss") };
//! assert_eq!((p.n, p.seeds), (4, 2));
//!
//! let err = parse_str("kind = \"beacon_loss\"\nseed = 3\n", "bad.toml").unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "bad.toml:2:1: unknown key `seed` (did you mean `seeds`?)"
//! );
//! let err = parse_str("kind = \"beacon_loss\"\nn = 40\n", "bad.toml").unwrap_err();
//! assert!(err.to_string().starts_with("bad.toml:2:5: invalid `n` = 40: expected 3..=12"));
//! # Ok::<(), mixplat::config_file::ConfigFileError>(())
//! ```

use serde::Deserialize;
use sim_core::FieldError;

use super::{file_header, position_of, ConfigFileError, Doc, FileKind};
use crate::experiments::exhaustive::ExhaustiveParams;
use crate::experiments::stability_report::StringStabilityParams;
use crate::experiments::{beacon_loss, BeaconLossParams, EgoLeaderParams, ExperimentParams};

/// Keys of an experiment-of-the-library file that are not parameter fields.
const NAMED_KEYS: [&str; 2] = ["kind", "name"];

/// A `kind = "ego_leader"`, `"beacon_loss"`, `"string_stability"` or `"exhaustive"` file,
/// validated: ready for the experiment's run function.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedExperiment {
    /// Its name (the default output folder is `results/<name>/`).
    pub name: String,
    /// The experiment and its parameters.
    pub params: ExperimentParams,
}

impl NamedExperiment {
    /// The file's `kind`.
    pub fn kind(&self) -> FileKind {
        match self.params {
            ExperimentParams::EgoLeader(_) => FileKind::EgoLeader,
            ExperimentParams::BeaconLoss(_) => FileKind::BeaconLoss,
            ExperimentParams::StringStability(_) => FileKind::StringStability,
            ExperimentParams::Exhaustive(_) => FileKind::Exhaustive,
        }
    }

    /// One paragraph for `mixplat validate`.
    pub fn describe(&self) -> String {
        match &self.params {
            ExperimentParams::EgoLeader(p) => format!(
                "ego_leader experiment `{}`: {}, sinusoidal, seed {}, with and without the \
                 egoLeader election; writes gaps.csv, gaps.svg",
                self.name, p.config, p.seed
            ),
            ExperimentParams::BeaconLoss(p) => format!(
                "beacon_loss experiment `{}`: N = {}, an ideal-channel study of 3^{} \
                 configurations × {scenarios} scenarios, then {picks} configurations × \
                 {scenarios} scenarios × {channels} channels × {} seeds = {} runs; writes \
                 runs.csv, summary.csv, figure_beacon_loss.svg",
                self.name,
                p.n,
                p.n - 1,
                p.seeds,
                beacon_loss::runs_per_seed() as u64 * p.seeds,
                scenarios = beacon_loss::SCENARIO_COUNT,
                picks = beacon_loss::PICKS,
                channels = beacon_loss::channel_count(),
            ),
            ExperimentParams::StringStability(p) => format!(
                "string_stability report `{}`: {} configurations, {} frequencies in \
                 [{}, {}] rad/s, a {} km/h sinusoid simulated for {} s; writes one SVG per \
                 configuration",
                self.name,
                p.configs.len(),
                p.points,
                crate::experiments::stability_report::OMEGA_MIN,
                crate::experiments::stability_report::OMEGA_MAX,
                p.amplitude_kmh,
                p.duration_s
            ),
            ExperimentParams::Exhaustive(p) => {
                format!(
                "exhaustive screen `{}`: N = {} over {{{}}}{}, top {} by predicted Δa and Δd{}; \
                 resumable checkpoint every {} configurations",
                self.name,
                p.n,
                p.alphabet,
                p.limit
                    .map(|l| format!(" (first {l} configurations)"))
                    .unwrap_or_default(),
                p.top,
                if p.no_sim {
                    String::new()
                } else {
                    format!(", simulated with a {}-configuration random sample", p.sample)
                },
                p.chunk
            )
            }
        }
    }
}

/// The file as a complete file (every parameter spelled out), which loads back to the
/// same [`NamedExperiment`].
pub fn named_to_toml(exp: &NamedExperiment) -> Result<String, toml::ser::Error> {
    let params = match &exp.params {
        ExperimentParams::EgoLeader(p) => toml::Table::try_from(p)?,
        ExperimentParams::BeaconLoss(p) => toml::Table::try_from(p)?,
        ExperimentParams::StringStability(p) => toml::Table::try_from(p)?,
        ExperimentParams::Exhaustive(p) => toml::Table::try_from(p)?,
    };
    let mut out = file_header(exp.kind(), &exp.name)?;
    out.extend(params);
    toml::to_string(&out)
}

/// The file-level keys.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedKeys {
    #[allow(dead_code)]
    kind: FileKind,
    name: Option<String>,
}

impl<'a> Doc<'a> {
    /// A parameter error at the parameter's key.
    fn param_error(&self, e: FieldError) -> ConfigFileError {
        ConfigFileError::Param {
            at: self.at(position_of(self.root, &e.path).map(|(at, _)| at)),
            key: e.path.to_string(),
            message: e.to_string(),
            source: Box::new(e),
        }
    }

    pub(super) fn named_experiment(
        &self,
        kind: FileKind,
        default_name: String,
    ) -> Result<NamedExperiment, ConfigFileError> {
        let keys: NamedKeys = self.de(self.root_subset(|k| NAMED_KEYS.contains(&k)), &[])?;
        let rest = self.root_subset(|k| !NAMED_KEYS.contains(&k));
        let params = match kind {
            FileKind::EgoLeader => {
                ExperimentParams::EgoLeader(self.de::<EgoLeaderParams>(rest, &NAMED_KEYS)?)
            }
            FileKind::BeaconLoss => {
                ExperimentParams::BeaconLoss(self.de::<BeaconLossParams>(rest, &NAMED_KEYS)?)
            }
            FileKind::StringStability => ExperimentParams::StringStability(
                self.de::<StringStabilityParams>(rest, &NAMED_KEYS)?,
            ),
            FileKind::Exhaustive => {
                ExperimentParams::Exhaustive(self.de::<ExhaustiveParams>(rest, &NAMED_KEYS)?)
            }
            other => {
                return Err(self.invalid(
                    "kind",
                    format!("{other:?} is not an experiment of the library"),
                ))
            }
        };
        params.validate().map_err(|e| self.param_error(e))?;
        Ok(NamedExperiment {
            name: self.name(keys.name, default_name)?,
            params,
        })
    }
}
