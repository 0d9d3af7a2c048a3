//! Linearised analysis of the study's example topologies and the homogeneous platoons
//! (issue 7): closed-loop eigenvalues, string-stability ratios |a_i/a_(i−1)| over
//! frequency with the worst one, and the predicted steady-state acceleration and gap
//! amplitudes of the sinusoidal scenario next to the perfect-communication simulation.
//! Writes one SVG per configuration of |a_i/a_0| against frequency, one curve per
//! vehicle, into `results/string_stability/`.
//!
//! `cargo run --release --example string_stability -- --help` lists the flags.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use mixplat::analysis::{
    frequency_grid, sinusoid_input, trace_amplitudes, Domain, LinearModel, ModelParams,
    StringStability,
};
use mixplat::report::write_atomic;
use mixplat::vehicles::Configuration;
use mixplat::{CommMode, PlatoonSetup, PlatoonSimulation, Scenario, ScenarioKind};
use plotters::prelude::*;

#[derive(Parser)]
#[command(about = "Eigenvalues, string stability and predicted vs simulated amplitudes")]
struct Cli {
    /// Output folder for the SVG figures.
    #[arg(long, default_value = "results/string_stability")]
    out: PathBuf,
    /// Configurations (default: the study's four topologies and the homogeneous N = 5).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    configs: Option<Vec<String>>,
    /// Speed amplitude of V0's sinusoid for the comparison [km/h] (small: no saturation).
    #[arg(long, default_value_t = 2.0)]
    amplitude_kmh: f64,
    /// Length of the simulated oscillation [s] (the last 3 periods are measured).
    #[arg(long, default_value_t = 120.0)]
    duration: f64,
    /// Frequency grid points between 0.01 and 30 rad/s.
    #[arg(long, default_value_t = 400)]
    points: usize,
}

const DEFAULT: [&str; 8] = [
    "-LLLL", "-PPPP", "-PLPP", "-PGGP", "-AAAA", "-GGGG", "-AAAAAAA", "-GGGGGGG",
];

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let texts: Vec<String> = cli
        .configs
        .clone()
        .unwrap_or_else(|| DEFAULT.iter().map(|s| s.to_string()).collect());
    let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    setup.comm.mode = CommMode::Perfect;
    setup.record_trace = true;
    if let Scenario::Sinusoidal(p) = &mut setup.scenario {
        p.amplitude_kmh = cli.amplitude_kmh;
        p.duration_s = cli.duration;
    }
    let params = ModelParams::from_setup(&setup);
    let (amp, omega) = sinusoid_input(&setup);
    let period = 2.0 * std::f64::consts::PI / omega;
    let grid = frequency_grid(0.01, 30.0, cli.points);
    println!(
        "perfect communication, V0 commands A·ω·cos ωt, A = {} km/h, ω = {:.4} rad/s; \
         amplitudes over the last 3 periods of {} s",
        cli.amplitude_kmh, omega, cli.duration
    );
    println!(
        "σ_d = ln(max|λ|)/dt of the exact discrete model, σ_c = max Re λ of the continuous one\n"
    );
    for text in &texts {
        let config: Configuration = text.parse()?;
        let discrete = LinearModel::new(&config, &params, Domain::Discrete)?;
        let continuous = LinearModel::new(&config, &params, Domain::Continuous)?;
        let ss = discrete.string_stability(&grid);
        let ss_c = continuous.string_stability(&grid);
        println!(
            "{config}: {} states, σ_d = {:.4} 1/s, σ_c = {:.4} 1/s, worst |a_i/a_(i−1)| = {:.4} \
             (V{} at ω = {:.3} rad/s; continuous {:.4} at {:.3}) → {}",
            discrete.states(),
            discrete.max_real_part(),
            continuous.max_real_part(),
            ss.worst_ratio,
            ss.worst_vehicle,
            ss.worst_omega,
            ss_c.worst_ratio,
            ss_c.worst_omega,
            if ss.is_string_stable(1e-9) {
                "string stable"
            } else {
                "NOT string stable"
            }
        );
        let predicted = discrete.sinusoid(amp, omega);
        let run = PlatoonSimulation::new(&setup, &config)?.run();
        let trace = run.trace.context("trace requested")?;
        let end = trace.time_s.last().copied().unwrap_or(0.0);
        let simulated = trace_amplitudes(&trace, end - 3.0 * period);
        let cont = continuous.sinusoid(amp, omega);
        println!("   veh | a pred   a sim    err %  a cont | gap pred gap sim  err %");
        for i in 0..config.len() {
            let ea = 100.0 * (predicted.accel[i] - simulated.accel[i]) / simulated.accel[i];
            let eg = if i == 0 {
                0.0
            } else {
                100.0 * (predicted.gap[i] - simulated.gap[i]) / simulated.gap[i]
            };
            println!(
                "   V{i:<2} | {:.5} {:.5} {:+.4} {:.5} | {:.5} {:.5} {:+.4}",
                predicted.accel[i],
                simulated.accel[i],
                ea,
                cont.accel[i],
                predicted.gap[i],
                simulated.gap[i],
                eg
            );
        }
        let path = cli.out.join(format!("gain_{config}.svg"));
        let svg = render(&config, &ss).map_err(|e| anyhow::anyhow!("{e}"))?;
        write_atomic(&path, svg.as_bytes())?;
        println!("   wrote {}", path.display());
    }
    Ok(())
}

/// |a_i/a_0| against ω (log-log), one curve per vehicle.
fn render(config: &Configuration, ss: &StringStability) -> Result<String, String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (lo, hi) = (ss.omega[0], *ss.omega.last().unwrap_or(&1.0));
        let ymax = ss
            .gains
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(1.0_f64, f64::max)
            * 1.5;
        let ymin = ss
            .gains
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold(1.0_f64, f64::min)
            .max(1e-6);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{config}: |a_i(jω)/a_0(jω)| (exact discrete model, perfect comm.)"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((lo..hi).log_scale(), (ymin..ymax).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("ω [rad/s]")
            .y_desc("|a_i / a_0|")
            .draw()
            .map_err(|x| e(&x))?;
        for (i, g) in ss.gains.iter().enumerate().skip(1) {
            let color = Palette99::pick(i - 1).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    ss.omega.iter().copied().zip(g.iter().copied()),
                    color.stroke_width(2),
                ))
                .map_err(|x| e(&x))?
                .label(format!("V{i} ({})", config.kind(i)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        let w = 2.0 * std::f64::consts::PI * 0.1;
        chart
            .draw_series(LineSeries::new(vec![(w, ymin), (w, ymax)], BLACK.mix(0.4)))
            .map_err(|x| e(&x))?
            .label("ω = 2π·0.1 (sinusoidal scenario)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}
