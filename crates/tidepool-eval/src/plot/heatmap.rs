//! A field on the grid as coloured squares (east to the right, north up), with a
//! fixed-scale viridis colour bar and, optionally, a vehicle's path and its samples.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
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
    /// A figure of `field` titled `title` with no path: the study's fixed 0..20 scale when
    /// its values lie in it, else the field's own range labelled `value` (an imported depth).
    pub fn for_field(title: impl Into<String>, field: &Field) -> Self {
        let fig = FieldFigure::new(title);
        let (lo, hi) = field.range();
        if lo >= fig.vmin && hi <= fig.vmax {
            return fig;
        }
        let (vmin, vmax) = if lo < hi {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        FieldFigure {
            vmin,
            vmax,
            colorbar_label: "value".to_string(),
            ..fig
        }
    }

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

/// How an axis writes its ticks.
type TickLabel<'a> = dyn Fn(&f64) -> String + 'a;

/// The cartesian chart of a map in metres.
type MapChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Extent of a grid's squares in metres, `[x0, x1, y0, y1]`.
fn extent(g: &tidepool_core::Grid) -> [f64; 4] {
    let (hx, hy) = (g.dx_m() / 2.0, g.dy_m() / 2.0);
    let x1 = (g.cols() - 1) as f64 * g.dx_m() + hx;
    let y1 = (g.rows() - 1) as f64 * g.dy_m() + hy;
    [-hx, x1, -hy, y1]
}

/// The colour of land (no-data) cells: a sand colour outside viridis's range.
pub const LAND: RGBColor = RGBColor(214, 200, 168);

/// The field as an RGB bitmap of `w` x `h` pixels over its extent (north up), each pixel
/// the colour of the cell under the pixel's centre ([`LAND`] on land).
pub(crate) fn field_bitmap(field: &Field, vmin: f64, vmax: f64, w: u32, h: u32) -> Vec<u8> {
    let g = field.grid();
    let colours: Vec<RGBColor> = g
        .cells()
        .map(|c| {
            if field.is_land(c) {
                LAND
            } else {
                viridis(field.at(c), vmin, vmax)
            }
        })
        .collect();
    let mut buf = Vec::with_capacity((w * h * 3) as usize);
    for py in 0..h {
        // Rows from the north edge down, columns from the west edge.
        let from_north = (py as f64 + 0.5) / h as f64 * g.rows() as f64;
        let row = g.rows() - 1 - (from_north.floor() as usize).min(g.rows() - 1);
        for px in 0..w {
            let col = (((px as f64 + 0.5) / w as f64 * g.cols() as f64).floor() as usize)
                .min(g.cols() - 1);
            let RGBColor(r, gr, b) = colours[g.index(Cell::new(col, row))];
            buf.extend_from_slice(&[r, gr, b]);
        }
    }
    buf
}

/// The cells in colour, then the path (black under white), the samples and the start,
/// with line widths and markers scaled by `scale` (1 for a full-size map). With
/// `raster_samples` the sample dots go into the cells' bitmap (small multiples: hundreds
/// of dots per panel would otherwise be most of an SVG).
fn draw_overlays<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    field: &Field,
    fig: &FieldFigure,
    scale: f64,
    raster_samples: bool,
) -> DrawResult<DB> {
    let g = field.grid();
    let centre = |c: Cell| {
        let [x, y] = g.xy_m(c);
        (x, y)
    };
    let px = |v: f64| ((v * scale).round() as i32).max(1);
    let (vmin, vmax) = (fig.vmin, fig.vmax);
    // The cells as one bitmap of the plotting area, each pixel the colour of the cell under
    // its centre: the same picture as a rectangle per cell, one element in an SVG.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (w, hgt) = (
        (xr.end - xr.start).max(1) as u32,
        (yr.end - yr.start).max(1) as u32,
    );
    let [x0, _, _, y1] = extent(g);
    let (span_x, span_y) = (g.cols() as f64 * g.dx_m(), g.rows() as f64 * g.dy_m());
    let mut buf = field_bitmap(field, vmin, vmax, w, hgt);
    if raster_samples {
        // A black dot in a white ring at each sample's centre, in bitmap pixels.
        let rad = (3.0 * scale * w as f64 / (g.cols() as f64 * 10.0)).max(1.5);
        for s in &fig.samples {
            let [x, y] = g.xy_m(*s);
            let (cx, cy) = ((x - x0) / span_x * w as f64, (y1 - y) / span_y * hgt as f64);
            let reach = (rad + 1.5).ceil() as i64;
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let (ix, iy) = (cx.floor() as i64 + dx, cy.floor() as i64 + dy);
                    if ix < 0 || iy < 0 || ix >= w as i64 || iy >= hgt as i64 {
                        continue;
                    }
                    let d =
                        ((ix as f64 + 0.5 - cx).powi(2) + (iy as f64 + 0.5 - cy).powi(2)).sqrt();
                    let rgb = if d <= rad {
                        [0, 0, 0]
                    } else if d <= rad + 1.0 {
                        [255, 255, 255]
                    } else {
                        continue;
                    };
                    let at = ((iy as u32 * w + ix as u32) * 3) as usize;
                    buf[at..at + 3].copy_from_slice(&rgb);
                }
            }
        }
    }
    if let Some(bitmap) = BitMapElement::with_owned_buffer((x0, y1), (w, hgt), buf) {
        chart.draw_series(std::iter::once(bitmap))?;
    }
    // One element per segment: plotters joins thick polylines with mitres, which turn
    // into long spikes at the sharp turns people make.
    let path: Vec<(f64, f64)> = fig.path.iter().map(|&c| centre(c)).collect();
    for (color, width) in [(BLACK, px(5.0)), (WHITE, px(2.0))] {
        chart.draw_series(
            path.windows(2)
                .filter(|w| w[0] != w[1])
                .map(|w| PathElement::new(vec![w[0], w[1]], color.stroke_width(width as u32))),
        )?;
    }
    if !raster_samples {
        chart.draw_series(fig.samples.iter().map(|&c| {
            EmptyElement::at(centre(c))
                + Circle::new((0, 0), px(3.0), BLACK.filled())
                + Circle::new((0, 0), px(3.0), WHITE.stroke_width(1))
        }))?;
    }
    if let Some(&start) = path.first() {
        chart.draw_series(std::iter::once(
            EmptyElement::at(start)
                + Circle::new((0, 0), px(7.0), WHITE.filled())
                + Circle::new((0, 0), px(7.0), BLACK.stroke_width(2)),
        ))?;
    }
    Ok(())
}

