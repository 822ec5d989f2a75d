//! Scenario folders: the true fields of a study as `scenario_NN.csv` files in the original
//! layout plus a `manifest.json` that says how each was made (seed, spec, family).

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::json::json_error;
use super::text::{io_error, read_text, source_name, write_text};
use super::{read_field_csv, write_field_csv};
use crate::scenario::{self, Family, ScenarioSpec};
use crate::{Error, Field, Grid, Result};

/// The manifest's file name in a scenario folder.
pub const SCENARIO_MANIFEST: &str = "manifest.json";

/// The version written into every manifest.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A scenario as loaded: the true field plus what is known of how it was made.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    /// Scenario number (1-based).
    pub id: usize,
    /// GP draw or mixture.
    pub family: Family,
    /// The true field.
    pub field: Field,
    /// File name inside the folder.
    pub file: String,
    /// The scenario's own seed, when generated here.
    pub seed: Option<u64>,
    /// How it was generated, when known.
    pub spec: Option<ScenarioSpec>,
}

/// One entry of a scenario manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Scenario number.
    pub id: usize,
    /// GP draw or mixture.
    pub family: Family,
    /// Field file name, relative to the folder.
    pub file: String,
    /// The scenario's own seed.
    pub seed: Option<u64>,
    /// How it was generated.
    pub spec: Option<ScenarioSpec>,
}

/// `manifest.json` of a scenario folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// The program that wrote it.
    pub tool: String,
    /// Its version.
    pub version: String,
    /// The study's master seed, when the set was generated from one.
    pub master_seed: Option<u64>,
    /// The first field's grid (each field file carries its own, and readers use that: the
    /// windows of an import have grids of their own).
    pub grid: Grid,
    /// The scenarios, in order.
    pub scenarios: Vec<ManifestEntry>,
}

/// A loaded scenario folder and what the reader had to assume, for the caller to show.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    /// The scenarios, in the manifest's (or file-name) order.
    pub scenarios: Vec<LoadedScenario>,
    /// The master seed from the manifest, if any.
    pub master_seed: Option<u64>,
    /// Assumptions made while reading (e.g. families by the paper's numbering).
    pub notes: Vec<String>,
}

/// Scenarios of `specs` (ids 1, 2, ... in order) generated from `seed` on `grid`.
pub fn generate_scenario_set(
    specs: &[ScenarioSpec],
    seed: u64,
    grid: &Grid,
) -> Result<Vec<LoadedScenario>> {
    Ok(scenario::generate_scenarios(specs, seed, grid)?
        .into_iter()
        .map(|s| LoadedScenario {
            id: s.id,
            family: s.spec.family(),
            file: format!("scenario_{:02}.csv", s.id),
            seed: Some(s.seed),
            spec: Some(s.spec),
            field: s.field,
        })
        .collect())
}

/// Writes `value` as pretty JSON (with a final newline) to `path`.
pub fn write_json_file<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::parse(&source_name(path), 0, e.to_string()))?;
    write_text(path, &(text + "\n"))
}

/// Reads JSON from `path`; a parse error names the file and line.
pub fn read_json_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    serde_json::from_str(&read_text(path)?).map_err(|e| json_error(&source_name(path), &e))
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(io_error(dir))
}

/// Writes the scenario fields in the original layout plus `manifest.json`.
pub fn write_scenario_set(
    dir: &Path,
    scenarios: &[LoadedScenario],
    master_seed: Option<u64>,
) -> Result<()> {
    create_dir(dir)?;
    for s in scenarios {
        write_field_csv(&dir.join(&s.file), &s.field)?;
    }
    let manifest = Manifest {
        tool: "tidepool".into(),
        version: VERSION.into(),
        master_seed,
        grid: scenarios
            .first()
            .map(|s| *s.field.grid())
            .unwrap_or_else(Grid::paper),
        scenarios: scenarios
            .iter()
            .map(|s| ManifestEntry {
                id: s.id,
                family: s.family,
                file: s.file.clone(),
                seed: s.seed,
                spec: s.spec.clone(),
            })
            .collect(),
    };
    write_json_file(&dir.join(SCENARIO_MANIFEST), &manifest)
}

