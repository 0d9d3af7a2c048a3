//! Ring outputs (SPEC §8): `runs.csv`, `volatility.csv` and the two figures.
//!
//! CSV numbers use Rust's shortest round-trip `f64` formatting; optional values (n and r
//! of eidm/acc, throughput and mean speed of a collided run, collision time of a clean
//! run) are empty cells, never NaN.

use std::fmt::Write as _;

use plotters::prelude::*;

use crate::campaign::ring::COMPOSITION_LABELS as COMPOSITIONS;
use crate::output::{OutputError, PALETTE};
use crate::ring::{Composition, RingOutcome};

/// Header of `runs.csv`.
pub const RUNS_HEADER: &str = "composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh";
/// Header of `volatility.csv`.
pub const VOLATILITY_HEADER: &str = "composition,n,r,density,seed,vehicle,kind,volatility";

/// One `runs.csv` row.
#[derive(Debug, Clone, PartialEq)]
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
    /// Collision instant \[s\].
    pub collision_time_s: Option<f64>,
    /// Mean speed [km/h] (`None`: collided).
    pub mean_speed_kmh: Option<f64>,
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
            collision_time_s: o.collision.map(|c| c.time_s),
            mean_speed_kmh: o.mean_speed_kmh,
        }
    }

    /// The (composition, n, r, density, seed) key as CSV cells.
    pub fn key(&self) -> String {
        key_cells(&self.composition, self.n, self.r, self.density, self.seed)
    }
}

fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

fn finite(v: f64, column: &'static str, file: &'static str, key: &str) -> Result<f64, OutputError> {
    if v.is_nan() {
        Err(OutputError::NotANumber {
            file,
            column,
            config: key.to_owned(),
        })
    } else if v.is_infinite() {
        Err(OutputError::Infinite {
            file,
            column,
            config: key.to_owned(),
        })
    } else {
        Ok(v)
    }
}

/// `composition,n,r,density,seed` cells.
pub fn key_cells(
    composition: &str,
    n: Option<usize>,
    r: Option<f64>,
    density: f64,
    seed: u64,
) -> String {
    format!("{composition},{},{},{density},{seed}", opt(n), opt(r))
}

/// `runs.csv` lines of `rows` (no header).
pub fn runs_lines(rows: &[RunRow]) -> Result<String, OutputError> {
    let mut out = String::new();
    for row in rows {
        let key = row.key();
        let f = |v: Option<f64>, c: &'static str| -> Result<String, OutputError> {
            Ok(match v {
                Some(x) => finite(x, c, "runs.csv", &key)?.to_string(),
                None => String::new(),
            })
        };
        let _ = writeln!(
            out,
            "{key},{},{},{},{},{}",
            f(row.throughput_vph, "throughput_vph")?,
            finite(row.free_flow_vph, "free_flow_vph", "runs.csv", &key)?,
            row.collided,
            f(row.collision_time_s, "collision_time_s")?,
            f(row.mean_speed_kmh, "mean_speed_kmh")?,
        );
    }
    Ok(out)
}

/// The rows as the aligned table `mixplat` and the `ring_throughput` example print: one
/// line per run (`q` and `v` empty and `COLLIDED` appended for a collided run), header
/// first.
///
/// ```text
///  comp    n     r      D  seed  q [veh/h]  free flow v [km/h]
///     P    4  0.25     30     1       3360       3413    112.0
/// ```
pub fn format_runs_table(rows: &[RunRow]) -> String {
    let mut out = format!(
        "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10} {:>8}\n",
        "comp", "n", "r", "D", "seed", "q [veh/h]", "free flow", "v [km/h]"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10.0} {:>8}{}",
            r.composition,
            opt(r.n),
            opt(r.r),
            r.density,
            r.seed,
            opt(r.throughput_vph.map(|x| format!("{x:.0}"))),
            r.free_flow_vph,
            opt(r.mean_speed_kmh.map(|x| format!("{x:.1}"))),
            if r.collided { "  COLLIDED" } else { "" }
        );
    }
    out
}

