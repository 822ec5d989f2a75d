//! `tidepool import`: a real raster (a band of a GeoTIFF, a variable of a NetCDF file) to a
//! scenario folder that every command taking `--scenarios` reads (`tidepool_raster`).

use std::path::PathBuf;

use anyhow::Result;

/// Arguments of `tidepool import`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The raster: a GeoTIFF, a NetCDF (CF) file, or anything else GDAL reads.
    file: PathBuf,
    /// The scenario folder to write (fields, manifest, a picture of each).
    #[arg(long)]
    out: PathBuf,
    /// The NetCDF variable (or other subdataset) to read.
    #[arg(long = "var")]
    variable: Option<String>,
    /// The band to read, 1-based (NetCDF: the time step, or the step of another extra
    /// dimension).
    #[arg(long, default_value_t = 1)]
    band: usize,
    /// Every band, one scenario each (NetCDF: every time step).
    #[arg(long, conflicts_with = "band")]
    all_bands: bool,
    /// An area in WGS84 degrees, the centres of its outer cells: west,south,east,north.
    /// Repeatable, one scenario each (times each band). Default: the whole raster.
    #[arg(long = "window", value_name = "LON0,LAT0,LON1,LAT1")]
    windows: Vec<String>,
    /// Cells across and up, from edge to edge of the window: C,R.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "C,R",
        conflicts_with = "spacing"
    )]
    cells: Option<Vec<usize>>,
    /// Square cells of this many metres (in the local metric of the window's latitude).
    /// Without --cells or --spacing: the raster's own pixels (a lon/lat raster only).
    #[arg(long, value_name = "M")]
    spacing: Option<f64>,
}

#[cfg(feature = "gdal")]
pub fn run(a: Args) -> Result<()> {
    use anyhow::bail;
    use tidepool_core::io::{LoadedScenario, write_scenario_set};
    use tidepool_core::scenario::Family;
    use tidepool_raster::{Bands, Cells, Request, Window};

    let cells = match (&a.cells, a.spacing) {
        (Some(v), _) => match v[..] {
            [cols, rows] => Cells::Count { cols, rows },
            _ => bail!("--cells takes two numbers, C,R"),
        },
        (None, Some(m)) => Cells::Spacing(m),
        (None, None) => Cells::Native,
    };
    let windows = a
        .windows
        .iter()
        .map(|w| {
            w.parse::<Window>()
                .map_err(|e| anyhow::anyhow!("--window {e}"))
        })
        .collect::<Result<Vec<_>>>()?;
    let request = Request {
        variable: a.variable.clone(),
        bands: if a.all_bands {
            Bands::All
        } else {
            Bands::One(a.band)
        },
        windows,
        cells,
    };
    let imported = tidepool_raster::import(&a.file, &request)?;
    for n in &imported.notes {
        eprintln!("{}: {n}", a.file.display());
    }
    let info = &imported.info;
    eprintln!(
        "{}: {} raster, {} x {} pixels, {} band(s), {}, nodata {:?}, scale {} offset {}",
        a.file.display(),
        info.driver,
        info.size.0,
        info.size.1,
        info.bands,
        info.crs,
        info.nodata,
        info.scale_offset.0,
        info.scale_offset.1
    );
    let scenarios: Vec<LoadedScenario> = imported
        .fields
        .into_iter()
        .enumerate()
        .map(|(i, f)| LoadedScenario {
            id: i + 1,
            family: Family::Field,
            file: format!("scenario_{:02}.csv", i + 1),
            seed: None,
            spec: None,
            field: f.field,
        })
        .collect();
    write_scenario_set(&a.out, &scenarios, None)?;
    for s in &scenarios {
        crate::figures::scenario_picture(&a.out, s, &[])?;
        let g = s.field.grid();
        let (lo, hi) = s.field.range();
        println!(
            "scenario {}: {} x {} cells of {:.1} x {:.1} m from lon {}, lat {}; values {lo} to {hi}",
            s.id,
            g.cols(),
            g.rows(),
            g.dx_m(),
            g.dy_m(),
            g.lon0(),
            g.lat0()
        );
    }
    eprintln!("wrote {} scenarios to {}", scenarios.len(), a.out.display());
    Ok(())
}

#[cfg(not(feature = "gdal"))]
pub fn run(a: Args) -> Result<()> {
    anyhow::bail!(
        "{}: this tidepool was built without GDAL, which reads rasters: install it \
         (Debian: apt-get install libgdal-dev) and build with cargo build --release \
         --features gdal",
        a.file.display()
    )
}
