//! Speed volatility on the ring (docs/model.md, *Ring road*): N = 8 (R = 0.5), D = 60 and
//! 120, every composition; prints the median ξ and the lane statistics (lane changes per
//! vehicle, by speed class, lane shares, most-used-lane share, seeds averaged) of each.
//! Writes `runs.csv`, `volatility.csv` and `figure_volatility.svg` (box plots, one panel
//! per density) into `--out` (default `results/ring_volatility/`).
//!
//! ```text
//! cargo run --release --example ring_volatility
//! cargo run --release --example ring_volatility -- --seeds 1..10 --dt 0.01
//! cargo run --release --example ring_volatility -- --merge results/rv-1,results/rv-2,…
//! ```
//! Defaults: seeds 1..3, 300 s + 600 s at dt = 0.05 s.

use anyhow::Context as _;
use mixplat::cli::ring::RingCli;
use mixplat::output::ring as ring_output;

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let args = &RingCli::parse_about("Ring volatility box plots");
    args.init_threads();
    let campaign = args.volatility_campaign()?;
    let out = args.out_dir("ring_volatility");
    let done = args.run_or_merge(&campaign, &out)?;
    println!("{}", done.summary);
    let Some(runs) = &done.rows else {
        println!(
            "shard done; merge the shard folders with --merge DIR1,DIR2,… for the final files"
        );
        return Ok(());
    };
    let path = out.join("volatility.csv");
    let text = std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
    let rows = ring_output::parse_volatility(&text).map_err(anyhow::Error::msg)?;
    println!(
        "{:>5} {:>5} {:>8} {:>10}",
        "comp", "D", "vehicles", "median ξ"
    );
    let mut keys: Vec<(String, u64)> = rows
        .iter()
        .map(|r| (r.composition.clone(), r.density.to_bits()))
        .collect();
    keys.dedup();
    for (comp, d) in keys {
        let mut v: Vec<f64> = rows
            .iter()
            .filter(|r| r.composition == comp && r.density.to_bits() == d)
            .map(|r| r.volatility)
            .collect();
        v.sort_by(f64::total_cmp);
        println!(
            "{comp:>5} {:>5} {:>8} {:>10.4}",
            f64::from_bits(d),
            v.len(),
            v[v.len() / 2]
        );
    }
    // lane changes per vehicle (whole run, window, by class) and lane use, seeds averaged
    println!();
    print!("{}", ring_output::format_lane_table(runs));
    for f in &done.files {
        println!("wrote {}", f.display());
    }
    anyhow::ensure!(rows
        .iter()
        .all(|r| r.volatility.is_finite() && r.volatility >= 0.0));
    Ok(())
}
