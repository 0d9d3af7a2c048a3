//! Campaigns: many runs in resumable, shardable chunks (feature `files`).
//!
//! - `chunked` is the chunk engine under both campaign kinds: manifest guard, chunk
//!   reuse, shard ownership, parallel chunk computation, merging of shard folders.
//! - [`sweep`] runs single-platoon campaigns (many (scenario, N) groups of configurations).
//! - [`ring`] runs ring-road campaigns (densities × compositions × seeds).
//! - [`merge`] merges the shard folders of either kind, reading the job
//!   list from their manifests, and writes what a finished campaign writes besides its
//!   CSVs (a sweep's worst-case table and figures, a ring campaign's figure).
//!
//! Chunks run on the current rayon pool with the `parallel` feature and one after the
//! other without it (same files, same bytes); progress is reported only with the
//! `cli` feature.

/// Most jobs one campaign may hold.
pub const MAX_CAMPAIGN_JOBS: usize = 2_000_000;

pub(crate) mod chunked;
mod error;
pub mod merge;
mod progress;
pub mod rerun;
pub mod ring;
pub mod sweep;

use std::fmt;
use std::str::FromStr;

use sim_core::FieldError;

pub use error::{CampaignError, CampaignKind};

/// One part of a sharded campaign (sweep or ring): shard `index` (1-based) of `count`.
///
/// Parsed from `"K/M"` with **1 ≤ K ≤ M** (as `sbatch --array=1-M` numbers its tasks: pass
/// `$SLURM_ARRAY_TASK_ID/M`; with a 0-based array use `$((SLURM_ARRAY_TASK_ID + 1))/M`).
/// Chunk c belongs to shard `c mod M + 1`.
///
/// ```
/// use mixplat::campaign::Shard;
/// let s: Shard = "2/4".parse()?;
/// assert_eq!((s.index, s.count), (2, 4));
/// assert!(s.owns(1) && s.owns(5) && !s.owns(2));
/// assert!("0/4".parse::<Shard>().unwrap_err().to_string().contains("1-based"));
/// # Ok::<(), mixplat::FieldError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    /// K, 1-based.
    pub index: usize,
    /// M ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Shard K of M; errors unless 1 ≤ K ≤ M.
    pub fn new(index: usize, count: usize) -> Result<Self, FieldError> {
        let given = format!("{index}/{count}");
        if count == 0 {
            return Err(FieldError::new(
                "shard",
                given,
                "K/M with the shard count M at least 1",
            ));
        }
        if index == 0 || index > count {
            return Err(FieldError::new(
                "shard",
                given,
                format!(
                    "K/M with a 1-based K in 1..={count} (for a 0-based SLURM array pass \
                     $((SLURM_ARRAY_TASK_ID + 1))/{count})"
                ),
            ));
        }
        Ok(Self { index, count })
    }

    /// Whether chunk `chunk` belongs to this shard (`chunk mod M = K − 1`).
    pub fn owns(&self, chunk: usize) -> bool {
        chunk % self.count == self.index - 1
    }

    /// The shard owning `chunk` in an M-way split.
    fn of_chunk(chunk: usize, count: usize) -> usize {
        chunk % count + 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = FieldError;

    fn from_str(s: &str) -> Result<Self, FieldError> {
        let bad = |reason: &str| FieldError::new("shard", s, format!("K/M: {reason}"));
        let (k, m) = s
            .trim()
            .split_once('/')
            .ok_or_else(|| bad("expected K/M, e.g. 1/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a non-negative integer"))?;
        let m: usize = m
            .trim()
            .parse()
            .map_err(|_| bad("M is not a non-negative integer"))?;
        Shard::new(k, m).map_err(|e| FieldError::new("shard", s, e.expected))
    }
}

/// How to run a campaign (a sweep or a ring campaign).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepOptions {
    /// Compute only this shard's chunks (default: all).
    pub shard: Option<Shard>,
    /// Compute at most this many new chunks in this call, then stop (time-boxing; tests
    /// use it to simulate an interrupted run). Default: no limit.
    pub max_new_chunks: Option<usize>,
    /// Report progress on stderr (with the `cli` feature): a bar on a terminal, a plain
    /// line every 10 s or 5 % otherwise, weighted by each job's vehicle-steps. Default
    /// true.
    pub progress: bool,
    /// Start over: remove what a campaign of another (or the same) job list wrote in the
    /// folder (its manifest, its chunks, its final files), then run; without it a folder
    /// of another job list is refused and one of the same is resumed
    /// ([`rerun`]). Not with a shard. Default false.
    pub fresh: bool,
    /// Asked between jobs (and between the slices of a long ring run) whether to stop
    /// ([`crate::stop`]): then the call returns [`CampaignError::Cancelled`], keeping the
    /// chunks completed before. Default none.
    pub stop: Option<crate::stop::StopCheck>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            shard: None,
            max_new_chunks: None,
            progress: true,
            fresh: false,
            stop: None,
        }
    }
}
