//! Files of the library's experiments ([`crate::experiments`]): a `kind` of the
//! registry ([`crate::experiments::KINDS`]: `"ego_leader"`, `"beacon_loss"`,
//! `"string_stability"`, `"exhaustive"`, `"worst_cases"`).
//!
//! Every field of the experiment's parameters is a top-level key with the same name,
//! meaning and default ([`EgoLeaderParams`]: `seed`, `config`;
//! [`BeaconLossParams`](crate::experiments::BeaconLossParams): `n`, `seeds`;
//! [`StringStabilityParams`](crate::experiments::stability_report::StringStabilityParams):
//! `configs`, `amplitude_kmh`, `duration_s`, `points`;
//! [`ExhaustiveParams`](crate::experiments::exhaustive::ExhaustiveParams): `n`,
//! `alphabet`, `limit`, `threads`, `chunk`, `top`, `sample`, `seed`, `comm`, `fresh`,
//! `no_sim`, `refine`, `refine_starts`;
//! [`WorstCasesParams`](crate::experiments::worst_cases::WorstCasesParams): `scenarios`,
//! `n`, `alphabets`, `sample`, `exhaustive_max`, `seed`, `seeds`, `chunk_size`), next to
//! `kind` and
//! `name` (default: the file name; the output folder is `results/<name>/`). `mixplat run`
//! runs them ([`ExperimentParams::run_printing`]); `--seed` overrides the `seed` of an
//! experiment that has one ([`crate::experiments::Experiment::set_seed`]).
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
use toml::de::ValueDeserializer;

use super::{file_header, position_of, ConfigFileError, Doc, FileKind};
#[cfg(doc)]
use crate::experiments::EgoLeaderParams;
use crate::experiments::ExperimentParams;

/// Keys of an experiment-of-the-library file that are not parameter fields.
const NAMED_KEYS: [&str; 2] = ["kind", "name"];

/// A file of one of the library's experiments, validated: ready for its run.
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
        FileKind::Experiment(self.params.kind())
    }

    /// One paragraph for `mixplat validate`.
    pub fn describe(&self) -> String {
        self.params.describe(&self.name)
    }
}

/// The file as a complete file (every parameter spelled out), which loads back to the
/// same [`NamedExperiment`].
pub fn named_to_toml(exp: &NamedExperiment) -> Result<String, toml::ser::Error> {
    let params = toml::Table::try_from(&exp.params)?;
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
        kind: &str,
        default_name: String,
    ) -> Result<NamedExperiment, ConfigFileError> {
        let keys: NamedKeys = self.de(self.root_subset(|k| NAMED_KEYS.contains(&k)), &[])?;
        let rest = self.root_subset(|k| !NAMED_KEYS.contains(&k));
        let params = ExperimentParams::deserialize_kind(kind, ValueDeserializer::from(rest))
            .ok_or_else(|| {
                self.invalid(
                    "kind",
                    format!("`{kind}` is not an experiment of the library"),
                )
            })?
            .map_err(|e| self.de_error(&e, &NAMED_KEYS))?;
        params.validate().map_err(|e| self.param_error(e))?;
        Ok(NamedExperiment {
            name: self.name(keys.name, default_name)?,
            params,
        })
    }
}
