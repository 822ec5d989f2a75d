//! A simulated vehicle, for rehearsing a mission and testing the pilot: it drives to each
//! waypoint the pilot sends across a true field, logging rows at a fixed rate with times,
//! position noise (its GPS) and sensor noise, and sends them over HTTP as the next batch.
//! Its true position is continuous; what it measures is the true value of the cell it is
//! in. With `on_centres` it logs one row at each cell centre of the planned route instead
//! (the path rule's cells), so that without noise its run equals `simulate`'s.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use http_body_util::{BodyExt as _, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::Client;
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use rand_distr::{Distribution, StandardNormal};
use serde_json::Value;
use tidepool_core::path::Fix;
use tidepool_core::rng::{self, Rng};
use tidepool_core::{Cell, Field};

use crate::{PilotError, Result};

/// How the simulated vehicle moves, senses and logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleConfig {
    /// Speed through the water, m/s.
    pub speed_m_s: f64,
    /// Rows logged per second.
    pub rate_hz: f64,
    /// Standard deviation of the logged position's error, metres, east and north.
    pub position_noise_m: f64,
    /// Standard deviation of the sensor's error, in the field's unit.
    pub sensor_noise: f64,
    /// One row at each cell centre of the planned route (no position noise) instead.
    pub on_centres: bool,
    /// Seed of the noise.
    pub seed: u64,
}

/// A waypoint as the pilot sent it.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    /// Its step (1-based).
    pub step: usize,
    /// Its cell.
    pub cell: Cell,
    /// The points to drive through to it, lon/lat, the waypoint last.
    pub steer: Vec<[f64; 2]>,
    /// The planned route's cells from the position, both ends included (up to where the
    /// vehicle is to stop).
    pub cells: Vec<Cell>,
    /// Under a budget in metres: where on the way to stop, metres along the steer points.
    pub stop_after_m: Option<f64>,
}

impl Waypoint {
    /// The waypoint of a pilot's answer (`None` when it sent none).
    pub fn from_answer(answer: &Value) -> Result<Option<Waypoint>> {
        let w = &answer["waypoint"];
        if w.is_null() {
            return Ok(None);
        }
        let bad = || PilotError::Internal(format!("not a waypoint: {w}"));
        let num = |v: &Value| v.as_u64().map(|x| x as usize).ok_or_else(bad);
        let cell = |v: &Value| -> Result<Cell> { Ok(Cell::new(num(&v[0])?, num(&v[1])?)) };
        let steer = w["steer"]
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|p| match (p[0].as_f64(), p[1].as_f64()) {
                (Some(lon), Some(lat)) => Ok([lon, lat]),
                _ => Err(bad()),
            })
            .collect::<Result<Vec<_>>>()?;
        let cells = w["cells"]
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(cell)
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(Waypoint {
            step: num(&w["step"])?,
            cell: Cell::new(num(&w["col"])?, num(&w["row"])?),
            steer,
            cells,
            stop_after_m: w["stop_after_m"].as_f64(),
        }))
    }
}

/// The simulated vehicle.
pub struct Vehicle {
    truth: Field,
    cfg: VehicleConfig,
    rng: Rng,
    t: f64,
    /// True position, metres east and north of the south-west cell's centre.
    xy: [f64; 2],
    logged_any: bool,
    /// Rows not sent: their logged position fell outside the area or on land.
    pub dropped: usize,
}

