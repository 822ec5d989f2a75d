//! `tidepool pilot` with a vehicle in its loop: a simulated vehicle drives it over HTTP,
//! on the cell centres without noise (its run equals `simulate`'s, through a SIGKILL of the
//! pilot that loses nothing) and with position and sensor noise on a real imported field
//! (matplotlib's topobathy, with land); bad batches are refused changing nothing; `pilot
//! replay` of its log gives its run; its mission files are read by pymavlink and geojson.

use std::fs;
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};

use serde_json::Value;
use tidepool_core::Cell;
use tidepool_core::io::read_field_csv;
use tidepool_core::path::Fix;
use tidepool_pilot::vehicle::{PilotClient, Vehicle, VehicleConfig, drive, drive_from_start};

use crate::common::{listening_addr, ok, s, tidepool, tmp};

/// `tidepool pilot --state <state> <args> --listen 127.0.0.1:0`: the child and its address.
fn pilot(state: &Path, args: &[&str]) -> (Child, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args(["pilot", "--state", s(state), "--listen", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("tidepool pilot starts");
    let addr = listening_addr(&mut child, "http").parse().unwrap();
    (child, addr)
}

fn token(state: &Path) -> String {
    fs::read_to_string(state.join("token")).unwrap()
}

fn run_json(path: &Path) -> Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

fn quiet(_: &Value) {}

/// The Python of the test command, checked for the mission files' readers.
fn python() -> String {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| {
        panic!("TIDEPOOL_TEST_PYTHON is not set: run ./scripts/test, which makes a Python with pymavlink, geojson, netCDF4")
    });
    let has = Command::new(&py)
        .args(["-c", "import pymavlink, geojson, netCDF4"])
        .output()
        .unwrap_or_else(|e| panic!("{py}: {e}: run ./scripts/test"));
    assert!(
        has.status.success(),
        "{py} lacks pymavlink, geojson or netCDF4: run ./scripts/test, which installs them"
    );
    py
}

/// pymavlink loads the pilot's WPL with every point of its CSV, geojson validates its
/// GeoJSON, the .plan has QGC's structure.
const READ_MISSION: &str = r#"
import json, sys, geojson
from pymavlink import mavwp
d = sys.argv[1]
points = open(d + '/mission.csv').read().splitlines()[1:]
n = mavwp.MAVWPLoader().load(d + '/mission.waypoints')
assert n == len(points) + 1, (n, len(points))
g = geojson.loads(open(d + '/mission.geojson').read())
assert g.is_valid, g.errors()
plan = json.load(open(d + '/mission.plan'))
assert plan['fileType'] == 'Plan' and len(plan['mission']['items']) == len(points)
print('read', n, 'items')
"#;

fn read_mission_files(py: &str, state: &Path) {
    let out = Command::new(py)
        .arg("-c")
        .arg(READ_MISSION)
        .arg(state)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the readers refused the pilot's mission files:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_vehicle_on_the_cell_centres_gets_simulates_run_through_a_kill_of_the_pilot() {
    let d = tmp("centres");
    let area = d.join("area");
    let field = crate::common::walled_scenario(&area, |c, r| {
        10.0 + (c as f64 / 5.0).sin() * 4.0 + (r as f64 / 4.0).cos() * 2.0
    });
    let rules = ["--budget", "70", "--max-waypoints", "9"];
    let mut args = vec!["--area", s(&area), "--planner", "mi"];
    args.extend(rules);
    let state = d.join("mission");
    let (mut child, addr) = pilot(&state, &args);
    let client = PilotClient::new(addr, &token(&state)).unwrap();
    let status = client.mission().unwrap();
    assert_eq!(status["next_seq"], 1);
    let start = Cell::new(
        status["start"]["col"].as_u64().unwrap() as usize,
        status["start"]["row"].as_u64().unwrap() as usize,
    );
    let cfg = VehicleConfig {
        speed_m_s: 1.5,
        rate_hz: 1.0,
        position_noise_m: 0.0,
        sensor_noise: 0.0,
        on_centres: true,
        seed: 1,
    };
    let mut vehicle = Vehicle::new(field, start, cfg).unwrap();
    let first = drive_from_start(&client, &mut vehicle, Some(4), &mut quiet).unwrap();
    assert_eq!(first.batches.len(), 4);

    // Killed mid-mission (SIGKILL), then started again on its folder alone.
    child.kill().unwrap();
    child.wait().unwrap();
    drop(client);
    let (mut child, addr) = pilot(&state, &[]);
    let client = PilotClient::new(addr, &token(&state)).unwrap();
    let status = client.mission().unwrap();
    assert_eq!(status["batches"], 4, "{status}");
    assert_eq!(status["waypoints"].as_array().unwrap().len(), 4);
    // The last batch sent again is applied once: the same answer, nothing changed.
    let (seq, rows) = first.batches.last().unwrap().clone();
    let (code, body) = client.send(seq, &rows).unwrap();
    assert_eq!(code, 200);
    let again: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(again, first.last);
    // ... and with other rows, or out of order, a conflict.
    let (code, body) = client.send(seq, &rows[..rows.len() - 1]).unwrap();
    assert_eq!(code, 409, "{body}");
    assert!(body.contains("applied already"), "{body}");
    let (code, body) = client.send(seq + 2, &[]).unwrap();
    assert_eq!(code, 409, "{body}");
    assert_eq!(client.mission().unwrap()["batches"], 4);
    // The next leg alone, as a ground station uploads it: its last point is the waypoint.
    let (code, next) = client
        .request("GET", "/v1/files/next.csv", String::new())
        .unwrap();
    assert_eq!(code, 200, "{next}");
    let last: Vec<f64> = next
        .lines()
        .last()
        .unwrap()
        .split(',')
        .skip(1)
        .take(2)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(
        last,
        [
            again["waypoint"]["lon"].as_f64().unwrap(),
            again["waypoint"]["lat"].as_f64().unwrap()
        ]
    );
    let (code, wpl) = client
        .request("GET", "/v1/files/next.waypoints", String::new())
        .unwrap();
    assert_eq!(code, 200, "{wpl}");
    fs::write(d.join("next.waypoints"), &wpl).unwrap();
    let rest = drive(&client, &mut vehicle, again, seq, None, &mut quiet).unwrap();
    assert_eq!(rest.last["done"], true, "{}", rest.last);
    child.kill().unwrap();
    child.wait().unwrap();

    // The pilot's run is simulate's.
    let sim = d.join("sim");
    let mut sim_args = vec![
        "simulate",
        "--scenarios",
        s(&area),
        "--planner",
        "mi",
        "--out",
        s(&sim),
    ];
    sim_args.extend(rules);
    ok(&sim_args);
    let want = run_json(&sim.join("mi/scenario_01_run.json"));
    let got = run_json(&state.join("run/mi/scenario_01_run.json"));
    for key in ["start", "waypoints", "samples", "planner"] {
        assert_eq!(got[key], want[key], "{key}");
    }
    let counts = |v: &Value| -> Vec<(Value, Value, Value)> {
        v["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["revealed"].clone(),
                    s["samples_after"].clone(),
                    s["truncated"].clone(),
                )
            })
            .collect()
    };
    assert_eq!(counts(&got), counts(&want));

    // Its log replays to the same run.
    let replayed = d.join("replayed");
    let log = state.join("log.csv");
    let mut replay = vec![
        "pilot",
        "replay",
        s(&log),
        "--area",
        s(&area),
        "--planner",
        "mi",
        "--out",
        s(&replayed),
    ];
    replay.extend(rules);
    ok(&replay);
    let again = run_json(&replayed.join("mi/scenario_01_run.json"));
    for key in ["start", "waypoints", "samples"] {
        assert_eq!(again[key], got[key], "{key}");
    }
    let py = python();
    read_mission_files(&py, &state);
    // pymavlink loads the next leg that was waiting, home and every point of its CSV.
    let out = Command::new(&py)
        .args([
            "-c",
            "import sys; from pymavlink import mavwp; print(mavwp.MAVWPLoader().load(sys.argv[1]))",
        ])
        .arg(d.join("next.waypoints"))
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        (next.lines().count() - 1 + 1).to_string()
    );
    assert!(
        !state.join("next.csv").exists(),
        "nothing waits once the mission is done"
    );
}

