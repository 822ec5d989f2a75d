//! Comparison charts of methods: RMSE per field (as the points of the paper's Figs. 3
//! and 4) and RMSE against the number of samples (Figs. 5 and 6). Methods get an
//! Okabe-Ito colour and a distinct marker each, and a legend beside the plot.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::colormap::method_color;
use super::markers::{mark, method_shape};
use super::output::{DrawResult, Figure, PlotError, tick, write_both};

/// Title and axis labels of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartLabels {
    /// Title above the plot.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
}

/// One method's errors per field: `(field id, value)`, any number per field (runs).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldPoints {
    /// Legend name of the method.
    pub method: String,
    /// `(field id, e.g. 1..=12; value, e.g. RMSE)`.
    pub points: Vec<(usize, f64)>,
}

/// One method's errors at one sample count, summarised over fields or runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Number of samples collected so far (20, 40, ..., 190 in the paper).
    pub samples: usize,
    /// Mean of the values.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl StepStats {
    /// Mean, min and max of `values` at `samples`; `None` when `values` is empty.
    pub fn from_values(samples: usize, values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(StepStats {
            samples,
            mean,
            min,
            max,
        })
    }
}

/// One method's error over time: a mean line inside a min-max band.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodSeries {
    /// Legend name of the method.
    pub method: String,
    /// One entry per evaluated sample count, in increasing order.
    pub steps: Vec<StepStats>,
}

const SIZE: (u32, u32) = (960, 540);
const LEGEND_W: u32 = 210;
const TITLE_H: u32 = 40;
const MARKER: i32 = 5;

/// Upper end of a y axis starting at 0 that leaves headroom above `max`.
pub(crate) fn y_top(max: f64) -> f64 {
    if max > 0.0 { max * 1.08 } else { 1.0 }
}

pub(crate) fn check_finite<'a>(
    what: &str,
    mut values: impl Iterator<Item = &'a f64>,
) -> Result<(), PlotError> {
    match values.find(|v| !v.is_finite()) {
        Some(v) => Err(PlotError::invalid(what, format!("non-finite value {v}"))),
        None => Ok(()),
    }
}

/// How a legend row shows its series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Glyph {
    /// The series' marker.
    Marker,
    /// The marker on a line.
    MarkerLine,
    /// A filled box in the series' colour.
    Swatch,
}

/// Draws a legend: one row per `(name, style index, glyph)`.
pub(crate) fn draw_legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[(&str, usize, Glyph)],
) -> DrawResult<DB> {
    let font = ("sans-serif", 16).into_font();
    for (i, &(name, style, glyph)) in rows.iter().enumerate() {
        let y = 30 + 26 * i as i32;
        let color = method_color(style);
        match glyph {
            Glyph::Swatch => {
                area.draw(&Rectangle::new(
                    [(12, y - 7), (32, y + 7)],
                    color.mix(0.35).filled(),
                ))?;
                area.draw(&Rectangle::new(
                    [(12, y - 7), (32, y + 7)],
                    color.stroke_width(2),
                ))?;
            }
            Glyph::MarkerLine | Glyph::Marker => {
                if glyph == Glyph::MarkerLine {
                    area.draw(&PathElement::new(
                        vec![(6, y), (38, y)],
                        color.stroke_width(2),
                    ))?;
                }
                area.draw(&mark::<_, DB>((22, y), method_shape(style), MARKER, color))?;
            }
        }
        area.draw(&Text::new(name.to_string(), (46, y - 8), font.clone()))?;
    }
    Ok(())
}

/// Draws the legend of methods numbered in order: marker (and line) and name.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    names: &[&str],
    with_line: bool,
) -> DrawResult<DB> {
    let glyph = if with_line {
        Glyph::MarkerLine
    } else {
        Glyph::Marker
    };
    let rows: Vec<(&str, usize, Glyph)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (*n, i, glyph))
        .collect();
    draw_legend_rows(area, &rows)
}

