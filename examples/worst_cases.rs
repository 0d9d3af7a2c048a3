//! The study's single-platoon campaigns (SPEC §5): both scenarios, N = 4 and 8 exhaustive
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
//! ```text
//! cargo run --release --example worst_cases                       # the whole campaign
//! cargo run --release --example worst_cases -- --shard 2/4 --out results/wc-2   # one shard
//! cargo run --release --example worst_cases -- --merge results/wc-1,results/wc-2,…  # merge
//! ```

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use mixplat::campaign::sweep::{merge, run_sweep, Shard, Sweep, SweepGroup, SweepOptions};
use mixplat::cli::thread_pool;
use mixplat::metrics::ConfigMetrics;
use mixplat::output::{
    worst_case_cells, worst_case_line, worst_cases, write_atomic, MetricKey, WORST_CASES_HEADER,
};
use mixplat::{PlatoonSetup, ScenarioKind};
use plotters::prelude::*;
use vehicles::topology::{parse_alphabet, sample_configurations, AllConfigurations};
use vehicles::{Configuration, ControllerKind};

#[derive(Parser)]
#[command(about = "Worst-case configurations of the single-platoon campaigns (SPEC §5)")]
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
    #[arg(long, default_value_t = 1000)]
    sample: usize,
    /// Exhaustive when an alphabet has at most this many configurations of N.
    #[arg(long, default_value_t = 10_000)]
    exhaustive_max: u128,
    /// Master seed: the random sample and the beacon phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Compute only shard K/M (1-based K: chunk c goes to shard c mod M + 1).
    #[arg(long)]
    shard: Option<Shard>,
    /// Merge these shard folders into `--out` instead of running, then report.
    #[arg(long, value_delimiter = ',')]
    merge: Option<Vec<PathBuf>>,
    /// Jobs per resumable chunk.
    #[arg(long, default_value_t = mixplat::campaign::sweep::DEFAULT_CHUNK_SIZE)]
    chunk_size: usize,
}

/// One (scenario, N, alphabet) selection of the campaign.
struct Selection {
    scenario: ScenarioKind,
    n: usize,
    alphabet: String,
    configs: BTreeSet<Configuration>,
}

fn scenario_kind(s: &str) -> anyhow::Result<ScenarioKind> {
    match s.trim() {
        "sinusoidal" => Ok(ScenarioKind::Sinusoidal),
        "braking" => Ok(ScenarioKind::Braking),
        other => anyhow::bail!("unknown scenario `{other}` (sinusoidal, braking)"),
    }
}

/// The job groups (one per (scenario, N), union over the alphabets, first occurrence
/// kept) and the selections to report.
fn plan(cli: &Cli) -> anyhow::Result<(Vec<SweepGroup>, Vec<Selection>)> {
    let mut groups = Vec::new();
    let mut selections = Vec::new();
    let mut kinds: Vec<ScenarioKind> = Vec::new();
    for s in &cli.scenario {
        let kind = scenario_kind(s)?;
        if !kinds.contains(&kind) {
            kinds.push(kind);
        }
    }
    for kind in kinds {
        let setup = PlatoonSetup {
            seed: cli.seed,
            ..PlatoonSetup::new(kind)
        };
        let mut sizes = cli.n.clone();
        let mut seen_n = BTreeSet::new();
        sizes.retain(|n| seen_n.insert(*n));
        for &n in &sizes {
            anyhow::ensure!(n >= 2, "N = {n}: a platoon needs at least 2 vehicles");
            let mut jobs: Vec<Configuration> = Vec::new();
            let mut seen = BTreeSet::new();
            for alphabet in &cli.alphabet {
                let letters = parse_alphabet(alphabet)?;
                let all = AllConfigurations::new(n, &letters);
                let configs: Vec<Configuration> = if all.remaining() <= cli.exhaustive_max {
                    all.collect()
                } else {
                    sample_configurations(n, &letters, cli.sample, cli.seed)
                };
                for c in &configs {
                    if seen.insert(c.clone()) {
                        jobs.push(c.clone());
                    }
                }
                selections.push(Selection {
                    scenario: kind,
                    n,
                    alphabet: alphabet.clone(),
                    configs: configs.into_iter().collect(),
                });
            }
            groups.push(SweepGroup::new(setup.clone(), jobs));
        }
    }
    Ok((groups, selections))
}

/// Number of GSBL followers.
fn g_count(c: &Configuration) -> usize {
    c.kinds()
        .iter()
        .filter(|k| **k == ControllerKind::Gsbl)
        .count()
}

