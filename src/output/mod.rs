//! Outputs, one file per job, every file written atomically:
//!
//! - [`io`]: atomic writing ([`write_atomic`], [`write_files`]);
//! - `csv` (feature `files`): one column list per CSV schema driving its header, writer
//!   and reader (`configs.csv`, `vehicles.csv`, `worst_cases.csv`, the ring's `runs.csv`
//!   and `volatility.csv`);
//! - `table` (feature `files`): the readable tables; `figure` (feature `plots`): the
//!   SVG figures;
//! - `ring` (feature `files`; its figures with `plots`): the ring's outputs gathered;
//!   [`trace`]: the per-step trace writer.
//!
//! CSV numbers use Rust's shortest round-trip formatting of `f64` (`.` decimals, no units);
//! a NaN or infinite value is an error naming the file and column, never written silently.
//!
//! ```no_run
//! # fn demo(results: &[mixplat::platoon::study::StudyResult]) -> Result<(), mixplat::output::OutputError> {
//! use mixplat::output;
//! for r in results {
//!     println!("{}", output::format_table(r));
//! }
//! let written = output::write_study_outputs("results/single".as_ref(), results)?;
//! # let _ = written;
//! # Ok(())
//! # }
//! ```

#[cfg(feature = "files")]
pub mod csv;
#[cfg(feature = "plots")]
pub mod figure;
pub mod io;
#[cfg(feature = "files")]
pub mod ring;
#[cfg(feature = "files")]
pub mod table;
pub mod trace;

// The shared fixtures of the tests of the CSV, table and figure modules (and of `io`,
// and the rerun policy's temporary folders).
#[cfg(all(test, any(feature = "files", feature = "plots")))]
pub(crate) mod fixtures;

#[cfg(all(feature = "files", feature = "plots"))]
use std::path::Path;
use std::path::PathBuf;

#[cfg(feature = "files")]
pub use self::csv::configs::configs_csv;
#[cfg(all(feature = "files", feature = "plots"))]
pub(crate) use self::csv::csv_text;
#[cfg(feature = "files")]
pub use self::csv::vehicles::vehicles_csv;
#[cfg(feature = "files")]
pub use self::csv::worst_cases::{
    extreme_by, seed_spread_cells, seed_spread_picks, worst_case_cells, worst_cases, MetricKey,
    SeedSpread, SEED_SPREAD_HEADER, WORST_CASES_HEADER, WORST_CASE_CRITERIA,
};
#[cfg(feature = "plots")]
pub use self::figure::{write_figure_svg, PALETTE};
pub use self::io::{write_atomic, write_files};
#[cfg(feature = "files")]
pub use self::table::{format_table, plural, seed_spread_line, worst_case_line};
#[cfg(all(feature = "files", feature = "plots"))]
use crate::metrics::ConfigMetrics;
#[cfg(all(feature = "files", feature = "plots"))]
use crate::platoon::study::StudyResult;

/// Errors writing outputs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A file or folder could not be created, written, synced or renamed.
    #[error("cannot write `{path}`: {source}")]
    Io {
        /// The file (or folder) concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A numeric field is NaN.
    #[error("refusing to write NaN in column `{column}` of `{file}` (configuration {config})")]
    NotANumber {
        /// The output file (`configs.csv`, `vehicles.csv`).
        file: &'static str,
        /// The column holding the NaN.
        column: &'static str,
        /// The configuration of the offending row.
        config: String,
    },
    /// A numeric field is infinite.
    #[error(
        "refusing to write an infinite value in column `{column}` of `{file}` (configuration {config})"
    )]
    Infinite {
        /// The output file (`configs.csv`, `vehicles.csv`).
        file: &'static str,
        /// The column holding the infinity.
        column: &'static str,
        /// The configuration of the offending row.
        config: String,
    },
    /// A CSV file does not read back under its schema: its header lacks a column, has
    /// an unknown or repeated one, or a cell is not a valid value.
    #[error("cannot read `{file}` (line {line}): {reason}")]
    Read {
        /// The file (its name or path).
        file: String,
        /// The line (1 is the header).
        line: u64,
        /// The column concerned, if one is.
        column: Option<String>,
        /// What is wrong, naming the column.
        reason: String,
    },
    /// The figure could not be drawn.
    #[error("cannot draw `{path}`: {message}")]
    Plot {
        /// The figure's path.
        path: PathBuf,
        /// What the plotting library reported.
        message: String,
    },
}

/// Writes `configs.csv` and `vehicles.csv` (all results concatenated, in order) and one
/// figure per result, `figure_<scenario>_n<N>.svg` (a repeated (scenario, N) gets a
/// `_2`, `_3`… suffix), into `dir`. Returns the written paths, CSVs first.
///
/// Both CSVs are formatted before anything is written, so a NaN leaves no files behind.
///
/// Needs the `files` and `plots` features (it always writes the figures); with `files`
/// alone, write [`configs_csv`] and [`vehicles_csv`] with [`write_files`].
#[cfg(all(feature = "files", feature = "plots"))]
pub fn write_study_outputs(
    dir: &Path,
    results: &[StudyResult],
) -> Result<Vec<PathBuf>, OutputError> {
    let rows: Vec<ConfigMetrics> = results
        .iter()
        .flat_map(|r| r.configs.iter().cloned())
        .collect();
    let configs = configs_csv(&rows)?;
    let vehicles = vehicles_csv(&rows)?;
    let mut written = Vec::with_capacity(2 + results.len());
    for (name, text) in [
        (csv::configs::FILE, configs),
        (csv::vehicles::FILE, vehicles),
    ] {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    let mut used = std::collections::BTreeSet::new();
    for result in results {
        let stem = format!("figure_{}_n{}", result.scenario, result.n);
        let mut name = format!("{stem}.svg");
        let mut k = 2;
        while !used.insert(name.clone()) {
            name = format!("{stem}_{k}.svg");
            k += 1;
        }
        let path = dir.join(name);
        write_figure_svg(&path, result)?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(all(test, feature = "files", feature = "plots"))]
mod tests {
    use std::fs;

    use super::*;
    use crate::output::fixtures::{study, temp_folder};

    #[test]
    fn study_outputs_are_written() {
        let dir = temp_folder("outputs");
        let result = study();
        let written = write_study_outputs(&dir, &[result.clone(), result]).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "configs.csv",
                "vehicles.csv",
                "figure_braking_n3.svg",
                "figure_braking_n3_2.svg"
            ]
        );
        let configs = fs::read_to_string(dir.join("configs.csv")).unwrap();
        assert_eq!(configs.lines().count(), 1 + 6);
        assert!(fs::read_dir(&dir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".tmp")));
        fs::remove_dir_all(&dir).unwrap();
    }
}
