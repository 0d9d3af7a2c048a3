//! Exhaustive worst-case search over every N = 16 configuration over {P, L, G}
//! (3^15 = 14 348 907), which the study could only sample.
//!
//! 1. **Screen** every configuration with the analytic model ([`mixplat::analysis::Screen`]:
//!    exact discrete linearisation, perfect communication, steady state of the sinusoidal
//!    scenario): predicted Δa(c) against the all-ACC string and predicted Δd(c) against
//!    the homogeneous platoons. Parallel (rayon), streaming over configuration indices
//!    (the k-th configuration of `AllConfigurations` is built from its base-3 digits),
//!    resumable: after every chunk the progress and the current top lists are written
//!    atomically to `<out>/checkpoint.json`; a rerun continues from there.
//! 2. Keep the `--top` (1000) configurations with the worst predicted Δa and the worst
//!    predicted Δd, **simulate** them in both scenarios with the study engine
//!    ([`mixplat::platoon::study::run_study`], full non-linear simulator, `--comm` beacons), and
//!    the same for a seeded random sample of `--sample` (1000) configurations.
//! 3. Report the worst simulated Δa(c) and Δd(c) of each set side by side
//!    (`<out>/summary.txt`, `<out>/{top,sample}_{sinusoidal,braking}.csv`).
//!
//! `--limit K` screens only the first K configurations (a slice, to time it: the full
//! screen time is extrapolated), `--threads T` sets the worker count.
//!
//! A thin wrapper around [`mixplat::experiments::exhaustive`].
//!
//! `cargo run --release --example exhaustive16 -- --help` lists the flags.

use std::path::PathBuf;

use clap::Parser;
use mixplat::cli::CommArg;
use mixplat::experiments::exhaustive::ExhaustiveParams;
use mixplat::experiments::run_printing;

#[derive(Parser)]
#[command(about = "Analytic screen of every N = 16 configuration, then simulation of the worst")]
struct Cli {
    /// Output folder (checkpoint, CSVs, summary).
    #[arg(long, default_value = "results/exhaustive16")]
    out: PathBuf,
    /// `--fresh`.
    #[command(flatten)]
    rerun: mixplat::cli::RerunArgs,
    /// Number of vehicles N.
    #[arg(long, default_value_t = ExhaustiveParams::default().n)]
    n: usize,
    /// Follower letters.
    #[arg(long, default_value_t = ExhaustiveParams::default().alphabet)]
    alphabet: String,
    /// Screen only the first K configurations (a timing slice).
    #[arg(long)]
    limit: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Configurations per checkpointed chunk.
    #[arg(long, default_value_t = ExhaustiveParams::default().chunk)]
    chunk: u64,
    /// How many worst configurations to keep per ranking.
    #[arg(long, default_value_t = ExhaustiveParams::default().top)]
    top: usize,
    /// Size of the random comparison sample.
    #[arg(long, default_value_t = ExhaustiveParams::default().sample)]
    sample: usize,
    /// Seed of the random sample.
    #[arg(long, default_value_t = ExhaustiveParams::default().seed)]
    seed: u64,
    /// Communication of the simulations.
    #[arg(long, value_enum, default_value_t = CommArg::Plexe)]
    comm: CommArg,
    /// Ignore an existing checkpoint and start over.
    #[arg(long)]
    fresh: bool,
    /// Stop after the screen (no simulations).
    #[arg(long)]
    no_sim: bool,
    /// Rounds of simulated local search (single-letter changes, steepest descent) from
    /// the worst simulated configuration of the screened set, per scenario and metric;
    /// 0 disables it.
    #[arg(long, default_value_t = ExhaustiveParams::default().refine)]
    refine: usize,
    /// Starting points of the local search: the this-many worst simulated configurations
    /// of the screened set, per scenario and metric.
    #[arg(long, default_value_t = ExhaustiveParams::default().refine_starts)]
    refine_starts: usize,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let params = ExhaustiveParams {
        n: cli.n,
        alphabet: cli.alphabet,
        limit: cli.limit,
        threads: cli.threads,
        chunk: cli.chunk,
        top: cli.top,
        sample: cli.sample,
        seed: cli.seed,
        comm: cli.comm.into(),
        fresh: cli.fresh,
        no_sim: cli.no_sim,
        refine: cli.refine,
        refine_starts: cli.refine_starts,
    };
    run_printing(&params, &cli.out, cli.rerun.fresh)?;
    Ok(())
}
