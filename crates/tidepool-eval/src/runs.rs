//! Reading runs back: any mix of run folders (`tidepool reproduce`'s `runs/`, an export, an
//! agents folder), `_run.json` records and bare `scenario_NN_samples.csv` files, with the
//! `participants.json` lists beside them; and the scenario folder a `reproduce` folder keeps
//! beside its runs. The files themselves are the core's formats (`tidepool_core::io`).

use std::fs;
use std::path::{Path, PathBuf};

use tidepool_core::io::{
    LoadedScenario, SCENARIO_MANIFEST, duplicate_cells, read_json_file, read_log_csv,
    read_samples_csv, samples_problem,
};
use tidepool_core::record::{PARTICIPANTS_FILE, ParticipantRecord, RunKind, RunRecord};
use tidepool_core::{Error, Result};

/// Runs read from files, the participants found beside them, and what the reader noticed.
#[derive(Debug, Clone, Default)]
pub struct RunSet {
    /// The runs, ordered by file path.
    pub runs: Vec<RunRecord>,
    /// Participant records from `participants.json` files in the given folders (and up to
    /// two levels below), for orders, strategies and surveys.
    pub participants: Vec<ParticipantRecord>,
    /// Warnings for the caller to show (e.g. cells sampled twice).
    pub notes: Vec<String>,
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The scenario number in a file name such as `scenario_07_samples.csv`.
fn scenario_number(path: &Path) -> Option<usize> {
    let name = path.file_name()?.to_str()?;
    let rest = name.strip_prefix("scenario_")?;
    rest.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned()
}

/// The `_run.json` twin of a `_samples.csv` file when it exists (it says who and what
/// kind made the run), else the file itself.
fn twin_or_self(p: &Path) -> PathBuf {
    let name = file_name(p);
    match name.strip_suffix("_samples.csv") {
        Some(stem) if p.with_file_name(format!("{stem}_run.json")).exists() => {
            p.with_file_name(format!("{stem}_run.json"))
        }
        _ => p.to_path_buf(),
    }
}

fn missing(p: &Path) -> Error {
    Error::Missing {
        what: "runs",
        path: p.to_path_buf(),
    }
}

/// Run files below a folder; a `_samples.csv` whose `_run.json` twin is there is skipped.
fn collect_run_files(p: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    if p.is_dir() {
        for e in fs::read_dir(p).map_err(io_error(p))? {
            collect_run_files(&e.map_err(io_error(p))?.path(), out)?;
        }
    } else if p.exists() {
        let name = file_name(p);
        // A run folder holds both forms of a run: take the JSON record, skip its CSV twin.
        let twin = name
            .strip_suffix("_samples.csv")
            .map(|stem| p.with_file_name(format!("{stem}_run.json")));
        if name.ends_with("_run.json")
            || name.ends_with("_log.csv")
            || (name.ends_with("_samples.csv") && !twin.is_some_and(|t| t.exists()))
        {
            out.push(p.to_path_buf());
        }
    } else {
        return Err(missing(p));
    }
    Ok(())
}

/// `participants.json` files in `p` or its sub-folders (`depth` levels down).
fn participant_files(p: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<()> {
    if !p.is_dir() {
        return Ok(());
    }
    let f = p.join(PARTICIPANTS_FILE);
    if f.is_file() {
        out.push(f);
    }
    if depth > 0 {
        let mut subs: Vec<PathBuf> = Vec::new();
        for e in fs::read_dir(p).map_err(io_error(p))? {
            subs.push(e.map_err(io_error(p))?.path());
        }
        subs.sort();
        for s in subs {
            participant_files(&s, depth - 1, out)?;
        }
    }
    Ok(())
}

fn scenario_of<'a>(
    scenarios: &'a [LoadedScenario],
    id: usize,
    file: &Path,
) -> Result<&'a LoadedScenario> {
    scenarios.iter().find(|s| s.id == id).ok_or_else(|| {
        Error::invalid(
            "runs",
            format!("{}: scenario {id} is not among the fields", file.display()),
        )
    })
}

/// A run from one file, and for a vehicle log what its binning did.
fn read_one(
    f: &Path,
    scenarios: &[LoadedScenario],
    samples_kind: RunKind,
) -> Result<(RunRecord, Option<String>)> {
    if file_name(f).ends_with("_run.json") {
        let run: RunRecord = read_json_file(f)?;
        let sc = scenario_of(scenarios, run.scenario, f)?;
        if let Some(msg) = samples_problem(sc.field.grid(), &run.samples) {
            return Err(Error::invalid("runs", format!("{}: {msg}", f.display())));
        }
        return Ok((run, None));
    }
    let id = scenario_number(f).ok_or_else(|| {
        Error::invalid(
            "runs",
            format!(
                "{}: cannot tell the scenario: name sample files scenario_NN_samples.csv \
                 (vehicle logs scenario_NN_log.csv)",
                f.display()
            ),
        )
    })?;
    let sc = scenario_of(scenarios, id, f)?;
    let measured = file_name(f).ends_with("_log.csv");
    let (samples, note) = if measured {
        let log = read_log_csv(f, sc.field.grid())?;
        let note = format!("{}: {}", f.display(), log.summary());
        (log.samples, Some(note))
    } else {
        (read_samples_csv(f, sc.field.grid())?, None)
    };
    let who = f
        .parent()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "samples".into());
    let run = RunRecord {
        scenario: id,
        who,
        kind: samples_kind,
        seed: 0,
        start: samples
            .first()
            .map(|s| s.cell)
            .unwrap_or_else(|| sc.field.grid().top_left()),
        waypoints: Vec::new(),
        samples,
        steps: Vec::new(),
        planner: None,
        measured,
        rules: None,
        travelled_m: None,
        external: None,
    };
    Ok((run, note))
}

