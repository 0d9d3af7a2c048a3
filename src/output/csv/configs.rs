//! `configs.csv`: one row per configuration ([`ConfigMetrics`] without its vehicles).
//!
//! Header exactly
//! `scenario,n,config,delta_a,delta_a_vehicle,delta_a_peak,delta_a_peak_vehicle,delta_d,delta_d_vehicle,eta,collided`;
//! `n` is derived (the number of vehicles of `config`), `collided` is `true`/`false`. A
//! metric cell is empty when the metric is undefined (NaN): every metric of a collided
//! configuration, and those compared with a collided baseline.

use serde::de::IntoDeserializer as _;
use serde::Deserialize as _;

use crate::metrics::ConfigMetrics;
use crate::output::csv::{metric_column, text_column, Cell, Column, Schema};
use crate::output::OutputError;
use crate::platoon::scenario::ScenarioKind;

/// The file's name.
pub const FILE: &str = "configs.csv";

/// The columns of `configs.csv`, in order.
pub const COLUMNS: &[Column<ConfigMetrics>] = &[
    Column::new(
        "scenario",
        |m| Cell::Text(m.scenario.to_string()),
        |m, s| {
            m.scenario = parse_scenario(s)?;
            Ok(())
        },
    ),
    Column::derived("n", |m| Cell::Text(m.n().to_string())),
    text_column!("config", config),
    metric_column!("delta_a", delta_a),
    text_column!("delta_a_vehicle", delta_a_vehicle),
    metric_column!("delta_a_peak", delta_a_peak),
    text_column!("delta_a_peak_vehicle", delta_a_peak_vehicle),
    metric_column!("delta_d", delta_d),
    text_column!("delta_d_vehicle", delta_d_vehicle),
    metric_column!("eta", eta),
    text_column!("collided", collided),
];

/// The schema of `configs.csv` (rows named by their configuration in errors).
pub const SCHEMA: Schema<ConfigMetrics> = Schema::new(FILE, COLUMNS, |m| m.config.to_string());

/// A scenario name as written by its `Display` (`braking`, `sinusoidal`).
pub(crate) fn parse_scenario(s: &str) -> Result<ScenarioKind, String> {
    ScenarioKind::deserialize(s.into_deserializer())
        .map_err(|_: serde::de::value::Error| format!("bad value `{s}`"))
}

