//! `tidepool import`: a real raster (a band of a GeoTIFF, a variable of a NetCDF file,
//! through `tidepool_raster`) or a CSV of scattered points (gridded by
//! `tidepool_core::io::grid_points_csv`) to a scenario folder that every command taking
//! `--scenarios` reads.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_core::Field;
use tidepool_core::grid::{CellSize, Window};
use tidepool_core::io::{LoadedScenario, grid_points_csv, write_scenario_set};
use tidepool_core::scenario::Family;

/// Arguments of `tidepool import`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The raster (a GeoTIFF, a NetCDF (CF) file, or anything else GDAL reads), or a .csv of
    /// scattered points (lon, lat, value), gridded onto --cells or --spacing in --window.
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
    #[arg(
        long = "window",
        value_name = "LON0,LAT0,LON1,LAT1",
        allow_hyphen_values = true
    )]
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
    /// Cells whose value is above this are land too (besides the raster's nodata): 0 for a
    /// raster of elevation above sea level, such as a topography-and-bathymetry grid.
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    land_above: Option<f64>,
}

pub fn run(a: Args) -> Result<()> {
    let windows = a
        .windows
        .iter()
        .map(|w| {
            w.parse::<Window>()
                .map_err(|e| anyhow::anyhow!("--window {e}"))
        })
        .collect::<Result<Vec<_>>>()?;
    let cells = match (&a.cells, a.spacing) {
        (Some(v), _) => match v[..] {
            [cols, rows] => Some(CellSize::Count { cols, rows }),
            _ => bail!("--cells takes two numbers, C,R"),
        },
        (None, Some(m)) => Some(CellSize::Spacing(m)),
        (None, None) => None,
    };
    let points = a
        .file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let (mut fields, projected) = if points {
        (from_points(&a, &windows, cells)?, Vec::new())
    } else {
        from_raster(&a, windows, cells)?
    };
    if let Some(level) = a.land_above {
        if !level.is_finite() {
            bail!("--land-above {level}: expected a finite number");
        }
        fields = fields
            .into_iter()
            .enumerate()
            .map(|(i, f)| {
                f.with_land_above(level)
                    .with_context(|| format!("{}, scenario {}", a.file.display(), i + 1))
            })
            .collect::<Result<_>>()?;
    }
    let scenarios: Vec<LoadedScenario> = fields
        .into_iter()
        .enumerate()
        .map(|(i, field)| LoadedScenario {
            id: i + 1,
            family: Family::Field,
            file: format!("scenario_{:02}.csv", i + 1),
            seed: None,
            spec: None,
            field,
        })
        .collect();
    write_scenario_set(&a.out, &scenarios, None)?;
    for (s, xy) in scenarios.iter().zip(&projected) {
        if let Some(xy) = xy {
            let file = a.out.join(format!("scenario_{:02}_xy.csv", s.id));
            std::fs::write(&file, projected_csv(&s.field, xy))
                .with_context(|| format!("writing {}", file.display()))?;
        }
    }
    for s in &scenarios {
        crate::figures::scenario_picture(&a.out, s, &[])?;
        let g = s.field.grid();
        let (lo, hi) = s.field.range();
        let land = s.field.land_count();
        println!(
            "scenario {}: {} x {} cells of {:.1} x {:.1} m from lon {}, lat {}; values {lo} to \
             {hi}; {land} land cells",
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

/// Each cell's place in a projected raster's own CRS: `col,row,longitude,latitude,x,y`.
fn projected_csv(field: &Field, xy: &[[f64; 2]]) -> String {
    let g = field.grid();
    let mut out = String::from("col,row,longitude,latitude,x,y\n");
    for (c, p) in g.cells().zip(xy) {
        let [lon, lat] = g.lonlat(c);
        out += &format!("{},{},{lon},{lat},{},{}\n", c.col, c.row, p[0], p[1]);
    }
    out
}

/// Scattered points (lon, lat, value) gridded onto each window's grid.
fn from_points(a: &Args, windows: &[Window], cells: Option<CellSize>) -> Result<Vec<Field>> {
    let Some(cells) = cells else {
        bail!(
            "{}: points need a grid: give --cells C,R or --spacing M",
            a.file.display()
        );
    };
    if windows.is_empty() {
        bail!(
            "{}: points need the area: give --window LON0,LAT0,LON1,LAT1",
            a.file.display()
        );
    }
    let text = std::fs::read_to_string(&a.file)
        .with_context(|| format!("reading {}", a.file.display()))?;
    let source = a.file.display().to_string();
    let mut fields = Vec::new();
    for w in windows {
        let grid = w.grid(cells).context("--cells/--spacing")?;
        let g = grid_points_csv(&text, &grid, &source)?;
        eprintln!(
            "{}: {} points in {} of {} cells (the mean of each cell's points); the other cells \
             by V4 in grid units",
            a.file.display(),
            g.points,
            g.cells_with_points,
            grid.len()
        );
        fields.push(g.field);
    }
    Ok(fields)
}

/// The fields of a raster, with each cell's x/y in the raster's CRS when it is projected.
type RasterFields = (Vec<Field>, Vec<Option<Vec<[f64; 2]>>>);

#[cfg(feature = "gdal")]
fn from_raster(a: &Args, windows: Vec<Window>, cells: Option<CellSize>) -> Result<RasterFields> {
    use tidepool_raster::{Bands, Cells, Request};

    let request = Request {
        variable: a.variable.clone(),
        bands: if a.all_bands {
            Bands::All
        } else {
            Bands::One(a.band)
        },
        windows,
        cells: match cells {
            Some(CellSize::Count { cols, rows }) => Cells::Count { cols, rows },
            Some(CellSize::Spacing(m)) => Cells::Spacing(m),
            None => Cells::Native,
        },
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
    Ok(imported
        .fields
        .into_iter()
        .map(|f| (f.field, f.projected_xy))
        .unzip())
}

#[cfg(not(feature = "gdal"))]
fn from_raster(a: &Args, _: Vec<Window>, _: Option<CellSize>) -> Result<RasterFields> {
    bail!(
        "{}: this tidepool was built without GDAL, which reads rasters: install it \
         (Debian: apt-get install libgdal-dev) and build with cargo build --release \
         --features gdal (CSV points need neither)",
        a.file.display()
    )
}
