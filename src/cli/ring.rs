//! Flags shared by the ring examples (`ring_throughput`, `ring_volatility`,
//! `ring_campaign`), their campaigns and how they run or merge them
//! ([`RingArgs::run_or_merge`]). Unset flags take the example's own defaults
//! ([`RingDefaults`]).
//! [`RingCli`] is the whole command line of an example with no flags of its own; one with
//! more flattens [`RingArgs`] into its own parser (`ring_campaign`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, CommandFactory as _, FromArgMatches as _, Parser};
use sim_core::FieldError;

use crate::campaign::merge::{finish_ring, merge, Merged};
use crate::campaign::ring::{
    self as campaign, run_campaign, CampaignFigure, RingCampaign, RingJob, STUDY_DENSITIES,
};
use crate::campaign::sweep::{Shard, SweepOptions};
use crate::campaign::{CampaignError, CampaignKind};
use crate::error::SetupError;
use crate::output::ring::RunRow;
use crate::ring::{Composition, LaneChangeSpec, RingSetup, Start};

/// Parses a seed list: `1..10` (inclusive) or `1,2,5`.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    if let Some((a, b)) = s.split_once("..") {
        let a: u64 = a
            .trim()
            .parse()
            .map_err(|_| format!("bad seed range `{s}`"))?;
        let b: u64 = b
            .trim()
            .trim_start_matches('=')
            .parse()
            .map_err(|_| format!("bad seed range `{s}`"))?;
        if b < a {
            return Err(format!("empty seed range `{s}`"));
        }
        return Ok((a..=b).collect());
    }
    s.split(',')
        .map(|x| x.trim().parse().map_err(|_| format!("bad seed `{x}`")))
        .collect()
}

/// Flags of the ring examples.
#[derive(Debug, Clone, Args)]
pub struct RingArgs {
    /// Output folder (default `results/<example>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Densities D [veh/km], comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub densities: Option<Vec<f64>>,
    /// Compositions: eidm, acc, P, L, G, mix (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub compositions: Option<Vec<String>>,
    /// Platoon sizes N, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub n: Option<Vec<usize>>,
    /// Penetrations R, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub r: Option<Vec<f64>>,
    /// Seeds: `1..10` (inclusive) or a list `1,2,3`.
    #[arg(long)]
    pub seeds: Option<String>,
    /// Warm-up (s).
    #[arg(long)]
    pub warmup: Option<f64>,
    /// Measurement window (s).
    #[arg(long)]
    pub measure: Option<f64>,
    /// Step (s).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Ring length (m).
    #[arg(long)]
    pub length: Option<f64>,
    /// Initial state: rest or moving.
    #[arg(long)]
    pub start: Option<Start>,
    /// Lane-change model with its default parameters: lc2013 (default), mobil or off.
    #[arg(long)]
    pub lane_change: Option<LaneChangeSpec>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Compute only shard K of M (`K/M`, 1-based).
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Jobs per chunk file.
    #[arg(long)]
    pub chunk: Option<usize>,
    /// Merge these shard folders (comma-separated) into the output folder instead of
    /// running: the job list comes from their manifests, so the grid flags are not
    /// given again.
    #[arg(
        long,
        value_delimiter = ',',
        conflicts_with_all = [
            "densities", "compositions", "n", "r", "seeds", "warmup", "measure", "dt",
            "length", "start", "lane_change", "shard", "chunk",
        ]
    )]
    pub merge: Option<Vec<PathBuf>>,
    /// `--fresh`.
    #[command(flatten)]
    pub rerun: crate::cli::RerunArgs,
    /// No progress report on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// The command line of a ring example that takes just the shared flags.
#[derive(Debug, Clone, Parser)]
pub struct RingCli {
    /// The shared flags.
    #[command(flatten)]
    pub ring: RingArgs,
}

impl RingCli {
    /// The shared flags from the process's arguments, with `about` as the `--help`
    /// summary; exits with the usage on `--help` or a bad flag, as [`Parser::parse`].
    pub fn parse_about(about: &'static str) -> RingArgs {
        let matches = Self::command().about(about).get_matches();
        Self::from_arg_matches(&matches)
            .unwrap_or_else(|e| e.exit())
            .ring
    }
}

