//! A run's waypoints in the formats ground stations read: GeoJSON (RFC 7946), QGroundControl's
//! `.plan` (its documented JSON schema, version 1/2) and plain `QGC WPL 110` waypoint files,
//! and a CSV of lon/lat. The legs between waypoints follow the Mission's path rule (round
//! land on a field with land), so the track drawn is the one the run travelled.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::path::{Chart, reachable_water};
use crate::record::RunRecord;
use crate::{Cell, Error, Field, Result};

/// `MAV_CMD_NAV_WAYPOINT`.
pub const MAV_CMD_NAV_WAYPOINT: u32 = 16;
/// `MAV_CMD_DO_CHANGE_SPEED`.
pub const MAV_CMD_DO_CHANGE_SPEED: u32 = 178;
/// `MAV_FRAME_GLOBAL` (the home item of a WPL file).
const MAV_FRAME_GLOBAL: u32 = 0;
/// `MAV_FRAME_GLOBAL_RELATIVE_ALT`: altitude (negative: depth) relative to home.
pub const MAV_FRAME_GLOBAL_RELATIVE_ALT: u32 = 3;
/// `MAV_TYPE_SURFACE_BOAT`, the vehicle type a `.plan` names.
const MAV_TYPE_SURFACE_BOAT: u32 = 11;
/// `MAV_AUTOPILOT_ARDUPILOTMEGA`, the firmware a `.plan` names.
const MAV_AUTOPILOT_ARDUPILOTMEGA: u32 = 3;

/// The formats a mission is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum MissionFormat {
    /// GeoJSON (RFC 7946): the track, the home, the start and each waypoint.
    Geojson,
    /// QGroundControl's .plan (JSON mission items; a leg round land gets its corners as items).
    Plan,
    /// The plain `QGC WPL 110` waypoint file (Mission Planner, MAVProxy, pymavlink).
    Wpl,
    /// step,longitude,latitude,kind: the points to steer by (waypoints, and corners round land).
    Csv,
}

impl MissionFormat {
    /// Every format.
    pub const ALL: [MissionFormat; 4] = [
        MissionFormat::Geojson,
        MissionFormat::Plan,
        MissionFormat::Wpl,
        MissionFormat::Csv,
    ];

    /// The file extension written for it.
    pub fn extension(self) -> &'static str {
        match self {
            MissionFormat::Geojson => "geojson",
            MissionFormat::Plan => "plan",
            MissionFormat::Wpl => "waypoints",
            MissionFormat::Csv => "csv",
        }
    }

    /// The format an extension says (`geojson`/`json`, `plan`, `waypoints`/`txt`, `csv`).
    pub fn from_extension(ext: &str) -> Option<MissionFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "geojson" | "json" => Some(MissionFormat::Geojson),
            "plan" => Some(MissionFormat::Plan),
            "waypoints" | "txt" => Some(MissionFormat::Wpl),
            "csv" => Some(MissionFormat::Csv),
            _ => None,
        }
    }
}

/// How the mission is flown: the settings every format carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionSettings {
    /// Altitude of every waypoint relative to home, metres (negative: a depth below it).
    pub altitude_m: f64,
    /// Cruise speed, metres per second, when set (a `DO_CHANGE_SPEED` item first).
    pub speed_m_s: Option<f64>,
    /// Distance at which a waypoint counts as reached, metres.
    pub acceptance_m: f64,
    /// The home position, lon/lat; `None`: the run's start cell.
    pub home: Option<[f64; 2]>,
}

impl MissionSettings {
    /// At home's altitude, no speed set, reached within half a cell of `grid`, home at the start.
    pub fn default_for(grid: &crate::Grid) -> Self {
        MissionSettings {
            altitude_m: 0.0,
            speed_m_s: None,
            acceptance_m: grid.dx_m().min(grid.dy_m()) / 2.0,
            home: None,
        }
    }
}

/// One waypoint of the mission and the leg that leads to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// 1-based step.
    pub step: usize,
    /// The waypoint's cell.
    pub cell: Cell,
    /// Its centre, lon/lat.
    pub lonlat: [f64; 2],
    /// The cells travelled to it from the cell before, in order (the waypoint last).
    pub cells: Vec<Cell>,
    /// The points to steer by to it (see [`crate::path::Routes::steer`]): the waypoint
    /// alone on a clear straight leg, else the corners of the way round land, then it;
    /// each with its centre, lon/lat.
    pub steer: Vec<(Cell, [f64; 2])>,
}