#[test]
fn bad_batches_are_refused_with_the_reason_and_change_nothing() {
    let d = tmp("bad");
    let area = d.join("area");
    let field = crate::common::walled_scenario(&area, |c, _| c as f64);
    let g = *field.grid();
    let state = d.join("mission");
    let (mut child, addr) = pilot(&state, &["--area", s(&area), "--max-speed", "2"]);
    let client = PilotClient::new(addr, &token(&state)).unwrap();
    let at = |t: f64, c: usize, r: usize| {
        let [lon, lat] = g.lonlat(Cell::new(c, r));
        Fix {
            t,
            lon,
            lat,
            value: 1.0,
        }
    };
    assert_eq!(client.send(1, &[]).unwrap().0, 200);
    let good = [at(10.0, 0, 20), at(15.0, 1, 20)];
    let [west, _] = g.lonlat(Cell::new(0, 20));
    let mut outside = at(20.0, 1, 20);
    outside.lon = west - 0.001;
    let cases = [
        (at(20.0, 20, 5), "on land"),
        (outside, "outside the area"),
        (at(12.0, 2, 20), "time 12 goes backwards"),
        (at(16.0, 9, 20), "farther than the vehicle can"),
    ];
    for (bad, want) in cases {
        let rows = [good[0], good[1], bad];
        let (code, body) = client.send(2, &rows).unwrap();
        assert_eq!(code, 422, "{body}");
        assert!(
            body.contains("samples[2]") && body.contains(want),
            "{want}: {body}"
        );
        let status = client.mission().unwrap();
        assert_eq!(
            (status["batches"].clone(), status["samples"].clone()),
            (1.into(), 0.into())
        );
    }
    // Not numbers, or not a batch at all.
    for body in [
        r#"{"seq": 2, "samples": [{"t": 1, "lon": "NaN", "lat": 34.0, "value": 1}]}"#,
        r#"{"seq": 2, "samples": [{"t": 1, "lon": -118.5, "lat": 34.0}]}"#,
        r#"{"seq": 2}"#,
        "not json",
    ] {
        let (code, answer) = client
            .request("POST", "/v1/batches", body.to_string())
            .unwrap();
        assert_eq!(code, 422, "{body}: {answer}");
        assert!(answer.contains("not a batch"), "{answer}");
    }
    // Without the token, or with another, nothing is answered.
    let stranger = PilotClient::new(addr, "0123456789abcdef").unwrap();
    let (code, body) = stranger
        .request("GET", "/v1/mission", String::new())
        .unwrap();
    assert_eq!(code, 401, "{body}");
    let (code, _) = stranger.send(2, &good).unwrap();
    assert_eq!(code, 401);
    let (code, _) = client
        .request("GET", "/v1/files/../pilot.sqlite", String::new())
        .unwrap();
    assert_eq!(code, 404);
    assert_eq!(client.send(2, &good).unwrap().0, 200);
    child.kill().unwrap();
    child.wait().unwrap();

    // The one-shot command names the line of a bad row in its file.
    let batch = d.join("batch.csv");
    let [lon, lat] = g.lonlat(Cell::new(3, 20));
    fs::write(
        &batch,
        format!("time,lon,lat,chl\n30,{lon},{lat},2.5\n20,{lon},{lat},2.0\n"),
    )
    .unwrap();
    let one_shot = || {
        tidepool(&[
            "pilot",
            "--state",
            s(&state),
            "--samples",
            s(&batch),
            "--seq",
            "3",
        ])
    };
    let out = one_shot();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("batch.csv:3: time 20 goes backwards"),
        "{err}"
    );
    fs::write(&batch, format!("time,lon,lat,chl\n30,{lon},{lat},2.5\n")).unwrap();
    let out = one_shot();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(answer["seq"], 3);
    assert_eq!(answer["samples"], 3, "{answer}");
    // The same call again is applied once: the same answer.
    let again = one_shot();
    assert_eq!(again.stdout, out.stdout);
    let e = tidepool(&["pilot", "--state", s(&state), "--samples", s(&batch)]);
    assert!(!e.status.success(), "--samples needs --seq");
    // Another area or planner on a folder that holds a mission is refused.
    let out = tidepool(&[
        "pilot",
        "--state",
        s(&state),
        "--area",
        s(&area),
        "--planner",
        "entropy",
        "--samples",
        s(&batch),
        "--seq",
        "4",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("holds a mission of mi"),
        "{err}"
    );
}

