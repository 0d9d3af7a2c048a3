//! The sweep engine: large single-platoon campaigns, resumable and shardable.
//!
//! A [`Sweep`] is an ordered list of jobs (one configuration under one [`PlatoonSetup`]),
//! grouped by (set-up, N). [`run_sweep`] computes each group's
//! [`Baselines`](crate::metrics::Baselines) once (through [`Scorer`]), runs the jobs on
//! all cores of the current rayon pool and writes the results in **chunks** of
//! [`Sweep::chunk_size`] consecutive jobs:
//!
//! ```text
//! DIR/sweep.json                        manifest: the whole job list and its hash
//! DIR/chunks/chunk-000000.csv           configs.csv rows of jobs 0..64 (with header)
//! DIR/chunks/chunk-000000-vehicles.csv  vehicles.csv rows of the same jobs
//! DIR/chunks/…
//! DIR/shard-2-of-4.done                 (sharded runs) every chunk of shard 2/4 is present
//! DIR/configs.csv, DIR/vehicles.csv     assembled from the chunks in order, once all exist
//! ```
//!
//! - **Deterministic**: rows come out in job order, byte for byte the same on any number
//!   of threads (every run is seeded by the set-up alone).
//! - **Resumable**: every file is written with [`output::write_atomic`], so a killed run
//!   (even `kill -9`) loses at most the chunks in flight and never leaves a corrupt file.
//!   A rerun into the same folder reuses every chunk that parses back to exactly its own
//!   bytes with the expected configurations (a corrupt or partial chunk is recomputed).
//!   Temporary files a killed run left behind are removed by the next unsharded run.
//!   A rerun with a *different* job list into the same folder is an error
//!   ([`CampaignError::DifferentJobs`]), never a silent mix.
//! - **Shardable**: with [`SweepOptions::shard`] = `K/M` (1-based K, see [`Shard`]) a run
//!   computes only the chunks c with `c mod M = K − 1` (leaving `shard-K-of-M.started`,
//!   then `shard-K-of-M.done`); `campaign::merge` combines the shard folders (or one
//!   folder the shards shared), checks that no chunk is missing or duplicated and writes
//!   every final file, the worst-case table the manifest records included.
//! - Progress (cost-weighted ETA) goes to stderr: a bar on a terminal, plain lines
//!   otherwise ([`SweepOptions::progress`]).
//!
//! ```no_run
//! use mixplat::campaign::sweep::{run_sweep, Sweep, SweepGroup, SweepOptions, DEFAULT_CHUNK_SIZE};
//! use mixplat::{PlatoonSetup, ScenarioKind};
//! use vehicles::topology::{parse_alphabet, AllConfigurations};
//!
//! let plg = parse_alphabet("PLG")?;
//! let setup = PlatoonSetup::new(ScenarioKind::Braking);
//! let groups = [4, 8]
//!     .map(|n| SweepGroup::new(setup.clone(), AllConfigurations::new(n, &plg).collect()));
//! let sweep = Sweep::new(groups.to_vec(), DEFAULT_CHUNK_SIZE)?;
//! // on a cluster: each task runs `shard: Some("K/M".parse()?)` into its own folder,
//! // then `mixplat::campaign::merge::merge(&folders, out)` assembles the final files
//! let outcome = run_sweep(&sweep, "results/sweep".as_ref(), &SweepOptions::default())?;
//! assert_eq!(outcome.rows.map(|r| r.len()), Some(27 + 2187));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeSet;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vehicles::Configuration;

use crate::campaign::chunked::{
    self, chunk_range, fnv1a64, ChunkState, ChunkedJob, ComputedChunk, Counters, ShardSet,
    CHUNKS_DIR,
};
use crate::campaign::progress::{Progress, Work};
use crate::campaign::{CampaignError, CampaignKind};
pub use crate::campaign::{Shard, SweepOptions};
use crate::metrics::ConfigMetrics;
use crate::output::csv::vehicles::VehicleRow;
use crate::output::csv::{self as schema};
use crate::output::{self, OutputError};
use crate::par::prelude::*;
use crate::platoon::scenario::{PlatoonSetup, ScenarioKind};
use crate::platoon::study::{follower_kinds, Scorer, StudyError, UserLaws};

