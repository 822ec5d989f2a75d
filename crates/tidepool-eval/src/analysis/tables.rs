//! Table 1 with intervals, the per-field table and the paired tests.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{
    Group, Scored, StatsConfig, Subset, paper_unit_of, paper_value, reconstructions, rmse_of,
};
use crate::evaluation::Reconstruction;
use crate::stats::{bootstrap_mean_ci, box_stats, mean, percentile_among, wilcoxon_signed_rank};

/// One row of Table 1: a group's mean error over runs, with a bootstrap interval if asked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Group label.
    pub method: String,
    /// `all`, `GP` or `GMM`.
    pub family: Subset,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse: f64,
    /// Lower end of its bootstrap interval (none when intervals were not asked for).
    pub ci_lo: Option<f64>,
    /// Upper end.
    pub ci_hi: Option<f64>,
    /// Mean in the paper's unit, sqrt(SSE)/N.
    pub paper_unit: f64,
    /// The paper's own value in its unit (family `all`), when it has one.
    pub paper: Option<f64>,
    /// The mean as a multiple of the lattice floor's mean on the same subset and
    /// reconstruction, when the lattice reference was run.
    pub times_floor: Option<f64>,
}

/// The RMSE under `rec` of each run of group `g` on the fields of `subset`, keyed by the
/// run's (seed, scenario): what Table 1 averages and what [`versus`] pairs.
fn scored_runs(
    s: &Scored,
    g: &Group,
    rec: Reconstruction,
    subset: Subset,
) -> Vec<((u64, usize), f64)> {
    s.runs_of(g)
        .filter(|&i| subset.contains(s.runs[i].family))
        .filter_map(|i| rmse_of(&s.runs[i], rec).map(|v| ((s.runs[i].seed, s.runs[i].scenario), v)))
        .collect()
}

/// Table 1 for every reconstruction, group and subset, with bootstrap intervals over runs
/// when `intervals` is given.
pub fn table1(s: &Scored, intervals: Option<&StatsConfig>) -> Vec<MeanRow> {
    let mut rows = Vec::new();
    for key in reconstructions(s) {
        for g in &s.order {
            for subset in Subset::ALL {
                let v: Vec<f64> = scored_runs(s, g, key, subset)
                    .into_iter()
                    .map(|x| x.1)
                    .collect();
                let pu: Vec<f64> = s
                    .runs_of(g)
                    .filter(|&i| subset.contains(s.runs[i].family))
                    .filter_map(|i| paper_unit_of(&s.runs[i], key))
                    .collect();
                let (Some(m), Some(pm)) = (mean(&v), mean(&pu)) else {
                    continue;
                };
                let ci = intervals.map(|cfg| {
                    let seed = cfg.seed ^ hash(&[key.key(), &g.label(), subset.name()]);
                    bootstrap_mean_ci(&v, cfg.resamples, cfg.level, seed)
                        .map_or((m, m), |c| (c.lo, c.hi))
                });
                rows.push(MeanRow {
                    reconstruction: key,
                    method: g.label(),
                    family: subset,
                    n: v.len(),
                    rmse: m,
                    ci_lo: ci.map(|c| c.0),
                    ci_hi: ci.map(|c| c.1),
                    paper_unit: pm,
                    paper: (subset == Subset::All)
                        .then(|| paper_value(key, g))
                        .flatten(),
                    times_floor: None,
                });
            }
        }
    }
    let floor = Group::from(tidepool_core::planner::Robot::Lattice).label();
    let floors: Vec<(Reconstruction, Subset, f64)> = rows
        .iter()
        .filter(|r| r.method == floor)
        .map(|r| (r.reconstruction, r.family, r.rmse))
        .collect();
    for r in &mut rows {
        r.times_floor = floors
            .iter()
            .find(|f| f.0 == r.reconstruction && f.1 == r.family && f.2 > 0.0)
            .map(|f| r.rmse / f.2);
    }
    rows
}

