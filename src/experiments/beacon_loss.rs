//! Lossy communication: how the {P, L, G} platoons degrade when beacons are
//! lost: the `beacon_loss` example and `kind = "beacon_loss"` files.
//!
//! 1. Runs the study-style exhaustive campaign of N ([`BeaconLossParams::n`], default 8)
//!    over {P, L, G} (2 187 configurations for N = 8) in both scenarios on the ideal
//!    channel and picks three worst configurations (not hard-coded): the worst Δa(c) in
//!    braking, the worst Δd(c) in braking and the worst Δd(c) in the sinusoid, each the
//!    worst one not already picked and not homogeneous.
//! 2. For those three and the homogeneous P, L and G platoons, sweeps Bernoulli loss
//!    0, 0.1, …, 0.7 and one Gilbert–Elliott setting (the net-models defaults:
//!    p_gb = 0.02, p_bg = 0.2, loss 0 in Good and 1 in Bad, i.e. 9.1 % stationary loss in
//!    bursts of 5 beacons = 0.5 s on average), both scenarios, seeds 1..=`seeds` (the
//!    seed sets the beacon phases and, per directed link, the channel's random numbers).
//!
//! Δd(c) and Δa(c) are computed against the baselines of the **ideal** channel with the
//! same seed (`-AAAAAAA` for Δa, the homogeneous platoon of each vehicle's controller for
//! Δd): they measure the degradation due to both the mixing and the channel, so that a
//! homogeneous platoon's Δd(c) is 0 at loss 0 and goes negative as beacons are lost.
//!
//! [`run_beacon_loss`] writes into its folder:
//! - `runs.csv`: one row per (configuration, scenario, channel, seed) with
//!   `config,why,scenario,channel,loss,seed,delta_d,delta_a,collided,collision_time_s,lost_share,max_age_s,delta_rms`;
//!   `loss` is the nominal (Bernoulli) or stationary (Gilbert–Elliott) loss probability,
//!   `lost_share` the lost fraction of the beacons addressed to the followers,
//!   `max_age_s` the largest data age of any follower \[s\], `delta_rms` the largest
//!   per-vehicle RMS of GSBL's δ_i [m/s²] (0 without GSBL), `collision_time_s` empty if
//!   none, `delta_d` and `delta_a` empty for a collided run (it has no metrics);
//! - `summary.csv`: per (configuration, scenario, channel) the means over the seeds and
//!   the collision share (the means of Δd(c) and Δa(c) over the seeds that did not
//!   collide, empty when all did);
//! - `figure_beacon_loss.svg`: mean Δd(c) and collision share vs Bernoulli loss, one line
//!   per configuration, for each scenario; the Gilbert–Elliott setting as a diamond at its
//!   stationary loss.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use net_models::{BernoulliParams, ChannelSpec, GilbertElliottParams, LossSpec};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use sim_core::FieldError;
use vehicles::topology::{parse_alphabet, AllConfigurations};
use vehicles::{Configuration, ControllerKind};

use super::experiment::ExperimentError;
use crate::metrics::{config_metrics, worst_first, ConfigMetrics};
use crate::output::figure::tick_label;
use crate::output::{csv_text, write_files, OutputError, PALETTE};
use crate::par::prelude::*;
use crate::platoon::study::{run_study, Scorer};
use crate::{PlatoonSetup, PlatoonSimulation, RunOutcome, ScenarioKind};

/// Largest N a beacon-loss study may ask for (its first step is exhaustive: 3^(N−1)
/// configurations per scenario).
pub const MAX_BEACON_LOSS_N: usize = 12;
/// Most seeds a beacon-loss study may ask for.
pub const MAX_BEACON_LOSS_SEEDS: u64 = 1000;

/// The `beacon_loss` experiment's parameters (the example's flags but `--out` and
/// `--threads`: the runs use the current rayon pool).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeaconLossParams {
    /// Number of vehicles N, V0 included (3..=[`MAX_BEACON_LOSS_N`]; N = 2 has no
    /// mixed configuration to pick). Default 8.
    pub n: usize,
    /// Seeds 1..=`seeds` per (configuration, scenario, channel)
    /// (1..=[`MAX_BEACON_LOSS_SEEDS`]). Default 10.
    pub seeds: u64,
}

