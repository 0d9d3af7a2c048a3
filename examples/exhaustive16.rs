//! Exhaustive worst-case search over every N = 16 configuration over {P, L, G}
//! (3^15 = 14 348 907), which the study could only sample (issue 7).
//!
//! 1. **Screen** every configuration with the analytic model ([`mixplat::analysis::Screen`]:
//!    exact discrete linearisation, perfect communication, steady state of the sinusoidal
//!    scenario): predicted Δa(c) against the all-ACC string and predicted Δd(c) against
//!    the homogeneous platoons. Parallel (rayon), streaming over configuration indices
//!    (the k-th configuration of `AllConfigurations` is built from its base-3 digits),
//!    resumable: after every chunk the progress and the current top lists are written
//!    atomically to `<out>/checkpoint.json`; a rerun continues from there.
//! 2. Keep the `--top` (1000) configurations with the worst predicted Δa and the worst
//!    predicted Δd, **simulate** them in both scenarios with the study engine
//!    ([`mixplat::study::run_study`], full non-linear simulator, `--comm` beacons), and
//!    the same for a seeded random sample of `--sample` (1000) configurations.
//! 3. Report the worst simulated Δa(c) and Δd(c) of each set side by side
//!    (`<out>/summary.txt`, `<out>/{top,sample}_{sinusoidal,braking}.csv`).
//!
//! `--limit K` screens only the first K configurations (a slice, to time it: the full
//! screen time is extrapolated), `--threads T` sets the worker count.
//!
//! `cargo run --release --example exhaustive16 -- --help` lists the flags.

use std::cmp::Ordering;
use std::collections::{BTreeSet, BinaryHeap};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Parser;
use mixplat::analysis::{
    config_from_index, kinds_from_index, Domain, LinearModel, ModelParams, Screen, ScreenWork,
};
use mixplat::cli::CommArg;
use mixplat::metrics::ConfigMetrics;
use mixplat::report::{configs_csv, write_atomic};
use mixplat::study::{run_study, Scorer};
use mixplat::vehicles::topology::{parse_alphabet, sample_configurations};
use mixplat::vehicles::{Configuration, ControllerKind};
use mixplat::{CommMode, PlatoonSetup, ScenarioKind};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Parser)]
#[command(about = "Analytic screen of every N = 16 configuration, then simulation of the worst")]
struct Cli {
    /// Output folder (checkpoint, CSVs, summary).
    #[arg(long, default_value = "results/exhaustive16")]
    out: PathBuf,
    /// Number of vehicles N.
    #[arg(long, default_value_t = 16)]
    n: usize,
    /// Follower letters.
    #[arg(long, default_value = "PLG")]
    alphabet: String,
    /// Screen only the first K configurations (a timing slice).
    #[arg(long)]
    limit: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Configurations per checkpointed chunk.
    #[arg(long, default_value_t = 1 << 19)]
    chunk: u64,
    /// How many worst configurations to keep per ranking.
    #[arg(long, default_value_t = 1000)]
    top: usize,
    /// Size of the random comparison sample.
    #[arg(long, default_value_t = 1000)]
    sample: usize,
    /// Seed of the random sample.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Communication of the simulations.
    #[arg(long, value_enum, default_value_t = CommArg::Plexe)]
    comm: CommArg,
    /// Ignore an existing checkpoint and start over.
    #[arg(long)]
    fresh: bool,
    /// Stop after the screen (no simulations).
    #[arg(long)]
    no_sim: bool,
    /// Rounds of simulated local search (single-letter changes, steepest descent) from
    /// the worst simulated configuration of the screened set, per scenario and metric;
    /// 0 disables it.
    #[arg(long, default_value_t = 50)]
    refine: usize,
    /// Starting points of the local search: the this-many worst simulated configurations
    /// of the screened set, per scenario and metric.
    #[arg(long, default_value_t = 4)]
    refine_starts: usize,
}

/// A configuration index with its predicted score (lower = worse).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Entry {
    value: f64,
    index: u64,
}

impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.value
            .total_cmp(&other.value)
            .then(self.index.cmp(&other.index))
    }
}

/// The `k` lowest entries (max-heap of the kept ones).
#[derive(Debug, Clone, Default)]
struct Lowest {
    k: usize,
    heap: BinaryHeap<Entry>,
}

impl Lowest {
    fn new(k: usize) -> Self {
        Self {
            k,
            heap: BinaryHeap::with_capacity(k + 1),
        }
    }
    fn offer(&mut self, e: Entry) {
        if self.heap.len() < self.k {
            self.heap.push(e);
        } else if self.heap.peek().is_some_and(|top| e < *top) {
            self.heap.pop();
            self.heap.push(e);
        }
    }
    fn merge(mut self, other: Self) -> Self {
        for e in other.heap {
            self.offer(e);
        }
        self
    }
    fn sorted(&self) -> Vec<Entry> {
        let mut v: Vec<Entry> = self.heap.iter().copied().collect();
        v.sort();
        v
    }
}

/// Progress written after every chunk.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    n: usize,
    alphabet: String,
    total: u64,
    next: u64,
    screen_seconds: f64,
    top_delta_a: Vec<Entry>,
    top_delta_d: Vec<Entry>,
}

/// Configurations per parallel work item.
const BLOCK: u64 = 4096;