impl Vehicle {
    /// A vehicle at `start`'s centre at time 0 over `truth`.
    pub fn new(truth: Field, start: Cell, cfg: VehicleConfig) -> Result<Vehicle> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        let sound = [
            cfg.speed_m_s,
            cfg.rate_hz,
            cfg.position_noise_m,
            cfg.sensor_noise,
        ]
        .into_iter()
        .all(ok);
        if !(sound && cfg.speed_m_s > 0.0 && cfg.rate_hz > 0.0) {
            return Err(PilotError::Internal(
                "the vehicle's speed and rate must be above 0, its noise 0 or more".into(),
            ));
        }
        let xy = truth.grid().xy_m(start);
        Ok(Vehicle {
            rng: rng::stream(cfg.seed, "vehicle", 0),
            truth,
            cfg,
            t: 0.0,
            xy,
            logged_any: false,
            dropped: 0,
        })
    }

    fn to_xy(&self, [lon, lat]: [f64; 2]) -> [f64; 2] {
        let g = self.truth.grid();
        let [c, r] = g.fractional_cell(lon, lat);
        [c * g.dx_m(), r * g.dy_m()]
    }

    fn to_lonlat(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let g = self.truth.grid();
        let m = g.metric();
        [g.lon0() + x / m.lon_deg_m, g.lat0() + y / m.lat_deg_m]
    }

    fn normal(&mut self, sd: f64) -> f64 {
        if sd == 0.0 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut self.rng);
        sd * z
    }

    /// A row at the true position `xy` now, if the vehicle is over water and its logged
    /// position falls on the area's water.
    fn sense(&mut self, xy: [f64; 2], noisy: bool) -> Option<Fix> {
        let g = *self.truth.grid();
        let [lon, lat] = self.to_lonlat(xy);
        let (cell, _) = g.nearest_cell(lon, lat)?;
        if self.truth.is_land(cell) {
            return None;
        }
        let value = self.truth.at(cell) + self.normal(self.cfg.sensor_noise);
        let (lon, lat) = if noisy {
            let e = self.normal(self.cfg.position_noise_m);
            let n = self.normal(self.cfg.position_noise_m);
            let [lon, lat] = self.to_lonlat([xy[0] + e, xy[1] + n]);
            (lon, lat)
        } else {
            (lon, lat)
        };
        match g.nearest_cell(lon, lat) {
            Some((c, _)) if !self.truth.is_land(c) => Some(Fix {
                t: self.t,
                lon,
                lat,
                value,
            }),
            _ => {
                self.dropped += 1;
                None
            }
        }
    }

    /// Drives to `w` and returns the rows logged on the way (the leg's batch).
    pub fn drive(&mut self, w: &Waypoint) -> Vec<Fix> {
        let mut rows = Vec::new();
        if self.cfg.on_centres {
            let g = *self.truth.grid();
            // The leg's first cell is where the vehicle is: logged already, but at the start.
            let skip = usize::from(self.logged_any);
            for &c in w.cells.iter().skip(skip) {
                let xy = g.xy_m(c);
                self.t += (xy[0] - self.xy[0]).hypot(xy[1] - self.xy[1]) / self.cfg.speed_m_s;
                self.xy = xy;
                rows.extend(self.sense(xy, false));
            }
            self.logged_any = true;
            return rows;
        }
        let dt = 1.0 / self.cfg.rate_hz;
        let step = self.cfg.speed_m_s * dt;
        let points: Vec<[f64; 2]> = w.steer.iter().map(|&p| self.to_xy(p)).collect();
        if !self.logged_any {
            rows.extend(self.sense(self.xy, true));
            self.logged_any = true;
        }
        // Distance still to go before the next row, carried from segment to segment; and
        // what is left of the leg under a budget in metres.
        let mut to_next = step;
        let mut left = w.stop_after_m.unwrap_or(f64::INFINITY);
        for mut p in points {
            let (mut dx, mut dy) = (p[0] - self.xy[0], p[1] - self.xy[1]);
            let mut len = dx.hypot(dy);
            if len > left {
                // Stop short, where the budget runs out.
                p = [self.xy[0] + dx * left / len, self.xy[1] + dy * left / len];
                (dx, dy, len) = (p[0] - self.xy[0], p[1] - self.xy[1], left);
            }
            left -= len;
            let mut along = 0.0;
            while along + to_next <= len {
                along += to_next;
                to_next = step;
                self.t += dt;
                let xy = [self.xy[0] + dx * along / len, self.xy[1] + dy * along / len];
                rows.extend(self.sense(xy, true));
            }
            to_next -= len - along;
            self.xy = p;
            if left <= 0.0 {
                break;
            }
        }
        // A row on arrival, so the pilot knows where the vehicle stopped.
        self.t += (step - to_next) / self.cfg.speed_m_s;
        rows.extend(self.sense(self.xy, true));
        rows
    }
}