/// Strip plots of Δa(c), Δd(c), η_c over `rows` grouped by the number of G followers.
fn distribution_svg(
    scenario: ScenarioKind,
    n: usize,
    rows: &[&ConfigMetrics],
) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 1200)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((3, 1));
        let metrics: [(&str, &str, MetricKey); 3] = [
            ("Comfort Δa(c)", "Δa(c) [m/s²]", |m| m.delta_a),
            ("Safety Δd(c)", "Δd(c) [m]", |m| m.delta_d),
            ("Efficiency η_c", "η_c", |m| m.eta),
        ];
        let groups = n.saturating_sub(1);
        for (panel, (title, y_desc, key)) in panels.iter().zip(metrics) {
            let values: Vec<f64> = rows
                .iter()
                .map(|m| key(m))
                .filter(|v| v.is_finite())
                .collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let pad = ((hi - lo) * 0.08).max(1e-3);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!(
                        "{title}, {scenario} scenario, N = {n}: {} configurations",
                        rows.len()
                    ),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(70)
                .build_cartesian_2d(-0.5..(groups as f64 + 0.5), (lo - pad)..(hi + pad))?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .light_line_style(WHITE.mix(0.0))
                .x_labels(groups + 1)
                .x_label_formatter(&|x| {
                    if (x - x.round()).abs() < 1e-6 {
                        format!("{:.0}", x.round())
                    } else {
                        String::new()
                    }
                })
                .x_desc("number of GSBL (G) followers")
                .y_desc(y_desc)
                .label_style(("sans-serif", 15))
                .draw()?;
            let jitter = |i: usize| ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 0.6;
            let point = |i: usize, m: &ConfigMetrics| {
                let color = if m.collided {
                    RED.mix(0.8)
                } else {
                    BLUE.mix(0.45)
                };
                Circle::new(
                    (g_count(&m.config) as f64 + jitter(i), key(m)),
                    2,
                    color.filled(),
                )
            };
            chart.draw_series(
                rows.iter()
                    .enumerate()
                    .filter(|(_, m)| key(m).is_finite())
                    .map(|(i, m)| point(i, m)),
            )?;
            // median of each group
            for g in 0..=groups {
                let mut v: Vec<f64> = rows
                    .iter()
                    .filter(|m| g_count(&m.config) == g)
                    .map(|m| key(m))
                    .filter(|v| v.is_finite())
                    .collect();
                if v.is_empty() {
                    continue;
                }
                v.sort_by(f64::total_cmp);
                let median = v[v.len() / 2];
                let x = g as f64;
                chart.draw_series(LineSeries::new(
                    [(x - 0.35, median), (x + 0.35, median)],
                    BLACK.stroke_width(2),
                ))?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let pool = thread_pool(cli.threads)?;
    let (groups, selections) = plan(&cli)?;
    let jobs: usize = groups.iter().map(|g| g.configs.len()).sum();
    let sweep = Sweep::new(groups, cli.chunk_size)?;
    let started = Instant::now();
    let options = SweepOptions {
        shard: cli.shard,
        ..SweepOptions::default()
    };
    if let Some(dirs) = &cli.merge {
        merge(dirs, &cli.out).context("merging shard folders")?;
    }
    let outcome = pool.install(|| run_sweep(&sweep, &cli.out, &options))?;
    let wall = started.elapsed().as_secs_f64();
    println!(
        "{jobs} jobs in {} chunks ({} computed, {} reused) on {} threads: {:.2} s wall, \
         {} simulations ({:.0}/s), {:.3e} vehicle updates/s",
        outcome.chunks_total,
        outcome.chunks_computed,
        outcome.chunks_reused,
        pool.current_num_threads(),
        wall,
        outcome.simulations,
        outcome.simulations as f64 / wall,
        outcome.vehicle_updates as f64 / wall,
    );
    let Some(rows) = outcome.rows else {
        let shard = cli
            .shard
            .map_or_else(String::new, |s| format!("shard {s} "));
        println!(
            "{shard}done; merge the shard folders with --merge DIR1,DIR2,… to get the final files"
        );
        return Ok(());
    };

    let mut csv = format!("{WORST_CASES_HEADER}\n");
    let mut written = vec![cli.out.join("configs.csv"), cli.out.join("vehicles.csv")];
    for sel in &selections {
        let picked: Vec<&ConfigMetrics> = rows
            .iter()
            .filter(|m| {
                m.scenario == sel.scenario && m.n() == sel.n && sel.configs.contains(&m.config)
            })
            .collect();
        anyhow::ensure!(
            picked.len() == sel.configs.len(),
            "{} N={} {}: {} rows for {} configurations",
            sel.scenario,
            sel.n,
            sel.alphabet,
            picked.len(),
            sel.configs.len()
        );
        let collided = picked.iter().filter(|m| m.collided).count();
        println!(
            "\n{} scenario, N = {}, alphabet {} ({} configurations{}):",
            sel.scenario,
            sel.n,
            sel.alphabet,
            picked.len(),
            if collided > 0 {
                format!(", {collided} COLLIDED")
            } else {
                String::new()
            }
        );
        for (criterion, m) in worst_cases(picked.iter().copied()) {
            println!("  {criterion:<13} {}", worst_case_line(m));
            let cells = worst_case_cells(sel.scenario, sel.n, &sel.alphabet, criterion, m);
            writeln!(csv, "{cells}")?;
        }
    }
    let path = cli.out.join("worst_cases.csv");
    write_atomic(&path, csv.as_bytes())?;
    written.push(path);
    for group in sweep.groups() {
        let scenario = group.setup.scenario.kind();
        let n = group.n();
        let picked: Vec<&ConfigMetrics> = rows
            .iter()
            .filter(|m| m.scenario == scenario && m.n() == n)
            .collect();
        let svg = distribution_svg(scenario, n, &picked)?;
        let path = cli.out.join(format!("distribution_{scenario}_n{n}.svg"));
        write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    println!();
    for p in &written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