/// Jobs per chunk unless told otherwise.
pub const DEFAULT_CHUNK_SIZE: usize = 64;

/// Format tag of `sweep.json`.
const MANIFEST_FORMAT: &str = "mixplat-sweep/1";
/// Name of the manifest.
const MANIFEST_FILE: &str = "sweep.json";

/// Configurations of one N run under one set-up (one baseline set).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGroup {
    /// The set-up of every run of the group.
    pub setup: PlatoonSetup,
    /// The configurations, all of the same N, in output order.
    pub configs: Vec<Configuration>,
}

impl SweepGroup {
    /// A group.
    pub fn new(setup: PlatoonSetup, configs: Vec<Configuration>) -> Self {
        Self { setup, configs }
    }

    /// N (0 for an empty group).
    pub fn n(&self) -> usize {
        self.configs.first().map_or(0, Configuration::len)
    }
}

/// One reported selection of a campaign: the configurations of one alphabet (or an
/// explicit list, `alphabet` empty) within one sweep group.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Index of the sweep group.
    pub group: usize,
    /// The alphabet's letters as written (empty for an explicit list).
    pub alphabet: String,
    /// Its configurations.
    pub configs: BTreeSet<Configuration>,
}

/// The worst-case table a finished sweep writes next to its CSVs (`worst_cases.csv` and
/// one distribution figure per (scenario, N), see [`crate::experiments::worst_cases`]),
/// recorded in the manifest so that a merge of shard folders writes it too.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCaseReport {
    /// What the table reports, in group order.
    pub selections: Vec<Selection>,
    /// Whether the groups differ in seed, comm mode or election (then the table gets
    /// `seed,comm,election` columns).
    pub varied_axes: bool,
    /// Whether the groups are the same configurations under several beacon-phase seeds,
    /// reported together: each configuration's min / median / max over the seeds
    /// (`worst_cases --seeds`).
    pub over_seeds: bool,
}

/// A [`Selection`] as `sweep.json` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ManifestSelection {
    group: usize,
    alphabet: String,
    configs: Vec<String>,
}

/// A [`WorstCaseReport`] as `sweep.json` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ManifestReport {
    varied_axes: bool,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    over_seeds: bool,
    selections: Vec<ManifestSelection>,
}

impl ManifestReport {
    fn of(report: &WorstCaseReport) -> Self {
        Self {
            varied_axes: report.varied_axes,
            over_seeds: report.over_seeds,
            selections: report
                .selections
                .iter()
                .map(|s| ManifestSelection {
                    group: s.group,
                    alphabet: s.alphabet.clone(),
                    configs: s.configs.iter().map(ToString::to_string).collect(),
                })
                .collect(),
        }
    }

    fn report(&self, groups: usize) -> Result<WorstCaseReport, String> {
        let mut selections = Vec::with_capacity(self.selections.len());
        for s in &self.selections {
            if s.group >= groups {
                return Err(format!(
                    "a worst-case selection of group {}, of {groups}",
                    s.group
                ));
            }
            let configs = s
                .configs
                .iter()
                .map(|c| c.parse::<Configuration>())
                .collect::<Result<_, _>>()
                .map_err(|e| e.to_string())?;
            selections.push(Selection {
                group: s.group,
                alphabet: s.alphabet.clone(),
                configs,
            });
        }
        Ok(WorstCaseReport {
            selections,
            varied_axes: self.varied_axes,
            over_seeds: self.over_seeds,
        })
    }
}

/// The job list as recorded in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ManifestGroup {
    scenario: ScenarioKind,
    n: usize,
    setup: PlatoonSetup,
    configs: Vec<String>,
}