/// A drawing area of backend `DB`.
type Area<DB> = DrawingArea<DB, Shift>;
/// The plot and legend areas of a framed chart, or the backend's error.
type Framed<DB> =
    Result<(Area<DB>, Area<DB>), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Average advance of a sans-serif glyph, as a fraction of the font size: enough to keep
/// a title or legend entry from running off the picture (DejaVu Sans averages about 0.55).
const GLYPH_EM: f64 = 0.6;

/// The font size, at most `max`, at which `text` fits in `width` pixels.
pub(crate) fn fitting_font(text: &str, width: u32, max: u32) -> u32 {
    let chars = text.chars().count().max(1) as f64;
    let fits = (width as f64 / (GLYPH_EM * chars)).floor() as u32;
    fits.clamp(9, max)
}

/// The common layout of a chart `width` pixels wide: the title strip on top (its font
/// shrunk to fit), the plot, and the legend strip right, wide enough for its longest entry.
pub(crate) fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title_text: &str,
    width: u32,
    legend: &[&str],
) -> Framed<DB> {
    let (title, body) = root.split_vertically(TITLE_H);
    let size = fitting_font(title_text, width.saturating_sub(20), 22);
    title.titled(title_text, ("sans-serif", size))?;
    let longest = legend.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    // 46 px of glyph before the text, the text at 16 px, a margin after.
    let need = 46 + (GLYPH_EM * 16.0 * longest as f64).ceil() as u32 + 10;
    let legend_w = need.clamp(LEGEND_W, width / 3);
    Ok(body.split_horizontally(width - legend_w))
}

struct PointsPlot<'a> {
    methods: &'a [FieldPoints],
    labels: &'a ChartLabels,
}

impl Figure for PointsPlot<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let names: Vec<&str> = self.methods.iter().map(|m| m.method.as_str()).collect();
        let (plot, legend) = frame(root, &self.labels.title, SIZE.0, &names)?;
        let all = || self.methods.iter().flat_map(|m| m.points.iter());
        let last_field = all().map(|p| p.0).max().unwrap_or(1).max(1);
        let top = y_top(all().map(|p| p.1).fold(0.0, f64::max));
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5..last_field as f64 + 0.5, 0.0..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .bold_line_style(BLACK.mix(0.12))
            .x_labels(last_field + 1)
            .x_desc(self.labels.x_label.as_str())
            .y_desc(self.labels.y_label.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        // Spread the methods a little around each field so their markers do not overlap.
        let n = self.methods.len();
        let spread = (0.15 * n.saturating_sub(1) as f64).min(0.6);
        for (i, m) in self.methods.iter().enumerate() {
            let dx = if n > 1 {
                -spread / 2.0 + spread * i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            let (shape, color) = (method_shape(i), method_color(i));
            chart.draw_series(
                m.points
                    .iter()
                    .map(|&(f, v)| mark((f as f64 + dx, v), shape, MARKER, color)),
            )?;
        }
        draw_legend(&legend, &names, false)
    }
}

/// Writes `stem.svg` and `stem.png`: one marker per value at its field, a marker shape
/// and colour per method, x = field, y = value (RMSE).
pub fn points_by_field(
    methods: &[FieldPoints],
    labels: &ChartLabels,
    stem: &Path,
) -> Result<(), PlotError> {
    if methods.iter().all(|m| m.points.is_empty()) {
        return Err(PlotError::invalid("methods", "no points to plot"));
    }
    check_finite(
        "points",
        methods.iter().flat_map(|m| m.points.iter().map(|p| &p.1)),
    )?;
    write_both(&PointsPlot { methods, labels }, stem)
}

struct SeriesPlot<'a> {
    series: &'a [MethodSeries],
    labels: &'a ChartLabels,
    /// What the line and the band are, under the legend.
    note: &'a str,
    /// x = `samples` times this.
    x_scale: f64,
}

