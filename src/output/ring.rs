//! Ring outputs in one place: `runs.csv` ([`crate::output::csv::runs`]), `volatility.csv`
//! ([`crate::output::csv::volatility`]), the runs table and the two figures
//! ([`crate::output::figure::ring`]).
//!
//! CSV numbers use Rust's shortest round-trip `f64` formatting; optional values (n and r
//! of eidm/acc, throughput and mean speed of a collided run, collision time of a clean
//! run, lane statistics of a file written before them) are empty cells, never NaN.

pub use crate::output::csv::runs::{key_cells, parse_runs, runs_lines, RunRow};
pub use crate::output::csv::volatility::{
    parse_volatility, volatility_lines, volatility_rows, VolatilityRow,
};
#[cfg(feature = "plots")]
pub use crate::output::figure::ring::{
    throughput_svg, volatility_svg, write_throughput_svg, write_volatility_svg,
};
pub use crate::output::table::{format_lane_table, format_runs_table};
