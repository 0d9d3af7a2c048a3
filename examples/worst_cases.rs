//! The study's single-platoon campaigns (docs/model.md, *Single-platoon scenarios*): both scenarios, N = 4 and 8 exhaustive
//! over {P, L, G}, N = 16 with 1000 seeded random configurations; then the same restricted
//! to {P, L} (the {P, L} configurations of N = 4 and 8 are a subset of the {P, L, G} ones
//! and are not rerun). For each (scenario, N, alphabet) prints and writes the
//! configuration with the worst Δa(c), the one with the worst Δd(c) and the best η_c.
//!
//! Writes into `--out` (default `results/worst_cases/`): `worst_cases.csv`, the full
//! `configs.csv` and `vehicles.csv` (through the resumable sweep engine: an interrupted
//! run picks up where it stopped), and `distribution_<scenario>_n<N>.svg`, strip plots of
//! Δa(c), Δd(c) and η_c over all configurations grouped by the number of G followers.
//!
//! The experiment is [`mixplat::experiments::worst_cases`]; `scenarios/worst_cases.toml`
//! runs the same job list from a file (`mixplat sweep scenarios/worst_cases.toml`).
//!
//! ```text
//! cargo run --release --example worst_cases                       # the whole campaign
//! cargo run --release --example worst_cases -- --shard 2/4 --out results/wc-2   # one shard
//! cargo run --release --example worst_cases -- --merge results/wc-1,results/wc-2,…  # merge
//! cargo run --release --example worst_cases -- --n 4 --seeds 1..5   # spread over 5 beacon phases
//! ```

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Parser;
use mixplat::campaign::merge::{merge, Merged};
use mixplat::campaign::sweep::{Shard, SweepOptions};
use mixplat::cli::ring::parse_seeds;
use mixplat::cli::thread_pool;
use mixplat::experiments::worst_cases::{run_with, selection_report, WorstCasesParams};
use mixplat::experiments::Report as _;
use mixplat::ScenarioKind;

#[derive(Parser)]
#[command(about = "Worst-case configurations of the single-platoon campaigns")]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "results/worst_cases")]
    out: PathBuf,
    /// Platoon sizes N.
    #[arg(long, value_delimiter = ',', default_value = "4,8,16")]
    n: Vec<usize>,
    /// Alphabets the followers range over, comma-separated; each gets its own worst cases
    /// (configurations shared between alphabets run once).
    #[arg(long, value_delimiter = ',', default_value = "PLG,PL")]
    alphabet: Vec<String>,
    /// Scenarios.
    #[arg(long, value_delimiter = ',', default_value = "sinusoidal,braking")]
    scenario: Vec<String>,
    /// Configurations drawn per alphabet when the exhaustive set is too large.
    #[arg(long, default_value_t = WorstCasesParams::default().sample)]
    sample: usize,
    /// Exhaustive when an alphabet has at most this many configurations of N.
    #[arg(long, default_value_t = WorstCasesParams::default().exhaustive_max)]
    exhaustive_max: u64,
    /// Master seed: the random sample and the beacon phases.
    #[arg(long, default_value_t = WorstCasesParams::default().seed)]
    seed: u64,
    /// Beacon-phase seeds (`1..3` or `1,2,3`): every configuration runs once under each,
    /// and each picked configuration is reported with its min / median / max over them
    /// (ranked by the median). Default: one run, phases drawn with `--seed`.
    #[arg(long)]
    seeds: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Compute only shard K/M (1-based K: chunk c goes to shard c mod M + 1).
    #[arg(long)]
    shard: Option<Shard>,
    /// Merge these shard folders into `--out` instead of running, then report: the job
    /// list comes from their manifests, so the grid flags are not given again.
    #[arg(
        long,
        value_delimiter = ',',
        conflicts_with_all = [
            "n", "alphabet", "scenario", "sample", "exhaustive_max", "seed", "seeds", "shard",
            "chunk_size",
        ]
    )]
    merge: Option<Vec<PathBuf>>,
    /// Jobs per resumable chunk.
    #[arg(long, default_value_t = WorstCasesParams::default().chunk_size)]
    chunk_size: usize,
    /// `--fresh`.
    #[command(flatten)]
    rerun: mixplat::cli::RerunArgs,
    /// No progress report on stderr.
    #[arg(long)]
    quiet: bool,
}

fn scenario_kind(s: &str) -> anyhow::Result<ScenarioKind> {
    match s.trim() {
        "sinusoidal" => Ok(ScenarioKind::Sinusoidal),
        "braking" => Ok(ScenarioKind::Braking),
        other => anyhow::bail!("unknown scenario `{other}` (sinusoidal, braking)"),
    }
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let pool = thread_pool(cli.threads)?;
    let params = WorstCasesParams {
        scenarios: cli
            .scenario
            .iter()
            .map(|s| scenario_kind(s))
            .collect::<anyhow::Result<_>>()?,
        n: cli.n,
        alphabets: cli.alphabet,
        sample: cli.sample,
        exhaustive_max: cli.exhaustive_max,
        seed: cli.seed,
        seeds: cli
            .seeds
            .as_deref()
            .map(parse_seeds)
            .transpose()
            .map_err(anyhow::Error::msg)?,
        chunk_size: cli.chunk_size,
    };
    if let Some(dirs) = &cli.merge {
        if let Some(d) = dirs.iter().find(|d| !d.join("sweep.json").exists()) {
            anyhow::bail!(
                "`{}` holds no sweep (sweep.json): not a worst_cases shard folder",
                d.display()
            );
        }
        let merged = merge(dirs, &cli.out).context("merging shard folders")?;
        let Merged::Sweep { sweep, rows } = &merged.merged else {
            anyhow::bail!("ring campaign folders: merge them with `mixplat merge`");
        };
        print!("{}", selection_report(sweep, rows)?);
        println!();
        for p in &merged.files {
            println!("wrote {}", p.display());
        }
        return Ok(());
    }
    let options = SweepOptions {
        shard: cli.shard,
        fresh: cli.rerun.fresh,
        progress: !cli.quiet,
        ..SweepOptions::default()
    };
    let outcome = pool.install(|| run_with(&params, &cli.out, &options, &mut |s| print!("{s}")))?;
    print!("{}", outcome.report());
    Ok(())
}
