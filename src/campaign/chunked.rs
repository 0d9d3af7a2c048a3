//! The chunk engine shared by [`crate::campaign::sweep`] and [`crate::campaign::ring`]: an ordered
//! job list cut into chunks, each chunk's rows written as files (atomically, the last file
//! written marks the chunk as complete), a manifest guarding the output folder against
//! another job list, reuse of every chunk that parses back to its own bytes, shard
//! ownership of chunks, time-boxing and a progress bar.
//!
//! A campaign implements [`ChunkedJob`] (how its manifest and chunks look, how one chunk is
//! computed and parsed back); [`run_chunks`] does the rest and hands back every chunk's
//! rows found or computed, from which the campaign assembles its final files.
//!
//! Merging shard folders is [`ShardSet`]'s: each folder given once, every manifest
//! recording the same job list, every chunk intact in exactly one folder. It reports a
//! [`MergeFailure`]: a [`MergeError`] (public, shared by both campaigns' errors), an I/O
//! failure or the campaign's own error.

use std::fs;
use std::ops::{AddAssign, Range};
use std::path::{Path, PathBuf};

use crate::campaign::progress::{progress_bar, ProgressBar};
use crate::campaign::{Shard, SweepOptions};
use crate::output::{write_atomic, OutputError};
use crate::par::prelude::*;

/// Folder of the chunk files inside an output folder.
pub(crate) const CHUNKS_DIR: &str = "chunks";

/// A chunk as found on disk.
pub(crate) enum ChunkState<R> {
    /// No file of the chunk exists.
    Missing,
    /// A file of the chunk exists but is not what the chunk's jobs would write.
    Corrupt(PathBuf, String),
    /// The chunk's files parse back to exactly these rows.
    Valid(R),
}

/// Work counters of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Counters {
    /// Simulations run.
    pub simulations: u64,
    /// Control steps simulated.
    pub steps: u64,
    /// Vehicle updates simulated.
    pub vehicle_updates: u64,
}

impl AddAssign for Counters {
    fn add_assign(&mut self, other: Self) {
        self.simulations += other.simulations;
        self.steps += other.steps;
        self.vehicle_updates += other.vehicle_updates;
    }
}

/// One chunk computed by [`ChunkedJob::compute_chunk`].
pub(crate) struct ComputedChunk<R> {
    /// Its rows.
    pub rows: R,
    /// Its files and their bytes, in write order (the last one marks the chunk complete).
    pub files: Vec<(PathBuf, Vec<u8>)>,
    /// The work it took.
    pub counters: Counters,
}

/// A chunked, resumable, shardable campaign.
pub(crate) trait ChunkedJob: Sync {
    /// The rows of one chunk.
    type Rows: Send;
    /// What [`ChunkedJob::prepare`] builds for the chunks to compute.
    type Context: Sync;
    /// The campaign's error.
    type Error: From<OutputError> + Send;
    /// What the progress bar counts (`jobs`, `chunks`).
    const PROGRESS_UNIT: &'static str;
    /// What a merge of its folders is, for [`MergeError`]'s messages.
    const MERGE_KIND: MergeKind;

    /// Number of chunks.
    fn chunk_count(&self) -> usize;
    /// The jobs of chunk `chunk`.
    fn chunk_jobs(&self, chunk: usize) -> Range<usize>;
    /// The manifest file of an output folder.
    fn manifest_path(&self, dir: &Path) -> PathBuf;
    /// The hash of the job list, as the manifest records it.
    fn jobs_hash(&self) -> String;
    /// The hash recorded in `dir`'s manifest, `None` if there is no manifest to check.
    fn recorded_hash(&self, dir: &Path) -> Result<Option<String>, Self::Error>;
    /// The manifest's text.
    fn manifest_text(&self, dir: &Path) -> Result<String, Self::Error>;
    /// The error for a folder holding another job list.
    fn different_jobs(&self, dir: &Path, found: String) -> Self::Error;
    /// Chunk `chunk` as found in `dir`.
    fn read_chunk(&self, dir: &Path, chunk: usize) -> ChunkState<Self::Rows>;
    /// Builds what computing `pending` needs, with the work that took.
    fn prepare(&self, pending: &[usize]) -> Result<(Self::Context, Counters), Self::Error>;
    /// The shards the `missing` chunks belong to, when the input folders `dirs` tell;
    /// none by default.
    fn missing_shards(&self, dirs: &[PathBuf], missing: &[usize]) -> Vec<Shard> {
        let _ = (dirs, missing);
        Vec::new()
    }
    /// Progress bar units of chunk `chunk`.
    fn progress_len(&self, chunk: usize) -> u64;
    /// Computes chunk `chunk` (its files go into `dir`), advancing `bar`.
    fn compute_chunk(
        &self,
        context: &Self::Context,
        dir: &Path,
        chunk: usize,
        bar: &ProgressBar,
    ) -> Result<ComputedChunk<Self::Rows>, Self::Error>;
}

