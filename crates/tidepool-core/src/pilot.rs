//! A planner in a vehicle's loop: batches of logged rows in, the next waypoint out, under the
//! same planner code, random stream and budget rules as a simulated run
//! ([`crate::simulate::run_planner`]). Deterministic: the same batches give the same
//! waypoints, so a mission's state is its batches (a restart, or a replay of a logged
//! mission, feeds them again).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::path::{Fix, Logged, MissionConfig, VehicleMission};
use crate::planner::{Planner, PlannerOpts, Robot};
use crate::record::{RunKind, RunRecord, StepRecord};
use crate::rng::{self, Rng};
use crate::{Cell, Error, Field, Result};

/// How a vehicle mission is planned: everything but the area and the batches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotSetup {
    /// The area's scenario number (its random stream, as `simulate`'s).
    pub scenario: usize,
    /// The planner choosing the waypoints: a built-in one or one in another process
    /// (`exec:CMD`); not the lattice, which has no path.
    pub planner: Robot,
    /// Its settings.
    pub opts: PlannerOpts,
    /// Budget of revealed cells, waypoint limit, start.
    pub mission: MissionConfig,
    /// Master seed of the planner's random stream.
    pub seed: u64,
    /// The fastest the vehicle moves, m/s: rows farther apart than that are refused.
    pub max_speed_m_s: f64,
}

/// The answer to one batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Answer {
    /// Batches applied so far, this one included (1-based: this batch's number).
    pub batch: usize,
    /// What the batch's rows did.
    pub logged: Logged,
    /// Samples (revealed cells) so far.
    pub samples: usize,
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// The next waypoint (1-based step, cell), `None` when no waypoint is left to set.
    pub next: Option<(usize, Cell)>,
    /// Under a budget in metres, when the leg to it would spend the budget: the metres
    /// after which the vehicle stops on its way there (at the last cell within reach).
    pub stop_after_m: Option<f64>,
    /// True when the mission is over: budget spent, or the last waypoint's leg logged.
    pub done: bool,
}

/// A vehicle mission with its planner.
pub struct Pilot {
    setup: PilotSetup,
    mission: VehicleMission,
    planner: Box<dyn Planner>,
    rng: Rng,
    steps: Vec<StepRecord>,
    batches: usize,
}

impl Pilot {
    /// A new mission over `area` (grid and land) planned by the built-in planner `setup`
    /// names; a planner from outside (`exec:`) is built by its runner and given to
    /// [`Pilot::with_planner`].
    pub fn new(area: &Field, setup: PilotSetup) -> Result<Self> {
        let planner = setup.planner.build_built_in(&setup.opts)?;
        Self::with_planner(area, setup, planner)
    }

    /// A new mission over `area` planned as `setup` says, by `planner` (the planner `setup`
    /// names, built by its caller: a planner in another process, say).
    pub fn with_planner(
        area: &Field,
        setup: PilotSetup,
        planner: Box<dyn Planner>,
    ) -> Result<Self> {
        if setup.planner == Robot::Lattice {
            return Err(Error::invalid(
                "planner",
                "lattice: the lattice floor has no path for a vehicle to follow",
            ));
        }
        let mission = VehicleMission::new(area, setup.mission, setup.max_speed_m_s)?;
        Ok(Pilot {
            planner,
            rng: rng::stream(setup.seed, "mission", setup.scenario as u64),
            setup,
            mission,
            steps: Vec::new(),
            batches: 0,
        })
    }

    /// The setup.
    pub fn setup(&self) -> &PilotSetup {
        &self.setup
    }

    /// The mission so far.
    pub fn mission(&self) -> &VehicleMission {
        &self.mission
    }

    /// Batches applied.
    pub fn batches(&self) -> usize {
        self.batches
    }

    /// The waypoint sent whose leg has not been reported yet, if any.
    pub fn waiting(&self) -> Option<Cell> {
        let m = &self.mission;
        (!m.is_done() && !m.leg_logged())
            .then(|| m.waypoints().last().copied())
            .flatten()
    }

    /// Checks a batch without applying it (see [`VehicleMission::check`]).
    pub fn check(&self, rows: &[Fix]) -> Result<()> {
        self.check_with(rows, &|i, m| Error::invalid(&format!("samples[{i}]"), m))
    }

