//! `runs.csv` of a ring campaign: one row per run ([`RunRow`]).
//!
//! Header exactly
//! `composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh,`
//! then the lane statistics (`docs/model.md`, *Lane statistics*)
//! `lane_changes_per_vehicle,lane_changes_per_vehicle_window,lane_changes_per_vehicle_class_0,lane_changes_per_vehicle_class_1,lane_changes_per_vehicle_class_2,lane_share_0,lane_share_1,lane_share_2,most_used_lane_share`.
//! Optional values (n and r of eidm/acc, throughput and mean speed of a collided run,
//! collision time of a clean run) are empty cells, never NaN. `collided` is `false`,
//! `true`, or `failed` for a run a law stopped by returning a non-finite acceleration
//! (like a collided run it has no throughput and no mean speed; its collision time is
//! empty).
//!
//! Lane statistics: lane changes per vehicle over the whole run and over the measurement
//! window; per vehicle of desired-speed class k (the k-th of `speed_classes_kmh`, 100,
//! 115, 130 km/h by default) over the whole run; the share of the window's samples in
//! lane q, right → left (lane 0 rightmost); the mean most-used-lane time share. The file
//! holds the first [`CLASS_COLUMNS`] classes and [`LANE_COLUMNS`] lanes: cells of classes
//! or lanes a ring does not have are empty, those of further classes or lanes are not
//! written (a ring of more lanes has shares that do not sum to 1 in the file). A collided
//! or failed run writes the statistics of the time it ran (they are facts of that time;
//! its `collided` cell says the run stopped). These columns were added after the first
//! campaigns: a file without them reads, their values `None`
//! ([`Column::may_be_absent`](crate::output::csv::Column::may_be_absent)).

use crate::output::csv::{
    num_column, opt_column, opt_num_column, parse_cell, text_column, Cell, Column, Schema,
};
use crate::output::OutputError;
use crate::ring::{Composition, RingOutcome};

/// The file's name.
pub const FILE: &str = "runs.csv";

/// One `runs.csv` row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunRow {
    /// Composition label (`eidm`, `acc`, `P`, `L`, `G`, `mix`).
    pub composition: String,
    /// Platoon size N (platoon compositions only).
    pub n: Option<usize>,
    /// Penetration R (platoon compositions only).
    pub r: Option<f64>,
    /// Density D [veh/km].
    pub density: f64,
    /// Seed.
    pub seed: u64,
    /// Road throughput [veh/h] (`None`: collided).
    pub throughput_vph: Option<f64>,
    /// Free-flow reference [veh/h].
    pub free_flow_vph: f64,
    /// The run collided.
    pub collided: bool,
    /// A law returned a non-finite acceleration and the run stopped
    /// ([`RingOutcome::failure`]); written as `failed` in the `collided` column.
    pub failed: bool,
    /// Collision instant \[s\].
    pub collision_time_s: Option<f64>,
    /// Mean speed [km/h] (`None`: collided).
    pub mean_speed_kmh: Option<f64>,
    /// Lane changes per vehicle over the whole run (`None`: a file written before the
    /// lane statistics, as for every lane statistic below).
    pub lane_changes_per_vehicle: Option<f64>,
    /// Lane changes per vehicle inside the measurement window.
    pub lane_changes_per_vehicle_window: Option<f64>,
    /// Lane changes per vehicle of each desired-speed class over the whole run
    /// (`None` past the ring's classes).
    pub lane_changes_by_class: [Option<f64>; CLASS_COLUMNS],
    /// Share of the window's samples in each lane, right → left (`None` past the ring's
    /// lanes, or nothing sampled).
    pub lane_shares: [Option<f64>; LANE_COLUMNS],
    /// Mean over vehicles of the share of their samples in their most used lane.
    pub most_used_lane_share: Option<f64>,
}

/// Classes whose lane changes per vehicle `runs.csv` holds.
pub const CLASS_COLUMNS: usize = 3;

/// Lanes whose shares `runs.csv` holds.
pub const LANE_COLUMNS: usize = 3;

/// The first `N` values of `values`, `None` past its end.
fn padded<const N: usize>(values: impl IntoIterator<Item = f64>) -> [Option<f64>; N] {
    let mut out = [None; N];
    for (slot, v) in out.iter_mut().zip(values) {
        *slot = Some(v);
    }
    out
}

