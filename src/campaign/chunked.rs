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
//! recording the same job list, every chunk intact in exactly one folder. Every failure is
//! a [`CampaignError`], the one error of both campaign kinds.

use std::collections::BTreeSet;
use std::fs;
use std::ops::{AddAssign, Range};
use std::path::{Path, PathBuf};

use crate::campaign::progress::{Progress, Work};
use crate::campaign::{CampaignError, CampaignKind, Shard, SweepOptions};
use crate::output::write_atomic;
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
    /// What the progress report calls the jobs (`jobs`, `runs`).
    const PROGRESS_UNIT: &'static str;
    /// Which kind of campaign it is, for [`CampaignError`]'s messages.
    const KIND: CampaignKind;

    /// Number of chunks.
    fn chunk_count(&self) -> usize;
    /// The jobs of chunk `chunk`.
    fn chunk_jobs(&self, chunk: usize) -> Range<usize>;
    /// The manifest file of an output folder.
    fn manifest_path(&self, dir: &Path) -> PathBuf;
    /// The final files a campaign of this kind may write into its folder (besides its
    /// manifest and chunks): what a fresh start removes ([`clear_folder`]).
    fn final_files(&self) -> &'static [&'static str];
    /// The hash of the job list, as the manifest records it.
    fn jobs_hash(&self) -> String;
    /// The hash recorded in `dir`'s manifest, `None` if there is no manifest to check.
    fn recorded_hash(&self, dir: &Path) -> Result<Option<String>, CampaignError>;
    /// The manifest's text.
    fn manifest_text(&self, dir: &Path) -> Result<String, CampaignError>;
    /// Chunk `chunk` as found in `dir`.
    fn read_chunk(&self, dir: &Path, chunk: usize) -> ChunkState<Self::Rows>;
    /// Builds what computing `pending` needs, with the work that took.
    fn prepare(&self, pending: &[usize]) -> Result<(Self::Context, Counters), CampaignError>;
    /// The work of chunk `chunk`, as the progress report counts it (estimated
    /// vehicle-steps and jobs).
    fn chunk_work(&self, chunk: usize) -> Work;
    /// Computes chunk `chunk` (its files go into `dir`), reporting to `progress`.
    fn compute_chunk(
        &self,
        context: &Self::Context,
        dir: &Path,
        chunk: usize,
        progress: &Progress,
    ) -> Result<ComputedChunk<Self::Rows>, CampaignError>;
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
pub(crate) fn claim_folder<J: ChunkedJob>(job: &J, dir: &Path) -> Result<(), CampaignError> {
    let expected = job.jobs_hash();
    match job.recorded_hash(dir)? {
        Some(found) if found != expected => Err(CampaignError::DifferentJobs {
            kind: J::KIND,
            dir: dir.to_path_buf(),
            found,
            expected,
        }),
        Some(_) => {
            // the same jobs: bring the manifest up to date (what the finished run reports
            // besides its CSVs is not hashed)
            let text = job.manifest_text(dir)?;
            let path = job.manifest_path(dir);
            if fs::read(&path).ok().as_deref() != Some(text.as_bytes()) {
                write_atomic(&path, text.as_bytes())?;
            }
            Ok(())
        }
        None => {
            let text = job.manifest_text(dir)?;
            write_atomic(&job.manifest_path(dir), text.as_bytes())?;
            Ok(())
        }
    }
}

/// Checks that a merge of `job` may write into `out`: not a file, and no manifest of
/// another job list there. Touches nothing.
pub(crate) fn check_output<J: ChunkedJob>(job: &J, out: &Path) -> Result<(), CampaignError> {
    if out.is_file() {
        return Err(CampaignError::NotAFolder(out.to_path_buf()));
    }
    let expected = job.jobs_hash();
    match job.recorded_hash(out)? {
        Some(found) if found != expected => Err(CampaignError::DifferentJobs {
            kind: J::KIND,
            dir: out.to_path_buf(),
            found,
            expected,
        }),
        _ => Ok(()),
    }
}

/// The marker a shard leaves in its folder: `shard-K-of-M.started` when it starts,
/// `shard-K-of-M.done` once every chunk it owns is present.
fn shard_marker(dir: &Path, shard: Shard, done: bool) -> PathBuf {
    let state = if done { "done" } else { "started" };
    dir.join(format!("shard-{}-of-{}.{state}", shard.index, shard.count))
}

/// The shard markers in `dir`: each shard and whether it is done.
fn shard_markers(dir: &Path) -> Vec<(Shard, bool)> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut markers: Vec<(Shard, bool)> = entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix("shard-")?;
            let (rest, done) = match (rest.strip_suffix(".done"), rest.strip_suffix(".started")) {
                (Some(r), _) => (r, true),
                (None, Some(r)) => (r, false),
                _ => return None,
            };
            let (k, m) = rest.split_once("-of-")?;
            Some((Shard::new(k.parse().ok()?, m.parse().ok()?).ok()?, done))
        })
        .collect();
    markers.sort_by_key(|&(s, done)| (s.count, s.index, done));
    markers
}

