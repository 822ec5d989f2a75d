//! The boundary agent: follows the contour at the middle of the values seen.

use rand::Rng as _;

use super::{
    clamp_cell, decide, delta, dist2, largest_gap, reveals_something, roughness, travel_direction,
    unit, unrevealed,
};
use crate::path::MissionView;
use crate::planner::{Decision, Planner};
use crate::rng::Rng;
use crate::{Cell, Grid, Result};

/// The on-grid 8-neighbours of `c`.
fn neighbours(grid: &Grid, c: Cell) -> impl Iterator<Item = Cell> + '_ {
    (-1i64..=1)
        .flat_map(|dr| (-1i64..=1).map(move |dc| (dc, dr)))
        .filter(|&d| d != (0, 0))
        .filter_map(move |(dc, dr)| grid.checked_cell(c.col as i64 + dc, c.row as i64 + dr))
}

/// How many times the noise scale ([`roughness`]) the values seen must span before a
/// boundary between them is believed (a noisy flat background spans about 3).
const CONTRAST: f64 = 6.0;

/// The mid level of the values seen (halfway between the lowest and the highest), or
/// `None` while they span no more than noise (see [`CONTRAST`]).
pub(super) fn mid_level(view: &MissionView<'_>) -> Option<f64> {
    let (lo, hi) = view
        .samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.value), hi.max(s.value))
        });
    let noise = roughness(view).unwrap_or(0.0);
    let span = hi - lo;
    (span > 1e-9 * hi.abs().max(1.0) && span > CONTRAST * noise).then_some(0.5 * (lo + hi))
}

/// One step of contour following, or `None` when no crossing of the mid level is known
/// or none has an unrevealed cell next to it. A crossing is a revealed cell with a revealed
/// 8-neighbour on the other side of the mid level; the step goes to the unrevealed cell
/// next to a crossing that is nearest ahead (distance, plus a penalty for turning back,
/// plus a little noise), carried on 1-3 cells along the contour there (perpendicular to
/// the local slope of the revealed values about the mid level).
pub(super) fn boundary_step(view: &MissionView<'_>, rng: &mut Rng) -> Option<Cell> {
    let mid = mid_level(view)?;
    let g = view.grid;
    let mut value = vec![None; g.len()];
    for s in view.samples {
        value[g.index(s.cell)] = Some(s.value);
    }
    let mut is_candidate = vec![false; g.len()];
    let mut candidates = Vec::new();
    for s in view.samples {
        let high = s.value >= mid;
        let crossing = neighbours(g, s.cell)
            .any(|n| value[g.index(n)].is_some_and(|v: f64| (v >= mid) != high));
        if !crossing {
            continue;
        }
        for n in neighbours(g, s.cell) {
            let i = g.index(n);
            if !is_candidate[i] && unrevealed(view, n) {
                is_candidate[i] = true;
                candidates.push(n);
            }
        }
    }
    let here = view.position;
    let heading = travel_direction(view);
    let score = |u: Cell, noise: f64| {
        let d = delta(here, u);
        let dist = d[0].hypot(d[1]);
        let back = match (heading, unit(d)) {
            (Some(h), Some(v)) => 1.5 * (1.0 - (h[0] * v[0] + h[1] * v[1])),
            _ => 0.0,
        };
        dist + back + noise
    };
    let mut best: Option<(f64, Cell)> = None;
    for &u in &candidates {
        let s = score(u, rng.random_range(0.0..0.5));
        if best.is_none_or(|b| s < b.0) {
            best = Some((s, u));
        }
    }
    let (_, u) = best?;
    // The contour's direction at u: perpendicular to the slope of the revealed values.
    let mut slope = [0.0, 0.0];
    for s in view.samples {
        let d2 = dist2(u, s.cell);
        if d2 > 0 && d2 <= 9 {
            let d = delta(u, s.cell);
            let w = (s.value - mid) / d2 as f64;
            slope[0] += w * d[0];
            slope[1] += w * d[1];
        }
    }
    let ahead = heading.or_else(|| unit(delta(here, u)));
    let along = match (unit([-slope[1], slope[0]]), ahead) {
        (Some(t), Some(a)) if t[0] * a[0] + t[1] * a[1] < 0.0 => Some([-t[0], -t[1]]),
        (Some(t), _) => Some(t),
        (None, a) => a,
    };
    if let Some(t) = along {
        let e = rng.random_range(1..=3) as f64;
        let w = clamp_cell(g, u.col as f64 + e * t[0], u.row as f64 + e * t[1]);
        if w != here && reveals_something(view, w) {
            return Some(w);
        }
    }
    Some(u)
}

/// `agent_boundaries`: follows the contour at the mid level (halfway between the lowest
/// and highest values seen, once they span more than noise), stepping to unrevealed cells
/// next to revealed neighbours that straddle it and on along the contour; with no crossing
/// known it clicks into the largest unexplored region (the first click: the far side).
#[derive(Debug, Clone, Copy, Default)]
pub struct BoundaryAgent;

impl Planner for BoundaryAgent {
    fn name(&self) -> &str {
        "agent_boundaries"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let wanted = boundary_step(view, rng).unwrap_or_else(|| largest_gap(view, rng));
        Ok(decide(view, Some(wanted), rng))
    }
}
