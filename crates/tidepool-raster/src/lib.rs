//! Real rasters onto Tidepool grids: a band of a GeoTIFF, a variable of a NetCDF (CF) file,
//! or anything else GDAL reads, resampled onto a lon/lat grid of square or oblong cells in
//! the local metric of its latitude (`tidepool_core::Grid`).
//!
//! GDAL does the reading: the geotransform, the CRS (any: each cell centre's lon/lat is
//! transformed into the raster's own coordinates), nodata (`_FillValue` in NetCDF) and the
//! band's scale and offset (`scale_factor`/`add_offset`), which GDAL reports but does not
//! apply. Each cell takes the bilinear value of the four pixel centres around it (exactly a
//! pixel's value where the cell sits on its centre); a cell whose neighbourhood touches a
//! nodata pixel has no data and becomes land (the field's mask: never visited, revealed or
//! scored).

use std::path::Path;

use gdal::Dataset;
use gdal::Metadata as _;
use gdal::spatial_ref::{AxisMappingStrategy, CoordTransform, SpatialRef};
use tidepool_core::grid::CellSize;
pub use tidepool_core::grid::{Window, WindowError};
use tidepool_core::{Field, Grid};

/// The cells of the grid an import makes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cells {
    /// The raster's own pixels (a lon/lat raster only): one cell per pixel centre.
    Native,
    /// `cols` x `rows` cells from edge to edge of the window.
    Count {
        /// Columns.
        cols: usize,
        /// Rows.
        rows: usize,
    },
    /// Square cells of this many metres, from the window's south-west corner.
    Spacing(f64),
}

/// Which bands (NetCDF: time steps or other extra dimensions) become fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bands {
    /// Band `n` (1-based).
    One(usize),
    /// Every band, in order.
    All,
}

/// What to import from a raster.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// A NetCDF variable (or any GDAL subdataset's last name part); `None`: the file itself.
    pub variable: Option<String>,
    /// The bands to read.
    pub bands: Bands,
    /// The areas to cut out, one field each; empty: the whole raster.
    pub windows: Vec<Window>,
    /// The grid's cells.
    pub cells: Cells,
}

/// One imported field and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The field on its grid.
    pub field: Field,
    /// 1-based band.
    pub band: usize,
    /// The window it was cut from.
    pub window: Window,
    /// On a projected raster, each cell centre's x and y in the raster's own CRS (flat
    /// order), so a sample can be found in the raster it came from; `None` on a lon/lat one.
    pub projected_xy: Option<Vec<[f64; 2]>>,
}

/// What a raster is, as GDAL reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterInfo {
    /// GDAL's driver (`GTiff`, `netCDF`, ...).
    pub driver: String,
    /// Pixels across and down.
    pub size: (usize, usize),
    /// Number of bands.
    pub bands: usize,
    /// The CRS's name (and EPSG code, when it has one).
    pub crs: String,
    /// The nodata (fill) value of the raw pixels.
    pub nodata: Option<f64>,
    /// Scale and offset applied to the raw pixels.
    pub scale_offset: (f64, f64),
}

/// The fields of an import, the raster's description, and what the reader had to assume.
#[derive(Debug, Clone, PartialEq)]
pub struct Import {
    /// One field per window and band.
    pub fields: Vec<Imported>,
    /// The raster.
    pub info: RasterInfo,
    /// Assumptions and facts for the caller to show.
    pub notes: Vec<String>,
}

/// A raster that cannot be imported: the file and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct RasterError {
    /// The file as given.
    pub file: String,
    /// What is wrong.
    pub problem: Problem,
}