/// What [`run_chunks`] found and did.
pub(crate) struct ChunkRun<R> {
    /// Every chunk's rows, `None` where the chunk is neither on disk nor computed now.
    pub rows: Vec<Option<R>>,
    /// Chunks found valid and reused.
    pub reused: usize,
    /// Chunks computed now.
    pub computed: usize,
    /// The work done now (preparation included).
    pub counters: Counters,
}

/// The jobs of chunk `chunk` of `size` jobs out of `total`.
pub(crate) fn chunk_range(chunk: usize, size: usize, total: usize) -> Range<usize> {
    let start = (chunk * size).min(total);
    start..(start + size).min(total)
}

/// FNV-1a, 64 bits: a hash that is stable across Rust versions and platforms.
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Removes the temporary files (`.<name>.<pid>.<k>.tmp`) a killed run may have left in
/// `dir` and `dir/chunks`. Only done by unsharded runs, which own their folder (shards
/// may share one and be writing right now).
pub(crate) fn remove_stale_temporaries(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join(CHUNKS_DIR)] {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = fs::remove_file(e.path());
            }
        }
    }
}

/// Checks `dir`'s manifest against `job` (an error if it records another job list) or
/// writes it if there is none.
pub(crate) fn claim_folder<J: ChunkedJob>(job: &J, dir: &Path) -> Result<(), J::Error> {
    let expected = job.jobs_hash();
    match job.recorded_hash(dir)? {
        Some(found) if found != expected => Err(job.different_jobs(dir, found)),
        Some(_) => Ok(()),
        None => {
            let text = job.manifest_text(dir)?;
            write_atomic(&job.manifest_path(dir), text.as_bytes())?;
            Ok(())
        }
    }
}

/// Runs (or resumes) `job` into `dir` (which must exist): claims the folder
/// ([`claim_folder`]), removes stale temporaries (unsharded runs), reuses every valid
/// chunk, then computes the missing chunks of this shard (at most
/// [`SweepOptions::max_new_chunks`] of them) in parallel on the current rayon pool and
/// writes their files. Assembling the final files is the caller's.
pub(crate) fn run_chunks<J: ChunkedJob>(
    job: &J,
    dir: &Path,
    options: &SweepOptions,
) -> Result<ChunkRun<J::Rows>, J::Error> {
    claim_folder(job, dir)?;
    if options.shard.is_none() {
        remove_stale_temporaries(dir);
    }
    let total = job.chunk_count();
    let mut rows: Vec<Option<J::Rows>> = (0..total)
        .into_par_iter()
        .map(|c| match job.read_chunk(dir, c) {
            ChunkState::Valid(r) => Some(r),
            _ => None,
        })
        .collect();
    let reused = rows.iter().filter(|r| r.is_some()).count();
    let mut pending: Vec<usize> = (0..total)
        .filter(|&c| rows[c].is_none() && options.shard.is_none_or(|s| s.owns(c)))
        .collect();
    if let Some(limit) = options.max_new_chunks {
        pending.truncate(limit);
    }
    let (context, mut counters) = job.prepare(&pending)?;
    let bar = progress_bar(
        options.progress,
        pending.iter().map(|&c| job.progress_len(c)).sum(),
        J::PROGRESS_UNIT,
    );
    let result = pending
        .par_iter()
        .map(|&c| -> Result<(usize, J::Rows, Counters), J::Error> {
            let chunk = job.compute_chunk(&context, dir, c, &bar)?;
            for (path, bytes) in &chunk.files {
                write_atomic(path, bytes)?;
            }
            Ok((c, chunk.rows, chunk.counters))
        })
        .collect::<Result<Vec<_>, _>>();
    bar.finish_and_clear();
    let computed = result?;
    let chunks_computed = computed.len();
    for (c, r, k) in computed {
        rows[c] = Some(r);
        counters += k;
    }
    Ok(ChunkRun {
        rows,
        reused,
        computed: chunks_computed,
        counters,
    })
}

/// Which kind of campaign a merge is of; it names the chunk files and the manifest in
/// [`MergeError`]'s messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum MergeKind {
    /// A sweep ([`crate::campaign::sweep`]): chunks `chunk-NNNNNN`, manifest `sweep.json`.
    Sweep,
    /// A ring campaign ([`crate::campaign::ring`]): chunks `ring-NNNNNN`, manifest
    /// `ring.json`.
    RingCampaign,
}

impl MergeKind {
    /// The stem of the chunk files (`chunk`, `ring`), before the six-digit chunk index.
    pub fn chunk_stem(self) -> &'static str {
        match self {
            Self::Sweep => "chunk",
            Self::RingCampaign => "ring",
        }
    }
}