/// What [`RingArgs::run_or_merge`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct RingDone {
    /// The campaign run, or the one the merged shards recorded.
    pub campaign: RingCampaign,
    /// Every run's row, in job order, once all are done (`None` after only a shard).
    pub rows: Option<Vec<RunRow>>,
    /// The final files written (CSVs, figure).
    pub files: Vec<PathBuf>,
    /// One line: chunks computed and reused and the work done, or what was merged.
    pub summary: String,
}

/// An example's defaults for unset flags.
#[derive(Debug, Clone)]
pub struct RingDefaults {
    /// Densities.
    pub densities: Vec<f64>,
    /// Composition labels.
    pub compositions: Vec<String>,
    /// Platoon sizes.
    pub n: Vec<usize>,
    /// Penetrations.
    pub r: Vec<f64>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Base set-up (durations, dt, ...).
    pub base: RingSetup,
}

impl RingDefaults {
    /// docs/model.md, *Ring road*'s grid: its ten densities, every composition, N ∈ {4, 8, 16} and
    /// R ∈ {0.25, 0.5, 0.75}, with these seeds and base set-up.
    pub fn spec(seeds: Vec<u64>, base: RingSetup) -> Self {
        Self {
            densities: STUDY_DENSITIES.to_vec(),
            compositions: Composition::LABELS.map(String::from).to_vec(),
            n: vec![4, 8, 16],
            r: vec![0.25, 0.5, 0.75],
            seeds,
            base,
        }
    }

    /// The quick figures' base set-up: the default ring at dt = 0.05 s.
    pub fn coarse_base() -> RingSetup {
        RingSetup {
            dt_s: 0.05,
            ..RingSetup::default()
        }
    }
}

impl RingArgs {
    /// The campaign these flags describe.
    pub fn campaign(&self, d: &RingDefaults) -> Result<RingCampaign, SetupError> {
        let mut base = d.base.clone();
        if let Some(w) = self.warmup {
            base.warmup_s = w;
        }
        if let Some(m) = self.measure {
            base.measure_s = m;
        }
        if let Some(dt) = self.dt {
            base.dt_s = dt;
        }
        if let Some(l) = self.length {
            base.length_m = l;
        }
        if let Some(s) = self.start {
            base.start = s;
        }
        if let Some(model) = self.lane_change {
            base.lane_change = model;
        }
        let seeds = match &self.seeds {
            Some(s) => parse_seeds(s).map_err(|e| {
                SetupError::from(FieldError::new(
                    "seeds",
                    e,
                    "`a..b` or a comma-separated list",
                ))
            })?,
            None => d.seeds.clone(),
        };
        let jobs: Vec<RingJob> = campaign::jobs(
            self.densities.as_ref().unwrap_or(&d.densities),
            self.compositions.as_ref().unwrap_or(&d.compositions),
            self.n.as_ref().unwrap_or(&d.n),
            self.r.as_ref().unwrap_or(&d.r),
            &seeds,
        )?;
        let mut c = RingCampaign::new(base, jobs);
        if let Some(k) = self.chunk {
            c.chunk_size = k;
        }
        Ok(c)
    }

