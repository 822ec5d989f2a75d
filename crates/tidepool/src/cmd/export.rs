//! `tidepool export`: everything a study recorded, as files `tidepool evaluate` reads.

use std::path::PathBuf;

use anyhow::{Context, Result};
use tidepool_study::Store;

use tidepool_study::source::to_study;

use super::serve::StudyFiles;

/// Arguments of `tidepool export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    files: StudyFiles,
    /// Output folder: <code>/scenario_NN_samples.csv and _run.json per participant and
    /// field, clicks and survey answers as CSV and JSON.
    #[arg(long, default_value = "out/export")]
    out: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    let db = &a.files.db;
    if !db.exists() {
        anyhow::bail!("{}: no such study database", db.display());
    }
    let scenarios = a.files.scenarios()?;
    let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
    let summary = tidepool_study::export(&store, &to_study(&scenarios), &a.out)?;
    eprintln!("exported {summary:?} to {}", a.out.display());
    Ok(())
}

/// Arguments of `tidepool backup`.
#[derive(clap::Args, Debug)]
pub struct BackupArgs {
    /// The study database to copy (it may be in use by `tidepool serve`).
    #[arg(long, default_value = "study.sqlite")]
    db: PathBuf,
    /// The new file; it must not exist.
    #[arg(long)]
    out: PathBuf,
}

pub fn backup(a: BackupArgs) -> Result<()> {
    tidepool_study::store::backup(&a.db, &a.out)
        .with_context(|| format!("backing up {} to {}", a.db.display(), a.out.display()))?;
    let bytes = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "backed up {} to {} ({bytes} bytes)",
        a.db.display(),
        a.out.display()
    );
    Ok(())
}
