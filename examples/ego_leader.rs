//! Distances of V3 and V4 in `-PLPP`, sinusoidal scenario (period 10 s), with and without
//! the egoLeader election (docs/model.md, *Configurations, egoLeader and topology*, *Single-platoon scenarios*).
//!
//! With the election, the PATH cars V3 and V4 take the PLOEG car V2 (the nearest vehicle
//! ahead with another controller) as their leader; without it every PATH car follows V0.
//! Writes `gaps.csv` (`time_s,gap_v3_election,gap_v4_election,gap_v3_no_election,
//! gap_v4_no_election`: gap V2←V3 and V3←V4 in metres over the whole run) and
//! `gaps.svg` (two panels) into `--out` (default `results/ego_leader/`), prints the
//! peak-to-peak oscillation of each gap over the metric window [t0, t0 + 60 s] and
//! checks that the election reduces V3's oscillation.
//!
//! The experiment is [`mixplat::experiments::ego_leader`]; `scenarios/ego_leader.toml`
//! runs the same from a file (`mixplat run scenarios/ego_leader.toml`).

use std::path::PathBuf;

use clap::Parser;
use mixplat::experiments::{run_printing, EgoLeaderParams};

#[derive(Parser)]
#[command(about = "-PLPP, sinusoidal: gaps of V3 and V4 with and without egoLeader election")]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "results/ego_leader")]
    out: PathBuf,
    /// Start over in the output folder: remove what an earlier run wrote there (README,
    /// *Running again*).
    #[arg(long)]
    fresh: bool,
    /// Master seed (beacon phases).
    #[arg(long, default_value_t = EgoLeaderParams::default().seed)]
    seed: u64,
    /// The configuration (at least 5 vehicles: V3 and V4 are reported).
    #[arg(long, default_value_t = EgoLeaderParams::default().config, allow_hyphen_values = true)]
    config: String,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let params = EgoLeaderParams {
        seed: cli.seed,
        config: cli.config,
    };
    run_printing(&params, &cli.out, cli.fresh)?;
    Ok(())
}
