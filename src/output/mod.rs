//! Study outputs (SPEC §8): the readable table, `configs.csv`, `vehicles.csv` and the SVG
//! figure, all written atomically.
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

pub mod ring;
pub mod trace;

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::metrics::{CommSummary, ConfigMetrics, VehicleMetrics};
use crate::platoon::study::StudyResult;

/// Name of the per-configuration CSV file.
const CONFIGS_FILE: &str = "configs.csv";
/// Name of the per-vehicle CSV file.
const VEHICLES_FILE: &str = "vehicles.csv";

/// Header of `configs.csv` (SPEC §8).
const CONFIGS_HEADER: [&str; 11] = [
    "scenario",
    "n",
    "config",
    "delta_a",
    "delta_a_vehicle",
    "delta_a_peak",
    "delta_a_peak_vehicle",
    "delta_d",
    "delta_d_vehicle",
    "eta",
    "collided",
];

/// Header of `vehicles.csv` (SPEC §8, then the communication columns of issue 4).
const VEHICLES_HEADER: [&str; 14] = [
    "scenario",
    "n",
    "config",
    "vehicle",
    "controller",
    "delta_a",
    "delta_a_peak",
    "delta_d",
    "max_abs_acc",
    "min_gap",
    "beacons_lost",
    "max_age_s",
    "delta_rms",
    "delta_max",
];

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
    /// The figure could not be drawn.
    #[error("cannot draw `{path}`: {message}")]
    Plot {
        /// The figure's path.
        path: PathBuf,
        /// What the plotting library reported.
        message: String,
    },
}

/// Distinguishes temporary files of concurrent writers in one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically: the data goes to a temporary file in the same
/// folder (`.<name>.<pid>.<k>.tmp`), which is synced to disk and then renamed over `path`.
///
/// Creates missing parent folders. Readers see either the old file or the complete new one,
/// never a half-written file; on failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(io_error(&parent))?;
    let name = path
        .file_name()
        .ok_or_else(|| OutputError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
        })?
        .to_string_lossy()
        .into_owned();
    let tmp = parent.join(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if let Err(source) = result {
        let _ = fs::remove_file(&tmp);
        return Err(OutputError::Io {
            path: path.to_path_buf(),
            source,
        });
    }
    // Make the rename itself durable where the platform allows syncing a folder.
    #[cfg(unix)]
    if let Ok(dir) = fs::File::open(&parent) {
        let _ = dir.sync_all();
    }
    Ok(())
}

/// Writes `files` (name, contents) into `dir` with [`write_atomic`], in order, and
/// returns their paths (`dir.join(name)`). Stops at the first failure: the files before
/// it are written, the ones after it are not.
pub fn write_files<'a, T: AsRef<[u8]>>(
    dir: &Path,
    files: impl IntoIterator<Item = (&'a str, T)>,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    for (name, contents) in files {
        let path = dir.join(name);
        write_atomic(&path, contents.as_ref())?;
        written.push(path);
    }
    Ok(written)
}

/// Formats a CSV number, refusing NaN and infinities.
fn number(
    file: &'static str,
    column: &'static str,
    config: &ConfigMetrics,
    value: f64,
) -> Result<String, OutputError> {
    if value.is_nan() {
        Err(OutputError::NotANumber {
            file,
            column,
            config: config.config.to_string(),
        })
    } else if value.is_infinite() {
        Err(OutputError::Infinite {
            file,
            column,
            config: config.config.to_string(),
        })
    } else {
        Ok(format!("{value}"))
    }
}