/// What hashing covers: the chunking, every job and the name of the user laws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct JobList {
    chunk_size: usize,
    groups: Vec<ManifestGroup>,
    /// Absent for built-in laws only (so the hashes of such sweeps are as before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    user_laws: Option<String>,
}

/// The user laws a sweep runs, if any. Sweeps compare equal by the laws' name (which the
/// manifest records), not by the closures.
#[derive(Debug, Clone, Default)]
struct LawsOfSweep(Option<UserLaws>);

impl PartialEq for LawsOfSweep {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Manifest {
    format: String,
    jobs_hash: String,
    job_count: usize,
    chunk_count: usize,
    #[serde(flatten)]
    jobs: JobList,
    /// What the finished sweep reports besides its CSVs (not hashed: the same jobs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    worst_cases: Option<ManifestReport>,
}

/// An ordered, validated job list cut into chunks.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    groups: Vec<SweepGroup>,
    /// `starts[g]` = index of group g's first job; `starts[len]` = job count.
    starts: Vec<usize>,
    chunk_size: usize,
    hash: String,
    /// The name of the user laws (recorded in the manifest and hashed).
    laws_name: Option<String>,
    laws: LawsOfSweep,
    report: Option<WorstCaseReport>,
}

impl Sweep {
    /// Validates the groups (non-empty, one N per group, valid set-ups) and cuts the
    /// concatenated job list into chunks of `chunk_size` jobs.
    pub fn new(groups: Vec<SweepGroup>, chunk_size: usize) -> Result<Self, CampaignError> {
        if chunk_size == 0 {
            return Err(CampaignError::ZeroChunkSize);
        }
        if groups.is_empty() {
            return Err(CampaignError::Empty);
        }
        let mut starts = Vec::with_capacity(groups.len() + 1);
        let mut total = 0;
        for (g, group) in groups.iter().enumerate() {
            let n = group.n();
            if n == 0 {
                return Err(CampaignError::EmptyGroup(g));
            }
            if let Some(c) = group.configs.iter().find(|c| c.len() != n) {
                return Err(StudyError::MixedLengths(c.to_string(), c.len(), n).into());
            }
            group.setup.validate().map_err(StudyError::from)?;
            starts.push(total);
            total += group.configs.len();
        }
        starts.push(total);
        let mut sweep = Self {
            groups,
            starts,
            chunk_size,
            hash: String::new(),
            laws_name: None,
            laws: LawsOfSweep::default(),
            report: None,
        };
        sweep.hash = hash_jobs(&sweep.job_list());
        Ok(sweep)
    }

    /// The same sweep with every run (baselines included) on the user laws `laws` (as
    /// [`crate::platoon::study::run_study_with_laws`]). `name` stands for the laws in the
    /// manifest and its hash: a folder swept with other laws, or with the built-in ones,
    /// is refused rather than mixed, so give a new name whenever the laws change.
    pub fn with_laws(mut self, name: impl Into<String>, laws: UserLaws) -> Self {
        self.laws_name = Some(name.into());
        self.laws = LawsOfSweep(Some(laws));
        self.hash = hash_jobs(&self.job_list());
        self
    }

    /// The same sweep reporting `report` once finished (recorded in its manifest, so a
    /// merge of its shard folders writes the same table and figures; the job list and its
    /// hash are unchanged).
    pub fn with_worst_cases(mut self, report: WorstCaseReport) -> Self {
        self.report = Some(report);
        self
    }

    /// The worst-case table it writes once finished, if any.
    pub fn worst_cases(&self) -> Option<&WorstCaseReport> {
        self.report.as_ref()
    }

    fn job_list(&self) -> JobList {
        JobList {
            chunk_size: self.chunk_size,
            groups: self.groups.iter().map(manifest_group).collect(),
            user_laws: self.laws_name.clone(),
        }
    }

    /// The groups, in order.
    pub fn groups(&self) -> &[SweepGroup] {
        &self.groups
    }