/// Table 1 as aligned text: per family the true RMSE (with its interval when computed) and
/// the paper's unit with the run count, and the paper's value beside.
pub fn table1_text(rows: &[MeanRow]) -> String {
    let mut keys: Vec<(Reconstruction, &str)> = Vec::new();
    for r in rows {
        if !keys.contains(&(r.reconstruction, r.method.as_str())) {
            keys.push((r.reconstruction, &r.method));
        }
    }
    let with_ci = rows.iter().any(|r| r.ci_lo.is_some());
    let with_floor = rows.iter().any(|r| r.times_floor.is_some());
    let width = if with_ci { 38 } else { 24 } + if with_floor { 7 } else { 0 };
    let cell = |rec: Reconstruction, m: &str, fam: Subset| {
        let Some(r) = rows
            .iter()
            .find(|r| r.reconstruction == rec && r.method == m && r.family == fam)
        else {
            return "-".to_string();
        };
        let mut c = match (r.ci_lo, r.ci_hi) {
            (Some(lo), Some(hi)) => format!(
                "{:.3} [{lo:.3},{hi:.3}] ({:.4}) n={}",
                r.rmse, r.paper_unit, r.n
            ),
            _ => format!("{:.3} ({:.4}) n={}", r.rmse, r.paper_unit, r.n),
        };
        // The floor's multiple, when the lattice reference was run.
        if let Some(x) = r.times_floor {
            c += &format!(" {x:.2}x");
        }
        c
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Table 1: mean RMSE over runs [true RMSE{} (paper's unit sqrt(SSE)/N) runs{}]",
        if with_ci { " [95% bootstrap CI]" } else { "" },
        if with_floor {
            " times the lattice floor"
        } else {
            ""
        }
    );
    // The paper's two families side by side whenever either is there (as the paper); fields
    // of one's own in a column of their own when there are any.
    let has = |f: Subset| rows.iter().any(|r| r.family == f);
    let mut columns = vec![(Subset::All, "all fields")];
    if has(Subset::Gp) || has(Subset::Gmm) {
        columns.extend([(Subset::Gp, "GP fields"), (Subset::Gmm, "GMM fields")]);
    }
    if has(Subset::Field) {
        columns.push((Subset::Field, "own fields"));
    }
    let mut head = format!("{:<8} {:<16}", "model", "method");
    for (_, title) in &columns {
        let _ = write!(head, " {title:<width$}");
    }
    let _ = writeln!(out, "{head} {:>6}", "paper");
    for (rec, m) in &keys {
        let paper = rows
            .iter()
            .find(|r| r.reconstruction == *rec && r.method == *m && r.family == Subset::All)
            .and_then(|r| r.paper)
            .map(|v| format!("{v:.3}"))
            .unwrap_or_else(|| "-".into());
        let mut line = format!("{:<8} {:<16}", rec.key(), m);
        for (subset, _) in &columns {
            let _ = write!(line, " {:<width$}", cell(*rec, m, *subset));
        }
        let _ = writeln!(out, "{line} {paper:>6}");
    }
    out
}

/// A stable 64-bit mix of strings, so each interval has its own repeatable stream.
pub(super) fn hash(parts: &[&str]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.bytes().chain([0xff]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// One field under one reconstruction: the participants' spread and every robot's place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Field id.
    pub field: usize,
    /// `GP` or `GMM`.
    pub family: Subset,
    /// `humans` or `agents (scripted)`, or a part's label in a split study (`human [x]`).
    pub population: String,
    /// Participant runs on the field.
    pub n: usize,
    /// Their mean RMSE.
    pub mean: Option<f64>,
    /// Lower end of its bootstrap interval (over the participants).
    pub mean_ci_lo: Option<f64>,
    /// Upper end.
    pub mean_ci_hi: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// First quartile.
    pub q1: Option<f64>,
    /// Third quartile.
    pub q3: Option<f64>,
    /// The best participant's code.
    pub best: Option<String>,
    /// The best participant's RMSE.
    pub best_rmse: Option<f64>,
    /// Robot planner.
    pub robot: String,
    /// The robot's RMSE (mean if it has several runs on the field).
    pub robot_rmse: f64,
    /// Percent of the participants the robot beats (lower RMSE; ties count half).
    pub robot_percentile: Option<f64>,
}

/// A bootstrap stream's name: `base`, plus the population's label in a split study (the
/// unsplit streams stay as they were).
fn part_tag<'a>(base: &[&'a str], s: &Scored, pop: &'a str) -> Vec<&'a str> {
    let mut tag = base.to_vec();
    if s.parts().next().is_some() {
        tag.push(pop);
    }
    tag
}

/// Per-field rows: one per reconstruction, population ([`Scored::populations`]), field and
/// robot.
pub fn per_field(s: &Scored, cfg: &StatsConfig) -> Vec<FieldRow> {
    let mut rows = Vec::new();
    let populations = s.populations();
    for key in reconstructions(s) {
        for (pop, idx) in &populations {
            for (field, family) in s.fields() {
                let people: Vec<(f64, &str)> = idx
                    .iter()
                    .copied()
                    .filter(|&i| s.runs[i].scenario == field)
                    .filter_map(|i| rmse_of(&s.runs[i], key).map(|v| (v, s.runs[i].who.as_str())))
                    .collect();
                let values: Vec<f64> = people.iter().map(|p| p.0).collect();
                let bx = box_stats(&values);
                let best = people.iter().min_by(|a, b| a.0.total_cmp(&b.0));
                let f = field.to_string();
                let seed = cfg.seed ^ hash(&part_tag(&["field", key.key(), &f], s, pop));
                let ci = bootstrap_mean_ci(&values, cfg.resamples, cfg.level, seed);
                for g in s.robots() {
                    let mine: Vec<f64> = s
                        .runs_of(g)
                        .filter(|&i| s.runs[i].scenario == field)
                        .filter_map(|i| rmse_of(&s.runs[i], key))
                        .collect();
                    let Some(robot_rmse) = mean(&mine) else {
                        continue;
                    };
                    rows.push(FieldRow {
                        reconstruction: key,
                        field,
                        family: Subset::of(family),
                        population: pop.clone(),
                        n: values.len(),
                        mean: mean(&values),
                        mean_ci_lo: ci.as_ref().map(|c| c.lo),
                        mean_ci_hi: ci.as_ref().map(|c| c.hi),
                        median: bx.as_ref().map(|b| b.median),
                        q1: bx.as_ref().map(|b| b.q1),
                        q3: bx.as_ref().map(|b| b.q3),
                        best: best.map(|b| b.1.to_string()),
                        best_rmse: best.map(|b| b.0),
                        robot: g.label(),
                        robot_rmse,
                        robot_percentile: percentile_among(robot_rmse, &values),
                    });
                }
            }
        }
    }
    rows
}

/// A paired test of the participants' per-field mean against one robot, over fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Robot planner.
    pub robot: String,
    /// `all`, `GP` or `GMM`.
    pub family: Subset,
    /// `humans` or `agents (scripted)`, or a part's label in a split study (`human [x]`).
    pub population: String,
    /// Fields paired (with participant runs and a robot run).
    pub fields: usize,
    /// Mean over fields of (participants' mean - robot); positive: the robot is better.
    pub mean_difference: f64,
    /// Bootstrap interval of that mean difference (over fields).
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
    /// Non-zero differences used by the test.
    pub n: usize,
    /// Rank sum of positive differences (participants worse).
    pub w_plus: f64,
    /// Rank sum of negative differences.
    pub w_minus: f64,
    /// min(W+, W-), the two-sided statistic.
    pub statistic: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// `exact` or `normal`.
    pub method: String,
    /// Why no test could be made, if so.
    pub note: Option<String>,
}

/// Wilcoxon signed-rank tests: each population's per-field mean vs each robot's RMSE.
pub fn paired_tests(s: &Scored, cfg: &StatsConfig) -> Vec<PairedRow> {
    let mut rows = Vec::new();
    let populations = s.populations();
    for key in reconstructions(s) {
        for (pop, idx) in &populations {
            for g in s.robots() {
                for subset in Subset::ALL {
                    let mut xs = Vec::new();
                    let mut ys = Vec::new();
                    for (field, family) in s.fields() {
                        if !subset.contains(family) {
                            continue;
                        }
                        let on = |i: &usize| s.runs[*i].scenario == field;
                        let people: Vec<f64> = idx
                            .iter()
                            .filter(|i| on(i))
                            .filter_map(|&i| rmse_of(&s.runs[i], key))
                            .collect();
                        let robot: Vec<f64> = s
                            .runs_of(g)
                            .filter(on)
                            .filter_map(|i| rmse_of(&s.runs[i], key))
                            .collect();
                        if let (Some(p), Some(r)) = (mean(&people), mean(&robot)) {
                            xs.push(p);
                            ys.push(r);
                        }
                    }
                    if xs.is_empty() {
                        continue;
                    }
                    let d: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| x - y).collect();
                    let md = mean(&d).unwrap_or(f64::NAN);
                    let label = g.label();
                    let tag = part_tag(&["paired", key.key(), &label, subset.name()], s, pop);
                    let seed = cfg.seed ^ hash(&tag);
                    let ci = bootstrap_mean_ci(&d, cfg.resamples, cfg.level, seed);
                    let mut row = PairedRow {
                        reconstruction: key,
                        robot: g.label(),
                        family: subset,
                        population: pop.clone(),
                        fields: xs.len(),
                        mean_difference: md,
                        ci_lo: ci.as_ref().map_or(md, |c| c.lo),
                        ci_hi: ci.as_ref().map_or(md, |c| c.hi),
                        n: 0,
                        w_plus: f64::NAN,
                        w_minus: f64::NAN,
                        statistic: f64::NAN,
                        p_value: f64::NAN,
                        method: String::new(),
                        note: None,
                    };
                    match wilcoxon_signed_rank(&xs, &ys) {
                        Ok(w) => {
                            row.n = w.n;
                            row.w_plus = w.w_plus;
                            row.w_minus = w.w_minus;
                            row.statistic = w.statistic;
                            row.p_value = w.p_value;
                            row.method = format!("{:?}", w.method).to_lowercase();
                        }
                        Err(e) => row.note = Some(e.to_string()),
                    }
                    rows.push(row);
                }
            }
        }
    }
    rows
}

