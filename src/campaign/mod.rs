//! Campaigns: many runs in resumable, shardable chunks (feature `files`).
//!
//! - `chunked` is the chunk engine under both campaign kinds: manifest guard, chunk
//!   reuse, shard ownership, parallel chunk computation, merging of shard folders.
//! - [`sweep`] runs single-platoon campaigns (many (scenario, N) groups of configurations).
//! - [`ring`] runs ring-road campaigns (densities × compositions × seeds).
//!
//! Chunks run on the current rayon pool with the `parallel` feature and one after the
//! other without it (same files, same bytes); the progress bar is drawn only with the
//! `cli` feature.

/// Most jobs one campaign may hold.
pub const MAX_CAMPAIGN_JOBS: usize = 2_000_000;

pub(crate) mod chunked;
mod progress;
pub mod ring;
pub mod sweep;
