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

/// A name that is no built-in planner (nor, for [`Robot`], the lattice floor or a planner
/// from outside), or an outside planner's name written wrong (`problem` says how).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.message())]
pub struct UnknownPlanner {
    /// The name given.
    pub name: String,
    /// Whether `lattice` would have been accepted (a robot, not only a planner).
    pub robot: bool,
    /// What is wrong with an `exec:` or `py:` name.
    pub problem: Option<String>,
}

impl UnknownPlanner {
    fn message(&self) -> String {
        match &self.problem {
            Some(p) => format!("planner {:?}: {p}", self.name),
            None => format!(
                "unknown planner {:?} (one of {})",
                self.name,
                known(self.robot)
            ),
        }
    }
}

fn known(robot: bool) -> String {
    let mut names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
    if robot {
        names.push(Robot::LATTICE_NAME);
        names.push("exec:CMD");
        names.push("py:MODULE:CLASS");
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
                problem: None,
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

/// A planner outside Tidepool: `exec:CMD`, a program that speaks the JSON-lines protocol of
/// the `tidepool-external` crate, or `py:MODULE:CLASS` (optionally followed by a JSON object
/// of keyword options), a Python class served over the same protocol by the `tidepool`
/// Python package. The `tidepool-external` crate runs both (core names them and does no
/// process I/O).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct External {
    /// The whole name, with its prefix.
    name: String,
}

/// What starts a planner from outside.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Launch<'a> {
    /// A shell command line.
    Command(&'a str),
    /// A Python class: `MODULE:CLASS` and the options' JSON text (empty when none).
    Python {
        /// `MODULE:CLASS`.
        class: &'a str,
        /// A JSON object of keyword options, or empty.
        options: &'a str,
    },
}

impl External {
    /// The prefix of a command line.
    pub const EXEC: &'static str = "exec:";
    /// The prefix of a Python class.
    pub const PYTHON: &'static str = "py:";

    /// What starts it.
    pub fn launch(&self) -> Launch<'_> {
        match self.name.strip_prefix(Self::PYTHON) {
            Some(spec) => {
                let at = spec.find('{').unwrap_or(spec.len());
                Launch::Python {
                    class: spec[..at].trim(),
                    options: &spec[at..],
                }
            }
            None => Launch::Command(&self.name[Self::EXEC.len()..]),
        }
    }

    /// `exec:CMD` or `py:MODULE:CLASS`, its name in records and tables.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Checks a `py:` spec: `MODULE:CLASS` (a dotted module path and a class name, Python
    /// identifiers) and, if anything follows, one JSON object.
    fn check_python(spec: &str) -> std::result::Result<(), String> {
        let at = spec.find('{').unwrap_or(spec.len());
        let (class, options) = (spec[..at].trim(), &spec[at..]);
        let ident = |s: &str| {
            s.chars()
                .next()
                .is_some_and(|c| c.is_alphabetic() || c == '_')
                && s.chars().all(|c| c.is_alphanumeric() || c == '_')
        };
        let Some((module, name)) = class.split_once(':') else {
            return Err("expected py:MODULE:CLASS, e.g. py:my_planners:Greedy".into());
        };
        if !module.split('.').all(ident) {
            return Err(format!("{module:?} is not a Python module path"));
        }
        if !ident(name) {
            return Err(format!("{name:?} is not a Python class name"));
        }
        if !options.is_empty() {
            match serde_json::from_str::<serde_json::Value>(options) {
                Ok(serde_json::Value::Object(_)) => {}
                Ok(_) => return Err("the options after the class are not a JSON object".into()),
                Err(e) => return Err(format!("the options after the class: {e}")),
            }
        }
        Ok(())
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

    /// A fresh built-in planner with `opts`; an error for the lattice (no planner) and for a
    /// planner from outside, which `tidepool_external::build_planner` builds.
    pub fn build_built_in(&self, opts: &PlannerOpts) -> crate::Result<Box<dyn Planner>> {
        match self {
            Robot::Planner(k) => Ok(k.build(opts)),
            other => Err(crate::Error::invalid(
                "planner",
                format!(
                    "{other}: not a built-in planner (tidepool-external builds those from outside)"
                ),
            )),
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
        let refused = |problem: String| UnknownPlanner {
            name: s.to_string(),
            robot: true,
            problem: Some(problem),
        };
        if let Some(cmd) = s.strip_prefix(External::EXEC) {
            if cmd.trim().is_empty() {
                return Err(refused("an exec: planner needs a command".into()));
            }
            return Ok(Robot::External(External {
                name: s.to_string(),
            }));
        }
        if let Some(spec) = s.strip_prefix(External::PYTHON) {
            External::check_python(spec).map_err(refused)?;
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
                .ends_with("agent_coverage_boundaries, lattice, exec:CMD, py:MODULE:CLASS)")
        );
        assert!(serde_json::from_str::<Robot>("\"Entropy\"").is_err());
    }

    #[test]
    fn an_exec_name_is_a_planner_in_another_process_with_its_command() {
        let r: Robot = "exec:python3 my planner.py --fast".parse().unwrap();
        let Robot::External(e) = &r else {
            panic!("{r:?}")
        };
        assert_eq!(e.launch(), Launch::Command("python3 my planner.py --fast"));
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
    fn a_py_name_is_a_python_class_with_optional_json_options_and_bad_ones_say_why() {
        let r: Robot = r#"py:lab.planners:Greedy{"radius": 3}"#.parse().unwrap();
        let Robot::External(e) = &r else {
            panic!("{r:?}")
        };
        assert_eq!(
            e.launch(),
            Launch::Python {
                class: "lab.planners:Greedy",
                options: r#"{"radius": 3}"#
            }
        );
        let json = serde_json::to_string(&r).unwrap();
        assert_eq!(serde_json::from_str::<Robot>(&json).unwrap(), r);
        let plain: Robot = "py:mine:P".parse().unwrap();
        let Robot::External(p) = &plain else {
            panic!("{plain:?}")
        };
        assert_eq!(
            p.launch(),
            Launch::Python {
                class: "mine:P",
                options: ""
            }
        );
        for (bad, why) in [
            ("py:mine", "expected py:MODULE:CLASS"),
            ("py:mi ne:P", "is not a Python module path"),
            ("py:mine:P;rm", "is not a Python class name"),
            ("py:mine:P[1]", "is not a Python class name"),
            (r#"py:mine:P{"a": }"#, "the options after the class"),
            ("py:mine:P{}x", "the options after the class"),
        ] {
            let e = bad.parse::<Robot>().unwrap_err();
            assert!(e.to_string().contains(why), "{bad}: {e}");
        }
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