/// `configs.csv` content, one row per configuration, header first.
///
/// Numbers use the shortest round-trip formatting (`0.5`, `-3`); `collided` is
/// `true`/`false`. An undefined metric (NaN) is an empty cell; an infinite value is an
/// error naming the column.
pub fn configs_csv(rows: &[ConfigMetrics]) -> Result<String, OutputError> {
    SCHEMA.write(rows, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::study;

    #[test]
    fn configs_csv_header_and_row() {
        let text = configs_csv(&study().configs).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "scenario,n,config,delta_a,delta_a_vehicle,delta_a_peak,delta_a_peak_vehicle,delta_d,delta_d_vehicle,eta,collided"
        );
        assert_eq!(lines[0], SCHEMA.header());
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[1], "braking,3,-PL,0.5,1,-1,2,-3,2,3.05,false");
        assert_eq!(lines[2], "braking,3,-LP,-0.25,1,-0.125,2,0,2,1.5,false");
        // a collided configuration: every metric undefined (empty), the argmin vehicles
        // name the one that crashed
        assert_eq!(lines[3], "braking,3,-GG,,2,,2,,2,,true");
        assert_eq!(configs_csv(&[]).unwrap().lines().count(), 1);
    }

    /// The rows read back into blank rows (zeros, another scenario and configuration).
    fn read_back(text: &str) -> Result<Vec<ConfigMetrics>, OutputError> {
        let mut reader = SCHEMA.reader("configs.csv", text)?;
        let mut rows = Vec::new();
        loop {
            let mut m = study().configs[0].clone();
            m.scenario = ScenarioKind::Sinusoidal;
            m.config = "-A".parse().unwrap();
            m.delta_a = 99.0;
            m.eta = 99.0;
            m.collided = true;
            m.vehicles.clear();
            if !reader.read_into(&mut m)? {
                return Ok(rows);
            }
            rows.push(m);
        }
    }

    #[test]
    fn rows_read_back_exactly_by_column_name() {
        let mut rows = study().configs;
        for m in &mut rows {
            m.vehicles.clear();
        }
        let text = configs_csv(&rows).unwrap();
        // the clean rows read back equal; the collided one's metrics read back NaN
        let back = read_back(&text).unwrap();
        assert_eq!(back[..2], rows[..2]);
        let m = &back[2];
        assert!(m.collided && m.delta_a.is_nan() && m.delta_a_peak.is_nan());
        assert!(m.delta_d.is_nan() && m.eta.is_nan() && m.delta_d_vehicle == 2);
        assert_eq!(configs_csv(&back).unwrap(), text);
        // the same file with its columns in another order reads the same
        let swapped: String = text
            .lines()
            .map(|l| {
                let mut c: Vec<&str> = l.split(',').collect();
                c.swap(0, 9);
                c.join(",") + "\n"
            })
            .collect();
        assert!(swapped.starts_with("eta,n,config,"));
        assert_eq!(configs_csv(&read_back(&swapped).unwrap()).unwrap(), text);
    }

    #[test]
    fn a_header_that_does_not_match_is_an_error_naming_file_and_column() {
        let text = configs_csv(&study().configs).unwrap();
        let renamed = text.replacen("delta_d_vehicle", "dd_vehicle", 1);
        let err = read_back(&renamed).unwrap_err().to_string();
        assert!(
            err.contains("configs.csv") && err.contains("`dd_vehicle`"),
            "{err}"
        );
        let dropped: String = text
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_owned() + "\n")
            .collect();
        match read_back(&dropped).unwrap_err() {
            OutputError::Read {
                file, line, column, ..
            } => assert_eq!(
                (file.as_str(), line, column.as_deref()),
                ("configs.csv", 1, Some("collided"))
            ),
            other => panic!("expected Read, got {other:?}"),
        }
        let twice = text.replacen("eta", "delta_a", 1);
        let err = read_back(&twice).unwrap_err().to_string();
        assert!(err.contains("`delta_a` appears twice"), "{err}");
    }

    #[test]
    fn bad_cells_are_errors_naming_line_and_column() {
        let text = configs_csv(&study().configs).unwrap();
        let bad = text.replacen("3.05", "x", 1);
        let err = read_back(&bad).unwrap_err().to_string();
        assert!(
            err.contains("line 2") && err.contains("`eta`") && err.contains("`x`"),
            "{err}"
        );
        // n is derived from the configuration: a row claiming another N is refused
        let bad = text.replacen("braking,3,-LP", "braking,4,-LP", 1);
        let err = read_back(&bad).unwrap_err().to_string();
        assert!(
            err.contains("line 3") && err.contains("`n` is `4`"),
            "{err}"
        );
        let bad = text.replacen("braking,3,-GG", "cruising,3,-GG", 1);
        let err = read_back(&bad).unwrap_err().to_string();
        assert!(
            err.contains("`scenario`") && err.contains("cruising"),
            "{err}"
        );
        let short = text.replacen(",false\n", "\n", 1);
        let err = read_back(&short).unwrap_err().to_string();
        assert!(err.contains("10 cells, expected 11"), "{err}");
    }

    #[test]
    fn an_undefined_metric_is_empty_and_infinity_an_error_naming_the_column() {
        let mut rows = study().configs;
        // η against a collided all-ACC baseline: undefined, though -LP did not collide
        rows[1].eta = f64::NAN;
        let text = configs_csv(&rows).unwrap();
        assert_eq!(
            text.lines().nth(2),
            Some("braking,3,-LP,-0.25,1,-0.125,2,0,2,,false")
        );
        let mut rows = study().configs;
        rows[1].eta = f64::INFINITY;
        let err = configs_csv(&rows).unwrap_err().to_string();
        assert!(
            err.contains("`eta`") && err.contains("configs.csv") && err.contains("-LP"),
            "{err}"
        );
        let mut rows = study().configs;
        rows[2].delta_d = f64::NEG_INFINITY;
        match configs_csv(&rows) {
            Err(OutputError::Infinite { column, .. }) => assert_eq!(column, "delta_d"),
            other => panic!("expected Infinite, got {other:?}"),
        }
    }
}
