//! The Mission: one budgeted sampling run over a true field, driven by ask/tell.

use serde::{Deserialize, Serialize};

use super::route::{Chart, Routes, nearest_water, reach, reachable_water, within};
use crate::{Cell, Error, Field, Grid, Result, Sample};

/// The mission rules of the human study (people in the browser and the agents that rehearse
/// them): 190 revealed cells, at most 1000 waypoints (the paper's people had no limit but
/// the budget; clicks on seen cells cost nothing, so this only bounds what one person can
/// store), start top-left.
pub const HUMAN_RULES: MissionConfig = MissionConfig {
    budget: 190,
    max_waypoints: 1000,
    start: None,
    budget_m: None,
};

/// The rules of a mission: budget of revealed cells, waypoint limit and start cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MissionConfig {
    /// Cells that may be revealed in total (the paper: 190).
    pub budget: usize,
    /// Waypoints that may be set (the paper's robot: 40).
    pub max_waypoints: usize,
    /// Where the vehicle starts; `None` = the grid's top-left cell (the paper). On a
    /// field with land the start is the water cell nearest this one.
    pub start: Option<Cell>,
    /// A budget of track length, metres, besides the cells (`None`: cells only). The leg
    /// that spends it ends at the last cell it reaches; with it, a cell budget above the
    /// water reachable is all of that water.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget_m: Option<f64>,
}

impl MissionConfig {
    /// The budget as the tables name it: `190 cells`, or `5000 m` for a track length.
    pub fn budget_name(&self) -> String {
        match self.budget_m {
            Some(m) => format!("{m} m"),
            None => format!("{} cells", self.budget),
        }
    }
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            budget: 190,
            max_waypoints: 40,
            start: None,
            budget_m: None,
        }
    }
}

/// What one `tell` revealed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reveal {
    /// Newly revealed cells with their true values, in travel order.
    pub samples: Vec<Sample>,
    /// True when the budget ran out before the end of the segment.
    pub truncated: bool,
}

/// A mission in progress: position, what has been seen, and what is left.
#[derive(Debug, Clone)]
pub struct Mission {
    truth: Field,
    state: Progress,
    /// Where each waypoint's leg ends in `track` (the waypoint's own index there).
    leg_ends: Vec<usize>,
    /// Every cell travelled, the start first, revealed or not.
    track: Vec<Cell>,
    finished: bool,
}

/// What a planner (or a person) may look at before choosing the next waypoint: never the truth.
#[derive(Debug, Clone, Copy)]
pub struct MissionView<'a> {
    /// The grid.
    pub grid: &'a Grid,
    /// Where the vehicle may go: land, and the water reachable from the start.
    pub chart: Chart<'a>,
    /// The routes from the current position.
    pub routes: &'a Routes,
    /// The start cell.
    pub start: Cell,
    /// The current position (the last waypoint, or the start).
    pub position: Cell,
    /// Samples so far in collection order.
    pub samples: &'a [Sample],
    /// Revealed flag per cell, in flat-index order.
    pub revealed: &'a [bool],
    /// Waypoints set so far.
    pub waypoints: &'a [Cell],
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// Waypoints that may still be set.
    pub waypoints_left: usize,
    /// Track length that may still be travelled, metres, under a budget in metres.
    pub metres_left: Option<f64>,
}

/// The cells travelling along `path` reveals: those not yet `revealed` (flags in
/// flat-index order), in travel order, at most `budget_left` of them; and whether the budget
/// cut the path short. The one place the budget meets the path rule, shared by
/// [`Mission::tell`] and the planners that look ahead ([`MissionView::would_reveal`]).
pub fn newly_revealed(
    grid: &Grid,
    revealed: &[bool],
    budget_left: usize,
    path: &[Cell],
) -> (Vec<Cell>, bool) {
    let mut out = Vec::new();
    for &cell in path {
        if revealed[grid.index(cell)] {
            continue;
        }
        if out.len() == budget_left {
            return (out, true);
        }
        out.push(cell);
    }
    (out, false)
}

