//! The [`Experiment`] trait every experiment implements, how its outcome reports, and
//! why an experiment fails ([`ExperimentError`]). The registry of experiments is in the
//! parent module.

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;
use sim_core::FieldError;

use crate::campaign::rerun::RunFolder;
use crate::campaign::CampaignError;
use crate::error::SetupError;
use crate::output::OutputError;
use crate::platoon::study::StudyError;

/// One experiment of the library: its parameters (plain data, a TOML file's keys) and how
/// it runs. Modelled on the chunk engine's `ChunkedJob`: a constant naming it,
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

    /// The parameters that do not change what the experiment computes, left out when two
    /// runs are compared for the rerun policy (`crate::campaign::rerun`): a folder holding
    /// the same experiment up to these resumes. Default: `threads`.
    fn rerun_ignores(&self) -> &'static [&'static str] {
        &["threads"]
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
/// check (what the thin example wrappers and `mixplat run` call). The output folder
/// follows the rerun policy (`crate::campaign::rerun`): a folder of the same experiment
/// resumes, one of another is refused unless `fresh`, which first removes what that one
/// wrote; `run.json` records the files written.
pub fn run_printing<E: Experiment>(
    params: &E,
    out: &Path,
    fresh: bool,
) -> Result<E::Outcome, ExperimentError> {
    let mut description =
        serde_json::to_value(params).map_err(|e| ExperimentError::Result(e.to_string()))?;
    if let Some(table) = description.as_object_mut() {
        for key in params.rerun_ignores() {
            table.remove(*key);
        }
    }
    let folder = RunFolder::claim(out, E::KIND, &description.to_string(), fresh)?;
    let outcome = params.run(out, &mut |piece| print_piece(piece))?;
    folder.record()?;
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
    Campaign(#[from] CampaignError),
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