struct FieldPlot<'a> {
    field: &'a Field,
    fig: &'a FieldFigure,
    map_height: u32,
}

impl FieldPlot<'_> {
    fn draw_map<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let g = self.field.grid();
        let [x0, x1, y0, y1] = extent(g);
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_H)
            .y_label_area_size(Y_LABEL_W)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        // The paper's world in metres, as its figures; any other area in its own degrees,
        // so that a place on the map can be found in the raster it came from.
        let paper = g.is_paper_kind();
        let m = g.metric();
        let lon = |x: &f64| format!("{:.3}", g.lon0() + x / m.lon_deg_m);
        let lat = |y: &f64| format!("{:.3}", g.lat0() + y / m.lat_deg_m);
        let (xf, yf): (&TickLabel<'_>, &TickLabel<'_>) =
            if paper { (&tick, &tick) } else { (&lon, &lat) };
        let (xd, yd) = if paper {
            ("east (m)", "north (m)")
        } else {
            ("longitude (deg E)", "latitude (deg N)")
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(xd)
            .y_desc(yd)
            .x_labels(6)
            .x_label_formatter(xf)
            .y_label_formatter(yf)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        draw_overlays(&mut chart, self.field, self.fig, 1.0, false)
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
    let g = field.grid();
    if g.is_empty() {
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
            format!("{c} is off the {}x{} grid", g.cols(), g.rows()),
        ));
    }
    let aspect = (g.rows() as f64) / (g.cols() as f64);
    let map_height = ((MAP_WIDTH as f64) * aspect).round().clamp(40.0, 2000.0) as u32;
    let plot = FieldPlot {
        field,
        fig,
        map_height,
    };
    write_both(&plot, stem)
}

