//! Driving a planner through a Mission to the end: the robot half of the study, and the
//! virtual participants (scripted agents) that rehearse the human half. One loop for both.

use std::time::Instant;

use crate::path::{Mission, MissionConfig};
use crate::planner::{BuildPlanner, Planner, PlannerOpts, Robot};
use crate::record::{ExternalPlanner, RunKind, RunRecord, StepRecord};
use crate::rng::{self, Rng};
use crate::{Cell, Error, Field, Grid, Result, Sample};

/// Who made a run, as its record names them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunIdentity {
    /// Planner name or participant code (the record's `who`).
    pub who: String,
    /// Robot, human or agent.
    pub kind: RunKind,
    /// The master seed the run's stream was derived from.
    pub seed: u64,
}

/// Runs `planner` over `truth` until the mission is done, drawing every random choice
/// from `rng`, and records every step: the one mission loop of robots and agents.
pub fn run_mission(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    rng: &mut Rng,
    id: RunIdentity,
) -> Result<RunRecord> {
    let mut mission = Mission::new(truth.clone(), config)?;
    let mut steps = Vec::new();
    while !mission.is_done() {
        let t0 = Instant::now();
        let decision = planner.next_waypoint(&mission.view(), rng)?;
        let seconds = t0.elapsed().as_secs_f64();
        let reveal = mission.tell(decision.waypoint)?;
        steps.push(StepRecord {
            waypoint: decision.waypoint,
            revealed: reveal.samples.len(),
            samples_after: mission.samples().len(),
            truncated: reveal.truncated,
            fit: decision.fit,
            note: decision.note,
            seconds,
            suggestion: decision.suggestion,
        });
    }
    Ok(mission_record(
        &mission,
        steps,
        scenario,
        id,
        planner.external(),
    ))
}

/// The record of `mission` as driven so far, `steps` one per waypoint: how [`run_mission`]
/// ends, and how a mission driven step by step from outside (the Python package's) is
/// recorded the same way.
pub fn mission_record(
    mission: &Mission,
    steps: Vec<StepRecord>,
    scenario: usize,
    id: RunIdentity,
    external: Option<ExternalPlanner>,
) -> RunRecord {
    RunRecord {
        scenario,
        who: id.who,
        kind: id.kind,
        seed: id.seed,
        start: mission.start(),
        waypoints: mission.waypoints().to_vec(),
        samples: mission.samples().to_vec(),
        steps,
        planner: None,
        measured: false,
        rules: Some(*mission.config()),
        travelled_m: Some(mission.travelled_m()),
        external,
    }
}

/// Runs `planner` over `truth` until the mission is done. The planner's stream is
/// `rng::stream(seed, "mission", scenario)`: a run is repeatable on its own, and every
/// planner's random first waypoint on a scenario is the same cell (paired comparisons).
pub fn run_planner(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    seed: u64,
) -> Result<RunRecord> {
    let mut r: Rng = rng::stream(seed, "mission", scenario as u64);
    let id = RunIdentity {
        who: planner.name().to_string(),
        kind: RunKind::Robot,
        seed,
    };
    run_mission(truth, scenario, planner, config, &mut r, id)
}

/// The cells of the lattice reference for `budget` samples on `grid`: `a` x `b` cells
/// (`a * b = budget`, the factor pair whose aspect is nearest the grid's; 19 x 10 for 190
/// on the paper's 41 x 21 grid), spread evenly from edge to edge, row by row from the south.
/// No path reaches them in the budget; they are a floor for what `budget` samples can do.
pub fn lattice_cells(grid: &Grid, budget: usize) -> Result<Vec<Cell>> {
    let (cols, rows) = (grid.cols(), grid.rows());
    let aspect = cols as f64 / rows as f64;
    let pair = (1..=budget)
        .filter(|a| budget.is_multiple_of(*a))
        .map(|a| (a, budget / a))
        .filter(|&(a, b)| a <= cols && b <= rows)
        .min_by(|x, y| {
            let d = |(a, b): (usize, usize)| ((a as f64 / b as f64) / aspect).ln().abs();
            d(*x).total_cmp(&d(*y))
        });
    let Some((a, b)) = pair else {
        return Err(Error::invalid(
            "budget",
            format!("{budget} samples make no lattice that fits the {cols} x {rows} grid"),
        ));
    };
    let spread = |i: usize, n: usize, len: usize| -> usize {
        if n == 1 {
            (len - 1) / 2
        } else {
            ((i * (len - 1)) as f64 / (n - 1) as f64).round() as usize
        }
    };
    Ok((0..b)
        .flat_map(|j| (0..a).map(move |i| (i, j)))
        .map(|(i, j)| Cell::new(spread(i, a, cols), spread(j, b, rows)))
        .collect())
}

