//! Which planner: [`PlannerKind`] names every built-in one (the command line's values, the
//! records' and plans' names), and [`Robot`] is what a robot run follows, a planner or the
//! lattice floor. Names are written here once; everything else parses them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{
    Acquisition, EntropyPlanner, Lawnmower, Mi, Planner, PlannerOpts, RandomPlanner, Refit, Ucb,
    VarianceRate, agents,
};

/// A built-in planner: the paper's, those past it, and the virtual participants (scripted
/// human strategies). Serialised and parsed by its snake_case name (`entropy_mean`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[cfg_attr(feature = "clap", value(rename_all = "snake_case"))]
pub enum PlannerKind {
    /// The paper's maximum-entropy planner.
    Entropy,
    /// The paper's entropy plus alpha times the normalised mean.
    EntropyMean,
    /// The paper's uniformly random waypoints.
    Random,
    /// Back-and-forth rows, no model.
    Lawnmower,
    /// Largest drop in total posterior variance per revealed cell.
    VarianceRate,
    /// `variance_rate` over plans of several waypoints (beam search).
    Lookahead,
    /// Upper confidence bound, mu + beta sd.
    Ucb,
    /// Mutual information between a segment and the rest of the grid.
    Mi,
    /// Virtual participant: covers the area.
    AgentCoverage,
    /// Virtual participant: looks for maxima.
    AgentMaxima,
    /// Virtual participant: follows boundaries.
    AgentBoundaries,
    /// Virtual participant: covers first, then follows boundaries.
    AgentCoverageBoundaries,
}

impl PlannerKind {
    /// Every built-in planner, in table order (the paper's robots first).
    pub const ALL: [PlannerKind; 12] = [
        PlannerKind::Entropy,
        PlannerKind::EntropyMean,
        PlannerKind::Random,
        PlannerKind::Lawnmower,
        PlannerKind::VarianceRate,
        PlannerKind::Lookahead,
        PlannerKind::Ucb,
        PlannerKind::Mi,
        PlannerKind::AgentCoverage,
        PlannerKind::AgentMaxima,
        PlannerKind::AgentBoundaries,
        PlannerKind::AgentCoverageBoundaries,
    ];

    /// The planners of the paper's robot study, in its table order.
    pub const PAPER: [PlannerKind; 3] = [
        PlannerKind::Entropy,
        PlannerKind::EntropyMean,
        PlannerKind::Random,
    ];

    /// The virtual participants' strategies, in the order of the paper's survey: coverage,
    /// find maxima, find boundaries, and coverage then boundaries.
    pub const AGENTS: [PlannerKind; 4] = [
        PlannerKind::AgentCoverage,
        PlannerKind::AgentMaxima,
        PlannerKind::AgentBoundaries,
        PlannerKind::AgentCoverageBoundaries,
    ];

    /// The name in records, tables, plans and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Entropy => "entropy",
            PlannerKind::EntropyMean => "entropy_mean",
            PlannerKind::Random => "random",
            PlannerKind::Lawnmower => "lawnmower",
            PlannerKind::VarianceRate => "variance_rate",
            PlannerKind::Lookahead => "lookahead",
            PlannerKind::Ucb => "ucb",
            PlannerKind::Mi => "mi",
            PlannerKind::AgentCoverage => "agent_coverage",
            PlannerKind::AgentMaxima => "agent_maxima",
            PlannerKind::AgentBoundaries => "agent_boundaries",
            PlannerKind::AgentCoverageBoundaries => "agent_coverage_boundaries",
        }
    }

    /// Whether this is a virtual participant rather than a robot planner.
    pub fn is_agent(self) -> bool {
        Self::AGENTS.contains(&self)
    }

    /// A fresh planner of this kind with `opts` (each kind reads the settings it has).
    pub fn build(self, opts: &PlannerOpts) -> Box<dyn Planner> {
        let refit = || Refit::every(opts.refit_every);
        let gp_planner = |acquisition| {
            let mut p = EntropyPlanner::with_gp(acquisition, opts.gp);
            p.candidates = opts.candidates;
            p.refit = refit();
            Box::new(p)
        };
        match self {
            PlannerKind::Random => Box::new(RandomPlanner),
            PlannerKind::Entropy => gp_planner(Acquisition::Entropy),
            PlannerKind::EntropyMean => gp_planner(Acquisition::EntropyMean {
                alpha: opts.alpha,
                scale: opts.mean_scale,
            }),
            PlannerKind::Lawnmower => Box::new(Lawnmower::default()),
            PlannerKind::VarianceRate => {
                let mut p = VarianceRate::new(opts.gp);
                p.refit = refit();
                p.segment_cap = opts.segment_cap;
                Box::new(p)
            }
            PlannerKind::Lookahead => {
                let mut p = VarianceRate::lookahead(opts.gp, opts.depth, opts.beam);
                p.refit = refit();
                p.segment_cap = opts.segment_cap;
                Box::new(p)
            }
            PlannerKind::Ucb => Box::new(Ucb {
                refit: refit(),
                ..Ucb::new(opts.gp, opts.beta)
            }),
            PlannerKind::Mi => {
                let mut p = Mi::new(opts.gp);
                p.refit = refit();
                Box::new(p)
            }
            PlannerKind::AgentCoverage => Box::new(agents::CoverageAgent::default()),
            PlannerKind::AgentMaxima => Box::new(agents::MaximaAgent::default()),
            PlannerKind::AgentBoundaries => Box::new(agents::BoundaryAgent),
            PlannerKind::AgentCoverageBoundaries => {
                Box::new(agents::CoverageBoundaryAgent::default())
            }
        }
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no built-in planner (nor, for [`Robot`], the lattice floor).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown planner {name:?} (one of {})", known(*.robot))]
pub struct UnknownPlanner {
    /// The name given.
    pub name: String,
    /// Whether `lattice` would have been accepted (a robot, not only a planner).
    pub robot: bool,
}

fn known(robot: bool) -> String {
    let mut names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
    if robot {
        names.push(Robot::LATTICE_NAME);
        names.push("exec:CMD");
    }
    names.join(", ")
}

impl FromStr for PlannerKind {
    type Err = UnknownPlanner;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownPlanner {
                name: s.to_string(),
                robot: false,
            })
    }
}

