//! The study's sinusoidal experiment for N = 4: all 27 configurations over {P, L, G} (or the
//! flags' selection) with their baselines; prints the table and writes `configs.csv`,
//! `vehicles.csv` and an SVG figure into `results/sinusoidal_4cars/`.
//!
//! `cargo run --release --example sinusoidal_4cars -- --help` lists the flags.

use clap::Parser;
use mixplat::cli::{run_single_platoon_example, SinglePlatoonArgs};
use mixplat::ScenarioKind;

#[derive(Parser)]
#[command(
    about = "Single-platoon sinusoidal experiment (docs/model.md, *Single-platoon scenarios*)"
)]
struct Cli {
    #[command(flatten)]
    args: SinglePlatoonArgs,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let outcome =
        run_single_platoon_example(ScenarioKind::Sinusoidal, "sinusoidal_4cars", &cli.args)?;
    let collided = outcome.result.collided_homogeneous();
    anyhow::ensure!(
        collided.is_empty(),
        "homogeneous platoons collided: {collided:?}"
    );
    Ok(())
}
