//! A field on the grid as coloured squares (east to the right, north up), with a
//! fixed-scale viridis colour bar and, optionally, a vehicle's path and its samples.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use tidepool_core::{Cell, Field};

use super::colormap::viridis;
use super::output::{DrawResult, Figure, PlotError, tick, write_both};

/// What to draw over a field and how to label it.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldFigure {
    /// Title above the map.
    pub title: String,
    /// Value at the bottom of the colour scale (values below are clamped).
    pub vmin: f64,
    /// Value at the top of the colour scale (values above are clamped).
    pub vmax: f64,
    /// Waypoints in order, the start included, drawn as a polyline; may be empty.
    pub path: Vec<Cell>,
    /// Sampled cells, drawn as small dots; may be empty.
    pub samples: Vec<Cell>,
    /// Label of the colour bar.
    pub colorbar_label: String,
}

impl FieldFigure {
    /// A figure titled `title` on the study's fixed 0..20 scale, with no path.
    pub fn new(title: impl Into<String>) -> Self {
        FieldFigure {
            title: title.into(),
            vmin: tidepool_core::scenario::VALUE_MIN,
            vmax: tidepool_core::scenario::VALUE_MAX,
            path: Vec::new(),
            samples: Vec::new(),
            colorbar_label: "algae content (chlorophyll, ug/L)".to_string(),
        }
    }
}

/// Width of the map's plotting area in pixels; its height follows the grid's aspect.
const MAP_WIDTH: u32 = 720;
const TITLE_H: u32 = 40;
const MARGIN: u32 = 12;
const X_LABEL_H: u32 = 50;
const Y_LABEL_W: u32 = 64;
const BAR_AREA_W: u32 = 112;
/// Width of the colour bar's tick labels and title.
const BAR_LABEL_W: u32 = 66;

struct FieldPlot<'a> {
    field: &'a Field,
    fig: &'a FieldFigure,
    map_height: u32,
}

impl FieldPlot<'_> {
    /// Extent of the cells' squares in metres, `[x0, x1, y0, y1]`.
    fn extent(&self) -> [f64; 4] {
        let g = self.field.grid;
        let h = g.spacing_m / 2.0;
        let x1 = (g.cols - 1) as f64 * g.spacing_m + h;
        let y1 = (g.rows - 1) as f64 * g.spacing_m + h;
        [-h, x1, -h, y1]
    }

    fn centre(&self, c: Cell) -> (f64, f64) {
        let [x, y] = self.field.grid.xy_m(c);
        (x, y)
    }

    fn draw_map<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let [x0, x1, y0, y1] = self.extent();
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_H)
            .y_label_area_size(Y_LABEL_W)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        let g = self.field.grid;
        let h = g.spacing_m / 2.0;
        let (vmin, vmax) = (self.fig.vmin, self.fig.vmax);
        chart.draw_series(g.cells().map(|c| {
            let (x, y) = self.centre(c);
            let color = viridis(self.field.at(c), vmin, vmax);
            Rectangle::new([(x - h, y - h), (x + h, y + h)], color.filled())
        }))?;
        let path: Vec<(f64, f64)> = self.fig.path.iter().map(|&c| self.centre(c)).collect();
        if path.len() > 1 {
            chart.draw_series(std::iter::once(PathElement::new(
                path.clone(),
                BLACK.stroke_width(5),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                path.clone(),
                WHITE.stroke_width(2),
            )))?;
        }
        chart.draw_series(self.fig.samples.iter().map(|&c| {
            EmptyElement::at(self.centre(c))
                + Circle::new((0, 0), 3, BLACK.filled())
                + Circle::new((0, 0), 3, WHITE.stroke_width(1))
        }))?;
        if let Some(&start) = path.first() {
            chart.draw_series(std::iter::once(
                EmptyElement::at(start)
                    + Circle::new((0, 0), 7, WHITE.filled())
                    + Circle::new((0, 0), 7, BLACK.stroke_width(2)),
            ))?;
        }
        Ok(())
    }

    fn draw_bar<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (vmin, vmax) = (self.fig.vmin, self.fig.vmax);
        // Same top margin and bottom label band as the map, so the bar lines up with it.
        let mut chart = ChartBuilder::on(area)
            .margin_top(MARGIN)
            .margin_bottom(MARGIN)
            .margin_left(8)
            .margin_right(MARGIN)
            .x_label_area_size(X_LABEL_H)
            .y_label_area_size(0)
            .right_y_label_area_size(BAR_LABEL_W)
            .build_cartesian_2d(0.0..1.0, vmin..vmax)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(self.fig.colorbar_label.as_str())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 15))
            .draw()?;
        let steps = 200;
        let dv = (vmax - vmin) / steps as f64;
        chart.draw_series((0..steps).map(|i| {
            let lo = vmin + i as f64 * dv;
            let color = viridis(lo + dv / 2.0, vmin, vmax);
            Rectangle::new([(0.0, lo), (1.0, lo + dv)], color.filled())
        }))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, vmin), (1.0, vmax)],
            BLACK.stroke_width(1),
        )))?;
        Ok(())
    }
}

impl Figure for FieldPlot<'_> {
    fn size(&self) -> (u32, u32) {
        let w = Y_LABEL_W + MAP_WIDTH + 2 * MARGIN + BAR_AREA_W;
        let h = TITLE_H + 2 * MARGIN + self.map_height + X_LABEL_H;
        (w, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (title, body) = root.split_vertically(TITLE_H);
        title.titled(&self.fig.title, ("sans-serif", 22))?;
        let (w, _) = self.size();
        let (map, bar) = body.split_horizontally(w - BAR_AREA_W);
        self.draw_map(&map)?;
        self.draw_bar(&bar)
    }
}

/// Draws `field` as a map with `fig`'s overlays and writes `stem.svg` and `stem.png`.
pub fn field_figure(field: &Field, fig: &FieldFigure, stem: &Path) -> Result<(), PlotError> {
    let g = field.grid;
    if g.is_empty() || !(g.spacing_m.is_finite() && g.spacing_m > 0.0) {
        return Err(PlotError::invalid(
            "field",
            "grid has no cells or no spacing",
        ));
    }
    if !(fig.vmin.is_finite() && fig.vmax.is_finite() && fig.vmin < fig.vmax) {
        return Err(PlotError::invalid(
            "colour scale",
            format!("need finite vmin < vmax, got {}..{}", fig.vmin, fig.vmax),
        ));
    }
    if let Some(c) = fig
        .path
        .iter()
        .chain(&fig.samples)
        .find(|c| !g.contains(**c))
    {
        return Err(PlotError::invalid(
            "path or samples",
            format!("{c} is off the {}x{} grid", g.cols, g.rows),
        ));
    }
    let aspect = (g.rows as f64) / (g.cols as f64);
    let map_height = ((MAP_WIDTH as f64) * aspect).round().clamp(40.0, 2000.0) as u32;
    let plot = FieldPlot {
        field,
        fig,
        map_height,
    };
    write_both(&plot, stem)
}
