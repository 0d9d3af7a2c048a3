//! SVG figures: the study's three-panel figure here, the ring's in [`ring`].

#[cfg(feature = "files")]
pub mod ring;

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::output::{write_atomic, OutputError};
use crate::platoon::study::StudyResult;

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

/// A tick label without float noise or a pointless `.0`: `20000`, `0.05`, `0.3` (at most
/// six decimals, trailing zeros dropped; every figure's axes use it).
pub(crate) fn tick_label(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    text.to_owned()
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
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .margin_right(LEGEND_WIDTH)
        .x_label_area_size(layout.label_area)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..(k.max(1) as f64 - 0.5), y_range)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(WHITE.mix(0.0))
        .x_labels(0)
        .y_label_formatter(&tick_label)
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

/// The shade of a collided configuration's column (every metric undefined).
fn collided_shade() -> RGBAColor {
    RED.mix(0.18)
}

/// Shades the whole column of every collided configuration (it has no value to draw,
/// docs/model.md, *Metrics of a collided run*) and names the shade in `legend`.
fn shade_collided(
    chart: &mut Chart<'_, '_>,
    result: &StudyResult,
    legend: &mut Vec<(String, Mark)>,
) -> Result<(), String> {
    let (y0, y1) = (chart.y_range().start, chart.y_range().end);
    let columns: Vec<f64> = (0..result.configs.len())
        .filter(|&j| result.configs[j].collided)
        .map(|j| j as f64)
        .collect();
    if columns.is_empty() {
        return Ok(());
    }
    chart
        .draw_series(
            columns.iter().map(|&x| {
                Rectangle::new([(x - 0.45, y0), (x + 0.45, y1)], collided_shade().filled())
            }),
        )
        .map_err(plot_err)?;
    // and says so at the top of the column
    let label = TextStyle::from(("sans-serif", 15).into_font())
        .pos(Pos::new(HPos::Center, VPos::Top))
        .color(&RED);
    chart
        .draw_series(
            columns
                .iter()
                .map(|&x| Text::new("COLLIDED", (x, y1), label.clone())),
        )
        .map_err(plot_err)?;
    legend.push((
        "collided (no value)".to_string(),
        Mark::Bar(collided_shade()),
    ));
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
    let mut legend = Vec::with_capacity(followers + 1);
    shade_collided(&mut chart, result, &mut legend)?;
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

/// The η panel: one bar per configuration (collided ones shaded, without a bar),
/// reference line at 1.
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
    let mut legend = Vec::with_capacity(3);
    shade_collided(&mut chart, result, &mut legend)?;
    chart
        .draw_series(
            result
                .configs
                .iter()
                .enumerate()
                .filter(|(_, m)| m.eta.is_finite())
                .map(|(j, m)| {
                    Rectangle::new(
                        [(j as f64 - 0.35, 0.0), (j as f64 + 0.35, m.eta)],
                        ok.filled(),
                    )
                }),
        )
        .map_err(plot_err)?;
    draw_hline(&mut chart, 0.0, 1)?;
    draw_hline(&mut chart, 1.0, 2)?;
    legend.insert(0, ("η_c".to_string(), Mark::Bar(ok)));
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
        let what = format!("{}, N = {}", result.manoeuvre(), result.n);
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
/// (a collided configuration's column shaded in all three, without bars: its metrics are
/// undefined). The x axis carries the configuration strings,
/// rotated; the width grows with the number of configurations (1400 px for 27).
pub fn write_figure_svg(path: &Path, result: &StudyResult) -> Result<(), OutputError> {
    let svg = render_figure(result).map_err(|message| OutputError::Plot {
        path: path.to_path_buf(),
        message,
    })?;
    write_atomic(path, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use std::fs;

    use super::*;
    use crate::output::fixtures::{study, temp_folder};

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
        assert!(has_text(&svg, "collided (no value)"));
        // -GG collided: its column says so in each of the three panels
        assert_eq!(svg.matches("\nCOLLIDED\n</text>").count(), 3);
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
    fn tick_labels_have_no_float_noise() {
        assert_eq!(tick_label(&20000.0), "20000");
        assert_eq!(tick_label(&0.0), "0");
        assert_eq!(tick_label(&-1e-12), "0");
        assert_eq!(tick_label(&(0.1 + 0.2)), "0.3");
        assert_eq!(tick_label(&0.05), "0.05");
        assert_eq!(tick_label(&1.5), "1.5");
    }

    #[test]
    fn a_custom_leader_profile_is_not_titled_by_the_scenario() {
        let mut result = study();
        assert_eq!(result.manoeuvre(), "braking scenario");
        result.custom_leader = true;
        let svg = render_figure(&result).unwrap();
        assert!(svg.contains("custom leader profile, N = 3"));
        assert!(!svg.contains("braking scenario"));
    }
}
