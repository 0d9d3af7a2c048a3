//! Distances of V3 and V4 in `-PLPP`, sinusoidal scenario (period 10 s), with and without
//! the egoLeader election (docs/model.md, *Configurations, egoLeader and topology*, *Single-platoon scenarios*): the `ego_leader` example and
//! `kind = "ego_leader"` files.
//!
//! With the election, the PATH cars V3 and V4 take the PLOEG car V2 (the nearest vehicle
//! ahead with another controller) as their leader; without it every PATH car follows V0.
//! [`run_ego_leader`] writes `gaps.csv` (`time_s,gap_v3_election,gap_v4_election,
//! gap_v3_no_election,gap_v4_no_election`: gap V2←V3 and V3←V4 in metres over the whole
//! run) and `gaps.svg` (two panels), and measures the peak-to-peak oscillation of each gap
//! over the metric window [t0, t0 + 60 s]; [`EgoLeaderOutcome::check`] checks that the
//! election reduces V3's oscillation.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use sim_core::FieldError;
use vehicles::{Configuration, ControllerKind};

use super::experiment::ExperimentError;
use crate::output::figure::tick_label;
use crate::output::{write_files, OutputError};
use crate::platoon::scenario::MAX_VEHICLES;
use crate::{PlatoonSetup, PlatoonSimulation, Scenario, ScenarioKind, Trace};

/// The `ego_leader` experiment's parameters (the example's flags but `--out`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoLeaderParams {
    /// Master seed (beacon phases). Default 1.
    pub seed: u64,
    /// The configuration, V0 first: independent head, at least 5 and at most
    /// [`MAX_VEHICLES`] vehicles (V3 and V4 are reported). Default `-PLPP`.
    pub config: String,
}

impl Default for EgoLeaderParams {
    fn default() -> Self {
        Self {
            seed: 1,
            config: "-PLPP".into(),
        }
    }
}

impl EgoLeaderParams {
    /// Checks the fields; returns the parsed configuration.
    pub fn validate(&self) -> Result<Configuration, FieldError> {
        let invalid =
            |expected: String| FieldError::new("config", format!("\"{}\"", self.config), expected);
        let config: Configuration = self
            .config
            .trim()
            .parse()
            .map_err(|e: vehicles::ConfigError| invalid(format!("a configuration ({e})")))?;
        if config.kind(0) != ControllerKind::Independent {
            return Err(invalid("an independent head V0 (`-`) first".into()));
        }
        if !(5..=MAX_VEHICLES).contains(&config.len()) {
            return Err(invalid(format!(
                "5..={MAX_VEHICLES} vehicles (V3 and V4 are reported), not {}",
                config.len()
            )));
        }
        Ok(config)
    }
}

/// What [`run_ego_leader`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct EgoLeaderOutcome {
    /// The configuration run.
    pub config: Configuration,
    /// The metric window \[t0, t0 + duration\] \[s\].
    pub window: (f64, f64),
    /// Peak-to-peak oscillation \[m\] of V3's gap (to V2) and V4's gap (to V3) with the
    /// election.
    pub with_election: (f64, f64),
    /// The same without the election.
    pub without_election: (f64, f64),
    /// The printed report: the peak-to-peak table and a `wrote FILE` line per file.
    pub report: String,
    /// `gaps.csv` and `gaps.svg`.
    pub written: Vec<PathBuf>,
}

impl EgoLeaderOutcome {
    /// The experiment's check: with the election, V3's gap oscillates less than without
    /// it ([`ExperimentError::Check`] otherwise).
    pub fn check(&self) -> Result<(), ExperimentError> {
        let (v3_with, v3_without) = (self.with_election.0, self.without_election.0);
        if v3_with < v3_without {
            Ok(())
        } else {
            Err(ExperimentError::Check(format!(
                "with the election V3's gap oscillates {v3_with:.4} m peak to peak, \
                 not less than without it ({v3_without:.4} m)"
            )))
        }
    }
}

/// Gap series of one run.
struct Gaps {
    time_s: Vec<f64>,
    v3: Vec<f64>,
    v4: Vec<f64>,
}

