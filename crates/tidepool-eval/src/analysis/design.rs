//! The study design's comparisons: the participants' runs split by condition (unassisted or
//! assisted by a planner), assisted against unassisted within each participant, and
//! participants grouped by a single-choice survey question (a study file's `group_by`) with
//! a rank test between the groups.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::tables::hash;
use super::{MeanRow, Scored, StatsConfig, reconstructions, rmse_of};
use crate::evaluation::Reconstruction;
use crate::stats::{bootstrap_mean_ci, kruskal_wallis, mann_whitney_u, mean, wilcoxon_signed_rank};

use tidepool_core::planner::Robot;
use tidepool_core::record::UNASSISTED;

/// The condition of participant `who`'s run on `scenario`, from their participant record.
pub fn condition_of<'a>(s: &'a Scored, who: &str, scenario: usize) -> &'a str {
    s.participants
        .iter()
        .find(|p| p.code == who)
        .and_then(|p| p.conditions.get(&scenario))
        .map_or(UNASSISTED, String::as_str)
}

/// One condition's participant runs under one reconstruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The condition's name.
    pub condition: String,
    /// Participants with a run in it.
    pub participants: usize,
    /// Runs.
    pub runs: usize,
    /// Mean true RMSE of the runs.
    pub mean_rmse: f64,
    /// Bootstrap interval of that mean.
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
    /// Steps shown a suggestion.
    pub suggested: usize,
    /// Suggestions taken.
    pub taken: usize,
    /// taken / suggested (NaN without suggestions).
    pub acceptance: f64,
}

/// The participants' runs by condition, in name order, from the study split by condition
/// (`by`, see [`by_condition`]) and its Table 1 (`t1`): each condition's mean and interval
/// are Table 1's on all fields, so the two never differ.
pub fn conditions(by: &Scored, t1: &[MeanRow]) -> Vec<ConditionRow> {
    let mut rows = Vec::new();
    for rec in reconstructions(by) {
        for (part, name) in by.parts() {
            let runs: Vec<usize> = by.runs_of(part).collect();
            let label = part.label();
            let t = t1.iter().find(|r| {
                r.reconstruction == rec && r.method == label && r.family == super::Subset::All
            });
            let m = t.map_or(f64::NAN, |t| t.rmse);
            let mut who: Vec<&str> = runs.iter().map(|&i| by.runs[i].who.as_str()).collect();
            who.sort_unstable();
            who.dedup();
            let suggested: usize = runs.iter().map(|&i| by.runs[i].suggested()).sum();
            let taken: usize = runs.iter().map(|&i| by.runs[i].taken()).sum();
            rows.push(ConditionRow {
                reconstruction: rec,
                condition: name.to_string(),
                participants: who.len(),
                runs: t.map_or(0, |t| t.n),
                mean_rmse: m,
                ci_lo: t.and_then(|t| t.ci_lo).unwrap_or(m),
                ci_hi: t.and_then(|t| t.ci_hi).unwrap_or(m),
                suggested,
                taken,
                acceptance: if suggested == 0 {
                    f64::NAN
                } else {
                    taken as f64 / suggested as f64
                },
            });
        }
    }
    rows
}

/// A condition against another within participants: each participant's mean RMSE in
/// `condition` minus their mean in `baseline`, over the participants who met both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionPair {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The condition compared.
    pub condition: String,
    /// The condition it is compared with (`unassisted` when the study has it).
    pub baseline: String,
    /// Participants who met both.
    pub participants: usize,
    /// Mean of the per-participant differences (negative: `condition` reconstructs better).
    pub mean_difference: f64,
    /// Bootstrap interval of that mean.
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
    /// Wilcoxon signed-rank two-sided p-value (NaN when no test could be made).
    pub p_value: f64,
    /// Why no test could be made, if so.
    pub note: Option<String>,
}

