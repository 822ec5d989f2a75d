//! A mission at sea: the vehicle's own logged samples (positions and values off the cell
//! centres, with times) instead of a field to read. The same rules as a simulated
//! [`Mission`](super::Mission) (budget of revealed cells, waypoint limit, start, land and the
//! water reachable from the start) and the same [`MissionView`], so the same planners choose
//! the next waypoint.
//!
//! Rows are **binned** as a log is ([`Bins`]): each row goes to the cell whose centre is
//! nearest; a cell's sample is the mean of all its rows so far; cells count against the
//! budget in the order they were first visited, and cells beyond the budget are not samples.

use serde::{Deserialize, Serialize};

use super::mission::Progress;
use super::route::Chart;
use super::{MissionConfig, MissionView};
use crate::{Cell, Error, Field, Grid, Result, Sample};

/// One logged row: when (seconds, any epoch), where (WGS84 degrees) and what was measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fix {
    /// Time, seconds; never going backwards within a mission.
    pub t: f64,
    /// Longitude, degrees east.
    pub lon: f64,
    /// Latitude, degrees north.
    pub lat: f64,
    /// The measured value, in the field's unit.
    pub value: f64,
}

/// Rows binned onto a grid's cells: each cell's running mean and count, and the order in
/// which cells were first visited. The one binning of logs (files and a vehicle's batches).
#[derive(Debug, Clone, PartialEq)]
pub struct Bins {
    mean: Vec<f64>,
    count: Vec<u32>,
    order: Vec<Cell>,
}

impl Bins {
    /// No rows yet on a grid of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Bins {
            mean: vec![0.0; cells],
            count: vec![0; cells],
            order: Vec::new(),
        }
    }

    /// Adds a row of `value` to `cell` (flat index `i`); true on the cell's first row. The
    /// mean is a running one (m += (v - m) / n), so rows of one value keep it exactly.
    pub fn add(&mut self, i: usize, cell: Cell, value: f64) -> bool {
        self.count[i] += 1;
        self.mean[i] += (value - self.mean[i]) / f64::from(self.count[i]);
        let first = self.count[i] == 1;
        if first {
            self.order.push(cell);
        }
        first
    }

    /// The mean of the rows of flat index `i` (0 when it has none).
    pub fn mean(&self, i: usize) -> f64 {
        self.mean[i]
    }

    /// Rows binned to flat index `i`.
    pub fn count(&self, i: usize) -> u32 {
        self.count[i]
    }

    /// Cells in order of first visit.
    pub fn order(&self) -> &[Cell] {
        &self.order
    }
}

/// The message for a position outside `grid`'s area: its point and the span of the centres.
pub(crate) fn outside_area(grid: &Grid, lon: f64, lat: f64) -> String {
    let [w, s] = grid.lonlat(grid.cell(0));
    let [e, n] = grid.lonlat(grid.cell(grid.len() - 1));
    format!(
        "longitude {lon}, latitude {lat} lies outside the area (cell centres from lon {w}, \
         lat {s} to lon {e}, lat {n})"
    )
}

/// What one batch of rows did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Logged {
    /// Rows in the batch.
    pub rows: usize,
    /// Cells the batch revealed (first rows in them), in order; their values are the means
    /// of the batch's rows so far and may move as later rows arrive.
    pub new_cells: Vec<Cell>,
    /// Cells first visited after the budget was spent: logged, not samples.
    pub over_budget: usize,
    /// The farthest any row lay from its cell's centre, in cells.
    pub farthest_cells: f64,
}

/// A mission driven by what a vehicle logged: ask for the next waypoint with
/// [`VehicleMission::view`], tell it where the vehicle went with [`VehicleMission::log`].
#[derive(Debug, Clone)]
pub struct VehicleMission {
    /// The area: its grid and land (its values are never read).
    area: Field,
    state: Progress,
    max_speed_m_s: f64,
    /// Every row's cell, the budget's cells or not.
    bins: Bins,
    /// Index in the samples of each revealed cell.
    slot: Vec<u32>,
    last: Option<Fix>,
    /// True when rows came in after the last waypoint was set (its leg was travelled).
    leg_logged: bool,
    finished: bool,
}