impl MissionView<'_> {
    /// The cells setting `waypoint` next would reveal, in travel order (by the path rule and
    /// the budget left), without changing anything; none for a cell that cannot be visited.
    pub fn would_reveal(&self, waypoint: Cell) -> Vec<Cell> {
        match self.route(waypoint) {
            Some(path) => {
                let reached = reach(self.grid, &path, self.metres_left);
                newly_revealed(self.grid, self.revealed, self.budget_left, &path[..reached]).0
            }
            None => Vec::new(),
        }
    }

    /// The cells travelled from the position to `waypoint` (see [`Routes::route`]), `None`
    /// when it is off the grid, land, or cannot be reached.
    pub fn route(&self, waypoint: Cell) -> Option<Vec<Cell>> {
        self.routes.route(&self.chart, waypoint)
    }

    /// True when `cell` may be the next waypoint's target: on the grid, water, reachable.
    pub fn can_visit(&self, cell: Cell) -> bool {
        self.chart.can_visit(cell)
    }

    /// The cell a planner from outside chose, `(col, row)`, if it may be the next waypoint;
    /// otherwise why not (off the grid, land or unreachable water), for its error.
    pub fn check_choice(&self, col: i64, row: i64) -> std::result::Result<Cell, String> {
        let grid = self.grid;
        let Some(cell) = grid.checked_cell(col, row) else {
            return Err(format!(
                "chose (col {col}, row {row}), off the {} x {} grid",
                grid.cols(),
                grid.rows()
            ));
        };
        if !self.can_visit(cell) {
            return Err(format!(
                "chose {cell}, land or water not reachable from the start"
            ));
        }
        Ok(cell)
    }
}

/// What a mission has done so far, whoever senses (the simulated [`Mission`] reading its
/// field, or a vehicle's log, [`super::VehicleMission`]): the rules, the start (the water
/// cell nearest the configured one), the water reachable from it, the position and the
/// routes from it, the samples and the waypoints. The one place a [`MissionView`] is made.
#[derive(Debug, Clone)]
pub(super) struct Progress {
    pub config: MissionConfig,
    /// The water reachable from the start, flat-index flags; empty without land.
    pub reachable: Vec<bool>,
    /// The routes from the current position.
    pub routes: Routes,
    pub start: Cell,
    pub position: Cell,
    /// Revealed flag per cell, flat-index order.
    pub revealed: Vec<bool>,
    pub samples: Vec<Sample>,
    pub waypoints: Vec<Cell>,
    /// Track length travelled, metres.
    pub travelled_m: f64,
}

impl Progress {
    /// The start of a mission over `area` under `config`, after checking the rules against it.
    pub fn new(area: &Field, mut config: MissionConfig) -> Result<Progress> {
        let grid = area.grid();
        if let Some(m) = config.budget_m
            && !(m.is_finite() && m > 0.0)
        {
            return Err(Error::invalid(
                "budget_m",
                format!("{m} m: must be above 0"),
            ));
        }
        let wanted = config.start.unwrap_or_else(|| grid.top_left());
        if grid.len() < 2 {
            return Err(Error::invalid("grid", "a mission needs at least 2 cells"));
        }
        if !grid.contains(wanted) {
            return Err(Error::invalid("start", format!("{wanted} is off the grid")));
        }
        // A field with land has water (Field::with_land checks).
        let start = match area.land() {
            None => wanted,
            Some(land) => nearest_water(grid, land, wanted).unwrap_or(wanted),
        };
        let reachable = reachable_water(area, start);
        let cells = match area.land() {
            None => grid.len(),
            Some(_) => reachable.iter().filter(|&&r| r).count(),
        };
        if config.budget_m.is_some() {
            config.budget = config.budget.min(cells);
        }
        if config.budget == 0 || config.budget > cells {
            let what = if area.land().is_some() {
                format!(" (the water cells reachable from the start {start})")
            } else {
                String::new()
            };
            return Err(Error::invalid(
                "budget",
                format!("{} is not in 1..={cells}{what}", config.budget),
            ));
        }
        if config.max_waypoints == 0 {
            return Err(Error::invalid("max_waypoints", "must be at least 1"));
        }
        let routes = Chart::of(area, &reachable).routes_from(start);
        Ok(Progress {
            config,
            reachable,
            routes,
            start,
            position: start,
            revealed: vec![false; grid.len()],
            samples: Vec::with_capacity(config.budget),
            waypoints: Vec::new(),
            travelled_m: 0.0,
        })
    }