/// What is wrong with a raster or a request.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// GDAL could not open it.
    #[error("GDAL cannot read it: {0}")]
    Open(String),
    /// A NetCDF variable that is not in the file.
    #[error("no variable {name:?} (the file has: {known})")]
    NoVariable {
        /// The name asked for.
        name: String,
        /// The variables there are.
        known: String,
    },
    /// A file of several variables and none chosen.
    #[error("the file holds several variables; choose one with --var ({known})")]
    ChooseVariable {
        /// The variables there are.
        known: String,
    },
    /// A band beyond the raster's.
    #[error("no band {band}: the raster has {count}")]
    NoBand {
        /// The band asked for.
        band: usize,
        /// How many there are.
        count: usize,
    },
    /// No geotransform: the pixels are not tied to coordinates (or, in NetCDF, the
    /// coordinate variables are not evenly spaced).
    #[error(
        "no geotransform: its pixels are not tied to coordinates (a NetCDF file's lat/lon or \
         x/y must be evenly spaced)"
    )]
    NoGeotransform,
    /// No coordinate reference system.
    #[error(
        "no coordinate reference system: positions cannot be put on the earth (give the file \
         one, e.g. gdal_edit.py -a_srs EPSG:4326)"
    )]
    NoCrs,
    /// A rotated or sheared geotransform.
    #[error("a rotated or sheared grid (geotransform {0:?}): only north-up rasters")]
    Rotated([f64; 6]),
    /// The window does not overlap the raster.
    #[error(
        "the window {window} lies outside the raster (lon {west}..{east}, lat {south}..{north})"
    )]
    WindowOutside {
        /// The window.
        window: Window,
        /// The raster's west edge, degrees.
        west: f64,
        /// Its south edge.
        south: f64,
        /// Its east edge.
        east: f64,
        /// Its north edge.
        north: f64,
    },
    /// Every cell of a window has no data.
    #[error("band {band}, window {window}: every cell is nodata")]
    AllNoData {
        /// The band.
        band: usize,
        /// The window.
        window: Window,
    },
    /// A projected raster imported at its own pixels.
    #[error("a projected raster has no lon/lat pixels of its own: give --cells or --spacing")]
    NeedsCells,
    /// A grid that cannot be made (too few cells, a spacing larger than the window).
    #[error("{0}")]
    Grid(String),
    /// GDAL failed while reading.
    #[error("GDAL: {0}")]
    Gdal(String),
}

fn gdal_err(e: gdal::errors::GdalError) -> Problem {
    Problem::Gdal(e.to_string())
}

/// The variables (subdatasets) of a multi-variable file, by their last name part.
fn variables(ds: &Dataset) -> Vec<(String, String)> {
    ds.metadata_domain("SUBDATASETS")
        .unwrap_or_default()
        .iter()
        .filter_map(|item| {
            let (key, name) = item.split_once('=')?;
            key.ends_with("_NAME").then(|| {
                let short = name.rsplit(':').next().unwrap_or(name).to_string();
                (short, name.to_string())
            })
        })
        .collect()
}

