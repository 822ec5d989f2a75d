//! Figures as SVG and PNG, drawn once through plotters for both backends: field maps
//! with paths (viridis, fixed 0..20), RMSE per field and RMSE over time per method, and
//! grouped boxplots.

mod boxplot;
mod charts;
mod colormap;
mod heatmap;
mod markers;
mod output;
#[cfg(test)]
mod tests;

pub use boxplot::{BoxSeries, Entry, grouped_boxplot};
pub use charts::{
    ChartLabels, FieldPoints, MethodSeries, StepStats, lines_with_bands, points_by_field,
    series_over_time,
};
pub use colormap::{NAN_COLOR, OKABE_ITO, method_color, viridis};
pub use heatmap::{FieldFigure, PathPanel, field_figure, path_panels};
pub use markers::{SHAPES, Shape, method_shape};
pub use output::{PlotError, with_suffix};