    /// Number of jobs.
    pub fn job_count(&self) -> usize {
        self.starts[self.groups.len()]
    }

    /// Jobs per chunk.
    pub fn chunk_size(&self) -> usize {
        self.chunk_size
    }

    /// Number of chunks.
    pub fn chunk_count(&self) -> usize {
        self.job_count().div_ceil(self.chunk_size)
    }

    /// The jobs of chunk `chunk`.
    pub fn chunk_jobs(&self, chunk: usize) -> Range<usize> {
        chunk_range(chunk, self.chunk_size, self.job_count())
    }

    /// Job `job`: its group index and configuration.
    pub fn job(&self, job: usize) -> (usize, &Configuration) {
        let g = self.starts.partition_point(|&s| s <= job) - 1;
        (g, &self.groups[g].configs[job - self.starts[g]])
    }

    /// Hash (FNV-1a 64, hex) of the chunk size, every set-up and every configuration.
    pub fn jobs_hash(&self) -> &str {
        &self.hash
    }

    fn manifest(&self) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT.into(),
            jobs_hash: self.hash.clone(),
            job_count: self.job_count(),
            chunk_count: self.chunk_count(),
            jobs: self.job_list(),
            worst_cases: self.report.as_ref().map(ManifestReport::of),
        }
    }

    /// Rebuilds the sweep a manifest describes.
    fn from_manifest(path: &Path, m: Manifest) -> Result<Self, CampaignError> {
        let corrupt = |message: String| CampaignError::CorruptManifest {
            path: path.to_path_buf(),
            message,
        };
        if m.format != MANIFEST_FORMAT {
            return Err(corrupt(format!(
                "format `{}`, expected `{MANIFEST_FORMAT}`",
                m.format
            )));
        }
        let mut groups = Vec::with_capacity(m.jobs.groups.len());
        for g in &m.jobs.groups {
            let configs = g
                .configs
                .iter()
                .map(|c| c.parse::<Configuration>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| corrupt(e.to_string()))?;
            groups.push(SweepGroup::new(g.setup.clone(), configs));
        }
        let mut sweep = Sweep::new(groups, m.jobs.chunk_size)?;
        if let Some(report) = &m.worst_cases {
            sweep.report = Some(report.report(sweep.groups.len()).map_err(corrupt)?);
        }
        // a merge only copies chunks: the laws' name is enough to check the hash
        sweep.laws_name = m.jobs.user_laws;
        sweep.hash = hash_jobs(&sweep.job_list());
        if sweep.hash != m.jobs_hash {
            return Err(corrupt(format!(
                "recorded hash {} does not match its job list ({})",
                m.jobs_hash, sweep.hash
            )));
        }
        Ok(sweep)
    }
}

fn manifest_group(g: &SweepGroup) -> ManifestGroup {
    ManifestGroup {
        scenario: g.setup.scenario.kind(),
        n: g.n(),
        setup: g.setup.clone(),
        configs: g.configs.iter().map(ToString::to_string).collect(),
    }
}

fn hash_jobs(jobs: &JobList) -> String {
    // serde_json output of plain data is deterministic (fields in declaration order)
    let text = serde_json::to_string(jobs).unwrap_or_default();
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

/// What a sweep (or a merge) did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutcome {
    /// Chunks of the whole sweep.
    pub chunks_total: usize,
    /// Chunks computed by this call.
    pub chunks_computed: usize,
    /// Chunks found valid in the folder(s) and reused.
    pub chunks_reused: usize,
    /// Simulations run by this call (baselines included).
    pub simulations: u64,
    /// Control steps simulated by this call (Σ `RunSummary::steps`).
    pub steps: u64,
    /// Vehicle updates simulated by this call (Σ steps × N).
    pub vehicle_updates: u64,
    /// Every row in job order, when all chunks are present (`None` for an unfinished
    /// shard or a run stopped by `max_new_chunks`).
    pub rows: Option<Vec<ConfigMetrics>>,
    /// `configs.csv` and `vehicles.csv`, when written.
    pub files: Vec<PathBuf>,
}

