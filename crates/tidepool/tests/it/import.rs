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
    geotiff(dir, "depth", &asc, "EPSG:32632")
}

/// `asc` (an Esri ASCII grid) as `<name>.tif` in `srs`, written by GDAL's gdal_translate.
fn geotiff(dir: &std::path::Path, name: &str, asc: &str, srs: &str) -> std::path::PathBuf {
    let a = dir.join(format!("{name}.asc"));
    fs::write(&a, asc).unwrap();
    let t = dir.join(format!("{name}.tif"));
    let out = Command::new("gdal_translate")
        .args(["-q", "-a_srs", srs])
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
    // Each cell's x/y in the raster's UTM: what gdaltransform makes of the cell's lon/lat.
    let xy = fs::read_to_string(out.join("scenario_01_xy.csv")).unwrap();
    let mut lines = xy.lines();
    assert_eq!(lines.next(), Some("col,row,longitude,latitude,x,y"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let lonlat: String = rows
        .iter()
        .map(|r| format!("{} {}\n", r[2], r[3]))
        .collect();
    let mut gt = Command::new("gdaltransform")
        .args(["-s_srs", "EPSG:4326", "-t_srs", "EPSG:32632", "-output_xy"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("gdaltransform: {e}: ./scripts/test installs gdal-bin"));
    use std::io::Write as _;
    gt.stdin
        .take()
        .unwrap()
        .write_all(lonlat.as_bytes())
        .unwrap();
    let got = String::from_utf8(gt.wait_with_output().unwrap().stdout).unwrap();
    for (r, line) in rows.iter().zip(got.lines()) {
        let p: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            (p[0] - r[4]).abs() < 1e-3 && (p[1] - r[5]).abs() < 1e-3,
            "{r:?} vs {p:?}"
        );
    }
    assert_eq!(rows.len(), got.lines().count());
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

/// A 24 x 14 lon/lat GeoTIFF (0.01 degree pixels at 48 N) of elevations: GDAL's nodata in
/// the north-west corner, dry land (elevation above 0) in a block on the south edge, sea
/// below 0 elsewhere.
fn coast_geotiff(dir: &std::path::Path) -> std::path::PathBuf {
    let mut asc = String::from(
        "ncols 24\nnrows 14\nxllcorner -4.0\nyllcorner 48.0\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for r in 0..14 {
        // r counts lines from the north.
        let row: Vec<String> = (0..24)
            .map(|c| {
                if c < 4 && r < 3 {
                    "-9999".to_string()
                } else if (10..14).contains(&c) && r >= 9 {
                    "12.5".to_string()
                } else {
                    format!("{:.2}", -30.0 - 2.0 * c as f64 + r as f64)
                }
            })
            .collect();
        asc += &(row.join(" ") + "\n");
    }
    geotiff(dir, "coast", &asc, "EPSG:4326")
}

#[test]
fn nodata_and_dry_land_become_land_that_simulate_and_evaluate_keep_off() {
    let d = tmp("coast");
    let tif = coast_geotiff(&d);
    let area = d.join("area");
    let import = ok(&[
        "import",
        tif.to_str().unwrap(),
        "--out",
        area.to_str().unwrap(),
        "--land-above",
        "0",
    ]);
    let said = String::from_utf8_lossy(&import.stdout);
    // 12 nodata pixels and 20 dry ones, at the raster's own pixels.
    assert!(said.contains("; 32 land cells"), "{said}");
    let text = fs::read_to_string(area.join("scenario_01.csv")).unwrap();
    assert!(text.lines().nth(1).unwrap().ends_with(",land=32"), "{text}");
    // A lon/lat raster has no x/y of its own to write.
    assert!(!area.join("scenario_01_xy.csv").exists());
    let sim = d.join("sim");
    ok(&[
        "simulate",
        "--scenarios",
        area.to_str().unwrap(),
        "--planner",
        "mi",
        "--budget",
        "60",
        "--max-waypoints",
        "8",
        "--start=-3.995,48.135",
        "--maps",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(sim.join("maps/field_01_mi.png").exists());
    let run: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(sim.join("mi/scenario_01_run.json")).unwrap())
            .unwrap();
    // The start asked for is nodata (the north-west corner): the nearest water in metres is
    // 4 pixels east (4 x 744 m at 48 N), not 3 south (3 x 1,112 m).
    assert_eq!(run["start"], serde_json::json!({"col": 4, "row": 13}));
    let samples = run["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 60);
    for s in samples {
        let (c, r) = (
            s["cell"]["col"].as_u64().unwrap(),
            s["cell"]["row"].as_u64().unwrap(),
        );
        let nodata = c < 4 && r >= 11;
        let dry = (10..14).contains(&c) && r <= 4;
        assert!(!nodata && !dry, "a sample on land at ({c}, {r})");
    }
    let eval = d.join("eval");
    let e = ok(&[
        "evaluate",
        "--scenarios",
        area.to_str().unwrap(),
        "--runs",
        sim.to_str().unwrap(),
        "--coords",
        "grid",
        "--no-over-time",
        "--out",
        eval.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&e.stderr).contains("scored 1 runs"));
    // Every cell land is one clear error.
    let all = tidepool(&[
        "import",
        tif.to_str().unwrap(),
        "--out",
        d.join("dry").to_str().unwrap(),
        "--land-above",
        "-1000",
    ]);
    let err = String::from_utf8_lossy(&all.stderr);
    assert!(
        !all.status.success()
            && err.contains("coast.tif, scenario 1")
            && err.contains("every cell is land"),
        "{err}"
    );
}