/// The shards of the `missing` chunks when the shard markers in `dirs` agree on M, else
/// none.
fn missing_shards(dirs: &[PathBuf], missing: &[usize]) -> Vec<Shard> {
    let counts: BTreeSet<usize> = dirs
        .iter()
        .flat_map(|d| shard_markers(d))
        .map(|(s, _)| s.count)
        .collect();
    match counts.iter().next() {
        Some(&count) if counts.len() == 1 => {
            let shards: BTreeSet<usize> =
                missing.iter().map(|&c| Shard::of_chunk(c, count)).collect();
            shards
                .into_iter()
                .map(|index| Shard { index, count })
                .collect()
        }
        _ => Vec::new(),
    }
}

/// The first folder of `dirs` holding a shard that started but did not finish and owns
/// one of the `missing` chunks: the folder, the shard and how many of its chunks are
/// missing.
fn unfinished_shard(dirs: &[PathBuf], missing: &[usize]) -> Option<(PathBuf, Shard, usize)> {
    for d in dirs {
        let markers = shard_markers(d);
        for &(shard, done) in &markers {
            if done || markers.contains(&(shard, true)) {
                continue;
            }
            let owned = missing.iter().filter(|&&c| shard.owns(c)).count();
            if owned > 0 {
                return Some((d.clone(), shard, owned));
            }
        }
    }
    None
}

/// Removes what a campaign of `job`'s kind wrote in `dir`, if `dir` holds one (its
/// manifest exists): the manifest, the chunk files (`chunks/<stem>-…`, the folder too
/// once empty) and [`ChunkedJob::final_files`]. Anything else in `dir` stays.
pub(crate) fn clear_folder<J: ChunkedJob>(job: &J, dir: &Path) -> Result<(), CampaignError> {
    let manifest = job.manifest_path(dir);
    if !manifest.exists() {
        return Ok(());
    }
    let remove = |path: &Path| match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(CampaignError::io(path)(e)),
        _ => Ok(()),
    };
    let chunks = dir.join(CHUNKS_DIR);
    if let Ok(entries) = fs::read_dir(&chunks) {
        let stem = format!("{}-", J::KIND.chunk_stem());
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let name = name.trim_start_matches('.');
            if name.starts_with(&stem) {
                remove(&e.path())?;
            }
        }
        // only if empty
        let _ = fs::remove_dir(&chunks);
    }
    for f in job.final_files() {
        remove(&dir.join(f))?;
    }
    for (shard, done) in shard_markers(dir) {
        remove(&shard_marker(dir, shard, done))?;
    }
    remove(&manifest)
}

