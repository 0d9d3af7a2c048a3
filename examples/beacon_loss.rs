//! Lossy communication: how the {P, L, G} N = 8 platoons degrade when beacons
//! are lost.
//!
//! 1. Runs the study-style exhaustive N = 8 campaign over {P, L, G} (2 187 configurations)
//!    in both scenarios on the ideal channel and picks three worst configurations
//!    (not hard-coded): the worst Δa(c) in braking, the worst Δd(c) in braking and the
//!    worst Δd(c) in the sinusoid, each the worst one not already picked and not
//!    homogeneous.
//! 2. For those three and `-PPPPPPP`, `-LLLLLLL`, `-GGGGGGG`, sweeps Bernoulli loss
//!    0, 0.1, …, 0.7 and one Gilbert–Elliott setting (the net-models defaults:
//!    p_gb = 0.02, p_bg = 0.2, loss 0 in Good and 1 in Bad, i.e. 9.1 % stationary loss in
//!    bursts of 5 beacons = 0.5 s on average), both scenarios, seeds 1..=10 (the seed
//!    sets the beacon phases and, per directed link, the channel's random numbers).
//!
//! Δd(c) and Δa(c) are computed against the baselines of the **ideal** channel with the
//! same seed (`-AAAAAAA` for Δa, the homogeneous platoon of each vehicle's controller for
//! Δd): they measure the degradation due to both the mixing and the channel, so that a
//! homogeneous platoon's Δd(c) is 0 at loss 0 and goes negative as beacons are lost.
//!
//! Writes into `--out` (default `results/beacon_loss/`):
//! - `runs.csv`: one row per (configuration, scenario, channel, seed) with
//!   `config,why,scenario,channel,loss,seed,delta_d,delta_a,collided,collision_time_s,lost_share,max_age_s,delta_rms`;
//!   `loss` is the nominal (Bernoulli) or stationary (Gilbert–Elliott) loss probability,
//!   `lost_share` the lost fraction of the beacons addressed to the followers,
//!   `max_age_s` the largest data age of any follower [s], `delta_rms` the largest
//!   per-vehicle RMS of GSBL's δ_i [m/s²] (0 without GSBL), `collision_time_s` empty if
//!   none;
//! - `summary.csv`: per (configuration, scenario, channel) the means over the seeds and
//!   the collision share;
//! - `figure_beacon_loss.svg`: mean Δd(c) and collision share vs Bernoulli loss, one line
//!   per configuration, for each scenario; the Gilbert–Elliott setting as a diamond at its
//!   stationary loss.
//!
//! The experiment is [`mixplat::experiments::beacon_loss`]; `scenarios/beacon_loss.toml`
//! runs the same from a file (`mixplat run scenarios/beacon_loss.toml`).
//!
//! ```text
//! cargo run --release --example beacon_loss
//! cargo run --release --example beacon_loss -- --seeds 3 --out /tmp/bl
//! ```

use std::path::PathBuf;

use clap::Parser;
use mixplat::cli::thread_pool;
use mixplat::experiments::{run_printing, BeaconLossParams};

#[derive(Parser)]
#[command(about = "Platoons under beacon loss: Bernoulli 0..0.7 and Gilbert-Elliott")]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "results/beacon_loss")]
    out: PathBuf,
    /// `--fresh`.
    #[command(flatten)]
    rerun: mixplat::cli::RerunArgs,
    /// Number of vehicles N.
    #[arg(long, default_value_t = BeaconLossParams::default().n)]
    n: usize,
    /// Seeds 1..=SEEDS per (configuration, scenario, channel).
    #[arg(long, default_value_t = BeaconLossParams::default().seeds)]
    seeds: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let pool = thread_pool(cli.threads)?;
    let params = BeaconLossParams {
        n: cli.n,
        seeds: cli.seeds,
    };
    pool.install(|| run_printing(&params, &cli.out, cli.rerun.fresh))?;
    Ok(())
}
