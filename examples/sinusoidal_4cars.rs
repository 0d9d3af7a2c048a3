//! The study's sinusoidal experiment for N = 4: all 27 configurations over {P, L, G} (or the
//! flags' selection) with their baselines; prints the table and writes `configs.csv`,
//! `vehicles.csv` and an SVG figure into `results/sinusoidal_4cars/`.
//!
//! `cargo run --release --example sinusoidal_4cars -- --help` lists the flags.

use clap::Parser;
use mixplat::cli::{run_single_platoon_example, SinglePlatoonArgs};
use mixplat::ScenarioKind;

#[derive(Parser)]
#[command(about = "Single-platoon sinusoidal experiment (SPEC §5)")]
struct Cli {
    #[command(flatten)]
    args: SinglePlatoonArgs,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let outcome =
        run_single_platoon_example(ScenarioKind::Sinusoidal, "sinusoidal_4cars", &cli.args)?;
    // the homogeneous platoons never collide in this scenario
    for m in &outcome.result.configs {
        let kinds = m.config.kinds();
        if kinds[1..].iter().all(|k| *k == kinds[1]) {
            anyhow::ensure!(!m.collided, "homogeneous {} collided", m.config);
        }
    }
    Ok(())
}
