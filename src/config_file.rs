//! TOML experiment and campaign files: what the `mixplat` binary reads.
//!
//! A file is either one **experiment** (`kind = "sinusoidal"` or `kind = "braking"`: one
//! set-up, a list of configurations, run by `mixplat run`) or a **campaign**
//! (`kind = "campaign"`: a parameter grid × seeds on the [`crate::campaign::sweep`] engine, run by
//! `mixplat sweep`), or a ring-road file (`kind = "ring"`: one ring run;
//! `kind = "ring_campaign"`: a ring grid on the ring campaign engine; see [`ring`]), or
//! one of the library's experiments (a kind of the registry [`crate::experiments::KINDS`]:
//! `kind = "ego_leader"`, `"beacon_loss"`, `"string_stability"`, `"exhaustive"`,
//! `"worst_cases"`: the parameters of [`crate::experiments`], run by `mixplat run`; see
//! [`experiments`]).
//!
//! Every [`PlatoonSetup`] field is a top-level key of both kinds of file, with the same
//! name, meaning and default (`cruise_speed_kmh`, `dt_s`, `election`, `seed`, the tables
//! `[powertrain]`, `[controllers.acc]`, `[controllers.ploeg]`, …, `[comm]`,
//! `[channel.loss]`, `[channel.delay]`); only the manoeuvre parameters move: an
//! experiment has them in `[scenario]` (the [`SinusoidalParams`] or [`BrakingParams`] of
//! its kind), a campaign in `[sinusoidal]` and `[braking]`.
//!
//! Experiment keys (besides the set-up): `configs = ["-PLP", …]` **or** `n` and
//! `alphabet` (every configuration of N over the alphabet; default N = 4 over `PLG`),
//! `name` (default: the file name; the output folder is `results/<name>/`) and
//! `[output]` ([`OutputSpec`]). An experiment's `[scenario]` may also set
//! `leader_profile = "profile.csv"`: V0 follows that CSV ([`crate::platoon::profile`]; the path is
//! relative to the file's folder) from `start_s` on instead of the scenario's manoeuvre,
//! whose end rule still ends the run ([`PlatoonSetup::leader_profile`]). Campaign keys: `name`, `chunk_size` and `[grid]`
//! ([`CampaignGrid`]).
//!
//! ```
//! use mixplat::config_file::{parse_str, ScenarioFile};
//!
//! let file = parse_str(
//!     r#"
//! kind = "braking"
//! configs = ["-PLP", "-GGL"]
//! cruise_speed_kmh = 90
//! [scenario]
//! deceleration = 6.0
//! "#,
//!     "smoke.toml",
//! )?;
//! let ScenarioFile::Experiment(exp) = file else { panic!("an experiment") };
//! assert_eq!(exp.name, "smoke");
//! assert_eq!(exp.configs.len(), 2);
//! assert_eq!(exp.setup.cruise_speed_kmh, 90.0);
//!
//! let err = parse_str("kind = \"braking\"\nheadway_s = 1.0\n", "bad.toml").unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "bad.toml:2:1: unknown key `headway_s` (did you mean `controllers.acc.headway_s`?)"
//! );
//! # Ok::<(), mixplat::config_file::ConfigFileError>(())
//! ```
//!
//! [`run_experiment`] is `mixplat run`: its `configs.csv`, `vehicles.csv` and figure are
//! byte for byte those of the matching example (`scenarios/braking_4cars.toml` and
//! `braking_4cars`). A campaign runs on [`crate::campaign::sweep::run_sweep`]; once complete,
//! [`worst_cases_csv`] gives the study's worst cases per (group, alphabet)
//! (`scenarios/worst_cases.toml` reproduces the `worst_cases` example's `configs.csv`,
//! `vehicles.csv` and `worst_cases.csv`).
//!
//! Loading validates everything a run needs before anything runs or is written: TOML
//! syntax, unknown keys (with the key's dotted path and the nearest valid key), types,
//! every range [`PlatoonSetup::validate`] checks, the configurations, the beacon
//! offsets against N, and the size limits below. Errors carry the line and column.
//! [`ScenarioFile::to_toml`] writes a loaded file back with every key spelled out
//! (`mixplat validate --resolved`), a complete file that loads back to the same value.

use std::collections::BTreeSet;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sim_core::{FieldPath, PathSegment};
use toml::de::{DeArray, DeTable, DeValue, ValueDeserializer};
use toml::Spanned;
use vehicles::topology::{parse_alphabet, AllConfigurations};
use vehicles::{Configuration, ControllerKind};

use crate::campaign::sweep::{Sweep, SweepGroup, DEFAULT_CHUNK_SIZE};
use crate::campaign::CampaignError;
use crate::campaign::MAX_CAMPAIGN_JOBS;
use crate::error::SetupError;
use crate::experiments::worst_cases;
use crate::metrics::ConfigMetrics;
use crate::output;
use crate::platoon::profile::LeaderProfile;
use crate::platoon::scenario::{
    BrakingParams, CommMode, PlatoonSetup, Scenario, ScenarioKind, SinusoidalParams, MAX_VEHICLES,
};
use crate::platoon::study::{self, StudyResult};
use crate::platoon::PlatoonSimulation;

pub mod experiments;
pub mod overrides;
pub mod ring;
pub mod warnings;

pub use overrides::Override;

pub use experiments::{named_to_toml, NamedExperiment};
pub use warnings::{load_file_warned, load_file_warned_with, warnings};

pub use ring::{
    ring_to_toml, run_ring, RingFigure, RingFile, RingGrid, RingOutputSpec, RingRunOutcome,
    MAX_RING_JOBS, MAX_RING_VEHICLES,
};

/// Most configurations one experiment may run (larger sets belong in a campaign with
/// `grid.sample`).
pub const MAX_EXPERIMENT_CONFIGS: usize = 100_000;
/// Most control steps one run may take ((start_s + manoeuvre duration) / dt_s).
pub const MAX_STEPS_PER_RUN: f64 = 1.0e8;
/// Most configurations an experiment with `output.trace = true` may hold (one trace file
/// each).
pub const MAX_TRACED_CONFIGS: usize = 64;

/// Keys of an experiment file that are not [`PlatoonSetup`] fields.
const EXPERIMENT_KEYS: [&str; 7] = [
    "kind", "name", "configs", "n", "alphabet", "output", "scenario",
];
/// The `[scenario]` key of an experiment naming V0's custom speed profile (the
/// [`PlatoonSetup::leader_profile`] field).
const PROFILE_KEY: &str = "leader_profile";
/// Keys of a campaign file that are not [`PlatoonSetup`] fields.
const CAMPAIGN_KEYS: [&str; 6] = [
    "kind",
    "name",
    "chunk_size",
    "grid",
    "sinusoidal",
    "braking",
];

/// A position in a file: `file:line:column` (1-based), or just the file when the
/// problem has no single place (a default value, a missing key); a problem in an
/// override (see [`overrides`]) is placed at the override: `file: --set key=value`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file name as given (and `: --set key=value` for a problem in an override).
    pub file: String,
    /// 1-based line and column (in characters), if known (never in an override).
    pub line_column: Option<(usize, usize)>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_column {
            Some((l, c)) => write!(f, "{}:{l}:{c}", self.file),
            None => f.write_str(&self.file),
        }
    }
}

/// Most keys of a table an unknown key's message lists.
const MAX_LISTED_KEYS: usize = 12;

/// ` (did you mean `x`?)`, else for a key of a table its table's keys.
fn key_hint(key: &str, suggestion: &Option<String>, valid_here: &[String]) -> String {
    if suggestion.is_some() || !key.contains('.') || valid_here.is_empty() {
        return did_you_mean(suggestion);
    }
    if valid_here.len() > MAX_LISTED_KEYS {
        return String::new();
    }
    let listed: Vec<String> = valid_here.iter().map(|k| format!("`{k}`")).collect();
    format!(" (keys of this table: {})", listed.join(", "))
}

fn did_you_mean(s: &Option<String>) -> String {
    s.as_ref()
        .map_or_else(String::new, |s| format!(" (did you mean `{s}`?)"))
}