/// Every other condition against the baseline (`unassisted`, else the first by name),
/// paired within participants.
pub fn condition_pairs(s: &Scored, cfg: &StatsConfig) -> Vec<ConditionPair> {
    let mut rows = Vec::new();
    for rec in reconstructions(s) {
        // participant -> condition -> their RMSEs there
        let mut per: BTreeMap<&str, BTreeMap<&str, Vec<f64>>> = BTreeMap::new();
        for i in s.population_runs() {
            let r = &s.runs[i];
            if let Some(v) = rmse_of(r, rec) {
                per.entry(r.who.as_str())
                    .or_default()
                    .entry(condition_of(s, &r.who, r.scenario))
                    .or_default()
                    .push(v);
            }
        }
        let mut names: Vec<&str> = per.values().flat_map(|m| m.keys().copied()).collect();
        names.sort_unstable();
        names.dedup();
        let Some(&baseline) = names.iter().find(|n| **n == UNASSISTED).or(names.first()) else {
            continue;
        };
        for &name in names.iter().filter(|n| **n != baseline) {
            let (mut xs, mut ys) = (Vec::new(), Vec::new());
            for m in per.values() {
                if let (Some(a), Some(b)) = (m.get(name), m.get(baseline)) {
                    xs.push(mean(a).unwrap_or(f64::NAN));
                    ys.push(mean(b).unwrap_or(f64::NAN));
                }
            }
            let d: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| x - y).collect();
            let md = mean(&d).unwrap_or(f64::NAN);
            let seed = cfg.seed ^ hash(&["condition-pair", rec.key(), name, baseline]);
            let ci = bootstrap_mean_ci(&d, cfg.resamples, cfg.level, seed);
            let test = wilcoxon_signed_rank(&xs, &ys);
            rows.push(ConditionPair {
                reconstruction: rec,
                condition: name.to_string(),
                baseline: baseline.to_string(),
                participants: d.len(),
                mean_difference: md,
                ci_lo: ci.as_ref().map_or(md, |c| c.lo),
                ci_hi: ci.as_ref().map_or(md, |c| c.hi),
                p_value: test.as_ref().map_or(f64::NAN, |t| t.p_value),
                note: test.err().map(|e| e.to_string()),
            });
        }
    }
    rows
}

/// One group of participants (an answer to the grouping question) under one reconstruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The grouping question's id.
    pub question: String,
    /// The answer that makes the group (`(no answer)` for those who gave none).
    pub group: String,
    /// Participants in it.
    pub participants: usize,
    /// Mean of the participants' mean RMSE.
    pub mean_rmse: f64,
    /// Bootstrap interval of that mean.
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
}

/// The rank test between the groups of one reconstruction: Mann-Whitney U for two groups,
/// Kruskal-Wallis H for more, on the participants' mean RMSE.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupTest {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The grouping question's id.
    pub question: String,
    /// Groups compared (those with an answer).
    pub groups: usize,
    /// `mann_whitney` or `kruskal_wallis`.
    pub test: String,
    /// U (of the first group by name) or H.
    pub statistic: f64,
    /// Two-sided p-value (NaN when no test could be made).
    pub p_value: f64,
    /// Why no test could be made, if so.
    pub note: Option<String>,
}

/// Participants grouped by their answer to the single-choice question `question`, with each
/// group's mean and the rank test between the answered groups.
pub fn groups(s: &Scored, question: &str, cfg: &StatsConfig) -> (Vec<GroupRow>, Vec<GroupTest>) {
    let (mut rows, mut tests) = (Vec::new(), Vec::new());
    let answer = |who: &str| answer_of(s, who, question);
    for rec in reconstructions(s) {
        let mut per: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        for i in s.population_runs() {
            if let Some(v) = rmse_of(&s.runs[i], rec) {
                per.entry(s.runs[i].who.as_str()).or_default().push(v);
            }
        }
        let mut by: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for (who, v) in &per {
            by.entry(answer(who))
                .or_default()
                .push(mean(v).unwrap_or(f64::NAN));
        }
        for (g, v) in &by {
            let m = mean(v).unwrap_or(f64::NAN);
            let seed = cfg.seed ^ hash(&["group", rec.key(), question, g]);
            let ci = bootstrap_mean_ci(v, cfg.resamples, cfg.level, seed);
            rows.push(GroupRow {
                reconstruction: rec,
                question: question.to_string(),
                group: g.clone(),
                participants: v.len(),
                mean_rmse: m,
                ci_lo: ci.as_ref().map_or(m, |c| c.lo),
                ci_hi: ci.as_ref().map_or(m, |c| c.hi),
            });
        }
        let answered: Vec<&[f64]> = by
            .iter()
            .filter(|(g, _)| g.as_str() != NO_ANSWER)
            .map(|(_, v)| v.as_slice())
            .collect();
        let (test, result) = match answered.as_slice() {
            [a, b] => (
                "mann_whitney",
                mann_whitney_u(a, b)
                    .map(|t| (t.u, t.p_value))
                    .map_err(|e| e.to_string()),
            ),
            _ => (
                "kruskal_wallis",
                kruskal_wallis(&answered)
                    .map(|t| (t.h, t.p_value))
                    .map_err(|e| e.to_string()),
            ),
        };
        tests.push(GroupTest {
            reconstruction: rec,
            question: question.to_string(),
            groups: answered.len(),
            test: test.to_string(),
            statistic: result.as_ref().map_or(f64::NAN, |r| r.0),
            p_value: result.as_ref().map_or(f64::NAN, |r| r.1),
            note: result.err(),
        });
    }
    (rows, tests)
}

