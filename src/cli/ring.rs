//! Flags shared by the ring examples (`ring_throughput`, `ring_volatility`,
//! `ring_campaign`). Unset flags take the example's own defaults ([`RingDefaults`]).
//! [`RingCli`] is the whole command line of an example with no flags of its own; one with
//! more flattens [`RingArgs`] into its own parser (`ring_campaign`).

use std::path::PathBuf;

use clap::{Args, CommandFactory as _, FromArgMatches as _, Parser};
use sim_core::FieldError;

use crate::campaign::ring::{self as campaign, RingCampaign, RingJob, STUDY_DENSITIES};
use crate::campaign::sweep::{Shard, SweepOptions};
use crate::error::SetupError;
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
