//! PNG/SVG plots with plotters. Text needs a TrueType font: the first of a few system paths
//! (DejaVu Sans on Debian) is registered at start; without one, plots are drawn unlabelled.

use anyhow::{Context, anyhow};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers a system font once; returns whether text can be drawn.
pub fn fonts() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// One line of a line chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Optional ±band (same x as `points`).
    pub band: Option<Vec<(f64, f64)>>,
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let pts = series.iter().flat_map(|s| s.points.iter().copied());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    for s in series {
        if let Some(b) = &s.band {
            for &(lo, hi) in b {
                y0 = y0.min(lo);
                y1 = y1.max(hi);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = (y1 - y0) * 0.05;
    ((x0, x1), (y0 - pad, y1 + pad))
}

/// Draws a line chart to `path` (`.png` or `.svg`).
pub fn line_chart(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> anyhow::Result<()> {
    let text = fonts();
    let svg = path.extension().is_some_and(|e| e == "svg");
    if svg {
        draw_lines(SVGBackend::new(path, (900, 560)).into_drawing_area(), text, title, x_label, y_label, series)
    } else {
        draw_lines(BitMapBackend::new(path, (900, 560)).into_drawing_area(), text, title, x_label, y_label, series)
    }
    .with_context(|| format!("drawing {}", path.display()))
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let ((x0, x1), (y0, y1)) = bounds(series);
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15).x_label_area_size(if text { 40 } else { 5 }).y_label_area_size(if text { 60 } else { 5 });
    if text {
        builder.caption(title, ("sans-serif", 22));
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc(x_label).y_desc(y_label);
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(err)?;
    for (i, s) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        if let Some(band) = &s.band {
            let poly: Vec<(f64, f64)> = s
                .points
                .iter()
                .zip(band)
                .map(|(p, b)| (p.0, b.1))
                .chain(s.points.iter().zip(band).rev().map(|(p, b)| (p.0, b.0)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(poly, color.mix(0.15).filled()))).map_err(err)?;
        }
        let drawn = chart.draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2))).map_err(err)?;
        if text {
            drawn.label(s.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    if text {
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// A grid of heatmap panels (rows × columns), each a `height × width` array with values in
/// [0, 1] (row 0 of a panel is drawn at the bottom), with row and column labels.
pub fn heatmaps(
    path: &Path,
    title: &str,
    row_labels: &[String],
    col_labels: &[String],
    panels: &[Vec<Vec<f64>>],
) -> anyhow::Result<()> {
    let text = fonts();
    let (rows, cols) = (row_labels.len(), col_labels.len());
    let cell = 24u32;
    let (ph, pw) = (
        panels.first().map_or(1, |p| p.len()) as u32,
        panels.first().and_then(|p| p.first()).map_or(1, |r| r.len()) as u32,
    );
    let (left, top) = (130u32, 60u32);
    let width = left + cols as u32 * (pw * cell + 12) + 10;
    let height = top + rows as u32 * (ph * cell + 12) + 10;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("drawing {}: {e:?}", path.display());
    root.fill(&WHITE).map_err(err)?;
    if text {
        root.draw_text(title, &("sans-serif", 18).into_text_style(&root), (10, 8)).map_err(err)?;
    }
    for (r, row_label) in row_labels.iter().enumerate() {
        for (c, col_label) in col_labels.iter().enumerate() {
            let Some(panel) = panels.get(r * cols + c) else { continue };
            let (ox, oy) = (left + c as u32 * (pw * cell + 12), top + r as u32 * (ph * cell + 12));
            for (y, row) in panel.iter().enumerate() {
                for (x, &v) in row.iter().enumerate() {
                    let shade = (255.0 * (1.0 - v.clamp(0.0, 1.0))) as u8;
                    let x0 = (ox + x as u32 * cell) as i32;
                    let y0 = (oy + (ph - 1 - y as u32) * cell) as i32;
                    root.draw(&Rectangle::new(
                        [(x0, y0), (x0 + cell as i32, y0 + cell as i32)],
                        RGBColor(shade, shade, 255).filled(),
                    ))
                    .map_err(err)?;
                }
            }
            if text && r == 0 {
                root.draw_text(col_label, &("sans-serif", 14).into_text_style(&root), (ox as i32, top as i32 - 20))
                    .map_err(err)?;
            }
        }
        if text {
            let y = (top + r as u32 * (ph * cell + 12) + ph * cell / 2) as i32;
            root.draw_text(row_label, &("sans-serif", 14).into_text_style(&root), (8, y)).map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Lines (trajectories: walker, box) each starting at a filled circle, plus marked points
/// (targets, triangles), equal axes.
pub fn scatter_and_line(path: &Path, title: &str, lines: &[Series], points: &[(f64, f64)]) -> anyhow::Result<()> {
    let text = fonts();
    let root = BitMapBackend::new(path, (640, 640)).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| anyhow!("drawing {}: {e:?}", path.display());
    root.fill(&WHITE).map_err(err)?;
    let all: Vec<(f64, f64)> = lines.iter().flat_map(|l| &l.points).chain(points).copied().collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in &all {
        lo = lo.min(x.min(*y));
        hi = hi.max(x.max(*y));
    }
    if !lo.is_finite() || hi <= lo {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = (hi - lo) * 0.1 + 0.5;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15).x_label_area_size(if text { 35 } else { 5 }).y_label_area_size(if text { 45 } else { 5 });
    if text {
        builder.caption(title, ("sans-serif", 20));
    }
    let mut chart = builder.build_cartesian_2d(lo - pad..hi + pad, lo - pad..hi + pad).map_err(err)?;
    let mut mesh = chart.configure_mesh();
    if !text {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(err)?;
    let colours = [BLUE, RGBColor(230, 120, 0), MAGENTA];
    for (line, colour) in lines.iter().zip(colours.iter().cycle()) {
        chart.draw_series(LineSeries::new(line.points.iter().copied(), colour.stroke_width(2))).map_err(err)?;
        if let Some(&start) = line.points.first() {
            chart.draw_series(std::iter::once(Circle::new(start, 6, colour.filled()))).map_err(err)?;
        }
    }
    chart.draw_series(points.iter().map(|&p| TriangleMarker::new(p, 9, GREEN.filled()))).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One arm's lines in a panel of [`panel_figure`]: a thin line per seed and a bold summary line.
pub struct ArmLines {
    /// Legend label.
    pub label: String,
    /// One thin line per seed.
    pub seeds: Vec<Vec<(f64, f64)>>,
    /// The bold line (the interquartile mean over seeds).
    pub summary: Vec<(f64, f64)>,
    /// Draw the bold line dashed: a reference, not an arm (a default's chance line).
    pub dashed: bool,
}

/// One panel of [`panel_figure`]: its y label and its lines (an arm's label names it, and gives
/// it the same colour, in every panel).
pub struct Panel {
    /// What the y axis shows.
    pub y_label: String,
    /// Arms.
    pub arms: Vec<ArmLines>,
}

/// Distinct colours for up to ten lines (Tableau 10), then plotters' palette.
fn arm_colour(i: usize) -> RGBColor {
    const TABLEAU: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    TABLEAU.get(i).copied().unwrap_or_else(|| {
        let c = Palette99::pick(i).to_rgba();
        RGBColor(c.0, c.1, c.2)
    })
}

pub use infoasym::report::steps_label;

/// Panels side by side over a shared x axis of env steps (ticks 0, 50k, 100k, …), each arm a
/// colour: thin lines per seed, a bold line for the summary; the legend in a column of its own
/// to the right of the panels, never over a curve. `.png` or `.svg` by the path's extension.
/// A panel with no finite value to draw (the KL of arms that have no default) is left out rather
/// than drawn as an empty frame with a meaningless axis.
pub fn panel_figure(path: &Path, title: &str, panels: &[Panel]) -> anyhow::Result<()> {
    let drawn: Vec<&Panel> = panels.iter().filter(|p| has_finite_value(p)).collect();
    let panels: Vec<&Panel> = if drawn.is_empty() { panels.iter().collect() } else { drawn };
    let panels = panels.as_slice();
    let text = fonts();
    // The legend column is as wide as its longest label needs (about 8 px a character at 15 px);
    // as tall as the figure, it holds the labels of every panel.
    let longest = panels.iter().flat_map(|p| p.arms.iter().map(|a| a.label.chars().count())).max().unwrap_or(0);
    let legend = 230.max(60 + 8 * longest as u32);
    let width = 420 * panels.len().max(1) as u32 + legend;
    let svg = path.extension().is_some_and(|e| e == "svg");
    if svg {
        draw_panels(SVGBackend::new(path, (width, 460)).into_drawing_area(), text, title, panels, legend)
    } else {
        draw_panels(BitMapBackend::new(path, (width, 460)).into_drawing_area(), text, title, panels, legend)
    }
    .with_context(|| format!("drawing {}", path.display()))
}

/// Every point of a panel's lines, seeds and summaries alike.
fn points(panel: &Panel) -> impl Iterator<Item = (f64, f64)> + '_ {
    panel.arms.iter().flat_map(|a| a.seeds.iter().flatten().chain(&a.summary)).copied()
}

/// Whether any line of the panel has a point with a finite y.
fn has_finite_value(panel: &Panel) -> bool {
    points(panel).any(|p| p.1.is_finite())
}

fn draw_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
    title: &str,
    panels: &[&Panel],
    legend_width: u32,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = if text { root.titled(title, ("sans-serif", 22)).map_err(err)? } else { root };
    let (w, _) = root.dim_in_pixel();
    let (plots, legend) = root.split_horizontally(w.saturating_sub(legend_width));
    let areas = plots.split_evenly((1, panels.len().max(1)));
    // One legend for every panel: each label once, in order of first appearance, and a line's
    // colour is its label's place there, so a label has one colour in every panel and a panel
    // of other quantities (an entropy beside marginals) never borrows another's colours.
    let mut labels: Vec<(String, bool)> = Vec::new();
    for arm in panels.iter().flat_map(|p| &p.arms) {
        if !labels.iter().any(|(l, _)| *l == arm.label) {
            labels.push((arm.label.clone(), arm.dashed));
        }
    }
    let colour_of = |label: &str| arm_colour(labels.iter().position(|(l, _)| l == label).unwrap_or(0));
    // The x axis is shared: every panel runs to the last env step any panel has a point at.
    let x1 = panels.iter().flat_map(|p| points(p)).map(|p| p.0).filter(|x| x.is_finite()).fold(1.0f64, f64::max);
    for (panel, area) in panels.iter().zip(&areas) {
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, y) in points(panel).filter(|p| p.1.is_finite()) {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !y0.is_finite() {
            (y0, y1) = (0.0, 1.0);
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let pad = (y1 - y0) * 0.05;
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(if text { 40 } else { 5 })
            .y_label_area_size(if text { 55 } else { 5 })
            .build_cartesian_2d(0.0..x1, y0 - pad..y1 + pad)
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("env steps")
                .y_desc(panel.y_label.as_str())
                .x_labels(6)
                .x_label_formatter(&|x| steps_label(*x))
                .label_style(("sans-serif", 14));
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(err)?;
        for arm in &panel.arms {
            let c = colour_of(&arm.label);
            for seed in &arm.seeds {
                let pts = seed.iter().copied().filter(|p| p.1.is_finite());
                chart.draw_series(LineSeries::new(pts, c.mix(0.35).stroke_width(1))).map_err(err)?;
            }
            let pts = arm.summary.iter().copied().filter(|p| p.1.is_finite());
            if arm.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 10, 6, c.stroke_width(3))).map_err(err)?;
            } else {
                chart.draw_series(LineSeries::new(pts, c.stroke_width(3))).map_err(err)?;
            }
        }
    }
    if text {
        let style = ("sans-serif", 15).into_text_style(&legend);
        if panels.iter().any(|p| p.arms.iter().any(|a| !a.seeds.is_empty())) {
            legend.draw_text("thin: seeds; bold: IQM", &style, (10, 40)).map_err(err)?;
        }
        for (i, (label, dashed)) in labels.iter().enumerate() {
            let y = 75 + 26 * i as i32;
            let segments: &[(i32, i32)] = if *dashed { &[(10, 20), (28, 40)] } else { &[(10, 40)] };
            for &(a, b) in segments {
                legend
                    .draw(&PathElement::new(vec![(a, y + 8), (b, y + 8)], arm_colour(i).stroke_width(3)))
                    .map_err(err)?;
            }
            legend.draw_text(label, &style, (48, y)).map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(label: &str, ys: &[f64]) -> Panel {
        let line: Vec<(f64, f64)> = ys.iter().enumerate().map(|(i, &y)| (i as f64 * 5000.0, y)).collect();
        Panel {
            y_label: label.into(),
            arms: vec![ArmLines { label: "arm".into(), seeds: vec![line.clone()], summary: line, dashed: false }],
        }
    }

    /// A panel whose every value is NaN (the KL of arms without a default) is left out: the figure
    /// is the one drawn without it, not one with an empty frame beside it.
    #[test]
    fn a_panel_with_nothing_finite_is_left_out() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let (with, without) = (dir.path().join("with.svg"), dir.path().join("without.svg"));
        let success = || panel("evaluation success", &[0.0, 0.4, 0.9]);
        panel_figure(&with, "t", &[success(), panel("KL", &[f64::NAN; 3])]).expect("drawn");
        panel_figure(&without, "t", &[success()]).expect("drawn");
        let read = |p: &Path| std::fs::read_to_string(p).expect("an svg");
        assert_eq!(read(&with), read(&without));
        // With nothing finite anywhere the figure is still drawn, as before.
        panel_figure(&dir.path().join("empty.svg"), "t", &[panel("KL", &[f64::NAN; 3])]).expect("drawn");
    }
}
