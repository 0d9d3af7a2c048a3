//! The string-stability report of a list of configurations: closed-loop
//! eigenvalues, string-stability ratios |a_i/a_(i−1)| over frequency with the worst one,
//! and the predicted steady-state acceleration and gap amplitudes of the sinusoidal
//! scenario next to the perfect-communication simulation. Writes one SVG per
//! configuration of |a_i/a_0| against frequency (`gain_<config>.svg`), one curve per
//! vehicle.
//!
//! The `string_stability` example is a thin wrapper around [`run_logged`] (through the
//! [`Experiment`](crate::experiments::Experiment) impl of [`StringStabilityParams`]).
//!
//! ```
//! use mixplat::experiments::stability_report::{run, StringStabilityParams};
//! let params = StringStabilityParams {
//!     configs: vec!["-AA".into()],
//!     duration_s: 40.0,
//!     points: 20,
//!     ..StringStabilityParams::default()
//! };
//! let out = std::env::temp_dir().join(format!("mixplat-ss-doc-{}", std::process::id()));
//! let outcome = run(&params, &out)?;
//! assert!(outcome.configs[0].string_stability.is_string_stable(1e-9));
//! assert!(out.join("gain_-AA.svg").is_file());
//! # std::fs::remove_dir_all(&out)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use sim_core::FieldError;
use vehicles::{ConfigError, Configuration, ControllerKind};

use super::experiment::ExperimentError;
use crate::analysis::{
    frequency_grid, sinusoid_input, trace_amplitudes, Domain, LinearModel, ModelParams,
    SinusoidPrediction, StringStability,
};
use crate::output::figure::tick_label;
use crate::output::{write_atomic, OutputError};
use crate::platoon::scenario::MAX_VEHICLES;
use crate::platoon::scenario::{CommMode, PlatoonSetup, Scenario, ScenarioKind};
use crate::PlatoonSimulation;

/// The configurations of the report when none are given: the study's four example
/// topologies and the homogeneous ACC and GSBL platoons of N = 5 and N = 8.
pub const DEFAULT_CONFIGS: [&str; 8] = [
    "-LLLL", "-PPPP", "-PLPP", "-PGGP", "-AAAA", "-GGGG", "-AAAAAAA", "-GGGGGGG",
];

/// Lowest frequency of the grid \[rad/s\].
pub const OMEGA_MIN: f64 = 0.01;
/// Highest frequency of the grid \[rad/s\].
pub const OMEGA_MAX: f64 = 30.0;
/// Tolerance of the "string stable" verdict on the worst ratio (rounding of the model).
pub const STABLE_TOLERANCE: f64 = 1e-9;
/// Periods of the oscillation measured at the end of each simulation.
pub const MEASURED_PERIODS: f64 = 3.0;
/// Largest [`StringStabilityParams::points`] (each configuration keeps a ratio per
/// vehicle and grid point).
pub const MAX_POINTS: usize = 100_000;

/// Parameters of the string-stability report. Plain data; check with [`Self::validate`]
/// ([`run`] does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StringStabilityParams {
    /// Configurations, as strings such as `-PLPP`: distinct (each writes
    /// `gain_<config>.svg`), each an independent head V0 (`-`) and at least one follower
    /// (up to [`MAX_VEHICLES`] vehicles). Default
    /// [`DEFAULT_CONFIGS`].
    pub configs: Vec<String>,
    /// Speed amplitude of V0's sinusoid for the comparison \[km/h\] (small: no
    /// saturation). Default 2.
    pub amplitude_kmh: f64,
    /// Length of the simulated oscillation \[s\] (the last [`MEASURED_PERIODS`] periods
    /// are measured, so at least that long: 30 s for the scenario's 0.1 Hz). Default
    /// 120.
    pub duration_s: f64,
    /// Frequency grid points between [`OMEGA_MIN`] and [`OMEGA_MAX`] (log-spaced;
    /// 2..=[`MAX_POINTS`]). Default 400.
    pub points: usize,
}

impl Default for StringStabilityParams {
    fn default() -> Self {
        Self {
            configs: DEFAULT_CONFIGS.iter().map(|s| s.to_string()).collect(),
            amplitude_kmh: 2.0,
            duration_s: 120.0,
            points: 400,
        }
    }
}

