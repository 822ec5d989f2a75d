//! The agents on the paper's scenarios and on fields where each strategy shows.

use super::*;
use crate::path::MissionConfig;
use crate::planner::{Planner, PlannerKind, PlannerOpts, RandomPlanner};
use crate::record::{RunKind, RunRecord};
use crate::scenario::paper_scenarios;
use crate::simulate::{run_agent, run_planner};
use crate::{Field, Grid};

fn agent(kind: PlannerKind) -> Box<dyn Planner> {
    kind.build(&PlannerOpts::default())
}

fn play(field: &Field, name: PlannerKind, participant: usize, seed: u64) -> RunRecord {
    let mut p = agent(name);
    run_agent(field, 1, p.as_mut(), HUMAN_RULES, "a", participant, seed).unwrap()
}

fn random_run(field: &Field, seed: u64) -> RunRecord {
    run_planner(field, 1, &mut RandomPlanner, HUMAN_RULES, seed).unwrap()
}

/// One smooth bump, 0..20, centred off the middle (the mid level 10 is a ring around it).
fn bump() -> Field {
    let g = Grid::paper();
    let v = g
        .cells()
        .map(|c| {
            let (dc, dr) = (c.col as f64 - 27.0, c.row as f64 - 8.0);
            20.0 * (-(dc * dc + dr * dr) / (2.0 * 6.0 * 6.0)).exp()
        })
        .collect();
    Field::new(g, v).unwrap()
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// The largest distance (cells) from any cell to its nearest sample.
fn largest_gap_of(run: &RunRecord, grid: &Grid) -> f64 {
    grid.cells()
        .map(|c| run.samples.iter().map(|s| dist2(c, s.cell)).min().unwrap() as f64)
        .fold(0.0, f64::max)
        .sqrt()
}

#[test]
fn every_agent_spends_the_whole_budget_on_the_paper_scenarios() {
    let scenarios = paper_scenarios(1, &Grid::paper()).unwrap();
    for s in &scenarios {
        for (k, name) in PlannerKind::AGENTS.into_iter().enumerate() {
            let mut p = agent(name);
            let run = run_agent(&s.field, s.id, p.as_mut(), HUMAN_RULES, "x", k, 5).unwrap();
            let what = format!("{name} on scenario {}", s.id);
            assert_eq!(run.samples.len(), 190, "{what}");
            assert!(
                run.waypoints.len() <= 190,
                "{what}: {}",
                run.waypoints.len()
            );
            assert_eq!(run.kind, RunKind::Agent);
            // Every click reveals something: no click is wasted, no mission can stall.
            assert!(run.steps.iter().all(|st| st.revealed > 0), "{what}");
            // People click short segments: many clicks, not a handful of long lines.
            assert!(run.waypoints.len() >= 12, "{what}: {}", run.waypoints.len());
            for smp in &run.samples {
                assert_eq!(smp.value, s.field.at(smp.cell));
            }
        }
    }
}

#[test]
fn agents_repeat_for_a_seed_and_differ_for_another() {
    let scenarios = paper_scenarios(2, &Grid::paper()).unwrap();
    for s in [&scenarios[0], &scenarios[8]] {
        for name in PlannerKind::AGENTS {
            let a = play(&s.field, name, 0, 7);
            let b = play(&s.field, name, 0, 7);
            assert_eq!(a, b, "{name}");
            let c = play(&s.field, name, 0, 8);
            assert_ne!(a.waypoints, c.waypoints, "{name}: another seed");
            let d = play(&s.field, name, 1, 7);
            assert_ne!(a.waypoints, d.waypoints, "{name}: another participant");
        }
    }
}

#[test]
fn every_agent_finishes_on_a_flat_field_from_any_start() {
    let g = Grid::paper();
    let flat = Field::new(g, vec![3.0; g.len()]).unwrap();
    for start in [
        Cell::new(0, 20),
        Cell::new(20, 10),
        Cell::new(40, 0),
        Cell::new(40, 20),
    ] {
        let cfg = MissionConfig {
            start: Some(start),
            ..HUMAN_RULES
        };
        for name in PlannerKind::AGENTS {
            let mut p = agent(name);
            let run = run_agent(&flat, 1, p.as_mut(), cfg, "x", 0, 3).unwrap();
            assert_eq!(run.samples.len(), 190, "{name} from {start}");
            assert!(run.waypoints.len() <= 190, "{name} from {start}");
        }
    }
    // A tiny budget and the robots' waypoint cap are obeyed too.
    for cfg in [
        MissionConfig {
            budget: 5,
            ..HUMAN_RULES
        },
        MissionConfig::default(),
    ] {
        for name in PlannerKind::AGENTS {
            let mut p = agent(name);
            let run = run_agent(&bump(), 1, p.as_mut(), cfg, "x", 0, 3).unwrap();
            assert!(run.samples.len() <= cfg.budget && run.waypoints.len() <= cfg.max_waypoints);
        }
    }
}

#[test]
fn maxima_samples_clearly_higher_values_than_random() {
    let f = bump();
    let (mut agent_mean, mut random_mean) = (0.0, 0.0);
    for seed in 0..16 {
        agent_mean += mean(
            play(&f, PlannerKind::AgentMaxima, 0, seed)
                .samples
                .iter()
                .map(|s| s.value),
        );
        random_mean += mean(random_run(&f, seed).samples.iter().map(|s| s.value));
    }
    let (a, r) = (agent_mean / 16.0, random_mean / 16.0);
    println!("mean value: maxima {a:.2}, random {r:.2}");
    assert!(a > 1.5 * r && a > r + 3.0, "maxima {a:.2} vs random {r:.2}");
}

#[test]
fn boundaries_sample_nearer_the_mid_level_than_random() {
    let f = bump();
    let off = |run: &RunRecord| mean(run.samples.iter().map(|s| (s.value - 10.0).abs()));
    let (mut a, mut r) = (0.0, 0.0);
    for seed in 0..16 {
        a += off(&play(&f, PlannerKind::AgentBoundaries, 0, seed)) / 16.0;
        r += off(&random_run(&f, seed)) / 16.0;
    }
    println!("mean |v - 10|: boundaries {a:.2}, random {r:.2}");
    assert!(a < 0.75 * r, "boundaries {a:.2} vs random {r:.2}");
}

#[test]
fn coverage_leaves_smaller_gaps_than_random() {
    let f = bump();
    let (mut a, mut r) = (0.0f64, 0.0f64);
    for seed in 0..16 {
        let gap = largest_gap_of(&play(&f, PlannerKind::AgentCoverage, 0, seed), f.grid());
        assert!(gap <= 4.5, "seed {seed}: largest gap {gap:.2} cells");
        a += gap / 16.0;
        r += largest_gap_of(&random_run(&f, seed), f.grid()) / 16.0;
    }
    println!("largest gap: coverage {a:.2}, random {r:.2}");
    assert!(a < 0.75 * r, "coverage {a:.2} vs random {r:.2}");
}

#[test]
fn coverage_boundaries_zigzags_with_half_the_budget_then_follows_the_contour() {
    let f = bump();
    let off = |s: &[crate::Sample]| mean(s.iter().map(|s| (s.value - 10.0).abs()));
    let (mut zig_gap, mut late, mut random_off) = (0.0, 0.0, 0.0);
    for seed in 0..16 {
        let run = play(&f, PlannerKind::AgentCoverageBoundaries, 0, seed);
        // The first half spans the field ...
        let first = &run.samples[..95];
        let cols = first.iter().map(|s| s.cell.col);
        let rows = first.iter().map(|s| s.cell.row);
        assert!(
            cols.clone().max().unwrap() - cols.min().unwrap() >= 36,
            "seed {seed}"
        );
        assert!(
            rows.clone().max().unwrap() - rows.min().unwrap() >= 16,
            "seed {seed}"
        );
        let half = RunRecord {
            samples: first.to_vec(),
            ..run.clone()
        };
        zig_gap += largest_gap_of(&half, f.grid()) / 16.0;
        // ... and the second half stays near the mid level.
        late += off(&run.samples[110..]) / 16.0;
        random_off += off(&random_run(&f, seed).samples) / 16.0;
    }
    println!("zigzag gap {zig_gap:.2}; second half |v - 10| {late:.2}, random {random_off:.2}");
    assert!(zig_gap < 11.0, "largest gap after the zigzag {zig_gap:.2}");
    assert!(
        late < 0.6 * random_off,
        "{late:.2} vs random {random_off:.2}"
    );
}

#[test]
fn agents_are_registered_with_their_survey_boxes() {
    for (kind, info) in PlannerKind::AGENTS.into_iter().zip(&AGENTS) {
        assert_eq!(agent(kind).name(), kind.name());
        assert_eq!(info.kind, kind);
        assert_eq!(agent_info(info.short), Some(info));
        assert_eq!(agent_info(kind.name()), Some(info));
        assert_eq!(format!("agent_{}", info.short), info.name());
    }
    assert_eq!(
        agent_info("coverage_boundaries").unwrap().survey,
        ["coverage", "boundaries"]
    );
    assert!(agent_info("zigzag").is_none());
}

/// Noise around a constant: no boundary worth following.
fn noise() -> Field {
    use rand::Rng as _;
    let g = Grid::paper();
    let mut r = crate::rng::stream(11, "noise", 0);
    let v = (0..g.len())
        .map(|_| 5.0 + r.random_range(-1.0..1.0))
        .collect();
    Field::new(g, v).unwrap()
}

#[test]
fn boundaries_explore_instead_of_following_noise() {
    let f = noise();
    let (mut a, mut r) = (0.0, 0.0);
    for seed in 0..16 {
        a += largest_gap_of(&play(&f, PlannerKind::AgentBoundaries, 0, seed), f.grid()) / 16.0;
        r += largest_gap_of(&random_run(&f, seed), f.grid()) / 16.0;
    }
    println!("noise field, largest gap: boundaries {a:.2}, random {r:.2}");
    assert!(a < 0.8 * r, "boundaries {a:.2} vs random {r:.2}");
}