/// Why a file was rejected. Nothing ran and nothing was written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigFileError {
    /// The file could not be read.
    #[error("cannot read `{path}`: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML.
    #[error("{at}: TOML syntax error: {message}")]
    Syntax {
        /// Where.
        at: Location,
        /// The parser's message.
        message: String,
    },
    /// A key the schema does not have.
    #[error("{at}: unknown key `{key}`{}", key_hint(key, suggestion, valid_here))]
    UnknownKey {
        /// Where the key is.
        at: Location,
        /// Its dotted path, e.g. `controllers.acc.headway`.
        key: String,
        /// The nearest valid key (by edit distance), if one is close.
        suggestion: Option<String>,
        /// The keys the parser accepts in the key's table, in its order (empty when not
        /// known); listed in the message for a key of a table when none is close.
        valid_here: Box<[String]>,
    },
    /// A value of the wrong type, an unknown enum value, or a value the file's schema
    /// does not accept (empty configuration list, too many vehicles…).
    #[error("{at}: `{key}`: {message}{}", did_you_mean(suggestion))]
    InvalidValue {
        /// Where the value is.
        at: Location,
        /// Its dotted path.
        key: String,
        /// What is wrong and what is accepted.
        message: String,
        /// The nearest valid value, if one is close.
        suggestion: Option<String>,
    },
    /// A value outside the range [`PlatoonSetup::validate`] (or the simulation's set-up)
    /// accepts; the message names the field and the allowed range.
    #[error("{at}: {message}")]
    OutOfRange {
        /// Where the value is (the file alone if the value is a default).
        at: Location,
        /// The dotted path in the file.
        key: String,
        /// `invalid `key` = value: expected range`, with the file's key path.
        message: String,
        /// The set-up's own error.
        #[source]
        source: Box<SetupError>,
    },
    /// A ring set-up value outside the range [`crate::ring::RingSetup::validate`] (or
    /// the ring's population) accepts; the message names the file's key and the range.
    #[error("{at}: {message}")]
    Ring {
        /// Where the value is (the file alone if the value is a default).
        at: Location,
        /// The dotted path in the file.
        key: String,
        /// What is wrong, with the file's key path.
        message: String,
        /// The ring set-up's own error.
        #[source]
        source: Box<crate::SetupError>,
    },
    /// A parameter of one of the library's experiments ([`crate::experiments`]) outside
    /// its range; the message names the key and the allowed range.
    #[error("{at}: {message}")]
    Param {
        /// Where the value is (the file alone if the value is a default).
        at: Location,
        /// The key in the file.
        key: String,
        /// `invalid `key` = value: expected range`.
        message: String,
        /// The experiment's own error.
        #[source]
        source: Box<sim_core::FieldError>,
    },
    /// The top-level `kind` key is missing.
    #[error("{at}: missing top-level key `kind` (one of {})", kind_list())]
    MissingKind {
        /// The file.
        at: Location,
    },
    /// A feature the schema reserves but this version cannot run yet.
    #[error("{at}: {what} is not yet supported")]
    NotYetSupported {
        /// Where it is asked for.
        at: Location,
        /// What.
        what: String,
    },
    /// The campaign's job list was rejected by the sweep engine.
    #[error("{at}: {source}")]
    Campaign {
        /// The file.
        at: Location,
        /// The sweep engine's error.
        #[source]
        source: Box<CampaignError>,
    },
    /// An override ([`Override`]) that is not `KEY=VALUE`, or whose key path cannot be
    /// set in the file.
    #[error("{given_as}: {message}")]
    Override {
        /// The override as given (`--set warmup_s`).
        given_as: String,
        /// What is wrong.
        message: String,
    },
    /// Several problems of one file, one per line of the message: the first is what
    /// stopped reading it, each next one was found with the lines of the ones before
    /// it left out ([`parse_str`]).
    #[error("{}", join_lines(.0))]
    Several(Vec<ConfigFileError>),
}

fn join_lines(errors: &[ConfigFileError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

impl ConfigFileError {
    /// Where in a file the error is, if it names a place (the first error's, for
    /// [`ConfigFileError::Several`]).
    pub fn location(&self) -> Option<&Location> {
        match self {
            Self::Read { .. } | Self::Override { .. } => None,
            Self::Syntax { at, .. }
            | Self::UnknownKey { at, .. }
            | Self::InvalidValue { at, .. }
            | Self::OutOfRange { at, .. }
            | Self::Ring { at, .. }
            | Self::Param { at, .. }
            | Self::MissingKind { at }
            | Self::NotYetSupported { at, .. }
            | Self::Campaign { at, .. } => Some(at),
            Self::Several(errors) => errors.first().and_then(Self::location),
        }
    }

    /// The errors it holds: itself, or each of [`ConfigFileError::Several`].
    pub fn all(&self) -> &[ConfigFileError] {
        match self {
            Self::Several(errors) => errors,
            one => std::slice::from_ref(one),
        }
    }
}

/// `PlatoonSetup::record_trace`: the in-memory trace of a library run, which a file
/// cannot use (`[output] trace` writes one); not a key of a file.
const INERT_TRACE_KEY: &str = "record_trace";

/// Most problems [`parse_str`] reports for one file.
pub const MAX_REPORTED_ERRORS: usize = 20;

/// Which outputs `mixplat run` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// `configs.csv` and `vehicles.csv` (docs/model.md, *Outputs*). Default true.
    pub csv: bool,
    /// The study's figure `figure_<scenario>_n<N>.svg`. Default true.
    pub svg: bool,
    /// A per-step trace CSV per configuration, `trace_<config>.csv` (columns
    /// `time_s,vehicle,lane,x,v,a,u,gap`, see [`crate::output::trace`]), streamed to disk.
    /// Default false; at most [`MAX_TRACED_CONFIGS`] configurations.
    pub trace: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            csv: true,
            svg: true,
            trace: false,
        }
    }
}

/// The top-level `kind` of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FileKind {
    /// A sinusoidal single-platoon experiment.
    Sinusoidal,
    /// A braking single-platoon experiment.
    Braking,
    /// A campaign of single-platoon experiments (`[grid]`).
    Campaign,
    /// One ring-road run (see `docs/model.md`, *Ring road*).
    Ring,
    /// A ring-road campaign (`[grid]` of densities, compositions, N, R, seeds).
    RingCampaign,
    /// One of the library's experiments: its [`crate::experiments::Experiment::KIND`]
    /// (one of [`crate::experiments::KINDS`]).
    Experiment(&'static str),
}

/// The kinds of the file-level schemas, before the library's experiments.
const SCHEMA_KINDS: [(&str, FileKind); 5] = [
    ("sinusoidal", FileKind::Sinusoidal),
    ("braking", FileKind::Braking),
    ("campaign", FileKind::Campaign),
    ("ring", FileKind::Ring),
    ("ring_campaign", FileKind::RingCampaign),
];

impl FileKind {
    /// The `kind` value as written in a file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Experiment(kind) => kind,
            other => SCHEMA_KINDS
                .iter()
                .find(|(_, k)| *k == other)
                .map_or("", |(name, _)| name),
        }
    }

    /// Every `kind` a file may have, in order.
    fn all() -> &'static [&'static str] {
        static ALL: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
        ALL.get_or_init(|| {
            SCHEMA_KINDS
                .iter()
                .map(|(name, _)| *name)
                .chain(crate::experiments::KINDS.iter().copied())
                .collect()
        })
    }
}

/// `"sinusoidal", "braking", …`: every kind, quoted.
fn kind_list() -> String {
    FileKind::all()
        .iter()
        .map(|k| format!("\"{k}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Serialize for FileKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for FileKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        /// Reads the kind from a string, so that the deserializer places its errors.
        struct Kind;
        impl serde::de::Visitor<'_> for Kind {
            type Value = FileKind;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "one of {}", kind_list())
            }
            fn visit_str<E: serde::de::Error>(self, name: &str) -> Result<FileKind, E> {
                if let Some((_, kind)) = SCHEMA_KINDS.iter().find(|(k, _)| *k == name) {
                    return Ok(*kind);
                }
                crate::experiments::KINDS
                    .iter()
                    .find(|k| **k == name)
                    .map(|k| FileKind::Experiment(k))
                    .ok_or_else(|| E::unknown_variant(name, FileKind::all()))
            }
        }
        d.deserialize_str(Kind)
    }
}

/// The parameter grid of a campaign file (`[grid]`): one sweep group per
/// (scenario, seed, comm mode, election, N), in that nesting order (N innermost), each
/// group holding the union over `alphabets` of their configurations (first occurrence
/// kept), or the explicit `configs` of that N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CampaignGrid {
    /// Scenarios. Default `["sinusoidal", "braking"]`.
    pub scenarios: Vec<ScenarioKind>,
    /// Platoon sizes N (2..=[`MAX_VEHICLES`]). Default `[4]`.
    pub n: Vec<usize>,
    /// Follower alphabets. Default `["PLG"]`.
    pub alphabets: Vec<String>,
    /// Explicit configurations instead of `n` × `alphabets` (grouped by N in order of
    /// first appearance). Default none.
    pub configs: Option<Vec<String>>,
    /// Configurations drawn (seeded by the group's seed) when an alphabet has more than
    /// `exhaustive_max` configurations of N. Default 1000.
    pub sample: usize,
    /// Exhaustive when an alphabet has at most this many configurations of N.
    /// Default 10 000.
    pub exhaustive_max: u64,
    /// Master seeds (beacon phases and the random sample). Default: the file's `seed`.
    pub seeds: Option<Vec<u64>>,
    /// Communication presets. Default: the file's `comm.mode`.
    pub comm: Option<Vec<CommMode>>,
    /// egoLeader election on/off. Default: the file's `election`.
    pub election: Option<Vec<bool>>,
}

impl Default for CampaignGrid {
    fn default() -> Self {
        Self {
            scenarios: vec![ScenarioKind::Sinusoidal, ScenarioKind::Braking],
            n: vec![4],
            alphabets: vec!["PLG".into()],
            configs: None,
            sample: 1000,
            exhaustive_max: 10_000,
            seeds: None,
            comm: None,
            election: None,
        }
    }
}

/// One single-platoon experiment, validated: ready for [`run_experiment`].
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// Its name (the default output folder is `results/<name>/`).
    pub name: String,
    /// The set-up of every run.
    pub setup: PlatoonSetup,
    /// The configurations, all of one N, in output order.
    pub configs: Vec<Configuration>,
    /// What to write.
    pub output: OutputSpec,
}

/// A campaign, validated: a [`Sweep`] ready for [`crate::campaign::sweep::run_sweep`].
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    /// Its name (the default output folder is `results/<name>/`).
    pub name: String,
    /// The job list, with the worst-case table it reports
    /// ([`Sweep::worst_cases`]: what [`worst_cases_csv`] reports, in group order, with
    /// `seed,comm,election` columns when the grid varies them).
    pub sweep: Sweep,
    /// The grid as resolved: `scenarios` and `n` without repeats, `seeds`, `comm` and
    /// `election` filled in (from the file's `seed`, `comm.mode` and `election` when not
    /// given). What [`campaign_to_toml`] writes.
    pub grid: CampaignGrid,
}

pub use crate::experiments::worst_cases::{Selection, WorstCaseReport};