impl StringStabilityParams {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.parsed_configs().map(|_| ())
    }

    /// Validates and parses the configurations.
    fn parsed_configs(&self) -> Result<Vec<Configuration>, FieldError> {
        if !(self.amplitude_kmh.is_finite() && self.amplitude_kmh > 0.0) {
            return Err(FieldError::new(
                "amplitude_kmh",
                self.amplitude_kmh,
                "a finite speed > 0 km/h",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(FieldError::new(
                "duration_s",
                self.duration_s,
                "a finite duration > 0 s",
            ));
        }
        let (_, omega) = sinusoid_input(&self.setup());
        let window = MEASURED_PERIODS * 2.0 * std::f64::consts::PI / omega;
        if self.duration_s < window {
            return Err(FieldError::new(
                "duration_s",
                self.duration_s,
                format!("at least the measured window of {MEASURED_PERIODS} periods ({window} s)"),
            ));
        }
        if self.points < 2 {
            return Err(FieldError::new(
                "points",
                self.points,
                "at least 2 grid points",
            ));
        }
        if self.points > MAX_POINTS {
            return Err(FieldError::new(
                "points",
                self.points,
                format!("2..={MAX_POINTS} grid points"),
            ));
        }
        if self.configs.is_empty() {
            return Err(FieldError::new(
                "configs",
                "[]",
                "at least one configuration",
            ));
        }
        let mut parsed: Vec<Configuration> = Vec::with_capacity(self.configs.len());
        for text in &self.configs {
            let invalid = |expected: String| FieldError::new("configs", text, expected);
            let config: Configuration = text
                .parse()
                .map_err(|e: ConfigError| invalid(format!("a configuration ({e})")))?;
            if config.kind(0) != ControllerKind::Independent {
                return Err(invalid("an independent head V0 (`-`) first".into()));
            }
            if !(2..=MAX_VEHICLES).contains(&config.len()) {
                return Err(invalid(format!(
                    "2..={MAX_VEHICLES} vehicles (V0 and at least one follower), not {}",
                    config.len()
                )));
            }
            if parsed.contains(&config) {
                return Err(invalid(
                    "distinct configurations (each writes gain_<config>.svg)".into(),
                ));
            }
            parsed.push(config);
        }
        Ok(parsed)
    }

    /// The simulation set-up of the comparison: the sinusoidal scenario with these
    /// amplitude and duration, perfect communication, trace recorded.
    pub fn setup(&self) -> PlatoonSetup {
        let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
        setup.comm.mode = CommMode::Perfect;
        setup.record_trace = true;
        if let Scenario::Sinusoidal(p) = &mut setup.scenario {
            p.amplitude_kmh = self.amplitude_kmh;
            p.duration_s = self.duration_s;
        }
        setup
    }
}

/// The analysis of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigReport {
    /// The configuration.
    pub config: Configuration,
    /// States of the discrete model.
    pub states: usize,
    /// σ_d = ln(max|λ|)/dt of the exact discrete model \[1/s\].
    pub sigma_discrete: f64,
    /// σ_c = max Re λ of the continuous model \[1/s\].
    pub sigma_continuous: f64,
    /// String-stability ratios of the discrete model.
    pub string_stability: StringStability,
    /// Worst ratio of the continuous model.
    pub continuous_worst_ratio: f64,
    /// Where it is \[rad/s\].
    pub continuous_worst_omega: f64,
    /// Predicted steady-state amplitudes (discrete model).
    pub predicted: SinusoidPrediction,
    /// Amplitudes measured over the last 3 periods of the simulation.
    pub simulated: SinusoidPrediction,
    /// Predicted amplitudes of the continuous model.
    pub continuous: SinusoidPrediction,
    /// The SVG written.
    pub figure: PathBuf,
}

/// What [`run`] computed and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct StringStabilityOutcome {
    /// One report per configuration, in the order given.
    pub configs: Vec<ConfigReport>,
    /// The printed report (what the `string_stability` example prints).
    pub text: String,
}

/// Runs the report into `out_dir` (created if missing); see the [module docs](self).
pub fn run(
    params: &StringStabilityParams,
    out_dir: &Path,
) -> Result<StringStabilityOutcome, ExperimentError> {
    run_logged(params, out_dir, &mut |_| {})
}

