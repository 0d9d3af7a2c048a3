//! Why a campaign (a sweep or a ring campaign) could not run, resume or merge: one error
//! type for both kinds, their chunk engine, their merges and the ring files' runner.

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::campaign::Shard;
use crate::error::{SetupError, StudyError};
use crate::output::OutputError;

/// Which kind of campaign an error is about; it names the chunk files and the manifest in
/// [`CampaignError`]'s messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum CampaignKind {
    /// A sweep ([`crate::campaign::sweep`]): chunks `chunk-NNNNNN`, manifest `sweep.json`.
    Sweep,
    /// A ring campaign ([`crate::campaign::ring`]): chunks `ring-NNNNNN`, manifest
    /// `ring.json`.
    RingCampaign,
}

impl CampaignKind {
    /// The stem of the chunk files (`chunk`, `ring`), before the six-digit chunk index.
    pub fn chunk_stem(self) -> &'static str {
        match self {
            Self::Sweep => "chunk",
            Self::RingCampaign => "ring",
        }
    }
}

/// Why a sweep, a ring campaign or a merge of shard folders failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// The caller's [`SweepOptions::stop`](crate::campaign::SweepOptions::stop) stopped
    /// the campaign: the chunks completed before are kept, no final file is written.
    #[error(transparent)]
    Cancelled(#[from] crate::stop::Cancelled),
    /// A sweep's run could not be set up or scored (bad set-up, mixed N in a group…).
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A ring job's set-up is invalid (nothing ran).
    #[error("job {job} ({key}): {source}")]
    Setup {
        /// Job index.
        job: usize,
        /// Its key cells.
        key: String,
        /// The reason.
        #[source]
        source: SetupError,
    },
    /// Writing an output failed (including a NaN that must not be written).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Reading or creating a file or folder failed.
    #[error("cannot access `{path}`: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A sweep without jobs.
    #[error("a sweep needs at least one job")]
    Empty,
    /// A sweep group without configurations.
    #[error("sweep group {0} has no configurations")]
    EmptyGroup(usize),
    /// `chunk_size` must be at least 1.
    #[error("chunk size must be at least 1")]
    ZeroChunkSize,
    /// The output folder holds a campaign of another job list.
    #[error("{}", different_jobs_message(*kind, dir, found, expected))]
    DifferentJobs {
        /// What is run.
        kind: CampaignKind,
        /// The output folder.
        dir: PathBuf,
        /// Hash recorded in its manifest.
        found: String,
        /// Hash of the campaign being run.
        expected: String,
    },
    /// The output folder holds the files of another study or experiment (its
    /// `run.json`).
    #[error(
        "`{}` holds the results of another run ({found}, now {expected}): pass --fresh to \
         replace them (only the files that run wrote are removed), or choose another --out",
        dir.display()
    )]
    DifferentRun {
        /// The output folder.
        dir: PathBuf,
        /// The kind of run its manifest records.
        found: String,
        /// The kind of run asked for.
        expected: String,
    },
    /// The output folder given is an existing file.
    #[error("the output folder `{}` is a file: choose another --out", .0.display())]
    NotAFolder(PathBuf),
    /// `fresh` together with a shard: shards may share a folder, so none may clear it.
    #[error(
        "--fresh cannot be combined with --shard (the shards may share the folder): start \
         the shards in an empty folder instead"
    )]
    FreshShard,
    /// A manifest that cannot be parsed.
    #[error("corrupt manifest `{path}`: {message}")]
    CorruptManifest {
        /// The manifest.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Merge: no input folders.
    #[error("merge needs at least one input folder")]
    NoInputs,
    /// Merge: this folder (as given) is given twice.
    #[error("input folder `{0}` given twice")]
    DuplicateFolder(PathBuf),
    /// Merge: an input folder has no manifest.
    #[error("{}", no_manifest_message(*kind, path))]
    NoManifest {
        /// What is merged.
        kind: CampaignKind,
        /// The manifest that does not exist.
        path: PathBuf,
    },
    /// Merge: an input folder's manifest records another job list.
    #[error("{}", mismatch_message(*kind, first, dir, found, expected))]
    Mismatch {
        /// What is merged.
        kind: CampaignKind,
        /// The first input folder (a sweep's manifest there defines the sweep merged).
        first: PathBuf,
        /// The folder holding another job list.
        dir: PathBuf,
        /// The hash its manifest records.
        found: String,
        /// The hash of the job list being merged.
        expected: String,
    },
    /// Merge: two input folders hold the same jobs but record different final files.
    #[error(
        "`{}` and `{}` hold the same jobs but record different outputs (the worst-case \
         table, a figure): run every shard with the same command or file",
        first.display(), dir.display()
    )]
    DifferentOutputs {
        /// The first input folder.
        first: PathBuf,
        /// The folder recording other outputs.
        dir: PathBuf,
    },
    /// Merge: a shard started in this folder and did not finish.
    #[error(
        "`{}` holds shard {shard}, which is not finished ({missing} of its chunks missing): \
         run it again (it resumes), then merge",
        dir.display()
    )]
    UnfinishedShard {
        /// The shard's folder.
        dir: PathBuf,
        /// The shard.
        shard: Shard,
        /// Its chunks missing from every input folder.
        missing: usize,
    },
    /// A finished campaign draws a figure, and the library was built without `plots`.
    #[error("this campaign writes {0}, which needs mixplat built with the `plots` feature")]
    NoPlots(&'static str),
    /// Merge: an input folder holds no campaign manifest.
    #[error(
        "`{}` holds no campaign manifest (sweep.json or ring.json): not a shard's output \
         folder?",
        .0.display()
    )]
    NotACampaign(PathBuf),
    /// Merge: a chunk is intact in two input folders.
    #[error(
        "{}-{chunk:06} (jobs {}..{}) is present in both `{first}` and `{second}`: \
         was a shard given twice?", kind.chunk_stem(), jobs.start, jobs.end
    )]
    DuplicateChunk {
        /// What is merged.
        kind: CampaignKind,
        /// The chunk index.
        chunk: usize,
        /// Its jobs.
        jobs: Range<usize>,
        /// The first folder holding it.
        first: PathBuf,
        /// The next one.
        second: PathBuf,
    },
    /// Merge: a chunk file does not match its jobs.
    #[error("corrupt chunk `{path}`: {reason} (rerun that shard to recompute it)")]
    CorruptChunk {
        /// The chunk file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Merge: chunks no input folder holds.
    #[error(
        "{} of {total} chunks missing from every input folder: {}{}",
        missing.len(), list_chunks(*kind, missing), shards_hint(missing_shards)
    )]
    MissingChunks {
        /// What is merged.
        kind: CampaignKind,
        /// Their indices, ascending.
        missing: Vec<usize>,
        /// Number of chunks of the job list.
        total: usize,
        /// The shards they belong to, ascending, when the input folders tell (a sweep's
        /// `shard-K-of-M.done` markers agreeing on M); empty otherwise.
        missing_shards: Vec<Shard>,
    },
    /// A ring file's traced run could not be set up.
    #[error("the traced ring run: {0}")]
    Trace(#[source] SetupError),
    /// A ring file's `volatility.csv` could not be read back for its figure.
    #[error("cannot read `{path}` for the figure: {message}")]
    Volatility {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl CampaignError {
    /// The [`CampaignError::Io`] of an I/O failure on `path`.
    /// Creates the output folder `dir` (and its parents); an existing file there is
    /// [`CampaignError::NotAFolder`].
    pub(crate) fn create_folder(dir: &Path) -> Result<(), Self> {
        if dir.is_file() {
            return Err(Self::NotAFolder(dir.to_path_buf()));
        }
        std::fs::create_dir_all(dir).map_err(Self::io(dir))
    }

    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

fn different_jobs_message(kind: CampaignKind, dir: &Path, found: &str, expected: &str) -> String {
    let dir = dir.display();
    match kind {
        CampaignKind::Sweep => format!(
            "`{dir}` holds a sweep of a different job list (hash {found}, this sweep is \
             {expected}): pass --fresh to start over there (only that sweep's files are \
             removed), or choose another --out"
        ),
        CampaignKind::RingCampaign => format!(
            "`{dir}` holds another ring campaign (hash {found}, this one is {expected}): \
             pass --fresh to start over there (only that campaign's files are removed), or \
             choose another --out"
        ),
    }
}

fn no_manifest_message(kind: CampaignKind, path: &Path) -> String {
    let path = path.display();
    match kind {
        CampaignKind::Sweep => {
            format!("cannot read `{path}`: no sweep manifest (not a sweep output folder?)")
        }
        CampaignKind::RingCampaign => format!(
            "cannot access `{path}`: no ring campaign manifest (not a ring campaign folder?)"
        ),
    }
}

fn mismatch_message(
    kind: CampaignKind,
    first: &Path,
    dir: &Path,
    found: &str,
    expected: &str,
) -> String {
    let (first, dir) = (first.display(), dir.display());
    match kind {
        CampaignKind::Sweep => format!(
            "`{first}` and `{dir}` hold different sweeps (job hashes {expected} and {found})"
        ),
        CampaignKind::RingCampaign => format!(
            "`{dir}` holds another ring campaign (hash {found}, the campaign merged is {expected})"
        ),
    }
}

/// The first five of `chunks` as file stems, then how many more.
fn list_chunks(kind: CampaignKind, chunks: &[usize]) -> String {
    let stem = kind.chunk_stem();
    let mut s: Vec<String> = chunks
        .iter()
        .take(5)
        .map(|c| format!("{stem}-{c:06}"))
        .collect();
    if chunks.len() > 5 {
        s.push(format!("… ({} more)", chunks.len() - 5));
    }
    s.join(", ")
}

/// ` (shard K/M, … missing or unfinished)`, nothing without shards.
fn shards_hint(shards: &[Shard]) -> String {
    if shards.is_empty() {
        return String::new();
    }
    let names: Vec<String> = shards.iter().map(Shard::to_string).collect();
    format!(" (shard {} missing or unfinished)", names.join(", "))
}