impl VehicleMission {
    /// A mission over `area` (its grid and land) under `config`, for a vehicle that moves at
    /// most `max_speed_m_s` (the check on jumps between rows).
    pub fn new(area: &Field, config: MissionConfig, max_speed_m_s: f64) -> Result<Self> {
        if !(max_speed_m_s.is_finite() && max_speed_m_s > 0.0) {
            return Err(Error::invalid(
                "max_speed",
                format!("{max_speed_m_s} m/s: must be above 0"),
            ));
        }
        let state = Progress::new(area, config)?;
        let n = area.grid().len();
        Ok(VehicleMission {
            area: area.clone(),
            state,
            max_speed_m_s,
            bins: Bins::new(n),
            slot: vec![u32::MAX; n],
            last: None,
            leg_logged: false,
            finished: false,
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        self.area.grid()
    }

    /// The area: grid and land.
    pub fn area(&self) -> &Field {
        &self.area
    }

    /// The mission's rules.
    pub fn config(&self) -> &MissionConfig {
        &self.state.config
    }

    /// Where the vehicle may go.
    pub fn chart(&self) -> Chart<'_> {
        self.state.chart(&self.area)
    }

    /// What a planner may look at: the samples binned so far, the position of the last row.
    pub fn view(&self) -> MissionView<'_> {
        self.state.view(&self.area)
    }

    /// Cells that may still be revealed.
    pub fn budget_left(&self) -> usize {
        self.state.budget_left()
    }

    /// The samples: one per revealed cell, the mean of its rows, in order of first visit.
    pub fn samples(&self) -> &[Sample] {
        &self.state.samples
    }

    /// Waypoints set so far.
    pub fn waypoints(&self) -> &[Cell] {
        &self.state.waypoints
    }

    /// The start cell.
    pub fn start(&self) -> Cell {
        self.state.start
    }

    /// The cell of the last row logged (the start before any).
    pub fn position(&self) -> Cell {
        self.state.position
    }

    /// The last row logged.
    pub fn last_fix(&self) -> Option<Fix> {
        self.last
    }

    /// True once the budget or the waypoint limit is used up (the last waypoint's rows
    /// logged), or [`VehicleMission::finish`] was called.
    pub fn is_done(&self) -> bool {
        self.finished || self.budget_left() == 0 || (self.waypoints_spent() && self.leg_logged)
    }

    /// True when no waypoint may be set: every waypoint set, a budget in metres spent by
    /// the legs sent, or the mission over.
    pub fn waypoints_spent(&self) -> bool {
        self.finished
            || self.budget_left() == 0
            || self.state.waypoints.len() >= self.state.config.max_waypoints
            || self.state.out_of_metres(self.area.grid())
    }

    /// Track length of the legs sent so far, metres (each planned leg from where the vehicle
    /// was, see [`super::along_m`]).
    pub fn travelled_m(&self) -> f64 {
        self.state.travelled_m
    }

    /// True when rows came in after the last waypoint was set (its leg was reported).
    pub fn leg_logged(&self) -> bool {
        self.leg_logged
    }

    /// Ends the mission (the vehicle called home).
    pub fn finish(&mut self) {
        self.finished = true;
    }

    /// Checks `rows` without logging them: every number finite, times never going
    /// backwards (from the last row logged, too), every position inside the area, on water
    /// reachable from the start, and no farther from the row before than the vehicle could
    /// have travelled in between (`max_speed * dt` plus one cell's diagonal, for position
    /// noise). Errors name the row (`samples[i]`, 0-based).
    pub fn check(&self, rows: &[Fix]) -> Result<()> {
        self.check_with(rows, &|i, m| Error::invalid(&format!("samples[{i}]"), m))
    }

    /// [`VehicleMission::check`], each error made by `error` from the row's 0-based index
    /// and the message (a file's line, say).
    pub fn check_with(&self, rows: &[Fix], error: &dyn Fn(usize, String) -> Error) -> Result<()> {
        let grid = self.area.grid();
        let chart = self.chart();
        let slack = grid.dx_m().hypot(grid.dy_m());
        let mut before = self.last;
        for (i, f) in rows.iter().enumerate() {
            let bad = |m: String| Err(error(i, m));
            for (name, v) in [
                ("t", f.t),
                ("lon", f.lon),
                ("lat", f.lat),
                ("value", f.value),
            ] {
                if !v.is_finite() {
                    return bad(format!("{name} is {v}: expected a finite number"));
                }
            }
            let Some((cell, _)) = grid.nearest_cell(f.lon, f.lat) else {
                return bad(outside_area(grid, f.lon, f.lat));
            };
            if self.area.is_land(cell) {
                return bad(format!(
                    "longitude {}, latitude {} is on land (cell {cell})",
                    f.lon, f.lat
                ));
            }
            if !chart.can_visit(cell) {
                return bad(format!(
                    "longitude {}, latitude {} (cell {cell}) is water cut off from the start {}",
                    f.lon, f.lat, self.state.start
                ));
            }
            if let Some(b) = before {
                if f.t < b.t {
                    return bad(format!(
                        "time {} goes backwards (the row before: {})",
                        f.t, b.t
                    ));
                }
                let [c0, r0] = grid.fractional_cell(b.lon, b.lat);
                let [c1, r1] = grid.fractional_cell(f.lon, f.lat);
                let d = ((c1 - c0) * grid.dx_m()).hypot((r1 - r0) * grid.dy_m());
                let most = self.max_speed_m_s * (f.t - b.t) + slack;
                if d > most {
                    return bad(format!(
                        "moved {d:.1} m in {} s from the row before, farther than the vehicle \
                         can ({} m/s, plus {slack:.1} m for position noise)",
                        f.t - b.t,
                        self.max_speed_m_s
                    ));
                }
            }
            before = Some(*f);
        }
        Ok(())
    }

