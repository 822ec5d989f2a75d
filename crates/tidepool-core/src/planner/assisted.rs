//! The assisted condition's one rule: what the assistant suggests in a mission state, and an
//! agent that works with such an assistant. The study server shows [`Assistant::suggest`]'s
//! cell to a person; [`Assisted`] lets a scripted agent take the same suggestion with probability
//! `accept`, so a study with an assisted condition can be rehearsed end to end.

use rand::Rng as _;

use super::{BuildPlanner, Decision, Planner, PlannerKind, PlannerOpts, Robot};
use crate::path::MissionView;
use crate::record::Suggested;
use crate::rng::{Rng, stream};
use crate::{Cell, Result};

/// The random stream of the suggestion for `participant` (their 1-based number in the
/// study) on `scenario` after `clicks` waypoints: the same state always gets the same
/// suggestion, on the server and in a rehearsal.
pub fn assist_stream(participant: u64, scenario: usize, clicks: usize) -> Rng {
    stream(
        participant,
        "assist",
        ((scenario as u64) << 32) | clicks as u64,
    )
}

/// The planner that assists: its name, and how a fresh one is built.
#[derive(Debug, Clone)]
pub struct Assistant {
    /// The planner's name (a built-in planner, `exec:CMD` or `py:MODULE:CLASS`).
    pub robot: Robot,
    /// How a fresh one is built.
    pub build: BuildPlanner,
}

impl Assistant {
    /// A built-in planner as the assistant.
    pub fn built_in(kind: PlannerKind) -> Assistant {
        Assistant {
            robot: Robot::Planner(kind),
            build: Robot::build_built_in,
        }
    }

    /// The next waypoint the assistant (with default options) suggests in `view`, for
    /// `participant` on `scenario`. A fresh planner each time, so the suggestion depends on
    /// the state only, never on what was suggested before.
    pub fn suggest(
        &self,
        view: &MissionView<'_>,
        participant: u64,
        scenario: usize,
    ) -> Result<Cell> {
        let mut planner = (self.build)(&self.robot, &PlannerOpts::default())?;
        let mut rng = assist_stream(participant, scenario, view.waypoints.len());
        Ok(planner.next_waypoint(view, &mut rng)?.waypoint)
    }
}

/// A scripted participant in an assisted condition: at each step it is shown the assistant's
/// suggestion and takes it with probability `accept`; otherwise its own strategy decides.
pub struct Assisted {
    agent: Box<dyn Planner>,
    assistant: Assistant,
    accept: f64,
    participant: u64,
    scenario: usize,
}

impl Assisted {
    /// `agent` working with the planner `assistant`, taking each
    /// suggestion with probability `accept` (0..=1), as participant `participant` (1-based)
    /// on `scenario`.
    pub fn new(
        agent: Box<dyn Planner>,
        assistant: Assistant,
        accept: f64,
        participant: u64,
        scenario: usize,
    ) -> Result<Assisted> {
        if !(0.0..=1.0).contains(&accept) {
            return Err(crate::Error::invalid(
                "accept",
                format!("the acceptance probability {accept} is not in [0, 1]"),
            ));
        }
        Ok(Assisted {
            agent,
            assistant,
            accept,
            participant,
            scenario,
        })
    }
}

impl Planner for Assisted {
    fn name(&self) -> &str {
        self.agent.name()
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let cell = self
            .assistant
            .suggest(view, self.participant, self.scenario)?;
        // The draw comes from the agent's own stream, so the agent's choices stay repeatable.
        if rng.random::<f64>() < self.accept {
            let mut d = Decision::plain(cell);
            d.suggestion = Some(Suggested { cell, taken: true });
            return Ok(d);
        }
        let mut d = self.agent.next_waypoint(view, rng)?;
        d.suggestion = Some(Suggested {
            cell,
            taken: d.waypoint == cell,
        });
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::{Mission, MissionConfig};
    use crate::planner::RandomPlanner;
    use crate::{Field, Grid};

    fn field() -> Field {
        let g = Grid::paper();
        let v = (0..g.len())
            .map(|i| ((i % 41) as f64 / 6.0).sin() + (i / 41) as f64 / 10.0)
            .collect();
        Field::new(g, v).unwrap()
    }

    fn run(accept: f64) -> Vec<Suggested> {
        let rules = MissionConfig {
            budget: 60,
            ..MissionConfig::default()
        };
        let mut m = Mission::new(field(), rules).unwrap();
        // A cheap assistant keeps this test quick in the debug profile too; the rule is the
        // same for every planner (the server's test checks a GP planner's suggestions).
        let assistant = Assistant::built_in(PlannerKind::Random);
        let mut p =
            Assisted::new(Box::new(RandomPlanner), assistant.clone(), accept, 3, 2).unwrap();
        let mut rng = stream(1, "test", 0);
        let mut out = Vec::new();
        while !m.is_done() {
            let want = assistant.suggest(&m.view(), 3, 2).unwrap();
            let d = p.next_waypoint(&m.view(), &mut rng).unwrap();
            let s = d.suggestion.unwrap();
            assert_eq!(s.cell, want, "the suggestion is the server's rule");
            assert_eq!(s.taken, d.waypoint == s.cell);
            m.tell(d.waypoint).unwrap();
            out.push(s);
        }
        out
    }

    #[test]
    fn an_assisted_agent_takes_the_servers_suggestion_with_its_probability() {
        assert!(run(1.0).iter().all(|s| s.taken));
        // A random agent almost never lands on the suggestion by chance.
        let never = run(0.0);
        assert!(never.iter().filter(|s| s.taken).count() <= 1, "{never:?}");
        let half = run(0.5);
        let taken = half.iter().filter(|s| s.taken).count();
        assert!(taken > 0 && taken < half.len(), "{taken} of {}", half.len());
        assert_eq!(half, run(0.5), "repeatable");
    }

    #[test]
    fn a_probability_outside_0_1_is_refused() {
        let e = |r: Result<Assisted>| r.err().unwrap().to_string();
        for bad in [1.5, -0.1, f64::NAN] {
            let mi = Assistant::built_in(PlannerKind::Mi);
            let r = Assisted::new(Box::new(RandomPlanner), mi, bad, 1, 1);
            assert!(e(r).contains("not in [0, 1]"));
        }
    }
}
