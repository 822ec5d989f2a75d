//! `tidepool import`: a GeoTIFF written by GDAL's own gdal_translate becomes a scenario folder
//! that `simulate` then runs on, with the area's real coordinates in every file.

use std::fs;
use std::process::Command;

use crate::common::{ok, tidepool, tmp};

/// A 30 x 20 GeoTIFF in UTM zone 32 N (300 m pixels near 54 N), a smooth field of depths.
fn utm_geotiff(dir: &std::path::Path) -> std::path::PathBuf {
    let mut asc = String::from(
        "ncols 30\nnrows 20\nxllcorner 600000\nyllcorner 6000000\ncellsize 300\n\
         NODATA_value -9999\n",
    );
    for r in 0..20 {
        let row: Vec<String> = (0..30)
            .map(|c| {
                let (x, y) = (c as f64 / 6.0, r as f64 / 5.0);
                format!("{:.3}", -20.0 - 8.0 * x.sin() * y.cos() - c as f64 * 0.3)
            })
            .collect();
        asc += &(row.join(" ") + "\n");
    }
    let a = dir.join("depth.asc");
    fs::write(&a, asc).unwrap();
    let t = dir.join("depth.tif");
    let out = Command::new("gdal_translate")
        .args(["-q", "-a_srs", "EPSG:32632"])
        .arg(&a)
        .arg(&t)
        .output()
        .unwrap_or_else(|e| panic!("gdal_translate: {e}: ./scripts/test installs gdal-bin"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    t
}

#[test]
fn an_imported_geotiff_is_a_scenario_folder_that_simulate_runs_on() {
    let d = tmp("geotiff");
    let tif = utm_geotiff(&d);
    let out = d.join("area");
    // Two windows of 400 m cells, one scenario each (UTM 32 N, 100 km east of 9 E: near 10.6 E, 54.16 N).
    let import = ok(&[
        "import",
        tif.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--spacing",
        "400",
        "--window",
        "10.54,54.145,10.64,54.18",
        "--window",
        "10.55,54.15,10.66,54.185",
    ]);
    let said = String::from_utf8_lossy(&import.stdout);
    assert!(said.contains("scenario 2:"), "{said}");
    let manifest = fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"family\": \"field\""), "{manifest}");
    assert!(out.join("scenario_01.png").exists() && out.join("scenario_02.csv").exists());
    let header = fs::read_to_string(out.join("scenario_01.csv")).unwrap();
    let line2 = header.lines().nth(1).unwrap();
    assert!(
        line2.contains("dx_m=400,dy_m=400,lon0=10.54,lat0=54.145"),
        "{line2}"
    );
    let sim = d.join("sim");
    ok(&[
        "simulate",
        "--scenarios",
        out.to_str().unwrap(),
        "--planner",
        "entropy",
        "--budget",
        "40",
        "--max-waypoints",
        "8",
        "--out",
        sim.to_str().unwrap(),
    ]);
    // The samples carry the area's own lon/lat.
    let samples = fs::read_to_string(sim.join("entropy/scenario_01_samples.csv")).unwrap();
    let first: Vec<f64> = samples
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect();
    assert!(
        (10.54..10.64).contains(&first[0]) && (54.145..54.18).contains(&first[1]),
        "{first:?}"
    );
    // A window off the raster: one error naming the file.
    let bad = tidepool(&[
        "import",
        tif.to_str().unwrap(),
        "--out",
        d.join("bad").to_str().unwrap(),
        "--spacing",
        "400",
        "--window",
        "20,10,21,11",
    ]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && err.contains("depth.tif: the window"),
        "{err}"
    );
}
