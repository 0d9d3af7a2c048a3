//! Campaigns: many runs in resumable, shardable chunks.
//!
//! - `chunked` is the chunk engine under both campaign kinds: manifest guard, chunk
//!   reuse, shard ownership, parallel chunk computation, merging of shard folders.
//! - [`sweep`] runs single-platoon campaigns (many (scenario, N) groups of configurations).
//! - [`ring`] runs ring-road campaigns (densities × compositions × seeds).

/// Most jobs one campaign may hold.
pub const MAX_CAMPAIGN_JOBS: usize = 2_000_000;

pub(crate) mod chunked;
pub mod ring;
pub mod sweep;