/// A pilot's HTTP API, called as a vehicle's script would: JSON, the mission's token.
pub struct PilotClient {
    addr: SocketAddr,
    token: String,
    rt: tokio::runtime::Runtime,
    client: Client<HttpConnector, Full<Bytes>>,
}

impl PilotClient {
    /// A client of the pilot at `addr` holding `token`.
    pub fn new(addr: SocketAddr, token: &str) -> Result<PilotClient> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| PilotError::Internal(format!("starting the async runtime: {e}")))?;
        let mut connector = HttpConnector::new();
        connector.set_nodelay(true);
        let client = Client::builder(TokioExecutor::new()).build(connector);
        Ok(PilotClient {
            addr,
            token: token.trim().to_string(),
            rt,
            client,
        })
    }

    /// A request; its status and body.
    pub fn request(&self, method: &str, path: &str, body: String) -> Result<(u16, String)> {
        let req = hyper::Request::builder()
            .method(method)
            .uri(format!("http://{}{path}", self.addr))
            .header("content-type", "application/json")
            .header("authorization", format!("Bearer {}", self.token))
            .body(Full::new(Bytes::from(body)))
            .map_err(|e| PilotError::Internal(e.to_string()))?;
        let fail = |e: String| PilotError::Internal(format!("{} {path}: {e}", self.addr));
        self.rt.block_on(async {
            let resp = tokio::time::timeout(Duration::from_secs(120), self.client.request(req))
                .await
                .map_err(|_| fail("no answer in 120 s".into()))?
                .map_err(|e| fail(e.to_string()))?;
            let status = resp.status().as_u16();
            let bytes = resp
                .into_body()
                .collect()
                .await
                .map_err(|e| fail(e.to_string()))?
                .to_bytes();
            Ok((status, String::from_utf8_lossy(&bytes).into_owned()))
        })
    }

    /// `GET /v1/mission`.
    pub fn mission(&self) -> Result<Value> {
        let (status, body) = self.request("GET", "/v1/mission", String::new())?;
        if status != 200 {
            return Err(PilotError::Internal(format!(
                "GET /v1/mission: {status} {body}"
            )));
        }
        serde_json::from_str(&body).map_err(|e| PilotError::Internal(e.to_string()))
    }

    /// `POST /v1/batches` of batch `seq`: the status and the body.
    pub fn send(&self, seq: u64, rows: &[Fix]) -> Result<(u16, String)> {
        let body = serde_json::json!({ "seq": seq, "samples": rows }).to_string();
        self.request("POST", "/v1/batches", body)
    }
}

/// A drive through a mission: the batches sent and each answer's round-trip time.
#[derive(Debug, Clone, Default)]
pub struct Drive {
    /// Every batch sent, with its rows (the vehicle's own log).
    pub batches: Vec<(u64, Vec<Fix>)>,
    /// Seconds from sending each batch to its answer.
    pub latencies: Vec<f64>,
    /// The last answer.
    pub last: Value,
}

/// Drives `vehicle` from the pilot's answer `answer` to batch `seq` until the mission is
/// done, or `limit` more batches were sent; `progress` sees each answer.
pub fn drive(
    client: &PilotClient,
    vehicle: &mut Vehicle,
    mut answer: Value,
    mut seq: u64,
    limit: Option<usize>,
    progress: &mut dyn FnMut(&Value),
) -> Result<Drive> {
    let mut out = Drive::default();
    while let Some(w) = Waypoint::from_answer(&answer)? {
        if answer["done"] == Value::Bool(true) || limit.is_some_and(|k| out.batches.len() >= k) {
            break;
        }
        let rows = vehicle.drive(&w);
        seq += 1;
        let t0 = Instant::now();
        let (status, body) = client.send(seq, &rows)?;
        out.latencies.push(t0.elapsed().as_secs_f64());
        if status != 200 {
            return Err(PilotError::Internal(format!(
                "batch {seq} refused ({status}): {body}"
            )));
        }
        answer = serde_json::from_str(&body).map_err(|e| PilotError::Internal(e.to_string()))?;
        progress(&answer);
        out.batches.push((seq, rows));
    }
    out.last = answer;
    Ok(out)
}

