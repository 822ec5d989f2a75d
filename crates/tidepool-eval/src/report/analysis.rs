//! The report's numbers, from scored runs and the participant list: Table 1 with bootstrap
//! intervals, per-field spreads with each robot's percentile among the participants,
//! paired tests, the learning effect, the survey's strategies and the over-time boxes.
//! Every row states its n and serialises flat, for CSV and JSON alike.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use tidepool_core::record::{ParticipantRecord, RunKind};
use tidepool_core::scenario::Family;

use crate::evaluation::RunScores;
use crate::stats::{
    BoxStats, bootstrap_mean_ci, box_stats, mean, percentile_among, spearman, wilcoxon_signed_rank,
};
use crate::table::paper_value;

/// How intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StatsConfig {
    /// Bootstrap resamples per interval.
    pub resamples: usize,
    /// Interval level (0.95).
    pub level: f64,
    /// Seed of the bootstrap streams.
    pub seed: u64,
}

impl Default for StatsConfig {
    fn default() -> Self {
        StatsConfig {
            resamples: 10_000,
            level: 0.95,
            seed: 1,
        }
    }
}

/// The reconstructions the report shows, in order, with their names.
pub const RECONSTRUCTIONS: [(&str, &str); 3] = [
    ("v4_deg", "V4 (degrees, as the paper)"),
    ("gp", "GP"),
    ("v4_m", "V4 (metres)"),
];

/// Who made a run, as the report groups them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Group {
    /// People (all participants pooled).
    Human,
    /// Scripted agents following one strategy (never counted as people).
    Agent(String),
    /// A robot planner.
    Robot(String),
}

impl Group {
    /// The label in tables: `human`, `agent:<strategy>` (without the `agent_` prefix of the
    /// planner name), or the planner name.
    pub fn label(&self) -> String {
        match self {
            Group::Human => "human".into(),
            Group::Agent(s) => format!("agent:{}", s.strip_prefix("agent_").unwrap_or(s)),
            Group::Robot(p) => p.clone(),
        }
    }

    fn rank(&self) -> (usize, usize, String) {
        let paper = ["entropy", "entropy_mean", "random", "lawnmower"];
        match self {
            Group::Human => (0, 0, String::new()),
            Group::Agent(s) => (1, 0, s.clone()),
            Group::Robot(p) => (
                2,
                paper.iter().position(|q| q == p).unwrap_or(paper.len()),
                p.clone(),
            ),
        }
    }
}

/// The participants' group label for per-field comparisons: `human`, or `agents` when the
/// study has no people yet (a rehearsal), so that agents are never shown as humans.
pub fn population_label(kind: RunKind) -> &'static str {
    match kind {
        RunKind::Agent => "agents (scripted)",
        _ => "humans",
    }
}

/// Scored runs with their groups, and the participants.
#[derive(Debug, Clone)]
pub struct Scored {
    /// Every run's scores.
    pub runs: Vec<RunScores>,
    /// Each run's group, by index.
    pub groups: Vec<Group>,
    /// Groups in table order.
    pub order: Vec<Group>,
    /// The participants (people and agents).
    pub participants: Vec<ParticipantRecord>,
    /// `Human` when the study has people, else `Agent` (agents stand in for them).
    pub population: RunKind,
}

impl Scored {
    /// Groups `runs`: agents by the strategy in their participant record.
    pub fn new(runs: Vec<RunScores>, participants: Vec<ParticipantRecord>) -> Scored {
        let strategy: HashMap<&str, &str> = participants
            .iter()
            .filter_map(|p| p.strategy.as_deref().map(|s| (p.code.as_str(), s)))
            .collect();
        let groups: Vec<Group> = runs
            .iter()
            .map(|r| match r.kind {
                RunKind::Human => Group::Human,
                RunKind::Agent => Group::Agent(
                    strategy
                        .get(r.who.as_str())
                        .map_or_else(|| r.who.clone(), |s| s.to_string()),
                ),
                RunKind::Robot => Group::Robot(r.who.clone()),
            })
            .collect();
        let mut order: Vec<Group> = groups.clone();
        order.sort_by_key(Group::rank);
        order.dedup();
        let population = if runs.iter().any(|r| r.kind == RunKind::Human) {
            RunKind::Human
        } else {
            RunKind::Agent
        };
        Scored {
            runs,
            groups,
            order,
            participants,
            population,
        }
    }