impl SweepOutcome {
    /// Whether every chunk is present and the final CSVs were written.
    pub fn is_complete(&self) -> bool {
        self.rows.is_some()
    }
}

fn chunk_paths(dir: &Path, chunk: usize) -> (PathBuf, PathBuf) {
    let d = dir.join(CHUNKS_DIR);
    (
        d.join(format!("chunk-{chunk:06}.csv")),
        d.join(format!("chunk-{chunk:06}-vehicles.csv")),
    )
}

/// A configuration's row to read `configs.csv` cells into (zeros, no vehicles yet).
fn blank_row(scenario: ScenarioKind, config: &Configuration) -> ConfigMetrics {
    ConfigMetrics {
        scenario,
        config: config.clone(),
        delta_a: 0.0,
        delta_a_vehicle: 0,
        delta_a_peak: 0.0,
        delta_a_peak_vehicle: 0,
        delta_d: 0.0,
        delta_d_vehicle: 0,
        eta: 0.0,
        collided: false,
        vehicles: Vec::with_capacity(config.len() - 1),
    }
}

/// Parses the rows of a chunk back (exact: CSV numbers are shortest round-trip) and
/// checks them against the chunk's jobs; the file must re-serialise to its own bytes.
/// Both files are read by column name under their schemas ([`schema::configs::SCHEMA`],
/// [`schema::vehicles::SCHEMA`]); a header that does not match is an error naming the file and
/// the column.
fn parse_chunk(
    sweep: &Sweep,
    chunk: usize,
    (configs_file, configs_text): (&str, &str),
    (vehicles_file, vehicles_text): (&str, &str),
) -> Result<Vec<ConfigMetrics>, String> {
    let jobs = sweep.chunk_jobs(chunk);
    let mut rows = Vec::with_capacity(jobs.len());
    let text_of = |e: OutputError| e.to_string();
    let mut reader = schema::configs::SCHEMA
        .reader(configs_file, configs_text)
        .map_err(text_of)?;
    for job in jobs.clone() {
        let (g, config) = sweep.job(job);
        let scenario = sweep.groups[g].setup.scenario.kind();
        let mut row = blank_row(scenario, config);
        if !reader.read_into(&mut row).map_err(text_of)? {
            return Err(format!(
                "{} rows, expected {}",
                job - jobs.start,
                jobs.len()
            ));
        }
        if row.scenario != scenario || row.config != *config {
            return Err(format!(
                "row {} is `{},{},{}`, expected job {job} ({scenario},{},{config})",
                job - jobs.start + 1,
                row.scenario,
                row.n(),
                row.config,
                config.len(),
            ));
        }
        rows.push(row);
    }
    if !reader.at_end().map_err(text_of)? {
        return Err(format!("more than {} rows", jobs.len()));
    }
    let mut reader = schema::vehicles::SCHEMA
        .reader(vehicles_file, vehicles_text)
        .map_err(text_of)?;
    for row in &mut rows {
        for i in 1..row.config.len() {
            let mut v = VehicleRow::blank(row.scenario, row.config.clone(), i);
            if !reader.read_into(&mut v).map_err(text_of)? {
                return Err("vehicles file has too few rows".into());
            }
            if v.scenario != row.scenario || v.config != row.config || v.metrics.vehicle != i {
                return Err(format!(
                    "vehicles row for {} V{i} not where expected",
                    row.config
                ));
            }
            row.vehicles.push(v.metrics);
        }
    }
    if !reader.at_end().map_err(text_of)? {
        return Err("vehicles file has too many rows".into());
    }
    // exact round trip: header, quoting, numbers, line endings
    if output::configs_csv(&rows).map_err(text_of)? != configs_text {
        return Err("configs rows do not re-serialise to the file's bytes".into());
    }
    if output::vehicles_csv(&rows).map_err(text_of)? != vehicles_text {
        return Err("vehicles rows do not re-serialise to the file's bytes".into());
    }
    Ok(rows)
}

