//! Hand-computed checks of the report tables on a small made-up study.

use super::*;
use crate::evaluation::{Score, SuggestionStep};
use Reconstruction::{Gp, V4Deg};
use tidepool_core::record::SurveyAnswers;

fn run(who: &str, kind: RunKind, scenario: usize, gp: f64) -> RunScores {
    let score = |reconstruction, rmse: f64| Score {
        reconstruction,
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
        budget: "190 cells".into(),
        travelled_m: None,
        // V4 twice the GP, so both reconstructions are checked apart.
        scores: vec![score(V4Deg, 2.0 * gp), score(Gp, gp)],
        over_time: Vec::new(),
        suggestions: Vec::new(),
    }
}

fn person(code: &str, order: [usize; 4], ticks: Option<&[&str]>) -> ParticipantRecord {
    ParticipantRecord {
        code: code.into(),
        kind: RunKind::Human,
        folder: code.into(),
        order: order.to_vec(),
        order_kind: tidepool_core::record::Order::Fixed,
        strategy: None,
        survey: ticks.map(|t| SurveyAnswers {
            strategies: t.iter().map(|s| s.to_string()).collect(),
            ..SurveyAnswers::default()
        }),
        recruitment: None,
        study_version: None,
        conditions: Default::default(),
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
    let rows = table1(&s, Some(&cfg()));
    let get = |rec: Reconstruction, m: &str, fam: Subset| {
        rows.iter()
            .find(|r| r.reconstruction == rec && r.method == m && r.family == fam)
            .unwrap()
            .clone()
    };
    let h = get(Gp, "human", Subset::All);
    assert_eq!((h.n, h.rmse), (12, 45.0 / 12.0));
    let (lo, hi) = (h.ci_lo.unwrap(), h.ci_hi.unwrap());
    assert!(lo < h.rmse && h.rmse < hi, "{h:?}");
    assert_eq!(h.paper, Some(0.048));
    assert_eq!(get(Gp, "human", Subset::Gp).rmse, 3.0);
    assert_eq!(get(Gp, "human", Subset::Gmm).rmse, 4.5);
    assert_eq!(get(V4Deg, "human", Subset::All).rmse, 7.5);
    assert_eq!(get(Gp, "entropy", Subset::All).rmse, 8.5 / 4.0);
    assert!((h.paper_unit - 3.75 / 861f64.sqrt()).abs() < 1e-12);
    assert!(get(Gp, "human", Subset::Gp).paper.is_none());
    // The same seed gives the same intervals.
    assert_eq!(table1(&s, Some(&cfg())), rows);
    // Without intervals: the same means, no interval.
    let plain = table1(&s, None);
    assert_eq!(plain.len(), rows.len());
    for (p, r) in plain.iter().zip(&rows) {
        assert_eq!((p.rmse, p.n, p.ci_lo, p.ci_hi), (r.rmse, r.n, None, None));
    }
    let text = table1_text(&plain);
    assert!(
        text.contains("GMM fields") && text.contains("0.048"),
        "{text}"
    );
    assert!(table1_text(&rows).contains("95% bootstrap CI"));
}

#[test]
fn fields_of_ones_own_are_their_own_subset_and_column_never_gp_or_gmm() {
    // The made-up study with fields 3-4 imported instead of generated.
    let mut s = study();
    for r in &mut s.runs {
        if r.scenario > 2 {
            r.family = Family::Field;
        }
    }
    let rows = table1(&s, None);
    let get = |method: &str, f: Subset| {
        rows.iter()
            .find(|r| r.reconstruction == Gp && r.method == method && r.family == f)
            .map(|r| r.rmse)
    };
    // Fields 3 and 4 (GP RMSE of the robot 2 and 4) are the own fields' mean; GMM has none.
    assert_eq!(get("entropy", Subset::Field), Some(3.0));
    assert_eq!(get("entropy", Subset::Gp), Some(1.25));
    assert_eq!(get("entropy", Subset::Gmm), None);
    let text = table1_text(&rows);
    let head = text.lines().nth(1).unwrap();
    for col in ["all fields", "GP fields", "GMM fields", "own fields"] {
        assert!(head.contains(col), "{head}");
    }
    // Only fields of one's own: the paper's family columns go.
    for r in &mut s.runs {
        r.family = Family::Field;
    }
    let text = table1_text(&table1(&s, None));
    let head = text.lines().nth(1).unwrap();
    assert!(
        head.contains("own fields") && !head.contains("GP fields"),
        "{head}"
    );
}

#[test]
fn per_field_quartiles_percentiles_and_best_by_hand() {
    let s = study();
    let rows = per_field(&s, &cfg());
    let f4 = rows
        .iter()
        .find(|r| r.reconstruction == Gp && r.field == 4)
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
        .find(|r| r.reconstruction == Gp && r.field == 3)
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
        .find(|r| r.reconstruction == Gp && r.family == Subset::All)
        .unwrap();
    assert_eq!((all.fields, all.n), (4, 4));
    assert_eq!((all.w_plus, all.w_minus, all.statistic), (10.0, 0.0, 0.0));
    assert!((all.p_value - 0.125).abs() < 1e-12, "{all:?}");
    assert_eq!(all.mean_difference, 1.625);
    let gp = rows
        .iter()
        .find(|r| r.reconstruction == Gp && r.family == Subset::Gp)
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
        .find(|p| p.reconstruction == Gp && p.who == "h2" && p.field == 4)
        .unwrap();
    // h2 met field 4 first; its RMSE 5 equals the field's mean of 1, 5, 9.
    assert_eq!((p.position, p.relative), (1, 1.0));
    let p = pts
        .iter()
        .find(|p| p.reconstruction == Gp && p.who == "h3" && p.field == 3)
        .unwrap();
    assert_eq!((p.position, p.relative), (4, 1.5));
    assert_eq!(pts.iter().filter(|p| p.reconstruction == Gp).count(), 12);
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
    assert_eq!(best_robot(&s), Some(Group::from(PlannerKind::Entropy)));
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

#[test]
fn over_time_boxes_and_per_seed_means_by_hand() {
    use crate::evaluation::TimePoint;
    let mut runs = Vec::new();
    // Seed 1: random 3 and 5 on GP field 1, entropy 2; seed 2: random 4, entropy 6.
    for (seed, who, gp) in [
        (1, "random", 3.0),
        (1, "random", 5.0),
        (1, "entropy", 2.0),
        (2, "random", 4.0),
        (2, "entropy", 6.0),
    ] {
        let mut r = run(who, RunKind::Robot, 1, gp);
        r.seed = seed;
        r.over_time = vec![TimePoint {
            samples: 20,
            rmse: 2.0 * gp,
            paper_unit: 0.0,
        }];
        runs.push(r);
    }
    let s = Scored::new(runs, Vec::new());
    // Robots in the paper's order: entropy before random.
    assert_eq!(s.order[0].label(), "entropy");
    let boxes = over_time(&s);
    let random = boxes
        .iter()
        .find(|(b, _)| b.method == "random")
        .map(|(b, _)| b)
        .unwrap();
    assert_eq!(
        (random.family, random.samples, random.n),
        (Subset::Gp, 20, 3)
    );
    assert_eq!((random.min, random.mean, random.max), (6.0, 8.0, 10.0));
    let seeds = per_seed(&s);
    let get = |seed, m: &str| {
        seeds
            .iter()
            .find(|r| r.seed == seed && r.method == m && r.reconstruction == Gp)
            .map(|r| (r.n, r.rmse))
            .unwrap()
    };
    assert_eq!(get(1, "random"), (2, 4.0));
    assert_eq!(get(2, "entropy"), (1, 6.0));
    let text = per_seed_text(&seeds);
    // Entropy is below random in seed 1 (2 < 4) but not in seed 2 (6 > 4).
    assert!(
        text.lines()
            .any(|l| l.starts_with("gp") && l.contains("entropy") && l.contains("1/2 seeds")),
        "{text}"
    );
}

#[test]
fn versus_pairs_by_scenario_and_divides_by_the_floor_by_hand() {
    // Fields 1-2 GP, 3-4 GMM. entropy: 2 4 6 8; variance_rate: 1 3 6 4; lattice: 1 1 2 2.
    let mut runs = Vec::new();
    for (who, v) in [
        ("entropy", [2.0, 4.0, 6.0, 8.0]),
        ("variance_rate", [1.0, 3.0, 6.0, 4.0]),
        ("lattice", [1.0, 1.0, 2.0, 2.0]),
    ] {
        for (f, x) in v.iter().enumerate() {
            runs.push(run(who, RunKind::Robot, f + 1, *x));
        }
    }
    let s = Scored::new(runs, Vec::new());
    let entropy = Group::from(PlannerKind::Entropy);
    let floor = Group::from(Robot::Lattice);
    let rows = versus(&s, &entropy, Some(&floor), Some(&cfg()));
    let get = |m: &str, fam: Subset| {
        rows.iter()
            .find(|r| r.reconstruction == Gp && r.method == m && r.family == fam)
            .unwrap()
    };
    let all = get("variance_rate", Subset::All);
    // Differences -1 -1 0 -4: mean -1.5 over entropy's mean 5.
    assert_eq!((all.pairs, all.mean_difference), (4, -1.5));
    assert!((all.relative + 0.3).abs() < 1e-12);
    // Means 3.5 and 1.5: 7/3 times the floor.
    assert!((all.times_floor.unwrap() - 3.5 / 1.5).abs() < 1e-12);
    let (lo, hi) = (all.ci_lo.unwrap(), all.ci_hi.unwrap());
    assert!(lo <= -1.5 && (-1.5..=0.0).contains(&hi), "{lo} {hi}");
    let gmm = get("variance_rate", Subset::Gmm);
    assert_eq!((gmm.pairs, gmm.mean_difference), (2, -2.0));
    assert!(rows.iter().all(|r| r.method != "entropy"));
    assert!(versus_text(&rows).contains("variance_rate"));
    // Table 1 states the same multiple of the floor, and 1 for the floor itself.
    let t1 = table1(&s, None);
    let row = |m: &str| {
        t1.iter()
            .find(|r| r.reconstruction == Gp && r.method == m && r.family == Subset::All)
            .unwrap()
    };
    assert!((row("variance_rate").times_floor.unwrap() - 3.5 / 1.5).abs() < 1e-12);
    assert_eq!(row("lattice").times_floor, Some(1.0));
    assert!(table1_text(&t1).contains("times the lattice floor"));
}

/// Four people on two fields, conditions swapped between pairs, two background groups:
/// GP RMSE (unassisted, assisted) per person: p1 (1.0 | 0.5), p2 (3.0 | 2.0),
/// p3 (4.0 | 2.5), p4 (3.0 | 1.0); every assisted run was shown 10 suggestions, the k-th
/// (k = 0..9) after 19k samples and 30k m away, and took the first 4.
fn design_study() -> Scored {
    design_runs(Vec::new())
}

/// [`design_study`] with robot runs `robots` added.
fn design_runs(robots: Vec<RunScores>) -> Scored {
    let plan = [
        ("p1", "a", [("unassisted", 1.0), ("assisted", 0.5)]),
        ("p2", "a", [("assisted", 2.0), ("unassisted", 3.0)]),
        ("p3", "b", [("unassisted", 4.0), ("assisted", 2.5)]),
        ("p4", "b", [("assisted", 1.0), ("unassisted", 3.0)]),
    ];
    let mut runs = Vec::new();
    let mut people = Vec::new();
    for (code, group, fields) in plan {
        let mut p = person(code, [1, 2, 3, 4], Some(&[]));
        for (i, (condition, gp)) in fields.iter().enumerate() {
            let mut r = run(code, RunKind::Human, i + 1, *gp);
            if *condition == "assisted" {
                r.suggestions = (0..10)
                    .map(|k| SuggestionStep {
                        samples_before: 19 * k,
                        distance_m: 30.0 * k as f64,
                        taken: k < 4,
                    })
                    .collect();
            }
            runs.push(r);
            p.conditions.insert(i + 1, condition.to_string());
        }
        let answers = p.survey.as_mut().unwrap();
        answers.answers.insert("background".into(), group.into());
        people.push(p);
    }
    runs.extend(robots);
    Scored::new(runs, people)
}

#[test]
fn conditions_split_runs_and_count_accepted_suggestions() {
    let s = design_study();
    let by = by_condition(&s);
    let rows = conditions(&by, &table1(&by, Some(&StatsConfig::default())));
    let gp: Vec<_> = rows.iter().filter(|r| r.reconstruction == Gp).collect();
    assert_eq!(gp.len(), 2);
    let (a, u) = (gp[0], gp[1]);
    assert_eq!(
        (a.condition.as_str(), u.condition.as_str()),
        ("assisted", "unassisted")
    );
    assert_eq!((a.participants, a.runs, u.runs), (4, 4, 4));
    assert!((a.mean_rmse - 1.5).abs() < 1e-12, "{}", a.mean_rmse);
    assert!((u.mean_rmse - 2.75).abs() < 1e-12, "{}", u.mean_rmse);
    assert_eq!((a.suggested, a.taken), (40, 16));
    assert!((a.acceptance - 0.4).abs() < 1e-12);
    assert!(u.acceptance.is_nan() && u.suggested == 0);
    assert!(a.ci_lo <= a.mean_rmse && a.mean_rmse <= a.ci_hi);
}

#[test]
fn assisted_is_paired_with_unassisted_within_each_participant() {
    let s = design_study();
    let rows = condition_pairs(&s, &StatsConfig::default());
    let p = rows.iter().find(|r| r.reconstruction == Gp).unwrap();
    assert_eq!(
        (p.condition.as_str(), p.baseline.as_str()),
        ("assisted", "unassisted")
    );
    assert_eq!(p.participants, 4);
    // differences -0.5, -1, -1.5, -2
    assert!(
        (p.mean_difference + 1.25).abs() < 1e-12,
        "{}",
        p.mean_difference
    );
    // all four negative: W+ = 0, exact two-sided p = 2 / 2^4
    assert!((p.p_value - 0.125).abs() < 1e-12, "{}", p.p_value);
    assert!(p.ci_hi < 0.0);
}

#[test]
fn participants_are_grouped_by_their_answer_and_compared_by_rank() {
    let s = design_study();
    let (rows, tests) = groups(&s, "background", &StatsConfig::default());
    let gp: Vec<_> = rows.iter().filter(|r| r.reconstruction == Gp).collect();
    // per-person means: p1 0.75, p2 2.5 (a); p3 3.25, p4 2.0 (b)
    assert_eq!((gp[0].group.as_str(), gp[0].participants), ("a", 2));
    assert!((gp[0].mean_rmse - 1.625).abs() < 1e-12);
    assert!((gp[1].mean_rmse - 2.625).abs() < 1e-12);
    let t = tests.iter().find(|t| t.reconstruction == Gp).unwrap();
    // U of a: one of the four (a, b) pairs has a > b (2.5 > 2.0); exact two-sided p = 4/6
    assert_eq!((t.test.as_str(), t.groups), ("mann_whitney", 2));
    assert_eq!(t.statistic, 1.0);
    assert!((t.p_value - 2.0 / 3.0).abs() < 1e-12, "{}", t.p_value);
    // A question nobody answered: one group, and no test.
    let (rows, tests) = groups(&s, "years", &StatsConfig::default());
    assert!(rows.iter().all(|r| r.group == "(no answer)"));
    assert!(tests.iter().all(|t| t.note.is_some() && t.p_value.is_nan()));
}

#[test]
fn table1_and_per_field_split_by_condition_put_each_condition_beside_the_robots() {
    let s = design_runs(vec![
        run("mi", RunKind::Robot, 1, 1.0),
        run("mi", RunKind::Robot, 2, 2.0),
    ]);
    let by = by_condition(&s);
    let t1 = table1(&by, None);
    let cell = |m: &str| {
        t1.iter()
            .find(|r| r.reconstruction == Gp && r.method == m && r.family == Subset::All)
            .unwrap()
    };
    assert!((cell("human [assisted]").rmse - 1.5).abs() < 1e-12);
    assert!((cell("human [unassisted]").rmse - 2.75).abs() < 1e-12);
    assert_eq!(cell("human [unassisted]").n, 4);
    assert!((cell("mi").rmse - 1.5).abs() < 1e-12);
    assert!(t1.iter().all(|r| r.method != "human"));
    // Field 1: assisted runs 2.0 (p2) and 1.0 (p4); the robot's 1.0 ties one, beats none.
    let pf = per_field(&by, &StatsConfig::default());
    let f1 = pf
        .iter()
        .find(|r| r.reconstruction == Gp && r.field == 1 && r.population == "human [assisted]")
        .unwrap();
    assert_eq!(f1.n, 2);
    assert_eq!(f1.mean, Some(1.5));
    assert_eq!(f1.robot_percentile, Some(75.0));
    // Unsplit, one population as before.
    let pops: Vec<String> = per_field(&s, &StatsConfig::default())
        .into_iter()
        .map(|r| r.population)
        .collect();
    assert!(pops.iter().all(|p| p == "humans"), "{pops:?}");
}

#[test]
fn acceptance_is_counted_per_bin_of_the_mission_and_of_the_distance() {
    let rows = acceptance(&design_study());
    let get = |by: AcceptanceBy, lo: f64| {
        let r = rows.iter().find(|r| r.by == by && r.lo == lo).unwrap();
        assert_eq!(r.condition, "assisted");
        (r.suggested, r.taken)
    };
    // 19k samples before: bins of 20 hold k = {0,1}, {2}, {3}, ... {9}; four runs each.
    assert_eq!(get(AcceptanceBy::Samples, 0.0), (8, 8));
    assert_eq!(get(AcceptanceBy::Samples, 20.0), (4, 4));
    assert_eq!(get(AcceptanceBy::Samples, 40.0), (4, 4));
    assert_eq!(get(AcceptanceBy::Samples, 60.0), (4, 0));
    assert_eq!(get(AcceptanceBy::Samples, 160.0), (4, 0));
    assert_eq!(
        rows.iter()
            .filter(|r| r.by == AcceptanceBy::Samples)
            .count(),
        9
    );
    // 30k m: bins of 50 m hold k = {0,1}, {2,3}, {4}, {5,6}, and 200+ m {7,8,9}.
    assert_eq!(get(AcceptanceBy::DistanceM, 0.0), (8, 8));
    assert_eq!(get(AcceptanceBy::DistanceM, 50.0), (8, 8));
    assert_eq!(get(AcceptanceBy::DistanceM, 100.0), (4, 0));
    assert_eq!(get(AcceptanceBy::DistanceM, 150.0), (8, 0));
    let open = rows
        .iter()
        .find(|r| r.by == AcceptanceBy::DistanceM && r.lo == 200.0)
        .unwrap();
    assert_eq!((open.suggested, open.taken, open.hi), (12, 0, None));
    assert_eq!(open.bin(), "200+");
    // No unassisted rows: nothing was suggested there.
    assert!(rows.iter().all(|r| r.condition == "assisted"));
}

#[test]
fn participants_are_compared_with_the_planner_alone_on_the_same_fields() {
    // mi alone: field 1 1.0, field 2 2.0.
    let s = design_runs(vec![
        run("mi", RunKind::Robot, 1, 1.0),
        run("mi", RunKind::Robot, 2, 2.0),
    ]);
    let assists = [("assisted".to_string(), PlannerKind::Mi.into())].into();
    let rows = planner_alone(&by_condition(&s), &assists, &StatsConfig::default());
    let gp = |c: &str| {
        rows.iter()
            .find(|r| r.reconstruction == Gp && r.condition == c)
            .unwrap()
    };
    // Assisted: field 1 (p2 2.0, p4 1.0) mean 1.5 vs 1.0; field 2 (p1 0.5, p3 2.5) 1.5 vs
    // 2.0: differences +0.5 and -0.5; only p1 beats mi.
    let a = gp("assisted");
    assert_eq!(
        (a.planner.name(), a.fields, a.runs, a.runs_better),
        ("mi", 2, 4, 1)
    );
    assert!(a.mean_difference.abs() < 1e-12, "{}", a.mean_difference);
    // Unassisted: field 1 (1.0, 4.0) 2.5 vs 1.0, field 2 (3.0, 3.0) 3.0 vs 2.0: +1.5, +1.0,
    // exact two-sided p = 2/4; no run beats mi.
    let u = gp("unassisted");
    assert_eq!((u.fields, u.runs, u.runs_better), (2, 4, 0));
    assert!((u.mean_difference - 1.25).abs() < 1e-12);
    assert!((u.p_value - 0.5).abs() < 1e-12, "{}", u.p_value);
    // Without the planner's robot runs: a row that says so.
    let rows = planner_alone(
        &by_condition(&design_study()),
        &assists,
        &StatsConfig::default(),
    );
    assert!(rows.iter().all(|r| {
        r.fields == 0
            && r.note
                .as_deref()
                .is_some_and(|n| n.contains("no robot run of mi"))
    }));
}