/// Starts a mission from its first batch (no rows, at the start) and drives it (see [`drive`]).
pub fn drive_from_start(
    client: &PilotClient,
    vehicle: &mut Vehicle,
    limit: Option<usize>,
    progress: &mut dyn FnMut(&Value),
) -> Result<Drive> {
    let t0 = Instant::now();
    let (status, body) = client.send(1, &[])?;
    let first = t0.elapsed().as_secs_f64();
    if status != 200 {
        return Err(PilotError::Internal(format!(
            "batch 1 refused ({status}): {body}"
        )));
    }
    let answer: Value =
        serde_json::from_str(&body).map_err(|e| PilotError::Internal(e.to_string()))?;
    progress(&answer);
    let mut d = drive(
        client,
        vehicle,
        answer,
        1,
        limit.map(|k| k.saturating_sub(1)),
        progress,
    )?;
    d.batches.insert(0, (1, Vec::new()));
    d.latencies.insert(0, first);
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::Grid;

    fn truth() -> Field {
        let g = Grid::local(20, 10, [10.0, 10.0], -4.5, 48.3).unwrap();
        Field::new(g, (0..g.len()).map(|i| i as f64).collect()).unwrap()
    }

    fn cfg() -> VehicleConfig {
        VehicleConfig {
            speed_m_s: 2.0,
            rate_hz: 4.0,
            position_noise_m: 0.0,
            sensor_noise: 0.0,
            on_centres: false,
            seed: 1,
        }
    }

    #[test]
    fn a_leg_is_logged_at_the_rate_along_the_steer_points_with_the_true_values() {
        let f = truth();
        let g = *f.grid();
        let mut v = Vehicle::new(f.clone(), Cell::new(0, 0), cfg()).unwrap();
        let w = Waypoint {
            step: 1,
            cell: Cell::new(5, 0),
            steer: vec![g.lonlat(Cell::new(5, 0))],
            cells: vec![],
            stop_after_m: None,
        };
        let rows = v.drive(&w);
        // 50 m at 2 m/s, a row every 0.25 s (0.5 m): the start, 100 rows on the way (the
        // last at the waypoint) and the arrival's.
        assert_eq!(rows.len(), 102);
        assert_eq!(rows[0].t, 0.0);
        assert!((rows[101].t - 25.0).abs() < 1e-9, "{}", rows[101].t);
        for r in &rows {
            let (c, _) = g.nearest_cell(r.lon, r.lat).unwrap();
            assert_eq!(r.value, f.at(c));
        }
        assert!(rows.windows(2).all(|p| p[0].t <= p[1].t));
    }

    #[test]
    fn on_the_centres_it_logs_each_cell_of_the_route_once() {
        let f = truth();
        let mut c = cfg();
        c.on_centres = true;
        let mut v = Vehicle::new(f.clone(), Cell::new(0, 0), c).unwrap();
        let cells: Vec<Cell> = (0..4).map(|k| Cell::new(k, k)).collect();
        let w = Waypoint {
            step: 1,
            cell: Cell::new(3, 3),
            steer: vec![],
            cells: cells.clone(),
            stop_after_m: None,
        };
        let rows = v.drive(&w);
        assert_eq!(rows.len(), 4);
        let back: Vec<Cell> = cells.iter().rev().copied().collect();
        let rows = v.drive(&Waypoint { cells: back, ..w });
        assert_eq!(rows.len(), 3, "the cell it is in was logged already");
        assert!((rows[2].t - 6.0 * 200f64.sqrt() / 2.0).abs() < 1e-9);
    }
}