/// Why shard folders do not merge, for sweeps ([`crate::campaign::sweep::merge`]) and ring campaigns
/// ([`crate::campaign::ring::merge`]) alike.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// No input folders.
    #[error("merge needs at least one input folder")]
    NoInputs,
    /// This folder (as given) is given twice.
    #[error("input folder `{0}` given twice")]
    DuplicateFolder(PathBuf),
    /// An input folder has no manifest.
    #[error("{}", no_manifest_message(*kind, path))]
    NoManifest {
        /// What is merged.
        kind: MergeKind,
        /// The manifest that does not exist.
        path: PathBuf,
    },
    /// An input folder's manifest records another job list.
    #[error("{}", mismatch_message(*kind, first, dir, found, expected))]
    Mismatch {
        /// What is merged.
        kind: MergeKind,
        /// The first input folder (a sweep's manifest there defines the sweep merged).
        first: PathBuf,
        /// The folder holding another job list.
        dir: PathBuf,
        /// The hash its manifest records.
        found: String,
        /// The hash of the job list being merged.
        expected: String,
    },
    /// A chunk is intact in two input folders.
    #[error(
        "{}-{chunk:06} (jobs {}..{}) is present in both `{first}` and `{second}`: \
         was a shard given twice?", kind.chunk_stem(), jobs.start, jobs.end
    )]
    DuplicateChunk {
        /// What is merged.
        kind: MergeKind,
        /// The chunk index.
        chunk: usize,
        /// Its jobs.
        jobs: Range<usize>,
        /// The first folder holding it.
        first: PathBuf,
        /// The next one.
        second: PathBuf,
    },
    /// A chunk file does not match its jobs.
    #[error("corrupt chunk `{path}`: {reason} (rerun that shard to recompute it)")]
    CorruptChunk {
        /// The chunk file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Chunks no input folder holds.
    #[error(
        "{} of {total} chunks missing from every input folder: {}{}",
        missing.len(), list_chunks(*kind, missing), shards_hint(missing_shards)
    )]
    MissingChunks {
        /// What is merged.
        kind: MergeKind,
        /// Their indices, ascending.
        missing: Vec<usize>,
        /// Number of chunks of the job list.
        total: usize,
        /// The shards they belong to, ascending, when the input folders tell (a sweep's
        /// `shard-K-of-M.done` markers agreeing on M); empty otherwise.
        missing_shards: Vec<Shard>,
    },
}

fn no_manifest_message(kind: MergeKind, path: &Path) -> String {
    let path = path.display();
    match kind {
        MergeKind::Sweep => {
            format!("cannot read `{path}`: no sweep manifest (not a sweep output folder?)")
        }
        MergeKind::RingCampaign => format!(
            "cannot access `{path}`: no ring campaign manifest (not a ring campaign folder?)"
        ),
    }
}

fn mismatch_message(
    kind: MergeKind,
    first: &Path,
    dir: &Path,
    found: &str,
    expected: &str,
) -> String {
    let (first, dir) = (first.display(), dir.display());
    match kind {
        MergeKind::Sweep => format!(
            "`{first}` and `{dir}` hold different sweeps (job hashes {expected} and {found})"
        ),
        MergeKind::RingCampaign => format!(
            "`{dir}` holds another ring campaign (hash {found}, the campaign merged is {expected})"
        ),
    }
}

/// The first five of `chunks` as file stems, then how many more.
fn list_chunks(kind: MergeKind, chunks: &[usize]) -> String {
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

/// Why shard folders do not merge, as [`ShardSet`] reports it. `E` is the campaign's
/// error, for what its [`ChunkedJob`] methods report.
#[derive(Debug)]
pub(crate) enum MergeFailure<E> {
    /// The folders do not merge.
    Merge(MergeError),
    /// Reading a file or folder failed.
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The campaign's own error (a manifest that does not parse, a write that failed).
    Job(E),
}

impl<E> From<MergeError> for MergeFailure<E> {
    fn from(e: MergeError) -> Self {
        Self::Merge(e)
    }
}

impl<E: From<MergeError>> MergeFailure<E> {
    /// The campaign's error: its [`MergeError`] variant, `io` for I/O failures, or its own.
    pub fn into_error(self, io: impl FnOnce(PathBuf, std::io::Error) -> E) -> E {
        match self {
            Self::Merge(e) => e.into(),
            Self::Io { path, source } => io(path, source),
            Self::Job(e) => e,
        }
    }
}

/// A chunk found by [`ShardSet::chunks`]: the index of the input folder holding it, and
/// its rows.
pub(crate) type Held<R> = (usize, R);

/// The input folders of a merge, each given once.
pub(crate) struct ShardSet<'a> {
    dirs: &'a [PathBuf],
    canonical: Vec<PathBuf>,
}

