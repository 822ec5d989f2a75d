//! The maxima agent: hill-climbs on what it has revealed, and jumps on at a peak.

use rand::Rng as _;

use super::{clamp_cell, decide, delta, dist2, largest_gap, travel_direction, unit, unrevealed};
use crate::path::MissionView;
use crate::planner::{Decision, Planner};
use crate::rng::Rng;
use crate::{Cell, Result, Sample};

/// Cells (squared distance) around the anchor that a climbing step may go to.
const STEP_R2: i64 = 12;
/// Cells (squared distance) around the anchor whose values give the slope.
const SLOPE_R2: i64 = 9;
/// Cells (squared distance) around a finished peak that are no longer climbed from.
const CLAIM_R2: i64 = 25;

/// `agent_maxima`: starts with a short move (4-8 cells) in a random direction, then climbs
/// from the best sample of the current climb: a short step to the unrevealed cell within
/// 3.5 cells of it that lies most in the direction of increasing revealed values around it.
/// On a local maximum (every neighbour revealed) or when boxed in (no unrevealed cell within
/// reach), it marks that peak done and jumps to the largest unexplored region, where a new
/// climb begins from what the jump revealed (away from the peaks already done).
#[derive(Debug, Clone, Default)]
pub struct MaximaAgent {
    /// Index of the first sample of the current climb.
    climb_from: usize,
    /// Peaks already climbed.
    done: Vec<Cell>,
}

impl MaximaAgent {
    /// The best sample of the current climb away from every finished peak.
    fn anchor(&self, view: &MissionView<'_>) -> Option<Sample> {
        view.samples[self.climb_from.min(view.samples.len())..]
            .iter()
            .filter(|s| self.done.iter().all(|&d| dist2(d, s.cell) > CLAIM_R2))
            .fold(None, |best: Option<Sample>, &s| match best {
                Some(b) if b.value >= s.value => Some(b),
                _ => Some(s),
            })
    }

    /// A climbing step from `b`, or `None` at a local maximum or when boxed in.
    fn climb(view: &MissionView<'_>, b: Sample, rng: &mut Rng) -> Option<Cell> {
        let g = view.grid;
        let (c0, r0) = (b.cell.col as i64, b.cell.row as i64);
        let mut near = Vec::new();
        for dr in -3i64..=3 {
            for dc in -3i64..=3 {
                if let Some(c) = g.checked_cell(c0 + dc, r0 + dr) {
                    near.push(c);
                }
            }
        }
        let peak = near
            .iter()
            .filter(|&&c| dist2(c, b.cell) <= 2)
            .all(|&c| !unrevealed(view, c));
        let open: Vec<Cell> = near
            .iter()
            .copied()
            .filter(|&c| unrevealed(view, c) && dist2(c, b.cell) <= STEP_R2)
            .collect();
        if peak || open.is_empty() {
            return None;
        }
        // Uphill: revealed values around b, weighted by their rise over b and 1/distance.
        let mut up = [0.0, 0.0];
        for s in view.samples {
            let d2 = dist2(b.cell, s.cell);
            if d2 > 0 && d2 <= SLOPE_R2 {
                let d = delta(b.cell, s.cell);
                let w = (s.value - b.value) / d2 as f64;
                up[0] += w * d[0];
                up[1] += w * d[1];
            }
        }
        let up = unit(up)
            .or_else(|| travel_direction(view))
            .unwrap_or_else(|| {
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                [a.cos(), a.sin()]
            });
        let mut best: Option<(f64, Cell)> = None;
        for c in open {
            let d = delta(b.cell, c);
            let len = d[0].hypot(d[1]);
            let s = (up[0] * d[0] + up[1] * d[1]) / len - 0.1 * len + rng.random_range(0.0..0.3);
            if best.is_none_or(|x| s > x.0) {
                best = Some((s, c));
            }
        }
        best.map(|b| b.1)
    }

    /// The first move: 4-8 cells in a random direction (kept on the grid).
    fn first_move(view: &MissionView<'_>, rng: &mut Rng) -> Cell {
        let here = view.position;
        for _ in 0..16 {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let len = rng.random_range(4.0..=8.0);
            let c = clamp_cell(
                view.grid,
                here.col as f64 + len * a.cos(),
                here.row as f64 + len * a.sin(),
            );
            if dist2(c, here) >= 9 {
                return c;
            }
        }
        largest_gap(view, rng)
    }
}

impl Planner for MaximaAgent {
    fn name(&self) -> &str {
        "agent_maxima"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        if view.waypoints.is_empty() {
            *self = MaximaAgent::default();
            let first = Self::first_move(view, rng);
            return Ok(decide(view, Some(first), rng));
        }
        let step = self.anchor(view).and_then(|b| {
            let step = Self::climb(view, b, rng);
            if step.is_none() {
                self.done.push(b.cell);
            }
            step
        });
        let wanted = step.unwrap_or_else(|| {
            // Jump: what this segment reveals starts the next climb.
            self.climb_from = view.samples.len();
            largest_gap(view, rng)
        });
        Ok(decide(view, Some(wanted), rng))
    }
}