impl RunRow {
    /// The row of one run.
    pub fn new(composition: &Composition, density: f64, seed: u64, o: &RingOutcome) -> Self {
        let shape = composition.platoon_shape();
        Self {
            composition: composition.label().to_owned(),
            n: shape.map(|s| s.0),
            r: shape.map(|s| s.1),
            density,
            seed,
            throughput_vph: o.throughput_vph,
            free_flow_vph: o.free_flow_vph,
            collided: o.collision.is_some(),
            failed: o.failure.is_some(),
            collision_time_s: o.collision.map(|c| c.time_s),
            mean_speed_kmh: o.mean_speed_kmh,
            lane_changes_per_vehicle: Some(o.lanes.changes_per_vehicle),
            lane_changes_per_vehicle_window: Some(o.lanes.changes_per_vehicle_window),
            lane_changes_by_class: padded(o.lanes.by_class.iter().map(|c| c.changes_per_vehicle)),
            lane_shares: padded(o.lanes.lane_shares.iter().copied()),
            most_used_lane_share: o.lanes.most_used_lane_share,
        }
    }

    /// The (composition, n, r, density, seed) key as CSV cells.
    pub fn key(&self) -> String {
        key_cells(&self.composition, self.n, self.r, self.density, self.seed)
    }
}

/// `composition,n,r,density,seed` cells: the key columns of `runs.csv` and
/// `volatility.csv` (the cells [`SCHEMA`] and [`super::volatility::SCHEMA`] write).
pub fn key_cells(
    composition: &str,
    n: Option<usize>,
    r: Option<f64>,
    density: f64,
    seed: u64,
) -> String {
    let opt = |v: Option<String>| v.unwrap_or_default();
    format!(
        "{composition},{},{},{density},{seed}",
        opt(n.map(|x| x.to_string())),
        opt(r.map(|x| x.to_string()))
    )
}

/// The columns of `runs.csv`, in order.
pub const COLUMNS: &[Column<RunRow>] = &[
    text_column!("composition", composition),
    opt_column!("n", n),
    opt_column!("r", r),
    text_column!("density", density),
    text_column!("seed", seed),
    opt_num_column!("throughput_vph", throughput_vph),
    num_column!("free_flow_vph", free_flow_vph),
    Column::new("collided", collided_cell, parse_collided),
    opt_num_column!("collision_time_s", collision_time_s),
    opt_num_column!("mean_speed_kmh", mean_speed_kmh),
    Column::added_later(opt_num_column!(
        "lane_changes_per_vehicle",
        lane_changes_per_vehicle
    )),
    Column::added_later(opt_num_column!(
        "lane_changes_per_vehicle_window",
        lane_changes_per_vehicle_window
    )),
    Column::added_later(opt_num_column!(
        "lane_changes_per_vehicle_class_0",
        lane_changes_by_class[0]
    )),
    Column::added_later(opt_num_column!(
        "lane_changes_per_vehicle_class_1",
        lane_changes_by_class[1]
    )),
    Column::added_later(opt_num_column!(
        "lane_changes_per_vehicle_class_2",
        lane_changes_by_class[2]
    )),
    Column::added_later(opt_num_column!("lane_share_0", lane_shares[0])),
    Column::added_later(opt_num_column!("lane_share_1", lane_shares[1])),
    Column::added_later(opt_num_column!("lane_share_2", lane_shares[2])),
    Column::added_later(opt_num_column!(
        "most_used_lane_share",
        most_used_lane_share
    )),
];

/// The `collided` cell: `failed` for a failed run, else whether it collided.
fn collided_cell(r: &RunRow) -> Cell {
    Cell::Text(if r.failed {
        "failed".to_owned()
    } else {
        r.collided.to_string()
    })
}

/// Reads a `collided` cell back (see [`collided_cell`]).
fn parse_collided(r: &mut RunRow, s: &str) -> Result<(), String> {
    (r.collided, r.failed) = match s {
        "failed" => (false, true),
        _ => (parse_cell(s)?, false),
    };
    Ok(())
}

/// The schema of `runs.csv` (rows named by their key in errors).
pub const SCHEMA: Schema<RunRow> = Schema::new(FILE, COLUMNS, RunRow::key);

/// `runs.csv` lines of `rows` (no header; [`SCHEMA`]`.header()` is the header).
pub fn runs_lines(rows: &[RunRow]) -> Result<String, OutputError> {
    SCHEMA.write(rows, false)
}