/// Writes records to an in-memory CSV and returns its text (`file` names the CSV in
/// errors).
pub(crate) fn csv_text(file: &'static str, records: &[Vec<String>]) -> Result<String, OutputError> {
    let to_io = |e: csv::Error| OutputError::Io {
        path: PathBuf::from(file),
        source: e.into(),
    };
    let mut writer = csv::Writer::from_writer(Vec::new());
    for record in records {
        writer.write_record(record).map_err(to_io)?;
    }
    let bytes = writer.into_inner().map_err(|e| OutputError::Io {
        path: PathBuf::from(file),
        source: e.into_error(),
    })?;
    String::from_utf8(bytes).map_err(|e| OutputError::Io {
        path: PathBuf::from(file),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

/// `configs.csv` content, one row per configuration, header exactly
/// `scenario,n,config,delta_a,delta_a_vehicle,delta_a_peak,delta_a_peak_vehicle,delta_d,delta_d_vehicle,eta,collided`.
///
/// Numbers use the shortest round-trip formatting (`0.5`, `-3`); `collided` is
/// `true`/`false`. A NaN or infinite value is an error naming the column.
pub fn configs_csv(rows: &[ConfigMetrics]) -> Result<String, OutputError> {
    let f = CONFIGS_FILE;
    let mut records = Vec::with_capacity(rows.len() + 1);
    records.push(CONFIGS_HEADER.iter().map(|s| s.to_string()).collect());
    for m in rows {
        records.push(vec![
            m.scenario.to_string(),
            m.n().to_string(),
            m.config.to_string(),
            number(f, "delta_a", m, m.delta_a)?,
            m.delta_a_vehicle.to_string(),
            number(f, "delta_a_peak", m, m.delta_a_peak)?,
            m.delta_a_peak_vehicle.to_string(),
            number(f, "delta_d", m, m.delta_d)?,
            m.delta_d_vehicle.to_string(),
            number(f, "eta", m, m.eta)?,
            m.collided.to_string(),
        ]);
    }
    csv_text(f, &records)
}

/// `vehicles.csv` content, one row per (configuration, follower i ≥ 1), header exactly
/// `scenario,n,config,vehicle,controller,delta_a,delta_a_peak,delta_d,max_abs_acc,min_gap,beacons_lost,max_age_s,delta_rms,delta_max`
/// (SPEC §8's ten columns, then [`crate::metrics::CommSummary`]: beacons addressed to
/// V_i that were lost, the largest age of the beacon data it used \[s\], and the RMS and
/// max |·| of GSBL's δ_i [m/s²], 0 for non-GSBL vehicles).
///
/// `controller` is the configuration letter (`P`, `L`, `G`, `A`). A NaN or infinite value
/// is an error naming the column. `parse_vehicles_record` (crate-internal) reads a row back exactly.
pub fn vehicles_csv(rows: &[ConfigMetrics]) -> Result<String, OutputError> {
    let f = VEHICLES_FILE;
    let mut records = Vec::with_capacity(1 + rows.iter().map(|m| m.vehicles.len()).sum::<usize>());
    records.push(VEHICLES_HEADER.iter().map(|s| s.to_string()).collect());
    for m in rows {
        for v in &m.vehicles {
            records.push(vec![
                m.scenario.to_string(),
                m.n().to_string(),
                m.config.to_string(),
                v.vehicle.to_string(),
                v.controller.letter().to_string(),
                number(f, "delta_a", m, v.delta_a)?,
                number(f, "delta_a_peak", m, v.delta_a_peak)?,
                number(f, "delta_d", m, v.delta_d)?,
                number(f, "max_abs_acc", m, v.max_abs_acc)?,
                number(f, "min_gap", m, v.min_gap)?,
                v.comm.beacons_lost.to_string(),
                number(f, "max_age_s", m, v.comm.max_age_s)?,
                number(f, "delta_rms", m, v.comm.delta_rms)?,
                number(f, "delta_max", m, v.comm.delta_max)?,
            ]);
        }
    }
    csv_text(f, &records)
}

/// Column `i` (named `name`) of a CSV record, parsed.
fn field<T: std::str::FromStr>(
    record: &csv::StringRecord,
    i: usize,
    name: &str,
) -> Result<T, String> {
    let text = record
        .get(i)
        .ok_or_else(|| format!("missing column `{name}`"))?;
    text.parse()
        .map_err(|_| format!("bad `{name}` value `{text}`"))
}

/// Parses one data row of [`vehicles_csv`] back into the metrics of follower `vehicle`
/// (exact: numbers are written shortest round-trip). Scenario, N and configuration
/// (columns 0–2) are the caller's to check; column 3 must be `vehicle`. Errors name the
/// column. Used by [`crate::campaign::sweep`] to reread its chunk files.
pub(crate) fn parse_vehicles_record(
    r: &csv::StringRecord,
    vehicle: usize,
) -> Result<VehicleMetrics, String> {
    if r.len() != VEHICLES_HEADER.len() {
        return Err(format!(
            "{} columns, expected {}",
            r.len(),
            VEHICLES_HEADER.len()
        ));
    }
    let found: usize = field(r, 3, "vehicle")?;
    if found != vehicle {
        return Err(format!("row of V{found}, expected V{vehicle}"));
    }
    let letter: char = field(r, 4, "controller")?;
    let controller = vehicles::ControllerKind::from_letter(letter)
        .ok_or_else(|| format!("bad controller `{letter}`"))?;
    Ok(VehicleMetrics {
        vehicle,
        controller,
        delta_a: field(r, 5, "delta_a")?,
        delta_a_peak: field(r, 6, "delta_a_peak")?,
        delta_d: field(r, 7, "delta_d")?,
        max_abs_acc: field(r, 8, "max_abs_acc")?,
        min_gap: field(r, 9, "min_gap")?,
        comm: CommSummary {
            beacons_lost: field(r, 10, "beacons_lost")?,
            max_age_s: field(r, 11, "max_age_s")?,
            delta_rms: field(r, 12, "delta_rms")?,
            delta_max: field(r, 13, "delta_max")?,
        },
    })
}

/// The figures' series colours (the first six of matplotlib's `tab10`), cycled by series
/// index.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A metric of a configuration's row (Δa(c), Δd(c), η_c…).
pub type MetricKey = fn(&ConfigMetrics) -> f64;

/// The criteria of `worst_cases.csv`, in its order: name, metric, and whether the lowest
/// value is the pick (worst Δa(c), worst Δd(c)) or the highest (best η_c).
pub const WORST_CASE_CRITERIA: [(&str, MetricKey, bool); 3] = [
    ("worst_delta_a", |m| m.delta_a, true),
    ("worst_delta_d", |m| m.delta_d, true),
    ("best_eta", |m| m.eta, false),
];

/// The row with the extreme value of `key`: the lowest if `lowest`, else the highest
/// (NaN ignored; ties to the first).
pub fn extreme_by<'a>(
    rows: impl IntoIterator<Item = &'a ConfigMetrics>,
    key: impl Fn(&ConfigMetrics) -> f64,
    lowest: bool,
) -> Option<&'a ConfigMetrics> {
    let mut best: Option<&ConfigMetrics> = None;
    for m in rows {
        let v = key(m);
        if v.is_nan() {
            continue;
        }
        let better = match best {
            None => true,
            Some(b) if lowest => v < key(b),
            Some(b) => v > key(b),
        };
        if better {
            best = Some(m);
        }
    }
    best
}

/// The columns of `worst_cases.csv` (no line end).
pub const WORST_CASES_HEADER: &str =
    "scenario,n,alphabet,criterion,config,delta_a,delta_a_vehicle,delta_d,delta_d_vehicle,eta";

/// The cells of one `worst_cases.csv` row under [`WORST_CASES_HEADER`] (no line end):
/// the selection (scenario, N, alphabet), the criterion and the picked row's
/// configuration, Δa(c) and its vehicle, Δd(c) and its vehicle, η_c.
pub fn worst_case_cells(
    scenario: impl std::fmt::Display,
    n: usize,
    alphabet: &str,
    criterion: &str,
    m: &ConfigMetrics,
) -> String {
    format!(
        "{scenario},{n},{alphabet},{criterion},{},{},{},{},{},{}",
        m.config, m.delta_a, m.delta_a_vehicle, m.delta_d, m.delta_d_vehicle, m.eta
    )
}

/// One readable line for a picked row (no line end): its configuration, Δa(c) and its
/// vehicle, Δd(c) and its vehicle, η_c, and a `COLLIDED` marker; fixed widths, three
/// decimals (used by the `worst_cases` example and `mixplat sweep`).
pub fn worst_case_line(m: &ConfigMetrics) -> String {
    format!(
        "{:<17} Δa = {:>8.3} m/s² (V{:<2})  Δd = {:>8.3} m (V{:<2})  η = {:.3}{}",
        m.config.to_string(),
        m.delta_a,
        m.delta_a_vehicle,
        m.delta_d,
        m.delta_d_vehicle,
        m.eta,
        if m.collided { "  COLLIDED" } else { "" }
    )
}

/// The picks of [`WORST_CASE_CRITERIA`] among `rows`, in the criteria's order: the row
/// with the worst Δa(c), the one with the worst Δd(c) and the one with the best η_c (NaN
/// ignored, ties to the first; a criterion without a finite-or-infinite value is left out).
pub fn worst_cases<'a, I>(rows: I) -> Vec<(&'static str, &'a ConfigMetrics)>
where
    I: IntoIterator<Item = &'a ConfigMetrics>,
    I::IntoIter: Clone,
{
    let rows = rows.into_iter();
    WORST_CASE_CRITERIA
        .iter()
        .filter_map(|&(criterion, key, lowest)| {
            extreme_by(rows.clone(), key, lowest).map(|m| (criterion, m))
        })
        .collect()
}

/// A readable fixed-width table of a study: a header line naming the scenario and N, a
/// column header, then one line per configuration with the per-vehicle Δa(c,i) and
/// Δd(c,i) (V1…), Δa(c), Δa⁺(c) and Δd(c) with their argmin vehicle, η and a `COLLIDED`
/// marker; a footer names the worst Δa(c), the worst Δd(c) and the best η. Three decimals.
pub fn format_table(result: &StudyResult) -> String {
    let followers = result.n.saturating_sub(1);
    let config_w = result
        .configs
        .iter()
        .map(|m| m.config.len())
        .max()
        .unwrap_or(0)
        .max(result.n)
        .max("config".len());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} scenario, N = {}: {} configuration{} (Δa, Δa⁺ in m/s², Δd in m; positive = better)",
        result.scenario,
        result.n,
        result.configs.len(),
        if result.configs.len() == 1 { "" } else { "s" }
    );
    // column header
    let mut header = format!("{:<config_w$}", "config");
    for prefix in ["Δa", "Δd"] {
        header.push_str(" |");
        for i in 1..=followers {
            let _ = write!(header, " {:>8}", format!("{prefix} V{i}"));
        }
    }
    let _ = write!(
        header,
        " | {:>13} {:>13} {:>13} {:>8}",
        "Δa(c)", "Δa⁺(c)", "Δd(c)", "η"
    );
    let _ = writeln!(out, "{}", header.trim_end());
    let _ = writeln!(out, "{}", "-".repeat(header.chars().count()));
    for m in &result.configs {
        let mut line = format!("{:<config_w$}", m.config.to_string());
        let columns: [fn(&VehicleMetrics) -> f64; 2] = [|v| v.delta_a, |v| v.delta_d];
        for value in columns {
            line.push_str(" |");
            for i in 0..followers {
                match m.vehicles.get(i) {
                    Some(v) => {
                        let _ = write!(line, " {:>8.3}", value(v));
                    }
                    None => {
                        let _ = write!(line, " {:>8}", "");
                    }
                }
            }
        }
        let with_vehicle = |x: f64, v: usize| format!("{x:.3} (V{v})");
        let _ = write!(
            line,
            " | {:>13} {:>13} {:>13} {:>8.3}",
            with_vehicle(m.delta_a, m.delta_a_vehicle),
            with_vehicle(m.delta_a_peak, m.delta_a_peak_vehicle),
            with_vehicle(m.delta_d, m.delta_d_vehicle),
            m.eta
        );
        if m.collided {
            line.push_str("  COLLIDED");
        }
        let _ = writeln!(out, "{line}");
    }
    let rows = &result.configs;
    let mut summary = Vec::new();
    if let Some(m) = extreme_by(rows, |m| m.delta_a, true) {
        summary.push(format!("worst Δa(c): {} ({:.3} m/s²)", m.config, m.delta_a));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_a_peak, true) {
        summary.push(format!(
            "worst Δa⁺(c): {} ({:.3} m/s²)",
            m.config, m.delta_a_peak
        ));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_d, true) {
        summary.push(format!("worst Δd(c): {} ({:.3} m)", m.config, m.delta_d));
    }
    if let Some(m) = extreme_by(rows, |m| m.eta, false) {
        summary.push(format!("best η: {} ({:.3})", m.config, m.eta));
    }
    for line in summary {
        let _ = writeln!(out, "{line}");
    }
    let collided = rows.iter().filter(|m| m.collided).count();
    if collided > 0 {
        let _ = writeln!(out, "{collided} configuration(s) COLLIDED");
    }
    out
}