fn open(path: &Path, variable: Option<&str>) -> Result<Dataset, Problem> {
    let ds = Dataset::open(path).map_err(|e| Problem::Open(e.to_string()))?;
    let vars = variables(&ds);
    let known = || {
        vars.iter()
            .map(|v| v.0.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match variable {
        Some(v) => match vars.iter().find(|(short, _)| short == v) {
            Some((_, full)) => Dataset::open(full).map_err(|e| Problem::Open(e.to_string())),
            None if vars.is_empty() && ds.raster_count() > 0 => {
                // A NetCDF file of one variable opens as that variable: its bands say its name.
                let own = ds
                    .rasterband(1)
                    .ok()
                    .and_then(|b| b.metadata_item("NETCDF_VARNAME", ""));
                match own {
                    Some(name) if name == v => Ok(ds),
                    Some(name) => Err(Problem::NoVariable {
                        name: v.to_string(),
                        known: name,
                    }),
                    None => Err(Problem::NoVariable {
                        name: v.to_string(),
                        known: "one unnamed band set; leave --var out".into(),
                    }),
                }
            }
            None => Err(Problem::NoVariable {
                name: v.to_string(),
                known: known(),
            }),
        },
        None if ds.raster_count() == 0 && !vars.is_empty() => {
            Err(Problem::ChooseVariable { known: known() })
        }
        None => Ok(ds),
    }
}

/// The pixel grid of a raster in its own CRS, and the way from lon/lat into it.
struct Pixels {
    gt: [f64; 6],
    size: (usize, usize),
    to_raster: CoordTransform,
    from_raster: CoordTransform,
    geographic: bool,
}

impl Pixels {
    /// Fractional pixel column and row of the raster-CRS point (`x`, `y`), pixel centres at
    /// whole numbers.
    fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        (
            (x - self.gt[0]) / self.gt[1] - 0.5,
            (y - self.gt[3]) / self.gt[5] - 0.5,
        )
    }

    /// Lon/lat of the raster-CRS points.
    fn to_lonlat(&self, xs: &mut [f64], ys: &mut [f64]) -> Result<(), Problem> {
        self.from_raster
            .transform_coords(xs, ys, &mut [])
            .map_err(gdal_err)
    }

    /// The raster's extent in lon/lat: the box inside the lon/lat of its outer pixel
    /// centres (for a projected raster, the largest lon/lat box its corners surround).
    fn extent(&self) -> Result<Window, Problem> {
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        let x = |c: f64| self.gt[0] + (c + 0.5) * self.gt[1];
        let y = |r: f64| self.gt[3] + (r + 0.5) * self.gt[5];
        let mut xs = [x(0.0), x(w - 1.0), x(0.0), x(w - 1.0)];
        let mut ys = [y(0.0), y(0.0), y(h - 1.0), y(h - 1.0)];
        self.to_lonlat(&mut xs, &mut ys)?;
        // Corners: 0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right.
        let (west, east) = (xs[0].max(xs[2]), xs[1].min(xs[3]));
        let (north, south) = if ys[0] > ys[2] {
            (ys[0].min(ys[1]), ys[2].max(ys[3]))
        } else {
            (ys[2].min(ys[3]), ys[0].max(ys[1]))
        };
        Ok(Window {
            west,
            south,
            east,
            north,
        })
    }
}

fn wgs84() -> Result<SpatialRef, Problem> {
    let mut s = SpatialRef::from_epsg(4326).map_err(gdal_err)?;
    s.set_axis_mapping_strategy(AxisMappingStrategy::TraditionalGisOrder);
    Ok(s)
}

fn pixels(ds: &Dataset, notes: &mut Vec<String>) -> Result<(Pixels, String), Problem> {
    let gt = ds.geo_transform().map_err(|_| Problem::NoGeotransform)?;
    if gt[2] != 0.0 || gt[4] != 0.0 {
        return Err(Problem::Rotated(gt));
    }
    let driver = ds.driver().short_name();
    let srs = match ds.spatial_ref() {
        Ok(s) if !s.to_wkt().unwrap_or_default().is_empty() => s,
        // CF: lat/lon coordinate variables without a grid_mapping mean WGS84 lon/lat.
        _ if driver == "netCDF" => {
            notes.push(
                "no grid_mapping: its lat/lon coordinates taken as WGS84 (the CF convention)"
                    .into(),
            );
            wgs84()?
        }
        _ => return Err(Problem::NoCrs),
    };
    let mut srs = srs;
    srs.set_axis_mapping_strategy(AxisMappingStrategy::TraditionalGisOrder);
    let name = srs
        .name()
        .ok()
        .filter(|n| !n.is_empty() && n != "unnamed" && n != "unknown")
        .or_else(|| srs.to_proj4().ok().map(|p| p.trim().to_string()))
        .unwrap_or_else(|| "an unnamed CRS".into());
    let crs = match srs.auth_code() {
        Ok(code) if code > 0 => format!("{name} (EPSG:{code})"),
        _ => name,
    };
    let geo = wgs84()?;
    let p = Pixels {
        gt,
        size: ds.raster_size(),
        to_raster: CoordTransform::new(&geo, &srs).map_err(gdal_err)?,
        from_raster: CoordTransform::new(&srs, &geo).map_err(gdal_err)?,
        geographic: srs.is_geographic(),
    };
    Ok((p, crs))
}

/// The grid of `cells` over `w`.
fn grid_of(w: &Window, cells: Cells, px: &Pixels) -> Result<Grid, Problem> {
    let grid = match cells {
        Cells::Native => {
            if !px.geographic {
                return Err(Problem::NeedsCells);
            }
            // The pixel centres inside the window (a window edge on a centre keeps it).
            let (eps, gt) = (1e-9, px.gt);
            let span = |a: f64, b: f64| (a.min(b), a.max(b));
            let (ca, cb) = span(
                (w.west - gt[0]) / gt[1] - 0.5,
                (w.east - gt[0]) / gt[1] - 0.5,
            );
            let (ra, rb) = span(
                (w.south - gt[3]) / gt[5] - 0.5,
                (w.north - gt[3]) / gt[5] - 0.5,
            );
            let (c_lo, c_hi) = ((ca - eps).ceil(), (cb + eps).floor());
            let (r_lo, r_hi) = ((ra - eps).ceil(), (rb + eps).floor());
            if c_hi < c_lo || r_hi < r_lo {
                return Err(Problem::Grid(format!(
                    "the window {w} holds no pixel centre"
                )));
            }
            // West column and south row: the smaller longitude and latitude of the two ends.
            let lon = |c: f64| gt[0] + (c + 0.5) * gt[1];
            let lat = |r: f64| gt[3] + (r + 0.5) * gt[5];
            Grid::in_degrees(
                (c_hi - c_lo) as usize + 1,
                (r_hi - r_lo) as usize + 1,
                [gt[1].abs(), gt[5].abs()],
                lon(c_lo).min(lon(c_hi)),
                lat(r_lo).min(lat(r_hi)),
            )
        }
        Cells::Count { cols, rows } => w.grid(CellSize::Count { cols, rows }),
        Cells::Spacing(m) => w.grid(CellSize::Spacing(m)),
    };
    grid.map_err(|e| Problem::Grid(e.to_string()))
}

/// Reads `request` from the raster at `path`.
pub fn import(path: &Path, request: &Request) -> Result<Import, RasterError> {
    let file = path.display().to_string();
    read(path, request).map_err(|problem| RasterError { file, problem })
}

fn read(path: &Path, req: &Request) -> Result<Import, Problem> {
    let ds = open(path, req.variable.as_deref())?;
    let mut notes = Vec::new();
    let (px, crs) = pixels(&ds, &mut notes)?;
    let count = ds.raster_count();
    let bands: Vec<usize> = match req.bands {
        Bands::One(b) if b >= 1 && b <= count => vec![b],
        Bands::One(band) => return Err(Problem::NoBand { band, count }),
        Bands::All => (1..=count).collect(),
    };
    let first = ds.rasterband(1).map_err(gdal_err)?;
    let nodata = first.no_data_value();
    let scale_offset = (first.scale().unwrap_or(1.0), first.offset().unwrap_or(0.0));
    let extent = px.extent()?;
    let windows = if req.windows.is_empty() {
        vec![extent]
    } else {
        req.windows.clone()
    };
    let mut fields = Vec::new();
    for w in &windows {
        if w.east < extent.west
            || w.west > extent.east
            || w.north < extent.south
            || w.south > extent.north
        {
            return Err(Problem::WindowOutside {
                window: *w,
                west: extent.west,
                south: extent.south,
                east: extent.east,
                north: extent.north,
            });
        }
        let grid = grid_of(w, req.cells, &px)?;
        // Every cell centre in the raster's coordinates, then in its pixels.
        let (mut xs, mut ys): (Vec<f64>, Vec<f64>) = grid
            .cells()
            .map(|c| {
                let [lon, lat] = grid.lonlat(c);
                (lon, lat)
            })
            .unzip();
        px.to_raster
            .transform_coords(&mut xs, &mut ys, &mut [])
            .map_err(gdal_err)?;
        let at: Vec<(f64, f64)> = xs.iter().zip(&ys).map(|(x, y)| px.pixel(*x, *y)).collect();
        // The pixel block that covers them.
        let (w_px, h_px) = (px.size.0 as i64, px.size.1 as i64);
        // The pixels from the lowest floor to the highest ceiling of `v`, within 0..n.
        let span = |v: &dyn Fn(&(f64, f64)) -> f64, n: i64| {
            let clamp = |x: f64| (x as i64).clamp(0, n - 1);
            let lo = at.iter().map(|p| clamp(v(p).floor())).min().unwrap_or(0);
            let hi = at.iter().map(|p| clamp(v(p).ceil())).max().unwrap_or(0);
            (lo, hi)
        };
        let (c0, c1) = span(&|p| p.0, w_px);
        let (r0, r1) = span(&|p| p.1, h_px);
        let (bw, bh) = ((c1 - c0 + 1) as usize, (r1 - r0 + 1) as usize);
        for &b in &bands {
            let band = ds.rasterband(b).map_err(gdal_err)?;
            let (scale, offset) = (band.scale().unwrap_or(1.0), band.offset().unwrap_or(0.0));
            let nd = band.no_data_value();
            let buf = band
                .read_as::<f64>((c0 as isize, r0 as isize), (bw, bh), (bw, bh), None)
                .map_err(gdal_err)?;
            let raw = buf.data();
            let value = |c: i64, r: i64| -> Option<f64> {
                if c < c0 || c > c1 || r < r0 || r > r1 {
                    return None;
                }
                let v = raw[(r - r0) as usize * bw + (c - c0) as usize];
                let missing = v.is_nan() || nd.is_some_and(|n| v == n);
                (!missing).then_some(v * scale + offset)
            };
            let mut values = Vec::with_capacity(grid.len());
            let mut land = Vec::with_capacity(grid.len());
            for &(pc, pr) in &at {
                let v = bilinear(pc, pr, w_px, h_px, &value);
                land.push(v.is_none());
                values.push(v.unwrap_or(f64::NAN));
            }
            if !land.contains(&false) {
                return Err(Problem::AllNoData {
                    band: b,
                    window: *w,
                });
            }
            let field =
                Field::with_land(grid, values, land).map_err(|e| Problem::Grid(e.to_string()))?;
            fields.push(Imported {
                field,
                band: b,
                window: *w,
                projected_xy: (!px.geographic)
                    .then(|| xs.iter().zip(&ys).map(|(&x, &y)| [x, y]).collect()),
            });
        }
    }
    let info = RasterInfo {
        driver: ds.driver().short_name(),
        size: px.size,
        bands: count,
        crs,
        nodata,
        scale_offset,
    };
    Ok(Import {
        fields,
        info,
        notes,
    })
}

/// The bilinear value at fractional pixel (`c`, `r`) from the pixel centres around it; a
/// pixel with no weight is not read (a point on a pixel centre is that pixel's value).
fn bilinear(
    c: f64,
    r: f64,
    w: i64,
    h: i64,
    value: &impl Fn(i64, i64) -> Option<f64>,
) -> Option<f64> {
    // Half a pixel beyond the outer centres is still the edge pixel's own.
    let eps = 1e-9;
    if !(c > -0.5 - eps && r > -0.5 - eps && c < w as f64 - 0.5 + eps && r < h as f64 - 0.5 + eps) {
        return None;
    }
    let c = c.clamp(0.0, (w - 1) as f64);
    let r = r.clamp(0.0, (h - 1) as f64);
    let (c0, r0) = (c.floor() as i64, r.floor() as i64);
    let (fc, fr) = (c - c0 as f64, r - r0 as f64);
    let mut sum = 0.0;
    for (dc, wc) in [(0, 1.0 - fc), (1, fc)] {
        for (dr, wr) in [(0, 1.0 - fr), (1, fr)] {
            let wgt = wc * wr;
            if wgt <= 1e-12 {
                continue;
            }
            sum += wgt * value(c0 + dc, r0 + dr)?;
        }
    }
    Some(sum)
}