/// The answer of participant `who` to the single-choice question `question`, or
/// `(no answer)`.
pub fn answer_of(s: &Scored, who: &str, question: &str) -> String {
    s.participants
        .iter()
        .find(|p| p.code == who)
        .and_then(|p| p.survey.as_ref())
        .and_then(|sv| sv.answers.get(question))
        .and_then(|v| v.as_str())
        .map_or_else(|| NO_ANSWER.to_string(), str::to_string)
}

/// The group of participants who did not answer the grouping question.
pub const NO_ANSWER: &str = "(no answer)";

/// The study with its participant runs split by condition ([`Scored::split`]).
pub fn by_condition(s: &Scored) -> Scored {
    s.split(|r| condition_of(s, &r.who, r.scenario).to_string())
}

/// The study with its participant runs split by the answer to `question`.
pub fn by_answer(s: &Scored, question: &str) -> Scored {
    s.split(|r| answer_of(s, &r.who, question))
}

/// Samples per bin of the mission in [`acceptance`].
pub const ACCEPTANCE_SAMPLES_BIN: usize = 20;
/// Metres per bin of the suggestion's distance in [`acceptance`]; the last bin is open.
pub const ACCEPTANCE_DISTANCE_BIN_M: f64 = 50.0;
/// Distance bins below the open last one.
const DISTANCE_BINS: usize = 4;

/// What an acceptance bin goes by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AcceptanceBy {
    /// Samples collected before the suggestion (when in the mission).
    Samples,
    /// Distance from where the participant stood to the suggested cell, metres.
    DistanceM,
}

/// The suggestions of one condition in one bin: how many were shown and taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcceptanceRow {
    /// The condition.
    pub condition: String,
    /// What the bins go by.
    pub by: AcceptanceBy,
    /// The bin's lower end (inclusive).
    pub lo: f64,
    /// Its upper end (exclusive; none for the open last distance bin).
    pub hi: Option<f64>,
    /// Suggestions shown.
    pub suggested: usize,
    /// Suggestions taken.
    pub taken: usize,
    /// taken / suggested.
    pub acceptance: f64,
}

impl AcceptanceRow {
    /// The bin as text: `0-20`, `200+`.
    pub fn bin(&self) -> String {
        match self.hi {
            Some(hi) => format!("{}-{}", self.lo, hi),
            None => format!("{}+", self.lo),
        }
    }
}

/// The acceptance of suggestions per condition, over the mission (bins of
/// [`ACCEPTANCE_SAMPLES_BIN`] samples collected) and against the suggestion's distance
/// (bins of [`ACCEPTANCE_DISTANCE_BIN_M`]); bins without suggestions are left out.
pub fn acceptance(s: &Scored) -> Vec<AcceptanceRow> {
    // (condition, by, bin) -> (shown, taken)
    let mut acc: BTreeMap<(&str, AcceptanceBy, usize), (usize, usize)> = BTreeMap::new();
    for i in s.population_runs() {
        let r = &s.runs[i];
        let cond = condition_of(s, &r.who, r.scenario);
        for st in &r.suggestions {
            let far = (st.distance_m / ACCEPTANCE_DISTANCE_BIN_M).floor() as usize;
            for key in [
                (
                    AcceptanceBy::Samples,
                    st.samples_before / ACCEPTANCE_SAMPLES_BIN,
                ),
                (AcceptanceBy::DistanceM, far.min(DISTANCE_BINS)),
            ] {
                let e = acc.entry((cond, key.0, key.1)).or_default();
                e.0 += 1;
                e.1 += usize::from(st.taken);
            }
        }
    }
    acc.into_iter()
        .map(|((condition, by, bin), (suggested, taken))| {
            let (lo, hi) = match by {
                AcceptanceBy::Samples => {
                    let w = ACCEPTANCE_SAMPLES_BIN as f64;
                    (bin as f64 * w, Some((bin + 1) as f64 * w))
                }
                AcceptanceBy::DistanceM => {
                    let w = ACCEPTANCE_DISTANCE_BIN_M;
                    (
                        bin as f64 * w,
                        (bin < DISTANCE_BINS).then(|| (bin + 1) as f64 * w),
                    )
                }
            };
            AcceptanceRow {
                condition: condition.to_string(),
                by,
                lo,
                hi,
                suggested,
                taken,
                acceptance: taken as f64 / suggested as f64,
            }
        })
        .collect()
}