    /// [`Pilot::check`] with errors made by `error` (see [`VehicleMission::check_with`]).
    pub fn check_with(&self, rows: &[Fix], error: &dyn Fn(usize, String) -> Error) -> Result<()> {
        if self.mission.is_done() {
            return Err(Error::invalid("samples", "the mission is finished"));
        }
        self.mission.check_with(rows, error)
    }

    /// Applies a batch: the rows the vehicle logged since the last answer (none for the
    /// first, at the start), then the planner's next waypoint. A batch that fails
    /// [`Pilot::check`] changes nothing; an error of the planner after the rows were
    /// logged leaves the mission to be rebuilt from its batches.
    pub fn step(&mut self, rows: &[Fix]) -> Result<Answer> {
        self.check(rows)?;
        let logged = self.mission.log(rows)?;
        self.batches += 1;
        let samples = self.mission.samples().len();
        if let Some(s) = self.steps.last_mut() {
            s.revealed += logged.new_cells.len();
            s.samples_after = samples;
            s.truncated |= logged.over_budget > 0;
        }
        let mut next = None;
        let mut stop_after_m = None;
        if !self.mission.waypoints_spent() {
            let t0 = Instant::now();
            let decision = self
                .planner
                .next_waypoint(&self.mission.view(), &mut self.rng)?;
            let seconds = t0.elapsed().as_secs_f64();
            let waypoint = decision.waypoint;
            stop_after_m = self.mission.set_waypoint(waypoint)?;
            self.steps.push(StepRecord {
                waypoint,
                revealed: 0,
                samples_after: samples,
                truncated: stop_after_m.is_some(),
                fit: decision.fit,
                note: decision.note,
                seconds,
                suggestion: decision.suggestion,
            });
            next = Some((self.steps.len(), waypoint));
        }
        Ok(Answer {
            batch: self.batches,
            logged,
            samples,
            budget_left: self.mission.budget_left(),
            next,
            stop_after_m,
            done: self.mission.is_done(),
        })
    }

