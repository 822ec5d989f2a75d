//! What a report is made of, gathered from where it was given: a study database's
//! participants (read by the study crate), folders of run files, a `tidepool reproduce
//! --scenarios N` folder. Each input is listed for the page, and a run or participant given
//! twice (a database and its own export) is refused.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use tidepool_core::io::{LoadedScenario, load_scenario_set};
use tidepool_core::record::{ParticipantRecord, RunKind, RunRecord};

use super::{ManySet, Provenance, ReportError, StudySet};
use crate::evaluation::Truth;
use crate::results::MadeBy;
use crate::runs::load_runs;

/// The runs and participants on the study's own fields, with the inputs they came from.
#[derive(Debug, Clone, Default)]
pub struct Gathered {
    /// Every run given.
    pub runs: Vec<RunRecord>,
    /// Every participant given (people and agents).
    pub participants: Vec<ParticipantRecord>,
    /// The inputs, one line each, for the report's page.
    pub sources: Vec<String>,
    /// What the readers noticed (cells sampled twice), for the caller to show.
    pub notes: Vec<String>,
}

/// The "made by" line of a folder of runs, from its manifest.
fn made_by(p: &Path) -> Option<String> {
    let m = MadeBy::of(p)?;
    Some(format!(
        "{} made by `{}` (tidepool {})",
        p.display(),
        m.command.join(" "),
        m.version
    ))
}

impl Gathered {
    /// Nothing yet but the fields' source (`fields: ...` on the page).
    pub fn new(fields: &str) -> Gathered {
        Gathered {
            sources: vec![format!("fields: {fields}")],
            ..Gathered::default()
        }
    }

    /// Adds participants with their runs, read from `source` (a study database).
    pub fn add_participants(
        &mut self,
        source: String,
        participants: impl IntoIterator<Item = (ParticipantRecord, Vec<RunRecord>)>,
    ) {
        for (p, runs) in participants {
            self.participants.push(p);
            self.runs.extend(runs);
        }
        self.sources.push(source);
    }

    /// Adds the runs of folders or files on `scenarios` (sample files count as people's),
    /// with the participant lists beside them and each folder's "made by" line.
    pub fn add_folders(
        &mut self,
        paths: &[PathBuf],
        scenarios: &[LoadedScenario],
    ) -> Result<(), ReportError> {
        for p in paths {
            self.sources.push(format!("runs: {}", p.display()));
            self.sources.extend(made_by(p));
        }
        let set = load_runs(paths, scenarios, RunKind::Human)?;
        self.runs.extend(set.runs);
        self.participants.extend(set.participants);
        self.notes.extend(set.notes);
        Ok(())
    }

    /// Refuses a run or a participant given twice (e.g. a database and its own export).
    pub fn check_unique(&self) -> Result<(), ReportError> {
        let mut seen = HashSet::new();
        for r in &self.runs {
            if !seen.insert((r.who.as_str(), r.kind, r.scenario, r.seed)) {
                return Err(ReportError::RunTwice {
                    kind: r.kind,
                    who: r.who.clone(),
                    scenario: r.scenario,
                    seed: r.seed,
                });
            }
        }
        let mut codes = HashSet::new();
        for p in &self.participants {
            if !codes.insert(p.code.as_str()) {
                return Err(ReportError::ParticipantTwice(p.code.clone()));
            }
        }
        Ok(())
    }

    /// The study's set on `scenarios`'s fields.
    pub fn into_set(self, scenarios: &[LoadedScenario]) -> StudySet<'_> {
        StudySet {
            truths: scenarios.iter().map(Truth::from).collect(),
            runs: self.runs,
            participants: self.participants,
        }
    }
}

