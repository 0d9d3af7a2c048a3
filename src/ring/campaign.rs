//! Ring campaigns (SPEC §7: 380 experiments × 10 seeds, or any subset), on the sweep
//! engine's conventions: [`SweepOptions`] (shard `K/M`, time-boxing, progress bar),
//! [`Shard`] ownership of chunks, [`report::write_atomic`](crate::report::write_atomic)
//! for every file.
//!
//! ```text
//! DIR/ring.json                              manifest: base set-up, job keys, hash
//! DIR/chunks/ring-000000-volatility.csv      volatility.csv rows of jobs 0..chunk
//! DIR/chunks/ring-000000-runs.csv            runs.csv rows of the same jobs (written last)
//! DIR/runs.csv, DIR/volatility.csv           assembled in job order once every chunk exists
//! ```
//!
//! - **Deterministic**: each run is seeded by its own set-up; rows come out in job order,
//!   byte-identical on any number of threads.
//! - **Resumable**: a rerun into the same folder reuses every chunk whose runs file parses
//!   back to exactly the chunk's job keys and bytes (a torn or foreign chunk is
//!   recomputed); a different job list or base set-up in the same folder is an error;
//!   temporary files of a killed run are removed by the next unsharded run.
//! - **Shardable**: with `shard = K/M` a run computes only the chunks `c mod M = K − 1`;
//!   [`merge`] assembles the final files from the shard folders.

use std::fs;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::output::{self, RunRow, RUNS_HEADER, VOLATILITY_HEADER};
use super::{Composition, Followers, RingError, RingSetup, RingSimulation};
use crate::report::{write_atomic, OutputError};
use crate::sweep::{Shard, SweepOptions};

/// Jobs per chunk file by default (ring runs are long).
pub const DEFAULT_RING_CHUNK: usize = 4;

/// One ring run of a campaign: a composition at a density with a seed, the rest from the
/// campaign's base set-up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingJob {
    /// Traffic composition.
    pub composition: Composition,
    /// Density D [veh/km].
    pub density_per_km: f64,
    /// Seed.
    pub seed: u64,
}

impl RingJob {
    /// The full set-up of this job.
    pub fn setup(&self, base: &RingSetup) -> RingSetup {
        RingSetup {
            composition: self.composition,
            density_per_km: self.density_per_km,
            seed: self.seed,
            ..base.clone()
        }
    }

    /// The `composition,n,r,density,seed` cells of its rows.
    pub fn key(&self) -> String {
        let s = self.composition.platoon_shape();
        output::key_cells(
            self.composition.label(),
            s.map(|x| x.0),
            s.map(|x| x.1),
            self.density_per_km,
            self.seed,
        )
    }
}

/// The job list of a campaign: for each density, `eidm` and `acc` (if listed), then for
/// each N and R the platoon compositions listed, then the seeds.
pub fn jobs(
    densities: &[f64],
    compositions: &[String],
    ns: &[usize],
    rs: &[f64],
    seeds: &[u64],
) -> Result<Vec<RingJob>, RingError> {
    let mut out = Vec::new();
    for label in compositions {
        if Composition::from_label(label, 2, 0.0).is_none() {
            return Err(RingError::Invalid {
                field: "compositions",
                value: label.clone(),
                expected: "eidm, acc, P, L, G or mix",
            });
        }
    }
    for &d in densities {
        let mut comps = Vec::new();
        for base in ["eidm", "acc"] {
            if compositions.iter().any(|c| c == base) {
                comps.push(Composition::from_label(base, 0, 0.0).unwrap_or(Composition::Acc));
            }
        }
        for &n in ns {
            for &r in rs {
                for (label, followers) in [
                    ("P", Followers::Path),
                    ("L", Followers::Ploeg),
                    ("G", Followers::Gsbl),
                    ("mix", Followers::Mix),
                ] {
                    if compositions.iter().any(|c| c == label) {
                        comps.push(Composition::Platoons { n, r, followers });
                    }
                }
            }
        }
        for composition in comps {
            for &seed in seeds {
                out.push(RingJob {
                    composition,
                    density_per_km: d,
                    seed,
                });
            }
        }
    }
    Ok(out)
}

