//! `ucb`: the waypoint whose newly revealed cells have the highest mean upper confidence
//! bound, mu + beta sd, under the planner GP refitted from the paper's start: a planner for
//! finding maxima (blooms) rather than mapping the whole field. Candidates keep the pace of
//! `variance_rate` (at least ceil(budget left / waypoints left) new cells). Under a warped
//! GP the bound is formed in warped units and mapped back ([`Prediction::upper`]).
//!
//! [`Prediction::upper`]: crate::gp::Prediction::upper

use super::variance_rate::paced_candidates;
use super::{Decision, Planner, Refit, best_scored};
use crate::gp::GpConfig;
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{CoordFrame, Result};

/// Plans by the mean of mu + beta sd over a segment's new cells.
#[derive(Debug, Clone)]
pub struct Ucb {
    /// The planner's GP, refitted as `refit` says.
    pub gp: GpConfig,
    /// Weight of the posterior standard deviation.
    pub beta: f64,
    /// When its GP's hyperparameters are optimised (every waypoint unless set).
    pub refit: Refit,
}

impl Ucb {
    /// A UCB planner with GP configuration `gp` and weight `beta`.
    pub fn new(gp: GpConfig, beta: f64) -> Self {
        Ucb {
            gp,
            beta,
            refit: Refit::default(),
        }
    }
}

/// The mean over cells `s` of the cells' upper bounds `upper`.
fn segment_score(upper: &[f64], s: &[usize]) -> f64 {
    let total: f64 = s.iter().map(|&i| upper[i]).sum();
    total / s.len() as f64
}

impl Planner for Ucb {
    fn name(&self) -> &str {
        "ucb"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let gp = match self.refit.fit(view, &self.gp, rng) {
            Ok(gp) => gp,
            Err(d) => return Ok(*d),
        };
        let upper = self
            .refit
            .predict(&gp, &view.grid.all_coords(CoordFrame::Grid))
            .upper(self.beta);
        let scored = paced_candidates(view)
            .into_iter()
            .map(|(cell, s)| (cell, segment_score(&upper, &s)));
        Ok(best_scored(scored, &gp, view, rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_score_is_the_mean_upper_bound_over_the_new_cells() {
        let pred = crate::gp::Prediction {
            mean: vec![1.0, 2.0, 3.0],
            var: vec![4.0, 0.0, 1.0],
            sn2: 0.0,
            warp: crate::gp::Warp::None,
        };
        // Cells 0 and 2: ((1 + 2 * 2) + (3 + 2 * 1)) / 2 = 5.
        assert_eq!(segment_score(&pred.upper(2.0), &[0, 2]), 5.0);
        assert_eq!(segment_score(&pred.upper(0.0), &[1]), 2.0);
    }

    #[test]
    fn a_ucb_mission_dwells_on_the_bloom_and_keeps_the_rules() {
        let g = crate::Grid::new(12, 8, 10.0, -118.5, 34.086).unwrap();
        // One bloom in the east: with beta 0 the planner should end up sampling near it.
        let values: Vec<f64> = g
            .cells()
            .map(|c| {
                let d2 = (c.col as f64 - 10.0).powi(2) + (c.row as f64 - 4.0).powi(2);
                10.0 * (-d2 / 8.0).exp()
            })
            .collect();
        let field = crate::Field::new(g, values).unwrap();
        let cfg = crate::path::MissionConfig {
            budget: 40,
            max_waypoints: 10,
            start: None,
            budget_m: None,
        };
        let mut p = Ucb::new(GpConfig::planner(), 1.0);
        let run = crate::simulate::run_planner(&field, 1, &mut p, cfg, 2).unwrap();
        assert_eq!(run.samples.len(), 40);
        assert!(run.waypoints.len() <= 10);
        // It dwells on the bloom: its samples average higher than a lawnmower's, which
        // covers the field evenly with the same budget.
        let mean = |r: &crate::record::RunRecord| {
            r.samples.iter().map(|s| s.value).sum::<f64>() / r.samples.len() as f64
        };
        let mut mower = crate::planner::Lawnmower::default();
        let even = crate::simulate::run_planner(&field, 1, &mut mower, cfg, 2).unwrap();
        assert!(
            mean(&run) > 1.5 * mean(&even),
            "{} vs {}",
            mean(&run),
            mean(&even)
        );
    }
}
