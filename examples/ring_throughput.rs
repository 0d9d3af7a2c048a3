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
//! ```
//! Defaults: the ten densities of docs/model.md, *Ring road*, one seed, 300 s + 600 s at dt = 0.05 s (the
//! the study's step 0.01 s with `--dt 0.01`). With `--n`/`--r` the panels are their cross
//! product.

use anyhow::{ensure, Context as _};
use mixplat::campaign::ring::{jobs_for_pairs, run_campaign, RingCampaign};
use mixplat::cli::ring::{RingCli, RingDefaults};
use mixplat::output::ring as ring_output;
use mixplat::ring::acc_capacity_vph;

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let args = &RingCli::parse_about("Ring throughput vs density for three (N, R) panels");
    args.init_threads();
    let defaults = RingDefaults::spec(vec![1], RingDefaults::coarse_base());
    let template = args.campaign(&defaults)?;
    let pairs: Vec<(usize, f64)> = match (&args.n, &args.r) {
        (None, None) => vec![(4, 0.25), (8, 0.5), (16, 0.75)],
        (n, r) => {
            let n = n.clone().unwrap_or(defaults.n.clone());
            let r = r.clone().unwrap_or(defaults.r.clone());
            n.iter()
                .flat_map(|&n| r.iter().map(move |&r| (n, r)))
                .collect()
        }
    };
    let seeds: Vec<u64> = {
        let mut s: Vec<u64> = template.jobs.iter().map(|j| j.seed).collect();
        s.sort_unstable();
        s.dedup();
        s
    };
    let densities = args.densities.clone().unwrap_or(defaults.densities.clone());
    let comps = args
        .compositions
        .clone()
        .unwrap_or(defaults.compositions.clone());
    let mut campaign = RingCampaign::new(
        template.base.clone(),
        jobs_for_pairs(&densities, &comps, &pairs, &seeds)?,
    );
    campaign.chunk_size = template.chunk_size;
    let out = args.out_dir("ring_throughput");
    let t0 = std::time::Instant::now();
    let outcome = run_campaign(&campaign, &out, &args.options())?;
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "{} chunks ({} computed, {} reused), {:.3e} vehicle-updates in {wall:.1} s",
        outcome.chunks_total,
        outcome.chunks_computed,
        outcome.chunks_reused,
        outcome.vehicle_updates as f64
    );
    let Some(rows) = outcome.rows else {
        println!("shard done; merge the shard folders for the final files");
        return Ok(());
    };
    print!("{}", ring_output::format_runs_table(&rows));
    let svg = out.join("figure_throughput.svg");
    ring_output::write_throughput_svg(&svg, &rows, &pairs)?;
    for f in outcome.files.iter().chain([&svg]) {
        println!("wrote {}", f.display());
    }
    // the physics claims the figure rests on
    let base = &campaign.base;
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