/// Runs (or resumes) `job` into `dir` (which must exist): with
/// [`SweepOptions::fresh`] first clears it ([`clear_folder`]), claims the folder
/// ([`claim_folder`]), removes stale temporaries (unsharded runs), reuses every valid
/// chunk, then computes the missing chunks of this shard (at most
/// [`SweepOptions::max_new_chunks`] of them) in parallel on the current rayon pool and
/// writes their files. Assembling the final files is the caller's.
pub(crate) fn run_chunks<J: ChunkedJob>(
    job: &J,
    dir: &Path,
    options: &SweepOptions,
) -> Result<ChunkRun<J::Rows>, CampaignError> {
    if options.fresh {
        if options.shard.is_some() {
            return Err(CampaignError::FreshShard);
        }
        clear_folder(job, dir)?;
    }
    claim_folder(job, dir)?;
    match options.shard {
        None => remove_stale_temporaries(dir),
        Some(shard) => {
            let marker = shard_marker(dir, shard, false);
            if !marker.exists() {
                write_atomic(&marker, format!("{}\n", job.jobs_hash()).as_bytes())?;
            }
        }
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
    let progress = Progress::new(
        options.progress,
        pending.iter().map(|&c| job.chunk_work(c)).sum(),
        J::PROGRESS_UNIT,
    )
    .stopping_on(options.stop.clone());
    let result = pending
        .par_iter()
        .map(|&c| -> Result<(usize, J::Rows, Counters), CampaignError> {
            progress.check_stop()?;
            let chunk = job.compute_chunk(&context, dir, c, &progress)?;
            for (path, bytes) in &chunk.files {
                write_atomic(path, bytes)?;
            }
            Ok((c, chunk.rows, chunk.counters))
        })
        .collect::<Result<Vec<_>, _>>();
    progress.finish();
    let computed = result?;
    let chunks_computed = computed.len();
    for (c, r, k) in computed {
        rows[c] = Some(r);
        counters += k;
    }
    if let Some(shard) = options.shard {
        if (0..total)
            .filter(|&c| shard.owns(c))
            .all(|c| rows[c].is_some())
        {
            let marker = shard_marker(dir, shard, true);
            write_atomic(&marker, format!("{}\n", job.jobs_hash()).as_bytes())?;
        }
    }
    Ok(ChunkRun {
        rows,
        reused,
        computed: chunks_computed,
        counters,
    })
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
    pub fn open(dirs: &'a [PathBuf]) -> Result<Self, CampaignError> {
        if dirs.is_empty() {
            return Err(CampaignError::NoInputs);
        }
        let mut canonical = Vec::with_capacity(dirs.len());
        for d in dirs {
            let c = fs::canonicalize(d).map_err(CampaignError::io(d))?;
            if canonical.contains(&c) {
                return Err(CampaignError::DuplicateFolder(d.clone()));
            }
            canonical.push(c);
        }
        Ok(Self { dirs, canonical })
    }

    /// Checks that every folder's manifest records `job`'s job list.
    pub fn check_jobs<J: ChunkedJob>(&self, job: &J) -> Result<(), CampaignError> {
        let expected = job.jobs_hash();
        for d in self.dirs {
            match job.recorded_hash(d)? {
                None => {
                    return Err(CampaignError::NoManifest {
                        kind: J::KIND,
                        path: job.manifest_path(d),
                    })
                }
                Some(found) if found != expected => {
                    return Err(CampaignError::Mismatch {
                        kind: J::KIND,
                        first: self.dirs[0].clone(),
                        dir: d.clone(),
                        found,
                        expected,
                    })
                }
                Some(_) => {
                    // the same jobs: the same final files too (report, figure)
                    let path = job.manifest_path(d);
                    let expected = job.manifest_text(d)?;
                    if fs::read(&path).ok().as_deref() != Some(expected.as_bytes()) {
                        return Err(CampaignError::DifferentOutputs {
                            first: self.dirs[0].clone(),
                            dir: d.clone(),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Every chunk of `job`, in order, each intact in exactly one folder. Errors on the
    /// first chunk (in chunk order) that is corrupt or held twice, else on the missing
    /// chunks.
    pub fn chunks<J: ChunkedJob>(&self, job: &J) -> Result<Vec<Held<J::Rows>>, CampaignError> {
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
            return Ok(chunks);
        }
        if let Some((dir, shard, missing)) = unfinished_shard(self.dirs, &missing) {
            return Err(CampaignError::UnfinishedShard {
                dir,
                shard,
                missing,
            });
        }
        Err(CampaignError::MissingChunks {
            kind: J::KIND,
            missing_shards: missing_shards(self.dirs, &missing),
            missing,
            total,
        })
    }

    /// The folder holding chunk `c` and its rows, `None` if no folder holds it.
    fn holder<J: ChunkedJob>(
        &self,
        job: &J,
        c: usize,
    ) -> Result<Option<Held<J::Rows>>, CampaignError> {
        let mut holder: Option<Held<J::Rows>> = None;
        for (k, d) in self.dirs.iter().enumerate() {
            match job.read_chunk(d, c) {
                ChunkState::Missing => {}
                ChunkState::Corrupt(path, reason) => {
                    return Err(CampaignError::CorruptChunk { path, reason })
                }
                ChunkState::Valid(rows) => {
                    if let Some((j, _)) = holder {
                        return Err(CampaignError::DuplicateChunk {
                            kind: J::KIND,
                            chunk: c,
                            jobs: job.chunk_jobs(c),
                            first: self.dirs[j].clone(),
                            second: d.clone(),
                        });
                    }
                    holder = Some((k, rows));
                }
            }
        }
        Ok(holder)
    }

    /// The files (`files(dir, chunk)`, in write order) of every chunk of `held`, read, with
    /// their paths in `out`: what a merge copies, but for the chunks `out` itself holds.
    pub fn chunk_copies<R>(
        &self,
        held: &[Held<R>],
        out: &Path,
        files: impl Fn(&Path, usize) -> Vec<PathBuf>,
    ) -> Result<Vec<(PathBuf, Vec<u8>)>, CampaignError> {
        let out_canonical = fs::canonicalize(out).ok();
        let mut copies = Vec::new();
        for (c, &(k, _)) in held.iter().enumerate() {
            if Some(&self.canonical[k]) == out_canonical.as_ref() {
                continue;
            }
            for (from, to) in files(&self.dirs[k], c).into_iter().zip(files(out, c)) {
                let bytes = fs::read(&from).map_err(CampaignError::io(&from))?;
                copies.push((to, bytes));
            }
        }
        Ok(copies)
    }
}

/// Writes a checked merge of `job` into `out`: creates the folder, claims it with the
/// manifest, then writes `files` in order, each atomically.
pub(crate) fn write_merge<J: ChunkedJob>(
    job: &J,
    out: &Path,
    files: &[(PathBuf, Vec<u8>)],
) -> Result<(), CampaignError> {
    CampaignError::create_folder(out)?;
    claim_folder(job, out)?;
    for (path, bytes) in files {
        write_atomic(path, bytes)?;
    }
    Ok(())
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
