//! Lossy communication (issue 4): how the {P, L, G} N = 8 platoons degrade when beacons
//! are lost.
//!
//! 1. Runs the study-style exhaustive N = 8 campaign over {P, L, G} (2 187 configurations)
//!    in both scenarios on the ideal channel and picks three worst configurations
//!    (not hard-coded): the worst Δa(c) in braking, the worst Δd(c) in braking and the
//!    worst Δd(c) in the sinusoid, each the worst one not already picked and not
//!    homogeneous.
//! 2. For those three and `-PPPPPPP`, `-LLLLLLL`, `-GGGGGGG`, sweeps Bernoulli loss
//!    0, 0.1, …, 0.7 and one Gilbert–Elliott setting (the net-models defaults:
//!    p_gb = 0.02, p_bg = 0.2, loss 0 in Good and 1 in Bad, i.e. 9.1 % stationary loss in
//!    bursts of 5 beacons = 0.5 s on average), both scenarios, seeds 1..=10 (the seed
//!    sets the beacon phases and, per directed link, the channel's random numbers).
//!
//! Δd(c) and Δa(c) are computed against the baselines of the **ideal** channel with the
//! same seed (`-AAAAAAA` for Δa, the homogeneous platoon of each vehicle's controller for
//! Δd): they measure the degradation due to both the mixing and the channel, so that a
//! homogeneous platoon's Δd(c) is 0 at loss 0 and goes negative as beacons are lost.
//!
//! Writes into `--out` (default `results/beacon_loss/`):
//! - `runs.csv`: one row per (configuration, scenario, channel, seed) with
//!   `config,why,scenario,channel,loss,seed,delta_d,delta_a,collided,collision_time_s,lost_share,max_age_s,delta_rms`;
//!   `loss` is the nominal (Bernoulli) or stationary (Gilbert–Elliott) loss probability,
//!   `lost_share` the lost fraction of the beacons addressed to the followers,
//!   `max_age_s` the largest data age of any follower [s], `delta_rms` the largest
//!   per-vehicle RMS of GSBL's δ_i [m/s²] (0 without GSBL), `collision_time_s` empty if
//!   none;
//! - `summary.csv`: per (configuration, scenario, channel) the means over the seeds and
//!   the collision share;
//! - `figure_beacon_loss.svg`: mean Δd(c) and collision share vs Bernoulli loss, one line
//!   per configuration, for each scenario; the Gilbert–Elliott setting as a diamond at its
//!   stationary loss.
//!
//! ```text
//! cargo run --release --example beacon_loss
//! cargo run --release --example beacon_loss -- --seeds 3 --out /tmp/bl
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use mixplat::cli::thread_pool;
use mixplat::metrics::{config_metrics, ConfigMetrics};
use mixplat::net_models::{BernoulliParams, ChannelSpec, GilbertElliottParams, LossSpec};
use mixplat::report::{write_atomic, PALETTE};
use mixplat::study::{run_study, Scorer};
use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
use plotters::prelude::*;
use rayon::prelude::*;
use vehicles::topology::{parse_alphabet, AllConfigurations};
use vehicles::{Configuration, ControllerKind};

#[derive(Parser)]
#[command(about = "Platoons under beacon loss: Bernoulli 0..0.7 and Gilbert-Elliott (issue 4)")]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "results/beacon_loss")]
    out: PathBuf,
    /// Number of vehicles N.
    #[arg(long, default_value_t = 8)]
    n: usize,
    /// Seeds 1..=SEEDS per (configuration, scenario, channel).
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

const SCENARIOS: [ScenarioKind; 2] = [ScenarioKind::Braking, ScenarioKind::Sinusoidal];

/// One channel setting of the sweep.
#[derive(Debug, Clone)]
struct Channel {
    /// `bernoulli` or `gilbert_elliott`.
    name: &'static str,
    /// Nominal (Bernoulli) or stationary (Gilbert–Elliott) loss probability.
    loss: f64,
    spec: ChannelSpec,
}