    /// The `ring_throughput` example's campaign: its defaults (the ten densities, one
    /// seed, the coarse base set-up), one figure panel per (N, R) pair — (4, 0.25),
    /// (8, 0.5), (16, 0.75) unless `--n`/`--r` give their cross product — and the
    /// throughput figure.
    pub fn throughput_campaign(&self) -> Result<RingCampaign, SetupError> {
        let defaults = RingDefaults::spec(vec![1], RingDefaults::coarse_base());
        let template = self.campaign(&defaults)?;
        let pairs: Vec<(usize, f64)> = match (&self.n, &self.r) {
            (None, None) => vec![(4, 0.25), (8, 0.5), (16, 0.75)],
            (n, r) => {
                let n = n.as_ref().unwrap_or(&defaults.n);
                let r = r.as_ref().unwrap_or(&defaults.r);
                n.iter()
                    .flat_map(|&n| r.iter().map(move |&r| (n, r)))
                    .collect()
            }
        };
        let mut seeds: Vec<u64> = template.jobs.iter().map(|j| j.seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        let densities = self.densities.as_ref().unwrap_or(&defaults.densities);
        let compositions = self.compositions.as_ref().unwrap_or(&defaults.compositions);
        let mut c = RingCampaign::new(
            template.base,
            campaign::jobs_for_pairs(densities, compositions, &pairs, &seeds)?,
        );
        c.chunk_size = template.chunk_size;
        c.figure = Some(CampaignFigure::Throughput { panels: pairs });
        Ok(c)
    }

    /// The `ring_volatility` example's campaign: N = 8 (R = 0.5) at D = 60 and 120,
    /// every composition, seeds 1 to 3, the coarse base set-up (each overridden by its
    /// flag), and the volatility figure.
    pub fn volatility_campaign(&self) -> Result<RingCampaign, SetupError> {
        let defaults = RingDefaults {
            densities: vec![60.0, 120.0],
            n: vec![8],
            r: vec![0.5],
            ..RingDefaults::spec(vec![1, 2, 3], RingDefaults::coarse_base())
        };
        let mut c = self.campaign(&defaults)?;
        c.figure = Some(CampaignFigure::Volatility);
        Ok(c)
    }

    /// With `--merge`, merges the shard folders into `out` ([`merge`]: the campaign
    /// their manifests record, every file an unsharded run writes, nothing written
    /// unless every shard is there and finished); else runs (or resumes) `campaign` into
    /// `out` with [`RingArgs::options`] and, once every run is done, draws its figure.
    pub fn run_or_merge(
        &self,
        campaign: &RingCampaign,
        out: &Path,
    ) -> Result<RingDone, CampaignError> {
        if let Some(dirs) = &self.merge {
            // a sweep's folders are not merged by a ring example
            let not_ring = |d: &PathBuf| CampaignError::NoManifest {
                kind: CampaignKind::RingCampaign,
                path: d.join("ring.json"),
            };
            if let Some(d) = dirs.iter().find(|d| !d.join("ring.json").exists()) {
                return Err(not_ring(d));
            }
            let merged = merge(dirs, out)?;
            let Merged::Ring { campaign, rows } = merged.merged else {
                return Err(not_ring(&dirs[0]));
            };
            return Ok(RingDone {
                summary: format!(
                    "merged {} from {}",
                    crate::output::plural(merged.chunks_total, "chunk"),
                    crate::output::plural(dirs.len(), "folder")
                ),
                campaign,
                rows: Some(rows),
                files: merged.files,
            });
        }
        let started = Instant::now();
        let outcome = run_campaign(campaign, out, &self.options())?;
        let wall = started.elapsed().as_secs_f64();
        let mut files = outcome.files;
        if let Some(rows) = &outcome.rows {
            files.extend(finish_ring(campaign, rows, out)?);
        }
        Ok(RingDone {
            summary: format!(
                "{} ({} computed, {} reused), {:.3e} vehicle-updates in {wall:.1} s ({:.3e}/s)",
                crate::output::plural(outcome.chunks_total, "chunk"),
                outcome.chunks_computed,
                outcome.chunks_reused,
                outcome.vehicle_updates as f64,
                outcome.vehicle_updates as f64 / wall.max(1e-9)
            ),
            campaign: campaign.clone(),
            rows: outcome.rows,
            files,
        })
    }

    /// Sweep options (shard, `--fresh`; progress on stderr unless `--quiet`).
    pub fn options(&self) -> SweepOptions {
        SweepOptions {
            shard: self.shard,
            fresh: self.rerun.fresh,
            progress: !self.quiet,
            ..SweepOptions::default()
        }
    }

    /// The output folder of an example.
    pub fn out_dir(&self, example: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(example))
    }

    /// Sets up the global rayon pool for `--threads` (no-op without the flag).
    pub fn init_threads(&self) {
        if let Some(t) = self.threads {
            let _ = rayon::ThreadPoolBuilder::new()
                .num_threads(t.max(1))
                .build_global();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse() {
        assert_eq!(parse_seeds("1..3").unwrap(), vec![1, 2, 3]);
        assert_eq!(parse_seeds("4,7").unwrap(), vec![4, 7]);
        assert!(parse_seeds("3..1").is_err());
    }

    #[test]
    fn quiet_turns_the_progress_report_off() {
        let loud = RingCli::try_parse_from(["ring_example"]).unwrap();
        assert!(loud.ring.options().progress);
        let quiet = RingCli::try_parse_from(["ring_example", "--quiet"]).unwrap();
        assert!(!quiet.ring.options().progress);
    }
}