#[cfg(feature = "gdal")]
#[test]
fn a_noisy_vehicle_drives_a_whole_mission_on_a_real_imported_coast() {
    let py = python();
    let d = tmp("coast");
    let mpl = std::env::var("TIDEPOOL_TEST_MPL_WHEEL")
        .unwrap_or_else(|_| panic!("TIDEPOOL_TEST_MPL_WHEEL is not set: run ./scripts/test"));
    let out = Command::new(&py)
        .arg("-c")
        .arg(include_str!(
            "../../../tidepool-raster/tests/data/topobathy_nc.py"
        ))
        .env("TIDEPOOL_TEST_MPL_WHEEL", mpl)
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 21 x 11 cells of 2 km on the coast of the Strait of Georgia, land above sea level.
    let area = d.join("area");
    ok(&[
        "import",
        s(&d.join("topobathy.nc")),
        "--var",
        "topo",
        "--out",
        s(&area),
        "--spacing",
        "2000",
        "--land-above",
        "0",
        "--window=-124.25,49.1,-123.69,49.285",
    ]);
    let truth = read_field_csv(&area.join("scenario_01.csv")).unwrap();
    assert!(truth.land_count() > 10, "{} land cells", truth.land_count());
    let state = d.join("mission");
    let (mut child, addr) = pilot(
        &state,
        &[
            "--area",
            s(&area),
            "--planner",
            "mi",
            "--budget",
            "50",
            "--max-waypoints",
            "15",
        ],
    );
    let client = PilotClient::new(addr, &token(&state)).unwrap();
    let status = client.mission().unwrap();
    let start = Cell::new(
        status["start"]["col"].as_u64().unwrap() as usize,
        status["start"]["row"].as_u64().unwrap() as usize,
    );
    let cfg = VehicleConfig {
        speed_m_s: 1.5,
        rate_hz: 0.01,
        position_noise_m: 40.0,
        sensor_noise: 0.5,
        on_centres: false,
        seed: 5,
    };
    let mut vehicle = Vehicle::new(truth.clone(), start, cfg).unwrap();
    let run = drive_from_start(&client, &mut vehicle, None, &mut quiet).unwrap();
    assert_eq!(run.last["done"], true, "{}", run.last);
    child.kill().unwrap();
    child.wait().unwrap();
    let rows: usize = run.batches.iter().map(|(_, r)| r.len()).sum();
    let got = run_json(&state.join("run/mi/scenario_01_run.json"));
    let samples = got["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 50);
    assert!(
        rows > 100,
        "{rows} rows, logged off the centres at sensor rate"
    );
    // Every sample on water.
    for sample in samples {
        let c = Cell::new(
            sample["cell"]["col"].as_u64().unwrap() as usize,
            sample["cell"]["row"].as_u64().unwrap() as usize,
        );
        assert!(!truth.is_land(c), "{c} is land");
    }
    read_mission_files(&py, &state);
}

/// A planner in another process flies a vehicle mission as it does a simulated one, and a
/// mission folder whose planner is a command resumes only when its user names that command
/// again: a folder from elsewhere never starts one by itself.
#[test]
fn a_pilot_runs_an_exec_planner_and_resumes_it_only_when_it_is_named_again() {
    let d = tmp("exec");
    let area = d.join("area");
    crate::common::walled_scenario(&area, |c, _| c as f64);
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tidepool-external/tests/planners/first_unsampled.py");
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let planner = format!("exec:{py} {}", script.display());
    let state = d.join("mission");
    let batch = d.join("none.csv");
    fs::write(&batch, "time,lon,lat,chl\n").unwrap();
    let first = |extra: &[&str]| {
        let mut args = vec!["pilot", "--state", s(&state)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--samples", s(&batch), "--seq", "1"]);
        tidepool(&args)
    };
    let out = first(&["--area", s(&area), "--planner", &planner]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: Value = serde_json::from_slice(&out.stdout).unwrap();
    // The planner's rule: the first cell from the south-west that is not taken.
    assert_eq!(
        (
            answer["waypoint"]["col"].clone(),
            answer["waypoint"]["row"].clone()
        ),
        (0.into(), 0.into()),
        "{answer}"
    );
    let refused = first(&[]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("runs as you") && err.contains(&planner),
        "{err}"
    );
    let again = first(&["--planner", &planner]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(again.stdout, out.stdout);
}