struct Accum {
    work: ScreenWork,
    kinds: Vec<ControllerKind>,
    da: Lowest,
    dd: Lowest,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("thread pool")?;
    }
    let alphabet = parse_alphabet(&cli.alphabet)?;
    let mut letters: Vec<ControllerKind> = Vec::new();
    for k in alphabet {
        if !letters.contains(&k) {
            letters.push(k);
        }
    }
    let n = cli.n;
    let total = (letters.len() as u64).pow(n as u32 - 1);
    let end = cli.limit.map_or(total, |l| l.min(total));
    let sin = setup(ScenarioKind::Sinusoidal, cli.comm);
    let screen = Screen::for_setup(n, &sin);
    let ckpt_path = cli.out.join("checkpoint.json");
    let mut ckpt = match std::fs::read_to_string(&ckpt_path) {
        Ok(text) if !cli.fresh => {
            let c: Checkpoint = serde_json::from_str(&text).context("reading the checkpoint")?;
            anyhow::ensure!(
                c.n == n && c.alphabet == cli.alphabet && c.total == total,
                "{} is of another search (N = {}, alphabet {}); use --fresh or another --out",
                ckpt_path.display(),
                c.n,
                c.alphabet
            );
            println!(
                "resuming at configuration {} of {total} ({:.1} s screened so far)",
                c.next, c.screen_seconds
            );
            c
        }
        _ => Checkpoint {
            n,
            alphabet: cli.alphabet.clone(),
            total,
            next: 0,
            screen_seconds: 0.0,
            top_delta_a: Vec::new(),
            top_delta_d: Vec::new(),
        },
    };
    let mut da = Lowest::new(cli.top);
    let mut dd = Lowest::new(cli.top);
    {
        // re-score the kept indices: JSON does not round-trip every f64 to the bit, and
        // ties are broken by index, so exact values keep a resumed search identical to
        // an uninterrupted one
        let mut work = ScreenWork::default();
        let mut kinds = vec![ControllerKind::Independent; n];
        let kept: BTreeSet<u64> = ckpt
            .top_delta_a
            .iter()
            .chain(&ckpt.top_delta_d)
            .map(|e| e.index)
            .collect();
        for index in kept {
            kinds_from_index(index, &letters, &mut kinds);
            let r = screen.evaluate(&kinds, &mut work);
            da.offer(Entry {
                value: r.delta_a,
                index,
            });
            dd.offer(Entry {
                value: r.delta_d,
                index,
            });
        }
    }
    let started_at = ckpt.next;
    let clock = Instant::now();
    let base_seconds = ckpt.screen_seconds;
    while ckpt.next < end {
        let lo = ckpt.next;
        let hi = (lo + cli.chunk).min(end);
        let t = Instant::now();
        let blocks = (hi - lo).div_ceil(BLOCK);
        let acc = (0..blocks)
            .into_par_iter()
            .fold(
                || Accum {
                    work: ScreenWork::default(),
                    kinds: vec![ControllerKind::Independent; n],
                    da: Lowest::new(cli.top),
                    dd: Lowest::new(cli.top),
                },
                |mut a, block| {
                    let first = lo + block * BLOCK;
                    for index in first..(first + BLOCK).min(hi) {
                        kinds_from_index(index, &letters, &mut a.kinds);
                        let r = screen.evaluate(&a.kinds, &mut a.work);
                        a.da.offer(Entry {
                            value: r.delta_a,
                            index,
                        });
                        a.dd.offer(Entry {
                            value: r.delta_d,
                            index,
                        });
                    }
                    a
                },
            )
            .map(|a| (a.da, a.dd))
            .reduce(
                || (Lowest::new(cli.top), Lowest::new(cli.top)),
                |x, y| (x.0.merge(y.0), x.1.merge(y.1)),
            );
        da = da.merge(acc.0);
        dd = dd.merge(acc.1);
        ckpt.next = hi;
        ckpt.screen_seconds = base_seconds + clock.elapsed().as_secs_f64();
        ckpt.top_delta_a = da.sorted();
        ckpt.top_delta_d = dd.sorted();
        write_atomic(&ckpt_path, serde_json::to_string(&ckpt)?.as_bytes())?;
        let rate = (hi - lo) as f64 / t.elapsed().as_secs_f64();
        println!(
            "screened {hi}/{total} ({:.1} %), {:.2} M configs/s, worst predicted Δa {:.4}, Δd {:.3}",
            100.0 * hi as f64 / total as f64,
            rate * 1e-6,
            ckpt.top_delta_a.first().map_or(f64::NAN, |e| e.value),
            ckpt.top_delta_d.first().map_or(f64::NAN, |e| e.value),
        );
    }
    let screened_now = ckpt.next - started_at;
    let elapsed_now = clock.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let mut summary = String::new();
    writeln!(
        summary,
        "N = {n} over {}: {total} configurations; screened {} ({} in this run, {:.2} s, {threads} threads)",
        cli.alphabet, ckpt.next, screened_now, elapsed_now
    )?;
    if screened_now > 0 {
        let per = elapsed_now / screened_now as f64;
        writeln!(
            summary,
            "screen: {:.3} µs per configuration per thread-pool ({:.2} M/s); full screen of {total}: {:.1} s (extrapolated from this run's rate)",
            per * 1e6,
            1e-6 / per,
            per * total as f64
        )?;
    }
    writeln!(
        summary,
        "screen time accumulated over all runs: {:.1} s",
        ckpt.screen_seconds
    )?;
    print!("{summary}");
    if cli.no_sim {
        write_atomic(&cli.out.join("summary.txt"), summary.as_bytes())?;
        return Ok(());
    }

    // simulate the top lists and the random sample in both scenarios
    let mut top: Vec<Configuration> = Vec::new();
    let mut seen = BTreeSet::new();
    for e in ckpt.top_delta_a.iter().chain(&ckpt.top_delta_d) {
        if seen.insert(e.index) {
            top.push(config_from_index(n, &letters, e.index));
        }
    }
    let sample = sample_configurations(n, &letters, cli.sample, cli.seed);
    writeln!(
        summary,
        "\nsimulated ({:?} communication): {} distinct screened-worst configurations, {} random (seed {})",
        cli.comm,
        top.len(),
        sample.len(),
        cli.seed
    )?;
    // the frequency response is a steady state only for internally stable platoons
    let params = ModelParams::from_setup(&sin);
    for (name, set) in [("screened-worst", &top), ("random", &sample)] {
        let radii: Vec<f64> = set
            .par_iter()
            .map(|c| {
                LinearModel::new(c, &params, Domain::Discrete)
                    .map_or(f64::NAN, |m| m.spectral_radius())
            })
            .collect();
        let unstable = radii.iter().filter(|r| r.is_nan() || **r >= 1.0).count();
        let slowest = radii.iter().copied().fold(0.0, f64::max);
        writeln!(
            summary,
            "internal stability of the {name} set: {unstable} of {} not stable; largest |λ| = {slowest:.6} (σ = {:.4} 1/s)",
            set.len(),
            slowest.ln() / params.dt_s
        )?;
    }
    writeln!(
        summary,
        "{:<11} {:<7} {:>10} {:<18} {:>10} {:<18} {:>9}",
        "scenario", "set", "worst Δa", "config", "worst Δd", "config", "collided"
    )?;
    for kind in [ScenarioKind::Sinusoidal, ScenarioKind::Braking] {
        let s = setup(kind, cli.comm);
        let t = Instant::now();
        let top_result = run_study(&s, &top)?;
        let sample_result = run_study(&s, &sample)?;
        let sim_s = t.elapsed().as_secs_f64();
        for (name, result) in [("screen", &top_result), ("sample", &sample_result)] {
            let rows = &result.configs;
            let wa = worst(rows, |m| m.delta_a);
            let wd = worst(rows, |m| m.delta_d);
            writeln!(
                summary,
                "{:<11} {:<7} {:>10.4} {:<18} {:>10.3} {:<18} {:>9}",
                kind.to_string(),
                name,
                wa.delta_a,
                wa.config.to_string(),
                wd.delta_d,
                wd.config.to_string(),
                rows.iter().filter(|m| m.collided).count()
            )?;
            let file = cli.out.join(format!(
                "{}_{kind}.csv",
                if name == "screen" { "top" } else { "sample" }
            ));
            write_atomic(&file, configs_csv(rows)?.as_bytes())?;
        }
        // simulated local search from the screened set's worst cases
        if cli.refine > 0 {
            let scorer = Scorer::for_configs(&s, &top)?;
            let t = Instant::now();
            let mut simulated = 0usize;
            let mut found = Vec::new();
            for metric in [Metric::DeltaA, Metric::DeltaD] {
                let mut starts: Vec<&ConfigMetrics> = top_result
                    .configs
                    .iter()
                    .filter(|m| !metric.of(m).is_nan())
                    .collect();
                starts.sort_by(|a, b| metric.of(a).total_cmp(&metric.of(b)));
                let mut best: Option<ConfigMetrics> = None;
                for start in starts.into_iter().take(cli.refine_starts.max(1)) {
                    let (m, runs) =
                        local_search(&scorer, start.clone(), metric, &letters, cli.refine)?;
                    simulated += runs;
                    if best.as_ref().is_none_or(|b| metric.of(&m) < metric.of(b)) {
                        best = Some(m);
                    }
                }
                found.push(best.expect("at least one start"));
            }
            writeln!(
                summary,
                "{:<11} {:<7} {:>10.4} {:<18} {:>10.3} {:<18} {:>9}",
                kind.to_string(),
                "refined",
                found[0].delta_a,
                found[0].config.to_string(),
                found[1].delta_d,
                found[1].config.to_string(),
                found.iter().filter(|m| m.collided).count()
            )?;
            writeln!(
                summary,
                "  (local search: {simulated} simulations in {:.1} s, from the {} worst, up to {} \
                 rounds of 1-letter changes)",
                t.elapsed().as_secs_f64(),
                cli.refine_starts.max(1),
                cli.refine
            )?;
        }
        // how well the screen ranks the random sample in this scenario
        let mut work = ScreenWork::default();
        let predicted: Vec<_> = sample
            .iter()
            .map(|c| screen.evaluate(c.kinds(), &mut work))
            .collect();
        let rows = &sample_result.configs;
        let rho_a = spearman(
            &predicted.iter().map(|p| p.delta_a).collect::<Vec<_>>(),
            &rows.iter().map(|m| m.delta_a).collect::<Vec<_>>(),
        );
        let rho_d = spearman(
            &predicted.iter().map(|p| p.delta_d).collect::<Vec<_>>(),
            &rows.iter().map(|m| m.delta_d).collect::<Vec<_>>(),
        );
        writeln!(
            summary,
            "  ({kind}: {sim_s:.1} s of simulation; Spearman rank correlation of predicted vs \
             simulated over the random sample: Δa {rho_a:.3}, Δd {rho_d:.3})"
        )?;
    }
    print!("{}", &summary[summary.find("\nsimulated").unwrap_or(0)..]);
    write_atomic(&cli.out.join("summary.txt"), summary.as_bytes())?;
    println!("wrote {}", cli.out.join("summary.txt").display());
    Ok(())
}

