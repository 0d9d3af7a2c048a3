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
//!   `campaign::merge` checks that the shard folders hold this campaign and every chunk
//!   exactly once, then assembles the final files, the figure the manifest records
//!   included.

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

/// The figure a finished ring campaign draws next to its CSVs (recorded in its manifest,
/// so that a merge of its shard folders draws it too; see `campaign::merge` (with `plots`)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CampaignFigure {
    /// `figure_throughput.svg`: throughput against density, one panel per (N, R) (the
    /// `ring_throughput` example's figure).
    Throughput {
        /// The panels' (N, R).
        panels: Vec<(usize, f64)>,
    },
    /// `figure_volatility.svg`: volatility box plots, one panel per density (the
    /// `ring_volatility` example's figure; needs the volatility file).
    Volatility,
}

impl CampaignFigure {
    /// The figure's file name.
    pub fn file_name(&self) -> &'static str {
        match self {
            Self::Throughput { .. } => "figure_throughput.svg",
            Self::Volatility => "figure_volatility.svg",
        }
    }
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
    /// The figure drawn once every run is done. Default none.
    pub figure: Option<CampaignFigure>,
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

/// `ring.json`. The chunking and what the campaign writes are recorded so that a merge
/// needs nothing but the shard folders (manifests written before lack them).
#[derive(Serialize, Deserialize)]
struct Manifest {
    jobs_hash: String,
    base: RingSetup,
    jobs: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    chunk_size: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    volatility: Option<bool>,
    /// Not hashed: the same runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    figure: Option<CampaignFigure>,
}

impl RingCampaign {
    /// A campaign with default chunking and volatility output.
    pub fn new(base: RingSetup, jobs: Vec<RingJob>) -> Self {
        Self {
            base,
            jobs,
            chunk_size: DEFAULT_RING_CHUNK,
            volatility: true,
            figure: None,
        }
    }

    /// The campaign `dir`'s manifest records (`ring.json`, as a run of this version
    /// writes it).
    pub(crate) fn from_manifest(dir: &Path) -> Result<Self, CampaignError> {
        let path = dir.join(MANIFEST_FILE);
        let text = fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                CampaignError::NoManifest {
                    kind: CampaignKind::RingCampaign,
                    path: path.clone(),
                }
            } else {
                CampaignError::io(&path)(e)
            }
        })?;
        let corrupt = |message: String| CampaignError::CorruptManifest {
            path: path.clone(),
            message,
        };
        let m: Manifest = serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
        let (Some(chunk_size), Some(volatility)) = (m.chunk_size, m.volatility) else {
            return Err(corrupt(
                "written by an older version, without the chunking: run the shard again \
                 (it resumes, recomputing nothing) to bring it up to date"
                    .into(),
            ));
        };
        let jobs = m
            .jobs
            .iter()
            .map(|key| parse_job_key(key).ok_or_else(|| corrupt(format!("job key `{key}`"))))
            .collect::<Result<Vec<_>, _>>()?;
        let campaign = Self {
            base: m.base,
            jobs,
            chunk_size,
            volatility,
            figure: m.figure,
        };
        if campaign.hash() != m.jobs_hash {
            return Err(corrupt(format!(
                "recorded hash {} does not match its job list ({})",
                m.jobs_hash,
                campaign.hash()
            )));
        }
        Ok(campaign)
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

/// Name of the manifest.
const MANIFEST_FILE: &str = "ring.json";

/// The job of a key `composition,n,r,density,seed` ([`RingJob::key`]), if it is one.
fn parse_job_key(key: &str) -> Option<RingJob> {
    let cells: Vec<&str> = key.split(',').collect();
    let [label, n, r, density, seed] = cells[..] else {
        return None;
    };
    let (n, r) = match (n, r) {
        ("", "") => (0, 0.0),
        (n, r) => (n.parse().ok()?, r.parse().ok()?),
    };
    let job = RingJob {
        composition: Composition::from_label(label, n, r)?,
        density_per_km: density.parse().ok()?,
        seed: seed.parse().ok()?,
    };
    (job.key() == key).then_some(job)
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
        dir.join(MANIFEST_FILE)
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
            chunk_size: Some(self.chunk_size),
            volatility: Some(self.volatility),
            figure: self.figure.clone(),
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

/// `runs.csv` (and `volatility.csv`, from the chunks' files in `dirs`) of the campaign's
/// `chunks`, formatted.
fn final_csvs(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    chunks: &[chunked::Held<Vec<RunRow>>],
) -> Result<Vec<(&'static str, String)>, CampaignError> {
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
    Ok(files)
}

/// Writes `runs.csv` (and `volatility.csv`) of the campaign's `chunks` into `out`.
fn write_final(
    campaign: &RingCampaign,
    dirs: &[PathBuf],
    chunks: &[chunked::Held<Vec<RunRow>>],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    Ok(crate::output::write_files(
        out,
        final_csvs(campaign, dirs, chunks)?,
    )?)
}

/// A checked merge of ring shard folders, nothing written yet (see
/// `campaign::merge` (with `plots`)).
pub(crate) struct RingMerge {
    /// The campaign the manifests record.
    pub campaign: RingCampaign,
    /// Every row, in job order.
    pub rows: Vec<RunRow>,
    /// The chunk files to copy into the output folder (the volatility file first, as a
    /// run writes them), then `runs.csv` (and `volatility.csv`).
    pub files: Vec<(PathBuf, Vec<u8>)>,
    /// How many of `files` are chunk files.
    pub chunk_files: usize,
}

/// Checks the folders of a sharded ring campaign for a merge into `out`: every folder's
/// manifest records the first one's campaign (figure included), every chunk is intact in
/// exactly one of them, `out` holds no other campaign; reads the chunks and formats the
/// final CSVs. Nothing is written.
///
/// Errors name the folder given twice or holding another campaign, the chunk held twice,
/// the corrupt chunk file, the unfinished shard's folder, or the chunks no folder holds.
pub(crate) fn plan_merge(dirs: &[PathBuf], out: &Path) -> Result<RingMerge, CampaignError> {
    let set = ShardSet::open(dirs)?;
    let campaign = RingCampaign::from_manifest(&dirs[0])?;
    set.check_jobs(&campaign)?;
    let chunks = set.chunks(&campaign)?;
    chunked::check_output(&campaign, out)?;
    // the volatility file first, as a run writes them: a runs file never exists alone
    let mut files = set.chunk_copies(&chunks, out, |dir, c| {
        let (runs, volatility) = chunk_paths(dir, c);
        if campaign.volatility {
            vec![volatility, runs]
        } else {
            vec![runs]
        }
    })?;
    let chunk_files = files.len();
    for (name, text) in final_csvs(&campaign, dirs, &chunks)? {
        files.push((out.join(name), text.into_bytes()));
    }
    let rows = chunks.into_iter().flat_map(|(_, r)| r).collect();
    Ok(RingMerge {
        campaign,
        rows,
        files,
        chunk_files,
    })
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
