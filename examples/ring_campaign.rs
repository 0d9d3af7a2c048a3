//! The full ring campaign (docs/model.md, *Ring road*): 10 densities × (eidm, acc, 4 follower mixes × 3 N
//! × 3 R) = 380 experiments × 10 seeds, or any subset by the shared flags; parallel,
//! deterministic, resumable (rerun the same command), shardable (`--shard K/M`, then
//! `--merge DIR1,DIR2,…`). Writes `runs.csv` and `volatility.csv` into `--out`
//! (default `results/ring_campaign/`).
//!
//! ```text
//! cargo run --release --example ring_campaign -- --densities 20 --seeds 1..2
//! ```

use clap::Parser;
use mixplat::cli::ring::{RingArgs, RingDefaults};
use mixplat::ring::RingSetup;

#[derive(Parser)]
#[command(about = "The 380-experiment ring campaign")]
struct Cli {
    #[command(flatten)]
    ring: RingArgs,
    /// Skip volatility.csv (one row per vehicle and run).
    #[arg(long)]
    no_volatility: bool,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let args = &cli.ring;
    args.init_threads();
    let defaults = RingDefaults::spec((1..=10).collect(), RingSetup::default());
    let mut campaign = args.campaign(&defaults)?;
    campaign.volatility = !cli.no_volatility;
    let out = args.out_dir("ring_campaign");
    if args.merge.is_none() {
        println!(
            "{} runs in {} chunks",
            campaign.jobs.len(),
            campaign.chunk_count()
        );
    }
    let done = args.run_or_merge(&campaign, &out)?;
    println!("{}", done.summary);
    if let Some(rows) = &done.rows {
        let collided = rows.iter().filter(|r| r.collided).count();
        println!("{} runs, {collided} collided", rows.len());
    }
    for f in &done.files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
