//! Rebuilding a whole field from samples: MATLAB's V4 spline or GP regression, behind
//! one trait so that robots, humans and agents are scored by the same code.

use serde::{Deserialize, Serialize};

use crate::gp::{FitReport, Gp, GpConfig};
use crate::interp::V4;
use crate::{CoordFrame, Error, Field, Grid, Result, Sample};

/// A reconstructed field, with the GP's latent variance and fit when there is one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The estimate on every cell.
    pub field: Field,
    /// GP latent variance per cell (GP only).
    pub var: Option<Vec<f64>>,
    /// The GP fit (GP only).
    pub fit: Option<FitReport>,
    /// Coordinates the method worked in.
    pub coords: CoordFrame,
}

/// Turns samples into an estimate on every cell of `grid`.
pub trait Reconstructor: Sync {
    /// Short stable name (`v4`, `gp`).
    fn name(&self) -> &str;
    /// The estimate from `samples` on `grid`.
    fn reconstruct(&self, samples: &[Sample], grid: &Grid) -> Result<Estimate>;
}

fn split(samples: &[Sample], grid: &Grid, frame: CoordFrame) -> Result<(Vec<[f64; 2]>, Vec<f64>)> {
    if samples.is_empty() {
        return Err(Error::invalid("samples", "no samples to reconstruct from"));
    }
    let x = samples.iter().map(|s| grid.coords(s.cell, frame)).collect();
    let y = samples.iter().map(|s| s.value).collect();
    Ok((x, y))
}

/// MATLAB's `griddata(..., 'v4')` in the chosen coordinates (degrees where a number is
/// compared with the paper: MATLAB ran it on lon/lat).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct V4Method {
    /// Coordinates the spline sees.
    pub coords: CoordFrame,
}

impl Reconstructor for V4Method {
    fn name(&self) -> &str {
        "v4"
    }

    fn reconstruct(&self, samples: &[Sample], grid: &Grid) -> Result<Estimate> {
        let (x, y) = split(samples, grid, self.coords)?;
        let spline = V4::fit(&x, &y)?;
        let values = spline.evaluate(&grid.all_coords(self.coords));
        Ok(Estimate {
            field: Field::new(*grid, values)?,
            var: None,
            fit: None,
            coords: self.coords,
        })
    }
}

/// GP regression with hyperparameters fitted on the samples (or fixed), in grid units
/// ([`CoordFrame::Grid`]: the paper's metres on its 10 m cells, 10 per cell on any grid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GpMethod {
    /// The GP configuration (the paper's evaluation GP by default).
    pub config: GpConfig,
    /// Also compute the latent variance (costs a triangular solve on every cell).
    pub with_variance: bool,
}

impl Default for GpMethod {
    fn default() -> Self {
        GpMethod {
            config: GpConfig::evaluation(),
            with_variance: false,
        }
    }
}

impl Reconstructor for GpMethod {
    fn name(&self) -> &str {
        "gp"
    }

    fn reconstruct(&self, samples: &[Sample], grid: &Grid) -> Result<Estimate> {
        let (x, y) = split(samples, grid, CoordFrame::Grid)?;
        let gp = Gp::fit(&x, &y, &self.config)?;
        let q = grid.all_coords(CoordFrame::Grid);
        let (mean, var) = if self.with_variance {
            let p = gp.predict(&q);
            (p.mean, Some(p.var))
        } else {
            (gp.predict_mean(&q), None)
        };
        Ok(Estimate {
            field: Field::new(*grid, mean)?,
            var,
            fit: Some(gp.report().clone()),
            coords: CoordFrame::Grid,
        })
    }
}