/// The lattice cells on a field with land: each lattice cell on land moved to the nearest
/// water cell (in metres) not already taken, so the floor keeps its `budget` samples.
/// Errors when there are fewer water cells than samples.
pub fn lattice_cells_over_water(truth: &Field, budget: usize) -> Result<Vec<Cell>> {
    let grid = truth.grid();
    let cells = lattice_cells(grid, budget)?;
    let Some(land) = truth.land() else {
        return Ok(cells);
    };
    if truth.water_count() < budget {
        return Err(Error::invalid(
            "budget",
            format!(
                "{budget} samples for a field of {} water cells",
                truth.water_count()
            ),
        ));
    }
    let mut taken: Vec<bool> = land.to_vec();
    for &c in &cells {
        taken[grid.index(c)] = true;
    }
    let mut out = Vec::with_capacity(cells.len());
    for c in cells {
        if !land[grid.index(c)] {
            out.push(c);
            continue;
        }
        // Water remains: budget <= water cells, and each placed sample takes one.
        let w = crate::path::Chart::open(grid)
            .nearest(c, |i| !taken[i])
            .ok_or_else(|| Error::invalid("budget", "no water cell left for the lattice"))?;
        taken[grid.index(w)] = true;
        out.push(w);
    }
    Ok(out)
}

/// The lattice reference as a run record: [`lattice_cells`] sampled from `truth` in row
/// order (on a field with land, [`lattice_cells_over_water`]), with no waypoints (no
/// path), who = `lattice`, kind robot.
pub fn lattice_run(truth: &Field, scenario: usize, budget: usize, seed: u64) -> Result<RunRecord> {
    let grid = truth.grid();
    let samples: Vec<Sample> = lattice_cells_over_water(truth, budget)?
        .into_iter()
        .map(|cell| Sample {
            cell,
            value: truth.at(cell),
        })
        .collect();
    Ok(RunRecord {
        scenario,
        who: Robot::Lattice.to_string(),
        kind: RunKind::Robot,
        seed,
        start: grid.top_left(),
        waypoints: Vec::new(),
        samples,
        steps: Vec::new(),
        planner: None,
        measured: false,
        rules: None,
        travelled_m: None,
        external: None,
    })
}

/// The run of `robot` on `truth`: the lattice reference ([`lattice_run`]), or the planner
/// `build` makes for it through the mission ([`run_planner`]), a built-in one's options
/// recorded in the run. `build` is [`Robot::build_built_in`] in the core;
/// `tidepool_external::build_planner` runs planners from outside as well.
pub fn run_robot(
    robot: Robot,
    opts: &PlannerOpts,
    truth: &Field,
    scenario: usize,
    config: MissionConfig,
    seed: u64,
    build: BuildPlanner,
) -> Result<RunRecord> {
    if robot == Robot::Lattice {
        return lattice_run(truth, scenario, config.budget, seed);
    }
    let mut p = build(&robot, opts)?;
    let mut run = run_planner(truth, scenario, p.as_mut(), config, seed)?;
    if robot.planner().is_some() {
        run.planner = Some(opts.clone());
    }
    Ok(run)
}

/// The stream of virtual participant `participant` (0-based) on `scenario` under master
/// `seed`: any single agent run is repeatable on its own, whatever else was run.
pub fn agent_stream(seed: u64, participant: usize, scenario: usize) -> Rng {
    let own = rng::derive_seed(seed, "agent", participant as u64);
    rng::stream(own, "agent-mission", scenario as u64)
}