/// Converts any plotting error into its message.
fn plot_err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The drawing areas of the figure.
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A panel's chart: configuration index on x, value on y.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Value range of a panel: covers the finite values, `0` and `extra`, with some headroom.
fn value_range(values: impl Iterator<Item = f64>, extra: f64) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (0.0_f64.min(extra), 0.0_f64.max(extra));
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0)..(hi + 1.0);
    }
    let pad = 0.08 * (hi - lo);
    let lo = if lo < 0.0 { lo - pad } else { lo };
    let hi = if hi > 0.0 { hi + pad } else { hi };
    lo..hi
}

/// Room right of each panel for its legend [px].
const LEGEND_WIDTH: u32 = 170;

/// Pixel layout of the figure for `k` configurations of `n` vehicles.
struct Layout {
    width: u32,
    panel_height: u32,
    label_area: u32,
}

impl Layout {
    fn new(k: usize, n: usize) -> Self {
        let followers = n.saturating_sub(1).max(1) as u32;
        let per_config = (5 * followers + 12).max(40);
        let width = (110 + LEGEND_WIDTH + per_config * k as u32).max(1400);
        let label_area = 34 + 8 * n.max(4) as u32;
        Self {
            width,
            panel_height: 340 + label_area,
            label_area,
        }
    }
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Mark {
    /// A filled box (bars).
    Bar(RGBAColor),
    /// A horizontal line.
    Line(RGBAColor),
}

/// One panel's frame: caption, axes (y ticks, no x ticks), value range.
fn build_panel<'a, 'b>(
    area: &'a Area<'b>,
    layout: &Layout,
    k: usize,
    title: &str,
    y_desc: &str,
    y_range: std::ops::Range<f64>,
) -> Result<Chart<'a, 'b>, String> {
    let span = y_range.end - y_range.start;
    let decimals = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else {
        2
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .margin_right(LEGEND_WIDTH)
        .x_label_area_size(layout.label_area)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..(k.max(1) as f64 - 0.5), y_range)
        .map_err(plot_err)?;
    let format_y = move |v: &f64| {
        let v = if v.abs() < 1e-12 { 0.0 } else { *v };
        format!("{v:.decimals$}")
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(WHITE.mix(0.0))
        .x_labels(0)
        .y_label_formatter(&format_y)
        .y_label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 17))
        .y_desc(y_desc)
        .x_desc("configuration")
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// A horizontal line across the whole panel at `y`.
fn draw_hline(chart: &mut Chart<'_, '_>, y: f64, width: u32) -> Result<(), String> {
    let (x0, x1) = (chart.x_range().start, chart.x_range().end);
    chart
        .draw_series(LineSeries::new(
            [(x0, y), (x1, y)],
            BLACK.stroke_width(width),
        ))
        .map_err(plot_err)?;
    Ok(())
}

/// Draws the configuration strings under the x axis (rotated to read downwards) and the
/// legend right of the plotting area, both on the root area in backend pixels.
fn draw_labels_and_legend(
    root: &Area<'_>,
    chart: &Chart<'_, '_>,
    result: &StudyResult,
    legend: &[(String, Mark)],
) -> Result<(), String> {
    let y_min = chart.y_range().start;
    let style = TextStyle::from(("monospace", 15).into_font())
        .transform(FontTransform::Rotate90)
        .pos(Pos::new(HPos::Left, VPos::Center))
        .color(&BLACK);
    for (j, m) in result.configs.iter().enumerate() {
        let (x, y) = chart.backend_coord(&(j as f64, y_min));
        root.draw(&Text::new(m.config.to_string(), (x, y + 6), style.clone()))
            .map_err(plot_err)?;
    }
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let (x, mut y) = (xs.end + 14, ys.start + 4);
    let text = TextStyle::from(("sans-serif", 16).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center))
        .color(&BLACK);
    for (label, mark) in legend {
        match *mark {
            Mark::Bar(color) => root.draw(&Rectangle::new(
                [(x, y - 5), (x + 14, y + 5)],
                color.filled(),
            )),
            Mark::Line(color) => root.draw(&PathElement::new(
                [(x, y), (x + 14, y)],
                color.stroke_width(2),
            )),
        }
        .map_err(plot_err)?;
        root.draw(&Text::new(label.clone(), (x + 20, y), text.clone()))
            .map_err(plot_err)?;
        y += 18;
    }
    Ok(())
}