/// A condition's participants against a planner working alone on the same fields: the
/// question the paper motivates, whether people helped by a planner beat the planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerAloneRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// The participants' condition.
    pub condition: String,
    /// The planner alone (a robot run of it on each field).
    pub planner: Robot,
    /// Fields with both.
    pub fields: usize,
    /// The condition's runs on those fields.
    pub runs: usize,
    /// Of those, runs with a lower RMSE than the planner's on the same field.
    pub runs_better: usize,
    /// Mean over fields of (the condition's mean - the planner's RMSE); negative: the
    /// participants are better.
    pub mean_difference: f64,
    /// Bootstrap interval of that mean (over fields).
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
    /// Wilcoxon signed-rank two-sided p-value over fields (NaN when no test was made).
    pub p_value: f64,
    /// Why no comparison or test could be made, if so.
    pub note: Option<String>,
}

/// Every condition against each planner that assists in the study (`assists`: condition
/// -> planner), over all fields, on the study split by condition (`s`, see
/// [`by_condition`]): the per-field paired test of [`super::paired_tests`], and the runs
/// that beat the planner.
pub fn planner_alone(
    s: &Scored,
    assists: &BTreeMap<String, Robot>,
    cfg: &StatsConfig,
) -> Vec<PlannerAloneRow> {
    let paired = super::paired_tests(s, cfg);
    let mut planners: Vec<Robot> = assists.values().cloned().collect();
    // By name, as the rows were ordered when planners were named by strings.
    planners.sort_unstable_by(|a, b| a.name().cmp(b.name()));
    planners.dedup();
    let mut rows = Vec::new();
    for rec in reconstructions(s) {
        for planner in &planners {
            let robot = super::Group::from(planner.clone());
            let alone: BTreeMap<usize, f64> = s
                .fields()
                .into_iter()
                .filter_map(|(f, _)| {
                    let v: Vec<f64> = s
                        .runs_of(&robot)
                        .filter(|&i| s.runs[i].scenario == f)
                        .filter_map(|i| rmse_of(&s.runs[i], rec))
                        .collect();
                    Some((f, mean(&v)?))
                })
                .collect();
            for (part, condition) in s.parts() {
                let mine: Vec<(usize, f64)> = s
                    .runs_of(part)
                    .filter_map(|i| {
                        let r = &s.runs[i];
                        Some((r.scenario, rmse_of(r, rec)?))
                    })
                    .filter(|(f, _)| alone.contains_key(f))
                    .collect();
                let runs_better = mine.iter().filter(|(f, v)| *v < alone[f]).count();
                let budget = |i: usize| s.runs[i].samples;
                let theirs: Vec<usize> = s.runs_of(part).map(budget).collect();
                let its: Vec<usize> = s.runs_of(&robot).map(budget).collect();
                let unequal = match (theirs.iter().max(), its.iter().max()) {
                    (Some(a), Some(b)) if a != b => Some(format!(
                        "unequal budgets: the planner's runs collected up to {b} samples, the \
                         participants' up to {a}"
                    )),
                    _ => None,
                };
                let test = paired.iter().find(|p| {
                    p.reconstruction == rec
                        && p.robot == planner.name()
                        && p.population == part.label()
                        && p.family == super::Subset::All
                });
                let mut row = PlannerAloneRow {
                    reconstruction: rec,
                    condition: condition.to_string(),
                    planner: planner.clone(),
                    fields: test.map_or(0, |t| t.fields),
                    runs: mine.len(),
                    runs_better,
                    mean_difference: f64::NAN,
                    ci_lo: f64::NAN,
                    ci_hi: f64::NAN,
                    p_value: f64::NAN,
                    note: None,
                };
                match test {
                    Some(t) => {
                        (row.mean_difference, row.ci_lo, row.ci_hi) =
                            (t.mean_difference, t.ci_lo, t.ci_hi);
                        row.p_value = t.p_value;
                        let notes: Vec<String> =
                            unequal.into_iter().chain(t.note.clone()).collect();
                        row.note = (!notes.is_empty()).then(|| notes.join("; "));
                    }
                    None if alone.is_empty() => {
                        row.note = Some(format!(
                            "no robot run of {planner} on the study's fields: add one (tidepool \
                             reproduce --planners {planner}) to the report's --runs"
                        ));
                    }
                    None => {
                        row.note = Some(format!(
                            "no run of this condition on a field with a robot run of {planner}"
                        ));
                    }
                }
                rows.push(row);
            }
        }
    }
    rows
}
