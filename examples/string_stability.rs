//! Linearised analysis of the study's example topologies and the homogeneous platoons
//!: closed-loop eigenvalues, string-stability ratios |a_i/a_(i−1)| over
//! frequency with the worst one, and the predicted steady-state acceleration and gap
//! amplitudes of the sinusoidal scenario next to the perfect-communication simulation.
//! Writes one SVG per configuration of |a_i/a_0| against frequency, one curve per
//! vehicle, into `results/string_stability/`.
//!
//! A thin wrapper around [`mixplat::experiments::stability_report`].
//!
//! `cargo run --release --example string_stability -- --help` lists the flags.

use std::path::PathBuf;

use clap::Parser;
use mixplat::experiments::run_printing;
use mixplat::experiments::stability_report::StringStabilityParams;

#[derive(Parser)]
#[command(about = "Eigenvalues, string stability and predicted vs simulated amplitudes")]
struct Cli {
    /// Output folder for the SVG figures.
    #[arg(long, default_value = "results/string_stability")]
    out: PathBuf,
    /// Start over in the output folder: remove what an earlier run wrote there (README,
    /// *Running again*).
    #[arg(long)]
    fresh: bool,
    /// Configurations (default: the study's four topologies and the homogeneous N = 5).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    configs: Option<Vec<String>>,
    /// Speed amplitude of V0's sinusoid for the comparison [km/h] (small: no saturation).
    #[arg(long, default_value_t = StringStabilityParams::default().amplitude_kmh)]
    amplitude_kmh: f64,
    /// Length of the simulated oscillation [s] (the last 3 periods are measured).
    #[arg(long, default_value_t = StringStabilityParams::default().duration_s)]
    duration: f64,
    /// Frequency grid points between 0.01 and 30 rad/s.
    #[arg(long, default_value_t = StringStabilityParams::default().points)]
    points: usize,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let params = StringStabilityParams {
        configs: cli
            .configs
            .unwrap_or_else(|| StringStabilityParams::default().configs),
        amplitude_kmh: cli.amplitude_kmh,
        duration_s: cli.duration,
        points: cli.points,
    };
    run_printing(&params, &cli.out, cli.fresh)?;
    Ok(())
}