/// `volatility.csv` lines of one run (no header): one per vehicle with a volatility; none
/// for a collided run (SPEC §7: collided runs are excluded from the statistics; `runs.csv`
/// counts them).
pub fn volatility_lines(
    composition: &Composition,
    density: f64,
    seed: u64,
    o: &RingOutcome,
) -> String {
    let shape = composition.platoon_shape();
    let key = key_cells(
        composition.label(),
        shape.map(|s| s.0),
        shape.map(|s| s.1),
        density,
        seed,
    );
    let mut out = String::new();
    if o.collision.is_some() {
        return out;
    }
    for v in &o.vehicles {
        if let Some(x) = v.volatility.filter(|x| x.is_finite()) {
            let _ = writeln!(out, "{key},{},{},{x}", v.id.index(), v.kind.letter());
        }
    }
    out
}

fn cell<T: std::str::FromStr>(cells: &[&str], i: usize) -> Result<Option<T>, String> {
    let c = cells.get(i).ok_or_else(|| format!("missing column {i}"))?;
    if c.is_empty() {
        Ok(None)
    } else {
        c.parse()
            .map(Some)
            .map_err(|_| format!("bad cell `{c}` in column {i}"))
    }
}

/// Parses `runs.csv` lines (header lines are skipped).
pub fn parse_runs(text: &str) -> Result<Vec<RunRow>, String> {
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.is_empty() && *l != RUNS_HEADER) {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 10 {
            return Err(format!("expected 10 cells: `{line}`"));
        }
        let need = |v: Option<f64>| v.ok_or_else(|| format!("empty required cell: `{line}`"));
        rows.push(RunRow {
            composition: c[0].to_owned(),
            n: cell(&c, 1)?,
            r: cell(&c, 2)?,
            density: need(cell(&c, 3)?)?,
            seed: cell(&c, 4)?.ok_or("empty seed")?,
            throughput_vph: cell(&c, 5)?,
            free_flow_vph: need(cell(&c, 6)?)?,
            collided: cell(&c, 7)?.ok_or("empty collided")?,
            collision_time_s: cell(&c, 8)?,
            mean_speed_kmh: cell(&c, 9)?,
        });
    }
    Ok(rows)
}

/// One `volatility.csv` row, parsed back (for the box plots).
#[derive(Debug, Clone, PartialEq)]
pub struct VolatilityRow {
    /// Composition label.
    pub composition: String,
    /// Density D [veh/km].
    pub density: f64,
    /// Vehicle index.
    pub vehicle: usize,
    /// Kind letter.
    pub kind: char,
    /// ξ.
    pub volatility: f64,
}

/// Parses `volatility.csv` lines (header lines are skipped).
pub fn parse_volatility(text: &str) -> Result<Vec<VolatilityRow>, String> {
    let mut rows = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.is_empty() && *l != VOLATILITY_HEADER)
    {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 8 {
            return Err(format!("expected 8 cells: `{line}`"));
        }
        rows.push(VolatilityRow {
            composition: c[0].to_owned(),
            density: cell(&c, 3)?.ok_or("empty density")?,
            vehicle: cell(&c, 5)?.ok_or("empty vehicle")?,
            kind: cell(&c, 6)?.ok_or("empty kind")?,
            volatility: cell(&c, 7)?.ok_or("empty volatility")?,
        });
    }
    Ok(rows)
}

fn color(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

fn plot_err(path: &std::path::Path) -> impl Fn(String) -> OutputError + '_ {
    move |message| OutputError::Plot {
        path: path.to_path_buf(),
        message,
    }
}

/// The throughput figure: one panel per (N, R), throughput (mean over seeds, non-collided
/// runs) against density for every composition (eidm and acc in every panel), the
/// free-flow line (dashed) and a vertical red mark at every density where a run of that
/// panel collided. Written atomically.
pub fn write_throughput_svg(
    path: &std::path::Path,
    rows: &[RunRow],
    panels: &[(usize, f64)],
) -> Result<(), OutputError> {
    let svg = throughput_svg(rows, panels).map_err(plot_err(path))?;
    crate::output::write_atomic(path, svg.as_bytes())
}

