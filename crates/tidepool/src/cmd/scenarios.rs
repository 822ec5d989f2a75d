//! `tidepool scenarios`: the 12 fields, their manifest and pictures.

use std::path::PathBuf;

use anyhow::Result;

use super::common::{GridOpts, MixtureOpts, generate_scenarios};
use crate::figures;

/// Arguments of `tidepool scenarios`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Master seed of the scenario set.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/scenarios")]
    out: PathBuf,
    #[command(flatten)]
    mixture: MixtureOpts,
    #[command(flatten)]
    grid: GridOpts,
}

pub fn run(a: Args) -> Result<()> {
    let scenarios = generate_scenarios(a.seed, &a.mixture, &a.grid)?;
    tidepool_core::io::write_scenario_set(&a.out, &scenarios, Some(a.seed))?;
    for s in &scenarios {
        figures::scenario_picture(&a.out, s, &[])?;
    }
    eprintln!("wrote {} scenarios to {}", scenarios.len(), a.out.display());
    Ok(())
}