/// A campaign: base set-up, jobs, chunking.
#[derive(Debug, Clone, PartialEq)]
pub struct RingCampaign {
    /// Everything but composition, density and seed.
    pub base: RingSetup,
    /// The runs, in output order.
    pub jobs: Vec<RingJob>,
    /// Jobs per chunk file (≥ 1).
    pub chunk_size: usize,
    /// Write `volatility.csv` (one row per vehicle and run). Default true.
    pub volatility: bool,
}

/// Why a campaign could not run or merge.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// A job's set-up is invalid (nothing ran).
    #[error("job {job} ({key}): {source}")]
    Setup {
        /// Job index.
        job: usize,
        /// Its key cells.
        key: String,
        /// The reason.
        #[source]
        source: RingError,
    },
    /// `chunk_size` is 0.
    #[error("chunk_size must be >= 1")]
    ChunkSize,
    /// The folder holds another campaign.
    #[error("`{dir}` holds another ring campaign (hash {found}, expected {expected}); use another --out")]
    DifferentJobs {
        /// The folder.
        dir: PathBuf,
        /// Hash found.
        found: String,
        /// Hash of this campaign.
        expected: String,
    },
    /// Chunks missing at merge time.
    #[error("chunks missing: {0:?}")]
    MissingChunks(Vec<usize>),
    /// A file could not be read or created.
    #[error("cannot access `{path}`: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// What a campaign run did.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOutcome {
    /// Chunks of the campaign.
    pub chunks_total: usize,
    /// Chunks computed now.
    pub chunks_computed: usize,
    /// Chunks reused from an earlier run.
    pub chunks_reused: usize,
    /// Vehicle updates computed now.
    pub vehicle_updates: u64,
    /// Every row, in job order, once all chunks exist.
    pub rows: Option<Vec<RunRow>>,
    /// Final files written.
    pub files: Vec<PathBuf>,
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    jobs_hash: String,
    base: RingSetup,
    jobs: Vec<String>,
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl RingCampaign {
    /// A campaign with default chunking and volatility output.
    pub fn new(base: RingSetup, jobs: Vec<RingJob>) -> Self {
        Self {
            base,
            jobs,
            chunk_size: DEFAULT_RING_CHUNK,
            volatility: true,
        }
    }

    /// Number of chunk files.
    pub fn chunk_count(&self) -> usize {
        self.jobs.len().div_ceil(self.chunk_size.max(1))
    }

    fn chunk_jobs(&self, c: usize) -> std::ops::Range<usize> {
        let s = self.chunk_size.max(1);
        c * s..((c + 1) * s).min(self.jobs.len())
    }

    fn keys(&self) -> Vec<String> {
        self.jobs.iter().map(RingJob::key).collect()
    }

    fn hash(&self) -> String {
        let mut text = serde_json::to_string(&self.base).unwrap_or_default();
        text.push_str(&format!("|{}|{}|", self.chunk_size, self.volatility));
        for k in self.keys() {
            text.push_str(&k);
            text.push('\n');
        }
        format!("{:016x}", fnv1a64(text.as_bytes()))
    }

    fn validate(&self) -> Result<(), CampaignError> {
        if self.chunk_size == 0 {
            return Err(CampaignError::ChunkSize);
        }
        for (j, job) in self.jobs.iter().enumerate() {
            job.setup(&self.base)
                .validate()
                .map_err(|source| CampaignError::Setup {
                    job: j,
                    key: job.key(),
                    source,
                })?;
        }
        Ok(())
    }
}

fn chunk_paths(dir: &Path, c: usize) -> (PathBuf, PathBuf) {
    let d = dir.join("chunks");
    (
        d.join(format!("ring-{c:06}-runs.csv")),
        d.join(format!("ring-{c:06}-volatility.csv")),
    )
}

