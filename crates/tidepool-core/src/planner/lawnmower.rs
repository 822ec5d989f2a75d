//! A lawnmower (boustrophedon) survey: east-west lanes from the top-left corner,
//! spaced so that the whole pattern fits the budget. The original code also tried it.

use super::{Decision, Planner};
use crate::path::MissionView;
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
}

impl Planner for Lawnmower {
    fn name(&self) -> &str {
        "lawnmower"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, _rng: &mut Rng) -> Result<Decision> {
        if self.plan.is_empty() {
            let budget = view.budget_left + view.samples.len();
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