    /// Track length left under a budget in metres.
    pub fn metres_left(&self) -> Option<f64> {
        self.config
            .budget_m
            .map(|b| (b - self.travelled_m).max(0.0))
    }

    /// True when a budget in metres is spent: less is left than the step to a neighbour.
    pub fn out_of_metres(&self, grid: &crate::Grid) -> bool {
        super::route::out_of_metres(grid, self.metres_left())
    }

    /// Where the vehicle may go on `area` (the mission's own).
    pub fn chart<'a>(&'a self, area: &'a Field) -> Chart<'a> {
        Chart::of(area, &self.reachable)
    }

    /// Cells that may still be revealed.
    pub fn budget_left(&self) -> usize {
        self.config.budget - self.samples.len()
    }

    /// What may be seen now, on `area` (the mission's own).
    pub fn view<'a>(&'a self, area: &'a Field) -> MissionView<'a> {
        MissionView {
            grid: area.grid(),
            chart: self.chart(area),
            routes: &self.routes,
            start: self.start,
            position: self.position,
            samples: &self.samples,
            revealed: &self.revealed,
            waypoints: &self.waypoints,
            budget_left: self.budget_left(),
            waypoints_left: self.config.max_waypoints - self.waypoints.len(),
            metres_left: self.metres_left(),
        }
    }

    /// The cells travelled from the position to `waypoint` ([`Routes::route`]); errors for a
    /// cell off the grid, on land, or cut off from the start by land.
    pub fn leg(&self, area: &Field, waypoint: Cell) -> Result<Vec<Cell>> {
        if !area.grid().contains(waypoint) {
            return Err(Error::invalid(
                "waypoint",
                format!("{waypoint} is off the grid"),
            ));
        }
        if area.is_land(waypoint) {
            return Err(Error::invalid("waypoint", format!("{waypoint} is land")));
        }
        self.routes
            .route(&self.chart(area), waypoint)
            .ok_or_else(|| {
                Error::invalid(
                    "waypoint",
                    format!(
                        "{waypoint} cannot be reached over water from the start {}",
                        self.start
                    ),
                )
            })
    }

    /// Travels along `path` as far as a budget in metres allows: adds the distance to the
    /// track length (all of the budget when the leg is cut) and returns the leading cells
    /// reached and, for a cut leg, the distance to the last of them.
    pub fn travel(&mut self, grid: &crate::Grid, path: &[Cell]) -> (usize, Option<f64>) {
        let left = self.metres_left();
        let (reached, along) = within(grid, path, left);
        let cut = reached < path.len();
        self.travelled_m = match (cut, self.config.budget_m) {
            (true, Some(b)) => b,
            _ => self.travelled_m + along,
        };
        (reached, (cut && left.is_some()).then_some(along))
    }

    /// Moves to `cell` and makes the routes from it.
    pub fn move_to(&mut self, area: &Field, cell: Cell) {
        self.position = cell;
        self.routes = self.chart(area).routes_from(cell);
    }

    /// Reveals `cell` (flat index `i`) with `value`.
    pub fn reveal(&mut self, i: usize, cell: Cell, value: f64) {
        self.revealed[i] = true;
        self.samples.push(Sample { cell, value });
    }
}

impl Mission {
    /// A new mission over `truth`; checks the configuration against its grid.
    pub fn new(truth: Field, config: MissionConfig) -> Result<Self> {
        let state = Progress::new(&truth, config)?;
        Ok(Mission {
            track: vec![state.start],
            state,
            truth,
            leg_ends: Vec::new(),
            finished: false,
        })
    }

    /// The mission's rules.
    pub fn config(&self) -> &MissionConfig {
        &self.state.config
    }

    /// The grid of the field being sampled.
    pub fn grid(&self) -> &Grid {
        self.truth.grid()
    }