    /// Logs `rows` (after [`VehicleMission::check`]; an error changes nothing): bins them,
    /// reveals the cells first visited while budget is left, and moves the position to the
    /// last row's cell. Errors when the mission is done.
    pub fn log(&mut self, rows: &[Fix]) -> Result<Logged> {
        if self.is_done() {
            return Err(Error::invalid("samples", "the mission is finished"));
        }
        self.check(rows)?;
        let mut out = Logged {
            rows: rows.len(),
            new_cells: Vec::new(),
            over_budget: 0,
            farthest_cells: 0.0,
        };
        for f in rows {
            let grid = self.area.grid();
            // Checked above: inside the area.
            let Some((cell, off)) = grid.nearest_cell(f.lon, f.lat) else {
                continue;
            };
            let i = grid.index(cell);
            out.farthest_cells = out.farthest_cells.max(off);
            let first = self.bins.add(i, cell, f.value);
            if self.state.revealed[i] {
                self.state.samples[self.slot[i] as usize].value = self.bins.mean(i);
            } else if first {
                if self.state.samples.len() < self.state.config.budget {
                    self.slot[i] = self.state.samples.len() as u32;
                    self.state.reveal(i, cell, f.value);
                    out.new_cells.push(cell);
                } else {
                    out.over_budget += 1;
                }
            }
            self.state.position = cell;
            self.last = Some(*f);
        }
        let here = self.state.position;
        self.state.move_to(&self.area, here);
        self.leg_logged = true;
        Ok(out)
    }

