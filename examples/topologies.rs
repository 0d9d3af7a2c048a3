//! Connectivity matrices of docs/model.md, *Configurations, egoLeader and topology*: prints C and C′ of `-LLLL`, `-PPPP`, `-PLPP`,
//! `-PGGP` and C′ of the two leaderless examples `GGGGG`, `GGPPPL`, each with whether it
//! is lower-triangular (no vehicle uses data from behind), and writes each as CSV into
//! `results/topologies/` (`C_<config>.csv`, `Cprime_<config>.csv`).
//!
//! `cargo run --release --example topologies -- --help` lists the flags.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use mixplat::output::write_atomic;
use mixplat::vehicles::connectivity::{connectivity, extended_connectivity, ConnectivityMatrix};
use mixplat::vehicles::{Configuration, ControllerKind};

#[derive(Parser)]
#[command(
    about = "Connectivity matrices C and C' of mixed platoons (docs/model.md, *Configurations, egoLeader and topology*)"
)]
struct Cli {
    /// Output folder for the CSV files.
    #[arg(long, default_value = "results/topologies")]
    out: PathBuf,
    /// Every vehicle uses V0 as its leader (no egoLeader election).
    #[arg(long)]
    no_election: bool,
}

/// Configurations shown with both C and C′.
const BOTH: [&str; 4] = ["-LLLL", "-PPPP", "-PLPP", "-PGGP"];
/// Configurations shown with C′ only (their heads have no egoLeader).
const EXTENDED_ONLY: [&str; 2] = ["GGGGG", "GGPPPL"];

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let election = !cli.no_election;
    let mut matrices: Vec<(&str, ConnectivityMatrix)> = Vec::new();
    for text in BOTH.iter().chain(&EXTENDED_ONLY) {
        let config: Configuration = text.parse()?;
        if BOTH.contains(text) {
            matrices.push(("C", connectivity(&config, election)));
        }
        matrices.push(("Cprime", extended_connectivity(&config, election)));
    }
    for (prefix, matrix) in &matrices {
        let config = matrix.configuration();
        let lower = matrix.is_lower_triangular();
        println!("{matrix}");
        println!("lower-triangular: {}\n", if lower { "yes" } else { "no" });
        // PATH/PLOEG-only platoons only look ahead; these GSBL ones all have a GSBL car
        // with a follower, whose beacons it uses
        let has_gsbl = config.kinds().contains(&ControllerKind::Gsbl);
        anyhow::ensure!(
            lower != has_gsbl,
            "{config}: expected lower-triangular = {}, got {lower}",
            !has_gsbl
        );
        let suffix = if election { "" } else { "_no-election" };
        let path = cli.out.join(format!("{prefix}_{config}{suffix}.csv"));
        write_atomic(&path, matrix.to_csv().as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    println!(
        "wrote {} CSV files into {}",
        matrices.len(),
        cli.out.display()
    );
    Ok(())
}
