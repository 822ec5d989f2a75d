//! `tidepool study`: the study file of a research group's own study: `init` writes the
//! template (the paper's study) and `check` validates a file (`serve --study` runs it).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_study::study_file::{STUDY_TEMPLATE, parse_study_file};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Sub,
}

#[derive(clap::Subcommand, Debug)]
enum Sub {
    /// Write the commented template: the paper's study as a study file.
    Init {
        /// Where to write it.
        #[arg(default_value = "study.toml")]
        path: PathBuf,
    },
    /// Check a study file and summarise it (every error names the line and key).
    Check {
        /// The study file.
        path: PathBuf,
    },
}

pub fn run(a: Args) -> Result<()> {
    match a.command {
        Sub::Init { path } => {
            if path.exists() {
                bail!("{} exists; not overwriting it", path.display());
            }
            std::fs::write(&path, STUDY_TEMPLATE)
                .with_context(|| format!("writing {}", path.display()))?;
            println!("wrote {}", path.display());
            Ok(())
        }
        Sub::Check { path } => {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            let s = parse_study_file(&path.display().to_string(), &text)?;
            println!(
                "{}: {:?}, {} fields from {}, budget {}, {} survey questions, conditions {} ({:?})",
                path.display(),
                s.design.title,
                s.fields.len(),
                s.scenario_folder,
                s.budget,
                s.design.survey.len(),
                s.design
                    .conditions
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                s.design.assignment
            );
            Ok(())
        }
    }
}