fn run(setup: &PlatoonSetup, config: &Configuration) -> Result<Gaps, ExperimentError> {
    let outcome = PlatoonSimulation::new(setup, config)?.run();
    if outcome.summary.collision.is_some() {
        return Err(ExperimentError::Result(format!(
            "{config} collided (election = {}): {:?}",
            setup.election, outcome.summary.collision
        )));
    }
    let Trace { time_s, gaps, .. } = outcome
        .trace
        .ok_or_else(|| ExperimentError::Result("no trace recorded".into()))?;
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

fn figure(config: &str, with: &Gaps, without: &Gaps) -> Result<String, Box<dyn std::error::Error>> {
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
            // headroom above the curves for the legend, which would hide them elsewhere
            let legend_room = (hi - lo) * 0.35;
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{config}, sinusoidal scenario: distance of {who}"),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad + legend_room))?;
            chart
                .configure_mesh()
                .light_line_style(WHITE.mix(0.0))
                .x_label_formatter(&tick_label)
                .y_label_formatter(&tick_label)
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
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// Runs the experiment into `out`: the configuration with and without the election
/// (default sinusoidal set-up, trace recorded), then `gaps.csv` and `gaps.svg` (both
/// formatted before either is written, each written atomically). Nothing is written if
/// the parameters are invalid, a run collides or a gap is not finite. The outcome's
/// [`check`](EgoLeaderOutcome::check) is left to the caller (the files are written
/// either way).
pub fn run_ego_leader(
    params: &EgoLeaderParams,
    out: &Path,
) -> Result<EgoLeaderOutcome, ExperimentError> {
    let config = params.validate()?;
    let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    setup.seed = params.seed;
    setup.record_trace = true;
    let Scenario::Sinusoidal(sinusoid) = setup.scenario else {
        return Err(ExperimentError::Result("not a sinusoidal set-up".into()));
    };
    let window = (setup.start_s, setup.start_s + sinusoid.duration_s);
    let with = run(&setup, &config)?;
    setup.election = false;
    let without = run(&setup, &config)?;
    if with.time_s != without.time_s {
        return Err(ExperimentError::Result(
            "the two runs sampled different instants".into(),
        ));
    }

    let mut csv = String::from(
        "time_s,gap_v3_election,gap_v4_election,gap_v3_no_election,gap_v4_no_election\n",
    );
    for k in 0..with.time_s.len() {
        let row = [with.v3[k], with.v4[k], without.v3[k], without.v4[k]];
        if !row.iter().all(|v| v.is_finite()) {
            return Err(ExperimentError::Result(format!(
                "non-finite gap at t = {}",
                with.time_s[k]
            )));
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            with.time_s[k], row[0], row[1], row[2], row[3]
        );
    }
    let svg = figure(&config.to_string(), &with, &without).map_err(|e| OutputError::Plot {
        path: out.join("gaps.svg"),
        message: e.to_string(),
    })?;
    let written = write_files(out, [("gaps.csv", csv), ("gaps.svg", svg)])?;

    let p2p = |g: &Gaps, v: &[f64]| peak_to_peak(&g.time_s, v, window);
    let with_election = (p2p(&with, &with.v3), p2p(&with, &with.v4));
    let without_election = (p2p(&without, &without.v3), p2p(&without, &without.v4));
    let ((v3_with, v4_with), (v3_without, v4_without)) = (with_election, without_election);
    let mut report = String::new();
    let _ = writeln!(
        report,
        "{config}, sinusoidal ({} Hz, ±{} km/h), peak-to-peak gap oscillation over [{}, {}] s:",
        sinusoid.frequency_hz, sinusoid.amplitude_kmh, window.0, window.1
    );
    let _ = writeln!(report, "                 with election   without election");
    let _ = writeln!(
        report,
        "  V3 (V2←V3)   {v3_with:>12.4} m   {v3_without:>12.4} m"
    );
    let _ = writeln!(
        report,
        "  V4 (V3←V4)   {v4_with:>12.4} m   {v4_without:>12.4} m"
    );
    for p in &written {
        let _ = writeln!(report, "wrote {}", p.display());
    }
    Ok(EgoLeaderOutcome {
        config,
        window,
        with_election,
        without_election,
        report,
        written,
    })
}

impl super::experiment::Experiment for EgoLeaderParams {
    const KIND: &'static str = "ego_leader";
    type Outcome = EgoLeaderOutcome;

    fn validate(&self) -> Result<(), FieldError> {
        EgoLeaderParams::validate(self).map(drop)
    }

    fn describe(&self, name: &str) -> String {
        format!(
            "ego_leader experiment `{name}`: {}, sinusoidal, seed {}, with and without the \
             egoLeader election; writes gaps.csv, gaps.svg",
            self.config, self.seed
        )
    }

    fn set_seed(&mut self, seed: u64) -> Result<(), String> {
        self.seed = seed;
        Ok(())
    }

    fn run(
        &self,
        out: &Path,
        _log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<EgoLeaderOutcome, ExperimentError> {
        run_ego_leader(self, out)
    }
}

impl super::experiment::Report for EgoLeaderOutcome {
    fn report(&self) -> String {
        self.report.clone()
    }

    fn check(&self) -> Result<(), ExperimentError> {
        EgoLeaderOutcome::check(self)
    }
}