fn channels() -> Vec<Channel> {
    let mut out: Vec<Channel> = (0..=7)
        .map(|k| {
            let loss = f64::from(k) / 10.0;
            Channel {
                name: "bernoulli",
                loss,
                spec: ChannelSpec {
                    loss: LossSpec::Bernoulli(BernoulliParams { loss }),
                    ..ChannelSpec::default()
                },
            }
        })
        .collect();
    let ge = GilbertElliottParams::default();
    out.push(Channel {
        name: "gilbert_elliott",
        loss: ge.stationary_loss(),
        spec: ChannelSpec {
            loss: LossSpec::GilbertElliott(ge),
            ..ChannelSpec::default()
        },
    });
    out
}

/// A configuration of the sweep and why it is there.
#[derive(Debug, Clone)]
struct Pick {
    config: Configuration,
    why: String,
}

/// The three worst configurations of the ideal-channel campaign (step 1).
fn worst_configurations(n: usize) -> anyhow::Result<Vec<Pick>> {
    let plg = parse_alphabet("PLG")?;
    let all: Vec<Configuration> = AllConfigurations::new(n, &plg).collect();
    let mut studies = BTreeMap::new();
    for kind in SCENARIOS {
        let started = Instant::now();
        let study = run_study(&PlatoonSetup::new(kind), &all)?;
        println!(
            "ideal channel, {kind}, N = {n}: {} configurations in {:.2} s",
            study.configs.len(),
            started.elapsed().as_secs_f64()
        );
        studies.insert(kind, study.configs);
    }
    let homogeneous = |c: &Configuration| {
        let k = c.kinds();
        k[1..].iter().all(|x| *x == k[1])
    };
    type Key = fn(&ConfigMetrics) -> f64;
    let criteria: [(ScenarioKind, &str, Key); 3] = [
        (ScenarioKind::Braking, "worst Δa(c) braking", |m| m.delta_a),
        (ScenarioKind::Braking, "worst Δd(c) braking", |m| m.delta_d),
        (ScenarioKind::Sinusoidal, "worst Δd(c) sinusoidal", |m| {
            m.delta_d
        }),
    ];
    let mut picks: Vec<Pick> = Vec::new();
    for (kind, label, key) in criteria {
        let mut ranked: Vec<&ConfigMetrics> = studies[&kind]
            .iter()
            .filter(|m| key(m).is_finite() && !homogeneous(&m.config))
            .collect();
        ranked.sort_by(|a, b| key(a).total_cmp(&key(b)));
        let m = ranked
            .into_iter()
            .find(|m| picks.iter().all(|p| p.config != m.config))
            .context("no configuration left to pick")?;
        let why = format!(
            "{label} ({:.3}{}{})",
            key(m),
            if label.contains("Δa") {
                " m/s²"
            } else {
                " m"
            },
            if m.collided { ", collided" } else { "" }
        );
        println!("picked {}: {why}", m.config);
        picks.push(Pick {
            config: m.config.clone(),
            why,
        });
    }
    Ok(picks)
}

/// One simulated (configuration, scenario, channel, seed).
#[derive(Debug, Clone)]
struct Row {
    pick: usize,
    scenario: ScenarioKind,
    channel: usize,
    seed: u64,
    delta_d: f64,
    delta_a: f64,
    collision_time_s: Option<f64>,
    lost_share: f64,
    max_age_s: f64,
    delta_rms: f64,
}

/// A CSV number: shortest round-trip, never NaN or infinite.
fn num(column: &str, v: f64) -> anyhow::Result<String> {
    anyhow::ensure!(v.is_finite(), "refusing to write {v} in column `{column}`");
    Ok(format!("{v}"))
}

fn run_one(
    scorer: &Scorer,
    pick: &Pick,
    channel: &Channel,
) -> anyhow::Result<(ConfigMetrics, mixplat::RunOutcome)> {
    let setup = PlatoonSetup {
        channel: channel.spec,
        ..scorer.setup().clone()
    };
    let out = PlatoonSimulation::new(&setup, &pick.config)?.run();
    let metrics = config_metrics(&out.summary, scorer.baselines())?;
    Ok((metrics, out))
}

/// Mean over the seeds of one (configuration, scenario, channel).
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    runs: usize,
    collided: usize,
    delta_d: f64,
    delta_a: f64,
    lost_share: f64,
    max_age_s: f64,
    delta_rms: f64,
}

impl Cell {
    fn collision_share(&self) -> f64 {
        self.collided as f64 / self.runs as f64
    }
}

