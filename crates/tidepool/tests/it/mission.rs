//! `tidepool mission`: a robot's run on a field with land (and a virtual participant's) goes
//! out as GeoJSON, a QGroundControl `.plan`, a `QGC WPL 110` file and a CSV, and the field's
//! own readers take them: pymavlink's `mavwp` loads the WPL, `geojson` validates the GeoJSON
//! and `shapely` finds its track clear of the land; the `.plan` has QGC's documented structure.

use std::fs;
use std::process::Command;

use crate::common::{ok, s, tidepool, tmp};

/// Reads the four files back with Python's own readers; prints what they found.
const READ_BACK: &str = r#"
import json, sys
import geojson
from shapely.geometry import LineString, shape, box
from shapely.ops import unary_union
from pymavlink import mavwp

d = sys.argv[1]
rows = [l.split(',') for l in open(d + '/m.csv').read().splitlines()[1:]]
steer = [(float(r[1]), float(r[2])) for r in rows]
want = [(float(r[1]), float(r[2])) for r in rows if r[3] == 'waypoint']
assert len(steer) > len(want), 'a leg round the wall has corners to steer by'
land = json.load(open(d + '/land.json'))
squares = unary_union([box(*b) for b in land])

wp = mavwp.MAVWPLoader()
n = wp.load(d + '/m.waypoints')
assert n == len(steer) + 2, (n, len(steer))  # home, a speed change, the points to steer by
assert wp.wp(1).command == 178 and abs(wp.wp(1).param2 - 1.5) < 1e-9
for i, (lon, lat) in enumerate(steer):
    w = wp.wp(i + 2)
    assert w.command == 16 and w.frame == 3, (w.command, w.frame)
    assert abs(w.x - lat) < 1e-7 and abs(w.y - lon) < 1e-7 and abs(w.z + 2.0) < 1e-9, (w, lon, lat)

g = geojson.loads(open(d + '/m.geojson').read())
assert g.is_valid, g.errors()
track = [f for f in g['features'] if f['properties']['kind'] == 'track'][0]
pts = [f for f in g['features'] if f['properties']['kind'] == 'waypoint']
# The geojson package rounds coordinates to 6 decimals as it reads (0.1 m).
assert len(pts) == len(want)
for p, (lon, lat) in zip(pts, want):
    x, y = p['geometry']['coordinates']
    assert abs(x - lon) < 1e-6 and abs(y - lat) < 1e-6, (x, y, lon, lat)
line = shape(track['geometry'])
assert line.geom_type == 'LineString' and line.is_valid
assert line.intersection(squares).length < 1e-12, line.intersection(squares).length
# ... while straight lines between the waypoints would cross it: the legs went round.
start = [f for f in g['features'] if f['properties']['kind'] == 'start'][0]
straight = LineString([start['geometry']['coordinates']] + [p['geometry']['coordinates'] for p in pts])
assert straight.intersection(squares).length > 0
for p in pts:
    assert all(len(c) == 2 for c in p['properties']['planned'])
# The vehicle drives straight from item to item of the WPL (from the start): clear of land.
driven = LineString([start['geometry']['coordinates']] + [(wp.wp(i).y, wp.wp(i).x) for i in range(2, n)])
assert driven.intersection(squares).length < 1e-12, driven.intersection(squares).length

plan = json.load(open(d + '/m.plan'))
assert plan['fileType'] == 'Plan' and plan['version'] == 1
m = plan['mission']
assert m['version'] == 2 and len(m['plannedHomePosition']) == 3
items = [i for i in m['items'] if i['command'] == 16]
assert len(items) == len(steer)
for i, (lon, lat) in zip(items, steer):
    assert i['type'] == 'SimpleItem' and len(i['params']) == 7
    assert abs(i['params'][4] - lat) < 1e-9 and abs(i['params'][5] - lon) < 1e-9
print('read back', n, 'items;', len(line.coords), 'track points clear of', len(land), 'land cells')
"#;

