//! `vehicles.csv`: one row per (configuration, follower i ≥ 1).
//!
//! Header exactly
//! `scenario,n,config,vehicle,controller,delta_a,delta_a_peak,delta_d,max_abs_acc,min_gap,beacons_lost,max_age_s,delta_rms,delta_max`:
//! the configuration's key, then [`VehicleMetrics`] (its communication columns from
//! [`crate::metrics::CommSummary`]: beacons addressed to V_i that were lost, the largest
//! age of the beacon data it used \[s\], and the RMS and max |·| of GSBL's δ_i [m/s²], 0
//! for non-GSBL vehicles). `n` is derived from `config`; `controller` is the letter (`P`,
//! `L`, `G`, `A`).

use vehicles::{Configuration, ControllerKind};

use crate::metrics::{CommSummary, ConfigMetrics, VehicleMetrics};
use crate::output::csv::configs::parse_scenario;
use crate::output::csv::{
    metric_column, num_column, parse_cell, text_column, Cell, Column, Schema,
};
use crate::output::OutputError;
use crate::platoon::scenario::ScenarioKind;

/// The file's name.
pub const FILE: &str = "vehicles.csv";

/// One `vehicles.csv` row: a follower's metrics with its configuration's key.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleRow {
    /// Scenario of the configuration.
    pub scenario: ScenarioKind,
    /// The configuration.
    pub config: Configuration,
    /// The follower's metrics.
    pub metrics: VehicleMetrics,
}

impl VehicleRow {
    /// A row of zeros for follower `vehicle` of `config` (the kind `config` gives it): a
    /// blank to read a row into.
    pub fn blank(scenario: ScenarioKind, config: Configuration, vehicle: usize) -> Self {
        let controller = config
            .kinds()
            .get(vehicle)
            .copied()
            .unwrap_or(ControllerKind::Independent);
        Self {
            scenario,
            config,
            metrics: VehicleMetrics {
                vehicle,
                controller,
                delta_a: 0.0,
                delta_a_peak: 0.0,
                delta_d: 0.0,
                max_abs_acc: 0.0,
                min_gap: 0.0,
                comm: CommSummary::default(),
            },
        }
    }

    /// The rows of every follower of `rows`, in order.
    pub fn of(rows: &[ConfigMetrics]) -> Vec<VehicleRow> {
        rows.iter()
            .flat_map(|m| {
                m.vehicles.iter().map(|v| VehicleRow {
                    scenario: m.scenario,
                    config: m.config.clone(),
                    metrics: v.clone(),
                })
            })
            .collect()
    }
}

/// The columns of `vehicles.csv`, in order.
pub const COLUMNS: &[Column<VehicleRow>] = &[
    Column::new(
        "scenario",
        |r| Cell::Text(r.scenario.to_string()),
        |r, s| {
            r.scenario = parse_scenario(s)?;
            Ok(())
        },
    ),
    Column::derived("n", |r| Cell::Text(r.config.len().to_string())),
    text_column!("config", config),
    text_column!("vehicle", metrics.vehicle),
    Column::new(
        "controller",
        |r| Cell::Text(r.metrics.controller.letter().to_string()),
        |r, s| {
            let letter: char = parse_cell(s)?;
            r.metrics.controller =
                ControllerKind::from_letter(letter).ok_or_else(|| format!("bad value `{s}`"))?;
            Ok(())
        },
    ),
    metric_column!("delta_a", metrics.delta_a),
    metric_column!("delta_a_peak", metrics.delta_a_peak),
    metric_column!("delta_d", metrics.delta_d),
    metric_column!("max_abs_acc", metrics.max_abs_acc),
    metric_column!("min_gap", metrics.min_gap),
    text_column!("beacons_lost", metrics.comm.beacons_lost),
    num_column!("max_age_s", metrics.comm.max_age_s),
    num_column!("delta_rms", metrics.comm.delta_rms),
    num_column!("delta_max", metrics.comm.delta_max),
];

/// The schema of `vehicles.csv` (rows named by their configuration in errors).
pub const SCHEMA: Schema<VehicleRow> = Schema::new(FILE, COLUMNS, |r| r.config.to_string());