fn read_chunk(sweep: &Sweep, dir: &Path, chunk: usize) -> ChunkState<Vec<ConfigMetrics>> {
    let (cp, vp) = chunk_paths(dir, chunk);
    let read = |p: &Path| match fs::read(p) {
        Ok(bytes) => Ok(Some(bytes)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e.to_string()),
    };
    let (c, v) = match (read(&cp), read(&vp)) {
        (Ok(None), Ok(None)) => return ChunkState::Missing,
        (Err(e), _) | (Ok(None), Err(e)) => return ChunkState::Corrupt(cp, e),
        (_, Err(e)) => return ChunkState::Corrupt(vp, e),
        (Ok(None), Ok(Some(_))) => return ChunkState::Corrupt(cp, "missing".into()),
        (Ok(Some(_)), Ok(None)) => return ChunkState::Corrupt(vp, "missing".into()),
        (Ok(Some(c)), Ok(Some(v))) => (c, v),
    };
    let (Ok(c), Ok(v)) = (String::from_utf8(c), String::from_utf8(v)) else {
        return ChunkState::Corrupt(cp, "not UTF-8".into());
    };
    let name = |p: &Path| p.display().to_string();
    match parse_chunk(sweep, chunk, (&name(&cp), &c), (&name(&vp), &v)) {
        Ok(rows) => ChunkState::Valid(rows),
        Err(reason) => ChunkState::Corrupt(cp, reason),
    }
}

/// Reads `DIR/sweep.json` if present.
fn read_manifest(dir: &Path) -> Result<Option<(PathBuf, Manifest)>, CampaignError> {
    let path = dir.join(MANIFEST_FILE);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(CampaignError::io(&path)(e)),
    };
    let m: Manifest = serde_json::from_str(&text).map_err(|e| CampaignError::CorruptManifest {
        path: path.clone(),
        message: e.to_string(),
    })?;
    Ok(Some((path, m)))
}

/// Writes `configs.csv` and `vehicles.csv` of all rows into `dir`.
fn write_final(dir: &Path, rows: &[ConfigMetrics]) -> Result<Vec<PathBuf>, CampaignError> {
    let configs = output::configs_csv(rows)?;
    let vehicles = output::vehicles_csv(rows)?;
    Ok(output::write_files(
        dir,
        [
            (schema::configs::FILE, configs),
            (schema::vehicles::FILE, vehicles),
        ],
    )?)
}

/// The scorers of the groups a run's pending chunks touch: `built` and, per group, the
/// index of its scorer in `built`.
pub(crate) struct Scorers {
    built: Vec<Scorer>,
    of_group: Vec<Option<usize>>,
}

impl ChunkedJob for Sweep {
    type Rows = Vec<ConfigMetrics>;
    type Context = Scorers;
    const PROGRESS_UNIT: &'static str = "jobs";
    const KIND: CampaignKind = CampaignKind::Sweep;

    fn chunk_count(&self) -> usize {
        Sweep::chunk_count(self)
    }

    fn chunk_jobs(&self, chunk: usize) -> Range<usize> {
        Sweep::chunk_jobs(self, chunk)
    }

    fn manifest_path(&self, dir: &Path) -> PathBuf {
        dir.join(MANIFEST_FILE)
    }

