//! What a study runs on, read from disk: a scenario folder (made with the paper's set when
//! it does not exist yet) or a study file with the scenarios it names. Shared by the
//! server, the export, the report and the agents' rehearsal, so each sees the same fields.

use std::path::Path;

use tidepool_core::Grid;
use tidepool_core::error::FileError;
use tidepool_core::io::{self, LoadedScenario};
use tidepool_core::scenario::paper_specs;

use crate::config::{StudyConfig, StudyScenario};
use crate::error::{Result, StudyError};
use crate::study_file::{StudyFile, parse_study_file};

/// The scenarios of a study folder, and what reading it noticed (for the caller to show).
#[derive(Debug, Clone)]
pub struct StudyScenarios {
    /// The fields, by id.
    pub scenarios: Vec<LoadedScenario>,
    /// What the reader assumed, and whether the folder was made here.
    pub notes: Vec<String>,
}

/// The scenarios of the study folder `dir`; when it does not exist, the paper's set (seed 1,
/// 6 GP fields and 6 mixtures on the paper's grid) is written there first.
pub fn study_scenarios(dir: &Path) -> Result<StudyScenarios> {
    let mut notes = Vec::new();
    if !dir.exists() {
        let set = io::generate_scenario_set(&paper_specs(), 1, &Grid::paper())?;
        io::write_scenario_set(dir, &set, Some(1))?;
        notes.push(format!(
            "wrote the paper's scenario set (seed 1) to {}",
            dir.display()
        ));
    }
    let set = io::load_scenario_set(dir)?;
    notes.extend(set.notes);
    Ok(StudyScenarios {
        scenarios: set.scenarios,
        notes,
    })
}

/// The scenarios as the server holds them.
pub fn to_study(s: &[LoadedScenario]) -> Vec<StudyScenario> {
    s.iter()
        .map(|s| StudyScenario {
            id: s.id,
            field: s.field.clone(),
        })
        .collect()
}

/// A study file with its text and the scenarios it names, in its order.
#[derive(Debug, Clone)]
pub struct LoadedStudy {
    /// The checked file.
    pub file: StudyFile,
    /// Its name as given and its text (the database keeps both, with the text's hash).
    pub source: (String, String),
    /// Its fields, in the file's order.
    pub scenarios: Vec<LoadedScenario>,
    /// What reading its scenario folder noticed.
    pub notes: Vec<String>,
}

impl LoadedStudy {
    /// Reads and checks the study file at `path` with its scenarios (its folder is relative
    /// to the file's own folder, and made with the paper set when absent).
    pub fn read(path: &Path) -> Result<LoadedStudy> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file = parse_study_file(&name, &text)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let folder = base.join(&file.scenario_folder);
        let all = study_scenarios(&folder)?;
        let mut scenarios = Vec::new();
        for id in &file.fields {
            let s = all.scenarios.iter().find(|s| s.id == *id).ok_or_else(|| {
                FileError::key(
                    &name,
                    "scenarios.fields",
                    format!(
                        "field {id} is not in {} (it has {:?})",
                        folder.display(),
                        all.scenarios.iter().map(|s| s.id).collect::<Vec<_>>()
                    ),
                )
            })?;
            scenarios.push(s.clone());
        }
        Ok(LoadedStudy {
            file,
            source: (name, text),
            scenarios,
            notes: all.notes,
        })
    }

    /// The server's configuration of this study: its fields, order rule, rules, texts,
    /// survey, conditions and source (the practice field is the caller's, when it has one).
    pub fn config(&self, admin_token: String) -> StudyConfig {
        StudyConfig {
            order: self.file.order,
            budget: self.file.budget,
            max_waypoints: self.file.max_waypoints,
            design: self.file.design.clone(),
            source: Some(self.source.clone()),
            ..StudyConfig::new(to_study(&self.scenarios), admin_token)
        }
    }
}