/// [`run`], handing every piece of the report text to `log` as soon as it is known
/// (the pieces concatenate to [`StringStabilityOutcome::text`]).
pub fn run_logged(
    params: &StringStabilityParams,
    out_dir: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<StringStabilityOutcome, ExperimentError> {
    let configs = params.parsed_configs()?;
    let mut text = String::new();
    let mut emit = |piece: String| {
        log(&piece);
        text.push_str(&piece);
    };
    let setup = params.setup();
    let model_params = ModelParams::from_setup(&setup);
    let (amp, omega) = sinusoid_input(&setup);
    let period = 2.0 * std::f64::consts::PI / omega;
    let grid = frequency_grid(OMEGA_MIN, OMEGA_MAX, params.points);
    emit(format!(
        "perfect communication, V0 commands A·ω·cos ωt, A = {} km/h, ω = {:.4} rad/s; \
         amplitudes over the last 3 periods of {} s\n",
        params.amplitude_kmh, omega, params.duration_s
    ));
    emit(
        "σ_d = ln(max|λ|)/dt of the exact discrete model, σ_c = max Re λ of the continuous one\n\n"
            .to_string(),
    );
    let mut reports = Vec::with_capacity(configs.len());
    for config in configs {
        let discrete = LinearModel::new(&config, &model_params, Domain::Discrete)?;
        let continuous = LinearModel::new(&config, &model_params, Domain::Continuous)?;
        let ss = discrete.string_stability(&grid);
        let ss_c = continuous.string_stability(&grid);
        emit(format!(
            "{config}: {} states, σ_d = {:.4} 1/s, σ_c = {:.4} 1/s, worst |a_i/a_(i−1)| = {:.4} \
             (V{} at ω = {:.3} rad/s; continuous {:.4} at {:.3}) → {}\n",
            discrete.states(),
            discrete.max_real_part(),
            continuous.max_real_part(),
            ss.worst_ratio,
            ss.worst_vehicle,
            ss.worst_omega,
            ss_c.worst_ratio,
            ss_c.worst_omega,
            if ss.is_string_stable(STABLE_TOLERANCE) {
                "string stable"
            } else {
                "NOT string stable"
            }
        ));
        let predicted = discrete.sinusoid(amp, omega);
        let run = PlatoonSimulation::new(&setup, &config)?.run();
        let trace = run
            .trace
            .ok_or_else(|| ExperimentError::NoTrace(config.to_string()))?;
        let end = trace.time_s.last().copied().unwrap_or(0.0);
        let simulated = trace_amplitudes(&trace, end - MEASURED_PERIODS * period);
        let cont = continuous.sinusoid(amp, omega);
        let mut table =
            String::from("   veh | a pred   a sim    err %  a cont | gap pred gap sim  err %\n");
        for i in 0..config.len() {
            let ea = 100.0 * (predicted.accel[i] - simulated.accel[i]) / simulated.accel[i];
            let eg = if i == 0 {
                0.0
            } else {
                100.0 * (predicted.gap[i] - simulated.gap[i]) / simulated.gap[i]
            };
            // writing to a String cannot fail
            let _ = writeln!(
                table,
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
        emit(table);
        let path = out_dir.join(format!("gain_{config}.svg"));
        let svg = render(&config, &ss).map_err(|message| OutputError::Plot {
            path: path.clone(),
            message,
        })?;
        write_atomic(&path, svg.as_bytes())?;
        emit(format!("   wrote {}\n", path.display()));
        reports.push(ConfigReport {
            states: discrete.states(),
            sigma_discrete: discrete.max_real_part(),
            sigma_continuous: continuous.max_real_part(),
            continuous_worst_ratio: ss_c.worst_ratio,
            continuous_worst_omega: ss_c.worst_omega,
            string_stability: ss,
            predicted,
            simulated,
            continuous: cont,
            figure: path,
            config,
        });
    }
    Ok(StringStabilityOutcome {
        configs: reports,
        text,
    })
}

/// |a_i/a_0| against ω (log-log), one curve per vehicle.
fn render(config: &Configuration, ss: &StringStability) -> Result<String, String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let (lo, hi) = (
            ss.omega.first().copied().unwrap_or(OMEGA_MIN),
            *ss.omega.last().unwrap_or(&1.0),
        );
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
        // the lower bound a whole decade under the smallest gain, so that no curve runs
        // along the axis
        let ymin = 10f64.powf((ymin * 0.9).log10().floor());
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
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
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
        // lower left: below the curves, which all start at a gain of 1 at low frequency
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

impl super::experiment::Experiment for StringStabilityParams {
    const KIND: &'static str = "string_stability";
    type Outcome = StringStabilityOutcome;

    fn validate(&self) -> Result<(), FieldError> {
        StringStabilityParams::validate(self)
    }

    fn describe(&self, name: &str) -> String {
        format!(
            "string_stability report `{name}`: {} configurations, {} frequencies in \
             [{OMEGA_MIN}, {OMEGA_MAX}] rad/s, a {} km/h sinusoid simulated for {} s; writes \
             one SVG per configuration",
            self.configs.len(),
            self.points,
            self.amplitude_kmh,
            self.duration_s
        )
    }

    fn set_seed(&mut self, _seed: u64) -> Result<(), String> {
        Err("a string_stability report has no seed (perfect communication)".into())
    }

    /// [`run_logged`]: the whole report goes to `log`.
    fn run(
        &self,
        out: &Path,
        log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<StringStabilityOutcome, ExperimentError> {
        run_logged(self, out, log)
    }
}

/// Empty: the whole report went to the run's log.
impl super::experiment::Report for StringStabilityOutcome {
    fn report(&self) -> String {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        StringStabilityParams::default().validate().unwrap();
    }
}