/// (N, jobs, per-alphabet selections) of one planned group.
type Planned = (
    usize,
    Vec<Configuration>,
    Vec<(String, BTreeSet<Configuration>)>,
);

/// A loaded file.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
#[allow(clippy::large_enum_variant)] // built once per command
pub enum ScenarioFile {
    /// `kind = "sinusoidal"` or `"braking"`.
    Experiment(Experiment),
    /// `kind = "campaign"`.
    Campaign(Campaign),
    /// `kind = "ring"` or `"ring_campaign"`.
    Ring(RingFile),
    /// `kind = "ego_leader"`, `"beacon_loss"`, `"string_stability"` or `"exhaustive"`:
    /// one of the library's experiments.
    Named(NamedExperiment),
}

impl ScenarioFile {
    /// The file's name.
    pub fn name(&self) -> &str {
        match self {
            Self::Experiment(e) => &e.name,
            Self::Campaign(c) => &c.name,
            Self::Ring(r) => &r.name,
            Self::Named(e) => &e.name,
        }
    }

    /// `results/<name>/`.
    pub fn default_out_dir(&self) -> PathBuf {
        PathBuf::from("results").join(self.name())
    }

    /// The job list `mixplat sweep` runs: a campaign's sweep, or an experiment as a
    /// one-group sweep. A ring file has no single-platoon sweep ([`CampaignError::Empty`]);
    /// it runs with [`run_ring`]; neither has a [`NamedExperiment`] (it runs with its
    /// experiment's `run_…` function).
    pub fn into_sweep(self) -> Result<Sweep, CampaignError> {
        match self {
            Self::Ring(_) | Self::Named(_) => Err(CampaignError::Empty),
            Self::Campaign(c) => Ok(c.sweep),
            Self::Experiment(e) => Sweep::new(
                vec![SweepGroup::new(e.setup, e.configs)],
                DEFAULT_CHUNK_SIZE,
            ),
        }
    }

    /// A one-paragraph description (what `mixplat validate` prints).
    pub fn describe(&self) -> String {
        match self {
            Self::Experiment(e) => format!(
                "{} experiment `{}`: {} configuration{} of N = {}, seed {}, comm {:?}, outputs: {}",
                e.setup.scenario.kind(),
                e.name,
                e.configs.len(),
                if e.configs.len() == 1 { "" } else { "s" },
                e.configs[0].len(),
                e.setup.seed,
                e.setup.comm.mode,
                [
                    ("csv", e.output.csv),
                    ("svg", e.output.svg),
                    ("trace", e.output.trace)
                ]
                .iter()
                .filter(|(_, on)| *on)
                .map(|(s, _)| *s)
                .collect::<Vec<_>>()
                .join(", ")
            ),
            Self::Campaign(c) => format!(
                "campaign `{}`: {} jobs in {} groups, {} chunks of {}",
                c.name,
                c.sweep.job_count(),
                c.sweep.groups().len(),
                c.sweep.chunk_count(),
                c.sweep.chunk_size()
            ),
            Self::Ring(r) => r.describe(),
            Self::Named(e) => e.describe(),
        }
    }

    /// The file with every key spelled out (what `mixplat validate --resolved` prints): a
    /// complete file that loads back to the same value ([`experiment_to_toml`],
    /// [`campaign_to_toml`], [`ring_to_toml`], [`named_to_toml`]).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        match self {
            Self::Experiment(e) => experiment_to_toml(e),
            Self::Campaign(c) => campaign_to_toml(c),
            Self::Ring(r) => ring_to_toml(r),
            Self::Named(e) => named_to_toml(e),
        }
    }
}

/// Reads and validates a file (see the module docs).
pub fn load_file(path: &Path) -> Result<ScenarioFile, ConfigFileError> {
    load_file_with(path, &[])
}

/// Reads a file, applies `overrides` to it ([`overrides`]) and validates the result.
pub fn load_file_with(
    path: &Path,
    overrides: &[Override],
) -> Result<ScenarioFile, ConfigFileError> {
    let text = read_text(path)?;
    parse_str_with(&text, &path.display().to_string(), overrides)
}

/// The text of a file.
fn read_text(path: &Path) -> Result<String, ConfigFileError> {
    std::fs::read_to_string(path).map_err(|source| ConfigFileError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Parses and validates the text of a file; `file` names it in errors and gives the
/// default `name` (its stem).
///
/// Every problem of the file is reported at once (up to [`MAX_REPORTED_ERRORS`]): after
/// the first, the file is read again with the offending line left out (blanked, so the
/// other lines keep their numbers), and so on while each new problem names another
/// line. It stops at a syntax error, at a problem without a line (which may follow from
/// a line left out) and at a `[table]` header line. One problem is returned as itself,
/// more as [`ConfigFileError::Several`].
pub fn parse_str(text: &str, file: &str) -> Result<ScenarioFile, ConfigFileError> {
    parse_str_with(text, file, &[])
}

/// As [`parse_str`], with `overrides` applied to the document before it is validated
/// ([`overrides`]); a problem in an override names it instead of a line.
pub fn parse_str_with(
    text: &str,
    file: &str,
    overrides: &[Override],
) -> Result<ScenarioFile, ConfigFileError> {
    let first = match parse_once(text, file, overrides) {
        Ok(parsed) => return Ok(parsed),
        Err(e) => e,
    };
    let mut errors = vec![first];
    let mut text = text.to_owned();
    let mut left_out = Vec::new();
    while errors.len() < MAX_REPORTED_ERRORS {
        let last = &errors[errors.len() - 1];
        if matches!(last, ConfigFileError::Syntax { .. }) {
            break;
        }
        let Some((line, _)) = last.location().and_then(|l| l.line_column) else {
            break;
        };
        if left_out.contains(&line) {
            break;
        }
        let Some(blanked) = blank_line(&text, line) else {
            break;
        };
        left_out.push(line);
        text = blanked;
        match parse_once(&text, file, overrides) {
            Ok(_) => break,
            Err(e) => {
                // a problem at a line left out or at a `[table]` header, without a line, or
                // saying what an earlier one said, may come from a line left out
                let line = e.location().and_then(|l| l.line_column).map(|(l, _)| l);
                let own_line =
                    line.is_some_and(|l| !left_out.contains(&l) && blank_line(&text, l).is_some());
                let syntax = matches!(e, ConfigFileError::Syntax { .. });
                let said = |x: &ConfigFileError| without_location(x) == without_location(&e);
                if !own_line || syntax || errors.iter().any(said) {
                    break;
                }
                errors.push(e);
            }
        }
    }
    if errors.len() == 1 {
        Err(errors.remove(0))
    } else {
        Err(ConfigFileError::Several(errors))
    }
}

/// An error's message without its `file:line:col: ` prefix.
fn without_location(e: &ConfigFileError) -> String {
    let text = e.to_string();
    match e.location() {
        Some(at) => text
            .strip_prefix(&format!("{at}: "))
            .unwrap_or(&text)
            .to_owned(),
        None => text,
    }
}

/// `text` with line `line` (1-based) replaced by spaces, `None` if there is no such line
/// or it is a `[table]` header (leaving it out would move its keys to another table).
fn blank_line(text: &str, line: usize) -> Option<String> {
    let mut out = String::with_capacity(text.len());
    let mut found = false;
    for (k, l) in text.split_inclusive('\n').enumerate() {
        if k + 1 == line {
            if l.trim_start().starts_with('[') {
                return None;
            }
            found = true;
            out.extend(
                l.chars()
                    .map(|c| if c == '\n' || c == '\r' { c } else { ' ' }),
            );
        } else {
            out.push_str(l);
        }
    }
    found.then_some(out)
}

/// The parsed text with the overrides (placed by `placed`, their texts `padded`)
/// applied.
fn document<'i>(
    text: &'i str,
    file: &str,
    placed: &overrides::Placed<'_>,
    padded: &'i [String],
) -> Result<Spanned<DeTable<'i>>, ConfigFileError> {
    let root = DeTable::parse(text).map_err(|e| ConfigFileError::Syntax {
        at: location(text, file, e.span().map(|s| s.start)),
        message: e.message().trim().to_owned(),
    })?;
    let span = root.span();
    let mut root = root.into_inner();
    for (o, padded) in placed.overrides().zip(padded) {
        overrides::apply(&mut root, o, padded).map_err(|e| match e {
            ConfigFileError::Override { given_as, message } => ConfigFileError::Override {
                given_as: format!("{file}: {given_as}"),
                message,
            },
            other => other,
        })?;
    }
    Ok(Spanned::new(span, root))
}

/// The text with `overrides` applied, as plain TOML: the document the loader validates
/// (`None` if it does not parse).
pub(crate) fn merged_document(text: &str, overrides: &[Override]) -> Option<toml::Table> {
    let placed = overrides::Placed::new(text.len(), overrides);
    let padded = placed.padded();
    let root = document(text, "", &placed, &padded).ok()?;
    let span = root.span();
    let value = Spanned::new(span, DeValue::Table(root.into_inner()));
    toml::Table::deserialize(ValueDeserializer::from(value)).ok()
}