impl Default for BeaconLossParams {
    fn default() -> Self {
        Self { n: 8, seeds: 10 }
    }
}

impl BeaconLossParams {
    /// Checks the ranges of the fields.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(3..=MAX_BEACON_LOSS_N).contains(&self.n) {
            return Err(FieldError::new(
                "n",
                self.n,
                format!("3..={MAX_BEACON_LOSS_N} vehicles (V0 and at least two followers)"),
            ));
        }
        if !(1..=MAX_BEACON_LOSS_SEEDS).contains(&self.seeds) {
            return Err(FieldError::new(
                "seeds",
                self.seeds,
                format!("1..={MAX_BEACON_LOSS_SEEDS}"),
            ));
        }
        Ok(())
    }
}

const SCENARIOS: [ScenarioKind; 2] = [ScenarioKind::Braking, ScenarioKind::Sinusoidal];

/// The homogeneous platoons of the sweep, by follower controller.
const HOMOGENEOUS: [ControllerKind; 3] = [
    ControllerKind::Path,
    ControllerKind::Ploeg,
    ControllerKind::Gsbl,
];

/// Worst configurations picked from the ideal-channel study (step 1).
const WORST_PICKS: usize = 3;

/// Configurations of the loss sweep: the homogeneous ones and the picked worst ones.
pub const PICKS: usize = HOMOGENEOUS.len() + WORST_PICKS;

/// Scenarios of the study and of the loss sweep (braking and sinusoidal).
pub const SCENARIO_COUNT: usize = SCENARIOS.len();

/// Channel settings of the loss sweep (the Bernoulli losses and the Gilbert–Elliott one).
pub fn channel_count() -> usize {
    channels().len()
}

/// Runs of the loss sweep per seed: [`PICKS`] × [`SCENARIO_COUNT`] × [`channel_count`].
pub fn runs_per_seed() -> usize {
    PICKS * SCENARIO_COUNT * channel_count()
}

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
#[derive(Debug, Clone, PartialEq)]
pub struct Pick {
    /// The configuration.
    pub config: Configuration,
    /// `homogeneous`, or the criterion that picked it with its value.
    pub why: String,
}

