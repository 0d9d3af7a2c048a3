//! Ring throughput against density (docs/model.md, *Ring road*): for (N, R) = (4, 0.25), (8, 0.5),
//! (16, 0.75), every composition, the free-flow line and a red mark where a run collided.
//! The table printed has one line per run with its lane statistics (lane changes per
//! vehicle, by speed class, lane shares right → left, most-used-lane share).
//! Writes `runs.csv`, `volatility.csv` and `figure_throughput.svg` into `--out`
//! (default `results/ring_throughput/`), resumably.
//!
//! ```text
//! cargo run --release --example ring_throughput
//! cargo run --release --example ring_throughput -- --seeds 1..10 --dt 0.01
//! cargo run --release --example ring_throughput -- --shard 2/4 --out results/rt-2   # one shard
//! cargo run --release --example ring_throughput -- --merge results/rt-1,results/rt-2,…
//! ```
//! Defaults: the ten densities of docs/model.md, *Ring road*, one seed, 300 s + 600 s at dt = 0.05 s (the
//! the study's step 0.01 s with `--dt 0.01`). With `--n`/`--r` the panels are their cross
//! product.

use anyhow::{ensure, Context as _};
use mixplat::cli::ring::RingCli;
use mixplat::output::ring as ring_output;
use mixplat::ring::acc_capacity_vph;

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let args = &RingCli::parse_about("Ring throughput vs density for three (N, R) panels");
    args.init_threads();
    let campaign = args.throughput_campaign()?;
    let out = args.out_dir("ring_throughput");
    let done = args.run_or_merge(&campaign, &out)?;
    println!("{}", done.summary);
    let Some(rows) = &done.rows else {
        println!(
            "shard done; merge the shard folders with --merge DIR1,DIR2,… for the final files"
        );
        return Ok(());
    };
    print!("{}", ring_output::format_runs_table(rows));
    for f in &done.files {
        println!("wrote {}", f.display());
    }
    // the physics claims the figure rests on
    let base = &done.campaign.base;
    let v_max = base
        .speed_classes_kmh
        .iter()
        .fold(0.0_f64, |a, &b| a.max(b + base.speed_spread_kmh))
        / 3.6;
    let bound = acc_capacity_vph(
        base.lanes,
        v_max,
        &base.controllers.acc,
        base.automated_length_m,
    );
    for r in rows.iter().filter(|r| r.composition == "acc") {
        let q = r.throughput_vph.context("an all-ACC run collided")?;
        ensure!(
            q <= 1.02 * bound,
            "all-ACC D = {}: {q:.0} veh/h above the ACC capacity {bound:.0}",
            r.density
        );
    }
    Ok(())
}