fn summarise(rows: &[Row]) -> BTreeMap<(usize, ScenarioKind, usize), Cell> {
    let mut cells: BTreeMap<(usize, ScenarioKind, usize), Cell> = BTreeMap::new();
    for r in rows {
        let c = cells.entry((r.pick, r.scenario, r.channel)).or_default();
        c.runs += 1;
        c.collided += usize::from(r.collision_time_s.is_some());
        c.delta_d += r.delta_d;
        c.delta_a += r.delta_a;
        c.lost_share += r.lost_share;
        c.max_age_s += r.max_age_s;
        c.delta_rms += r.delta_rms;
    }
    for c in cells.values_mut() {
        let k = c.runs as f64;
        c.delta_d /= k;
        c.delta_a /= k;
        c.lost_share /= k;
        c.max_age_s /= k;
        c.delta_rms /= k;
    }
    cells
}

type Cells = BTreeMap<(usize, ScenarioKind, usize), Cell>;

/// Four panels: mean Δd(c) (top) and collision share (bottom) vs loss, braking (left) and
/// sinusoidal (right); a line per configuration over the Bernoulli losses and a diamond
/// for the Gilbert–Elliott setting.
fn render_figure(
    picks: &[Pick],
    channels: &[Channel],
    cells: &Cells,
    seeds: u64,
) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1500, 1050)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, legend_area) = root.split_vertically(900);
        let panels = top.split_evenly((2, 2));
        let bernoulli: Vec<usize> = (0..channels.len())
            .filter(|&c| channels[c].name == "bernoulli")
            .collect();
        let x_max = bernoulli
            .iter()
            .map(|&c| channels[c].loss)
            .fold(0.0, f64::max);
        type Value = fn(&Cell) -> f64;
        let rows: [(&str, &str, Value); 2] = [
            ("mean Δd(c) [m]", "Δd(c) [m]", |c| c.delta_d),
            ("collision share", "share of seeds collided", |c| {
                c.collision_share()
            }),
        ];
        for (r, (what, y_desc, value)) in rows.iter().enumerate() {
            for (s, kind) in SCENARIOS.iter().enumerate() {
                let panel = &panels[2 * r + s];
                let values: Vec<f64> = cells
                    .iter()
                    .filter(|((_, k, _), _)| k == kind)
                    .map(|(_, c)| value(c))
                    .collect();
                let (lo, hi) = values
                    .iter()
                    .fold((0.0_f64, 0.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
                let (lo, hi) = if r == 1 {
                    (-0.02, 1.02)
                } else {
                    let pad = ((hi - lo) * 0.06).max(0.05);
                    (lo - pad, hi + pad)
                };
                let mut chart = ChartBuilder::on(panel)
                    .caption(
                        format!("{what} vs beacon loss, {kind}, {seeds} seeds"),
                        ("sans-serif", 20),
                    )
                    .margin(14)
                    .x_label_area_size(44)
                    .y_label_area_size(70)
                    .build_cartesian_2d(-0.02..(x_max + 0.02), lo..hi)?;
                chart
                    .configure_mesh()
                    .x_desc(
                        "loss probability (Bernoulli; diamond: Gilbert–Elliott stationary loss)",
                    )
                    .y_desc(*y_desc)
                    .light_line_style(WHITE.mix(0.0))
                    .label_style(("sans-serif", 14))
                    .draw()?;
                if r == 0 {
                    chart.draw_series(LineSeries::new(
                        [(-0.02, 0.0), (x_max + 0.02, 0.0)],
                        BLACK.mix(0.5).stroke_width(1),
                    ))?;
                }
                for (p, _) in picks.iter().enumerate() {
                    let color = PALETTE[p % PALETTE.len()];
                    let line: Vec<(f64, f64)> = bernoulli
                        .iter()
                        .filter_map(|&c| {
                            cells
                                .get(&(p, *kind, c))
                                .map(|cell| (channels[c].loss, value(cell)))
                        })
                        .collect();
                    chart.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?;
                    chart.draw_series(line.iter().map(|&pt| Circle::new(pt, 3, color.filled())))?;
                    for (c, ch) in channels.iter().enumerate() {
                        if ch.name == "bernoulli" {
                            continue;
                        }
                        if let Some(cell) = cells.get(&(p, *kind, c)) {
                            // spread the diamonds a little so they do not hide each other
                            let x = ch.loss + (p as f64 - 2.5) * 0.006;
                            let y = value(cell);
                            chart.draw_series(std::iter::once(Polygon::new(
                                vec![
                                    (x - 0.008, y),
                                    (x, y + (hi - lo) * 0.02),
                                    (x + 0.008, y),
                                    (x, y - (hi - lo) * 0.02),
                                ],
                                color.mix(0.6).filled(),
                            )))?;
                        }
                    }
                }
            }
        }
        // legend: one line per configuration
        for (p, pick) in picks.iter().enumerate() {
            let color = PALETTE[p % PALETTE.len()];
            let (col, row) = ((p / 3) as i32, (p % 3) as i32);
            let (x, y) = (40 + col * 740, 30 + row * 40);
            legend_area.draw(&PathElement::new(
                vec![(x, y), (x + 40, y)],
                color.stroke_width(3),
            ))?;
            legend_area.draw(&Text::new(
                format!("{}  {}", pick.config, pick.why),
                (x + 52, y - 9),
                ("sans-serif", 17).into_font(),
            ))?;
        }
        root.present()?;
    }
    Ok(svg)
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let pool = thread_pool(cli.threads)?;
    let started = Instant::now();
    let n = cli.n;
    anyhow::ensure!(n >= 2, "N must be at least 2");
    anyhow::ensure!(cli.seeds >= 1, "need at least one seed");
    let worst = pool.install(|| worst_configurations(n))?;
    let mut picks: Vec<Pick> = [
        ControllerKind::Path,
        ControllerKind::Ploeg,
        ControllerKind::Gsbl,
    ]
    .iter()
    .map(|&k| Pick {
        config: Configuration::homogeneous(n, k),
        why: "homogeneous".into(),
    })
    .collect();
    picks.extend(worst);
    let channels = channels();
    let study_done = started.elapsed().as_secs_f64();

    // step 2: ideal-channel baselines per (scenario, seed), then every run in parallel
    let kinds = [
        ControllerKind::Path,
        ControllerKind::Ploeg,
        ControllerKind::Gsbl,
    ];
    let keys: Vec<(ScenarioKind, u64)> = SCENARIOS
        .iter()
        .flat_map(|&k| (1..=cli.seeds).map(move |s| (k, s)))
        .collect();
    let scorers: BTreeMap<(ScenarioKind, u64), Scorer> = pool.install(|| {
        keys.par_iter()
            .map(|&(kind, seed)| {
                let setup = PlatoonSetup {
                    seed,
                    ..PlatoonSetup::new(kind)
                };
                Ok(((kind, seed), Scorer::new(&setup, n, &kinds)?))
            })
            .collect::<anyhow::Result<_>>()
    })?;
    let jobs: Vec<(usize, ScenarioKind, usize, u64)> = (0..picks.len())
        .flat_map(|p| {
            let channels = &channels;
            SCENARIOS.iter().flat_map(move |&k| {
                (0..channels.len()).flat_map(move |c| (1..=cli.seeds).map(move |s| (p, k, c, s)))
            })
        })
        .collect();
    let rows: Vec<Row> = pool.install(|| {
        jobs.par_iter()
            .map(|&(p, scenario, c, seed)| {
                let (m, out) = run_one(&scorers[&(scenario, seed)], &picks[p], &channels[c])?;
                let followers = &out.beacons[1..];
                let lost: u64 = followers.iter().map(|b| b.lost).sum();
                let addressed: u64 = followers.iter().map(|b| b.lost + b.received).sum();
                Ok(Row {
                    pick: p,
                    scenario,
                    channel: c,
                    seed,
                    delta_d: m.delta_d,
                    delta_a: m.delta_a,
                    collision_time_s: out.summary.collision.map(|c| c.time_s),
                    lost_share: if addressed == 0 {
                        0.0
                    } else {
                        lost as f64 / addressed as f64
                    },
                    max_age_s: out.data_age[1..]
                        .iter()
                        .map(|a| a.max_s)
                        .fold(0.0, f64::max),
                    delta_rms: out.delta.iter().map(|d| d.rms).fold(0.0, f64::max),
                })
            })
            .collect::<anyhow::Result<_>>()
    })?;
    let sweep_done = started.elapsed().as_secs_f64();

    // outputs
    let mut runs = csv::Writer::from_writer(Vec::new());
    runs.write_record([
        "config",
        "why",
        "scenario",
        "channel",
        "loss",
        "seed",
        "delta_d",
        "delta_a",
        "collided",
        "collision_time_s",
        "lost_share",
        "max_age_s",
        "delta_rms",
    ])?;
    for r in &rows {
        let ch = &channels[r.channel];
        runs.write_record([
            picks[r.pick].config.to_string(),
            picks[r.pick].why.clone(),
            r.scenario.to_string(),
            ch.name.to_string(),
            num("loss", ch.loss)?,
            r.seed.to_string(),
            num("delta_d", r.delta_d)?,
            num("delta_a", r.delta_a)?,
            r.collision_time_s.is_some().to_string(),
            match r.collision_time_s {
                Some(t) => num("collision_time_s", t)?,
                None => String::new(),
            },
            num("lost_share", r.lost_share)?,
            num("max_age_s", r.max_age_s)?,
            num("delta_rms", r.delta_rms)?,
        ])?;
    }
    let runs = String::from_utf8(runs.into_inner()?)?;
    let cells = summarise(&rows);
    let mut summary = csv::Writer::from_writer(Vec::new());
    summary.write_record([
        "config",
        "scenario",
        "channel",
        "loss",
        "runs",
        "collision_share",
        "mean_delta_d",
        "mean_delta_a",
        "mean_lost_share",
        "mean_max_age_s",
        "mean_delta_rms",
    ])?;
    for p in 0..picks.len() {
        for scenario in SCENARIOS {
            for (c, ch) in channels.iter().enumerate() {
                let cell = &cells[&(p, scenario, c)];
                summary.write_record([
                    picks[p].config.to_string(),
                    scenario.to_string(),
                    ch.name.to_string(),
                    num("loss", ch.loss)?,
                    cell.runs.to_string(),
                    num("collision_share", cell.collision_share())?,
                    num("mean_delta_d", cell.delta_d)?,
                    num("mean_delta_a", cell.delta_a)?,
                    num("mean_lost_share", cell.lost_share)?,
                    num("mean_max_age_s", cell.max_age_s)?,
                    num("mean_delta_rms", cell.delta_rms)?,
                ])?;
            }
        }
    }
    let summary = String::from_utf8(summary.into_inner()?)?;
    let svg = render_figure(&picks, &channels, &cells, cli.seeds)?;
    for (name, text) in [
        ("runs.csv", &runs),
        ("summary.csv", &summary),
        ("figure_beacon_loss.svg", &svg),
    ] {
        let path = cli.out.join(name);
        write_atomic(&path, text.as_bytes())?;
        println!("wrote {}", path.display());
    }

    // readable summary: mean Δd(c) and collided seeds per loss
    for kind in SCENARIOS {
        println!(
            "\n{kind}: mean Δd(c) [m] (collided seeds of {}) per channel",
            cli.seeds
        );
        let mut header = format!("{:<10}", "config");
        for ch in &channels {
            let label = if ch.name == "bernoulli" {
                format!("p={:.1}", ch.loss)
            } else {
                format!("GE {:.3}", ch.loss)
            };
            let _ = write!(header, " {label:>13}");
        }
        println!("{header}  first loss with a collision");
        for (p, pick) in picks.iter().enumerate() {
            let mut line = format!("{:<10}", pick.config.to_string());
            let mut first = None;
            for (c, ch) in channels.iter().enumerate() {
                let cell = cells[&(p, kind, c)];
                let _ = write!(
                    line,
                    " {:>13}",
                    format!("{:.2} ({})", cell.delta_d, cell.collided)
                );
                if ch.name == "bernoulli" && cell.collided > 0 && first.is_none() {
                    first = Some(ch.loss);
                }
            }
            match first {
                Some(l) => {
                    let _ = write!(line, "  p = {l:.1}");
                }
                None => line.push_str("  none up to 0.7"),
            }
            println!("{line}");
        }
    }
    println!(
        "\nstudy {:.2} s, loss sweep {} runs + {} baselines in {:.2} s, total {:.2} s on {} threads",
        study_done,
        rows.len(),
        4 * scorers.len(),
        sweep_done - study_done,
        started.elapsed().as_secs_f64(),
        pool.current_num_threads()
    );
    Ok(())
}
