//! Table 1 (average error per method and reconstruction, overall and per field family)
//! and the over-time summary, as rows that serialise to CSV/JSON and print as text.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};
use tidepool_core::record::RunKind;

use crate::evaluation::RunScores;

/// The paper's Table 1 in its own unit, sqrt(SSE)/N: (reconstruction, method, value).
pub const PAPER_TABLE1: [(&str, &str, f64); 8] = [
    ("gp", "human", 0.048),
    ("gp", "entropy", 0.029),
    ("gp", "entropy_mean", 0.037),
    ("gp", "random", 0.056),
    ("v4_deg", "human", 0.064),
    ("v4_deg", "entropy", 0.042),
    ("v4_deg", "entropy_mean", 0.048),
    ("v4_deg", "random", 0.083),
];

/// The paper's Table 1 value for a reconstruction and method, if it has one.
pub fn paper_value(reconstruction: &str, method: &str) -> Option<f64> {
    PAPER_TABLE1
        .iter()
        .find(|(r, m, _)| *r == reconstruction && *m == method)
        .map(|t| t.2)
}

/// The group a run is averaged in: the planner's name, `human`, or `agent:<name>`.
pub fn method_of(s: &RunScores) -> String {
    match s.kind {
        RunKind::Robot => s.who.clone(),
        RunKind::Human => "human".into(),
        RunKind::Agent => format!("agent:{}", s.who),
    }
}

/// One cell group of Table 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table1Row {
    /// `gp`, `v4_deg` or `v4_m`.
    pub reconstruction: String,
    /// Planner name, `human` or `agent:<name>`.
    pub method: String,
    /// `all`, `GP` or `GMM`.
    pub family: String,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse: f64,
    /// Mean in the paper's unit.
    pub paper_unit: f64,
    /// The paper's own value (family `all` only).
    pub paper: Option<f64>,
}

/// A method's sort key: its place in the paper's table order, then its name.
pub(crate) type MethodKey = (usize, String);

pub(crate) fn method_rank(m: &str) -> MethodKey {
    let order = ["human", "entropy", "entropy_mean", "random", "lawnmower"];
    (
        order.iter().position(|o| *o == m).unwrap_or(order.len()),
        m.to_string(),
    )
}

/// Table 1 from scored runs: means per reconstruction, method and family.
pub fn table1(scores: &[RunScores]) -> Vec<Table1Row> {
    // (reconstruction, method rank, family) -> (sum rmse, sum paper unit, n)
    let mut acc: BTreeMap<(String, MethodKey, usize), (f64, f64, usize)> = BTreeMap::new();
    for s in scores {
        let fam = match s.family.to_string().as_str() {
            "GP" => 1,
            _ => 2,
        };
        for sc in &s.scores {
            for f in [0, fam] {
                let e = acc
                    .entry((sc.key(), method_rank(&method_of(s)), f))
                    .or_default();
                e.0 += sc.rmse;
                e.1 += sc.paper_unit;
                e.2 += 1;
            }
        }
    }
    acc.into_iter()
        .map(|((rec, (_, method), fam), (r, p, n))| Table1Row {
            paper: if fam == 0 {
                paper_value(&rec, &method)
            } else {
                None
            },
            family: ["all", "GP", "GMM"][fam].to_string(),
            reconstruction: rec,
            method,
            n,
            rmse: r / n as f64,
            paper_unit: p / n as f64,
        })
        .collect()
}

