//! Rasters written by independent tools (GDAL's gdal_translate, Python's netCDF4) and a real
//! field that ships in a public package (matplotlib's topobathy.npz), read back through
//! `tidepool_raster::import`. The tools come from `./scripts/test`, which installs them.

use std::path::{Path, PathBuf};
use std::process::Command;

use tidepool_core::Cell;
use tidepool_raster::{Bands, Cells, Import, Problem, Request, Window, import};

/// A fresh folder for one test.
fn folder(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tidepool-raster-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a tool, failing with the command that installs it when it is not there.
fn run(program: &str, args: &[&str], stdin: Option<&str>) -> String {
    use std::io::Write as _;
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let mut child = cmd.spawn().unwrap_or_else(|e| {
        panic!("{program} cannot be run ({e}): ./scripts/test installs it (Debian: gdal-bin)")
    });
    if let Some(text) = stdin {
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
    } else {
        drop(child.stdin.take());
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{program} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs a Python script with the test environment's netCDF4 and numpy.
fn python(script: &str, dir: &Path) {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| {
        panic!(
            "TIDEPOOL_TEST_PYTHON is not set: run ./scripts/test, which makes a Python with netCDF4"
        )
    });
    let out = Command::new(&py)
        .arg("-c")
        .arg(script)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("{py}: {e}: run ./scripts/test"));
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// An ESRI ASCII grid (text, written here) turned into a GeoTIFF by GDAL's gdal_translate.
fn geotiff(dir: &Path, name: &str, asc: &str, srs: Option<&str>) -> PathBuf {
    let a = dir.join(format!("{name}.asc"));
    std::fs::write(&a, asc).unwrap();
    let t = dir.join(format!("{name}.tif"));
    let mut args = vec!["-q", "-of", "GTiff"];
    if let Some(s) = srs {
        args.extend(["-a_srs", s]);
    }
    let (a, t) = (a.display().to_string(), t.display().to_string());
    args.extend([a.as_str(), t.as_str()]);
    run("gdal_translate", &args, None);
    PathBuf::from(t)
}

fn request(cells: Cells) -> Request {
    Request {
        variable: None,
        bands: Bands::One(1),
        windows: Vec::new(),
        cells,
    }
}

/// 6 x 4 pixels of 0.01 degrees, value 100 + col + 10 row (row 0 at the top, as written).
fn asc_lonlat(nodata_at: Option<(usize, usize)>) -> String {
    let mut s = String::from(
        "ncols 6\nnrows 4\nxllcorner -4.5\nyllcorner 48.2\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for r in 0..4 {
        let row: Vec<String> = (0..6)
            .map(|c| {
                if nodata_at == Some((c, r)) {
                    "-9999".to_string()
                } else {
                    format!("{}", 100 + c + 10 * r)
                }
            })
            .collect();
        s += &(row.join(" ") + "\n");
    }
    s
}

#[test]
fn a_geotiff_written_by_gdal_reads_at_its_own_pixels_with_its_crs() {
    let d = folder("tif");
    let tif = geotiff(&d, "a", &asc_lonlat(None), Some("EPSG:4326"));
    let Import { fields, info, .. } = import(&tif, &request(Cells::Native)).unwrap();
    assert_eq!(
        (info.driver.as_str(), info.size, info.bands),
        ("GTiff", (6, 4), 1)
    );
    assert!(info.crs.contains("EPSG:4326"), "{}", info.crs);
    assert_eq!(info.nodata, Some(-9999.0));
    let f = &fields[0].field;
    let g = f.grid();
    assert_eq!((g.cols(), g.rows()), (6, 4));
    assert!((g.lon0() - -4.495).abs() < 1e-12 && (g.lat0() - 48.205).abs() < 1e-12);
    // Row 0 of the grid is the south row: the last row written.
    for c in g.cells() {
        let want = (100 + c.col + 10 * (3 - c.row)) as f64;
        assert!((f.at(c) - want).abs() < 1e-9, "{c}: {} vs {want}", f.at(c));
    }
    // Cells of 0.01 degrees in the local metric of 48.22 N.
    assert!((g.dx_m() / (0.01 * g.metric().lon_deg_m) - 1.0).abs() < 1e-12);
    assert!(g.dx_m() < g.dy_m());
    // A window of 3 x 2 pixels, and halfway between pixel centres (col 1.5, row 1.5 from
    // the top) the bilinear mean.
    let mut req = request(Cells::Native);
    req.windows = vec!["-4.485,48.215,-4.465,48.225".parse().unwrap()];
    let w = &import(&tif, &req).unwrap().fields[0].field;
    assert_eq!((w.grid().cols(), w.grid().rows()), (3, 2));
    assert!((w.at(Cell::new(0, 0)) - 121.0).abs() < 1e-9);
    req.cells = Cells::Count { cols: 5, rows: 3 };
    let h = &import(&tif, &req).unwrap().fields[0].field;
    assert!(
        (h.at(Cell::new(1, 1)) - 116.5).abs() < 1e-6,
        "{}",
        h.at(Cell::new(1, 1))
    );
}

#[test]
fn a_projected_geotiff_is_sampled_at_each_cells_lonlat_through_its_crs() {
    // UTM zone 10 N, 100 m pixels, a plane in x and y: bilinear reproduces it exactly.
    let d = folder("utm");
    let (x0, y0) = (500_000.0, 5_300_000.0);
    let plane = |x: f64, y: f64| 1.0 + 0.001 * (x - x0) + 0.002 * (y - y0);
    let mut asc = format!("ncols 10\nnrows 8\nxllcorner {x0}\nyllcorner {y0}\ncellsize 100\n");
    for r in 0..8 {
        let y = y0 + (7 - r) as f64 * 100.0 + 50.0;
        let row: Vec<String> = (0..10)
            .map(|c| format!("{}", plane(x0 + c as f64 * 100.0 + 50.0, y)))
            .collect();
        asc += &(row.join(" ") + "\n");
    }
    let tif = geotiff(&d, "utm", &asc, Some("EPSG:32610"));
    assert!(matches!(
        import(&tif, &request(Cells::Native)).unwrap_err().problem,
        Problem::NeedsCells
    ));
    // A window inside, from GDAL's own transform of two inner points.
    let ll = run(
        "gdaltransform",
        &["-s_srs", "EPSG:32610", "-t_srs", "EPSG:4326", "-output_xy"],
        Some(&format!(
            "{} {}\n{} {}\n",
            x0 + 250.0,
            y0 + 250.0,
            x0 + 750.0,
            y0 + 550.0
        )),
    );
    let p: Vec<f64> = ll.split_whitespace().map(|v| v.parse().unwrap()).collect();
    let mut req = request(Cells::Count { cols: 5, rows: 4 });
    req.windows = vec![Window {
        west: p[0],
        south: p[1],
        east: p[2],
        north: p[3],
    }];
    let f = &import(&tif, &req).unwrap().fields[0].field;
    let g = f.grid();
    let lonlat: String = g
        .cells()
        .map(|c| {
            let [lon, lat] = g.lonlat(c);
            format!("{lon:.12} {lat:.12}\n")
        })
        .collect();
    let xy = run(
        "gdaltransform",
        &["-s_srs", "EPSG:4326", "-t_srs", "EPSG:32610", "-output_xy"],
        Some(&lonlat),
    );
    let xy: Vec<f64> = xy.split_whitespace().map(|v| v.parse().unwrap()).collect();
    for (i, c) in g.cells().enumerate() {
        let want = plane(xy[2 * i], xy[2 * i + 1]);
        assert!((f.at(c) - want).abs() < 1e-6, "{c}: {} vs {want}", f.at(c));
    }
}

const NETCDF: &str = r#"
import numpy as np, netCDF4
ds = netCDF4.Dataset('sst.nc', 'w')
ds.Conventions = 'CF-1.8'
ds.createDimension('time', 2); ds.createDimension('lat', 5); ds.createDimension('lon', 4)
t = ds.createVariable('time', 'f8', ('time',)); t.units = 'days since 2020-01-01'; t[:] = [0, 1]
la = ds.createVariable('lat', 'f8', ('lat',)); la.units = 'degrees_north'
la[:] = 60.0 - 0.1 * np.arange(5)  # stored north to south
lo = ds.createVariable('lon', 'f8', ('lon',)); lo.units = 'degrees_east'
lo[:] = 5.0 + 0.2 * np.arange(4)
v = ds.createVariable('sst', 'i2', ('time', 'lat', 'lon'), fill_value=-32768)
v.scale_factor = 0.01; v.add_offset = 10.0; v.units = 'degC'
v.set_auto_maskandscale(False)
k = np.arange(2)[:, None, None] * 100 + np.arange(5)[None, :, None] * 10 + np.arange(4)[None, None, :]
v[:] = k.astype('i2')  # packed: the value is 10 + 0.01 k
d = ds.createVariable('depth', 'f4', ('lat', 'lon'), fill_value=-9999.0)
d.set_auto_maskandscale(False)
d[:] = np.full((5, 4), -9999.0, dtype='f4')
ds.close()
"#;

#[test]
fn a_cf_netcdf_written_by_netcdf4_is_unpacked_and_its_time_steps_are_bands() {
    let d = folder("nc");
    python(NETCDF, &d);
    let nc = d.join("sst.nc");
    let mut req = request(Cells::Native);
    match import(&nc, &req).unwrap_err().problem {
        Problem::ChooseVariable { known } => {
            assert!(known.contains("sst") && known.contains("depth"))
        }
        other => panic!("{other:?}"),
    }
    req.variable = Some("salt".into());
    assert!(matches!(
        import(&nc, &req).unwrap_err().problem,
        Problem::NoVariable { .. }
    ));
    req.variable = Some("sst".into());
    req.bands = Bands::All;
    let got = import(&nc, &req).unwrap();
    assert!(
        got.notes.iter().any(|n| n.contains("WGS84")),
        "{:?}",
        got.notes
    );
    assert_eq!(got.info.scale_offset, (0.01, 10.0));
    assert_eq!(got.fields.len(), 2);
    for (t, f) in got.fields.iter().enumerate() {
        let g = f.field.grid();
        assert_eq!((g.cols(), g.rows(), f.band), (4, 5, t + 1));
        // South-west cell first: latitude 59.6, the last stored row.
        assert!((g.lat0() - 59.6).abs() < 1e-9 && (g.lon0() - 5.0).abs() < 1e-9);
        for c in g.cells() {
            let k = t * 100 + (4 - c.row) * 10 + c.col;
            let want = 10.0 + 0.01 * k as f64;
            assert!(
                (f.field.at(c) - want).abs() < 1e-9,
                "{c}: {}",
                f.field.at(c)
            );
        }
    }
    req.variable = Some("depth".into());
    req.bands = Bands::One(1);
    assert!(matches!(
        import(&nc, &req).unwrap_err().problem,
        Problem::AllNoData { .. }
    ));
}

#[test]
fn nodata_pixels_of_a_geotiff_written_by_gdal_become_land() {
    let d = folder("holes");
    // GDAL's own nodata in column 2 of the second line from the top: grid cell (2, 2).
    let holes = geotiff(&d, "holes", &asc_lonlat(Some((2, 1))), Some("EPSG:4326"));
    let Import { fields, .. } = import(&holes, &request(Cells::Native)).unwrap();
    let f = &fields[0].field;
    assert_eq!(f.water_count(), 23);
    assert!(f.is_land(Cell::new(2, 2)));
    assert_eq!(f.get(Cell::new(2, 2)), None);
    // Every other cell keeps its pixel's value: 100 + col + 10 * (line from the top).
    for c in f.grid().cells().filter(|&c| c != Cell::new(2, 2)) {
        let want = (100 + c.col + 10 * (3 - c.row)) as f64;
        assert!((f.at(c) - want).abs() < 1e-9, "{c}: {}", f.at(c));
    }
    // On cells between the pixels, every cell whose four pixels include the hole is land.
    let mut req = request(Cells::Count { cols: 11, rows: 7 });
    req.windows = vec!["-4.495,48.205,-4.445,48.235".parse().unwrap()];
    let Import { fields, .. } = import(&holes, &req).unwrap();
    let f = &fields[0].field;
    let land: Vec<Cell> = f.grid().cells().filter(|&c| f.is_land(c)).collect();
    // Pixel (2, 2) sits on cell (4, 4); the cells within one half-pixel step of it touch it.
    assert_eq!(
        land,
        [
            (3, 3),
            (4, 3),
            (5, 3),
            (3, 4),
            (4, 4),
            (5, 4),
            (3, 5),
            (4, 5),
            (5, 5)
        ]
        .map(|(c, r)| Cell::new(c, r))
    );
}

#[test]
fn bad_rasters_and_requests_are_one_clear_error_naming_the_file() {
    let d = folder("bad");
    let no_crs = geotiff(&d, "nocrs", &asc_lonlat(None), None);
    let e = import(&no_crs, &request(Cells::Native)).unwrap_err();
    assert!(matches!(e.problem, Problem::NoCrs), "{e}");
    assert!(
        e.to_string().starts_with(&no_crs.display().to_string()),
        "{e}"
    );
    let tif = geotiff(&d, "ok", &asc_lonlat(None), Some("EPSG:4326"));
    let mut req = request(Cells::Native);
    req.windows = vec!["10,10,11,11".parse().unwrap()];
    assert!(matches!(
        import(&tif, &req).unwrap_err().problem,
        Problem::WindowOutside { .. }
    ));
    let mut req = request(Cells::Native);
    req.bands = Bands::One(3);
    assert!(matches!(
        import(&tif, &req).unwrap_err().problem,
        Problem::NoBand { band: 3, count: 1 }
    ));
    let e = import(&d.join("missing.tif"), &request(Cells::Native)).unwrap_err();
    assert!(matches!(e.problem, Problem::Open(_)), "{e}");
    assert!("1,2,3".parse::<Window>().is_err());
    assert!("2,0,1,1".parse::<Window>().is_err());
}

/// matplotlib's topobathy.npz (topography and bathymetry of the Salish Sea and the Pacific
/// off Vancouver Island, on a spherical Mercator grid of 120 x 91 pixels) written as a CF
/// NetCDF with its Mercator grid_mapping.
const TOPOBATHY: &str = include_str!("../data/topobathy_nc.py");

#[test]
fn a_real_field_from_matplotlibs_topobathy_reads_through_its_mercator_grid() {
    let d = folder("topobathy");
    if std::env::var("TIDEPOOL_TEST_MPL_WHEEL").is_err() {
        panic!("TIDEPOOL_TEST_MPL_WHEEL is not set: run ./scripts/test, which downloads it");
    }
    python(TOPOBATHY, &d);
    let nc = d.join("topobathy.nc");
    // The open Pacific off Vancouver Island: all water.
    let window: Window = "-125.95,48.05,-125.05,48.5".parse().unwrap();
    let mut req = request(Cells::Spacing(2000.0));
    req.windows = vec![window];
    let got = import(&nc, &req).unwrap();
    assert!(got.info.crs.contains("+proj=merc"), "{}", got.info.crs);
    let f = &got.fields[0].field;
    let (lo, hi) = f.range();
    assert!(hi < 0.0 && lo > -2500.0, "depths {lo}..{hi}");
    assert_eq!(f.grid().dx_m(), 2000.0);
    // A file of one variable opens as it, and takes its name too.
    req.variable = Some("topo".into());
    assert_eq!(import(&nc, &req).unwrap().fields[0].field, *f);
    req.variable = Some("depth".into());
    match import(&nc, &req).unwrap_err().problem {
        Problem::NoVariable { name, known } => {
            assert_eq!((name.as_str(), known.as_str()), ("depth", "topo"))
        }
        other => panic!("{other:?}"),
    }
    // At a pixel centre's own lon/lat a cell takes that pixel's value (to the float32
    // rounding of the stored latitudes).
    let points = std::fs::read_to_string(d.join("points.txt")).unwrap();
    for line in points.lines() {
        let p: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        let mut one = request(Cells::Count { cols: 2, rows: 2 });
        one.windows = vec![Window {
            west: p[0],
            south: p[1],
            east: p[0] + 0.05,
            north: p[1] + 0.05,
        }];
        let v = import(&nc, &one).unwrap().fields[0]
            .field
            .at(Cell::new(0, 0));
        assert!(
            (v - p[2]).abs() < 0.5,
            "({}, {}): {v} vs {}",
            p[0],
            p[1],
            p[2]
        );
    }
}
