//! The ring's figures: throughput against density, and volatility box plots.

use plotters::prelude::*;

use crate::ring::Composition;

const COMPOSITIONS: [&str; 6] = Composition::LABELS;
use crate::output::csv::runs::RunRow;
use crate::output::csv::volatility::VolatilityRow;
use crate::output::{write_atomic, OutputError, PALETTE};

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
    write_atomic(path, svg.as_bytes())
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
    write_atomic(path, svg.as_bytes())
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
    fn throughput_panels_are_captioned_by_n_and_r() {
        let rows = crate::output::fixtures::run_rows();
        let svg = throughput_svg(&rows, &[(8, 0.5)]).unwrap();
        assert!(svg.contains("N = 8, R = 0.5"));
    }
}
