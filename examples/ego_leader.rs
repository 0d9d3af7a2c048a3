//! Distances of V3 and V4 in `-PLPP`, sinusoidal scenario (period 10 s), with and without
//! the egoLeader election (SPEC §4, §5).
//!
//! With the election, the PATH cars V3 and V4 take the PLOEG car V2 (the nearest vehicle
//! ahead with another controller) as their leader; without it every PATH car follows V0.
//! Writes `gaps.csv` (`time_s,gap_v3_election,gap_v4_election,gap_v3_no_election,
//! gap_v4_no_election`: gap V2←V3 and V3←V4 in metres over the whole run) and
//! `gaps.svg` (two panels) into `--out` (default `results/ego_leader/`), prints the
//! peak-to-peak oscillation of each gap over the metric window [t0, t0 + 60 s] and
//! checks that the election reduces V3's oscillation.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Parser;
use mixplat::report::write_atomic;
use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind, Trace};
use plotters::prelude::*;
use vehicles::Configuration;

#[derive(Parser)]
#[command(about = "-PLPP, sinusoidal: gaps of V3 and V4 with and without egoLeader election")]
struct Cli {
    /// Output folder.
    #[arg(long, default_value = "results/ego_leader")]
    out: PathBuf,
    /// Master seed (beacon phases).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The configuration (at least 5 vehicles: V3 and V4 are reported).
    #[arg(long, default_value = "-PLPP", allow_hyphen_values = true)]
    config: String,
}

/// Gap series of one run.
struct Gaps {
    time_s: Vec<f64>,
    v3: Vec<f64>,
    v4: Vec<f64>,
}

fn run(setup: &PlatoonSetup, config: &Configuration) -> anyhow::Result<Gaps> {
    let outcome = PlatoonSimulation::new(setup, config)?.run();
    anyhow::ensure!(
        outcome.summary.collision.is_none(),
        "{config} collided (election = {}): {:?}",
        setup.election,
        outcome.summary.collision
    );
    let Trace { time_s, gaps, .. } = outcome
        .trace
        .ok_or_else(|| anyhow::anyhow!("no trace recorded"))?;
    Ok(Gaps {
        v3: gaps.iter().map(|g| g[3]).collect(),
        v4: gaps.iter().map(|g| g[4]).collect(),
        time_s,
    })
}

/// Peak-to-peak amplitude (max − min) of `values` where `t` is in the window.
fn peak_to_peak(time_s: &[f64], values: &[f64], window: (f64, f64)) -> f64 {
    let (lo, hi) = time_s
        .iter()
        .zip(values)
        .filter(|(t, _)| **t >= window.0 - 1e-9 && **t <= window.1 + 1e-9)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, &v)| {
            (lo.min(v), hi.max(v))
        });
    hi - lo
}

fn figure(config: &str, with: &Gaps, without: &Gaps) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 800)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((2, 1));
        let series = [
            ("V3 (gap to V2)", &with.v3, &without.v3),
            ("V4 (gap to V3)", &with.v4, &without.v4),
        ];
        let t_end = with.time_s.last().copied().unwrap_or(1.0);
        for (panel, (who, a, b)) in panels.iter().zip(series) {
            let (lo, hi) = a
                .iter()
                .chain(b.iter())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let pad = ((hi - lo) * 0.08).max(0.05);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{config}, sinusoidal scenario: distance of {who}"),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
            chart
                .configure_mesh()
                .light_line_style(WHITE.mix(0.0))
                .x_desc("time [s]")
                .y_desc("gap [m]")
                .label_style(("sans-serif", 15))
                .draw()?;
            for (label, values, color) in [
                ("with egoLeader election", a, BLUE),
                ("without election (leader V0)", b, RED),
            ] {
                chart
                    .draw_series(LineSeries::new(
                        with.time_s.iter().copied().zip(values.iter().copied()),
                        color.stroke_width(2),
                    ))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let config: Configuration = cli.config.parse()?;
    anyhow::ensure!(
        config.len() >= 5,
        "{config}: need at least 5 vehicles (V3, V4)"
    );
    let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    setup.seed = cli.seed;
    setup.record_trace = true;
    let mixplat::Scenario::Sinusoidal(params) = setup.scenario else {
        anyhow::bail!("not a sinusoidal set-up");
    };
    let window = (setup.start_s, setup.start_s + params.duration_s);
    let with = run(&setup, &config)?;
    setup.election = false;
    let without = run(&setup, &config)?;
    anyhow::ensure!(
        with.time_s == without.time_s,
        "the two runs sampled different instants"
    );

    let mut csv = String::from(
        "time_s,gap_v3_election,gap_v4_election,gap_v3_no_election,gap_v4_no_election\n",
    );
    for k in 0..with.time_s.len() {
        let row = [with.v3[k], with.v4[k], without.v3[k], without.v4[k]];
        anyhow::ensure!(
            row.iter().all(|v| v.is_finite()),
            "non-finite gap at t = {}",
            with.time_s[k]
        );
        writeln!(
            csv,
            "{},{},{},{},{}",
            with.time_s[k], row[0], row[1], row[2], row[3]
        )?;
    }
    let csv_path = cli.out.join("gaps.csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    let svg_path = cli.out.join("gaps.svg");
    write_atomic(
        &svg_path,
        figure(&config.to_string(), &with, &without)?.as_bytes(),
    )?;

    let p2p = |g: &Gaps, v: &[f64]| peak_to_peak(&g.time_s, v, window);
    let (v3_with, v4_with) = (p2p(&with, &with.v3), p2p(&with, &with.v4));
    let (v3_without, v4_without) = (p2p(&without, &without.v3), p2p(&without, &without.v4));
    println!(
        "{config}, sinusoidal ({} Hz, ±{} km/h), peak-to-peak gap oscillation over [{}, {}] s:",
        params.frequency_hz, params.amplitude_kmh, window.0, window.1
    );
    println!("                 with election   without election");
    println!("  V3 (V2←V3)   {v3_with:>12.4} m   {v3_without:>12.4} m");
    println!("  V4 (V3←V4)   {v4_with:>12.4} m   {v4_without:>12.4} m");
    println!("wrote {}", csv_path.display());
    println!("wrote {}", svg_path.display());
    anyhow::ensure!(
        v3_with < v3_without,
        "with the election V3's gap oscillates {v3_with:.4} m peak to peak, \
         not less than without it ({v3_without:.4} m)"
    );
    Ok(())
}