/// The chunk's rows if its files exist and match its jobs.
fn read_chunk(campaign: &RingCampaign, dir: &Path, c: usize) -> Option<Vec<RunRow>> {
    let (runs, vol) = chunk_paths(dir, c);
    if campaign.volatility && !vol.exists() {
        return None;
    }
    let text = fs::read_to_string(runs).ok()?;
    let rows = output::parse_runs(&text).ok()?;
    let expected: Vec<String> = campaign.jobs[campaign.chunk_jobs(c)]
        .iter()
        .map(RingJob::key)
        .collect();
    let found: Vec<String> = rows.iter().map(RunRow::key).collect();
    // exact bytes: the text must be what we would write for these rows
    let again = format!("{RUNS_HEADER}\n{}", output::runs_lines(&rows).ok()?);
    (found == expected && again == text).then_some(rows)
}

fn compute_chunk(
    campaign: &RingCampaign,
    dir: &Path,
    c: usize,
) -> Result<(Vec<RunRow>, u64), CampaignError> {
    let results: Vec<(RunRow, String, u64)> = campaign.jobs[campaign.chunk_jobs(c)]
        .par_iter()
        .enumerate()
        .map(|(k, job)| {
            let setup = job.setup(&campaign.base);
            let sim = RingSimulation::new(&setup).map_err(|source| CampaignError::Setup {
                job: campaign.chunk_jobs(c).start + k,
                key: job.key(),
                source,
            })?;
            let o = sim.run();
            let vol = if campaign.volatility {
                output::volatility_lines(&job.composition, job.density_per_km, job.seed, &o)
            } else {
                String::new()
            };
            Ok((
                RunRow::new(&job.composition, job.density_per_km, job.seed, &o),
                vol,
                o.vehicle_updates,
            ))
        })
        .collect::<Result<_, CampaignError>>()?;
    let rows: Vec<RunRow> = results.iter().map(|r| r.0.clone()).collect();
    let (runs_path, vol_path) = chunk_paths(dir, c);
    if campaign.volatility {
        let mut text = format!("{VOLATILITY_HEADER}\n");
        for r in &results {
            text.push_str(&r.1);
        }
        write_atomic(&vol_path, text.as_bytes())?;
    }
    let text = format!("{RUNS_HEADER}\n{}", output::runs_lines(&rows)?);
    write_atomic(&runs_path, text.as_bytes())?;
    Ok((rows, results.iter().map(|r| r.2).sum()))
}

