//! Ring campaigns (docs/model.md, *Ring road*: 380 experiments × 10 seeds, or any subset), on the chunk
//! engine the sweeps run on: [`SweepOptions`] (shard `K/M`, time-boxing, progress bar),
//! [`Shard`](crate::campaign::sweep::Shard) ownership of chunks,
//! [`output::write_atomic`](crate::output::write_atomic) for every file.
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
//!   [`merge`] checks that the shard folders hold this campaign and every chunk exactly
//!   once, then assembles the final files.

use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sim_core::FieldError;

use crate::campaign::chunked::{
    self, chunk_range, fnv1a64, ChunkState, ChunkedJob, ComputedChunk, Counters, ShardSet,
    CHUNKS_DIR,
};
use crate::campaign::progress::{Progress, Work};
use crate::campaign::{CampaignError, CampaignKind, SweepOptions};
use crate::error::SetupError;
use crate::output::csv::runs::RunRow;
use crate::output::csv::{runs, volatility};
use crate::par::prelude::*;
use crate::ring::{Composition, Followers, RingOutcome, RingSetup, RingSimulation};

/// The ten densities of docs/model.md, *Ring road* [veh/km].
pub const STUDY_DENSITIES: [f64; 10] = [
    10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0,
];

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
        runs::key_cells(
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
) -> Result<Vec<RingJob>, SetupError> {
    let mut out = Vec::new();
    for label in compositions {
        if Composition::from_label(label, 2, 0.0).is_none() {
            return Err(FieldError::new("compositions", label, "eidm, acc, P, L, G or mix").into());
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
                for followers in Followers::ALL {
                    if compositions.iter().any(|c| c == followers.label()) {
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

    fn chunk_jobs(&self, c: usize) -> Range<usize> {
        chunk_range(c, self.chunk_size.max(1), self.jobs.len())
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
            return Err(CampaignError::ZeroChunkSize);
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
    let d = dir.join(CHUNKS_DIR);
    (
        d.join(format!("ring-{c:06}-runs.csv")),
        d.join(format!("ring-{c:06}-volatility.csv")),
    )
}

/// The chunk's rows if its files exist and match its jobs. Both files are read under
/// their schemas ([`runs::SCHEMA`], [`volatility::SCHEMA`]: a header that does not match
/// is an error naming the file and the column; the runs file may lack the columns added
/// later, see [`runs`]) and must re-serialise to their own bytes;
/// the volatility file (written first) must exist when the campaign writes one.
fn read_chunk(campaign: &RingCampaign, dir: &Path, c: usize) -> ChunkState<Vec<RunRow>> {
    let (runs_path, vol_path) = chunk_paths(dir, c);
    let text = match fs::read_to_string(&runs_path) {
        Ok(text) => text,
        // the volatility file alone: a chunk cut short between its two files
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return if campaign.volatility && vol_path.exists() {
                ChunkState::Corrupt(runs_path, "missing".into())
            } else {
                ChunkState::Missing
            };
        }
        Err(e) => return ChunkState::Corrupt(runs_path, e.to_string()),
    };
    if campaign.volatility {
        if let Err(reason) = check_volatility_chunk(&vol_path) {
            return ChunkState::Corrupt(vol_path, reason);
        }
    }
    let rows = match runs::SCHEMA.read_all(&runs_path.display().to_string(), &text) {
        Ok(rows) => rows,
        Err(e) => return ChunkState::Corrupt(runs_path, e.to_string()),
    };
    let jobs = campaign.chunk_jobs(c);
    let expected: Vec<String> = campaign.jobs[jobs.clone()]
        .iter()
        .map(RingJob::key)
        .collect();
    let found: Vec<String> = rows.iter().map(RunRow::key).collect();
    if found != expected {
        let reason = format!(
            "its rows are not those of jobs {}..{}",
            jobs.start, jobs.end
        );
        return ChunkState::Corrupt(runs_path, reason);
    }
    // exact bytes: the text must be what we would write for these rows in the file's
    // layout (a chunk written before the lane statistics lacks their columns: it is
    // reused, its rows' lane statistics empty)
    match runs::SCHEMA.write_in_layout_of(&rows, &text) {
        Ok(written) if written == text => ChunkState::Valid(rows),
        Ok(_) => ChunkState::Corrupt(
            runs_path,
            "rows do not re-serialise to the file's bytes".into(),
        ),
        Err(e) => ChunkState::Corrupt(runs_path, e.to_string()),
    }
}

/// Checks that a chunk's volatility file exists, reads under its schema and re-serialises
/// to its own bytes.
fn check_volatility_chunk(path: &Path) -> Result<(), String> {
    let text = match fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err("missing".into()),
        Err(e) => return Err(e.to_string()),
    };
    let rows = volatility::SCHEMA
        .read_all(&path.display().to_string(), &text)
        .map_err(|e| e.to_string())?;
    match volatility::SCHEMA.write(&rows, true) {
        Ok(written) if written == text => Ok(()),
        Ok(_) => Err("rows do not re-serialise to the file's bytes".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// The vehicle-steps a run of `setup` takes if it does not end early (collision).
fn planned_vehicle_steps(setup: &RingSetup) -> u64 {
    let steps = ((setup.warmup_s + setup.measure_s) / setup.dt_s)
        .round()
        .max(0.0) as u64;
    (setup.vehicle_count() as u64).saturating_mul(steps)
}

/// Progress reports per run: a long ring run shows its progress while it runs.
const PROGRESS_SLICES: u32 = 20;

/// Runs `sim` (built from `setup`) to its end in [`PROGRESS_SLICES`] pieces of simulated
/// time, reporting each piece's vehicle-steps to `progress`. Cutting a run into pieces
/// changes nothing in its outcome (see [`RingSimulation::run_until`]). The caller's stop
/// request is looked at between pieces.
fn run_reporting(
    mut sim: RingSimulation,
    setup: &RingSetup,
    progress: &Progress,
) -> Result<RingOutcome, CampaignError> {
    let planned = planned_vehicle_steps(setup);
    let end_s = setup.warmup_s + setup.measure_s;
    let mut reported = 0;
    for k in 1..=PROGRESS_SLICES {
        progress.check_stop()?;
        sim.run_until(end_s * f64::from(k) / f64::from(PROGRESS_SLICES));
        let due = (u128::from(planned) * u128::from(k) / u128::from(PROGRESS_SLICES)) as u64;
        progress.advance(due - reported);
        reported = due;
    }
    sim.run_until(f64::INFINITY);
    progress.job_done(planned - reported);
    Ok(sim.finish())
}

impl ChunkedJob for RingCampaign {
    type Rows = Vec<RunRow>;
    type Context = ();
    const PROGRESS_UNIT: &'static str = "runs";
    const KIND: CampaignKind = CampaignKind::RingCampaign;

    fn chunk_count(&self) -> usize {
        RingCampaign::chunk_count(self)
    }

    fn chunk_jobs(&self, chunk: usize) -> Range<usize> {
        RingCampaign::chunk_jobs(self, chunk)
    }

    fn manifest_path(&self, dir: &Path) -> PathBuf {
        dir.join("ring.json")
    }

    fn final_files(&self) -> &'static [&'static str] {
        // with the figures and the trace a ring file's runner adds
        &[
            runs::FILE,
            volatility::FILE,
            "figure_throughput.svg",
            "figure_volatility.svg",
            "trace.csv",
        ]
    }

    fn jobs_hash(&self) -> String {
        self.hash()
    }

    /// A manifest that cannot be read counts as absent; one that does not parse records
    /// the hash `unreadable`.
    fn recorded_hash(&self, dir: &Path) -> Result<Option<String>, CampaignError> {
        Ok(fs::read_to_string(self.manifest_path(dir))
            .ok()
            .map(|text| {
                serde_json::from_str::<Manifest>(&text)
                    .map(|m| m.jobs_hash)
                    .unwrap_or_else(|_| "unreadable".into())
            }))
    }

    fn manifest_text(&self, _dir: &Path) -> Result<String, CampaignError> {
        let m = Manifest {
            jobs_hash: self.hash(),
            base: self.base.clone(),
            jobs: self.keys(),
        };
        Ok(serde_json::to_string_pretty(&m).unwrap_or_default())
    }

    fn read_chunk(&self, dir: &Path, chunk: usize) -> ChunkState<Vec<RunRow>> {
        read_chunk(self, dir, chunk)
    }

    fn prepare(&self, _pending: &[usize]) -> Result<((), Counters), CampaignError> {
        Ok(((), Counters::default()))
    }

    fn chunk_work(&self, chunk: usize) -> Work {
        self.jobs[self.chunk_jobs(chunk)]
            .iter()
            .map(|job| Work {
                cost: planned_vehicle_steps(&job.setup(&self.base)),
                jobs: 1,
            })
            .sum()
    }

    /// The chunk's runs (in parallel); `volatility` is written before `runs`.
    fn compute_chunk(
        &self,
        _context: &(),
        dir: &Path,
        c: usize,
        progress: &Progress,
    ) -> Result<ComputedChunk<Vec<RunRow>>, CampaignError> {
        let results: Vec<(RunRow, Vec<volatility::VolatilityRow>, u64)> = self.jobs
            [self.chunk_jobs(c)]
        .par_iter()
        .enumerate()
        .map(|(k, job)| {
            let setup = job.setup(&self.base);
            let sim = RingSimulation::new(&setup).map_err(|source| CampaignError::Setup {
                job: self.chunk_jobs(c).start + k,
                key: job.key(),
                source,
            })?;
            let o = run_reporting(sim, &setup, progress)?;
            let vol = if self.volatility {
                volatility::volatility_rows(&job.composition, job.density_per_km, job.seed, &o)
            } else {
                Vec::new()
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
        let mut files = Vec::with_capacity(2);
        if self.volatility {
            let text = volatility::SCHEMA.write(results.iter().flat_map(|r| &r.1), true)?;
            files.push((vol_path, text.into_bytes()));
        }
        let text = runs::SCHEMA.write(&rows, true)?;
        files.push((runs_path, text.into_bytes()));
        Ok(ComputedChunk {
            rows,
            files,
            counters: Counters {
                vehicle_updates: results.iter().map(|r| r.2).sum(),
                ..Counters::default()
            },
        })
    }
}

/// Runs (or resumes) the campaign into `dir`; assembles `runs.csv` (and
/// `volatility.csv`) once every chunk exists.
pub fn run_campaign(
    campaign: &RingCampaign,
    dir: &Path,
    options: &SweepOptions,
) -> Result<CampaignOutcome, CampaignError> {
    campaign.validate()?;
    CampaignError::create_folder(dir)?;
    fs::create_dir_all(dir.join(CHUNKS_DIR)).map_err(CampaignError::io(dir))?;
    let run = chunked::run_chunks(campaign, dir, options)?;
    let mut outcome = CampaignOutcome {
        chunks_total: campaign.chunk_count(),
        chunks_computed: run.computed,
        chunks_reused: run.reused,
        vehicle_updates: run.counters.vehicle_updates,
        rows: None,
        files: Vec::new(),
    };
    if let Some(rows) = run.rows.into_iter().collect::<Option<Vec<_>>>() {
        let dirs = [dir.to_path_buf()];
        let chunks: Vec<_> = rows.into_iter().map(|r| (0, r)).collect();
        outcome.files = write_final(campaign, &dirs, &chunks, dir)?;
        outcome.rows = Some(chunks.into_iter().flat_map(|(_, r)| r).collect());
    }
    Ok(outcome)
}

/// Writes `runs.csv` (and `volatility.csv`, from the chunks' files in `dirs`) of the
/// campaign's `chunks` into `out`.
fn write_final(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    chunks: &[chunked::Held<Vec<RunRow>>],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    let runs = runs::SCHEMA.write(chunks.iter().flat_map(|(_, rows)| rows), true)?;
    let mut files = vec![(runs::FILE, runs)];
    if campaign.volatility {
        let mut vol = format!("{}\n", volatility::SCHEMA.header());
        for (c, &(k, _)) in chunks.iter().enumerate() {
            let (_, vp) = chunk_paths(&dirs[k], c);
            let text = fs::read_to_string(&vp).map_err(CampaignError::io(&vp))?;
            vol.extend(text.lines().skip(1).map(|l| format!("{l}\n")));
        }
        files.push((volatility::FILE, vol));
    }
    Ok(crate::output::write_files(out, files)?)
}

/// Assembles the final files of a sharded campaign from the shard folders into `out`,
/// after checking that every folder holds this campaign (its `ring.json`) and that every
/// chunk is intact in exactly one of them. The manifest and the chunks are copied into
/// `out` too, so it becomes a complete campaign folder: resuming it recomputes nothing,
/// and it can be merged again.
///
/// Errors name the folder given twice or holding another campaign, the chunk held twice,
/// the corrupt chunk file, or the chunks no folder holds.
pub fn merge(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    let set = ShardSet::open(dirs)?;
    set.check_jobs(campaign)?;
    let chunks = set.chunks(campaign)?;
    CampaignError::create_folder(out)?;
    chunked::claim_folder(campaign, out)?;
    // the volatility file first, as a run writes them: a runs file never exists alone
    set.copy_chunks(&chunks, out, |dir, c| {
        let (runs, volatility) = chunk_paths(dir, c);
        if campaign.volatility {
            vec![volatility, runs]
        } else {
            vec![runs]
        }
    })?;
    write_final(campaign, dirs, &chunks, out)
}

/// The job list for explicit (N, R) pairs (the throughput figure's panels): for each
/// density, `eidm` and `acc` once, then each pair's platoon compositions, then seeds.
pub fn jobs_for_pairs(
    densities: &[f64],
    compositions: &[String],
    pairs: &[(usize, f64)],
    seeds: &[u64],
) -> Result<Vec<RingJob>, SetupError> {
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