/// A run's waypoints on its field's grid, ready to write in any of the formats.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionOut {
    /// The home position, lon/lat.
    pub home: [f64; 2],
    /// The start cell and its centre.
    pub start: (Cell, [f64; 2]),
    /// The waypoints in order.
    pub legs: Vec<Leg>,
    /// The settings.
    pub settings: MissionSettings,
}

impl MissionOut {
    /// The mission of `run` on `field`'s grid: every waypoint on the grid and, with land,
    /// reachable over water from the start; the legs by the path rule.
    pub fn from_run(run: &RunRecord, field: &Field, settings: MissionSettings) -> Result<Self> {
        let grid = field.grid();
        let bad = |m: String| Err(Error::invalid("run", m));
        if !(settings.altitude_m.is_finite() && settings.acceptance_m.is_finite())
            || settings.acceptance_m <= 0.0
        {
            return bad("altitude must be a number and the acceptance radius above 0".into());
        }
        if settings
            .speed_m_s
            .is_some_and(|v| !(v.is_finite() && v > 0.0))
        {
            return bad("the speed must be above 0".into());
        }
        if run.waypoints.is_empty() {
            return bad(format!(
                "{} on scenario {} has no waypoints (the lattice floor is no path)",
                run.who, run.scenario
            ));
        }
        for (k, &c) in std::iter::once(&run.start)
            .chain(&run.waypoints)
            .enumerate()
        {
            if !grid.contains(c) {
                let what = if k == 0 {
                    "the start".into()
                } else {
                    format!("waypoint {k}")
                };
                return bad(format!(
                    "{what} {c} is off the {} x {} grid",
                    grid.cols(),
                    grid.rows()
                ));
            }
        }
        if field.is_land(run.start) {
            return bad(format!("the start {} is land", run.start));
        }
        let reachable = reachable_water(field, run.start);
        let chart = Chart::of(field, &reachable);
        let mut legs = Vec::with_capacity(run.waypoints.len());
        let mut here = run.start;
        for (k, &w) in run.waypoints.iter().enumerate() {
            let routes = chart.routes_from(here);
            let (Some(path), Some(steer)) = (routes.route(&chart, w), routes.steer(&chart, w))
            else {
                return bad(format!(
                    "waypoint {} {w} is land or cannot be reached over water",
                    k + 1
                ));
            };
            legs.push(Leg {
                step: k + 1,
                cell: w,
                lonlat: grid.lonlat(w),
                cells: path[1..].to_vec(),
                steer: steer.into_iter().map(|c| (c, grid.lonlat(c))).collect(),
            });
            here = w;
        }
        let start = (run.start, grid.lonlat(run.start));
        Ok(MissionOut {
            home: settings.home.unwrap_or(start.1),
            start,
            legs,
            settings,
        })
    }

    /// The mission in `format` (`field`: the run's field, for the GeoJSON track).
    pub fn render(&self, format: MissionFormat, field: &Field) -> String {
        match format {
            MissionFormat::Geojson => self.geojson(field),
            MissionFormat::Plan => self.qgc_plan(),
            MissionFormat::Wpl => self.wpl(),
            MissionFormat::Csv => self.csv(),
        }
    }

    /// The track travelled, lon/lat from the start, the legs' cells in order.
    fn track(&self, field: &Field) -> Vec<[f64; 2]> {
        let g = field.grid();
        std::iter::once(self.start.1)
            .chain(
                self.legs
                    .iter()
                    .flat_map(|l| l.cells.iter().map(|&c| g.lonlat(c))),
            )
            .collect()
    }

    /// GeoJSON (RFC 7946): a FeatureCollection of the track (a LineString, lon/lat), the
    /// home and start (Points), and each waypoint (a Point with its step, cell, and the
    /// cells its leg passes, `planned`).
    pub fn geojson(&self, field: &Field) -> String {
        let alt = self.settings.altitude_m;
        let mut features = vec![
            json!({"type": "Feature", "geometry": {"type": "LineString",
                "coordinates": self.track(field)},
                "properties": {"kind": "track", "altitude_m": alt}}),
            json!({"type": "Feature", "geometry": {"type": "Point", "coordinates": self.home},
                "properties": {"kind": "home"}}),
            json!({"type": "Feature", "geometry": {"type": "Point", "coordinates": self.start.1},
                "properties": {"kind": "start", "col": self.start.0.col, "row": self.start.0.row}}),
        ];
        for l in &self.legs {
            let planned: Vec<[usize; 2]> = l.cells.iter().map(|c| [c.col, c.row]).collect();
            features.push(json!({"type": "Feature",
                "geometry": {"type": "Point", "coordinates": l.lonlat},
                "properties": {"kind": "waypoint", "step": l.step, "col": l.cell.col,
                    "row": l.cell.row, "altitude_m": alt, "planned": planned}}));
        }
        pretty(&json!({"type": "FeatureCollection", "features": features}))
    }

