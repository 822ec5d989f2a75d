//! Grouped boxplots over categories (fields, or sample counts): the paper's Figs. 3-6.
//! Series of many values are boxes (median, quartiles, Tukey whiskers, outliers) placed
//! side by side in each category; series of one value per category (a robot on a field)
//! are marked points. Boxes are drawn from [`BoxStats`], the numbers the tables print.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::charts::{ChartLabels, Glyph, check_finite, draw_legend_rows, frame, y_top};
use super::colormap::method_color;
use super::markers::{mark, method_shape};
use super::output::{DrawResult, Figure, PlotError, tick, write_both};
use crate::stats::BoxStats;

/// What a series shows in one category.
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// A box of many values.
    Box(BoxStats),
    /// One value, as a marker.
    Point(f64),
}

/// One series (a method) of a grouped boxplot.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxSeries {
    /// Legend name.
    pub name: String,
    /// Colour and marker index (keep one per method across figures).
    pub style: usize,
    /// `(category index, entry)`; categories without an entry are left empty.
    pub entries: Vec<(usize, Entry)>,
}

struct BoxPlot<'a> {
    categories: &'a [String],
    series: &'a [BoxSeries],
    labels: &'a ChartLabels,
}

const SIZE: (u32, u32) = (1100, 560);
const MARKER: i32 = 5;

impl BoxPlot<'_> {
    fn is_boxes(s: &BoxSeries) -> bool {
        s.entries.iter().any(|(_, e)| matches!(e, Entry::Box(_)))
    }

    fn top(&self) -> f64 {
        let values = self.series.iter().flat_map(|s| s.entries.iter());
        let max = values
            .map(|(_, e)| match e {
                Entry::Box(b) => b.max,
                Entry::Point(v) => *v,
            })
            .fold(0.0, f64::max);
        y_top(max)
    }
}

impl Figure for BoxPlot<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let names: Vec<&str> = self.series.iter().map(|s| s.name.as_str()).collect();
        let (plot, legend) = frame(root, &self.labels.title, SIZE.0, &names)?;
        let n = self.categories.len();
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5..n as f64 + 0.5, 0.0..self.top())?;
        let cats = self.categories;
        let label = |v: &f64| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 1.0 && k as usize <= cats.len() {
                cats[k as usize - 1].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .bold_line_style(BLACK.mix(0.12))
            .x_labels(n + 1)
            .x_desc(self.labels.x_label.as_str())
            .y_desc(self.labels.y_label.as_str())
            .x_label_formatter(&label)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        // Boxes share 70% of a category's width; points spread over the middle 50%.
        let boxes: Vec<&BoxSeries> = self.series.iter().filter(|s| Self::is_boxes(s)).collect();
        let points: Vec<&BoxSeries> = self.series.iter().filter(|s| !Self::is_boxes(s)).collect();
        let slot = 0.7 / boxes.len().max(1) as f64;
        for (j, s) in boxes.iter().enumerate() {
            let color = method_color(s.style);
            for (c, e) in &s.entries {
                let Entry::Box(b) = e else { continue };
                let mid = *c as f64 + 1.0 - 0.35 + slot * (j as f64 + 0.5);
                let half = slot * 0.4;
                let (l, r) = (mid - half, mid + half);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(l, b.q1), (r, b.q3)],
                    color.mix(0.35).filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(l, b.q1), (r, b.q3)],
                    color.stroke_width(2),
                )))?;
                let line =
                    |pts: Vec<(f64, f64)>, w: u32| PathElement::new(pts, color.stroke_width(w));
                chart.draw_series([
                    line(vec![(l, b.median), (r, b.median)], 3),
                    line(vec![(mid, b.q3), (mid, b.whisker_hi)], 1),
                    line(vec![(mid, b.q1), (mid, b.whisker_lo)], 1),
                    line(
                        vec![
                            (mid - half / 2.0, b.whisker_hi),
                            (mid + half / 2.0, b.whisker_hi),
                        ],
                        1,
                    ),
                    line(
                        vec![
                            (mid - half / 2.0, b.whisker_lo),
                            (mid + half / 2.0, b.whisker_lo),
                        ],
                        1,
                    ),
                ])?;
                chart.draw_series(b.outliers.iter().map(|&v| {
                    EmptyElement::at((mid, v)) + Circle::new((0, 0), 3, color.stroke_width(1))
                }))?;
            }
        }
        let spread = if points.len() > 1 { 0.5 } else { 0.0 };
        for (j, s) in points.iter().enumerate() {
            let dx = if points.len() > 1 {
                -spread / 2.0 + spread * j as f64 / (points.len() - 1) as f64
            } else {
                0.0
            };
            let (shape, color) = (method_shape(s.style), method_color(s.style));
            chart.draw_series(s.entries.iter().filter_map(|(c, e)| match e {
                Entry::Point(v) => Some(mark((*c as f64 + 1.0 + dx, *v), shape, MARKER + 1, color)),
                Entry::Box(_) => None,
            }))?;
        }
        let entries: Vec<(&str, usize, Glyph)> = self
            .series
            .iter()
            .map(|s| {
                let glyph = if Self::is_boxes(s) {
                    Glyph::Swatch
                } else {
                    Glyph::Marker
                };
                (s.name.as_str(), s.style, glyph)
            })
            .collect();
        draw_legend_rows(&legend, &entries)?;
        // How to read a box, only when there is one (a chart of markers has none).
        if !self.series.iter().any(Self::is_boxes) {
            return Ok(());
        }
        let font = ("sans-serif", 12).into_font().color(&BLACK.mix(0.7));
        let y0 = 30 + 26 * entries.len() as i32 + 10;
        for (k, line) in ["box: quartiles, median", "whiskers: 1.5 IQR", "o: outliers"]
            .iter()
            .enumerate()
        {
            legend.draw(&Text::new(*line, (6, y0 + 16 * k as i32), font.clone()))?;
        }
        Ok(())
    }
}

/// Writes `stem.svg` and `stem.png`: one slot per category (labels along x), the box
/// series side by side in each slot and the point series as markers over them.
pub fn grouped_boxplot(
    categories: &[String],
    series: &[BoxSeries],
    labels: &ChartLabels,
    stem: &Path,
) -> Result<(), PlotError> {
    if categories.is_empty() || series.iter().all(|s| s.entries.is_empty()) {
        return Err(PlotError::invalid("boxplot", "nothing to plot"));
    }
    if let Some((s, c)) = series
        .iter()
        .flat_map(|s| s.entries.iter().map(move |(c, _)| (s, *c)))
        .find(|(_, c)| *c >= categories.len())
    {
        return Err(PlotError::invalid(
            "boxplot",
            format!("{}: category {c} of {}", s.name, categories.len()),
        ));
    }
    let values = series
        .iter()
        .flat_map(|s| s.entries.iter())
        .flat_map(|(_, e)| match e {
            Entry::Box(b) => vec![b.min, b.q1, b.median, b.q3, b.max],
            Entry::Point(v) => vec![*v],
        });
    let all: Vec<f64> = values.collect();
    check_finite("boxplot", all.iter())?;
    write_both(
        &BoxPlot {
            categories,
            series,
            labels,
        },
        stem,
    )
}
