//! `tidepool mission`: a run record's waypoints for a vehicle, as GeoJSON, QGroundControl's
//! `.plan`, a `QGC WPL 110` waypoint file or a CSV (`tidepool_core::io::MissionOut`).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_core::Grid;
use tidepool_core::io::{MissionFormat, MissionOut, MissionSettings, read_field_csv};
use tidepool_core::record::RunRecord;

/// Arguments of `tidepool mission`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A run record (`scenario_NN_run.json`: a robot's, a participant's or an agent's).
    #[arg(long)]
    run: PathBuf,
    /// The run's field file (its grid, and its land for the legs round it).
    #[arg(long)]
    grid: PathBuf,
    /// The output file.
    #[arg(long)]
    out: PathBuf,
    /// The format; default: from the output's extension (.geojson, .plan, .waypoints or
    /// .txt for WPL, .csv).
    #[arg(long, value_enum)]
    format: Option<MissionFormat>,
    #[command(flatten)]
    flight: FlightArgs,
}

/// How the mission is flown: what every mission format carries.
#[derive(clap::Args, Debug, Clone)]
pub struct FlightArgs {
    /// Altitude of every waypoint above home, metres.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        conflicts_with = "depth"
    )]
    altitude: f64,
    /// Depth of every waypoint below home, metres (an AUV): written as a negative altitude.
    #[arg(long)]
    depth: Option<f64>,
    /// Cruise speed, metres per second (a speed change before the first waypoint).
    #[arg(long)]
    speed: Option<f64>,
    /// Distance at which a waypoint counts as reached, metres; default: half a cell.
    #[arg(long)]
    acceptance: Option<f64>,
    /// The home position, LON,LAT; default: the run's start.
    #[arg(long, value_name = "LON,LAT", allow_hyphen_values = true)]
    home: Option<String>,
}

impl FlightArgs {
    /// The settings on `grid` (the acceptance radius defaults to half its cell).
    pub fn settings(&self, grid: &Grid) -> Result<MissionSettings> {
        let home = self
            .home
            .as_deref()
            .map(|h| super::common::parse_lonlat(h, "--home"))
            .transpose()?;
        let d = MissionSettings::default_for(grid);
        Ok(MissionSettings {
            altitude_m: self.depth.map_or(self.altitude, |d| -d),
            speed_m_s: self.speed,
            acceptance_m: self.acceptance.unwrap_or(d.acceptance_m),
            home,
        })
    }
}

pub fn run(a: Args) -> Result<()> {
    let text =
        std::fs::read_to_string(&a.run).with_context(|| format!("reading {}", a.run.display()))?;
    let run: RunRecord = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a run record", a.run.display()))?;
    let field = read_field_csv(&a.grid)?;
    let settings = a.flight.settings(field.grid())?;
    let m = MissionOut::from_run(&run, &field, settings)
        .with_context(|| format!("{}", a.run.display()))?;
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    let Some(format) = a.format.or_else(|| MissionFormat::from_extension(ext)) else {
        bail!(
            "{}: give --format (geojson, plan, wpl or csv) or an extension that says it",
            a.out.display()
        );
    };
    let body = m.render(format, &field);
    std::fs::write(&a.out, body).with_context(|| format!("writing {}", a.out.display()))?;
    eprintln!(
        "{}: {} waypoints of {} on scenario {} as {format:?}",
        a.out.display(),
        m.legs.len(),
        run.who,
        run.scenario
    );
    Ok(())
}
