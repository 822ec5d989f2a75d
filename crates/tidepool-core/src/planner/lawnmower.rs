//! A lawnmower (boustrophedon) survey: east-west lanes from the top-left corner,
//! spaced so that the whole pattern fits the budget. The original code also tried it.

use super::{Decision, Planner};
use crate::path::{Chart, MissionView};
use crate::rng::Rng;
use crate::{Cell, Grid, Result};

/// East-west lanes spread evenly from the north edge to the south edge. Deterministic:
/// unlike the other planners its first waypoint is not random (a survey pattern has
/// no use for one).
#[derive(Debug, Clone, Default)]
pub struct Lawnmower {
    plan: Vec<Cell>,
    next: usize,
}

impl Lawnmower {
    /// The turning points of the pattern with the most lanes whose cells fit in `budget`.
    pub fn pattern(grid: &Grid, start: Cell, budget: usize) -> Vec<Cell> {
        let (cols, rows) = (grid.cols(), grid.rows());
        let mut best = vec![Cell::new(cols - 1, start.row)];
        for lanes in 2..=rows {
            let lane_rows: Vec<usize> = (0..lanes)
                .map(|k| start.row - (k * start.row + (lanes - 1) / 2) / (lanes - 1))
                .collect();
            // Cells: every lane is `cols` cells; each turn adds the rows between two lanes.
            let turns: usize = lane_rows.windows(2).map(|w| w[0] - w[1] - 1).sum();
            if lanes * cols + turns > budget {
                break;
            }
            best = lane_rows
                .iter()
                .enumerate()
                .flat_map(|(k, &r)| {
                    let (a, b) = if k % 2 == 0 {
                        (0, cols - 1)
                    } else {
                        (cols - 1, 0)
                    };
                    [Cell::new(a, r), Cell::new(b, r)]
                })
                .skip(1) // the first lane starts where the vehicle stands
                .collect();
        }
        best
    }

    /// The pattern over water: the same lanes, each cut into its runs of cells that may be
    /// visited (water reachable from the start), a waypoint at each end of each run, in the
    /// lane's direction; the mission's routes take the vehicle round land between runs. The
    /// lanes are the most whose runs and turns fit in `budget` (the detours round land are
    /// not counted, so the budget may run out before the last lane).
    pub fn pattern_over_water(chart: &Chart<'_>, start: Cell, budget: usize) -> Vec<Cell> {
        let grid = chart.grid();
        let (cols, rows) = (grid.cols(), grid.rows());
        let mut best = Vec::new();
        for lanes in 1..=rows.min(start.row + 1) {
            let lane_rows: Vec<usize> = if lanes == 1 {
                vec![start.row]
            } else {
                (0..lanes)
                    .map(|k| start.row - (k * start.row + (lanes - 1) / 2) / (lanes - 1))
                    .collect()
            };
            let turns: usize = lane_rows.windows(2).map(|w| w[0] - w[1] - 1).sum();
            let mut cells = turns;
            let mut plan = Vec::new();
            for (k, &r) in lane_rows.iter().enumerate() {
                let mut runs: Vec<(usize, usize)> = Vec::new();
                for c in 0..cols {
                    if !chart.can_visit(Cell::new(c, r)) {
                        continue;
                    }
                    match runs.last_mut() {
                        Some(run) if run.1 + 1 == c => run.1 = c,
                        _ => runs.push((c, c)),
                    }
                }
                if k % 2 == 1 {
                    runs.reverse();
                    for run in &mut runs {
                        *run = (run.1, run.0);
                    }
                }
                for (a, b) in runs {
                    cells += a.abs_diff(b) + 1;
                    plan.push(Cell::new(a, r));
                    if b != a {
                        plan.push(Cell::new(b, r));
                    }
                }
            }
            if cells > budget && !best.is_empty() {
                break;
            }
            plan.retain(|&c| c != start);
            plan.dedup();
            best = plan;
        }
        best
    }
}

impl Planner for Lawnmower {
    fn name(&self) -> &str {
        "lawnmower"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, _rng: &mut Rng) -> Result<Decision> {
        let budget = view.budget_left + view.samples.len();
        if view.chart.land().is_some() {
            if self.plan.is_empty() {
                self.plan = Self::pattern_over_water(&view.chart, view.position, budget);
            }
            // After the pattern, the nearest water still unseen, until the budget is spent.
            let wp = self
                .plan
                .get(self.next)
                .copied()
                .or_else(|| view.chart.nearest(view.position, |i| !view.revealed[i]));
            self.next += 1;
            return Ok(Decision::plain(wp.unwrap_or(view.position)));
        }
        if self.plan.is_empty() {
            self.plan = Self::pattern(view.grid, view.position, budget);
        }
        // After the pattern, run along the edge column between the lanes with what is left.
        let here = view.position;
        let wp = self.plan.get(self.next).copied().unwrap_or_else(|| {
            let row = if here.row == 0 {
                view.grid.rows() - 1
            } else {
                0
            };
            Cell::new(here.col, row)
        });
        self.next += 1;
        Ok(Decision::plain(wp))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::{Mission, MissionConfig};
    use crate::{Field, rng};

    #[test]
    fn pattern_fits_budget_and_spans_the_area() {
        let g = Grid::paper();
        let p = Lawnmower::pattern(&g, g.top_left(), 190);
        // 4 lanes x 41 cells + 17 turn cells = 181 <= 190; 5 lanes would need 225.
        assert_eq!(p.len(), 7);
        assert_eq!(p.last().unwrap().row, 0);
        let truth = Field::new(g, vec![0.0; g.len()]).unwrap();
        let mut m = Mission::new(truth, MissionConfig::default()).unwrap();
        let mut lm = Lawnmower::default();
        let mut r = rng::stream(1, "t", 0);
        while !m.is_done() {
            let d = lm.next_waypoint(&m.view(), &mut r).unwrap();
            m.tell(d.waypoint).unwrap();
        }
        assert_eq!(m.samples().len(), 190);
    }
}