/// What a robot run follows: a planner through the mission, the lattice floor (an even
/// spread of the budget's cells, no path; see [`crate::simulate::lattice_run`]), or a
/// planner in another process. Serialised and parsed by name (`mi`, `lattice`,
/// `exec:CMD`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Robot {
    /// A built-in planner.
    Planner(PlannerKind),
    /// The unreachable lattice reference.
    Lattice,
    /// A planner outside Tidepool.
    External(External),
}

/// A planner outside Tidepool, `exec:CMD`: a program that speaks the JSON-lines protocol of
/// the `tidepool-external` crate, which runs it (core names it and does no process I/O).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct External {
    /// The whole name, `exec:` and the command.
    name: String,
}

impl External {
    /// The name's prefix.
    pub const EXEC: &'static str = "exec:";

    /// The shell command line that starts it.
    pub fn command(&self) -> &str {
        &self.name[Self::EXEC.len()..]
    }

    /// `exec:CMD`, its name in records and tables.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl Robot {
    /// The lattice floor's name in records and tables.
    pub const LATTICE_NAME: &'static str = "lattice";

    /// The name in records, tables and plans.
    pub fn name(&self) -> &str {
        match self {
            Robot::Planner(k) => k.name(),
            Robot::Lattice => Self::LATTICE_NAME,
            Robot::External(e) => e.name(),
        }
    }

    /// The built-in planner, when the robot follows one.
    pub fn planner(&self) -> Option<PlannerKind> {
        match self {
            Robot::Planner(k) => Some(*k),
            Robot::Lattice | Robot::External(_) => None,
        }
    }
}

impl From<PlannerKind> for Robot {
    fn from(k: PlannerKind) -> Self {
        Robot::Planner(k)
    }
}

impl fmt::Display for Robot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Robot {
    type Err = UnknownPlanner;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == Self::LATTICE_NAME {
            return Ok(Robot::Lattice);
        }
        if let Some(cmd) = s.strip_prefix(External::EXEC)
            && !cmd.trim().is_empty()
        {
            return Ok(Robot::External(External {
                name: s.to_string(),
            }));
        }
        s.parse::<PlannerKind>()
            .map(Robot::Planner)
            .map_err(|e| UnknownPlanner { robot: true, ..e })
    }
}

impl TryFrom<String> for Robot {
    type Error = UnknownPlanner;

    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<Robot> for String {
    fn from(r: Robot) -> String {
        r.name().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_its_kind_and_matches_the_planners_own_name() {
        for k in PlannerKind::ALL {
            assert_eq!(k.name().parse::<PlannerKind>(), Ok(k));
            assert_eq!(k.build(&PlannerOpts::default()).name(), k.name());
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            let robot: Robot = k.name().parse().unwrap();
            assert_eq!(robot, Robot::Planner(k));
            assert_eq!(serde_json::to_string(&robot).unwrap(), json);
        }
        assert_eq!("lattice".parse::<Robot>(), Ok(Robot::Lattice));
        assert_eq!(
            serde_json::from_str::<Robot>("\"lattice\"").unwrap(),
            Robot::Lattice
        );
    }

    #[test]
    fn an_unknown_name_is_refused_with_the_known_ones() {
        let e = "lattice".parse::<PlannerKind>().unwrap_err();
        assert!(!e.robot);
        let msg = e.to_string();
        assert!(msg.starts_with("unknown planner \"lattice\" (one of entropy, entropy_mean,"));
        assert!(!msg.contains("lattice)"));
        let e = "agent_zigzag".parse::<Robot>().unwrap_err();
        assert_eq!(e.name, "agent_zigzag");
        assert!(
            e.to_string()
                .ends_with("agent_coverage_boundaries, lattice, exec:CMD)")
        );
        assert!(serde_json::from_str::<Robot>("\"Entropy\"").is_err());
    }

    #[test]
    fn an_exec_name_is_a_planner_in_another_process_with_its_command() {
        let r: Robot = "exec:python3 my planner.py --fast".parse().unwrap();
        let Robot::External(e) = &r else {
            panic!("{r:?}")
        };
        assert_eq!(e.command(), "python3 my planner.py --fast");
        assert_eq!(r.name(), "exec:python3 my planner.py --fast");
        assert_eq!(r.planner(), None);
        let json = serde_json::to_string(&r).unwrap();
        assert_eq!(serde_json::from_str::<Robot>(&json).unwrap(), r);
        for empty in ["exec:", "exec:  "] {
            assert!(empty.parse::<Robot>().is_err(), "{empty:?}");
        }
        assert!("exec:x".parse::<PlannerKind>().is_err());
    }

    #[test]
    fn the_agents_are_the_kinds_marked_agent() {
        let agents: Vec<PlannerKind> = PlannerKind::ALL
            .into_iter()
            .filter(|k| k.is_agent())
            .collect();
        assert_eq!(agents, PlannerKind::AGENTS);
        assert!(
            PlannerKind::AGENTS
                .iter()
                .all(|k| k.name().starts_with("agent_"))
        );
    }
}