/// Robot runs of a `tidepool reproduce --scenarios N` folder with the fields they ran on.
#[derive(Debug, Clone)]
pub struct ManyRuns {
    /// The folder.
    pub dir: PathBuf,
    /// Its `scenarios/`.
    pub scenarios: Vec<LoadedScenario>,
    /// Its `runs/`.
    pub runs: Vec<RunRecord>,
    /// What the readers noticed, for the caller to show.
    pub notes: Vec<String>,
}

impl ManyRuns {
    /// Reads `dir/scenarios` and `dir/runs`.
    pub fn read(dir: &Path) -> Result<ManyRuns, ReportError> {
        let fields = dir.join("scenarios");
        let set = load_scenario_set(&fields).map_err(|e| ReportError::NotReproduced {
            dir: dir.to_path_buf(),
            source: e,
        })?;
        let runs = load_runs(&[dir.join("runs")], &set.scenarios, RunKind::Robot)?;
        let mut notes: Vec<String> = set.notes.iter().map(ToString::to_string).collect();
        notes.extend(runs.notes);
        Ok(ManyRuns {
            dir: dir.to_path_buf(),
            scenarios: set.scenarios,
            runs: runs.runs,
            notes,
        })
    }

    /// Its input lines for the report's page.
    pub fn sources(&self) -> Vec<String> {
        let mut s = vec![format!(
            "many scenarios: {} ({} runs)",
            self.dir.display(),
            self.runs.len()
        )];
        s.extend(made_by(&self.dir));
        s
    }

    /// The set the report scores.
    pub fn set(&self) -> ManySet<'_> {
        ManySet {
            truths: self.scenarios.iter().map(Truth::from).collect(),
            runs: self.runs.clone(),
            source: self.dir.display().to_string(),
        }
    }
}

impl Provenance {
    /// This tool's provenance for `command`, `sources` and the seeds of the robot runs among
    /// `runs` (sorted, each once).
    pub fn of<'r>(
        command: Vec<String>,
        sources: Vec<String>,
        runs: impl IntoIterator<Item = &'r RunRecord>,
    ) -> Provenance {
        let mut seeds: Vec<u64> = runs
            .into_iter()
            .filter(|r| r.kind == RunKind::Robot)
            .map(|r| r.seed)
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        Provenance {
            tool: format!("tidepool {}", tidepool_core::io::VERSION),
            command,
            sources,
            seeds,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::Cell;

    fn run(who: &str, kind: RunKind, scenario: usize, seed: u64) -> RunRecord {
        RunRecord {
            scenario,
            who: who.into(),
            kind,
            seed,
            start: Cell { col: 0, row: 0 },
            waypoints: Vec::new(),
            samples: Vec::new(),
            steps: Vec::new(),
            planner: None,
            measured: false,
            rules: None,
            travelled_m: None,
            external: None,
        }
    }

    #[test]
    fn a_run_given_twice_is_refused_with_its_identity() {
        let mut g = Gathered::new("test");
        g.runs = vec![
            run("P1", RunKind::Human, 3, 0),
            run("P1", RunKind::Human, 4, 0),
            run("entropy", RunKind::Robot, 3, 1),
            run("P1", RunKind::Human, 3, 0),
        ];
        match g.check_unique() {
            Err(ReportError::RunTwice {
                kind,
                who,
                scenario,
                seed,
            }) => assert_eq!(
                (kind, who.as_str(), scenario, seed),
                (RunKind::Human, "P1", 3, 0)
            ),
            other => panic!("expected RunTwice, got {other:?}"),
        }
        g.runs.pop();
        assert!(g.check_unique().is_ok());
    }

    #[test]
    fn robot_seeds_are_listed_once_in_order_and_people_have_none() {
        let runs = [
            run("mi", RunKind::Robot, 1, 7),
            run("P1", RunKind::Human, 1, 99),
            run("entropy", RunKind::Robot, 1, 2),
            run("mi", RunKind::Robot, 2, 7),
        ];
        let p = Provenance::of(vec![], vec![], &runs);
        assert_eq!(p.seeds, vec![2, 7]);
    }
}