/// `vehicles.csv` content, header first, one row per (configuration, follower i ≥ 1);
/// see the [module](self) for the columns. A NaN or infinite value is an error naming the
/// column; [`SCHEMA`] reads the rows back exactly (numbers are written shortest
/// round-trip).
pub fn vehicles_csv(rows: &[ConfigMetrics]) -> Result<String, OutputError> {
    SCHEMA.write(&VehicleRow::of(rows), true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::study;

    #[test]
    fn vehicles_csv_has_one_row_per_follower() {
        let text = vehicles_csv(&study().configs).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "scenario,n,config,vehicle,controller,delta_a,delta_a_peak,delta_d,max_abs_acc,min_gap,beacons_lost,max_age_s,delta_rms,delta_max"
        );
        // N - 1 = 2 rows for each of the 3 configurations
        assert_eq!(lines.len(), 1 + 3 * 2);
        assert_eq!(lines[1], "braking,3,-PL,1,P,0.5,-0.5,-1,2.5,11,3,0.09,0,0");
        assert_eq!(lines[2], "braking,3,-PL,2,L,1,-1,-3,2.5,12,6,0.09,0,0");
        assert_eq!(lines[3], "braking,3,-LP,1,L,-0.25,0.25,2,2.5,11,3,0.09,0,0");
        // the collided -GG: no metric but the gaps, V2's below 0 (it hit V1)
        assert_eq!(lines[5], "braking,3,-GG,1,G,,,,,11,3,0.09,0.125,1.5");
        assert_eq!(lines[6], "braking,3,-GG,2,G,,,,,-0.25,6,0.09,0.125,1.5");
    }

    #[test]
    fn vehicles_rows_read_back_exactly() {
        let rows = study().configs;
        let text = vehicles_csv(&rows).unwrap();
        let expected = VehicleRow::of(&rows);
        let mut reader = SCHEMA.reader(FILE, &text).unwrap();
        let mut parsed = Vec::new();
        for e in &expected {
            // a blank of another configuration: every cell is read into it
            let mut row = VehicleRow::blank(ScenarioKind::Sinusoidal, "-AAA".parse().unwrap(), 3);
            assert!(reader.read_into(&mut row).unwrap());
            assert_eq!(row.metrics.vehicle, e.metrics.vehicle);
            parsed.push(row);
        }
        assert!(reader.at_end().unwrap());
        // the clean rows read back equal; the collided -GG's undefined metrics read NaN
        assert_eq!(parsed[..4], expected[..4]);
        for row in &parsed[4..] {
            let m = &row.metrics;
            assert!(m.delta_a.is_nan() && m.delta_d.is_nan() && m.max_abs_acc.is_nan());
            assert!(m.min_gap.is_finite());
        }
        assert_eq!(SCHEMA.write(&parsed, true).unwrap(), text);
        // bad numbers and letters are errors naming the column
        let mut fields: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        fields[12] = "x";
        let bad = format!("{}\n{}\n", SCHEMA.header(), fields.join(","));
        let mut reader = SCHEMA.reader(FILE, &bad).unwrap();
        let mut row = expected[0].clone();
        let e = reader.read_into(&mut row).unwrap_err().to_string();
        assert!(
            e.contains("vehicles.csv") && e.contains("`delta_rms`"),
            "{e}"
        );
        fields[12] = "0";
        fields[4] = "Q";
        let bad = format!("{}\n{}\n", SCHEMA.header(), fields.join(","));
        let e = SCHEMA
            .reader(FILE, &bad)
            .unwrap()
            .read_into(&mut row)
            .unwrap_err();
        assert!(e.to_string().contains("`controller`"), "{e}");
    }

    #[test]
    fn a_nan_outside_the_metrics_is_an_error_naming_column_and_configuration() {
        let mut rows = study().configs;
        rows[0].vehicles[1].min_gap = f64::NEG_INFINITY;
        match vehicles_csv(&rows) {
            Err(OutputError::Infinite { file, column, .. }) => {
                assert_eq!((file, column), ("vehicles.csv", "min_gap"));
            }
            other => panic!("expected Infinite, got {other:?}"),
        }
        let mut rows = study().configs;
        rows[2].vehicles[0].comm.delta_rms = f64::NAN;
        match vehicles_csv(&rows) {
            Err(OutputError::NotANumber { column, config, .. }) => {
                assert_eq!((column, config.as_str()), ("delta_rms", "-GG"));
            }
            other => panic!("expected NotANumber, got {other:?}"),
        }
    }
}