/// One grouped-bar panel: `values[j][i]` is the bar of vehicle i+1 in configuration j.
fn draw_grouped_panel(
    root: &Area<'_>,
    area: &Area<'_>,
    result: &StudyResult,
    layout: &Layout,
    (title, y_desc): (&str, &str),
    values: &[Vec<f64>],
) -> Result<(), String> {
    let followers = values.iter().map(Vec::len).max().unwrap_or(0);
    let y_range = value_range(values.iter().flatten().copied(), 0.0);
    let mut chart = build_panel(area, layout, values.len(), title, y_desc, y_range)?;
    let group = 0.8;
    let width = group / followers.max(1) as f64;
    let mut legend = Vec::with_capacity(followers);
    for i in 0..followers {
        let color = Palette99::pick(i).mix(0.9);
        chart
            .draw_series(values.iter().enumerate().filter_map(|(j, row)| {
                let v = *row.get(i)?;
                if !v.is_finite() {
                    return None;
                }
                let x0 = j as f64 - group / 2.0 + i as f64 * width;
                Some(Rectangle::new([(x0, 0.0), (x0 + width, v)], color.filled()))
            }))
            .map_err(plot_err)?;
        legend.push((format!("V{}", i + 1), Mark::Bar(color)));
    }
    draw_hline(&mut chart, 0.0, 1)?;
    draw_labels_and_legend(root, &chart, result, &legend)
}

