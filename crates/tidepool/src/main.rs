//! The `tidepool` command: a thin layer over the library crates that parses arguments,
//! reads and writes files and shows progress.

mod cmd;
mod figures;
mod progress;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Adaptive-sampling studies: scenarios, robot missions, reconstructions and the paper's tables.
#[derive(Parser)]
#[command(name = "tidepool", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write the 12 scenario fields (original CSV layout), a manifest and a picture of each.
    Scenarios(cmd::scenarios::Args),
    /// A real raster (GeoTIFF, NetCDF) to a scenario folder: windows, bands, cells.
    Import(cmd::import::Args),
    /// Run planners on scenarios; write sample files, waypoints and per-step records.
    Simulate(cmd::simulate::Args),
    /// Score sample files or run records against fields with both reconstructions.
    Evaluate(cmd::evaluate::Args),
    /// Reconstruct a field from one sample file (V4 or GP) on a field file's grid.
    Reconstruct(cmd::reconstruct::Args),
    /// A run's waypoints for a vehicle: GeoJSON, QGroundControl .plan, QGC WPL 110 or CSV
    Mission(cmd::mission::Args),
    /// A planner in a vehicle's loop: logged samples in, the next waypoint out (HTTP/JSON or
    /// one batch per call), the mission's state in SQLite; `pilot replay LOG` scores a log.
    Pilot(Box<cmd::pilot::Args>),
    /// A simulated vehicle driving a pilot over HTTP across a true field, with noise.
    Vehicle(cmd::vehicle::Args),
    /// The whole robot study: scenarios, every planner, both reconstructions, Table 1, figures.
    Reproduce(cmd::reproduce::Args),
    /// The human study in the browser, on an embedded SQLite store.
    Serve(cmd::serve::Args),
    /// Export a study database: sample files, run records, clicks and survey answers.
    Export(cmd::export::Args),
    /// Copy a study database while the server runs (a consistent snapshot, by VACUUM INTO).
    Backup(cmd::export::BackupArgs),
    /// Virtual participants play the study's scenarios; written as `export` writes people.
    Agents(cmd::agents::Args),
    /// Simulated participants clicking against a running server (loopback); latency, lost clicks.
    Loadtest(cmd::loadtest::Args),
    /// The study report: the paper's figures and tables with tests and intervals, as HTML.
    Report(cmd::report::Args),
    /// A grid of generator settings x planners x scenarios as resumable units, locally or
    /// as a Slurm job array; `sweep init`, `sweep merge DIR`, `sweep status DIR`.
    Sweep(cmd::sweep::Args),
    /// A study file for your own study: `study init` writes the template, `study check` checks one.
    Study(cmd::study::Args),
    /// Whole missions at any grid size, one process each: seconds per mission and peak
    /// memory per planner (`bench missions`).
    Bench(cmd::bench::Args),
}

/// Options shared by commands that run many missions.
#[derive(clap::Args, Debug, Clone)]
pub struct RunOpts {
    /// Master seed: the same seed gives the same results at any thread count.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Keeps freed memory in the process for the next allocation instead of handing it back to
/// the system. The planners allocate matrices of several MB per decision; glibc's defaults
/// return such blocks (mmap, heap trimming) and fault them in again on the next decision,
/// which on the 2-core VMs here was about 40% of an assisted `mi` suggestion
/// (docs/results/issue12). The process keeps its peak heap instead.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: mallopt only sets the allocator's parameters; it runs before any other thread.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

fn main() {
    keep_freed_memory();
    let cli = Cli::parse();
    // The libraries log through `tracing` (the study server's internal errors, failed
    // accepts): one line each on stderr, with time, level and target.
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::INFO)
        .with_ansi(false)
        .init();
    let result = match cli.command {
        Command::Scenarios(a) => cmd::scenarios::run(a),
        Command::Import(a) => cmd::import::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Evaluate(a) => cmd::evaluate::run(a),
        Command::Reconstruct(a) => cmd::reconstruct::run(a),
        Command::Mission(a) => cmd::mission::run(a),
        Command::Pilot(a) => cmd::pilot::run(*a),
        Command::Vehicle(a) => cmd::vehicle::run(a),
        Command::Reproduce(a) => cmd::reproduce::run(a),
        Command::Serve(a) => cmd::serve::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Backup(a) => cmd::export::backup(a),
        Command::Agents(a) => cmd::agents::run(a),
        Command::Loadtest(a) => cmd::loadtest::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Study(a) => cmd::study::run(a),
        Command::Bench(a) => cmd::bench::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
