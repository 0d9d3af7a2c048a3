//! Campaigns: many runs in resumable, shardable chunks.
//!
//! - `chunked` is the chunk engine under both campaign kinds: manifest guard, chunk
//!   reuse, shard ownership, parallel chunk computation, merging of shard folders.
//! - [`sweep`] runs single-platoon campaigns (many (scenario, N) groups of configurations).
//! - [`ring`] runs ring-road campaigns (densities × compositions × seeds).

pub(crate) mod chunked;
pub mod ring;
pub mod sweep;