/// The η panel: one bar per configuration (collided runs in red), reference line at 1.
fn draw_eta_panel(
    root: &Area<'_>,
    area: &Area<'_>,
    result: &StudyResult,
    layout: &Layout,
    title: &str,
) -> Result<(), String> {
    let y_range = value_range(result.configs.iter().map(|m| m.eta), 1.0);
    let y_desc = "η = L_max(ACC) / L_max(c)";
    let mut chart = build_panel(area, layout, result.configs.len(), title, y_desc, y_range)?;
    let ok = BLUE.mix(0.8);
    let collided = RED.mix(0.8);
    chart
        .draw_series(
            result
                .configs
                .iter()
                .enumerate()
                .filter(|(_, m)| m.eta.is_finite())
                .map(|(j, m)| {
                    let color = if m.collided { collided } else { ok };
                    Rectangle::new(
                        [(j as f64 - 0.35, 0.0), (j as f64 + 0.35, m.eta)],
                        color.filled(),
                    )
                }),
        )
        .map_err(plot_err)?;
    draw_hline(&mut chart, 0.0, 1)?;
    draw_hline(&mut chart, 1.0, 2)?;
    let mut legend = vec![("η_c".to_string(), Mark::Bar(ok))];
    if result.configs.iter().any(|m| m.collided) {
        legend.push(("collided".to_string(), Mark::Bar(collided)));
    }
    legend.push(("η = 1 (all-ACC)".to_string(), Mark::Line(BLACK.to_rgba())));
    draw_labels_and_legend(root, &chart, result, &legend)
}