/// One reading of a file with its overrides: the first problem stops it.
fn parse_once(
    text: &str,
    file: &str,
    overrides: &[Override],
) -> Result<ScenarioFile, ConfigFileError> {
    let placed = overrides::Placed::new(text.len(), overrides);
    let padded = placed.padded();
    let root = document(text, file, &placed, &padded)?;
    let root_span = root.span();
    let root = root.into_inner();
    let doc = Doc {
        text,
        file,
        root_span,
        root: &root,
        placed: &placed,
    };
    let kind_value =
        entry(doc.root, "kind").ok_or(ConfigFileError::MissingKind { at: doc.at(None) })?;
    let kind: FileKind = doc.de(kind_value.clone(), &[])?;
    let default_name = Path::new(file).file_stem().map_or_else(
        || "experiment".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    match kind {
        FileKind::Sinusoidal => doc
            .experiment(ScenarioKind::Sinusoidal, default_name)
            .map(ScenarioFile::Experiment),
        FileKind::Braking => doc
            .experiment(ScenarioKind::Braking, default_name)
            .map(ScenarioFile::Experiment),
        FileKind::Campaign => doc.campaign(default_name).map(ScenarioFile::Campaign),
        FileKind::Ring => doc.ring(default_name).map(ScenarioFile::Ring),
        FileKind::RingCampaign => doc.ring_campaign(default_name).map(ScenarioFile::Ring),
        FileKind::Experiment(kind) => doc
            .named_experiment(kind, default_name)
            .map(ScenarioFile::Named),
    }
}

/// The experiment-level keys of an experiment file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentKeys {
    #[allow(dead_code)]
    kind: FileKind,
    name: Option<String>,
    configs: Option<Vec<String>>,
    n: Option<usize>,
    alphabet: Option<String>,
    #[serde(default)]
    output: OutputSpec,
}

/// The campaign-level keys of a campaign file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignKeys {
    #[allow(dead_code)]
    kind: FileKind,
    name: Option<String>,
    #[serde(default = "default_chunk_size")]
    chunk_size: usize,
    #[serde(default)]
    grid: CampaignGrid,
}

fn default_chunk_size() -> usize {
    DEFAULT_CHUNK_SIZE
}

/// A parsed document (with its overrides applied) and its text, for error positions.
struct Doc<'a> {
    text: &'a str,
    file: &'a str,
    root_span: Range<usize>,
    root: &'a DeTable<'a>,
    /// Where the overrides' texts sit (past the end of `text`).
    placed: &'a overrides::Placed<'a>,
}

fn entry<'a, 'i>(table: &'a DeTable<'i>, key: &str) -> Option<&'a Spanned<DeValue<'i>>> {
    table
        .iter()
        .find(|(k, _)| k.get_ref().as_ref() == key)
        .map(|(_, v)| v)
}

fn location(text: &str, file: &str, offset: Option<usize>) -> Location {
    let line_column = offset.map(|o| {
        let o = o.min(text.len());
        let before = text.get(..o).unwrap_or(text);
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        (line, column)
    });
    Location {
        file: file.to_owned(),
        line_column,
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
}

/// The dotted path of the deepest key or value whose span contains `span` (a table
/// opened by a `[header]` has a span that does not cover its body, so every entry is
/// searched).
fn path_at(value: &DeValue<'_>, span: &Range<usize>, prefix: &str) -> Option<String> {
    match value {
        DeValue::Table(t) => {
            for (k, v) in t.iter() {
                let path = if prefix.is_empty() {
                    k.get_ref().to_string()
                } else {
                    format!("{prefix}.{}", k.get_ref())
                };
                if contains(&k.span(), span) {
                    return Some(path);
                }
                if let Some(p) = path_at(v.get_ref(), span, &path) {
                    return Some(p);
                }
                if contains(&v.span(), span) {
                    return Some(path);
                }
            }
            None
        }
        DeValue::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                let path = format!("{prefix}[{i}]");
                if let Some(p) = path_at(v.get_ref(), span, &path) {
                    return Some(p);
                }
                if contains(&v.span(), span) {
                    return Some(path);
                }
            }
            None
        }
        _ => None,
    }
}

/// The byte offset of the value at `path` (table keys and array indices, as a
/// [`sim_core::FieldError`] names a field) and `true`, or of the deepest enclosing key
/// written in the file and `false` when the value itself is a default; `None` if not even
/// the first key is written.
fn position_of(root: &DeTable<'_>, path: &FieldPath) -> Option<(usize, bool)> {
    let segments = path.segments();
    let mut table: Option<&DeTable<'_>> = Some(root);
    let mut array: Option<&DeArray<'_>> = None;
    let mut at = None;
    for (i, segment) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        let value = match (*segment, table, array) {
            (PathSegment::Key(key), Some(t), _) => {
                let Some((k, v)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
                    break;
                };
                at = Some(if last {
                    (v.span().start, true)
                } else {
                    (k.span().start, false)
                });
                v
            }
            (PathSegment::Index(j), _, Some(a)) => {
                let Some(v) = a.get(j) else { break };
                at = Some((v.span().start, last));
                v
            }
            _ => break,
        };
        (table, array) = match value.get_ref() {
            DeValue::Table(t) => (Some(t), None),
            DeValue::Array(a) => (None, Some(a)),
            _ => (None, None),
        };
    }
    at
}

/// The span of the value (or the nearest present ancestor table) at a dotted path.
fn span_of(root: &DeTable<'_>, dotted: &str) -> Option<(Range<usize>, bool)> {
    let mut table = root;
    let mut found = None;
    let parts: Vec<&str> = dotted.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *part)?;
        let last = i + 1 == parts.len();
        found = Some((if last { v.span() } else { k.span() }, last));
        match v.get_ref() {
            DeValue::Table(t) if !last => table = t,
            _ if !last => return found.map(|(s, _)| (s, false)),
            _ => {}
        }
    }
    found
}

/// A serde message in a user's words: Rust's type names (`usize`, `f64`,
/// `struct BrakingParams`, `a sequence`) become what a file writes (a whole number, a
/// number, a table, a list).
fn plain_words(message: &str) -> String {
    // names of several words first, so that `a sequence` does not become `a a list`
    const PHRASES: [(&str, &str); 5] = [
        ("a sequence", "a list [..]"),
        ("a map", "a table"),
        ("a borrowed string", "a string"),
        ("a tuple of size 2", "a pair [a, b]"),
        ("a tuple", "a list [..]"),
    ];
    const WORDS: [(&str, &str); 11] = [
        ("usize", "a whole number ≥ 0"),
        ("u64", "a whole number ≥ 0"),
        ("u32", "a whole number ≥ 0"),
        ("u16", "a whole number ≥ 0"),
        ("u8", "a whole number ≥ 0"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
        ("f64", "a number"),
        ("f32", "a number"),
        ("sequence", "a list"),
        ("map", "a table"),
    ];
    let mut text = message.to_owned();
    for (rust, plain) in PHRASES {
        text = text.replace(rust, plain);
    }
    let mut out = String::with_capacity(text.len());
    let mut words = text.split(' ');
    let mut first = true;
    while let Some(word) = words.next() {
        if !first {
            out.push(' ');
        }
        first = false;
        let bare = word.trim_end_matches([',', ';', ':']);
        let tail = &word[bare.len()..];
        // `struct X` / `enum X`: the table, or one of the names, X stands for
        if bare == "struct" || bare == "enum" {
            if let Some(name) = words.next() {
                let name_bare = name.trim_end_matches([',', ';', ':']);
                out.push_str(if bare == "struct" {
                    "a table"
                } else {
                    "one of its names"
                });
                out.push_str(&name[name_bare.len()..]);
                continue;
            }
        }
        match WORDS.iter().find(|(rust, _)| *rust == bare) {
            Some((_, plain)) => {
                out.push_str(plain);
                out.push_str(tail);
            }
            None => out.push_str(word),
        }
    }
    out
}

/// Backticked words of a serde message, in order.
fn backticked(message: &str) -> Vec<&str> {
    message.split('`').skip(1).step_by(2).collect()
}

/// Levenshtein distance (in characters).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The candidate nearest to `word`, if close enough to be a plausible typo.
fn nearest<'c>(word: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<String> {
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| {
            // a prefix of a longer name (`gilbert` for `gilbert_elliott`) is a near miss
            let prefix = word.chars().count() >= 3 && c.starts_with(word);
            (if prefix { 1 } else { edit_distance(word, c) }, c)
        })
        .filter(|(d, c)| *d <= limit && *c != word)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.to_owned())
}

/// Every key path of a default experiment file's set-up (for did-you-mean across tables).
fn all_key_paths() -> Vec<String> {
    fn walk(prefix: &str, value: &toml::Value, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = value {
            for (k, v) in t {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                walk(&path, v, out);
                out.push(path);
            }
        }
    }
    let mut out = Vec::new();
    for kind in [ScenarioKind::Sinusoidal, ScenarioKind::Braking] {
        if let Ok(v) = toml::Value::try_from(PlatoonSetup::new(kind)) {
            walk("", &v, &mut out);
        }
    }
    for k in EXPERIMENT_KEYS.iter().chain(&CAMPAIGN_KEYS) {
        out.push((*k).to_owned());
    }
    if let Ok(v) = toml::Value::try_from(OutputSpec::default()) {
        walk("output", &v, &mut out);
    }
    if let Ok(v) = toml::Value::try_from(CampaignGrid::default()) {
        walk("grid", &v, &mut out);
    }
    for g in ["configs", "seeds", "comm", "election"] {
        out.push(format!("grid.{g}"));
    }
    out.push(format!("scenario.{PROFILE_KEY}"));
    out.retain(|p| p != "scenario.kind" && p != INERT_TRACE_KEY);
    out.sort();
    out.dedup();
    out
}

/// The nearest key anywhere in the schema whose last component is close to `word`.
fn nearest_anywhere(word: &str) -> Option<String> {
    let paths = all_key_paths();
    let limit = (word.chars().count() / 3).max(2);
    paths
        .iter()
        .map(|p| {
            let last = p.rsplit('.').next().unwrap_or(p);
            (edit_distance(word, last), p)
        })
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, p)| (*d, p.len()))
        .map(|(_, p)| p.clone())
}

