//! Survey patterns people draw: a boustrophedon (lanes joined at the edges) and a sparse
//! sawtooth zigzag, each with a random orientation and offset and a few clicks between
//! the turning points, as people place them.

use rand::Rng as _;

use crate::path::segment;
use crate::rng::Rng;
use crate::{Cell, Grid};

/// A grid seen along an axis: `a` runs along the lanes from the start's end, `x` across
/// them from the start's side.
struct Frame {
    grid: Grid,
    /// Lanes run east-west (along the columns) when true, north-south otherwise.
    along_cols: bool,
    flip_along: bool,
    flip_across: bool,
}

impl Frame {
    fn new(grid: &Grid, start: Cell, along_cols: bool) -> Self {
        let (a, x) = if along_cols {
            (start.col, start.row)
        } else {
            (start.row, start.col)
        };
        let mut f = Frame {
            grid: *grid,
            along_cols,
            flip_along: false,
            flip_across: false,
        };
        f.flip_along = 2 * a >= f.len_along();
        f.flip_across = 2 * x >= f.len_across();
        f
    }

    fn len_along(&self) -> usize {
        if self.along_cols {
            self.grid.cols()
        } else {
            self.grid.rows()
        }
    }

    fn len_across(&self) -> usize {
        if self.along_cols {
            self.grid.rows()
        } else {
            self.grid.cols()
        }
    }

    fn cell(&self, a: usize, x: usize) -> Cell {
        let a = if self.flip_along {
            self.len_along() - 1 - a
        } else {
            a
        };
        let x = if self.flip_across {
            self.len_across() - 1 - x
        } else {
            x
        };
        if self.along_cols {
            Cell::new(a, x)
        } else {
            Cell::new(x, a)
        }
    }
}

/// 0 or, one time in four, 1: how far short of an edge a person clicks.
fn inset(rng: &mut Rng) -> usize {
    usize::from(rng.random_bool(0.25))
}

/// How many clicks a person puts between two turning points: 1, 2 or 3 (40/40/20%).
fn extra_clicks(rng: &mut Rng) -> usize {
    match rng.random_range(0..10) {
        0..4 => 1,
        4..8 => 2,
        _ => 3,
    }
}

/// `from` to `to` with a few clicks on the way, cells of the segment between them, in
/// travel order (`to` included, `from` not).
fn with_clicks_between(from: Cell, to: Cell, rng: &mut Rng) -> Vec<Cell> {
    let seg = segment(from, to);
    let mut out = Vec::new();
    if seg.len() > 3 {
        let mut at: Vec<usize> = (0..extra_clicks(rng))
            .map(|_| rng.random_range(1..seg.len() - 1))
            .collect();
        at.sort_unstable();
        at.dedup();
        out.extend(at.into_iter().map(|i| seg[i]));
    }
    out.push(to);
    out
}

/// The waypoints of a boustrophedon from `start` whose cells fit `budget` and cover the
/// field: lanes east-west or north-south (a coin flip), as many as fit, spaced evenly
/// across the field with a random offset of the first lane (a quarter to three quarters
/// of a spacing), joined along the edges, each lane with 1-3 clicks along it.
pub fn boustrophedon(grid: &Grid, start: Cell, budget: usize, rng: &mut Rng) -> Vec<Cell> {
    let f = Frame::new(grid, start, rng.random_bool(0.5));
    let (len, width) = (f.len_along(), f.len_across());
    // k lanes of `len` cells, plus at most `width - k` cells on the joins and the approach.
    let lanes = (1..=width)
        .take_while(|&k| k * len + width - k <= budget)
        .last()
        .unwrap_or(1);
    let spacing = width as f64 / lanes as f64;
    let offset = spacing * rng.random_range(0.25..0.75);
    let mut xs: Vec<usize> = (0..lanes)
        .map(|j| ((offset + j as f64 * spacing).round() as usize).min(width - 1))
        .collect();
    xs.dedup();
    let mut out = Vec::new();
    let mut here = start;
    for (j, &x) in xs.iter().enumerate() {
        let lo = inset(rng);
        let hi = len - 1 - inset(rng);
        let (a0, a1) = if j % 2 == 0 { (lo, hi) } else { (hi, lo) };
        let (begin, end) = (f.cell(a0, x), f.cell(a1, x));
        if begin != here {
            out.push(begin);
        }
        out.extend(with_clicks_between(begin, end, rng));
        here = end;
    }
    out
}

/// The waypoints of a sparse zigzag from `start` whose cells take about `budget`: legs
/// from one edge of the field to the opposite one, advancing along the other axis (a coin
/// flip which) by even steps with a random jitter of up to a quarter step, the last turn
/// at the far edge; 1-3 clicks along each leg.
pub fn sawtooth(grid: &Grid, start: Cell, budget: usize, rng: &mut Rng) -> Vec<Cell> {
    let f = Frame::new(grid, start, rng.random_bool(0.5));
    let (len, width) = (f.len_along(), f.len_across());
    // A leg from edge to edge costs about `width - 1` new cells.
    let legs = ((budget.saturating_sub(1) as f64 / (width - 1).max(1) as f64).round() as usize)
        .clamp(1, (len - 1).max(1));
    let step = (len - 1) as f64 / legs as f64;
    let mut out = Vec::new();
    let mut here = start;
    for j in 1..=legs {
        let a = if j == legs {
            len - 1 - inset(rng)
        } else {
            let jitter = rng.random_range(-0.25..0.25) * step;
            ((j as f64 * step + jitter).round() as usize).min(len - 1)
        };
        let x = if j % 2 == 1 {
            width - 1 - inset(rng)
        } else {
            inset(rng)
        };
        let to = f.cell(a, x);
        if to == here {
            continue;
        }
        out.extend(with_clicks_between(here, to, rng));
        here = to;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    /// Cells a path from `start` through `wps` reveals, without a budget.
    fn cells(start: Cell, wps: &[Cell]) -> usize {
        let mut seen = std::collections::BTreeSet::new();
        let mut here = start;
        for &w in wps {
            seen.extend(segment(here, w));
            here = w;
        }
        seen.len()
    }

    #[test]
    fn boustrophedon_fits_the_budget_and_spans_the_field() {
        let g = Grid::paper();
        for i in 0..40 {
            let mut r = stream(3, "plan", i);
            let wps = boustrophedon(&g, g.top_left(), 190, &mut r);
            let n = cells(g.top_left(), &wps);
            assert!((160..=190).contains(&n), "{n} cells: {wps:?}");
            // Lanes reach both ends of the field and both sides of it.
            let cols: Vec<usize> = wps.iter().map(|c| c.col).collect();
            let rows: Vec<usize> = wps.iter().map(|c| c.row).collect();
            assert!(*cols.iter().min().unwrap() <= 4 && *cols.iter().max().unwrap() >= 36);
            assert!(*rows.iter().min().unwrap() <= 4 && *rows.iter().max().unwrap() >= 16);
        }
    }

    #[test]
    fn sawtooth_takes_about_half_the_budget() {
        let g = Grid::paper();
        for i in 0..40 {
            let mut r = stream(4, "plan", i);
            let wps = sawtooth(&g, g.top_left(), 95, &mut r);
            let n = cells(g.top_left(), &wps);
            assert!((70..=115).contains(&n), "{n} cells: {wps:?}");
        }
    }
}