    /// Sets the next waypoint; errors (and changes nothing) for a cell off the grid, on land
    /// or cut off from the start, or when no waypoint may be set. Under a budget in metres
    /// a leg longer than what is left spends it: the vehicle is to stop after the metres
    /// returned (`Some`), at the last cell of its route within reach, where a simulated leg
    /// stops.
    pub fn set_waypoint(&mut self, waypoint: Cell) -> Result<Option<f64>> {
        if self.waypoints_spent() {
            return Err(Error::invalid("waypoint", "the mission is finished"));
        }
        let path = self.state.leg(&self.area, waypoint)?;
        // A cut leg: the vehicle stops at the last cell within reach, as a simulated one does.
        let (_, stop) = self.state.travel(self.area.grid(), &path);
        self.state.waypoints.push(waypoint);
        self.leg_logged = false;
        Ok(stop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Mission;

    fn coast() -> Field {
        // 8 x 5 cells of 10 m; land in column 4 but row 0 (a wall with a gap at the south).
        let g = Grid::local(8, 5, [10.0, 10.0], -4.5, 48.3).unwrap();
        let values = (0..g.len()).map(|i| i as f64).collect();
        let land = (0..g.len())
            .map(|i| {
                let c = g.cell(i);
                c.col == 4 && c.row > 0
            })
            .collect();
        Field::with_land(g, values, land).unwrap()
    }

    fn fix(g: &Grid, t: f64, c: f64, r: f64, value: f64) -> Fix {
        let m = g.metric();
        Fix {
            t,
            lon: g.lon0() + c * g.dx_m() / m.lon_deg_m,
            lat: g.lat0() + r * g.dy_m() / m.lat_deg_m,
            value,
        }
    }

    fn config(budget: usize) -> MissionConfig {
        MissionConfig {
            budget,
            max_waypoints: 10,
            start: Some(Cell::new(0, 0)),
            budget_m: None,
        }
    }

    #[test]
    fn rows_off_the_centres_make_one_sample_per_cell_the_mean_of_its_rows() {
        let f = coast();
        let g = *f.grid();
        let mut m = VehicleMission::new(&f, config(10), 2.0).unwrap();
        let rows = [
            fix(&g, 0.0, 0.1, 0.2, 1.0),
            fix(&g, 1.0, 0.3, -0.1, 3.0),
            fix(&g, 5.0, 1.2, 0.4, 7.0),
            fix(&g, 6.0, 0.6, 0.1, 20.0), // back in cell (1, 0)
        ];
        let logged = m.log(&rows).unwrap();
        assert_eq!(logged.new_cells, vec![Cell::new(0, 0), Cell::new(1, 0)]);
        assert_eq!(m.samples()[0].value, 2.0);
        assert_eq!(m.samples()[1].value, 13.5);
        assert_eq!(m.position(), Cell::new(1, 0));
        assert_eq!(m.budget_left(), 8);
        // A later batch moves the mean of a cell already revealed, costing nothing.
        let logged = m.log(&[fix(&g, 7.0, 1.0, 0.0, 10.0)]).unwrap();
        assert!(logged.new_cells.is_empty());
        assert!((m.samples()[1].value - 37.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn cells_beyond_the_budget_are_logged_but_not_samples_and_the_mission_ends() {
        let f = coast();
        let g = *f.grid();
        let mut m = VehicleMission::new(&f, config(2), 2.0).unwrap();
        let rows: Vec<Fix> = (0..4)
            .map(|c| fix(&g, c as f64 * 5.0, c as f64, 0.0, c as f64))
            .collect();
        let logged = m.log(&rows).unwrap();
        assert_eq!(logged.new_cells.len(), 2);
        assert_eq!(logged.over_budget, 2);
        assert!(m.is_done());
        let e = m.log(&rows[3..]).unwrap_err().to_string();
        assert!(e.contains("finished"), "{e}");
    }

    #[test]
    fn bad_rows_are_refused_naming_the_row_and_change_nothing() {
        let f = coast();
        let g = *f.grid();
        let mut m = VehicleMission::new(&f, config(10), 2.0).unwrap();
        m.log(&[fix(&g, 10.0, 0.0, 0.0, 1.0)]).unwrap();
        let ok = fix(&g, 11.0, 0.5, 0.0, 1.0);
        let cases = [
            (fix(&g, 12.0, 1.0, 0.0, f64::NAN), "value is NaN"),
            (fix(&g, 12.0, 9.0, 0.0, 1.0), "outside the area"),
            (fix(&g, 12.0, 2.0, -0.7, 1.0), "outside the area"),
            (
                fix(&g, 30.0, 4.0, 2.0, 1.0),
                "on land (cell (col 4, row 2))",
            ),
            (fix(&g, 9.0, 1.0, 0.0, 1.0), "time 9 goes backwards"),
            // 3 cells (30 m) in 1 s at 2 m/s + 14.1 m of slack.
            (fix(&g, 12.0, 3.5, 0.0, 1.0), "farther than the vehicle can"),
        ];
        for (bad, want) in cases {
            let before = m.clone();
            let e = m.log(&[ok, bad]).unwrap_err().to_string();
            assert!(
                e.starts_with("invalid samples[1]: ") && e.contains(want),
                "{e}"
            );
            assert_eq!(m.samples(), before.samples());
            assert_eq!(m.last_fix(), before.last_fix());
            assert_eq!(m.position(), before.position());
        }
        // The time check spans batches: the first row of a batch against the last logged.
        let e = m
            .log(&[fix(&g, 5.0, 0.0, 0.0, 1.0)])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("invalid samples[0]: ") && e.contains("backwards"),
            "{e}"
        );
    }

    #[test]
    fn a_lake_row_is_refused() {
        // A ring of land round a lake at (6, 3).
        let g = Grid::local(8, 5, [10.0, 10.0], -4.5, 48.3).unwrap();
        let land: Vec<bool> = (0..g.len())
            .map(|i| {
                let c = g.cell(i);
                (5..=7).contains(&c.col) && (2..=4).contains(&c.row) && c != Cell::new(6, 3)
            })
            .collect();
        let f = Field::with_land(g, vec![0.0; g.len()], land).unwrap();
        let m = VehicleMission::new(&f, config(10), 2.0).unwrap();
        let e = m
            .check(&[fix(&g, 0.0, 6.0, 3.0, 1.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cut off from the start"), "{e}");
    }

    #[test]
    fn rows_on_the_centres_of_a_route_reveal_what_the_simulated_mission_reveals() {
        let f = coast();
        let g = *f.grid();
        let mut sim = Mission::new(f.clone(), config(12)).unwrap();
        let mut boat = VehicleMission::new(&f, config(12), 2.0).unwrap();
        let mut t = 0.0;
        for w in [Cell::new(6, 3), Cell::new(2, 4), Cell::new(7, 4)] {
            let path = boat.view().route(w).unwrap();
            boat.set_waypoint(w).unwrap();
            let rows: Vec<Fix> = path
                .iter()
                .map(|c| {
                    t += 5.0;
                    fix(&g, t, c.col as f64, c.row as f64, f.at(*c))
                })
                .collect();
            boat.log(&rows).unwrap();
            sim.tell(w).unwrap();
            assert_eq!(boat.samples(), sim.samples());
            assert_eq!(boat.position(), sim.position());
            if sim.is_done() {
                break;
            }
        }
        assert!(boat.is_done() && sim.is_done());
    }
}