impl<'a> ShardSet<'a> {
    /// The folders `dirs`; errors if there are none, one does not exist or one is given
    /// twice (under any spelling).
    pub fn open<E>(dirs: &'a [PathBuf]) -> Result<Self, MergeFailure<E>> {
        if dirs.is_empty() {
            return Err(MergeError::NoInputs.into());
        }
        let mut canonical = Vec::with_capacity(dirs.len());
        for d in dirs {
            let c = fs::canonicalize(d).map_err(|source| MergeFailure::Io {
                path: d.clone(),
                source,
            })?;
            if canonical.contains(&c) {
                return Err(MergeError::DuplicateFolder(d.clone()).into());
            }
            canonical.push(c);
        }
        Ok(Self { dirs, canonical })
    }

    /// Checks that every folder's manifest records `job`'s job list.
    pub fn check_jobs<J: ChunkedJob>(&self, job: &J) -> Result<(), MergeFailure<J::Error>> {
        let expected = job.jobs_hash();
        for d in self.dirs {
            match job.recorded_hash(d).map_err(MergeFailure::Job)? {
                None => {
                    return Err(MergeError::NoManifest {
                        kind: J::MERGE_KIND,
                        path: job.manifest_path(d),
                    }
                    .into())
                }
                Some(found) if found != expected => {
                    return Err(MergeError::Mismatch {
                        kind: J::MERGE_KIND,
                        first: self.dirs[0].clone(),
                        dir: d.clone(),
                        found,
                        expected,
                    }
                    .into())
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Every chunk of `job`, in order, each intact in exactly one folder. Errors on the
    /// first chunk (in chunk order) that is corrupt or held twice, else on the missing
    /// chunks.
    pub fn chunks<J: ChunkedJob>(
        &self,
        job: &J,
    ) -> Result<Vec<Held<J::Rows>>, MergeFailure<J::Error>> {
        let total = job.chunk_count();
        let found: Vec<_> = (0..total)
            .into_par_iter()
            .map(|c| self.holder(job, c))
            .collect();
        let mut chunks = Vec::with_capacity(total);
        let mut missing = Vec::new();
        for (c, f) in found.into_iter().enumerate() {
            match f? {
                Some(h) => chunks.push(h),
                None => missing.push(c),
            }
        }
        if missing.is_empty() {
            Ok(chunks)
        } else {
            Err(MergeError::MissingChunks {
                kind: J::MERGE_KIND,
                missing_shards: job.missing_shards(self.dirs, &missing),
                missing,
                total,
            }
            .into())
        }
    }

    /// The folder holding chunk `c` and its rows, `None` if no folder holds it.
    fn holder<J: ChunkedJob>(
        &self,
        job: &J,
        c: usize,
    ) -> Result<Option<Held<J::Rows>>, MergeFailure<J::Error>> {
        let mut holder: Option<Held<J::Rows>> = None;
        for (k, d) in self.dirs.iter().enumerate() {
            match job.read_chunk(d, c) {
                ChunkState::Missing => {}
                ChunkState::Corrupt(path, reason) => {
                    return Err(MergeError::CorruptChunk { path, reason }.into())
                }
                ChunkState::Valid(rows) => {
                    if let Some((j, _)) = holder {
                        return Err(MergeError::DuplicateChunk {
                            kind: J::MERGE_KIND,
                            chunk: c,
                            jobs: job.chunk_jobs(c),
                            first: self.dirs[j].clone(),
                            second: d.clone(),
                        }
                        .into());
                    }
                    holder = Some((k, rows));
                }
            }
        }
        Ok(holder)
    }

    /// Copies the files (`files(dir, chunk)`, in write order) of every chunk of `held`
    /// into `out` (which must exist), but for those `out` itself holds.
    pub fn copy_chunks<R, E: From<OutputError>>(
        &self,
        held: &[Held<R>],
        out: &Path,
        files: impl Fn(&Path, usize) -> Vec<PathBuf>,
    ) -> Result<(), MergeFailure<E>> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| MergeFailure::Io { path, source }
        };
        let out_canonical = fs::canonicalize(out).map_err(io(out))?;
        for (c, &(k, _)) in held.iter().enumerate() {
            if self.canonical[k] == out_canonical {
                continue;
            }
            for (from, to) in files(&self.dirs[k], c).into_iter().zip(files(out, c)) {
                let bytes = fs::read(&from).map_err(io(&from))?;
                write_atomic(&to, &bytes).map_err(|e| MergeFailure::Job(e.into()))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_reference_values() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn chunk_ranges_cover_the_jobs_once() {
        assert_eq!(chunk_range(0, 4, 10), 0..4);
        assert_eq!(chunk_range(2, 4, 10), 8..10);
        assert_eq!(chunk_range(3, 4, 10), 10..10);
    }
}