    /// The run so far as a run record, like `simulate`'s: each step's revealed cells are
    /// those of the batch that reported its leg (0 for a waypoint not yet reported).
    pub fn run_record(&self) -> RunRecord {
        let agent = self.setup.planner.planner().is_some_and(|k| k.is_agent());
        let built_in = self.setup.planner.planner().is_some();
        RunRecord {
            scenario: self.setup.scenario,
            who: self.setup.planner.name().to_string(),
            kind: if agent {
                RunKind::Agent
            } else {
                RunKind::Robot
            },
            seed: self.setup.seed,
            start: self.mission.start(),
            waypoints: self.mission.waypoints().to_vec(),
            samples: self.mission.samples().to_vec(),
            steps: self.steps.clone(),
            planner: (built_in && !agent).then(|| self.setup.opts.clone()),
            measured: true,
            rules: Some(*self.mission.config()),
            travelled_m: Some(self.mission.travelled_m()),
            external: self.planner.external(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Grid;
    use crate::path::MissionView;
    use crate::planner::PlannerKind;
    use crate::planner::PlannerOpts;
    use crate::simulate::run_robot;

    fn field() -> Field {
        let g = Grid::paper();
        let values = g
            .cells()
            .map(|c| ((c.col as f64) / 6.0).sin() * 4.0 + (c.row as f64 / 5.0).cos() * 3.0)
            .collect();
        Field::new(g, values).unwrap()
    }

    fn setup(planner: PlannerKind) -> PilotSetup {
        PilotSetup {
            scenario: 3,
            planner: planner.into(),
            opts: PlannerOpts::default(),
            mission: MissionConfig {
                budget: 60,
                max_waypoints: 12,
                start: None,
                budget_m: None,
            },
            seed: 7,
            max_speed_m_s: 2.0,
        }
    }

    /// Rows on the centres of the route from the position to `w`, 5 s apart, the true values.
    fn leg(truth: &Field, view: &MissionView<'_>, w: Cell, t: &mut f64) -> Vec<Fix> {
        let g = truth.grid();
        let path = view.route(w).unwrap();
        // The leg's first cell is where the vehicle is: logged already, but at the start.
        let skip = usize::from(!view.samples.is_empty());
        path[skip.min(path.len() - 1)..]
            .iter()
            .map(|&c| {
                *t += 5.0;
                let [lon, lat] = g.lonlat(c);
                Fix {
                    t: *t,
                    lon,
                    lat,
                    value: truth.at(c),
                }
            })
            .collect()
    }

    /// The pilot's run of `s` with a vehicle on the cell centres, and simulate's.
    fn both(truth: &Field, s: PilotSetup) -> (RunRecord, RunRecord) {
        let sim = run_robot(
            s.planner.clone(),
            &s.opts,
            truth,
            s.scenario,
            s.mission,
            s.seed,
            Robot::build_built_in,
        )
        .unwrap();
        let mut p = Pilot::new(truth, s).unwrap();
        let mut t = 0.0;
        let mut a = p.step(&[]).unwrap();
        while let Some((_, w)) = a.next {
            let mut rows = leg(truth, &p.mission().view(), w, &mut t);
            if let Some(m) = a.stop_after_m {
                // The vehicle stops where the metres run out: the cells within reach.
                let g = truth.grid();
                let path = p.mission().view().route(w).unwrap();
                let (reached, _) = crate::path::within(g, &path, Some(m));
                let skip = path.len() - rows.len();
                rows.truncate(reached - skip);
            }
            a = p.step(&rows).unwrap();
        }
        assert!(a.done);
        (p.run_record(), sim)
    }

    fn counts(r: &RunRecord) -> Vec<(usize, usize, bool)> {
        r.steps
            .iter()
            .map(|s| (s.revealed, s.samples_after, s.truncated))
            .collect()
    }

    #[test]
    fn on_the_centres_without_noise_a_pilot_run_equals_the_simulated_run() {
        let truth = field();
        for kind in [PlannerKind::Mi, PlannerKind::Lawnmower, PlannerKind::Random] {
            let (run, sim) = both(&truth, setup(kind));
            assert_eq!(run.waypoints, sim.waypoints, "{kind}");
            assert_eq!(run.samples, sim.samples, "{kind}");
            assert_eq!(counts(&run), counts(&sim), "{kind}");
            assert_eq!(run.travelled_m, sim.travelled_m, "{kind}");
        }
    }

    #[test]
    fn under_a_budget_in_metres_the_pilot_stops_where_simulate_stops() {
        let truth = field();
        let mut cut = 0;
        for kind in [PlannerKind::VarianceRate, PlannerKind::Lawnmower] {
            for budget_m in [255.0, 333.3, 412.5, 517.0] {
                let mut s = setup(kind);
                s.mission.budget = usize::MAX;
                s.mission.budget_m = Some(budget_m);
                let (run, sim) = both(&truth, s);
                assert_eq!(run.rules.unwrap().budget, 861);
                assert_eq!(run.waypoints, sim.waypoints, "{kind} {budget_m}");
                assert_eq!(run.samples, sim.samples, "{kind} {budget_m}");
                assert_eq!(counts(&run), counts(&sim), "{kind} {budget_m}");
                assert_eq!(run.travelled_m, sim.travelled_m, "{kind} {budget_m}");
                // Spent: less than a step (10 m) of it left, or all of it by a leg cut short.
                let t = sim.travelled_m.unwrap();
                assert!(t <= budget_m && budget_m - t < 10.0, "{kind}: {t}");
                cut += usize::from(sim.steps.last().unwrap().truncated && t == budget_m);
            }
        }
        assert!(cut > 0, "some last leg was cut by the metres");
    }

    #[test]
    fn a_refused_batch_changes_nothing_and_the_same_batches_give_the_same_waypoints() {
        let truth = field();
        let mut p = Pilot::new(&truth, setup(PlannerKind::Entropy)).unwrap();
        let mut q = Pilot::new(&truth, setup(PlannerKind::Entropy)).unwrap();
        let mut t = 0.0;
        let mut a = p.step(&[]).unwrap();
        q.step(&[]).unwrap();
        for _ in 0..3 {
            let (_, w) = a.next.unwrap();
            let rows = leg(&truth, &p.mission().view(), w, &mut t);
            let mut bad = rows.clone();
            bad.last_mut().unwrap().value = f64::INFINITY;
            let n = rows.len() - 1;
            let e = p.step(&bad).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("invalid samples[{n}]: value")),
                "{e}"
            );
            assert_eq!(p.batches(), q.batches());
            a = p.step(&rows).unwrap();
            let b = q.step(&rows).unwrap();
            assert_eq!(a, b);
        }
    }
}