/// Parses a `runs.csv` file (header first, checked: see
/// [`Schema::reader`](crate::output::csv::Schema::reader)).
pub fn parse_runs(text: &str) -> Result<Vec<RunRow>, OutputError> {
    SCHEMA.read_all(FILE, text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::run_rows as rows;

    #[test]
    fn runs_rows_round_trip_with_empty_cells() {
        let rows = rows();
        let text = format!("{}\n{}", SCHEMA.header(), runs_lines(&rows).unwrap());
        assert!(text.starts_with(
            "composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh,\
             lane_changes_per_vehicle,lane_changes_per_vehicle_window,\
             lane_changes_per_vehicle_class_0,lane_changes_per_vehicle_class_1,lane_changes_per_vehicle_class_2,\
             lane_share_0,lane_share_1,lane_share_2,most_used_lane_share\n"
        ));
        assert!(text.contains(
            "\nacc,,,20,3,2266.5,2301,false,,113.5,2.5,1.5,1,3,3.5,0.25,0.5,0.25,0.75\n"
        ));
        // a two-lane ring of two classes: the third class and lane are empty
        assert!(text.contains("\nP,8,0.5,60,1,,6900,true,12.5,,0.125,0,0.25,0,,0.625,0.375,,1\n"));
        assert_eq!(parse_runs(&text).unwrap(), rows);
        // the key cells are the first five cells of a row
        for (row, line) in rows.iter().zip(text.lines().skip(1)) {
            assert!(line.starts_with(&format!("{},", row.key())), "{line}");
        }
    }

    /// A `runs.csv` written before the lane statistics (its first ten columns) reads, with
    /// every lane statistic `None`, and is written back byte for byte in its own layout;
    /// a file lacking a column that was always there is still refused.
    #[test]
    fn a_file_from_before_the_lane_statistics_reads_with_empty_lane_values() {
        let old = "composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh\n\
                   acc,,,20,3,2266.5,2301,false,,113.5\n\
                   P,8,0.5,60,1,,6900,true,12.5,\n";
        let read = parse_runs(old).unwrap();
        let expected: Vec<RunRow> = rows()
            .into_iter()
            .map(|r| RunRow {
                lane_changes_per_vehicle: None,
                lane_changes_per_vehicle_window: None,
                lane_changes_by_class: [None; CLASS_COLUMNS],
                lane_shares: [None; LANE_COLUMNS],
                most_used_lane_share: None,
                ..r
            })
            .collect();
        assert_eq!(read, expected);
        assert_eq!(SCHEMA.write_in_layout_of(&read, old).unwrap(), old);
        // in the current layout the lane cells are empty
        let now = SCHEMA.write(&read, true).unwrap();
        assert!(
            now.contains("\nacc,,,20,3,2266.5,2301,false,,113.5,,,,,,,,,\n"),
            "{now}"
        );
        let without_speed = old.replace(",mean_speed_kmh", "").replace(",113.5", "");
        let without_speed = without_speed.replace("12.5,\n", "12.5\n");
        let err = parse_runs(&without_speed).unwrap_err().to_string();
        assert!(err.contains("no column `mean_speed_kmh`"), "{err}");
    }

    #[test]
    fn a_file_without_its_header_or_with_a_bad_cell_is_refused() {
        let rows = rows();
        let lines = runs_lines(&rows).unwrap();
        let err = parse_runs(&lines).unwrap_err().to_string();
        assert!(
            err.contains("runs.csv") && err.contains("unknown column `acc`"),
            "{err}"
        );
        let text = format!("{}\n{}", SCHEMA.header(), lines.replace(",60,", ",,"));
        let err = parse_runs(&text).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("`density`"), "{err}");
    }

    #[test]
    fn a_failed_run_reads_failed_not_clean_and_round_trips() {
        let failed = RunRow {
            throughput_vph: None,
            mean_speed_kmh: None,
            failed: true,
            ..rows()[0].clone()
        };
        let text = format!(
            "{}\n{}",
            SCHEMA.header(),
            runs_lines(std::slice::from_ref(&failed)).unwrap()
        );
        // its lane statistics are those of the time it ran
        assert!(
            text.ends_with("\nacc,,,20,3,,2301,failed,,,2.5,1.5,1,3,3.5,0.25,0.5,0.25,0.75\n"),
            "{text}"
        );
        assert_eq!(parse_runs(&text).unwrap(), vec![failed]);
        let bad = text.replace(",failed,", ",maybe,");
        assert!(parse_runs(&bad)
            .unwrap_err()
            .to_string()
            .contains("`collided`"));
    }

    #[test]
    fn nan_is_refused() {
        let row = RunRow {
            throughput_vph: Some(f64::NAN),
            ..rows()[0].clone()
        };
        assert!(matches!(
            runs_lines(&[row]),
            Err(OutputError::NotANumber {
                file: "runs.csv",
                column: "throughput_vph",
                ..
            })
        ));
    }
}