/// Renders the three-panel figure of a study to an SVG string.
fn render_figure(result: &StudyResult) -> Result<String, String> {
    let k = result.configs.len();
    let layout = Layout::new(k, result.n);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (layout.width, 3 * layout.panel_height))
            .into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let panels = root.split_evenly((3, 1));
        let what = format!("{} scenario, N = {}", result.scenario, result.n);
        let delta_a: Vec<Vec<f64>> = result
            .configs
            .iter()
            .map(|m| m.vehicles.iter().map(|v| v.delta_a).collect())
            .collect();
        let delta_d: Vec<Vec<f64>> = result
            .configs
            .iter()
            .map(|m| m.vehicles.iter().map(|v| v.delta_d).collect())
            .collect();
        draw_grouped_panel(
            &root,
            &panels[0],
            result,
            &layout,
            (
                &format!("Comfort Δa(c,i) = max|a_i^ACC| − max|a_i^c| [m/s²], {what}"),
                "Δa(c,i) [m/s²]",
            ),
            &delta_a,
        )?;
        draw_grouped_panel(
            &root,
            &panels[1],
            result,
            &layout,
            (
                &format!("Safety Δd(c,i) = min g_i^c − min g_i^hom [m], {what}"),
                "Δd(c,i) [m]",
            ),
            &delta_d,
        )?;
        draw_eta_panel(
            &root,
            &panels[2],
            result,
            &layout,
            &format!("Efficiency η_c = L_max^ACC / L_max^c, {what}"),
        )?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Draws the study's SVG figure and writes it atomically to `path`: three stacked panels,
/// (1) Δa(c,i) per configuration as grouped bars, one per vehicle (legend V1, V2, …),
/// (2) Δd(c,i) likewise, (3) η_c per configuration with a reference line at η = 1
/// (collided configurations in red). The x axis carries the configuration strings,
/// rotated; the width grows with the number of configurations (1400 px for 27).
pub fn write_figure_svg(path: &Path, result: &StudyResult) -> Result<(), OutputError> {
    let svg = render_figure(result).map_err(|message| OutputError::Plot {
        path: path.to_path_buf(),
        message,
    })?;
    write_atomic(path, svg.as_bytes())
}