    /// Style index of a group: its place in the table order (same colour in every figure).
    pub fn style(&self, g: &Group) -> usize {
        self.order.iter().position(|o| o == g).unwrap_or(0)
    }

    /// Indices of the participant runs (humans, or agents when there are no humans).
    pub fn population_runs(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.runs.len()).filter(|&i| self.runs[i].kind == self.population)
    }

    /// The robots' groups, in table order.
    pub fn robots(&self) -> Vec<&Group> {
        self.order
            .iter()
            .filter(|g| matches!(g, Group::Robot(_)))
            .collect()
    }

    /// Field ids with runs, ascending, with their families.
    pub fn fields(&self) -> Vec<(usize, Family)> {
        let mut f: BTreeMap<usize, Family> = BTreeMap::new();
        for r in &self.runs {
            f.insert(r.scenario, r.family);
        }
        f.into_iter().collect()
    }
}

/// The true RMSE of run `r` under reconstruction `key`, if scored.
pub fn rmse_of(r: &RunScores, key: &str) -> Option<f64> {
    r.scores.iter().find(|s| s.key() == key).map(|s| s.rmse)
}

fn paper_unit_of(r: &RunScores, key: &str) -> Option<f64> {
    r.scores
        .iter()
        .find(|s| s.key() == key)
        .map(|s| s.paper_unit)
}

fn family_name(f: Family) -> String {
    f.to_string()
}

fn in_family(f: Family, subset: &str) -> bool {
    subset == "all" || family_name(f) == subset
}

/// The subsets every table is split by: all fields, then each family.
pub const SUBSETS: [&str; 3] = ["all", "GP", "GMM"];

/// One row of Table 1: a group's mean error over runs, with a bootstrap interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanRow {
    /// `v4_deg`, `gp` or `v4_m`.
    pub reconstruction: String,
    /// Group label.
    pub method: String,
    /// `all`, `GP` or `GMM`.
    pub family: String,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse: f64,
    /// Lower end of its bootstrap interval.
    pub ci_lo: f64,
    /// Upper end.
    pub ci_hi: f64,
    /// Mean in the paper's unit, sqrt(SSE)/N.
    pub paper_unit: f64,
    /// The paper's own value in its unit (family `all`), when it has one.
    pub paper: Option<f64>,
}

/// Table 1 for every reconstruction, group and subset, with intervals over runs.
pub fn table1(s: &Scored, cfg: &StatsConfig) -> Vec<MeanRow> {
    let mut rows = Vec::new();
    for (key, _) in RECONSTRUCTIONS {
        for g in &s.order {
            for subset in SUBSETS {
                let pick: Vec<usize> = (0..s.runs.len())
                    .filter(|&i| &s.groups[i] == g && in_family(s.runs[i].family, subset))
                    .collect();
                let v: Vec<f64> = pick
                    .iter()
                    .filter_map(|&i| rmse_of(&s.runs[i], key))
                    .collect();
                let pu: Vec<f64> = pick
                    .iter()
                    .filter_map(|&i| paper_unit_of(&s.runs[i], key))
                    .collect();
                let (Some(m), Some(pm)) = (mean(&v), mean(&pu)) else {
                    continue;
                };
                let seed = cfg.seed ^ hash(&[key, &g.label(), subset]);
                let ci = bootstrap_mean_ci(&v, cfg.resamples, cfg.level, seed);
                rows.push(MeanRow {
                    reconstruction: key.to_string(),
                    method: g.label(),
                    family: subset.to_string(),
                    n: v.len(),
                    rmse: m,
                    ci_lo: ci.as_ref().map_or(m, |c| c.lo),
                    ci_hi: ci.as_ref().map_or(m, |c| c.hi),
                    paper_unit: pm,
                    paper: (subset == "all")
                        .then(|| paper_value(key, &g.label()))
                        .flatten(),
                });
            }
        }
    }
    rows
}