fn setup(kind: ScenarioKind, comm: CommArg) -> PlatoonSetup {
    let mut s = PlatoonSetup::new(kind);
    s.comm.mode = match comm {
        CommArg::Plexe => CommMode::Plexe,
        CommArg::Perfect => CommMode::Perfect,
    };
    s
}

/// The configuration with the lowest value (NaN last).
fn worst(rows: &[ConfigMetrics], f: impl Fn(&ConfigMetrics) -> f64) -> &ConfigMetrics {
    rows.iter()
        .min_by(|a, b| {
            let (x, y) = (f(a), f(b));
            x.is_nan().cmp(&y.is_nan()).then(x.total_cmp(&y))
        })
        .expect("non-empty")
}

/// Spearman rank correlation of two equally long series (ties by position).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&x, &y| v[x].total_cmp(&v[y]));
        let mut r = vec![0.0; v.len()];
        for (k, &i) in idx.iter().enumerate() {
            r[i] = k as f64;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let mean = (n - 1.0) / 2.0;
    let cov: f64 = ra
        .iter()
        .zip(&rb)
        .map(|(x, y)| (x - mean) * (y - mean))
        .sum();
    let var: f64 = ra.iter().map(|x| (x - mean).powi(2)).sum();
    cov / var
}

/// Which simulated metric a local search minimises.
#[derive(Debug, Clone, Copy)]
enum Metric {
    DeltaA,
    DeltaD,
}