impl Figure for SeriesPlot<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let names: Vec<&str> = self.series.iter().map(|s| s.method.as_str()).collect();
        let (plot, legend) = frame(root, &self.labels.title, SIZE.0, &names)?;
        let all = || self.series.iter().flat_map(|s| s.steps.iter());
        let k = self.x_scale;
        let last = all().map(|s| s.samples).max().unwrap_or(1).max(1) as f64 * k;
        let top = y_top(all().map(|s| s.max).fold(0.0, f64::max));
        let right = (last * 1.05).max(last + k);
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..right, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc(self.labels.x_label.as_str())
            .y_desc(self.labels.y_label.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(WHITE)
            .bold_line_style(BLACK.mix(0.12))
            .draw()?;
        // Bands first, so that no method's band hides another's line.
        for (i, s) in self.series.iter().enumerate() {
            let upper = s.steps.iter().map(|t| (t.samples as f64 * k, t.max));
            let lower = s.steps.iter().rev().map(|t| (t.samples as f64 * k, t.min));
            let ring: Vec<(f64, f64)> = upper.chain(lower).collect();
            chart.draw_series(std::iter::once(Polygon::new(
                ring,
                method_color(i).mix(0.15).filled(),
            )))?;
        }
        for (i, s) in self.series.iter().enumerate() {
            let (shape, color) = (method_shape(i), method_color(i));
            let line = s.steps.iter().map(|t| (t.samples as f64 * k, t.mean));
            chart.draw_series(LineSeries::new(line, color.stroke_width(2)))?;
            let dashed = color.mix(0.6).stroke_width(1);
            let edges: [fn(&StepStats) -> f64; 2] = [|t| t.min, |t| t.max];
            for edge in edges {
                let pts = s.steps.iter().map(move |t| (t.samples as f64 * k, edge(t)));
                chart.draw_series(LineSeries::new(pts, dashed))?;
            }
            chart.draw_series(
                s.steps
                    .iter()
                    .map(|t| mark((t.samples as f64 * k, t.mean), shape, MARKER, color)),
            )?;
        }
        draw_legend(&legend, &names, true)?;
        let note = self.note;
        legend.draw(&Text::new(
            note,
            (6, 30 + 26 * names.len() as i32 + 10),
            ("sans-serif", 13).into_font().color(&BLACK.mix(0.7)),
        ))
    }
}

/// Writes `stem.svg` and `stem.png`: per method, the mean against the number of
/// samples as a line with markers, inside a shaded min-max band.
pub fn series_over_time(
    series: &[MethodSeries],
    labels: &ChartLabels,
    stem: &Path,
) -> Result<(), PlotError> {
    if series.iter().all(|s| s.steps.is_empty()) {
        return Err(PlotError::invalid("series", "no steps to plot"));
    }
    check_finite(
        "series",
        series
            .iter()
            .flat_map(|s| s.steps.iter().flat_map(|t| [&t.mean, &t.min, &t.max])),
    )?;
    if let Some(s) = series
        .iter()
        .find(|s| s.steps.windows(2).any(|w| w[1].samples <= w[0].samples))
    {
        return Err(PlotError::invalid(
            "series",
            format!("{}: sample counts must increase", s.method),
        ));
    }
    lines_with_bands(series, labels, "line: mean; band: min-max", 1.0, stem)
}

/// Writes `stem.svg` and `stem.png`: per method, a line with markers through the `mean`s
/// inside a shaded band from `min` to `max`, at x = `samples` times `x_scale` (so a
/// fractional x is stored as an integer multiple), with `note` saying what they are.
pub fn lines_with_bands(
    series: &[MethodSeries],
    labels: &ChartLabels,
    note: &str,
    x_scale: f64,
    stem: &Path,
) -> Result<(), PlotError> {
    write_both(
        &SeriesPlot {
            series,
            labels,
            note,
            x_scale,
        },
        stem,
    )
}