/// The three worst configurations of the ideal-channel campaign (step 1); each line of
/// progress goes to `progress`.
fn worst_configurations(
    n: usize,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Pick>, ExperimentError> {
    let plg = parse_alphabet("PLG").map_err(crate::SetupError::from)?;
    let all: Vec<Configuration> = AllConfigurations::new(n, &plg).collect();
    let mut studies = BTreeMap::new();
    for kind in SCENARIOS {
        let started = Instant::now();
        let study = run_study(&PlatoonSetup::new(kind), &all)?;
        progress(&format!(
            "ideal channel, {kind}, N = {n}: {} configurations in {:.2} s",
            study.configs.len(),
            started.elapsed().as_secs_f64()
        ));
        studies.insert(kind, study.configs);
    }
    let homogeneous = |c: &Configuration| {
        let k = c.kinds();
        k[1..].iter().all(|x| *x == k[1])
    };
    type Key = fn(&ConfigMetrics) -> f64;
    let criteria: [(ScenarioKind, &str, Key); WORST_PICKS] = [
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
            .filter(|m| (m.collided || key(m).is_finite()) && !homogeneous(&m.config))
            .collect();
        ranked.sort_by(|a, b| worst_first(a, b, key));
        let m = ranked
            .into_iter()
            .find(|m| picks.iter().all(|p| p.config != m.config))
            .ok_or_else(|| ExperimentError::Result("no configuration left to pick".into()))?;
        let why = if m.collided {
            format!("{label} (collided)")
        } else {
            format!(
                "{label} ({:.3}{})",
                key(m),
                if label.contains("Δa") {
                    " m/s²"
                } else {
                    " m"
                }
            )
        };
        progress(&format!("picked {}: {why}", m.config));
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

/// A metric's CSV cell: empty when undefined (NaN: the run collided, or every seed did),
/// else [`num`].
fn metric(column: &str, v: f64) -> Result<String, ExperimentError> {
    if v.is_nan() {
        Ok(String::new())
    } else {
        num(column, v)
    }
}

/// A CSV number: shortest round-trip, never NaN or infinite.
fn num(column: &str, v: f64) -> Result<String, ExperimentError> {
    if v.is_finite() {
        Ok(format!("{v}"))
    } else {
        Err(ExperimentError::Result(format!(
            "refusing to write {v} in column `{column}`"
        )))
    }
}

fn run_one(
    scorer: &Scorer,
    pick: &Pick,
    channel: &Channel,
) -> Result<(ConfigMetrics, RunOutcome), ExperimentError> {
    let setup = PlatoonSetup {
        channel: channel.spec,
        ..scorer.setup().clone()
    };
    let out = PlatoonSimulation::new(&setup, &pick.config)?.run();
    let metrics = config_metrics(&out.summary, scorer.baselines())?;
    Ok((metrics, out))
}

/// Mean over the seeds of one (configuration, scenario, channel): Δd(c) and Δa(c) over
/// the seeds that did not collide (a collided run has no metrics; NaN when every seed
/// collided), the channel's figures over all seeds.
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
        if r.collision_time_s.is_none() {
            c.delta_d += r.delta_d;
            c.delta_a += r.delta_a;
        }
        c.lost_share += r.lost_share;
        c.max_age_s += r.max_age_s;
        c.delta_rms += r.delta_rms;
    }
    for c in cells.values_mut() {
        let k = c.runs as f64;
        // 0 / 0 = NaN: every seed collided
        let clean = (c.runs - c.collided) as f64;
        c.delta_d /= clean;
        c.delta_a /= clean;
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
) -> Result<String, Box<dyn std::error::Error>> {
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
                    .x_label_formatter(&tick_label)
                    .y_label_formatter(&tick_label)
                    .light_line_style(WHITE.mix(0.0))
                    .label_style(("sans-serif", 16))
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
                        .filter(|(_, y)| y.is_finite())
                        .collect();
                    chart.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?;
                    chart.draw_series(line.iter().map(|&pt| Circle::new(pt, 3, color.filled())))?;
                    for (c, ch) in channels.iter().enumerate() {
                        if ch.name == "bernoulli" {
                            continue;
                        }
                        if let Some(cell) = cells
                            .get(&(p, *kind, c))
                            .filter(|cell| value(cell).is_finite())
                        {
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

/// What [`run_beacon_loss`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct BeaconLossOutcome {
    /// The swept configurations: the homogeneous P, L and G platoons, then the three
    /// picked worst ones.
    pub picks: Vec<Pick>,
    /// Rows of `runs.csv`.
    pub runs: usize,
    /// Baseline runs (4 per (scenario, seed)).
    pub baselines: usize,
    /// `runs.csv`, `summary.csv`, `figure_beacon_loss.svg`.
    pub written: Vec<PathBuf>,
    /// The readable summary: per scenario, mean Δd(c) and collided seeds per channel.
    pub summary: String,
    /// Wall time of step 1 (the ideal-channel study) \[s\].
    pub study_s: f64,
    /// Wall time of step 2 (baselines and the loss sweep) \[s\].
    pub sweep_s: f64,
    /// Total wall time \[s\].
    pub total_s: f64,
    /// Worker threads of the rayon pool it ran on.
    pub threads: usize,
}

impl BeaconLossOutcome {
    /// What follows the progress lines in the example's output: a `wrote FILE` line per
    /// file, the readable summary and the timing line.
    pub fn report(&self) -> String {
        let mut out = String::new();
        for p in &self.written {
            let _ = writeln!(out, "wrote {}", p.display());
        }
        out.push_str(&self.summary);
        let _ = writeln!(
            out,
            "\nstudy {:.2} s, loss sweep {} runs + {} baselines in {:.2} s, total {:.2} s on {}",
            self.study_s,
            self.runs,
            self.baselines,
            self.sweep_s,
            self.total_s,
            crate::output::plural(self.threads, "thread")
        );
        out
    }
}

/// Runs the study into `out` on the current rayon pool: step 1 (the exhaustive
/// ideal-channel study, whose progress lines, one per scenario and pick, go to
/// `progress` as they happen), step 2 (the ideal-channel baselines per (scenario, seed),
/// then every (configuration, scenario, channel, seed) in parallel), then `runs.csv`,
/// `summary.csv` and `figure_beacon_loss.svg`, all formatted before the first is written
/// and each written atomically. Invalid parameters are rejected before anything runs.
pub fn run_beacon_loss(
    params: &BeaconLossParams,
    out: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<BeaconLossOutcome, ExperimentError> {
    params.validate()?;
    let started = Instant::now();
    let (n, seeds) = (params.n, params.seeds);
    let worst = worst_configurations(n, progress)?;
    let mut picks: Vec<Pick> = HOMOGENEOUS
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
    let keys: Vec<(ScenarioKind, u64)> = SCENARIOS
        .iter()
        .flat_map(|&k| (1..=seeds).map(move |s| (k, s)))
        .collect();
    let scorers: BTreeMap<(ScenarioKind, u64), Scorer> = keys
        .par_iter()
        .map(|&(kind, seed)| {
            let setup = PlatoonSetup {
                seed,
                ..PlatoonSetup::new(kind)
            };
            Ok(((kind, seed), Scorer::new(&setup, n, &HOMOGENEOUS)?))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let jobs: Vec<(usize, ScenarioKind, usize, u64)> = (0..picks.len())
        .flat_map(|p| {
            let channels = &channels;
            SCENARIOS.iter().flat_map(move |&k| {
                (0..channels.len()).flat_map(move |c| (1..=seeds).map(move |s| (p, k, c, s)))
            })
        })
        .collect();
    let rows: Vec<Row> = jobs
        .par_iter()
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
        .collect::<Result<_, ExperimentError>>()?;
    let sweep_done = started.elapsed().as_secs_f64();

    let runs = runs_csv(&rows, &picks, &channels)?;
    let cells = summarise(&rows);
    let summary = summary_csv(&cells, &picks, &channels)?;
    let svg = render_figure(&picks, &channels, &cells, seeds).map_err(|e| OutputError::Plot {
        path: out.join("figure_beacon_loss.svg"),
        message: e.to_string(),
    })?;
    let written = write_files(
        out,
        [
            ("runs.csv", runs),
            ("summary.csv", summary),
            ("figure_beacon_loss.svg", svg),
        ],
    )?;
    Ok(BeaconLossOutcome {
        summary: readable_summary(&cells, &picks, &channels, seeds),
        picks,
        runs: rows.len(),
        baselines: 4 * scorers.len(),
        written,
        study_s: study_done,
        sweep_s: sweep_done - study_done,
        total_s: started.elapsed().as_secs_f64(),
        threads: crate::par::current_num_threads(),
    })
}

/// `runs.csv`.
fn runs_csv(rows: &[Row], picks: &[Pick], channels: &[Channel]) -> Result<String, ExperimentError> {
    let header = [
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
    ];
    let mut records = vec![header.map(String::from).to_vec()];
    for r in rows {
        let ch = &channels[r.channel];
        records.push(vec![
            picks[r.pick].config.to_string(),
            picks[r.pick].why.clone(),
            r.scenario.to_string(),
            ch.name.to_string(),
            num("loss", ch.loss)?,
            r.seed.to_string(),
            metric("delta_d", r.delta_d)?,
            metric("delta_a", r.delta_a)?,
            r.collision_time_s.is_some().to_string(),
            match r.collision_time_s {
                Some(t) => num("collision_time_s", t)?,
                None => String::new(),
            },
            num("lost_share", r.lost_share)?,
            num("max_age_s", r.max_age_s)?,
            num("delta_rms", r.delta_rms)?,
        ]);
    }
    Ok(csv_text("runs.csv", &records)?)
}

/// `summary.csv`.
fn summary_csv(
    cells: &Cells,
    picks: &[Pick],
    channels: &[Channel],
) -> Result<String, ExperimentError> {
    let header = [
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
    ];
    let mut records = vec![header.map(String::from).to_vec()];
    for (p, pick) in picks.iter().enumerate() {
        for scenario in SCENARIOS {
            for (c, ch) in channels.iter().enumerate() {
                let cell = &cells[&(p, scenario, c)];
                records.push(vec![
                    pick.config.to_string(),
                    scenario.to_string(),
                    ch.name.to_string(),
                    num("loss", ch.loss)?,
                    cell.runs.to_string(),
                    num("collision_share", cell.collision_share())?,
                    metric("mean_delta_d", cell.delta_d)?,
                    metric("mean_delta_a", cell.delta_a)?,
                    num("mean_lost_share", cell.lost_share)?,
                    num("mean_max_age_s", cell.max_age_s)?,
                    num("mean_delta_rms", cell.delta_rms)?,
                ]);
            }
        }
    }
    Ok(csv_text("summary.csv", &records)?)
}

/// The readable summary: mean Δd(c) and collided seeds per channel, per scenario.
fn readable_summary(cells: &Cells, picks: &[Pick], channels: &[Channel], seeds: u64) -> String {
    let mut out = String::new();
    for kind in SCENARIOS {
        let _ = writeln!(
            out,
            "\n{kind}: mean Δd(c) [m] (collided seeds of {seeds}) per channel"
        );
        let mut header = format!("{:<10}", "config");
        for ch in channels {
            let label = if ch.name == "bernoulli" {
                format!("p={:.1}", ch.loss)
            } else {
                format!("GE {:.3}", ch.loss)
            };
            let _ = write!(header, " {label:>13}");
        }
        let _ = writeln!(out, "{header}  first loss with a collision");
        for (p, pick) in picks.iter().enumerate() {
            let mut line = format!("{:<10}", pick.config.to_string());
            let mut first = None;
            for (c, ch) in channels.iter().enumerate() {
                let Some(cell) = cells.get(&(p, kind, c)) else {
                    continue;
                };
                let _ = write!(
                    line,
                    " {:>13}",
                    if cell.delta_d.is_nan() {
                        format!("n/a ({})", cell.collided)
                    } else {
                        format!("{:.2} ({})", cell.delta_d, cell.collided)
                    }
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
            let _ = writeln!(out, "{line}");
        }
    }
    out
}

impl super::experiment::Experiment for BeaconLossParams {
    const KIND: &'static str = "beacon_loss";
    type Outcome = BeaconLossOutcome;

    fn validate(&self) -> Result<(), FieldError> {
        BeaconLossParams::validate(self)
    }

    fn describe(&self, name: &str) -> String {
        format!(
            "beacon_loss experiment `{name}`: N = {}, an ideal-channel study of 3^{} \
             configurations × {scenarios} scenarios, then {picks} configurations × \
             {scenarios} scenarios × {channels} channels × {} seeds = {} runs; writes \
             runs.csv, summary.csv, figure_beacon_loss.svg",
            self.n,
            self.n - 1,
            self.seeds,
            runs_per_seed() as u64 * self.seeds,
            scenarios = SCENARIO_COUNT,
            picks = PICKS,
            channels = channel_count(),
        )
    }

    fn set_seed(&mut self, _seed: u64) -> Result<(), String> {
        Err(format!(
            "a beacon_loss file runs seeds 1..=`seeds` ({}); set `seeds` in the file instead \
             of --seed",
            self.seeds
        ))
    }

    /// `log` receives each progress line with its newline.
    fn run(
        &self,
        out: &Path,
        log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<BeaconLossOutcome, ExperimentError> {
        run_beacon_loss(self, out, &mut |line| log(&format!("{line}\n")))
    }
}

impl super::experiment::Report for BeaconLossOutcome {
    fn report(&self) -> String {
        BeaconLossOutcome::report(self)
    }
}
