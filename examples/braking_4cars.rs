//! The study's braking experiment for N = 4: all 27 configurations over {P, L, G} (or the
//! flags' selection) with their baselines; prints the table and writes `configs.csv`,
//! `vehicles.csv` and an SVG figure into `results/braking_4cars/`.
//!
//! `cargo run --release --example braking_4cars -- --help` lists the flags.

use clap::Parser;
use mixplat::cli::{run_single_platoon_example, SinglePlatoonArgs};
use mixplat::ScenarioKind;

#[derive(Parser)]
#[command(about = "Single-platoon braking experiment (docs/model.md, *Single-platoon scenarios*)")]
struct Cli {
    #[command(flatten)]
    args: SinglePlatoonArgs,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let outcome = run_single_platoon_example(ScenarioKind::Braking, "braking_4cars", &cli.args)?;
    let collided = outcome.result.collided_homogeneous();
    anyhow::ensure!(
        collided.is_empty(),
        "homogeneous platoons collided: {collided:?}"
    );
    Ok(())
}