/// One robot against a reference robot on the same scenarios (paired by seed and scenario),
/// and against the lattice floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VersusRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The robot compared.
    pub method: String,
    /// The robot it is compared with.
    pub reference: String,
    /// `all`, `GP` or `GMM`.
    pub family: Subset,
    /// Scenarios with a run of both.
    pub pairs: usize,
    /// Mean over scenarios of (method - reference); negative: the method is better.
    pub mean_difference: f64,
    /// Lower end of its bootstrap interval over scenarios (none without intervals).
    pub ci_lo: Option<f64>,
    /// Upper end.
    pub ci_hi: Option<f64>,
    /// The mean difference relative to the reference's mean over the same scenarios.
    pub relative: f64,
    /// The method's mean over the runs of this subset divided by the floor's mean (none
    /// without a floor group).
    pub times_floor: Option<f64>,
}

/// Every robot against `reference` (skipped when it has no runs), per reconstruction and
/// subset, with the ratio of its mean to `floor`'s.
pub fn versus(
    s: &Scored,
    reference: &Group,
    floor: Option<&Group>,
    intervals: Option<&StatsConfig>,
) -> Vec<VersusRow> {
    let mut rows = Vec::new();
    let values = |runs: &[((u64, usize), f64)]| runs.iter().map(|x| x.1).collect::<Vec<f64>>();
    for rec in reconstructions(s) {
        for g in s.robots() {
            if g == reference {
                continue;
            }
            for subset in Subset::ALL {
                let mine = scored_runs(s, g, rec, subset);
                let theirs: std::collections::HashMap<(u64, usize), f64> =
                    scored_runs(s, reference, rec, subset).into_iter().collect();
                let pairs: Vec<(f64, f64)> = mine
                    .iter()
                    .filter_map(|(k, v)| theirs.get(k).map(|w| (*v, *w)))
                    .collect();
                if pairs.is_empty() {
                    continue;
                }
                let d: Vec<f64> = pairs.iter().map(|(v, w)| v - w).collect();
                let md = mean(&d).unwrap_or(f64::NAN);
                let base = mean(&pairs.iter().map(|p| p.1).collect::<Vec<_>>()).unwrap_or(f64::NAN);
                let ci = intervals.map(|cfg| {
                    let seed = cfg.seed
                        ^ hash(&[
                            "versus",
                            rec.key(),
                            &g.label(),
                            &reference.label(),
                            subset.name(),
                        ]);
                    bootstrap_mean_ci(&d, cfg.resamples, cfg.level, seed)
                        .map_or((md, md), |c| (c.lo, c.hi))
                });
                let floor_mean = floor.and_then(|f| mean(&values(&scored_runs(s, f, rec, subset))));
                let my_mean = mean(&values(&mine));
                rows.push(VersusRow {
                    reconstruction: rec,
                    method: g.label(),
                    reference: reference.label(),
                    family: subset,
                    pairs: pairs.len(),
                    mean_difference: md,
                    ci_lo: ci.map(|c| c.0),
                    ci_hi: ci.map(|c| c.1),
                    relative: md / base,
                    times_floor: match (my_mean, floor_mean) {
                        (Some(m), Some(f)) if f > 0.0 => Some(m / f),
                        _ => None,
                    },
                });
            }
        }
    }
    rows
}

/// The GP rows of [`versus`] as text: relative difference with its interval, and times
/// the floor.
pub fn versus_text(rows: &[VersusRow]) -> String {
    let mut out = String::new();
    let Some(first) = rows.first() else {
        return out;
    };
    let _ = writeln!(
        out,
        "Paired by scenario against {} (GP model): mean difference in RMSE [95% CI], relative, times the lattice floor",
        first.reference
    );
    for r in rows
        .iter()
        .filter(|r| r.reconstruction == Reconstruction::Gp)
    {
        let ci = match (r.ci_lo, r.ci_hi) {
            (Some(lo), Some(hi)) => format!("[{lo:+.3},{hi:+.3}]"),
            _ => String::new(),
        };
        let floor = r
            .times_floor
            .map(|x| format!("{x:.2}x floor"))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{:<16} {:<4} n={:<4} {:+.3} {ci:<17} {:+6.1}%  {floor}",
            r.method,
            r.family.name(),
            r.pairs,
            r.mean_difference,
            100.0 * r.relative
        );
    }
    out
}