    /// The points the vehicle is sent, in order: each leg's corners round land, then its
    /// waypoint; with the step of the waypoint each leads to and whether it is that waypoint.
    pub fn steer_points(&self) -> Vec<(usize, [f64; 2], bool)> {
        self.legs
            .iter()
            .flat_map(|l| {
                l.steer
                    .iter()
                    .map(move |&(c, lonlat)| (l.step, lonlat, c == l.cell))
            })
            .collect()
    }

    /// QGroundControl's `.plan`: a DO_CHANGE_SPEED item when a speed is set, then one
    /// NAV_WAYPOINT per point to steer by (each leg's corners round land and its waypoint;
    /// frame GLOBAL_RELATIVE_ALT, the acceptance radius in param 2, lat/lon/alt in params
    /// 5-7), and the planned home position.
    pub fn qgc_plan(&self) -> String {
        let alt = self.settings.altitude_m;
        let mut items = Vec::new();
        let mut id = 1;
        if let Some(v) = self.settings.speed_m_s {
            items.push(
                json!({"type": "SimpleItem", "autoContinue": true, "command":
                MAV_CMD_DO_CHANGE_SPEED, "doJumpId": id, "frame": 2,
                "params": [1, v, -1, 0, 0, 0, 0]}),
            );
            id += 1;
        }
        for (_, [lon, lat], _) in self.steer_points() {
            items.push(json!({"type": "SimpleItem", "autoContinue": true,
                "AMSLAltAboveTerrain": null, "Altitude": alt, "AltitudeMode": 1,
                "command": MAV_CMD_NAV_WAYPOINT, "doJumpId": id,
                "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                "params": [0, self.settings.acceptance_m, 0, null, lat, lon, alt]}));
            id += 1;
        }
        let [hlon, hlat] = self.home;
        let cruise = self.settings.speed_m_s.unwrap_or(1.0);
        pretty(&json!({
            "fileType": "Plan", "version": 1, "groundStation": "Tidepool",
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
            "mission": {"version": 2, "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
                "vehicleType": MAV_TYPE_SURFACE_BOAT, "cruiseSpeed": cruise,
                "hoverSpeed": cruise, "globalPlanAltitudeMode": 1,
                "plannedHomePosition": [hlat, hlon, 0], "items": items}
        }))
    }

    /// A `QGC WPL 110` file: item 0 the home (frame GLOBAL, current), then a speed change
    /// when set, then the points to steer by (frame GLOBAL_RELATIVE_ALT), tab-separated.
    pub fn wpl(&self) -> String {
        let mut out = String::from("QGC WPL 110\n");
        let [hlon, hlat] = self.home;
        let mut row = |i: usize, cur: u8, frame: u32, cmd: u32, p: [f64; 4], xyz: [f64; 3]| {
            let _ = writeln!(
                out,
                "{i}\t{cur}\t{frame}\t{cmd}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t1",
                p[0], p[1], p[2], p[3], xyz[0], xyz[1], xyz[2]
            );
        };
        row(
            0,
            1,
            MAV_FRAME_GLOBAL,
            MAV_CMD_NAV_WAYPOINT,
            [0.0; 4],
            [hlat, hlon, 0.0],
        );
        let mut i = 1;
        if let Some(v) = self.settings.speed_m_s {
            row(
                i,
                0,
                2,
                MAV_CMD_DO_CHANGE_SPEED,
                [1.0, v, -1.0, 0.0],
                [0.0; 3],
            );
            i += 1;
        }
        for (_, [lon, lat], _) in self.steer_points() {
            let p = [0.0, self.settings.acceptance_m, 0.0, 0.0];
            let xyz = [lat, lon, self.settings.altitude_m];
            row(
                i,
                0,
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MAV_CMD_NAV_WAYPOINT,
                p,
                xyz,
            );
            i += 1;
        }
        out
    }

    /// `step,longitude,latitude,kind` per point to steer by (`waypoint`, or `turn` for a
    /// corner round land on the way to waypoint `step`), for anything else.
    pub fn csv(&self) -> String {
        let mut out = String::from("step,longitude,latitude,kind\n");
        for (step, [lon, lat], waypoint) in self.steer_points() {
            let kind = if waypoint { "waypoint" } else { "turn" };
            let _ = writeln!(out, "{step},{lon},{lat},{kind}");
        }
        out
    }
}

fn pretty(v: &Value) -> String {
    // A Value of plain numbers and strings always serialises.
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s
}