impl<'a> Doc<'a> {
    fn at(&self, offset: Option<usize>) -> Location {
        match offset.and_then(|o| self.placed.at(o)) {
            Some(o) => Location {
                file: format!("{}: {}", self.file, o.given_as()),
                line_column: None,
            },
            None => location(self.text, self.file, offset),
        }
    }

    /// Deserializes `T` from a value of the document; errors are made friendly.
    /// `extra` lists keys valid next to the value's fields that `T` does not know
    /// (offered as did-you-mean candidates at the top level).
    fn de<T: Deserialize<'a>>(
        &self,
        value: Spanned<DeValue<'a>>,
        extra: &[&str],
    ) -> Result<T, ConfigFileError> {
        T::deserialize(ValueDeserializer::from(value)).map_err(|e| self.de_error(&e, extra))
    }

    /// A sub-table of the root holding the entries whose key passes `keep`.
    fn root_subset(&self, keep: impl Fn(&str) -> bool) -> Spanned<DeValue<'a>> {
        let mut t = DeTable::new();
        for (k, v) in self.root.iter() {
            if keep(k.get_ref()) {
                t.insert(k.clone(), v.clone());
            }
        }
        Spanned::new(self.root_span.clone(), DeValue::Table(t))
    }

    fn de_error(&self, e: &toml::de::Error, extra: &[&str]) -> ConfigFileError {
        let span = e.span();
        let mut key = span
            .as_ref()
            .and_then(|span| path_at(&DeValue::Table(self.root.clone()), span, ""))
            .unwrap_or_default();
        let mut at = self.at(span.as_ref().map(|s| s.start));
        let message = plain_words(e.message().trim());
        let words = backticked(&message);
        if key.is_empty() {
            // a message without a place that names a key of the document (a value a
            // table's own check refused): the key's place
            if let Some((w, start)) = words.iter().find_map(|w| match span_of(self.root, w) {
                Some((span, true)) => Some((*w, span.start)),
                _ => None,
            }) {
                key = w.to_owned();
                at = self.at(Some(start));
            }
        }
        if message.starts_with("unknown field") && !words.is_empty() {
            let unknown = words[0];
            let mut candidates: Vec<&str> = words[1..].to_vec();
            if !key.contains('.') && !key.ends_with(unknown) {
                // an unknown top-level key: the file-level keys are valid too
                candidates.extend_from_slice(extra);
            }
            if key.rsplit('.').next() != Some(unknown) {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(unknown);
            } else if !key.contains('.') {
                candidates.extend_from_slice(extra);
            }
            let nested = key.contains('.');
            let suggestion = if key == "scenario.kind" {
                Some("kind".to_owned()) // the top-level key
            } else if nested && !candidates.is_empty() {
                // a key of a table: one of that table's keys, else a key of another table
                // of nearly that name (`scenario.headway_s`: `controllers.acc.headway_s`),
                // but not for a guess of a letter or two (`channel.loss.p` is not `n`)
                nearest(unknown, candidates.iter().copied()).or_else(|| {
                    (unknown.chars().count() >= 3)
                        .then(|| nearest_anywhere(unknown))
                        .flatten()
                })
            } else {
                nearest(unknown, candidates.iter().copied()).or_else(|| nearest_anywhere(unknown))
            };
            // serde places an unknown key at its table; one an override put in a table of
            // the file is the override's
            if let Some((span, true)) = span_of(self.root, &key) {
                if self.placed.at(span.start).is_some() {
                    at = self.at(Some(span.start));
                }
            }
            let mut valid_here: Vec<String> = candidates.iter().map(|c| (*c).to_owned()).collect();
            // a tagged table (`[channel.loss]`, `[channel.delay]`): its tag is a key of it too
            if let Some((table, _)) = key.rsplit_once('.') {
                let tag = format!("{table}.model");
                if entry_path(self.root, &tag) && !valid_here.iter().any(|k| k == "model") {
                    valid_here.insert(0, "model".to_owned());
                }
            }
            return ConfigFileError::UnknownKey {
                at,
                key,
                suggestion,
                valid_here: valid_here.into(),
            };
        }
        let suggestion = if message.starts_with("unknown variant") && !words.is_empty() {
            nearest(words[0], words[1..].iter().copied())
        } else {
            None
        };
        ConfigFileError::InvalidValue {
            at,
            key: if key.is_empty() { "(file)".into() } else { key },
            message,
            suggestion,
        }
    }

    fn invalid(&self, key: &str, message: String) -> ConfigFileError {
        let at = self.at(span_of(self.root, key).map(|(s, _)| s.start));
        ConfigFileError::InvalidValue {
            at,
            key: key.to_owned(),
            message,
            suggestion: None,
        }
    }

    /// Maps a set-up error to the file's key path and position: the error's own path
    /// is the file's key, except that the manoeuvre's parameters (the set-up's
    /// `scenario`) live in `scenario_table` (`scenario`, or `braking` in a campaign).
    fn setup_error(&self, e: SetupError, scenario_table: &'static str) -> ConfigFileError {
        let (path, message) = match &e {
            SetupError::Field(f) => {
                let mut f = f.clone();
                if let [PathSegment::Key("scenario"), rest @ ..] = f.path.segments() {
                    f.path = std::iter::once(PathSegment::Key(scenario_table))
                        .chain(rest.iter().copied())
                        .collect();
                }
                (f.path.clone(), f.to_string())
            }
            SetupError::OffsetCount { given, needed } => (
                FieldPath::new("comm.offsets"),
                format!(
                    "invalid `comm.offsets`: {given} offsets given for {needed} vehicles: \
                     expected one per vehicle, V0 first"
                ),
            ),
            other => (FieldPath::default(), other.to_string()),
        };
        ConfigFileError::OutOfRange {
            at: self.at(position_of(self.root, &path).map(|(at, _)| at)),
            key: if path.is_empty() {
                "(file)".into()
            } else {
                path.to_string()
            },
            message,
            source: Box::new(e),
        }
    }

    /// The set-up keys of the root (everything but `file_keys`), as a [`PlatoonSetup`].
    fn base_setup(&self, file_keys: &[&str]) -> Result<PlatoonSetup, ConfigFileError> {
        if let Some(v) = entry(self.root, INERT_TRACE_KEY) {
            // a set-up field a file cannot use: its trace is kept in memory only
            return Err(ConfigFileError::UnknownKey {
                at: self.at(Some(v.span().start)),
                key: INERT_TRACE_KEY.into(),
                suggestion: Some("output.trace".into()),
                valid_here: Box::default(),
            });
        }
        if let Some(v) = entry(self.root, PROFILE_KEY) {
            // a set-up field, but a file gives it in `[scenario]`
            return Err(ConfigFileError::UnknownKey {
                at: self.at(Some(v.span().start)),
                key: PROFILE_KEY.into(),
                suggestion: Some(format!("scenario.{PROFILE_KEY}")),
                valid_here: Box::default(),
            });
        }
        let rest = self.root_subset(|k| !file_keys.contains(&k));
        self.de(rest, file_keys)
    }

    /// `[scenario] leader_profile`: a CSV file (see [`crate::platoon::profile`]) relative to the
    /// file's folder, or the profile's `[time_s, speed_mps]` points inline (as
    /// [`experiment_to_toml`] writes them).
    fn leader_profile(&self) -> Result<Option<LeaderProfile>, ConfigFileError> {
        let key = format!("scenario.{PROFILE_KEY}");
        let Some(DeValue::Table(scenario)) = entry(self.root, "scenario").map(|v| v.get_ref())
        else {
            return Ok(None);
        };
        let Some(v) = entry(scenario, PROFILE_KEY) else {
            return Ok(None);
        };
        let invalid = |message: String| ConfigFileError::InvalidValue {
            at: self.at(Some(v.span().start)),
            key: key.clone(),
            message,
            suggestion: None,
        };
        match v.get_ref() {
            DeValue::String(name) => {
                let base = Path::new(self.file).parent().unwrap_or(Path::new(""));
                LeaderProfile::load(&base.join(name.as_ref()))
                    .map(Some)
                    .map_err(|e| invalid(e.to_string()))
            }
            DeValue::Array(_) => self.de::<LeaderProfile>(v.clone(), &[]).map(Some),
            _ => Err(invalid(
                "expected the path of a CSV file (`time_s,speed_kmh` or `time_s,speed_mps`) \
                 relative to this file's folder"
                    .into(),
            )),
        }
    }

    fn scenario_params(
        &self,
        kind: ScenarioKind,
        table: &str,
    ) -> Result<Scenario, ConfigFileError> {
        let Some(v) = entry(self.root, table) else {
            return Ok(Scenario::of_kind(kind));
        };
        // an experiment's `[scenario]` may also hold `leader_profile` (see `leader_profile`)
        let v = match v.get_ref() {
            DeValue::Table(t) if table == "scenario" => {
                let mut t = t.clone();
                t.remove(PROFILE_KEY);
                Spanned::new(v.span(), DeValue::Table(t))
            }
            _ => v.clone(),
        };
        Ok(match kind {
            ScenarioKind::Sinusoidal => Scenario::Sinusoidal(self.de::<SinusoidalParams>(v, &[])?),
            ScenarioKind::Braking => Scenario::Braking(self.de::<BrakingParams>(v, &[])?),
        })
    }

    /// Range checks, size limits and a dry construction of the simulation (no steps).
    fn check_setup(
        &self,
        setup: &PlatoonSetup,
        n: usize,
        scenario_table: &'static str,
    ) -> Result<(), ConfigFileError> {
        setup
            .validate()
            .map_err(|e| self.setup_error(e, scenario_table))?;
        let manoeuvre = match &setup.scenario {
            Scenario::Sinusoidal(p) => p.duration_s,
            Scenario::Braking(p) => p.max_duration_s,
        };
        let steps = (setup.start_s + manoeuvre) / setup.dt_s;
        if steps.is_nan() || steps > MAX_STEPS_PER_RUN {
            return Err(self.invalid(
                "dt_s",
                format!(
                    "a run of start_s + duration = {} s at dt_s = {} s is {steps:.3e} steps; at most \
                     {MAX_STEPS_PER_RUN:.0e} are allowed",
                    setup.start_s + manoeuvre,
                    setup.dt_s
                ),
            ));
        }
        PlatoonSimulation::new(setup, &Configuration::homogeneous(n, ControllerKind::Acc))
            .map(drop)
            .map_err(|e| self.setup_error(e, scenario_table))
    }

    /// Parses a list of configuration strings (`key` names the list).
    fn parse_configs(
        &self,
        key: &str,
        list: &[String],
    ) -> Result<Vec<Configuration>, ConfigFileError> {
        if list.is_empty() {
            return Err(self.invalid(
                key,
                "the list is empty: give at least one configuration such as \"-PLP\"".into(),
            ));
        }
        let mut out = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
            let item = format!("{key}[{i}]");
            let at = || self.at(element_start(self.root, key, i));
            let c: Configuration = s.trim().parse().map_err(|e: vehicles::ConfigError| {
                ConfigFileError::InvalidValue {
                    at: at(),
                    key: item.clone(),
                    message: e.to_string(),
                    suggestion: None,
                }
            })?;
            if c.len() < 2 || c.kind(0) != ControllerKind::Independent {
                return Err(ConfigFileError::InvalidValue {
                    at: at(),
                    key: item,
                    message: SetupError::NeedsIndependentHead(c.to_string()).to_string(),
                    suggestion: None,
                });
            }
            if c.len() > MAX_VEHICLES {
                return Err(ConfigFileError::InvalidValue {
                    at: at(),
                    key: item,
                    message: format!("{} vehicles; at most {MAX_VEHICLES} are allowed", c.len()),
                    suggestion: None,
                });
            }
            out.push(c);
        }
        Ok(out)
    }

    fn check_n(&self, key: &str, n: usize) -> Result<(), ConfigFileError> {
        if (2..=MAX_VEHICLES).contains(&n) {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!(
                    "N = {n}: expected 2..={MAX_VEHICLES} vehicles (V0 and at least one follower)"
                ),
            ))
        }
    }

    fn alphabet(&self, key: &str, letters: &str) -> Result<Vec<ControllerKind>, ConfigFileError> {
        let alphabet = parse_alphabet(letters).map_err(|e| self.invalid(key, e.to_string()))?;
        if alphabet.is_empty() {
            return Err(self.invalid(
                key,
                "empty alphabet: give follower letters such as \"PLG\" (A, L, P, G)".into(),
            ));
        }
        Ok(alphabet)
    }

    fn experiment(
        &self,
        kind: ScenarioKind,
        default_name: String,
    ) -> Result<Experiment, ConfigFileError> {
        let keys: ExperimentKeys = self.de(
            self.root_subset(|k| EXPERIMENT_KEYS.contains(&k) && k != "scenario"),
            &[],
        )?;
        let mut setup = self.base_setup(&EXPERIMENT_KEYS)?;
        setup.scenario = self.scenario_params(kind, "scenario")?;
        setup.leader_profile = self.leader_profile()?;
        let configs = match (&keys.configs, keys.n, &keys.alphabet) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(self.invalid(
                    "configs",
                    "give either `configs` or `n`/`alphabet` (all configurations), not both".into(),
                ))
            }
            (Some(list), None, None) => {
                let configs = self.parse_configs("configs", list)?;
                if configs.len() > MAX_EXPERIMENT_CONFIGS {
                    return Err(self.invalid(
                        "configs",
                        format!(
                            "{} configurations; at most {MAX_EXPERIMENT_CONFIGS}",
                            configs.len()
                        ),
                    ));
                }
                let n = configs[0].len();
                if let Some((i, c)) = configs.iter().enumerate().find(|(_, c)| c.len() != n) {
                    return Err(self.invalid(
                        "configs",
                        format!(
                            "all configurations of an experiment must have the same N: `{c}` \
                             (configs[{i}]) has {} vehicles, `{}` has {n} (use a campaign for \
                             several N)",
                            c.len(),
                            configs[0]
                        ),
                    ));
                }
                configs
            }
            (None, n, alphabet) => {
                let n = n.unwrap_or(4);
                self.check_n("n", n)?;
                let alphabet = self.alphabet("alphabet", alphabet.as_deref().unwrap_or("PLG"))?;
                let all = AllConfigurations::new(n, &alphabet);
                if all.remaining() > MAX_EXPERIMENT_CONFIGS as u128 {
                    return Err(self.invalid(
                        "n",
                        format!(
                            "N = {n} over {} letters is {} configurations; an experiment runs at \
                             most {MAX_EXPERIMENT_CONFIGS} (use a campaign with `grid.sample`)",
                            alphabet.len(),
                            all.remaining()
                        ),
                    ));
                }
                all.collect()
            }
        };
        if keys.output.trace && configs.len() > MAX_TRACED_CONFIGS {
            return Err(self.invalid(
                "output.trace",
                format!(
                    "a trace per configuration: {} configurations, at most \
                     {MAX_TRACED_CONFIGS} may be traced",
                    configs.len()
                ),
            ));
        }
        self.check_setup(&setup, configs[0].len(), "scenario")?;
        let name = self.name(keys.name, default_name)?;
        Ok(Experiment {
            name,
            setup,
            configs,
            output: keys.output,
        })
    }

    fn name(&self, given: Option<String>, default_name: String) -> Result<String, ConfigFileError> {
        let name = given.unwrap_or(default_name);
        let ok = !name.is_empty()
            && name != "."
            && name != ".."
            && name
                .chars()
                .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if ok {
            Ok(name)
        } else {
            Err(self.invalid(
                "name",
                format!("`{name}` is not a usable folder name: use letters, digits, `_`, `-`, `.`"),
            ))
        }
    }

    fn campaign(&self, default_name: String) -> Result<Campaign, ConfigFileError> {
        if entry(self.root, "scenario").is_some() {
            return Err(self.invalid(
                "scenario",
                "a campaign takes the manoeuvre parameters in `[sinusoidal]` and `[braking]` \
                 tables (and the scenarios to run in `grid.scenarios`)"
                    .into(),
            ));
        }
        for k in ["configs", "n", "alphabet", "output"] {
            if entry(self.root, k).is_some() {
                return Err(ConfigFileError::UnknownKey {
                    at: self.at(span_of(self.root, k).map(|(s, _)| s.start)),
                    key: k.to_owned(),
                    suggestion: Some(format!(
                        "grid.{}",
                        if k == "alphabet" { "alphabets" } else { k }
                    )),
                    valid_here: Box::default(),
                });
            }
        }
        let keys: CampaignKeys = self.de(
            self.root_subset(|k| ["kind", "name", "chunk_size", "grid"].contains(&k)),
            &[],
        )?;
        let mut excluded: Vec<&str> = CAMPAIGN_KEYS.to_vec();
        excluded.push("scenario");
        let base = self.base_setup(&excluded)?;
        let grid = keys.grid;
        if keys.chunk_size == 0 {
            return Err(self.invalid("chunk_size", "must be at least 1".into()));
        }
        let mut scenarios = grid.scenarios.clone();
        dedup(&mut scenarios);
        if scenarios.is_empty() {
            return Err(self.invalid(
                "grid.scenarios",
                "the list is empty: give \"sinusoidal\" and/or \"braking\"".into(),
            ));
        }
        let seeds = nonempty(self, "grid.seeds", grid.seeds.clone(), base.seed)?;
        let comms = nonempty(self, "grid.comm", grid.comm.clone(), base.comm.mode)?;
        let elections = nonempty(self, "grid.election", grid.election.clone(), base.election)?;
        // the configurations of each N, independent of the set-up but for the seed
        let explicit: Option<Vec<(usize, Vec<Configuration>)>> = match &grid.configs {
            Some(list) => {
                let configs = self.parse_configs("grid.configs", list)?;
                let mut by_n: Vec<(usize, Vec<Configuration>)> = Vec::new();
                for c in configs {
                    match by_n.iter_mut().find(|(n, _)| *n == c.len()) {
                        Some((_, v)) => {
                            if !v.contains(&c) {
                                v.push(c)
                            }
                        }
                        None => by_n.push((c.len(), vec![c])),
                    }
                }
                Some(by_n)
            }
            None => None,
        };
        let mut sizes = grid.n.clone();
        dedup(&mut sizes);
        let mut alphabets = Vec::new();
        if explicit.is_none() {
            if sizes.is_empty() {
                return Err(self.invalid(
                    "grid.n",
                    "the list is empty: give platoon sizes such as [4, 8]".into(),
                ));
            }
            for &n in &sizes {
                self.check_n("grid.n", n)?;
            }
            if grid.alphabets.is_empty() {
                return Err(self.invalid(
                    "grid.alphabets",
                    "the list is empty: give alphabets such as [\"PLG\", \"PL\"]".into(),
                ));
            }
            for a in &grid.alphabets {
                alphabets.push(self.alphabet("grid.alphabets", a)?);
            }
            if grid.sample == 0 || grid.sample > MAX_CAMPAIGN_JOBS {
                return Err(self.invalid(
                    "grid.sample",
                    format!("{}: expected 1..={MAX_CAMPAIGN_JOBS}", grid.sample),
                ));
            }
            for (a, letters) in grid.alphabets.iter().zip(&alphabets) {
                for &n in &sizes {
                    let count = AllConfigurations::new(n, letters).remaining();
                    if count <= u128::from(grid.exhaustive_max) && count > MAX_CAMPAIGN_JOBS as u128
                    {
                        return Err(self.invalid(
                            "grid.exhaustive_max",
                            format!(
                                "N = {n} over `{a}` has {count} configurations, more than a \
                                 campaign may hold ({MAX_CAMPAIGN_JOBS}); lower \
                                 `grid.exhaustive_max` to sample instead"
                            ),
                        ));
                    }
                }
            }
        } else if entry_path(self.root, "grid.n") || entry_path(self.root, "grid.alphabets") {
            return Err(self.invalid(
                "grid.configs",
                "give either `grid.configs` or `grid.n`/`grid.alphabets`, not both".into(),
            ));
        }
        let mut groups = Vec::new();
        let mut selections = Vec::new();
        let mut jobs = 0usize;
        for &kind in &scenarios {
            let table = match kind {
                ScenarioKind::Sinusoidal => "sinusoidal",
                ScenarioKind::Braking => "braking",
            };
            let scenario = self.scenario_params(kind, table)?;
            for &seed in &seeds {
                for &mode in &comms {
                    for &election in &elections {
                        let mut setup = base.clone();
                        setup.scenario = scenario;
                        setup.seed = seed;
                        setup.comm.mode = mode;
                        setup.election = election;
                        // (N, jobs, [(alphabet, its configurations)])
                        let planned: Vec<Planned> = match &explicit {
                            Some(by_n) => by_n
                                .iter()
                                .map(|(n, configs)| {
                                    let all = configs.iter().cloned().collect();
                                    (*n, configs.clone(), vec![(String::new(), all)])
                                })
                                .collect(),
                            None => sizes
                                .iter()
                                .map(|&n| {
                                    let named = grid.alphabets.iter().zip(&alphabets);
                                    let (configs, selections) = worst_cases::plan_group(
                                        n,
                                        named.map(|(a, l)| (a.as_str(), l.as_slice())),
                                        grid.sample,
                                        grid.exhaustive_max,
                                        seed,
                                    );
                                    (n, configs, selections)
                                })
                                .collect(),
                        };
                        for (n, configs, picked) in planned {
                            self.check_setup(&setup, n, table)?;
                            jobs += configs.len();
                            if jobs > MAX_CAMPAIGN_JOBS {
                                return Err(self.invalid(
                                    "grid",
                                    format!("more than {MAX_CAMPAIGN_JOBS} jobs"),
                                ));
                            }
                            for (alphabet, configs) in picked {
                                selections.push(Selection {
                                    group: groups.len(),
                                    alphabet,
                                    configs,
                                });
                            }
                            groups.push(SweepGroup::new(setup.clone(), configs));
                        }
                    }
                }
            }
        }
        let sweep =
            Sweep::new(groups, keys.chunk_size).map_err(|source| ConfigFileError::Campaign {
                at: self.at(None),
                source: Box::new(source),
            })?;
        let sweep = sweep.with_worst_cases(WorstCaseReport {
            selections,
            varied_axes: seeds.len() > 1 || comms.len() > 1 || elections.len() > 1,
            over_seeds: false,
        });
        Ok(Campaign {
            name: self.name(keys.name, default_name)?,
            sweep,
            grid: CampaignGrid {
                scenarios,
                n: sizes,
                seeds: Some(seeds),
                comm: Some(comms),
                election: Some(elections),
                ..grid
            },
        })
    }
}

