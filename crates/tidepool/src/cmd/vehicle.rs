//! `tidepool vehicle`: a simulated vehicle driving a `tidepool pilot` over HTTP across a
//! true field, with position and sensor noise, for rehearsing a mission and measuring the
//! pilot's answers (`tidepool_pilot::vehicle`).

use std::fmt::Write as _;
use std::net::ToSocketAddrs as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_core::Cell;
use tidepool_core::io::read_field_csv;
use tidepool_pilot::vehicle::{PilotClient, Vehicle, VehicleConfig, drive_from_start};

/// Arguments of `tidepool vehicle`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The pilot's address (`tidepool pilot --listen`), HOST:PORT.
    #[arg(long, value_name = "ADDR")]
    pilot: String,
    /// The mission's token file (`token` in the pilot's --state folder).
    #[arg(long, value_name = "FILE")]
    token: PathBuf,
    /// The true field the vehicle senses (a field file on the mission's grid).
    #[arg(long, value_name = "FIELD")]
    truth: PathBuf,
    /// Speed through the water, m/s.
    #[arg(long, default_value_t = 1.5)]
    speed: f64,
    /// Rows logged per second.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Standard deviation of the logged position's error, metres (east and north).
    #[arg(long, default_value_t = 0.0)]
    position_noise: f64,
    /// Standard deviation of the sensor's error, in the field's unit.
    #[arg(long, default_value_t = 0.0)]
    sensor_noise: f64,
    /// Log one row at each cell centre of the planned route (no position noise): with no
    /// sensor noise the run equals `simulate`'s.
    #[arg(long)]
    on_centres: bool,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many batches (the mission stays open in the pilot).
    #[arg(long)]
    batches: Option<usize>,
    /// Write the vehicle's own log here (`seq,time,lon,lat,value`).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write each batch's answer time here (`seq,seconds`).
    #[arg(long)]
    latency: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    let token = std::fs::read_to_string(&a.token)
        .with_context(|| format!("reading the token {}", a.token.display()))?;
    let truth = read_field_csv(&a.truth)?;
    let Some(addr) = a
        .pilot
        .to_socket_addrs()
        .with_context(|| format!("--pilot {}", a.pilot))?
        .next()
    else {
        bail!("--pilot {}: no address", a.pilot);
    };
    let client = PilotClient::new(addr, &token)?;
    let status = client.mission()?;
    if status["next_seq"] != 1 {
        bail!(
            "the pilot's mission has {} batches already: the simulated vehicle starts a mission \
             at its first batch",
            status["batches"]
        );
    }
    let (cols, rows) = (truth.grid().cols(), truth.grid().rows());
    if status["grid"]["cols"] != cols || status["grid"]["rows"] != rows {
        bail!(
            "{} is a {cols} x {rows} grid; the mission's is {} x {}",
            a.truth.display(),
            status["grid"]["cols"],
            status["grid"]["rows"]
        );
    }
    let start = Cell::new(
        status["start"]["col"].as_u64().unwrap_or(0) as usize,
        status["start"]["row"].as_u64().unwrap_or(0) as usize,
    );
    let cfg = VehicleConfig {
        speed_m_s: a.speed,
        rate_hz: a.rate,
        position_noise_m: a.position_noise,
        sensor_noise: a.sensor_noise,
        on_centres: a.on_centres,
        seed: a.seed,
    };
    let mut vehicle = Vehicle::new(truth, start, cfg)?;
    let mut show = |answer: &serde_json::Value| {
        let w = &answer["waypoint"];
        if w.is_null() {
            eprintln!(
                "batch {}: {} samples, done: {}",
                answer["seq"], answer["samples"], answer["done"]
            );
        } else {
            eprintln!(
                "batch {}: {} samples, {} left; waypoint {} at {}, {}",
                answer["seq"],
                answer["samples"],
                answer["budget_left"],
                w["step"],
                w["lon"],
                w["lat"]
            );
        }
    };
    let d = drive_from_start(&client, &mut vehicle, a.batches, &mut show)?;
    if let Some(path) = &a.log {
        let mut out = String::from("seq,time,lon,lat,value\n");
        for (seq, rows) in &d.batches {
            for f in rows {
                let _ = writeln!(out, "{seq},{},{},{},{}", f.t, f.lon, f.lat, f.value);
            }
        }
        std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &a.latency {
        let mut out = String::from("seq,seconds\n");
        for ((seq, _), s) in d.batches.iter().zip(&d.latencies) {
            let _ = writeln!(out, "{seq},{s}");
        }
        std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))?;
    }
    let mut lat = d.latencies.clone();
    lat.sort_by(f64::total_cmp);
    let pick = |q: f64| lat[((lat.len() - 1) as f64 * q).round() as usize] * 1e3;
    let rows: usize = d.batches.iter().map(|(_, r)| r.len()).sum();
    eprintln!(
        "sent {} batches ({rows} rows, {} dropped off the water by position noise); answers \
         in {:.1} ms median, {:.1} ms p99, {:.1} ms at most; done: {}",
        d.batches.len(),
        vehicle.dropped,
        pick(0.5),
        pick(0.99),
        pick(1.0),
        d.last["done"]
    );
    Ok(())
}
