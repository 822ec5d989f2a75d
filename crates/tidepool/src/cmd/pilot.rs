//! `tidepool pilot`: a planner in a vehicle's loop. Batches of logged rows in, the next
//! waypoint out, over HTTP (`--listen`) or one batch per call (`--samples FILE`); the
//! mission's state in its folder (`--state DIR`: SQLite, the token, the run record, the
//! mission files, the log). `tidepool pilot replay LOG` replays a logged mission into a
//! run record, scored like a simulated one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, anyhow, bail};
use tidepool_core::io::{LogRow, MissionFormat, parse_log_rows, read_field_csv, write_run_files};
use tidepool_core::path::Fix;
use tidepool_core::pilot::PilotSetup;
use tidepool_core::planner::{PlannerKind, Robot};
use tidepool_core::{Error, Field};
use tidepool_pilot::Service;
use tidepool_pilot::service::new_pilot;

use super::common::{MissionArgs, PlannerArgs, load_scenarios};
use super::mission::FlightArgs;

/// Arguments of `tidepool pilot`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    live: LiveArgs,
}

#[derive(clap::Subcommand, Debug)]
enum Sub {
    /// Replay a logged mission (a `seq,time,lon,lat,value` CSV, the `log.csv` a pilot
    /// writes) through the planner and write its run record, for `evaluate` and `report`.
    Replay(ReplayArgs),
}

/// The mission under way.
#[derive(clap::Args, Debug)]
struct LiveArgs {
    /// The mission's folder: its database (pilot.sqlite), access token, run record
    /// (run/), mission files (mission.geojson, .plan, .waypoints, .csv) and log (log.csv).
    /// A folder that holds a mission resumes it.
    #[arg(long, value_name = "DIR")]
    state: Option<PathBuf>,
    #[command(flatten)]
    plan: PlanArgs,
    /// Serve the HTTP/JSON API on this address (docs/guide/vehicles.md).
    #[arg(long, value_name = "ADDR", conflicts_with = "samples")]
    listen: Option<String>,
    /// Apply one batch: a CSV of time, lon, lat and the value (one column of any name);
    /// prints the answer (JSON) on stdout.
    #[arg(long, value_name = "FILE", requires = "seq")]
    samples: Option<PathBuf>,
    /// The batch's number for --samples (1, 2, ...): a call repeated with the same number
    /// and file gets the same answer and changes nothing.
    #[arg(long, requires = "samples")]
    seq: Option<u64>,
    /// Also write the next leg alone to this file, in the format its extension says
    /// (.plan, .waypoints, .geojson, .csv): the vehicle's next mission to upload.
    #[arg(long, value_name = "FILE", requires = "samples")]
    next_out: Option<PathBuf>,
    #[command(flatten)]
    flight: FlightArgs,
}

/// What a mission is planned with.
#[derive(clap::Args, Debug)]
struct PlanArgs {
    /// The area: a folder from `tidepool import` or `tidepool scenarios`, or one field file.
    /// Needed to start a mission; when resuming, it must match the stored one.
    #[arg(long)]
    area: Option<PathBuf>,
    /// The scenario of the area's folder; default: its first.
    #[arg(long)]
    scenario: Option<usize>,
    /// The planner (default mi when starting a mission): a built-in one, or `exec:CMD`, a
    /// program that speaks the planner protocol (docs/guide/own-planner.md). Resuming a
    /// mission planned by a command needs the same --planner again.
    #[arg(long)]
    planner: Option<Robot>,
    #[command(flatten)]
    planner_args: PlannerArgs,
    #[command(flatten)]
    rules: MissionArgs,
    /// Master seed of the planner's random stream (the same as `simulate --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The vehicle's top speed, m/s: rows farther apart than it could travel are refused.
    #[arg(long, default_value_t = 10.0)]
    max_speed: f64,
}

#[derive(clap::Args, Debug)]
struct ReplayArgs {
    /// The log: `seq,time,lon,lat,value` rows (a batch's rows share its seq; a number
    /// missing is a batch without rows).
    log: PathBuf,
    #[command(flatten)]
    plan: PlanArgs,
    /// Output folder: `<planner>/scenario_NN_run.json` and its CSVs, as `simulate` writes.
    #[arg(long)]
    out: PathBuf,
}

impl PlanArgs {
    /// The area (its scenario number and its name for messages) and the setup.
    fn resolve(&self) -> Result<Option<(Field, String, PilotSetup)>> {
        let Some(path) = &self.area else {
            return Ok(None);
        };
        let (field, scenario, name) = if path.is_dir() {
            let all = load_scenarios(path)?;
            let chosen = match self.scenario {
                Some(k) => all.into_iter().find(|s| s.id == k),
                None => all.into_iter().next(),
            };
            let Some(s) = chosen else {
                let which = self.scenario.map_or("any".to_string(), |k| k.to_string());
                bail!("{}: no scenario numbered {which}", path.display());
            };
            let name = path.join(&s.file).display().to_string();
            (s.field, s.id, name)
        } else {
            let field = read_field_csv(path)?;
            (
                field,
                self.scenario.unwrap_or(1),
                path.display().to_string(),
            )
        };
        let setup = PilotSetup {
            scenario,
            planner: self
                .planner
                .clone()
                .unwrap_or(Robot::Planner(PlannerKind::Mi)),
            opts: self.planner_args.opts()?,
            mission: self
                .rules
                .config_on(field.grid(), &format!("the area {name}"))?,
            seed: self.seed,
            max_speed_m_s: self.max_speed,
        };
        Ok(Some((field, name, setup)))
    }
}