/// One small map of a path: the field, the panel's title and what to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPanel<'a> {
    /// The field under the path.
    pub field: &'a Field,
    /// Title above the panel (e.g. the participant and their RMSE).
    pub title: String,
    /// Waypoints in order, the start included.
    pub path: Vec<Cell>,
    /// Sampled cells.
    pub samples: Vec<Cell>,
}

const PANEL_W: u32 = 300;
const PANEL_TITLE_H: u32 = 22;

struct Panels<'a> {
    panels: &'a [PathPanel<'a>],
    columns: usize,
    title: &'a str,
    panel_h: u32,
}

impl Figure for Panels<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.columns) as u32;
        let cols = self.columns.min(self.panels.len()) as u32;
        (
            cols * (PANEL_W + MARGIN) + MARGIN,
            TITLE_H + rows * (self.panel_h + PANEL_TITLE_H + MARGIN) + MARGIN,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (title, body) = root.split_vertically(TITLE_H);
        let size = super::charts::fitting_font(self.title, self.size().0.saturating_sub(20), 20);
        title.titled(self.title, ("sans-serif", size))?;
        for (i, p) in self.panels.iter().enumerate() {
            let [x0, x1, y0, y1] = extent(p.field.grid());
            let (r, c) = ((i / self.columns) as i32, (i % self.columns) as i32);
            let left = MARGIN as i32 + c * (PANEL_W + MARGIN) as i32;
            let top = r * (self.panel_h + PANEL_TITLE_H + MARGIN) as i32;
            let area = body
                .clone()
                .shrink((left, top), (PANEL_W, self.panel_h + PANEL_TITLE_H));
            let (head, map) = area.split_vertically(PANEL_TITLE_H);
            let size = super::charts::fitting_font(&p.title, PANEL_W - 4, 14);
            head.draw(&Text::new(p.title.clone(), (2, 3), ("sans-serif", size)))?;
            let mut chart = ChartBuilder::on(&map).build_cartesian_2d(x0..x1, y0..y1)?;
            let fig = FieldFigure {
                path: p.path.clone(),
                samples: p.samples.clone(),
                ..FieldFigure::new("")
            };
            draw_overlays(&mut chart, p.field, &fig, 0.5, true)?;
        }
        Ok(())
    }
}

/// Writes `stem.svg` and `stem.png`: each panel's field with its path, `columns` panels
/// per row (small multiples on the fixed 0..20 scale; all fields on one grid).
pub fn path_panels(
    panels: &[PathPanel<'_>],
    columns: usize,
    title: &str,
    stem: &Path,
) -> Result<(), PlotError> {
    let Some(first) = panels.first() else {
        return Err(PlotError::invalid("panels", "no panels"));
    };
    let g = first.field.grid();
    if columns == 0 || g.is_empty() {
        return Err(PlotError::invalid("panels", "no columns or no cells"));
    }
    if panels.iter().any(|p| p.field.grid() != g) {
        return Err(PlotError::invalid("panels", "fields on different grids"));
    }
    if let Some(c) = panels
        .iter()
        .flat_map(|p| p.path.iter().chain(&p.samples))
        .find(|c| !g.contains(**c))
    {
        return Err(PlotError::invalid(
            "path or samples",
            format!("{c} is off the {}x{} grid", g.cols(), g.rows()),
        ));
    }
    let panel_h = ((PANEL_W as f64) * g.rows() as f64 / g.cols() as f64).round() as u32;
    write_both(
        &Panels {
            panels,
            columns,
            title,
            panel_h,
        },
        stem,
    )
}
