//! `volatility.csv` of a ring campaign: one row per vehicle and clean run
//! ([`VolatilityRow`]).
//!
//! Header exactly `composition,n,r,density,seed,vehicle,kind,volatility`: the run's key
//! (as in `runs.csv`), the vehicle's index and kind letter (`H`, `A`, `L`, `P`, `G`) and
//! its speed volatility ξ.

use crate::output::csv::{num_column, opt_column, text_column, Column, Schema};
use crate::output::OutputError;
use crate::ring::{Composition, RingOutcome};

use super::runs::key_cells;

/// The file's name.
pub const FILE: &str = "volatility.csv";

/// One `volatility.csv` row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VolatilityRow {
    /// Composition label.
    pub composition: String,
    /// Platoon size N (platoon compositions only).
    pub n: Option<usize>,
    /// Penetration R (platoon compositions only).
    pub r: Option<f64>,
    /// Density D [veh/km].
    pub density: f64,
    /// Seed.
    pub seed: u64,
    /// Vehicle index.
    pub vehicle: usize,
    /// Kind letter.
    pub kind: char,
    /// ξ.
    pub volatility: f64,
}

impl VolatilityRow {
    /// The (composition, n, r, density, seed) key of its run as CSV cells.
    pub fn key(&self) -> String {
        key_cells(&self.composition, self.n, self.r, self.density, self.seed)
    }
}

/// The columns of `volatility.csv`, in order.
pub const COLUMNS: &[Column<VolatilityRow>] = &[
    text_column!("composition", composition),
    opt_column!("n", n),
    opt_column!("r", r),
    text_column!("density", density),
    text_column!("seed", seed),
    text_column!("vehicle", vehicle),
    text_column!("kind", kind),
    num_column!("volatility", volatility),
];

/// The schema of `volatility.csv` (rows named by their run's key in errors).
pub const SCHEMA: Schema<VolatilityRow> = Schema::new(FILE, COLUMNS, VolatilityRow::key);

/// The rows of one run: one per vehicle with a finite volatility; none for a collided
/// run (collided runs are excluded from the statistics; `runs.csv` counts them).
pub fn volatility_rows(
    composition: &Composition,
    density: f64,
    seed: u64,
    o: &RingOutcome,
) -> Vec<VolatilityRow> {
    if o.collision.is_some() {
        return Vec::new();
    }
    let shape = composition.platoon_shape();
    o.vehicles
        .iter()
        .filter_map(|v| {
            let x = v.volatility.filter(|x| x.is_finite())?;
            Some(VolatilityRow {
                composition: composition.label().to_owned(),
                n: shape.map(|s| s.0),
                r: shape.map(|s| s.1),
                density,
                seed,
                vehicle: v.id.index(),
                kind: v.kind.letter(),
                volatility: x,
            })
        })
        .collect()
}

/// `volatility.csv` lines of one run (no header; [`SCHEMA`]`.header()` is the header),
/// the rows of [`volatility_rows`].
pub fn volatility_lines(
    composition: &Composition,
    density: f64,
    seed: u64,
    o: &RingOutcome,
) -> Result<String, OutputError> {
    SCHEMA.write(&volatility_rows(composition, density, seed, o), false)
}

/// Parses a `volatility.csv` file (header first, checked: see
/// [`Schema::reader`](crate::output::csv::Schema::reader)).
pub fn parse_volatility(text: &str) -> Result<Vec<VolatilityRow>, OutputError> {
    SCHEMA.read_all(FILE, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_the_header_is_checked() {
        let rows = vec![
            VolatilityRow {
                composition: "mix".into(),
                n: Some(4),
                r: Some(0.25),
                density: 30.0,
                seed: 2,
                vehicle: 7,
                kind: 'G',
                volatility: 0.0625,
            },
            VolatilityRow {
                composition: "eidm".into(),
                n: None,
                r: None,
                density: 10.0,
                seed: 1,
                vehicle: 0,
                kind: 'H',
                volatility: 0.5,
            },
        ];
        let text = SCHEMA.write(&rows, true).unwrap();
        assert_eq!(
            text,
            "composition,n,r,density,seed,vehicle,kind,volatility\n\
             mix,4,0.25,30,2,7,G,0.0625\neidm,,,10,1,0,H,0.5\n"
        );
        assert_eq!(parse_volatility(&text).unwrap(), rows);
        let err = parse_volatility(&text.replacen("kind", "type", 1))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("volatility.csv") && err.contains("`type`"),
            "{err}"
        );
        let err = parse_volatility(&text.replacen(",G,", ",GG,", 1))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2") && err.contains("`kind`"), "{err}");
    }
}
