//! The ring's figures: throughput against density, and volatility box plots.

use plotters::prelude::*;

use crate::ring::Composition;

const COMPOSITIONS: [&str; 6] = Composition::LABELS;
use crate::output::csv::runs::RunRow;
use crate::output::csv::volatility::VolatilityRow;
use crate::output::figure::tick_label;
use crate::output::{write_atomic, OutputError, PALETTE};

fn color(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Shade of the densities beyond a panel's first collision: a grey no series uses.
const COLLIDED_SHADE: RGBColor = RGBColor(120, 120, 120);

/// Font sizes, readable when a three-panel figure is scaled to one column of a paper.
const CAPTION_FONT: u32 = 26;
const AXIS_DESC_FONT: u32 = 20;
const TICK_FONT: u32 = 17;
const LEGEND_FONT: u32 = 17;

fn plot_err(path: &std::path::Path) -> impl Fn(String) -> OutputError + '_ {
    move |message| OutputError::Plot {
        path: path.to_path_buf(),
        message,
    }
}

/// The throughput figure: one panel per (N, R), throughput (mean over seeds, non-collided
/// runs) against density for every composition (eidm and acc in every panel), the
/// free-flow line (dashed, and dashed in the legend) and, from the first density where a
/// run of that panel collided on, a grey shaded region (its own legend entry). Written
/// atomically.
pub fn write_throughput_svg(
    path: &std::path::Path,
    rows: &[RunRow],
    panels: &[(usize, f64)],
) -> Result<(), OutputError> {
    write_atomic(path, throughput_svg(path, rows, panels)?.as_bytes())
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

/// The throughput figure of [`write_throughput_svg`], formatted (`path` names it in an
/// error).
pub fn throughput_svg(
    path: &std::path::Path,
    rows: &[RunRow],
    panels: &[(usize, f64)],
) -> Result<String, OutputError> {
    draw_throughput(rows, panels).map_err(plot_err(path))
}

fn draw_throughput(rows: &[RunRow], panels: &[(usize, f64)]) -> Result<String, String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let mut svg = String::new();
    {
        let width = 640 * panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 500)).into_drawing_area();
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
                .caption(format!("N = {n}, R = {r}"), ("sans-serif", CAPTION_FONT))
                .margin(14)
                .x_label_area_size(52)
                .y_label_area_size(78)
                .build_cartesian_2d(0.0..x_max, 0.0..y_max)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .x_desc("density D [veh/km]")
                .y_desc("throughput [veh/h]")
                .x_label_formatter(&tick_label)
                .y_label_formatter(&tick_label)
                .label_style(("sans-serif", TICK_FONT))
                .axis_desc_style(("sans-serif", AXIS_DESC_FONT))
                .light_line_style(BLACK.mix(0.04))
                .draw()
                .map_err(|x| e(&x))?;
            let first_collision = panel
                .iter()
                .filter(|r| r.collided)
                .map(|r| r.density)
                .min_by(f64::total_cmp);
            if let Some(d) = first_collision {
                chart
                    .draw_series([Rectangle::new(
                        [(d, 0.0), (x_max, y_max)],
                        COLLIDED_SHADE.mix(0.25).filled(),
                    )])
                    .map_err(|x| e(&x))?
                    .label("a run collided")
                    .legend(|(x, y)| {
                        Rectangle::new(
                            [(x, y - 6), (x + 18, y + 6)],
                            COLLIDED_SHADE.mix(0.25).filled(),
                        )
                    });
            }
            let ff = mean_by_density(&panel, |r| Some(r.free_flow_vph));
            chart
                .draw_series(DashedLineSeries::new(ff, 6, 4, BLACK.stroke_width(1)))
                .map_err(|x| e(&x))?
                .label("free flow")
                .legend(|(x, y)| {
                    // dashed as the line is: two dashes
                    EmptyElement::at((x, y))
                        + PathElement::new([(0, 0), (7, 0)], BLACK)
                        + PathElement::new([(11, 0), (18, 0)], BLACK)
                });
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
                        // a line with its marker, as drawn
                        EmptyElement::at((x, y))
                            + PathElement::new([(0, 0), (18, 0)], c.stroke_width(2))
                            + Circle::new((9, 0), 3, c.filled())
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(|x| e(&x))?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font(("sans-serif", LEGEND_FONT))
                .background_style(WHITE.mix(0.9))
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

/// Box plots of volatility: one panel per density (titled with the density and the
/// platoons' N and R), one labelled box per composition. Written atomically.
pub fn write_volatility_svg(
    path: &std::path::Path,
    rows: &[VolatilityRow],
) -> Result<(), OutputError> {
    write_atomic(path, volatility_svg(path, rows)?.as_bytes())
}

/// `, N = 8, R = 0.5` when the platoon rows share one shape, else nothing.
fn platoon_shape(rows: &[VolatilityRow]) -> String {
    let mut shapes: Vec<(usize, f64)> = rows.iter().filter_map(|r| Some((r.n?, r.r?))).collect();
    shapes.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    shapes.dedup();
    match shapes[..] {
        [(n, r)] => format!(", N = {n}, R = {}", tick_label(&r)),
        _ => String::new(),
    }
}

/// The volatility figure of [`write_volatility_svg`], formatted (`path` names it in an
/// error).
pub fn volatility_svg(
    path: &std::path::Path,
    rows: &[VolatilityRow],
) -> Result<String, OutputError> {
    draw_volatility(rows).map_err(plot_err(path))
}

fn draw_volatility(rows: &[VolatilityRow]) -> Result<String, String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let mut ds: Vec<f64> = rows.iter().map(|r| r.density).collect();
    ds.sort_by(f64::total_cmp);
    ds.dedup();
    let shape = platoon_shape(rows);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (600 * ds.len().max(1) as u32, 480))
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
                .caption(
                    format!("D = {} veh/km{shape}", tick_label(&d)),
                    ("sans-serif", CAPTION_FONT),
                )
                .margin(14)
                .x_label_area_size(52)
                .y_label_area_size(78)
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
                .y_label_formatter(&tick_label)
                .label_style(("sans-serif", TICK_FONT))
                .axis_desc_style(("sans-serif", AXIS_DESC_FONT))
                .x_desc("composition")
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
        let svg = draw_throughput(&rows, &[(8, 0.5)]).unwrap();
        assert!(svg.contains("N = 8, R = 0.5"));
    }

    #[test]
    fn collisions_shade_the_densities_beyond_the_first_one() {
        let mut rows = crate::output::fixtures::run_rows();
        for r in &mut rows {
            r.collided = false;
        }
        let clean = draw_throughput(&rows, &[(8, 0.5)]).unwrap();
        assert!(!clean.contains("a run collided"));
        let first = rows.iter().map(|r| r.density).fold(f64::INFINITY, f64::min);
        for r in rows.iter_mut().filter(|r| r.density == first) {
            r.collided = true;
            r.throughput_vph = None;
        }
        let svg = draw_throughput(&rows, &[(8, 0.5)]).unwrap();
        assert!(svg.contains("a run collided"));
        // the shade is a grey no series uses
        let shade = format!(
            "#{:02X}{:02X}{:02X}",
            COLLIDED_SHADE.0, COLLIDED_SHADE.1, COLLIDED_SHADE.2
        );
        assert!(
            svg.to_uppercase().contains(&shade),
            "no {shade} in the figure"
        );
        assert!(!PALETTE.contains(&COLLIDED_SHADE));
    }
}