/// Loads a scenario folder: from its `manifest.json`, or else every `*.csv` in it numbered
/// by the last number in its name (families by the paper's convention: 1-6 GP, 7-12 GMM,
/// said in the set's notes).
pub fn load_scenario_set(dir: &Path) -> Result<ScenarioSet> {
    let mpath = dir.join(SCENARIO_MANIFEST);
    if mpath.exists() {
        let m: Manifest = read_json_file(&mpath)?;
        let mut scenarios = Vec::with_capacity(m.scenarios.len());
        for e in m.scenarios {
            if scenarios.iter().any(|s: &LoadedScenario| s.id == e.id) {
                return Err(Error::parse(
                    &mpath.display().to_string(),
                    0,
                    format!("scenario {} is listed twice", e.id),
                ));
            }
            let field = read_field_csv(&dir.join(&e.file))?;
            scenarios.push(LoadedScenario {
                id: e.id,
                family: e.family,
                field,
                file: e.file,
                seed: e.seed,
                spec: e.spec,
            });
        }
        return Ok(ScenarioSet {
            scenarios,
            master_seed: m.master_seed,
            notes: Vec::new(),
        });
    }
    let mut files: Vec<(usize, PathBuf)> = Vec::new();
    for e in fs::read_dir(dir).map_err(io_error(dir))? {
        let p = e.map_err(io_error(dir))?.path();
        if p.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        let id = trailing_number(&p).ok_or_else(|| {
            Error::invalid(
                "scenario folder",
                format!(
                    "{}: no manifest.json, and the field file name carries no scenario number \
                     (name them e.g. scenario_01.csv)",
                    p.display()
                ),
            )
        })?;
        if let Some((_, q)) = files.iter().find(|(k, _)| *k == id) {
            return Err(Error::invalid(
                "scenario folder",
                format!(
                    "{} and {} both claim scenario {id}",
                    q.display(),
                    p.display()
                ),
            ));
        }
        files.push((id, p));
    }
    files.sort();
    if files.is_empty() {
        return Err(Error::invalid(
            "scenario folder",
            format!(
                "{}: no manifest.json and no .csv field files",
                dir.display()
            ),
        ));
    }
    let scenarios = files
        .iter()
        .map(|(id, p)| {
            Ok(LoadedScenario {
                id: *id,
                family: if *id <= 6 {
                    Family::Gp
                } else {
                    Family::Mixture
                },
                field: read_field_csv(p)?,
                file: p
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                seed: None,
                spec: None,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ScenarioSet {
        scenarios,
        master_seed: None,
        notes: vec![format!(
            "{}: no manifest.json; numbering fields by file name, families by the paper's \
             convention (1-6 GP, 7-12 GMM)",
            dir.display()
        )],
    })
}

/// The last run of digits in a file's stem (`field12.csv` -> 12).
fn trailing_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tidepool-set-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_written_set_loads_back_with_its_seeds_and_specs() {
        let specs = scenario::paper_specs();
        let set = generate_scenario_set(&specs[..2], 7, &Grid::paper()).unwrap();
        let d = tmp("roundtrip");
        write_scenario_set(&d, &set, Some(7)).unwrap();
        let back = load_scenario_set(&d).unwrap();
        assert_eq!(back.master_seed, Some(7));
        assert!(back.notes.is_empty());
        assert_eq!(back.scenarios.len(), 2);
        for (a, b) in set.iter().zip(&back.scenarios) {
            assert_eq!(
                (a.id, a.family, &a.file, a.seed),
                (b.id, b.family, &b.file, b.seed)
            );
            assert_eq!(a.field.values(), b.field.values());
        }
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_folder_without_manifest_is_numbered_by_file_name_and_says_so() {
        let specs = scenario::paper_specs();
        let set = generate_scenario_set(&specs[..1], 1, &Grid::paper()).unwrap();
        let d = tmp("plain");
        create_dir(&d).unwrap();
        write_field_csv(&d.join("field9.csv"), &set[0].field).unwrap();
        let back = load_scenario_set(&d).unwrap();
        assert_eq!(back.scenarios[0].id, 9);
        assert_eq!(back.scenarios[0].family, Family::Mixture);
        assert!(
            back.notes[0].contains("no manifest.json"),
            "{:?}",
            back.notes
        );
        write_field_csv(&d.join("other09.csv"), &set[0].field).unwrap();
        let e = load_scenario_set(&d).unwrap_err().to_string();
        assert!(e.contains("both claim scenario 9"), "{e}");
        fs::write(d.join(SCENARIO_MANIFEST), "{\n  \"tool\": 3\n}").unwrap();
        let e = load_scenario_set(&d).unwrap_err().to_string();
        assert!(e.contains("manifest.json:2"), "{e}");
        fs::remove_dir_all(&d).unwrap();
    }
}