/// Runs virtual participant `participant` (0-based, code `code`) with the agent `planner`
/// over `truth` on its own stream ([`agent_stream`]). The record has kind `Agent`, who =
/// `code` and seed = `seed`; decision times are recorded as 0 (a computer's microseconds
/// are no person's think time), so an agent study is repeatable byte for byte.
pub fn run_agent(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    code: &str,
    participant: usize,
    seed: u64,
) -> Result<RunRecord> {
    let mut r = agent_stream(seed, participant, scenario);
    let id = RunIdentity {
        who: code.to_string(),
        kind: RunKind::Agent,
        seed,
    };
    let mut run = run_mission(truth, scenario, planner, config, &mut r, id)?;
    for s in &mut run.steps {
        s.seconds = 0.0;
    }
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lattice_reference_has_190_distinct_cells_spanning_the_paper_grid() {
        let g = Grid::paper();
        let cells = lattice_cells(&g, 190).unwrap();
        assert_eq!(cells.len(), 190);
        let mut sorted = cells.clone();
        sorted.sort_by_key(|c| (c.row, c.col));
        sorted.dedup();
        assert_eq!(sorted.len(), 190, "distinct");
        let cols: std::collections::BTreeSet<usize> = cells.iter().map(|c| c.col).collect();
        let rows: std::collections::BTreeSet<usize> = cells.iter().map(|c| c.row).collect();
        assert_eq!((cols.len(), rows.len()), (19, 10));
        assert_eq!((cols.first(), cols.last()), (Some(&0), Some(&40)));
        assert_eq!((rows.first(), rows.last()), (Some(&0), Some(&20)));
        assert!(lattice_cells(&g, 191).is_err(), "191 is prime and 191 > 41");
        let field = Field::new(g, (0..g.len()).map(|i| i as f64).collect()).unwrap();
        let run = lattice_run(&field, 3, 190, 1).unwrap();
        assert!(run.waypoints.is_empty());
        assert!(run.samples.iter().all(|s| s.value == field.at(s.cell)));
    }
    use crate::Grid;
    use crate::planner::{PlannerKind, PlannerOpts};

    fn smooth() -> Field {
        let g = Grid::paper();
        let v = g
            .cells()
            .map(|c| {
                let [x, y] = g.xy_m(c);
                10.0 + 5.0 * (x / 60.0).sin() * (y / 45.0).cos()
            })
            .collect();
        Field::new(g, v).unwrap()
    }

    #[test]
    fn gp_planner_mission_follows_the_paper_rules() {
        let truth = smooth();
        let opts = PlannerOpts::default();
        let mut p = PlannerKind::Entropy.build(&opts);
        let run = run_planner(&truth, 3, p.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(run.samples.len(), 190);
        assert!(run.steps.len() <= 40);
        assert_eq!(run.start, truth.grid().top_left());
        assert_eq!(run.samples[0].cell, run.start);
        // First waypoint: no data, so random and no fit; every later one from a fit.
        assert!(run.steps[0].fit.is_none());
        assert!(
            run.steps[1..]
                .iter()
                .all(|s| s.fit.as_ref().is_some_and(|f| f.evaluations > 0))
        );
        let last = run.steps.last().unwrap();
        assert_eq!(last.samples_after, 190);
        let total: usize = run.steps.iter().map(|s| s.revealed).sum();
        assert_eq!(total, 190);
        for s in &run.samples {
            assert_eq!(s.value, truth.at(s.cell));
        }
        // Paired first waypoint across planners, and a repeatable run.
        let mut r = PlannerKind::Random.build(&opts);
        let rr = run_planner(&truth, 3, r.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(rr.waypoints[0], run.waypoints[0]);
        let mut p2 = PlannerKind::Entropy.build(&opts);
        let again = run_planner(&truth, 3, p2.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(again.waypoints, run.waypoints);
        let other = run_planner(
            &truth,
            4,
            PlannerKind::Random.build(&opts).as_mut(),
            MissionConfig::default(),
            9,
        )
        .unwrap();
        assert_ne!(other.waypoints, rr.waypoints);
    }

    #[test]
    fn waypoint_limit_caps_missions() {
        let truth = smooth();
        let cfg = MissionConfig {
            max_waypoints: 3,
            ..MissionConfig::default()
        };
        let mut p = PlannerKind::EntropyMean.build(&PlannerOpts::default());
        let run = run_planner(&truth, 1, p.as_mut(), cfg, 1).unwrap();
        assert_eq!(run.waypoints.len(), 3);
    }

    /// Caught: on seed 18's mixture field 12 the first samples were all background, the
    /// fitted length scale was 13 km, every predictive variance fell below 1/(2 pi e) so
    /// every entropy was negative, and H/max(H) flipped: entropy+mean spent 39 of its 40
    /// waypoints between two sampled cells (7 samples in all).
    #[test]
    fn entropy_mean_keeps_exploring_when_every_entropy_is_negative_seed18_field12() {
        let s = &crate::scenario::paper_scenarios(18, &Grid::paper()).unwrap()[11];
        let mut p = PlannerKind::EntropyMean.build(&PlannerOpts::default());
        let run = run_planner(&s.field, 12, p.as_mut(), MissionConfig::default(), 18).unwrap();
        assert!(
            run.steps.iter().all(|st| st.revealed > 0),
            "{:?}",
            run.waypoints
        );
        assert_eq!(run.samples.len(), 190);
    }
}