/// Writes `configs.csv` and `vehicles.csv` (all results concatenated, in order) and one
/// figure per result, `figure_<scenario>_n<N>.svg` (a repeated (scenario, N) gets a
/// `_2`, `_3`… suffix), into `dir`. Returns the written paths, CSVs first.
///
/// Both CSVs are formatted before anything is written, so a NaN leaves no files behind.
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
    for (name, text) in [(CONFIGS_FILE, configs), (VEHICLES_FILE, vehicles)] {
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

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use vehicles::Configuration;

    use super::*;
    use crate::metrics::{Baselines, RunSummary, VehicleSummary};
    use crate::platoon::scenario::ScenarioKind;

    fn metrics(
        config: &str,
        da: [f64; 2],
        dd: [f64; 2],
        eta: f64,
        collided: bool,
    ) -> ConfigMetrics {
        let config: Configuration = config.parse().unwrap();
        let vehicles: Vec<VehicleMetrics> = (1..config.len())
            .map(|i| VehicleMetrics {
                vehicle: i,
                controller: config.kind(i),
                delta_a: da[i - 1],
                delta_a_peak: -da[i - 1],
                delta_d: dd[i - 1],
                max_abs_acc: 2.5,
                min_gap: 10.0 + i as f64,
                comm: CommSummary {
                    beacons_lost: 3 * i as u64,
                    max_age_s: 0.09,
                    delta_rms: if config.kind(i) == vehicles::ControllerKind::Gsbl {
                        0.125
                    } else {
                        0.0
                    },
                    delta_max: if config.kind(i) == vehicles::ControllerKind::Gsbl {
                        1.5
                    } else {
                        0.0
                    },
                },
            })
            .collect();
        ConfigMetrics {
            scenario: ScenarioKind::Braking,
            delta_a: da[0].min(da[1]),
            delta_a_vehicle: if da[0] <= da[1] { 1 } else { 2 },
            delta_a_peak: (-da[0]).min(-da[1]),
            delta_a_peak_vehicle: if -da[0] <= -da[1] { 1 } else { 2 },
            delta_d: dd[0].min(dd[1]),
            delta_d_vehicle: if dd[0] <= dd[1] { 1 } else { 2 },
            eta,
            collided,
            vehicles,
            config,
        }
    }

    fn summary(config: &str) -> RunSummary {
        RunSummary {
            scenario: ScenarioKind::Braking,
            config: config.parse().unwrap(),
            vehicles: vec![
                VehicleSummary {
                    max_abs_acc: 1.0,
                    max_acc: 1.0,
                    min_gap: 10.0,
                };
                3
            ],
            max_total_gap: 60.0,
            collision: None,
            end_time_s: 10.0,
            steps: 1000,
            comm: Vec::new(),
        }
    }

    fn study() -> StudyResult {
        let configs = vec![
            metrics("-PL", [0.5, 1.0], [-1.0, -3.0], 61.0 / 20.0, false),
            metrics("-LP", [-0.25, 0.125], [2.0, 0.0], 1.5, false),
            metrics("-GG", [0.0, 0.75], [-7.5, 1.0], 0.8, true),
        ];
        let acc = summary("-AA");
        StudyResult {
            scenario: ScenarioKind::Braking,
            n: 3,
            configs,
            baselines: Baselines {
                acc: acc.clone(),
                homogeneous: BTreeMap::from([(vehicles::ControllerKind::Acc, acc)]),
            },
        }
    }

    /// A fresh, empty folder under the system temp dir.
    fn temp_folder(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "mixplat-report-{tag}-{}-{}",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn configs_csv_header_and_row() {
        let text = configs_csv(&study().configs).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "scenario,n,config,delta_a,delta_a_vehicle,delta_a_peak,delta_a_peak_vehicle,delta_d,delta_d_vehicle,eta,collided"
        );
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[1], "braking,3,-PL,0.5,1,-1,2,-3,2,3.05,false");
        assert_eq!(lines[2], "braking,3,-LP,-0.25,1,-0.125,2,0,2,1.5,false");
        assert_eq!(lines[3], "braking,3,-GG,0,1,-0.75,2,-7.5,1,0.8,true");
        assert_eq!(configs_csv(&[]).unwrap().lines().count(), 1);
    }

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
        assert_eq!(
            lines[5],
            "braking,3,-GG,1,G,0,-0,-7.5,2.5,11,3,0.09,0.125,1.5"
        );
        assert!(lines[6].starts_with("braking,3,-GG,2,G,"));
    }

    #[test]
    fn vehicles_rows_parse_back_exactly() {
        let rows = study().configs;
        let text = vehicles_csv(&rows).unwrap();
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let parsed: Vec<VehicleMetrics> = reader
            .records()
            .zip(rows.iter().flat_map(|m| m.vehicles.iter()))
            .map(|(r, v)| parse_vehicles_record(&r.unwrap(), v.vehicle).unwrap())
            .collect();
        let expected: Vec<VehicleMetrics> = rows.iter().flat_map(|m| m.vehicles.clone()).collect();
        assert_eq!(parsed, expected);
        // wrong vehicle, short rows and bad numbers are errors naming the problem
        let record =
            csv::StringRecord::from(text.lines().nth(1).unwrap().split(',').collect::<Vec<_>>());
        assert!(parse_vehicles_record(&record, 2)
            .unwrap_err()
            .contains("V1"));
        let short = csv::StringRecord::from(vec!["braking", "3", "-PL", "1"]);
        assert!(parse_vehicles_record(&short, 1)
            .unwrap_err()
            .contains("columns"));
        let mut fields: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        fields[12] = "x";
        let bad = csv::StringRecord::from(fields);
        assert!(parse_vehicles_record(&bad, 1)
            .unwrap_err()
            .contains("delta_rms"));
    }

    #[test]
    fn nan_and_infinity_are_errors_naming_the_column() {
        let mut rows = study().configs;
        rows[1].eta = f64::NAN;
        match configs_csv(&rows) {
            Err(OutputError::NotANumber {
                file,
                column,
                config,
            }) => {
                assert_eq!(
                    (file, column, config.as_str()),
                    ("configs.csv", "eta", "-LP")
                );
            }
            other => panic!("expected NotANumber, got {other:?}"),
        }
        let err = configs_csv(&rows).unwrap_err().to_string();
        assert!(
            err.contains("`eta`") && err.contains("configs.csv"),
            "{err}"
        );

        let mut rows = study().configs;
        rows[0].vehicles[1].min_gap = f64::NAN;
        match vehicles_csv(&rows) {
            Err(OutputError::NotANumber { file, column, .. }) => {
                assert_eq!((file, column), ("vehicles.csv", "min_gap"));
            }
            other => panic!("expected NotANumber, got {other:?}"),
        }

        let mut rows = study().configs;
        rows[2].vehicles[0].comm.delta_rms = f64::NAN;
        match vehicles_csv(&rows) {
            Err(OutputError::NotANumber { column, config, .. }) => {
                assert_eq!((column, config.as_str()), ("delta_rms", "-GG"));
            }
            other => panic!("expected NotANumber, got {other:?}"),
        }

        let mut rows = study().configs;
        rows[2].delta_d = f64::NEG_INFINITY;
        match configs_csv(&rows) {
            Err(OutputError::Infinite { column, .. }) => assert_eq!(column, "delta_d"),
            other => panic!("expected Infinite, got {other:?}"),
        }
    }

    #[test]
    fn write_atomic_creates_folders_and_leaves_no_temp_files() {
        let root = temp_folder("atomic");
        let dir = root.join("a").join("b");
        let path = dir.join("out.csv");
        write_atomic(&path, b"first\n").unwrap();
        write_atomic(&path, b"second\n").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "second\n");
        let names: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec!["out.csv".to_string()]);
        fs::remove_dir_all(&root).unwrap();
    }

    /// Whether `svg` has a `<text>` element reading exactly `label`.
    fn has_text(svg: &str, label: &str) -> bool {
        svg.contains(&format!("\n{label}\n</text>"))
    }

    #[test]
    fn svg_contains_every_configuration() {
        let result = study();
        let svg = render_figure(&result).unwrap();
        assert!(svg.starts_with("<svg"));
        for m in &result.configs {
            let label = m.config.to_string();
            // one label under each of the three panels
            assert_eq!(
                svg.matches(&format!("\n{label}\n</text>")).count(),
                3,
                "{label}"
            );
        }
        assert!(has_text(&svg, "V1") && has_text(&svg, "V2") && !has_text(&svg, "V3"));
        assert!(has_text(&svg, "collided"));
        assert!(svg.contains("braking scenario, N = 3"));
        assert!(svg.contains("[m/s²]") && svg.contains("[m]"));
    }

    #[test]
    fn svg_width_scales_with_the_number_of_configurations() {
        let mut result = study();
        let base = result.configs.clone();
        result.configs = (0..60).map(|i| base[i % 3].clone()).collect();
        let svg = render_figure(&result).unwrap();
        let width = Layout::new(60, 3).width;
        assert!(
            svg.starts_with(&format!("<svg width=\"{width}\"")),
            "{}",
            &svg[..80]
        );
        assert_eq!(svg.matches("\n-GG\n</text>").count(), 3 * 20);
        assert_eq!(Layout::new(27, 4).width, 1400);
        assert!(width > 1400);
        assert!(Layout::new(1000, 16).width > 1000 * 40);
    }

    #[test]
    fn figure_is_written_atomically() {
        let dir = temp_folder("figure");
        let path = dir.join("sub").join("figure.svg");
        write_figure_svg(&path, &study()).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_lists_configs_and_collisions() {
        let table = format_table(&study());
        assert!(table.starts_with("braking scenario, N = 3"));
        for c in ["-PL", "-LP", "-GG"] {
            assert!(table.contains(c), "{table}");
        }
        let collided: Vec<&str> = table.lines().filter(|l| l.contains("COLLIDED")).collect();
        assert!(collided.iter().any(|l| l.starts_with("-GG")), "{table}");
        assert!(!table
            .lines()
            .any(|l| l.starts_with("-PL") && l.contains("COLLIDED")));
        assert!(table.contains("0.500 (V1)"), "{table}");
        assert!(table.contains("3.050"), "{table}");
        assert!(table.contains("worst Δd(c): -GG"), "{table}");
        assert!(table.contains("best η: -PL"), "{table}");
    }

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