#[test]
fn a_run_round_land_goes_out_in_formats_that_pymavlink_geojson_and_shapely_read() {
    let d = tmp("mission");
    // The paper's grid with a wall of land at column 20, open at the top.
    let area = d.join("area");
    let field = crate::common::walled_scenario(&area, |c, r| {
        10.0 + (c as f64 / 6.0).sin() * 5.0 + r as f64 * 0.2
    });
    let g = *field.grid();
    // The land cells as lon/lat boxes for shapely.
    let (hx, hy) = (5.0 / g.metric().lon_deg_m, 5.0 / g.metric().lat_deg_m);
    let boxes: Vec<[f64; 4]> = g
        .cells()
        .filter(|&c| field.is_land(c))
        .map(|c| {
            let [lon, lat] = g.lonlat(c);
            [lon - hx, lat - hy, lon + hx, lat + hy]
        })
        .collect();
    fs::write(d.join("land.json"), serde_json::to_string(&boxes).unwrap()).unwrap();
    let runs = d.join("runs");
    ok(&[
        "simulate",
        "--scenarios",
        s(&area),
        "--planner",
        "mi",
        "--budget",
        "80",
        "--max-waypoints",
        "8",
        "--out",
        s(&runs),
    ]);
    let run = runs.join("mi/scenario_01_run.json");
    let field = area.join("scenario_01.csv");
    for ext in ["geojson", "plan", "waypoints", "csv"] {
        let out = d.join(format!("m.{ext}"));
        ok(&[
            "mission",
            "--run",
            s(&run),
            "--grid",
            s(&field),
            "--out",
            s(&out),
            "--depth",
            "2",
            "--speed",
            "1.5",
        ]);
    }
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| {
        panic!("TIDEPOOL_TEST_PYTHON is not set: run ./scripts/test, which makes a Python with pymavlink, geojson and shapely")
    });
    // The readers are the test command's to install; here only checked, by name.
    let has = Command::new(&py)
        .args(["-c", "import pymavlink, geojson, shapely"])
        .output()
        .unwrap_or_else(|e| panic!("{py}: {e}: run ./scripts/test"));
    assert!(
        has.status.success(),
        "{py} lacks pymavlink, geojson or shapely: run ./scripts/test, which installs them\n{}",
        String::from_utf8_lossy(&has.stderr)
    );
    let out = Command::new(&py)
        .arg("-c")
        .arg(READ_BACK)
        .arg(&d)
        .output()
        .unwrap_or_else(|e| panic!("{py}: {e}: run ./scripts/test"));
    assert!(
        out.status.success(),
        "the readers refused the files:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("read back"));
    // A participant's run (a virtual one, in the files `export` writes for people) too.
    let ag = d.join("agents");
    ok(&[
        "agents",
        "--participants",
        "1",
        "--scenarios",
        s(&area),
        "--out",
        s(&ag),
    ]);
    let theirs = ag.join("agent-01-coverage/scenario_01_run.json");
    let rec: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&theirs).unwrap()).unwrap();
    let n = rec["waypoints"].as_array().unwrap().len();
    let (wpl, csv) = (d.join("agent.waypoints"), d.join("agent.csv"));
    for out in [&wpl, &csv] {
        ok(&[
            "mission",
            "--run",
            s(&theirs),
            "--grid",
            s(&field),
            "--out",
            s(out),
        ]);
    }
    // Every waypoint, and the corners of any leg round the wall, one item each.
    let points = fs::read_to_string(&csv).unwrap().lines().count() - 1;
    let waypoints = fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .filter(|l| l.ends_with(",waypoint"))
        .count();
    assert_eq!(waypoints, n);
    let load =
        "import sys; from pymavlink import mavwp; print(mavwp.MAVWPLoader().load(sys.argv[1]))";
    let got = Command::new(&py)
        .args(["-c", load])
        .arg(&wpl)
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&got.stdout).trim(),
        (points + 1).to_string(),
        "home + {points} points for {n} waypoints"
    );
    // A run that is no path, and a waypoint on land, are clear errors.
    let lattice = d.join("lattice");
    ok(&[
        "simulate",
        "--scenarios",
        s(&area),
        "--planner",
        "lattice",
        "--out",
        s(&lattice),
    ]);
    let e = tidepool(&[
        "mission",
        "--run",
        s(&lattice.join("lattice/scenario_01_run.json")),
        "--grid",
        s(&field),
        "--out",
        s(&d.join("x.csv")),
    ]);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success() && err.contains("no waypoints"), "{err}");
    let text = fs::read_to_string(&run).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["waypoints"][0] = serde_json::json!({"col": 20, "row": 5});
    let bad = d.join("bad_run.json");
    fs::write(&bad, v.to_string()).unwrap();
    let e = tidepool(&[
        "mission",
        "--run",
        s(&bad),
        "--grid",
        s(&field),
        "--out",
        s(&d.join("x.csv")),
    ]);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(
        !e.status.success()
            && err.contains("bad_run.json")
            && err.contains("waypoint 1 (col 20, row 5) is land"),
        "{err}"
    );
}