    fn final_files(&self) -> &'static [&'static str] {
        // the campaign file's worst-case table (written by its runner) is the sweep's too
        &[
            schema::configs::FILE,
            schema::vehicles::FILE,
            "worst_cases.csv",
        ]
    }

    fn jobs_hash(&self) -> String {
        self.hash.clone()
    }

    fn recorded_hash(&self, dir: &Path) -> Result<Option<String>, CampaignError> {
        Ok(read_manifest(dir)?.map(|(_, m)| m.jobs_hash))
    }

    fn manifest_text(&self, dir: &Path) -> Result<String, CampaignError> {
        let mut text = serde_json::to_string_pretty(&self.manifest()).map_err(|e| {
            CampaignError::CorruptManifest {
                path: dir.join(MANIFEST_FILE),
                message: e.to_string(),
            }
        })?;
        text.push('\n');
        Ok(text)
    }

    fn read_chunk(&self, dir: &Path, chunk: usize) -> ChunkState<Vec<ConfigMetrics>> {
        read_chunk(self, dir, chunk)
    }

    /// Baselines of every group a pending chunk touches, each once.
    fn prepare(&self, pending: &[usize]) -> Result<(Scorers, Counters), CampaignError> {
        let mut needed = BTreeSet::new();
        for &c in pending {
            for job in self.chunk_jobs(c) {
                needed.insert(self.job(job).0);
            }
        }
        let needed: Vec<usize> = needed.into_iter().collect();
        let built: Vec<Scorer> = needed
            .par_iter()
            .map(|&g| {
                let group = &self.groups[g];
                Scorer::with_laws(
                    &group.setup,
                    group.n(),
                    &follower_kinds(&group.configs),
                    self.laws.0.clone(),
                )
            })
            .collect::<Result<_, _>>()?;
        let mut of_group = vec![None; self.groups.len()];
        for (k, &g) in needed.iter().enumerate() {
            of_group[g] = Some(k);
        }
        let mut counters = Counters::default();
        for s in &built {
            counters += Counters {
                simulations: s.baseline_runs().len() as u64,
                steps: s.baseline_steps(),
                vehicle_updates: s.baseline_steps() * s.n() as u64,
            };
        }
        Ok((Scorers { built, of_group }, counters))
    }

    fn chunk_work(&self, chunk: usize) -> Work {
        self.chunk_jobs(chunk)
            .map(|job| {
                let (g, config) = self.job(job);
                Work {
                    cost: (config.len() as u64)
                        .saturating_mul(self.groups[g].setup.planned_steps()),
                    jobs: 1,
                }
            })
            .sum()
    }

    fn compute_chunk(
        &self,
        scorers: &Scorers,
        dir: &Path,
        chunk: usize,
        progress: &Progress,
    ) -> Result<ComputedChunk<Vec<ConfigMetrics>>, CampaignError> {
        let scored: Vec<(ConfigMetrics, Counters)> = self
            .chunk_jobs(chunk)
            .into_par_iter()
            .map(|job| -> Result<_, CampaignError> {
                progress.check_stop()?;
                let (g, config) = self.job(job);
                let k = scorers.of_group[g].expect("scorer built for every pending group");
                let scored = scorers.built[k].score(config)?;
                let counters =
                    scored
                        .simulated_steps
                        .map_or_else(Counters::default, |s| Counters {
                            simulations: 1,
                            steps: s,
                            vehicle_updates: s * config.len() as u64,
                        });
                progress.job_done(
                    (config.len() as u64).saturating_mul(self.groups[g].setup.planned_steps()),
                );
                Ok((scored.metrics, counters))
            })
            .collect::<Result<_, CampaignError>>()?;
        let mut counters = Counters::default();
        let mut rows = Vec::with_capacity(scored.len());
        for (m, k) in scored {
            rows.push(m);
            counters += k;
        }
        let (cp, vp) = chunk_paths(dir, chunk);
        // vehicles first: a configs chunk never exists without its vehicles
        let vehicles = output::vehicles_csv(&rows)?.into_bytes();
        let configs = output::configs_csv(&rows)?.into_bytes();
        Ok(ComputedChunk {
            rows,
            files: vec![(vp, vehicles), (cp, configs)],
            counters,
        })
    }
}