/// Where element `i` of the array at `dotted` starts (the array's start if it is not one).
fn element_start(root: &DeTable<'_>, dotted: &str, i: usize) -> Option<usize> {
    let mut table = root;
    let parts: Vec<&str> = dotted.split('.').collect();
    for (k, part) in parts.iter().enumerate() {
        let v = entry(table, part)?;
        if k + 1 == parts.len() {
            return Some(match v.get_ref() {
                DeValue::Array(a) => a.get(i).map_or(v.span().start, |e| e.span().start),
                _ => v.span().start,
            });
        }
        match v.get_ref() {
            DeValue::Table(t) => table = t,
            _ => return Some(v.span().start),
        }
    }
    None
}

fn entry_path(root: &DeTable<'_>, dotted: &str) -> bool {
    matches!(span_of(root, dotted), Some((_, true)))
}

fn dedup<T: PartialEq + Clone>(v: &mut Vec<T>) {
    let mut out: Vec<T> = Vec::with_capacity(v.len());
    for x in v.drain(..) {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    *v = out;
}

fn nonempty<T: PartialEq + Clone>(
    doc: &Doc<'_>,
    key: &str,
    given: Option<Vec<T>>,
    default: T,
) -> Result<Vec<T>, ConfigFileError> {
    match given {
        None => Ok(vec![default]),
        Some(v) if v.is_empty() => Err(doc.invalid(key, "the list is empty".into())),
        Some(mut v) => {
            dedup(&mut v);
            Ok(v)
        }
    }
}

/// What [`run_experiment`] did.
#[derive(Debug)]
pub struct ExperimentOutcome {
    /// The study's result.
    pub result: StudyResult,
    /// The printed table ([`output::format_table`]).
    pub table: String,
    /// The files written, CSVs first.
    pub written: Vec<PathBuf>,
}

/// Runs an experiment (what `mixplat run` does): the study of its configurations with
/// their baselines, then the outputs its `[output]` asks for in `out`: `configs.csv`,
/// `vehicles.csv` (byte for byte those of the matching example) and
/// `figure_<scenario>_n<N>.svg`. Every output is formatted before the first is
/// written, and each is written atomically. With `output.trace`, each configuration is
/// run once more (the same deterministic run) streaming `trace_<config>.csv` into a
/// temporary file; the traces are renamed into place after the other outputs.
///
/// The folder follows the rerun policy ([`crate::campaign::rerun`]): one holding another
/// experiment is refused unless `fresh`, which first removes the files that one wrote;
/// `run.json` records this run and its files.
pub fn run_experiment(
    exp: &Experiment,
    out: &Path,
    fresh: bool,
) -> Result<ExperimentOutcome, crate::experiments::ExperimentError> {
    run_experiment_inner(exp, out, fresh, None)
}

/// As [`run_experiment`], asking `stop` before each run ([`crate::stop`]): once it says
/// stop, the experiment ends with [`crate::StudyError::Cancelled`] and writes no output.
pub fn run_experiment_stoppable(
    exp: &Experiment,
    out: &Path,
    fresh: bool,
    stop: &crate::stop::StopCheck,
) -> Result<ExperimentOutcome, crate::experiments::ExperimentError> {
    run_experiment_inner(exp, out, fresh, Some(stop))
}

fn run_experiment_inner(
    exp: &Experiment,
    out: &Path,
    fresh: bool,
    stop: Option<&crate::stop::StopCheck>,
) -> Result<ExperimentOutcome, crate::experiments::ExperimentError> {
    let description = experiment_to_toml(exp)
        .map_err(|e| crate::experiments::ExperimentError::Result(e.to_string()))?;
    let folder = crate::campaign::rerun::RunFolder::claim(
        out,
        &exp.setup.scenario.kind().to_string(),
        &description,
        fresh,
    )?;
    let result = match stop {
        Some(stop) => study::run_study_stoppable(&exp.setup, &exp.configs, None, stop)?,
        None => study::run_study(&exp.setup, &exp.configs)?,
    };
    let table = output::format_table(&result);
    let mut traces = Vec::new();
    if exp.output.trace {
        for c in &exp.configs {
            if let Some(stop) = stop {
                stop.check().map_err(crate::StudyError::from)?;
            }
            let file =
                crate::output::trace::TraceFile::create(&out.join(format!("trace_{c}.csv")))?;
            let mut sim = PlatoonSimulation::new(&exp.setup, c)?;
            sim.add_observer(Box::new(file.clone()));
            let _ = sim.run();
            traces.push(file);
        }
    }
    let written = if exp.output.csv && exp.output.svg {
        output::write_study_outputs(out, std::slice::from_ref(&result))?
    } else {
        let mut written = Vec::new();
        if exp.output.csv {
            let configs = output::configs_csv(&result.configs)?;
            let vehicles = output::vehicles_csv(&result.configs)?;
            for (name, text) in [("configs.csv", configs), ("vehicles.csv", vehicles)] {
                let path = out.join(name);
                output::write_atomic(&path, text.as_bytes())?;
                written.push(path);
            }
        }
        if exp.output.svg {
            let path = out.join(format!("figure_{}_n{}.svg", result.scenario, result.n));
            output::write_figure_svg(&path, &result)?;
            written.push(path);
        }
        written
    };
    let mut written = written;
    for t in &traces {
        t.finish()?;
        written.push(t.path());
    }
    folder.record()?;
    Ok(ExperimentOutcome {
        result,
        table,
        written,
    })
}

/// `worst_cases.csv` of a finished campaign: for each (group, alphabet) selection the
/// configuration with the worst Δa(c), the one with the worst Δd(c) and the one with the
/// best η_c; `rows` are the sweep's rows in job order
/// ([`crate::campaign::sweep::SweepOutcome::rows`]). The columns are
/// [`crate::experiments::worst_cases::worst_cases_csv`]'s (for
/// `scenarios/worst_cases.toml`, the `worst_cases` example's file byte for byte),
/// followed by `seed,comm,election` when the grid varies them.
pub fn worst_cases_csv(campaign: &Campaign, rows: &[ConfigMetrics]) -> String {
    let (selections, varied_axes) = campaign_report(campaign);
    worst_cases::worst_cases_csv(campaign.sweep.groups(), selections, varied_axes, rows)
}

/// The selections and `varied_axes` of a campaign file's worst-case report (every
/// campaign file's sweep has one).
fn campaign_report(campaign: &Campaign) -> (&[Selection], bool) {
    campaign
        .sweep
        .worst_cases()
        .map_or((&[], false), |r| (&r.selections, r.varied_axes))
}

/// A readable summary of [`worst_cases_csv`]: one line per selection and criterion.
pub fn worst_cases_summary(campaign: &Campaign, rows: &[ConfigMetrics]) -> String {
    let (selections, varied_axes) = campaign_report(campaign);
    worst_cases::worst_cases_summary(campaign.sweep.groups(), selections, varied_axes, rows)
}

/// The `kind` and `name` keys of a resolved file ([`experiment_to_toml`],
/// [`campaign_to_toml`], [`ring_to_toml`], [`named_to_toml`]).
fn file_header(kind: FileKind, name: &str) -> Result<toml::Table, toml::ser::Error> {
    let mut out = toml::Table::new();
    out.insert("kind".into(), toml::Value::try_from(kind)?);
    out.insert("name".into(), toml::Value::String(name.to_owned()));
    Ok(out)
}

/// Takes the manoeuvre parameters out of a serialised [`PlatoonSetup`]: the `scenario`
/// table without its `kind` (a file gives the kind at the top level or in `grid.scenarios`).
fn take_scenario(setup: &mut toml::Table) -> Option<toml::Table> {
    match setup.remove("scenario") {
        Some(toml::Value::Table(mut scenario)) => {
            scenario.remove("kind");
            Some(scenario)
        }
        _ => None,
    }
}

/// The experiment as a complete file (every set-up field spelled out, the
/// configurations listed), which loads back to the same experiment.
pub fn experiment_to_toml(exp: &Experiment) -> Result<String, toml::ser::Error> {
    let mut setup = toml::Table::try_from(&exp.setup)?;
    setup.remove(INERT_TRACE_KEY);
    let kind = match exp.setup.scenario.kind() {
        ScenarioKind::Sinusoidal => FileKind::Sinusoidal,
        ScenarioKind::Braking => FileKind::Braking,
    };
    let mut out = file_header(kind, &exp.name)?;
    out.insert(
        "configs".into(),
        toml::Value::Array(
            exp.configs
                .iter()
                .map(|c| toml::Value::String(c.to_string()))
                .collect(),
        ),
    );
    let profile = setup.remove(PROFILE_KEY);
    if let Some(mut scenario) = take_scenario(&mut setup) {
        if let Some(points) = profile {
            scenario.insert(PROFILE_KEY.into(), points);
        }
        out.insert("scenario".into(), toml::Value::Table(scenario));
    }
    out.insert("output".into(), toml::Value::try_from(exp.output)?);
    out.extend(setup);
    toml::to_string(&out)
}

/// The campaign as a complete file (every set-up field, the resolved `[grid]`, the
/// `[sinusoidal]` and `[braking]` parameters of the scenarios it runs spelled out), which
/// loads back to the same campaign.
pub fn campaign_to_toml(campaign: &Campaign) -> Result<String, toml::ser::Error> {
    let groups = campaign.sweep.groups();
    let mut out = file_header(FileKind::Campaign, &campaign.name)?;
    out.insert(
        "chunk_size".into(),
        toml::Value::try_from(campaign.sweep.chunk_size())?,
    );
    let mut grid = toml::Table::try_from(&campaign.grid)?;
    if campaign.grid.configs.is_some() {
        // either the explicit list or the sizes and alphabets
        grid.remove("n");
        grid.remove("alphabets");
    }
    out.insert("grid".into(), toml::Value::Table(grid));
    for kind in &campaign.grid.scenarios {
        if let Some(g) = groups.iter().find(|g| g.setup.scenario.kind() == *kind) {
            let mut setup = toml::Table::try_from(&g.setup)?;
            if let Some(scenario) = take_scenario(&mut setup) {
                out.insert(kind.to_string(), toml::Value::Table(scenario));
            }
        }
    }
    // every group shares the set-up but for what the grid varies (which it lists)
    if let Some(first) = groups.first() {
        let mut setup = toml::Table::try_from(&first.setup)?;
        setup.remove(INERT_TRACE_KEY);
        take_scenario(&mut setup);
        out.extend(setup);
    }
    toml::to_string(&out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every problem of a file at once, each at its line, in plain words.
    #[test]
    fn every_problem_of_a_file_is_reported_in_plain_words() {
        let text = "kind = \"braking\"\nconfigs = [\"-PL\"]\ncruise_speed_kmh = \"fast\"\nseed = -1\nvehicle_length_m = -3\n[scenario]\ndeceleration = [1]\n";
        let e = parse_str(text, "t.toml").unwrap_err();
        let lines: Vec<String> = e.all().iter().map(ToString::to_string).collect();
        assert_eq!(lines.len(), 4, "{e}");
        assert!(
            lines[0].starts_with("t.toml:3:20: `cruise_speed_kmh`"),
            "{e}"
        );
        assert!(lines[0].ends_with("expected a number"), "{e}");
        assert!(
            lines[1].starts_with("t.toml:4:8: `seed`") && lines[1].contains("a whole number ≥ 0"),
            "{e}"
        );
        assert!(
            lines[2].starts_with("t.toml:7:16: `scenario.deceleration`"),
            "{e}"
        );
        assert!(
            lines[3].starts_with("t.toml:5:20: invalid `vehicle_length_m` = -3"),
            "{e}"
        );
        // one line per problem, the first problem's location is the error's
        assert_eq!(e.to_string().lines().count(), 4);
        assert_eq!(e.location().and_then(|l| l.line_column), Some((3, 20)));
        for rust in ["usize", "u64", "f64", "struct", "sequence"] {
            assert!(!e.to_string().contains(rust), "{rust}: {e}");
        }
        // a table given a number reads as a table, a list as a list
        let e = parse_str("kind = \"braking\"\nconfigs = 5\nscenario = 3\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected a list") || e.contains("expected a table"),
            "{e}"
        );
        assert!(!e.contains("struct") && !e.contains("sequence"), "{e}");
        // one problem is itself, not a list of one
        let e = parse_str(
            "kind = \"braking\"\nconfigs = [\"-PL\"]\nseed = -1\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(matches!(e, ConfigFileError::InvalidValue { .. }), "{e:?}");
        assert_eq!(e.all().len(), 1);
    }

    /// `record_trace` did nothing in a file: it is refused, pointing at `[output] trace`;
    /// the vehicle length is `vehicle_length_m` (`length_m`, the ring's road length, is
    /// still read as its old spelling).
    #[test]
    fn the_inert_trace_key_is_refused_and_the_vehicle_length_has_its_own_name() {
        let e = parse_str(
            "kind = \"braking\"\nconfigs = [\"-PL\"]\nrecord_trace = true\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("t.toml:3:16: unknown key `record_trace`"), "{e}");
        assert!(e.contains("did you mean `output.trace`"), "{e}");
        let Ok(ScenarioFile::Experiment(exp)) = parse_str(
            "kind = \"braking\"\nconfigs = [\"-PL\"]\nlength_m = 5.0\n",
            "t.toml",
        ) else {
            panic!("an experiment");
        };
        assert_eq!(exp.setup.vehicle_length_m, 5.0);
        let resolved = experiment_to_toml(&exp).unwrap();
        assert!(resolved.contains("vehicle_length_m = 5.0"), "{resolved}");
        assert!(!resolved.contains("record_trace") && !resolved.contains("\nlength_m"));
    }

    /// A key of a table is matched against that table's keys only: a guess at a channel
    /// model's parameter is not offered a top-level key.
    #[test]
    fn a_nested_unknown_key_is_matched_in_its_own_table() {
        let text =
            "kind = \"braking\"\nconfigs = [\"-PL\"]\n[channel.loss]\nmodel = \"bernoulli\"\n";
        let e = parse_str(&format!("{text}p = 0.2\n"), "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown key `channel.loss.p`"), "{e}");
        assert!(!e.contains("did you mean `n`"), "{e}");
        // no key of the table is close: the message lists them (the tag `model` too)
        assert!(e.ends_with("(keys of this table: `model`, `loss`)"), "{e}");
        let e = parse_str(
            &format!("{text}p = 0.2\n").replace("bernoulli", "gilbert_elliott"),
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.ends_with(
                "(keys of this table: `model`, `p_good_to_bad`, `p_bad_to_good`, `loss_good`, \
                 `loss_bad`)"
            ),
            "{e}"
        );
        let e = parse_str(&format!("{text}los = 0.2\n"), "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `loss`"), "{e}");
    }

    #[test]
    fn plain_words_name_what_a_file_writes() {
        assert_eq!(
            plain_words("invalid type: string \"x\", expected usize"),
            "invalid type: string \"x\", expected a whole number ≥ 0"
        );
        assert_eq!(
            plain_words("invalid type: integer `3`, expected struct BrakingParams"),
            "invalid type: integer `3`, expected a table"
        );
        assert_eq!(
            plain_words("invalid type: map, expected a sequence"),
            "invalid type: a table, expected a list [..]"
        );
        assert_eq!(
            plain_words("invalid value: integer `-1`, expected u64"),
            "invalid value: integer `-1`, expected a whole number ≥ 0"
        );
    }

    #[test]
    fn edit_distance_basics() {
        assert_eq!(edit_distance("headway", "headway_s"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn locations_are_one_based() {
        let l = location("a = 1\nbb = 2\n", "f.toml", Some(9));
        assert_eq!(l.line_column, Some((2, 4)));
        assert_eq!(l.to_string(), "f.toml:2:4");
    }
}