fn mean_by_density(rows: &[&RunRow], value: impl Fn(&RunRow) -> Option<f64>) -> Vec<(f64, f64)> {
    let mut ds: Vec<f64> = rows.iter().map(|r| r.density).collect();
    ds.sort_by(f64::total_cmp);
    ds.dedup();
    ds.into_iter()
        .filter_map(|d| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| r.density == d)
                .filter_map(|r| value(r))
                .collect();
            (!v.is_empty()).then(|| (d, v.iter().sum::<f64>() / v.len() as f64))
        })
        .collect()
}

fn throughput_svg(rows: &[RunRow], panels: &[(usize, f64)]) -> Result<String, String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let mut svg = String::new();
    {
        let width = 620 * panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        let x_max = rows.iter().map(|r| r.density).fold(10.0, f64::max) * 1.05;
        let y_max = rows
            .iter()
            .flat_map(|r| [r.throughput_vph.unwrap_or(0.0), r.free_flow_vph])
            .fold(1000.0, f64::max)
            * 1.05;
        for (area, &(n, r)) in areas.iter().zip(panels) {
            let in_panel = |row: &&RunRow| {
                row.n.is_none() || (row.n == Some(n) && row.r.is_some_and(|x| (x - r).abs() < 1e-9))
            };
            let panel: Vec<&RunRow> = rows.iter().filter(in_panel).collect();
            let mut chart = ChartBuilder::on(area)
                .caption(format!("N = {n}, R = {r}"), ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..x_max, 0.0..y_max)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("density D [veh/km]")
                .y_desc("throughput [veh/h]")
                .draw()
                .map_err(|x| e(&x))?;
            for d in panel.iter().filter(|r| r.collided).map(|r| r.density) {
                chart
                    .draw_series(LineSeries::new([(d, 0.0), (d, y_max)], RED.stroke_width(1)))
                    .map_err(|x| e(&x))?;
            }
            let ff = mean_by_density(&panel, |r| Some(r.free_flow_vph));
            chart
                .draw_series(DashedLineSeries::new(ff, 6, 4, BLACK.stroke_width(1)))
                .map_err(|x| e(&x))?
                .label("free flow")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
            for (k, comp) in COMPOSITIONS.iter().enumerate() {
                let of: Vec<&RunRow> = panel
                    .iter()
                    .copied()
                    .filter(|r| r.composition == *comp)
                    .collect();
                if of.is_empty() {
                    continue;
                }
                let pts = mean_by_density(&of, |r| r.throughput_vph);
                let c = color(k);
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(|x| e(&x))?
                    .label(*comp)
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(|x| e(&x))?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|x| e(&x))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

/// Quartiles and whiskers (1.5 IQR, clipped to the data) of a sample.
fn box_stats(mut v: Vec<f64>) -> Option<[f64; 5]> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let x = p * (v.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
    };
    let (q1, q2, q3) = (q(0.25), q(0.5), q(0.75));
    let iqr = q3 - q1;
    let lo = v
        .iter()
        .copied()
        .find(|&x| x >= q1 - 1.5 * iqr)
        .unwrap_or(q1);
    let hi = v
        .iter()
        .rev()
        .copied()
        .find(|&x| x <= q3 + 1.5 * iqr)
        .unwrap_or(q3);
    Some([lo, q1, q2, q3, hi])
}

/// Box plots of volatility: one panel per density, one box per composition. Written
/// atomically.
pub fn write_volatility_svg(
    path: &std::path::Path,
    rows: &[VolatilityRow],
) -> Result<(), OutputError> {
    let svg = volatility_svg(rows).map_err(plot_err(path))?;
    crate::output::write_atomic(path, svg.as_bytes())
}

fn volatility_svg(rows: &[VolatilityRow]) -> Result<String, String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let mut ds: Vec<f64> = rows.iter().map(|r| r.density).collect();
    ds.sort_by(f64::total_cmp);
    ds.dedup();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (560 * ds.len().max(1) as u32, 460))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let areas = root.split_evenly((1, ds.len().max(1)));
        for (area, &d) in areas.iter().zip(&ds) {
            let stats: Vec<(usize, [f64; 5])> = COMPOSITIONS
                .iter()
                .enumerate()
                .filter_map(|(k, c)| {
                    let v: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.density == d && r.composition == *c)
                        .map(|r| r.volatility)
                        .collect();
                    box_stats(v).map(|s| (k, s))
                })
                .collect();
            let y_max = stats.iter().map(|s| s.1[4]).fold(0.01, f64::max) * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(format!("D = {d} veh/km"), ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(-0.5..5.5, 0.0..y_max)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(6)
                .x_label_formatter(&|x: &f64| {
                    let k = x.round();
                    if (*x - k).abs() < 1e-6 && (0.0..6.0).contains(&k) {
                        COMPOSITIONS[k as usize].to_owned()
                    } else {
                        String::new()
                    }
                })
                .y_desc("volatility σ/|mean| of speed")
                .draw()
                .map_err(|x| e(&x))?;
            for (k, [lo, q1, q2, q3, hi]) in stats {
                let x = k as f64;
                let c = color(k);
                chart
                    .draw_series([Rectangle::new(
                        [(x - 0.3, q1), (x + 0.3, q3)],
                        c.mix(0.4).filled(),
                    )])
                    .map_err(|x| e(&x))?;
                chart
                    .draw_series([Rectangle::new(
                        [(x - 0.3, q1), (x + 0.3, q3)],
                        c.stroke_width(1),
                    )])
                    .map_err(|x| e(&x))?;
                for seg in [
                    [(x - 0.3, q2), (x + 0.3, q2)],
                    [(x, lo), (x, q1)],
                    [(x, q3), (x, hi)],
                    [(x - 0.15, lo), (x + 0.15, lo)],
                    [(x - 0.15, hi), (x + 0.15, hi)],
                ] {
                    chart
                        .draw_series(LineSeries::new(seg, c.stroke_width(2)))
                        .map_err(|x| e(&x))?;
                }
            }
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_rows_round_trip_with_empty_cells() {
        let rows = vec![
            RunRow {
                composition: "acc".into(),
                n: None,
                r: None,
                density: 20.0,
                seed: 3,
                throughput_vph: Some(2266.5),
                free_flow_vph: 2301.0,
                collided: false,
                collision_time_s: None,
                mean_speed_kmh: Some(113.5),
            },
            RunRow {
                composition: "P".into(),
                n: Some(8),
                r: Some(0.5),
                density: 60.0,
                seed: 1,
                throughput_vph: None,
                free_flow_vph: 6900.0,
                collided: true,
                collision_time_s: Some(12.5),
                mean_speed_kmh: None,
            },
        ];
        let text = format!("{RUNS_HEADER}\n{}", runs_lines(&rows).unwrap());
        assert!(text.contains("acc,,,20,3,2266.5,2301,false,,113.5"));
        assert_eq!(parse_runs(&text).unwrap(), rows);
        let svg = throughput_svg(&rows, &[(8, 0.5)]).unwrap();
        assert!(svg.contains("N = 8, R = 0.5"));
        assert_eq!(
            format_runs_table(&rows),
            " comp    n     r      D  seed  q [veh/h]  free flow v [km/h]\n  \
             acc                20     3       2266       2301    113.5\n    \
               P    8   0.5     60     1                  6900           COLLIDED\n"
        );
    }

    #[test]
    fn nan_is_refused() {
        let row = RunRow {
            composition: "acc".into(),
            n: None,
            r: None,
            density: 20.0,
            seed: 3,
            throughput_vph: Some(f64::NAN),
            free_flow_vph: 2301.0,
            collided: false,
            collision_time_s: None,
            mean_speed_kmh: None,
        };
        assert!(matches!(
            runs_lines(&[row]),
            Err(OutputError::NotANumber {
                column: "throughput_vph",
                ..
            })
        ));
    }
}