impl Metric {
    fn of(self, m: &ConfigMetrics) -> f64 {
        match self {
            Self::DeltaA => m.delta_a,
            Self::DeltaD => m.delta_d,
        }
    }
}

/// Steepest descent on `metric` over single-letter changes, simulated; returns the worst
/// configuration reached and the number of simulations run.
fn local_search(
    scorer: &Scorer,
    start: ConfigMetrics,
    metric: Metric,
    letters: &[ControllerKind],
    rounds: usize,
) -> anyhow::Result<(ConfigMetrics, usize)> {
    let mut current = start;
    let mut seen: BTreeSet<Configuration> = BTreeSet::new();
    seen.insert(current.config.clone());
    let mut runs = 0;
    for _ in 0..rounds {
        let kinds = current.config.kinds().to_vec();
        let mut neighbours: Vec<Configuration> = Vec::new();
        for i in 1..kinds.len() {
            for l in letters.iter().filter(|l| **l != kinds[i]) {
                let mut k = kinds.clone();
                k[i] = *l;
                let c = Configuration::from_kinds(k).expect("followers are never `-`");
                if seen.insert(c.clone()) {
                    neighbours.push(c);
                }
            }
        }
        runs += neighbours.len();
        let scored: Vec<ConfigMetrics> = neighbours
            .par_iter()
            .map(|c| scorer.score(c).map(|s| s.metrics))
            .collect::<Result<_, _>>()?;
        let Some(best) = scored
            .into_iter()
            .filter(|m| !metric.of(m).is_nan())
            .min_by(|a, b| metric.of(a).total_cmp(&metric.of(b)))
        else {
            break;
        };
        if metric.of(&best) < metric.of(&current) {
            current = best;
        } else {
            break;
        }
    }
    Ok((current, runs))
}