/// Runs (or resumes) `sweep` into `dir` (see the module docs): reuses valid chunks,
/// computes the missing ones of this shard in parallel on the current rayon pool, and
/// once every chunk is present assembles `configs.csv` and `vehicles.csv`.
///
/// Errors if `dir` holds a sweep of another job list.
pub fn run_sweep(
    sweep: &Sweep,
    dir: &Path,
    options: &SweepOptions,
) -> Result<SweepOutcome, CampaignError> {
    CampaignError::create_folder(dir)?;
    let run = chunked::run_chunks(sweep, dir, options)?;
    let total = sweep.chunk_count();
    let mut rows = run.rows;
    let mine = |c: usize| options.shard.is_none_or(|s| s.owns(c));
    // chunks of other shards may have appeared meanwhile (shards sharing one folder)
    for (c, slot) in rows.iter_mut().enumerate() {
        if slot.is_none() && !mine(c) {
            if let ChunkState::Valid(r) = read_chunk(sweep, dir, c) {
                *slot = Some(r);
            }
        }
    }
    let (rows, files) = if rows.iter().all(Option::is_some) {
        let all: Vec<ConfigMetrics> = rows.into_iter().flatten().flatten().collect();
        let files = write_final(dir, &all)?;
        (Some(all), files)
    } else {
        (None, Vec::new())
    };
    Ok(SweepOutcome {
        chunks_total: total,
        chunks_computed: run.computed,
        chunks_reused: run.reused,
        simulations: run.counters.simulations,
        steps: run.counters.steps,
        vehicle_updates: run.counters.vehicle_updates,
        rows,
        files,
    })
}

/// A checked merge of sweep shard folders, nothing written yet (see
/// `campaign::merge` (with `plots`)).
pub(crate) struct SweepMerge {
    /// The sweep the manifests record.
    pub sweep: Sweep,
    /// Every row, in job order.
    pub rows: Vec<ConfigMetrics>,
    /// The chunk files to copy into the output folder (vehicles first, as a run writes
    /// them), then `configs.csv` and `vehicles.csv`.
    pub files: Vec<(PathBuf, Vec<u8>)>,
    /// How many of `files` are chunk files.
    pub chunk_files: usize,
}

/// Checks the folders of a sharded sweep (or one folder the shards shared) for a merge
/// into `out`: that they hold the same sweep (the first one's manifest, report
/// included), that every chunk is present in exactly one of them and intact, that `out`
/// holds no other campaign; reads the chunks and formats the final CSVs. Nothing is
/// written.
///
/// Errors name the duplicate folder or chunk, the corrupt chunk file, the unfinished
/// shard's folder or the missing chunks (and, when the shards left their markers, the
/// missing shards).
pub(crate) fn plan_merge(dirs: &[PathBuf], out: &Path) -> Result<SweepMerge, CampaignError> {
    let set = ShardSet::open(dirs)?;
    let (path, manifest) = read_manifest(&dirs[0])?.ok_or_else(|| CampaignError::NoManifest {
        kind: CampaignKind::Sweep,
        path: dirs[0].join(MANIFEST_FILE),
    })?;
    let sweep = Sweep::from_manifest(&path, manifest)?;
    set.check_jobs(&sweep)?;
    let chunks = set.chunks(&sweep)?;
    chunked::check_output(&sweep, out)?;
    // vehicles first: a configs chunk never exists without its vehicles
    let mut files = set.chunk_copies(&chunks, out, |dir, c| {
        let (configs, vehicles) = chunk_paths(dir, c);
        vec![vehicles, configs]
    })?;
    let chunk_files = files.len();
    let rows: Vec<ConfigMetrics> = chunks.into_iter().flat_map(|(_, r)| r).collect();
    files.push((
        out.join(schema::configs::FILE),
        output::configs_csv(&rows)?.into_bytes(),
    ));
    files.push((
        out.join(schema::vehicles::FILE),
        output::vehicles_csv(&rows)?.into_bytes(),
    ));
    Ok(SweepMerge {
        sweep,
        rows,
        files,
        chunk_files,
    })
}