/// Errors naming a batch file's line.
fn line_errors(source: &str, rows: &[LogRow]) -> impl Fn(usize, String) -> Error {
    let source = source.to_string();
    let lines: Vec<usize> = rows.iter().map(|r| r.line).collect();
    move |i, m| Error::parse(&source, lines.get(i).copied().unwrap_or(0), m)
}

fn read_rows(path: &Path) -> Result<(String, Vec<LogRow>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path.display().to_string();
    let rows = parse_log_rows(&text, &name, true)?;
    Ok((name, rows))
}

pub fn run(a: Args) -> Result<()> {
    match a.command {
        Some(Sub::Replay(r)) => replay(r),
        None => live(a.live),
    }
}

fn live(a: LiveArgs) -> Result<()> {
    let Some(dir) = &a.state else {
        bail!("give --state DIR, the mission's folder (or `tidepool pilot replay LOG`)");
    };
    let wanted = a.plan.resolve()?;
    let mut service = if Service::exists(dir) {
        let s = Service::open(dir, a.plan.planner.as_ref())?;
        if let Some((field, name, setup)) = &wanted
            && (s.setup() != setup || s.area() != field)
        {
            bail!(
                "{} holds a mission of {} on {} (scenario {}); --area {name} with these \
                     options is another. Leave --area out to resume it, or give another --state",
                dir.display(),
                s.setup().planner,
                s.area_name(),
                s.setup().scenario
            );
        }
        eprintln!(
            "resumed the mission in {} on {}, planned by {}: {} batches applied",
            dir.display(),
            s.area_name(),
            s.setup().planner,
            s.batches()
        );
        s
    } else {
        let Some((field, name, setup)) = wanted else {
            bail!(
                "{} holds no mission: give --area (and --planner) to start one",
                dir.display()
            );
        };
        let (s, _token) = Service::create(dir, field, &name, setup)?;
        eprintln!(
            "started a mission in {} on {name}, planned by {}; its token is in {}",
            dir.display(),
            s.setup().planner,
            dir.join(tidepool_pilot::service::TOKEN_FILE).display()
        );
        s
    };
    let settings = a.flight.settings(service.area().grid())?;
    service.set_settings(settings)?;
    if let Some(path) = &a.samples {
        let (name, rows) = read_rows(path)?;
        let Some(seq) = a.seq else {
            bail!("--samples needs --seq N, the batch's number");
        };
        let fixes: Vec<Fix> = rows.iter().map(|r| r.fix).collect();
        let reply = service.apply(seq, fixes, &line_errors(&name, &rows))?;
        println!("{}", reply.body);
        if reply.repeated {
            eprintln!("batch {seq} was applied before: its answer again, nothing changed");
        }
        if let Some(out) = &a.next_out {
            let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
            let Some(format) = MissionFormat::from_extension(ext) else {
                bail!(
                    "{}: name it .plan, .waypoints, .geojson or .csv",
                    out.display()
                );
            };
            std::fs::write(out, service.next_file(format)?)
                .with_context(|| format!("writing {}", out.display()))?;
        }
        return Ok(());
    }
    let Some(addr) = &a.listen else {
        eprintln!("{}", service.status());
        return Ok(());
    };
    let shared = Arc::new(Mutex::new(service));
    let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("binding {addr}"))?;
        let local = listener.local_addr()?;
        // The first line on stdout, as `serve` prints it: scripts read the port from it.
        println!("listening on http://{local}/");
        use std::io::Write as _;
        std::io::stdout().flush()?;
        tidepool_pilot::http::serve(listener, shared)
            .await
            .context("serving")
    })
}

fn replay(a: ReplayArgs) -> Result<()> {
    let Some((field, name, setup)) = a.plan.resolve()? else {
        bail!("give --area, the area the mission ran on");
    };
    let (source, rows) = read_rows(&a.log)?;
    let mut batches: BTreeMap<u64, Vec<LogRow>> = BTreeMap::new();
    for r in rows {
        let Some(seq) = r.seq else {
            bail!(
                "{source}:{}: the log needs a seq column (the batch of each row)",
                r.line
            );
        };
        batches.entry(seq).or_default().push(r);
    }
    let last = batches.keys().next_back().copied().unwrap_or(1);
    let mut pilot = new_pilot(&field, &setup).map_err(|e| anyhow!("{name}: {e}"))?;
    for seq in 1..=last {
        let rows = batches.remove(&seq).unwrap_or_default();
        let fixes: Vec<Fix> = rows.iter().map(|r| r.fix).collect();
        pilot.check_with(&fixes, &line_errors(&source, &rows))?;
        pilot.step(&fixes)?;
    }
    let run = pilot.run_record();
    let dir = a.out.join(tidepool_core::io::who_file_name(&run.who));
    write_run_files(&dir, &run, field.grid())?;
    eprintln!(
        "replayed {last} batches of {source}: {} samples, {} waypoints; wrote {}",
        run.samples.len(),
        run.waypoints.len(),
        dir.display()
    );
    Ok(())
}