/// Reads runs from paths: `*_run.json` records, `scenario_NN*_samples.csv` sample files
/// and `scenario_NN*_log.csv` vehicle logs (binned to cells, see
/// `tidepool_core::io::parse_log_csv`; who = the folder's name, kind = `samples_kind`), or
/// folders searched recursively for them, with the `participants.json` files of the folders. A sample file whose
/// `_run.json` twin exists is read from the twin; the same file named twice is read once.
/// Every run is checked against its scenario's grid.
pub fn load_runs(
    paths: &[PathBuf],
    scenarios: &[LoadedScenario],
    samples_kind: RunKind,
) -> Result<RunSet> {
    let mut files = Vec::new();
    let mut pfiles = Vec::new();
    for p in paths {
        if p.is_dir() {
            collect_run_files(p, &mut files)?;
            participant_files(p, 2, &mut pfiles)?;
        } else if p.exists() {
            files.push(twin_or_self(p));
        } else {
            return Err(missing(p));
        }
    }
    let mut canon: Vec<(PathBuf, PathBuf)> = files
        .into_iter()
        .map(|f| Ok((fs::canonicalize(&f).map_err(io_error(&f))?, f)))
        .collect::<Result<_>>()?;
    canon.sort();
    canon.dedup_by(|a, b| a.0 == b.0);
    let mut set = RunSet::default();
    // Participant lists first: a malformed one is named even when no run is found.
    let mut canon_p: Vec<PathBuf> = pfiles
        .iter()
        .map(|f| fs::canonicalize(f).map_err(io_error(f)))
        .collect::<Result<_>>()?;
    canon_p.sort();
    canon_p.dedup();
    for f in canon_p {
        let list: Vec<ParticipantRecord> = read_json_file(&f).map_err(|e| match e {
            Error::Parse {
                source_name,
                line,
                message,
            } => Error::Parse {
                source_name,
                line,
                message: format!(
                    "{message}: expected a list of participant records (code, kind, folder, \
                     order, ...)"
                ),
            },
            other => other,
        })?;
        set.participants.extend(list);
    }
    for (_, f) in canon {
        let (run, note) = read_one(&f, scenarios, samples_kind)?;
        set.notes.extend(note);
        let dups = duplicate_cells(&run.samples);
        if !dups.is_empty() {
            set.notes.push(format!(
                "{}: {} cells sampled more than once (V4 averages them; the GP keeps all)",
                f.display(),
                dups.len()
            ));
        }
        set.runs.push(run);
    }
    if set.runs.is_empty() {
        return Err(Error::invalid(
            "runs",
            "no runs found (looked for *_run.json and scenario_NN_samples.csv)",
        ));
    }
    Ok(set)
}

/// The scenario folder of `tidepool reproduce` output named by run folders: the
/// `scenarios/` beside each given `runs/` folder (with a manifest). `None` when no given
/// folder is such a `runs/`; an error when they point at different scenario sets.
pub fn scenarios_beside(runs: &[PathBuf]) -> Result<Option<PathBuf>> {
    let mut found: Vec<PathBuf> = Vec::new();
    for r in runs {
        let beside = r
            .file_name()
            .filter(|n| *n == "runs")
            .and_then(|_| r.parent())
            .map(|p| p.join("scenarios"))
            .filter(|s| s.join(SCENARIO_MANIFEST).is_file());
        if let Some(s) = beside
            && !found.contains(&s)
        {
            found.push(s);
        }
    }
    match found.len() {
        0 => Ok(None),
        1 => Ok(found.pop()),
        _ => Err(Error::invalid(
            "runs",
            format!(
                "the run folders come from different scenario sets ({}); say which scenario \
                 folder to use",
                found
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_named_at_a_missing_path_are_an_error_carrying_the_path() {
        let missing = PathBuf::from("/no/such/runs/folder");
        match load_runs(std::slice::from_ref(&missing), &[], RunKind::Human) {
            Err(e @ Error::Missing { what: "runs", .. }) => {
                assert_eq!(
                    e.to_string(),
                    format!(
                        "invalid runs: {}: no such file or folder",
                        missing.display()
                    )
                );
                let Error::Missing { path, .. } = e else {
                    unreachable!()
                };
                assert_eq!(path, missing);
            }
            other => panic!("expected a missing-file error, got {other:?}"),
        }
    }

    #[test]
    fn the_scenarios_beside_a_reproduce_runs_folder_are_found_and_two_sets_refused() {
        let root =
            std::env::temp_dir().join(format!("tidepool-runs-beside-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        for d in ["a", "b"] {
            fs::create_dir_all(root.join(d).join("runs")).unwrap();
            fs::create_dir_all(root.join(d).join("scenarios")).unwrap();
            fs::write(root.join(d).join("scenarios").join(SCENARIO_MANIFEST), "{}").unwrap();
        }
        let a = root.join("a/runs");
        let b = root.join("b/runs");
        assert_eq!(
            scenarios_beside(std::slice::from_ref(&a)).unwrap(),
            Some(root.join("a/scenarios"))
        );
        assert_eq!(scenarios_beside(&[root.join("a")]).unwrap(), None);
        assert!(matches!(
            scenarios_beside(&[a, b]),
            Err(Error::Invalid { .. })
        ));
        fs::remove_dir_all(&root).unwrap();
    }
}