    /// What may be seen now.
    pub fn view(&self) -> MissionView<'_> {
        self.state.view(&self.truth)
    }

    /// Where the vehicle may go.
    pub fn chart(&self) -> Chart<'_> {
        self.state.chart(&self.truth)
    }

    /// Cells that may still be revealed.
    pub fn budget_left(&self) -> usize {
        self.state.budget_left()
    }

    /// Samples so far, in collection order.
    pub fn samples(&self) -> &[Sample] {
        &self.state.samples
    }

    /// Waypoints set so far.
    pub fn waypoints(&self) -> &[Cell] {
        &self.state.waypoints
    }

    /// Every cell travelled so far, the start first: the segments, and the paths round land
    /// (what a map of the mission draws).
    pub fn track(&self) -> &[Cell] {
        &self.track
    }

    /// The cells travelled to waypoint `k` (0-based), from the cell before it, both ends
    /// included; empty for a waypoint not set.
    pub fn leg(&self, k: usize) -> &[Cell] {
        match self.leg_ends.get(k) {
            Some(&end) => {
                let from = if k == 0 { 0 } else { self.leg_ends[k - 1] };
                &self.track[from..=end]
            }
            None => &[],
        }
    }

    /// The current position.
    pub fn position(&self) -> Cell {
        self.state.position
    }

    /// The start cell.
    pub fn start(&self) -> Cell {
        self.state.start
    }

    /// Track length travelled so far, metres (each leg's, see [`super::along_m`]).
    pub fn travelled_m(&self) -> f64 {
        self.state.travelled_m
    }

    /// True once the budget (cells, or metres) or the waypoint limit is used up, or
    /// [`Mission::finish`] was called.
    pub fn is_done(&self) -> bool {
        self.finished
            || self.budget_left() == 0
            || self.state.waypoints.len() >= self.state.config.max_waypoints
            || self.state.out_of_metres(self.truth.grid())
    }

    /// Ends the mission early (a participant pressing "finish").
    pub fn finish(&mut self) {
        self.finished = true;
    }

    /// Travels to `waypoint` (the straight segment, or round land by the shortest path over
    /// water), revealing the cells not seen before, until the budget runs out. Errors (and
    /// changes nothing) for a cell off the grid, on land or cut off from the start by land,
    /// or a mission that is done.
    pub fn tell(&mut self, waypoint: Cell) -> Result<Reveal> {
        let path = self.state.leg(&self.truth, waypoint)?;
        if self.is_done() {
            return Err(Error::invalid("waypoint", "the mission is finished"));
        }
        let grid = *self.truth.grid();
        let (reached, stop) = self.state.travel(&grid, &path);
        let cut = stop.is_some();
        let path = &path[..reached];
        let (cells, truncated) =
            newly_revealed(&grid, &self.state.revealed, self.budget_left(), path);
        let mut revealed = Vec::with_capacity(cells.len());
        for cell in cells {
            let i = self.truth.grid().index(cell);
            let value = self.truth.values()[i];
            self.state.reveal(i, cell, value);
            revealed.push(Sample { cell, value });
        }
        // A leg cut by a budget in metres stops at the last cell reached.
        self.state.move_to(&self.truth, path[path.len() - 1]);
        self.state.waypoints.push(waypoint);
        self.track.extend_from_slice(&path[1..]);
        self.leg_ends.push(self.track.len() - 1);
        Ok(Reveal {
            samples: revealed,
            truncated: truncated || cut,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ramp() -> Field {
        let g = Grid::paper();
        Field::new(g, (0..g.len()).map(|i| i as f64).collect()).unwrap()
    }

    #[test]
    fn first_segment_reveals_start_and_vertical_segments_spend_budget() {
        let mut m = Mission::new(ramp(), MissionConfig::default()).unwrap();
        let r = m.tell(Cell::new(0, 10)).unwrap();
        assert_eq!(r.samples.len(), 11);
        assert_eq!(r.samples[0].cell, Cell::new(0, 20));
        assert_eq!(m.budget_left(), 179);
        // Going back over seen cells costs nothing.
        let r = m.tell(Cell::new(0, 20)).unwrap();
        assert!(r.samples.is_empty());
        assert_eq!(m.budget_left(), 179);
        // Horizontal and diagonal segments spend too.
        assert_eq!(m.tell(Cell::new(5, 20)).unwrap().samples.len(), 5);
        assert_eq!(m.tell(Cell::new(10, 15)).unwrap().samples.len(), 5);
        assert_eq!(m.samples()[11].value, ramp().at(Cell::new(1, 20)));
    }

    #[test]
    fn budget_stops_mid_segment_and_then_refuses() {
        let cfg = MissionConfig {
            budget: 30,
            ..MissionConfig::default()
        };
        let mut m = Mission::new(ramp(), cfg).unwrap();
        let r = m.tell(Cell::new(40, 20)).unwrap();
        assert_eq!(r.samples.len(), 30);
        assert!(r.truncated);
        assert!(m.is_done());
        assert!(m.tell(Cell::new(0, 0)).is_err());
        assert_eq!(m.samples().len(), 30);
    }

    #[test]
    fn off_grid_waypoint_is_an_error_and_changes_nothing() {
        let mut m = Mission::new(ramp(), MissionConfig::default()).unwrap();
        let e = m.tell(Cell::new(41, 0)).unwrap_err();
        assert!(e.to_string().contains("off the grid"), "{e}");
        assert!(m.waypoints().is_empty());
        assert_eq!(m.budget_left(), 190);
    }

    #[test]
    fn a_budget_in_metres_adds_the_legs_and_stops_the_last_at_the_last_cell_within_reach() {
        let cfg = MissionConfig {
            budget: usize::MAX,
            budget_m: Some(345.0),
            ..MissionConfig::default()
        };
        let mut m = Mission::new(ramp(), cfg).unwrap();
        assert_eq!(m.config().budget, 861, "the cell budget is all the water");
        m.tell(Cell::new(0, 10)).unwrap();
        assert_eq!(m.travelled_m(), 100.0);
        m.tell(Cell::new(3, 6)).unwrap();
        assert!(
            (m.travelled_m() - 150.0).abs() < 1e-9,
            "{}",
            m.travelled_m()
        );
        assert_eq!(m.view().metres_left, Some(195.0));
        // 195 m left of a 300 m leg east: 19 more cells (190 m), then the budget is spent.
        assert_eq!(m.view().would_reveal(Cell::new(33, 6)).len(), 19);
        let r = m.tell(Cell::new(33, 6)).unwrap();
        assert_eq!(r.samples.len(), 19);
        assert!(r.truncated);
        assert_eq!(m.position(), Cell::new(22, 6));
        assert_eq!(m.travelled_m(), 345.0);
        assert!(m.is_done());
        assert_eq!(m.samples().len(), 11 + 4 + 19);
        let bad = MissionConfig {
            budget_m: Some(-1.0),
            ..MissionConfig::default()
        };
        assert!(Mission::new(ramp(), bad).is_err());
    }

    #[test]
    fn waypoint_limit_ends_the_mission() {
        let cfg = MissionConfig {
            max_waypoints: 2,
            ..MissionConfig::default()
        };
        let mut m = Mission::new(ramp(), cfg).unwrap();
        m.tell(Cell::new(1, 20)).unwrap();
        m.tell(Cell::new(2, 20)).unwrap();
        assert!(m.is_done());
        assert!(m.tell(Cell::new(3, 20)).is_err());
    }

    proptest! {
        #[test]
        fn budget_never_exceeded_and_no_cell_twice(
            wps in proptest::collection::vec((0usize..41, 0usize..21), 1..60),
            budget in 1usize..300,
        ) {
            let cfg = MissionConfig { budget, max_waypoints: 40, start: None, budget_m: None };
            let mut m = Mission::new(ramp(), cfg).unwrap();
            for (c, r) in wps {
                if m.is_done() { break; }
                let before = m.samples().len();
                let rev = m.tell(Cell::new(c, r)).unwrap();
                prop_assert_eq!(m.samples().len(), before + rev.samples.len());
            }
            prop_assert!(m.samples().len() <= budget);
            let mut cells: Vec<_> = m.samples().iter().map(|s| s.cell).collect();
            cells.sort();
            cells.dedup();
            prop_assert_eq!(cells.len(), m.samples().len());
            let flagged = m.view().revealed.iter().filter(|&&b| b).count();
            prop_assert_eq!(flagged, m.samples().len());
        }
    }
}
