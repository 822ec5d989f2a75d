//! `tidepool reconstruct`: one sample file to an estimate on a field file's grid.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use serde_json::json;
use tidepool_core::CoordFrame;
use tidepool_core::gp::{Hyper, Tuning};
use tidepool_core::io::{
    read_field_csv, read_log_csv, read_samples_csv, write_field_csv, write_field_csv_with_variance,
};
use tidepool_core::reconstruct::{GpMethod, Reconstructor, V4Method};

use tidepool_eval::results::write_json;

/// The reconstructions `tidepool reconstruct` can make.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
enum Method {
    /// MATLAB's griddata v4 spline.
    V4,
    /// GP regression (scikit-learn's), fitted unless --hyper fixes it.
    Gp,
}

/// Arguments of `tidepool reconstruct`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The reconstruction.
    #[arg(long, value_enum)]
    method: Method,
    /// Sample file (original layout: Longitude,Latitude,Total Water Column (m)).
    #[arg(long, required_unless_present = "log", conflicts_with = "log")]
    samples: Option<PathBuf>,
    /// A vehicle's log instead: lon,lat,value[,time] rows anywhere in the area (a header
    /// names the columns), binned to the nearest cells, each the mean of its rows.
    #[arg(long)]
    log: Option<PathBuf>,
    /// A field file whose grid the estimate is made on.
    #[arg(long)]
    grid: PathBuf,
    /// Fix the GP hyperparameters instead of fitting: ell=UNITS,sf2=VAR,sn2=VAR (ell in grid
    /// units, 10 per cell: the paper's metres on its 10 m grid).
    #[arg(long)]
    hyper: Option<String>,
    /// Coordinates for V4: deg (the paper's, default), m or grid (10 units per cell). The GP
    /// always works in grid units.
    #[arg(long, default_value = "deg")]
    coords: CoordFrame,
    /// Output CSV (field layout); FILE.json is written beside it.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    let field = read_field_csv(&a.grid)?;
    let grid = field.grid();
    let (samples, binned) = match (&a.samples, &a.log) {
        (Some(path), _) => {
            let samples = read_samples_csv(path, grid)?;
            let dups = tidepool_core::io::duplicate_cells(&samples);
            if !dups.is_empty() {
                eprintln!(
                    "warning: {}: {} cells sampled more than once (V4 averages them; the GP \
                     keeps all)",
                    path.display(),
                    dups.len()
                );
            }
            (samples, None)
        }
        (None, Some(path)) => {
            let log = read_log_csv(path, grid)?;
            eprintln!("{}: {}", path.display(), log.summary());
            let note = json!({"rows": log.rows, "cells": log.samples.len(),
                "farthest_cells": log.farthest_cells, "binning": "nearest cell, mean"});
            (log.samples, Some(note))
        }
        (None, None) => bail!("give --samples or --log"),
    };
    let json_path = PathBuf::from(format!("{}.json", a.out.display()));
    match a.method {
        Method::V4 => {
            if a.hyper.is_some() {
                bail!("--hyper applies to --method gp only");
            }
            let est = V4Method { coords: a.coords }.reconstruct(&samples, grid)?;
            write_field_csv(&a.out, &est.field)?;
            write_json(
                &json_path,
                &json!({"method": "v4", "coords": a.coords, "samples": samples.len(),
                    "log": binned}),
            )?;
        }
        Method::Gp => {
            let mut m = GpMethod {
                with_variance: true,
                ..GpMethod::default()
            };
            if let Some(h) = &a.hyper {
                m.config.init = h.parse::<Hyper>().context("--hyper")?;
                m.config.tuning = Tuning::Fixed;
            }
            let est = m.reconstruct(&samples, grid)?;
            let var = est.var.as_deref().context("GP gave no variance")?;
            write_field_csv_with_variance(&a.out, &est.field, var)?;
            let fit = est.fit.context("GP gave no fit report")?;
            write_json(
                &json_path,
                &json!({
                    "method": "gp", "coords": CoordFrame::Grid, "samples": samples.len(),
                    "ell": fit.hyper.ell, "sf2": fit.hyper.sf2, "sn2": fit.hyper.sn2,
                    "lml": fit.lml, "fixed": a.hyper.is_some(), "diagnostics": fit,
                    "log": binned,
                }),
            )?;
        }
    }
    eprintln!("wrote {} and {}", a.out.display(), json_path.display());
    Ok(())
}