fn progress(enabled: bool, chunks: usize) -> ProgressBar {
    if !(enabled && std::io::stderr().is_terminal()) || chunks == 0 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(chunks as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{elapsed_precise} {wide_bar} {pos}/{len} chunks, {per_sec}, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// Runs (or resumes) the campaign into `dir`; assembles `runs.csv` (and
/// `volatility.csv`) once every chunk exists.
pub fn run_campaign(
    campaign: &RingCampaign,
    dir: &Path,
    options: &SweepOptions,
) -> Result<CampaignOutcome, CampaignError> {
    campaign.validate()?;
    fs::create_dir_all(dir.join("chunks")).map_err(io(dir))?;
    let hash = campaign.hash();
    let manifest_path = dir.join("ring.json");
    match fs::read_to_string(&manifest_path) {
        Ok(text) => {
            let found = serde_json::from_str::<Manifest>(&text)
                .map(|m| m.jobs_hash)
                .unwrap_or_else(|_| "unreadable".into());
            if found != hash {
                return Err(CampaignError::DifferentJobs {
                    dir: dir.to_path_buf(),
                    found,
                    expected: hash,
                });
            }
        }
        Err(_) => {
            let m = Manifest {
                jobs_hash: hash,
                base: campaign.base.clone(),
                jobs: campaign.keys(),
            };
            let text = serde_json::to_string_pretty(&m).unwrap_or_default();
            write_atomic(&manifest_path, text.as_bytes())?;
        }
    }
    if options.shard.is_none() {
        remove_stale_temporaries(dir);
    }
    let total = campaign.chunk_count();
    let mut rows: Vec<Option<Vec<RunRow>>> =
        (0..total).map(|c| read_chunk(campaign, dir, c)).collect();
    let reused = rows.iter().filter(|r| r.is_some()).count();
    let mine = |c: usize| options.shard.is_none_or(|s: Shard| s.owns(c));
    let mut pending: Vec<usize> = (0..total)
        .filter(|&c| rows[c].is_none() && mine(c))
        .collect();
    if let Some(limit) = options.max_new_chunks {
        pending.truncate(limit);
    }
    let bar = progress(options.progress, pending.len());
    let computed: Vec<(usize, Vec<RunRow>, u64)> = pending
        .par_iter()
        .map(|&c| {
            let r = compute_chunk(campaign, dir, c).map(|(rows, u)| (c, rows, u));
            bar.inc(1);
            r
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    let mut updates = 0;
    let chunks_computed = computed.len();
    for (c, r, u) in computed {
        rows[c] = Some(r);
        updates += u;
    }
    let mut outcome = CampaignOutcome {
        chunks_total: total,
        chunks_computed,
        chunks_reused: reused,
        vehicle_updates: updates,
        rows: None,
        files: Vec::new(),
    };
    if rows.iter().all(Option::is_some) {
        outcome.files = assemble(campaign, &[dir.to_path_buf()], dir)?;
        outcome.rows = Some(rows.into_iter().flatten().flatten().collect());
    }
    Ok(outcome)
}

/// Removes the temporary files (`.<name>.<pid>.<k>.tmp`) a killed run left in `dir` and
/// `dir/chunks`; only unsharded runs do it (shards may share a folder and be writing).
fn remove_stale_temporaries(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("chunks")] {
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

fn assemble(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    let mut runs = format!("{RUNS_HEADER}\n");
    let mut vol = format!("{VOLATILITY_HEADER}\n");
    let mut missing = Vec::new();
    for c in 0..campaign.chunk_count() {
        let Some(d) = dirs.iter().find(|d| read_chunk(campaign, d, c).is_some()) else {
            missing.push(c);
            continue;
        };
        let (rp, vp) = chunk_paths(d, c);
        let text = fs::read_to_string(&rp).map_err(io(&rp))?;
        runs.extend(text.lines().skip(1).map(|l| format!("{l}\n")));
        if campaign.volatility {
            let text = fs::read_to_string(&vp).map_err(io(&vp))?;
            vol.extend(text.lines().skip(1).map(|l| format!("{l}\n")));
        }
    }
    if !missing.is_empty() {
        return Err(CampaignError::MissingChunks(missing));
    }
    let mut files = vec![out.join("runs.csv")];
    write_atomic(&files[0], runs.as_bytes())?;
    if campaign.volatility {
        files.push(out.join("volatility.csv"));
        write_atomic(&files[1], vol.as_bytes())?;
    }
    Ok(files)
}

/// Assembles the final files of a sharded campaign from the shard folders into `out`;
/// errors naming the chunks no folder holds.
pub fn merge(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    fs::create_dir_all(out).map_err(io(out))?;
    assemble(campaign, dirs, out)
}

/// The job list for explicit (N, R) pairs (the throughput figure's panels): for each
/// density, `eidm` and `acc` once, then each pair's platoon compositions, then seeds.
pub fn jobs_for_pairs(
    densities: &[f64],
    compositions: &[String],
    pairs: &[(usize, f64)],
    seeds: &[u64],
) -> Result<Vec<RingJob>, RingError> {
    let mut out = Vec::new();
    for &d in densities {
        let base: Vec<String> = compositions
            .iter()
            .filter(|c| *c == "eidm" || *c == "acc")
            .cloned()
            .collect();
        out.extend(jobs(&[d], &base, &[], &[], seeds)?);
        let platoon: Vec<String> = compositions
            .iter()
            .filter(|c| *c != "eidm" && *c != "acc")
            .cloned()
            .collect();
        for &(n, r) in pairs {
            out.extend(jobs(&[d], &platoon, &[n], &[r], seeds)?);
        }
    }
    Ok(out)
}