/// A stable 64-bit mix of strings, so each interval has its own repeatable stream.
fn hash(parts: &[&str]) -> u64 {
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
    /// Reconstruction key.
    pub reconstruction: String,
    /// Field id.
    pub field: usize,
    /// `GP` or `GMM`.
    pub family: String,
    /// `humans` or `agents (scripted)`.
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

/// Per-field rows: one per reconstruction, field and robot.
pub fn per_field(s: &Scored, cfg: &StatsConfig) -> Vec<FieldRow> {
    let mut rows = Vec::new();
    let pop = population_label(s.population).to_string();
    for (key, _) in RECONSTRUCTIONS {
        for (field, family) in s.fields() {
            let people: Vec<(f64, &str)> = s
                .population_runs()
                .filter(|&i| s.runs[i].scenario == field)
                .filter_map(|i| rmse_of(&s.runs[i], key).map(|v| (v, s.runs[i].who.as_str())))
                .collect();
            let values: Vec<f64> = people.iter().map(|p| p.0).collect();
            let bx = box_stats(&values);
            let best = people.iter().min_by(|a, b| a.0.total_cmp(&b.0));
            let seed = cfg.seed ^ hash(&["field", key, &field.to_string()]);
            let ci = bootstrap_mean_ci(&values, cfg.resamples, cfg.level, seed);
            for g in s.robots() {
                let mine: Vec<f64> = (0..s.runs.len())
                    .filter(|&i| &s.groups[i] == g && s.runs[i].scenario == field)
                    .filter_map(|i| rmse_of(&s.runs[i], key))
                    .collect();
                let Some(robot_rmse) = mean(&mine) else {
                    continue;
                };
                rows.push(FieldRow {
                    reconstruction: key.to_string(),
                    field,
                    family: family_name(family),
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
    rows
}

/// A paired test of the participants' per-field mean against one robot, over fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedRow {
    /// Reconstruction key.
    pub reconstruction: String,
    /// Robot planner.
    pub robot: String,
    /// `all`, `GP` or `GMM`.
    pub family: String,
    /// `humans` or `agents (scripted)`.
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

/// Wilcoxon signed-rank tests: the participants' per-field mean vs each robot's RMSE.
pub fn paired_tests(s: &Scored, cfg: &StatsConfig) -> Vec<PairedRow> {
    let mut rows = Vec::new();
    let pop = population_label(s.population).to_string();
    for (key, _) in RECONSTRUCTIONS {
        for g in s.robots() {
            for subset in SUBSETS {
                let mut xs = Vec::new();
                let mut ys = Vec::new();
                for (field, family) in s.fields() {
                    if !in_family(family, subset) {
                        continue;
                    }
                    let on = |i: &usize| s.runs[*i].scenario == field;
                    let people: Vec<f64> = s
                        .population_runs()
                        .filter(on)
                        .filter_map(|i| rmse_of(&s.runs[i], key))
                        .collect();
                    let robot: Vec<f64> = (0..s.runs.len())
                        .filter(|i| &s.groups[*i] == g && on(i))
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
                let seed = cfg.seed ^ hash(&["paired", key, &g.label(), subset]);
                let ci = bootstrap_mean_ci(&d, cfg.resamples, cfg.level, seed);
                let mut row = PairedRow {
                    reconstruction: key.to_string(),
                    robot: g.label(),
                    family: subset.to_string(),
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
    rows
}

/// Error against the position in the participant's order, under one reconstruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearningRow {
    /// Reconstruction key.
    pub reconstruction: String,
    /// `humans` or `agents (scripted)`.
    pub population: String,
    /// Runs with a known position.
    pub n: usize,
    /// Spearman's rho of (position, relative error).
    pub rho: f64,
    /// Its two-sided p-value.
    pub p_value: f64,
    /// Why no correlation could be computed, if so.
    pub note: Option<String>,
}

/// One participant run's position in their order and its relative error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearningPoint {
    /// Reconstruction key.
    pub reconstruction: String,
    /// Participant code.
    pub who: String,
    /// Field id.
    pub field: usize,
    /// 1-based position of the field in the participant's order.
    pub position: usize,
    /// True RMSE.
    pub rmse: f64,
    /// RMSE over the participants' mean RMSE on that field (fields differ in difficulty).
    pub relative: f64,
}

/// The learning-effect points: every participant run with its position and relative error.
pub fn learning_points(s: &Scored) -> Vec<LearningPoint> {
    let order: HashMap<&str, &[usize]> = s
        .participants
        .iter()
        .map(|p| (p.code.as_str(), p.order.as_slice()))
        .collect();
    let mut out = Vec::new();
    for (key, _) in RECONSTRUCTIONS {
        let mut by_field: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for i in s.population_runs() {
            if let Some(v) = rmse_of(&s.runs[i], key) {
                by_field.entry(s.runs[i].scenario).or_default().push(v);
            }
        }
        for i in s.population_runs() {
            let r = &s.runs[i];
            let (Some(v), Some(ord)) = (rmse_of(r, key), order.get(r.who.as_str())) else {
                continue;
            };
            let Some(pos) = ord.iter().position(|&f| f == r.scenario) else {
                continue;
            };
            let Some(m) = by_field.get(&r.scenario).and_then(|v| mean(v)) else {
                continue;
            };
            out.push(LearningPoint {
                reconstruction: key.to_string(),
                who: r.who.clone(),
                field: r.scenario,
                position: pos + 1,
                rmse: v,
                relative: if m > 0.0 { v / m } else { f64::NAN },
            });
        }
    }
    out
}

/// True when the participants met the fields in at least two different orders; with one
/// shared order, position and field are confounded.
pub fn orders_vary(s: &Scored) -> bool {
    let mut orders: Vec<&[usize]> = s
        .participants
        .iter()
        .filter(|q| q.kind == s.population && !q.order.is_empty())
        .map(|q| q.order.as_slice())
        .collect();
    orders.sort_unstable();
    orders.dedup();
    orders.len() > 1
}

/// Spearman's rho of position against relative error, per reconstruction.
pub fn learning(s: &Scored, points: &[LearningPoint]) -> Vec<LearningRow> {
    RECONSTRUCTIONS
        .iter()
        .map(|(key, _)| {
            let p: Vec<&LearningPoint> = points
                .iter()
                .filter(|p| p.reconstruction == *key && p.relative.is_finite())
                .collect();
            let x: Vec<f64> = p.iter().map(|p| p.position as f64).collect();
            let y: Vec<f64> = p.iter().map(|p| p.relative).collect();
            let mut row = LearningRow {
                reconstruction: key.to_string(),
                population: population_label(s.population).to_string(),
                n: p.len(),
                rho: f64::NAN,
                p_value: f64::NAN,
                note: None,
            };
            if !orders_vary(s) {
                row.note = Some(
                    "every participant met the fields in the same order, so position and \
                     field are confounded and no learning effect can be estimated (run the \
                     study with --order counterbalanced or random)"
                        .into(),
                );
                return row;
            }
            match spearman(&x, &y) {
                Ok(r) => {
                    row.rho = r.rho;
                    row.p_value = r.p_value;
                }
                Err(e) => row.note = Some(e.to_string()),
            }
            row
        })
        .collect()
}

/// Table 2: how many participants ticked each strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategyRow {
    /// `human` or `agent`.
    pub kind: String,
    /// The strategy.
    pub strategy: String,
    /// Participants who ticked it.
    pub count: usize,
    /// Participants of this kind who answered the survey.
    pub respondents: usize,
}

/// Table 2 from the participants' surveys, people and agents counted apart.
pub fn strategies(s: &Scored) -> Vec<StrategyRow> {
    let mut rows = Vec::new();
    for (kind, name) in [(RunKind::Human, "human"), (RunKind::Agent, "agent")] {
        let answered: Vec<_> = s
            .participants
            .iter()
            .filter(|p| p.kind == kind)
            .filter_map(|p| p.survey.as_ref())
            .collect();
        if answered.is_empty() {
            continue;
        }
        for strategy in ["coverage", "maxima", "boundaries", "other"] {
            rows.push(StrategyRow {
                kind: name.to_string(),
                strategy: strategy.to_string(),
                count: answered
                    .iter()
                    .filter(|a| a.strategies.iter().any(|x| x == strategy))
                    .count(),
                respondents: answered.len(),
            });
        }
    }
    rows
}

/// One box of Figs. 5 and 6: a group's GP-model RMSE after `samples` samples on a family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OverTimeBox {
    /// `GP` or `GMM`.
    pub family: String,
    /// Group label.
    pub method: String,
    /// Samples used.
    pub samples: usize,
    /// Runs.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// Lower whisker.
    pub whisker_lo: f64,
    /// Upper whisker.
    pub whisker_hi: f64,
    /// Values beyond the whiskers.
    pub outliers: usize,
}

/// The over-time boxes per family, group and checkpoint, with the full box statistics.
pub fn over_time(s: &Scored) -> Vec<(OverTimeBox, BoxStats)> {
    let mut acc: BTreeMap<(String, usize, usize), Vec<f64>> = BTreeMap::new();
    for (i, r) in s.runs.iter().enumerate() {
        let g = s.style(&s.groups[i]);
        for tp in &r.over_time {
            acc.entry((family_name(r.family), g, tp.samples))
                .or_default()
                .push(tp.rmse);
        }
    }
    acc.into_iter()
        .filter_map(|((family, g, samples), v)| {
            let b = box_stats(&v)?;
            Some((
                OverTimeBox {
                    family,
                    method: s.order[g].label(),
                    samples,
                    n: b.n,
                    mean: b.mean,
                    median: b.median,
                    q1: b.q1,
                    q3: b.q3,
                    whisker_lo: b.whisker_lo,
                    whisker_hi: b.whisker_hi,
                    outliers: b.outliers.len(),
                },
                b,
            ))
        })
        .collect()
}

/// The participant with the lowest mean GP RMSE over the fields they played (most fields
/// first, so a participant who stopped early is not "best" on two fields).
pub fn best_participant(s: &Scored) -> Option<String> {
    let mut acc: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for i in s.population_runs() {
        if let Some(v) = rmse_of(&s.runs[i], "gp") {
            acc.entry(s.runs[i].who.as_str()).or_default().push(v);
        }
    }
    acc.into_iter()
        .filter_map(|(who, v)| Some((who, v.len(), mean(&v)?)))
        .min_by(|a, b| b.1.cmp(&a.1).then(a.2.total_cmp(&b.2)))
        .map(|(who, _, _)| who.to_string())
}

/// The robot with the lowest mean GP RMSE over all its runs.
pub fn best_robot(s: &Scored) -> Option<Group> {
    s.robots()
        .into_iter()
        .filter_map(|g| {
            let v: Vec<f64> = (0..s.runs.len())
                .filter(|&i| &s.groups[i] == g)
                .filter_map(|i| rmse_of(&s.runs[i], "gp"))
                .collect();
            Some((g.clone(), mean(&v)?))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(g, _)| g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::Score;
    use tidepool_core::CoordFrame;
    use tidepool_core::record::SurveyAnswers;

    fn run(who: &str, kind: RunKind, scenario: usize, gp: f64) -> RunScores {
        let score = |method: &str, coords, rmse: f64| Score {
            method: method.into(),
            coords,
            rmse,
            paper_unit: rmse / 861f64.sqrt(),
            fit: None,
        };
        RunScores {
            scenario,
            seed: 0,
            family: if scenario <= 2 {
                Family::Gp
            } else {
                Family::Mixture
            },
            who: who.into(),
            kind,
            samples: 190,
            // V4 twice the GP, so both reconstructions are checked apart.
            scores: vec![
                score("v4", CoordFrame::Deg, 2.0 * gp),
                score("gp", CoordFrame::M, gp),
            ],
            over_time: Vec::new(),
        }
    }

    fn person(code: &str, order: [usize; 4], ticks: Option<&[&str]>) -> ParticipantRecord {
        ParticipantRecord {
            code: code.into(),
            kind: RunKind::Human,
            folder: code.into(),
            order: order.to_vec(),
            order_kind: "fixed".into(),
            strategy: None,
            survey: ticks.map(|t| SurveyAnswers {
                strategies: t.iter().map(|s| s.to_string()).collect(),
                ..SurveyAnswers::default()
            }),
        }
    }

    /// Three people and one robot on four fields (1-2 GP, 3-4 GMM), GP RMSE:
    /// field 1: 1 2 3 | 1.5; field 2: 2 4 6 | 1; field 3: 3 3 6 | 2; field 4: 1 5 9 | 4.
    fn study() -> Scored {
        let people = [
            [1.0, 2.0, 3.0, 1.0],
            [2.0, 4.0, 3.0, 5.0],
            [3.0, 6.0, 6.0, 9.0],
        ];
        let robot = [1.5, 1.0, 2.0, 4.0];
        let mut runs = Vec::new();
        for (p, v) in ["h1", "h2", "h3"].iter().zip(people) {
            for (f, x) in v.iter().enumerate() {
                runs.push(run(p, RunKind::Human, f + 1, *x));
            }
        }
        for (f, x) in robot.iter().enumerate() {
            runs.push(run("entropy", RunKind::Robot, f + 1, *x));
        }
        let participants = vec![
            person("h1", [1, 2, 3, 4], Some(&["coverage", "boundaries"])),
            person("h2", [4, 3, 2, 1], Some(&["maxima"])),
            person("h3", [2, 1, 4, 3], None),
        ];
        Scored::new(runs, participants)
    }

    fn cfg() -> StatsConfig {
        StatsConfig {
            resamples: 500,
            ..StatsConfig::default()
        }
    }

    #[test]
    fn table1_means_by_hand() {
        let s = study();
        let rows = table1(&s, &cfg());
        let get = |rec: &str, m: &str, fam: &str| {
            rows.iter()
                .find(|r| r.reconstruction == rec && r.method == m && r.family == fam)
                .unwrap()
                .clone()
        };
        let h = get("gp", "human", "all");
        assert_eq!((h.n, h.rmse), (12, 45.0 / 12.0));
        assert!(h.ci_lo < h.rmse && h.rmse < h.ci_hi, "{h:?}");
        assert_eq!(h.paper, Some(0.048));
        assert_eq!(get("gp", "human", "GP").rmse, 3.0);
        assert_eq!(get("gp", "human", "GMM").rmse, 4.5);
        assert_eq!(get("v4_deg", "human", "all").rmse, 7.5);
        assert_eq!(get("gp", "entropy", "all").rmse, 8.5 / 4.0);
        assert!((h.paper_unit - 3.75 / 861f64.sqrt()).abs() < 1e-12);
        assert!(get("gp", "human", "GP").paper.is_none());
        // The same seed gives the same intervals.
        assert_eq!(table1(&s, &cfg()), rows);
    }

    #[test]
    fn per_field_quartiles_percentiles_and_best_by_hand() {
        let s = study();
        let rows = per_field(&s, &cfg());
        let f4 = rows
            .iter()
            .find(|r| r.reconstruction == "gp" && r.field == 4)
            .unwrap();
        assert_eq!(
            (f4.n, f4.q1, f4.median, f4.q3),
            (3, Some(3.0), Some(5.0), Some(7.0))
        );
        assert_eq!((f4.best.as_deref(), f4.best_rmse), (Some("h1"), Some(1.0)));
        assert_eq!(f4.mean, Some(5.0));
        let (lo, hi) = (f4.mean_ci_lo.unwrap(), f4.mean_ci_hi.unwrap());
        assert!(
            (1.0..5.0).contains(&lo) && hi > 5.0 && hi <= 9.0,
            "{lo} {hi}"
        );
        assert_eq!(f4.robot_rmse, 4.0);
        assert!((f4.robot_percentile.unwrap() - 200.0 / 3.0).abs() < 1e-9);
        let f3 = rows
            .iter()
            .find(|r| r.reconstruction == "gp" && r.field == 3)
            .unwrap();
        assert_eq!(f3.robot_percentile, Some(100.0));
        assert_eq!(f3.population, "humans");
    }

    #[test]
    fn paired_test_by_hand() {
        // Per-field means 2, 4, 4, 5 against 1.5, 1, 2, 4: all four differences positive,
        // so W+ = 1+2+3+4 = 10, W- = 0 and the exact two-sided p = 2/16.
        let s = study();
        let rows = paired_tests(&s, &cfg());
        let all = rows
            .iter()
            .find(|r| r.reconstruction == "gp" && r.family == "all")
            .unwrap();
        assert_eq!((all.fields, all.n), (4, 4));
        assert_eq!((all.w_plus, all.w_minus, all.statistic), (10.0, 0.0, 0.0));
        assert!((all.p_value - 0.125).abs() < 1e-12, "{all:?}");
        assert_eq!(all.mean_difference, 1.625);
        let gp = rows
            .iter()
            .find(|r| r.reconstruction == "gp" && r.family == "GP")
            .unwrap();
        assert_eq!((gp.fields, gp.w_plus), (2, 3.0));
        assert!((gp.p_value - 0.5).abs() < 1e-12);
    }

    #[test]
    fn learning_points_survey_counts_and_best_by_hand() {
        let s = study();
        let pts = learning_points(&s);
        let p = pts
            .iter()
            .find(|p| p.reconstruction == "gp" && p.who == "h2" && p.field == 4)
            .unwrap();
        // h2 met field 4 first; its RMSE 5 equals the field's mean of 1, 5, 9.
        assert_eq!((p.position, p.relative), (1, 1.0));
        let p = pts
            .iter()
            .find(|p| p.reconstruction == "gp" && p.who == "h3" && p.field == 3)
            .unwrap();
        assert_eq!((p.position, p.relative), (4, 1.5));
        assert_eq!(pts.iter().filter(|p| p.reconstruction == "gp").count(), 12);
        let rows = learning(&s, &pts);
        assert_eq!(rows[0].n, 12);
        assert!(rows[0].rho.is_finite() && (0.0..=1.0).contains(&rows[0].p_value));
        // One shared order confounds position with field: no estimate, and a reason.
        let mut same = study();
        for p in &mut same.participants {
            p.order = vec![1, 2, 3, 4];
        }
        let rows = learning(&same, &learning_points(&same));
        assert!(rows[0].rho.is_nan() && rows[0].note.as_deref().unwrap().contains("confounded"));
        let t2 = strategies(&s);
        let count = |st: &str| t2.iter().find(|r| r.strategy == st).unwrap().count;
        assert_eq!(
            [
                count("coverage"),
                count("maxima"),
                count("boundaries"),
                count("other")
            ],
            [1, 1, 1, 0]
        );
        assert!(t2.iter().all(|r| r.respondents == 2 && r.kind == "human"));
        assert_eq!(best_participant(&s).as_deref(), Some("h1"));
        assert_eq!(best_robot(&s), Some(Group::Robot("entropy".into())));
    }

    #[test]
    fn agents_stand_in_for_people_only_when_there_are_none() {
        let mut runs = vec![run("entropy", RunKind::Robot, 1, 1.0)];
        runs.push(run("agent-01", RunKind::Agent, 1, 2.0));
        let mut a = person("agent-01", [1, 2, 3, 4], None);
        a.kind = RunKind::Agent;
        a.strategy = Some("agent_maxima".into());
        let s = Scored::new(runs.clone(), vec![a.clone()]);
        assert_eq!(s.population, RunKind::Agent);
        assert_eq!(s.order[0], Group::Agent("agent_maxima".into()));
        assert_eq!(s.order[0].label(), "agent:maxima");
        assert_eq!(per_field(&s, &cfg())[0].population, "agents (scripted)");
        runs.push(run("h1", RunKind::Human, 1, 3.0));
        let s = Scored::new(runs, vec![a]);
        assert_eq!(s.population, RunKind::Human);
        assert_eq!(per_field(&s, &cfg())[0].n, 1);
    }
}