/// Table 1 as aligned text: true RMSE with the paper's unit in brackets, per family,
/// and the paper's value beside it.
pub fn table1_text(rows: &[Table1Row]) -> String {
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in rows {
        let k = (r.reconstruction.clone(), r.method.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let cell = |rec: &str, m: &str, fam: &str| {
        rows.iter()
            .find(|r| r.reconstruction == rec && r.method == m && r.family == fam)
            .map(|r| format!("{:.3} ({:.4}) n={}", r.rmse, r.paper_unit, r.n))
            .unwrap_or_else(|| "-".into())
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Table 1: mean RMSE over scenarios [true RMSE (paper's unit sqrt(SSE)/N) runs]"
    );
    let _ = writeln!(
        out,
        "{:<8} {:<14} {:<24} {:<24} {:<24} {:>6}",
        "model", "method", "all fields", "GP fields", "GMM fields", "paper"
    );
    for (rec, m) in &keys {
        let paper = paper_value(rec, m)
            .map(|v| format!("{v:.3}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "{:<8} {:<14} {:<24} {:<24} {:<24} {:>6}",
            rec,
            m,
            cell(rec, m, "all"),
            cell(rec, m, "GP"),
            cell(rec, m, "GMM"),
            paper
        );
    }
    out
}

/// Mean GP error per method, family and sample count (the paper's Figs. 5 and 6 in numbers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OverTimeRow {
    /// Planner name, `human` or `agent:<name>`.
    pub method: String,
    /// `GP` or `GMM`.
    pub family: String,
    /// Samples used.
    pub samples: usize,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse_mean: f64,
    /// Smallest RMSE among the runs.
    pub rmse_min: f64,
    /// Largest RMSE among the runs.
    pub rmse_max: f64,
}

/// The over-time summary from scored runs.
pub fn over_time(scores: &[RunScores]) -> Vec<OverTimeRow> {
    let mut acc: BTreeMap<(MethodKey, String, usize), Vec<f64>> = BTreeMap::new();
    for s in scores {
        for tp in &s.over_time {
            acc.entry((method_rank(&method_of(s)), s.family.to_string(), tp.samples))
                .or_default()
                .push(tp.rmse);
        }
    }
    acc.into_iter()
        .map(|(((_, method), family, samples), v)| OverTimeRow {
            method,
            family,
            samples,
            n: v.len(),
            rmse_mean: v.iter().sum::<f64>() / v.len() as f64,
            rmse_min: v.iter().copied().fold(f64::INFINITY, f64::min),
            rmse_max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
        .collect()
}

/// Mean error of one method on one family in one seed's study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// The study's master seed.
    pub seed: u64,
    /// `gp`, `v4_deg` or `v4_m`.
    pub reconstruction: String,
    /// Planner name, `human` or `agent:<name>`.
    pub method: String,
    /// `GP` or `GMM`.
    pub family: String,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse: f64,
}

/// Per-seed means of every reconstruction, method and family.
pub fn per_seed(scores: &[RunScores]) -> Vec<SeedRow> {
    let mut acc: BTreeMap<(u64, String, MethodKey, String), (f64, usize)> = BTreeMap::new();
    for s in scores {
        for sc in &s.scores {
            let e = acc
                .entry((
                    s.seed,
                    sc.key(),
                    method_rank(&method_of(s)),
                    s.family.to_string(),
                ))
                .or_default();
            e.0 += sc.rmse;
            e.1 += 1;
        }
    }
    acc.into_iter()
        .map(
            |((seed, reconstruction, (_, method), family), (r, n))| SeedRow {
                seed,
                reconstruction,
                method,
                family,
                n,
                rmse: r / n as f64,
            },
        )
        .collect()
}

/// For each reconstruction and family: in how many seeds each method's mean RMSE is
/// below random's, and the mean and standard deviation over seeds of those means.
pub fn per_seed_text(rows: &[SeedRow]) -> String {
    let mut out = String::new();
    let seeds: Vec<u64> = {
        let mut v: Vec<u64> = rows.iter().map(|r| r.seed).collect();
        v.sort();
        v.dedup();
        v
    };
    let _ = writeln!(
        out,
        "Over {} seeds: mean (sd) over seeds of each study's mean RMSE; 'below random' counts seeds",
        seeds.len()
    );
    let mut groups: Vec<(String, String, String)> = Vec::new();
    for r in rows {
        let k = (r.reconstruction.clone(), r.family.clone(), r.method.clone());
        if !groups.contains(&k) {
            groups.push(k);
        }
    }
    for (rec, fam, m) in &groups {
        let vals: Vec<(u64, f64)> = rows
            .iter()
            .filter(|r| &r.reconstruction == rec && &r.family == fam && &r.method == m)
            .map(|r| (r.seed, r.rmse))
            .collect();
        let n = vals.len() as f64;
        let mean = vals.iter().map(|v| v.1).sum::<f64>() / n;
        let sd =
            (vals.iter().map(|v| (v.1 - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let below = vals
            .iter()
            .filter(|(seed, v)| {
                rows.iter().any(|r| {
                    r.seed == *seed
                        && &r.reconstruction == rec
                        && &r.family == fam
                        && r.method == "random"
                        && *v < r.rmse
                })
            })
            .count();
        let _ = writeln!(
            out,
            "{rec:<8} {fam:<4} {m:<14} {mean:.3} ({sd:.3})  below random in {below}/{} seeds",
            vals.len()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::{Score, TimePoint};
    use tidepool_core::CoordFrame;
    use tidepool_core::scenario::Family;

    fn run(
        scenario: usize,
        family: Family,
        who: &str,
        kind: RunKind,
        gp: f64,
        v4: f64,
    ) -> RunScores {
        let sc = |method: &str, coords, r: f64| Score {
            method: method.into(),
            coords,
            rmse: r,
            paper_unit: r / 861f64.sqrt(),
            fit: None,
        };
        RunScores {
            scenario,
            seed: 1,
            family,
            who: who.into(),
            kind,
            samples: 190,
            scores: vec![sc("v4", CoordFrame::Deg, v4), sc("gp", CoordFrame::M, gp)],
            over_time: vec![TimePoint {
                samples: 20,
                rmse: gp * 2.0,
                paper_unit: 0.0,
            }],
        }
    }

    #[test]
    fn means_per_family_and_paper_values() {
        let scores = vec![
            run(1, Family::Gp, "entropy", RunKind::Robot, 1.0, 2.0),
            run(7, Family::Mixture, "entropy", RunKind::Robot, 3.0, 6.0),
            run(1, Family::Gp, "p01", RunKind::Human, 2.0, 2.0),
            run(1, Family::Gp, "p02", RunKind::Human, 4.0, 2.0),
        ];
        let t = table1(&scores);
        let get = |rec: &str, m: &str, f: &str| {
            t.iter()
                .find(|r| r.reconstruction == rec && r.method == m && r.family == f)
                .unwrap()
        };
        assert_eq!(get("gp", "entropy", "all").rmse, 2.0);
        assert_eq!(get("gp", "entropy", "all").n, 2);
        assert_eq!(get("gp", "entropy", "GP").rmse, 1.0);
        assert_eq!(get("v4_deg", "entropy", "GMM").rmse, 6.0);
        assert_eq!(get("gp", "human", "all").rmse, 3.0);
        assert_eq!(get("gp", "human", "all").paper, Some(0.048));
        assert!((get("gp", "entropy", "all").paper_unit - 2.0 / 861f64.sqrt()).abs() < 1e-15);
        // Humans come first in table order, as in the paper.
        assert_eq!(t[0].method, "human");
        let text = table1_text(&t);
        assert!(text.contains("GMM fields"));
        let ot = over_time(&scores);
        let e = ot
            .iter()
            .find(|r| r.method == "entropy" && r.family == "GMM")
            .unwrap();
        assert_eq!((e.rmse_mean, e.n), (6.0, 1));
    }
}
