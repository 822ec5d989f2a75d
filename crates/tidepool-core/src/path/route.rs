//! Travel over water (SPEC.md's path rule, extended to land): the straight segment when
//! none of its cells is land, else the shortest 8-connected path over water cells, each
//! step weighted by its length in metres (`dx`, `dy` or their diagonal). Like the segment
//! rule, a diagonal step may pass between two land cells that touch at a corner.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::segment;
use crate::{Cell, Field, Grid};

/// Where a vehicle may go on a grid: its land cells and the water reachable from the
/// mission's start. Without land every cell may be visited and every route is the segment.
#[derive(Debug, Clone, Copy)]
pub struct Chart<'a> {
    grid: &'a Grid,
    /// Land flags in flat-index order, `None` without land.
    land: Option<&'a [bool]>,
    /// Water cells reachable from the start, `None` without land.
    reachable: Option<&'a [bool]>,
}

/// The water cells reachable from `start` over water (flat-index flags); `start` must be water.
pub fn reachable_from(grid: &Grid, land: &[bool], start: Cell) -> Vec<bool> {
    let tree = dijkstra(grid, land, start);
    let s = grid.index(start) as u32;
    (0..grid.len() as u32)
        .map(|i| i == s || tree[i as usize] != NONE)
        .collect()
}

/// The water of `field` reachable from `start` (flat-index flags), empty without land: what
/// [`Chart::of`] takes.
pub fn reachable_water(field: &Field, start: Cell) -> Vec<bool> {
    field
        .land()
        .map(|land| reachable_from(field.grid(), land, start))
        .unwrap_or_default()
}

/// The water cell nearest `cell` in metres (`cell` itself when it is water), the lowest
/// flat index on ties; `None` when every cell is land.
pub fn nearest_water(grid: &Grid, land: &[bool], cell: Cell) -> Option<Cell> {
    nearest_where(grid, cell, |i| !land[i])
}

/// The cell nearest `cell` in metres among those `allowed` (by flat index), the lowest flat
/// index on ties.
fn nearest_where(grid: &Grid, cell: Cell, allowed: impl Fn(usize) -> bool) -> Option<Cell> {
    let (dx, dy) = steps(grid);
    (0..grid.len())
        .filter(|&i| allowed(i))
        .map(|i| {
            let c = grid.cell(i);
            let a = (c.col as f64 - cell.col as f64) * dx;
            let b = (c.row as f64 - cell.row as f64) * dy;
            (a * a + b * b, i)
        })
        .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|(_, i)| grid.cell(i))
}

impl<'a> Chart<'a> {
    /// A chart without land: every route is the straight segment.
    pub fn open(grid: &'a Grid) -> Self {
        Chart {
            grid,
            land: None,
            reachable: None,
        }
    }

    /// The chart of `field` with its `reachable` water (from [`reachable_water`]): open
    /// without land.
    pub fn of(field: &'a Field, reachable: &'a [bool]) -> Self {
        match field.land() {
            Some(land) => Chart::with_land(field.grid(), land, reachable),
            None => Chart::open(field.grid()),
        }
    }

    /// A chart with `land` and the `reachable` water (both flat-index flags, as long as the
    /// grid; see [`reachable_from`]).
    pub fn with_land(grid: &'a Grid, land: &'a [bool], reachable: &'a [bool]) -> Self {
        debug_assert_eq!(land.len(), grid.len());
        debug_assert_eq!(reachable.len(), grid.len());
        Chart {
            grid,
            land: Some(land),
            reachable: Some(reachable),
        }
    }

    /// The grid.
    pub fn grid(&self) -> &'a Grid {
        self.grid
    }

    /// The land flags, `None` without land.
    pub fn land(&self) -> Option<&'a [bool]> {
        self.land
    }

    /// True when flat index `i` may be a waypoint: water reachable from the start.
    pub fn can_visit_index(&self, i: usize) -> bool {
        self.reachable.is_none_or(|r| r[i])
    }

    /// True when `cell` is on the grid, water, and reachable from the start.
    pub fn can_visit(&self, cell: Cell) -> bool {
        self.grid
            .try_index(cell)
            .is_some_and(|i| self.can_visit_index(i))
    }

    /// The cell nearest `cell` (in metres) that may be visited: `cell` itself when it may.
    pub fn nearest_visitable(&self, cell: Cell) -> Option<Cell> {
        if self.can_visit(cell) {
            return Some(cell);
        }
        self.nearest(cell, |_| true)
    }

    /// The cell nearest `cell` (in metres, the lowest flat index on ties) among those that
    /// may be visited and are `allowed` (by flat index).
    pub fn nearest(&self, cell: Cell, allowed: impl Fn(usize) -> bool) -> Option<Cell> {
        nearest_where(self.grid, cell, |i| self.can_visit_index(i) && allowed(i))
    }

    /// True when `cell` is land.
    pub fn is_land(&self, cell: Cell) -> bool {
        match (self.land, self.grid.try_index(cell)) {
            (Some(l), Some(i)) => l[i],
            _ => false,
        }
    }

    /// The shortest paths from `from` (see [`Routes`]); no work without land.
    pub fn routes_from(&self, from: Cell) -> Routes {
        let prev = match self.land {
            Some(land) => dijkstra(self.grid, land, from),
            None => Vec::new(),
        };
        Routes { from, prev }
    }
}

/// A cell's width and height in units of its width: distances in metres up to one factor,
/// so that the nearest cells and the shortest paths are exactly the same at any scale (a
/// field on 10 m cells and on 2 km cells), and depend only on the cells' shape.
fn steps(grid: &Grid) -> (f64, f64) {
    (1.0, grid.dy_m() / grid.dx_m())
}

/// No predecessor: the start itself, or a cell not reached.
const NONE: u32 = u32::MAX;

/// The routes from one cell: the shortest-path tree over water (predecessor of each cell),
/// empty without land.
#[derive(Debug, Clone)]
pub struct Routes {
    from: Cell,
    prev: Vec<u32>,
}

impl Routes {
    /// The cell the routes start from.
    pub fn from(&self) -> Cell {
        self.from
    }

    /// The cells travelled from [`Routes::from`] to `to`, both ends included, in travel
    /// order: the straight segment when it is clear of land, else the shortest path over
    /// water; `None` when `to` is land or cannot be reached. Consecutive cells are
    /// 8-neighbours.
    pub fn route(&self, chart: &Chart<'_>, to: Cell) -> Option<Vec<Cell>> {
        let grid = chart.grid;
        let land = match chart.land {
            None => return grid.contains(to).then(|| segment(self.from, to)),
            Some(l) => l,
        };
        let t = grid.try_index(to)?;
        if land[t] {
            return None;
        }
        let straight = segment(self.from, to);
        if straight.iter().all(|&c| !land[grid.index(c)]) {
            return Some(straight);
        }
        let s = grid.index(self.from);
        if self.prev[t] == NONE {
            return None;
        }
        let mut path = vec![to];
        let mut i = t;
        while i != s {
            i = self.prev[i] as usize;
            path.push(grid.cell(i));
        }
        path.reverse();
        Some(path)
    }

    /// The points to steer by from [`Routes::from`] to `to`: `[to]` when the straight
    /// segment is clear of land (the vehicle drives it), else the [`turns`] of the path round
    /// land; `None` as for [`Routes::route`]. What a ground station is sent, so that no
    /// straight line between two of its waypoints crosses land.
    pub fn steer(&self, chart: &Chart<'_>, to: Cell) -> Option<Vec<Cell>> {
        let path = self.route(chart, to)?;
        if to == self.from {
            return Some(vec![to]);
        }
        if is_straight(&path) {
            Some(vec![to])
        } else {
            Some(turns(&path))
        }
    }
}

/// The distance in metres from the start of `path` (as [`Routes::route`] gives it) to each
/// of its cells, as the vehicle drives it: along the straight line when the path is the
/// straight segment (each cell's centre projected on it), else along the runs between its
/// corners (step by step). The last is the leg's length.
pub fn along_m(grid: &Grid, path: &[Cell]) -> Vec<f64> {
    let xy = |c: Cell| grid.xy_m(c);
    let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
        return Vec::new();
    };
    if is_straight(path) {
        let ([x0, y0], [x1, y1]) = (xy(first), xy(last));
        let len = (x1 - x0).hypot(y1 - y0);
        let (ux, uy) = ((x1 - x0) / len, (y1 - y0) / len);
        return path
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                if k + 1 == path.len() {
                    return len;
                }
                let [x, y] = xy(c);
                ((x - x0) * ux + (y - y0) * uy).clamp(0.0, len)
            })
            .collect();
    }
    let mut d = 0.0;
    let mut out = Vec::with_capacity(path.len());
    for (k, &c) in path.iter().enumerate() {
        if k > 0 {
            let ([a, b], [x, y]) = (xy(path[k - 1]), xy(c));
            d += (x - a).hypot(y - b);
        }
        out.push(d);
    }
    out
}

/// True when `path` (of two cells or more) is the straight segment between its ends: the
/// vehicle drives it as one line.
fn is_straight(path: &[Cell]) -> bool {
    match (path.first(), path.last()) {
        (Some(&a), Some(&b)) if path.len() > 1 => path == segment(a, b).as_slice(),
        _ => false,
    }
}

/// The leading cells of `path` within `metres` of track left (see [`within`]); all of
/// them, with no work, without a budget in metres: what planners scoring candidates call.
pub fn reach(grid: &Grid, path: &[Cell], metres: Option<f64>) -> usize {
    match metres {
        None => path.len(),
        Some(_) => within(grid, path, metres).0,
    }
}

/// True when `metres` of track left (under a budget in metres) reach no other cell: less
/// than the step to a neighbour.
pub fn out_of_metres(grid: &Grid, metres: Option<f64>) -> bool {
    let step = grid.dx_m().min(grid.dy_m());
    metres.is_some_and(|left| left < step * (1.0 - 1e-9))
}

/// How much of `path` a vehicle with `metres` of track left reaches: the number of its
/// leading cells whose distance ([`along_m`]) is within it (all of them without a budget in
/// metres), and the distance to the last of those.
pub fn within(grid: &Grid, path: &[Cell], metres: Option<f64>) -> (usize, f64) {
    let along = along_m(grid, path);
    if along.is_empty() {
        return (0, 0.0);
    }
    let Some(left) = metres else {
        return (path.len(), along.last().copied().unwrap_or(0.0));
    };
    let slack = 1e-9 * grid.dx_m().max(grid.dy_m());
    let n = along
        .iter()
        .take_while(|&&d| d <= left + slack)
        .count()
        .max(1);
    (n, along[n - 1])
}

/// The cells a vehicle steers by along `path` (as [`Routes::route`] gives it): where the
/// step changes direction, then the end. Each run between them is straight along a row, a
/// column or a diagonal, through the centres of the path's cells. The start is not included.
pub fn turns(path: &[Cell]) -> Vec<Cell> {
    let step = |a: Cell, b: Cell| (b.col as i64 - a.col as i64, b.row as i64 - a.row as i64);
    let mut out = Vec::new();
    for k in 1..path.len().saturating_sub(1) {
        if step(path[k - 1], path[k]) != step(path[k], path[k + 1]) {
            out.push(path[k]);
        }
    }
    if let Some(&last) = path.last()
        && path.len() > 1
    {
        out.push(last);
    }
    out
}

/// A cell waiting in the Dijkstra queue: the smallest distance first, then the lowest index.
#[derive(PartialEq)]
struct Queued(f64, u32);

impl Eq for Queued {}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The shortest-path tree over water from `from` (predecessor per cell; [`NONE`] for the
/// start and for cells not reached). Deterministic: ties go to the first relaxation, in
/// the queue's order (distance, then flat index) and the neighbours' fixed order.
fn dijkstra(grid: &Grid, land: &[bool], from: Cell) -> Vec<u32> {
    let n = grid.len();
    let (dx, dy) = steps(grid);
    let diag = dx.hypot(dy);
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![NONE; n];
    let s = grid.index(from);
    if land[s] {
        return prev;
    }
    dist[s] = 0.0;
    let mut heap = BinaryHeap::new();
    heap.push(Queued(0.0, s as u32));
    while let Some(Queued(d, i)) = heap.pop() {
        let i = i as usize;
        if d > dist[i] {
            continue;
        }
        let c = grid.cell(i);
        for (dc, dr) in [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            let Some(nb) = grid.checked_cell(c.col as i64 + dc, c.row as i64 + dr) else {
                continue;
            };
            let j = grid.index(nb);
            if land[j] {
                continue;
            }
            let step = match (dc, dr) {
                (0, _) => dy,
                (_, 0) => dx,
                _ => diag,
            };
            let nd = d + step;
            if nd < dist[j] {
                dist[j] = nd;
                prev[j] = i as u32;
                heap.push(Queued(nd, j as u32));
            }
        }
    }
    prev
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 7 x 5 grid with a wall of land at column 3 from row 1 to row 4 (open at row 0).
    fn walled() -> (Grid, Vec<bool>) {
        let g = Grid::new(7, 5, 10.0, 0.0, 0.0).unwrap();
        let land = g.cells().map(|c| c.col == 3 && c.row >= 1).collect();
        (g, land)
    }

    #[test]
    fn a_clear_segment_is_the_straight_segment() {
        let (g, land) = walled();
        let reach = reachable_from(&g, &land, Cell::new(0, 4));
        let chart = Chart::with_land(&g, &land, &reach);
        let r = chart.routes_from(Cell::new(0, 4));
        assert_eq!(
            r.route(&chart, Cell::new(2, 1)),
            Some(segment(Cell::new(0, 4), Cell::new(2, 1)))
        );
        let open = Chart::open(&g);
        let r = open.routes_from(Cell::new(0, 4));
        assert_eq!(
            r.route(&open, Cell::new(6, 4)),
            Some(segment(Cell::new(0, 4), Cell::new(6, 4)))
        );
    }

    #[test]
    fn a_blocked_segment_goes_round_the_land_by_the_shortest_water_path() {
        let (g, land) = walled();
        let reach = reachable_from(&g, &land, Cell::new(0, 4));
        let chart = Chart::with_land(&g, &land, &reach);
        let r = chart.routes_from(Cell::new(2, 4));
        let path = r.route(&chart, Cell::new(4, 4)).unwrap();
        assert_eq!(path[0], Cell::new(2, 4));
        assert_eq!(*path.last().unwrap(), Cell::new(4, 4));
        assert!(path.iter().all(|&c| !chart.is_land(c)));
        assert!(path.contains(&Cell::new(3, 0)), "through the gap: {path:?}");
        for w in path.windows(2) {
            let (dc, dr) = (w[0].col.abs_diff(w[1].col), w[0].row.abs_diff(w[1].row));
            assert!(dc <= 1 && dr <= 1 && dc + dr > 0, "{w:?}");
        }
        // Up 3 diagonals and straight steps: (2,4)->(2,1)->(3,0)->(4,1)->(4,4) is
        // 3 + sqrt2 + sqrt2 + 3 steps of 10 m; no shorter path exists.
        let length: f64 = path
            .windows(2)
            .map(|w| {
                if w[0].col != w[1].col && w[0].row != w[1].row {
                    2f64.sqrt()
                } else {
                    1.0
                }
            })
            .sum();
        assert!(
            (length - (6.0 + 2.0 * 2f64.sqrt())).abs() < 1e-12,
            "{length}"
        );
    }

    #[test]
    fn the_points_to_steer_by_make_straight_lines_clear_of_land() {
        let (g, land) = walled();
        let reach = reachable_from(&g, &land, Cell::new(0, 4));
        let chart = Chart::with_land(&g, &land, &reach);
        let from = Cell::new(2, 4);
        let r = chart.routes_from(from);
        assert_eq!(
            r.steer(&chart, Cell::new(0, 0)),
            Some(vec![Cell::new(0, 0)])
        );
        assert_eq!(r.steer(&chart, from), Some(vec![from]));
        let points = r.steer(&chart, Cell::new(4, 4)).unwrap();
        assert_eq!(*points.last().unwrap(), Cell::new(4, 4));
        assert!(points.len() >= 3, "{points:?}");
        let mut here = from;
        for &p in &points {
            let line = segment(here, p);
            assert!(line.iter().all(|&c| !chart.is_land(c)), "{here} -> {p}");
            here = p;
        }
        assert_eq!(turns(&[from]), Vec::<Cell>::new());
        let straight = [Cell::new(0, 0), Cell::new(1, 1), Cell::new(2, 2)];
        assert_eq!(turns(&straight), vec![Cell::new(2, 2)]);
    }

    #[test]
    fn a_straight_leg_is_measured_along_its_line_and_a_way_round_land_step_by_step() {
        let (g, land) = walled();
        let line = segment(Cell::new(0, 0), Cell::new(4, 2));
        let along = along_m(&g, &line);
        let len = 40f64.hypot(20.0);
        assert!((along[4] - len).abs() < 1e-12);
        // Cell (1, 1) (the minor axis rounds half up) projects to (10 * 2 + 10 * 1) / |(2, 1)|.
        assert_eq!(line[1], Cell::new(1, 1));
        assert!((along[1] - 30.0 / 5f64.sqrt()).abs() < 1e-12, "{along:?}");
        assert!(along.windows(2).all(|w| w[0] <= w[1]));
        let reach = reachable_from(&g, &land, Cell::new(2, 4));
        let chart = Chart::with_land(&g, &land, &reach);
        let path = chart
            .routes_from(Cell::new(2, 4))
            .route(&chart, Cell::new(4, 4))
            .unwrap();
        let round = along_m(&g, &path);
        let want = 10.0 * (6.0 + 2.0 * 2f64.sqrt());
        assert!((round[path.len() - 1] - want).abs() < 1e-9);
        // 35 m reach the first three steps up the wall (30 m), not the corner beyond.
        assert_eq!(within(&g, &path, Some(35.0)), (4, 30.0));
        assert_eq!(within(&g, &path, None).0, path.len());
        assert!(out_of_metres(&g, Some(9.9)) && !out_of_metres(&g, Some(10.0)));
    }

    #[test]
    fn land_and_cut_off_water_cannot_be_reached() {
        let g = Grid::new(5, 3, 10.0, 0.0, 0.0).unwrap();
        // Column 2 is land from top to bottom: the east is cut off.
        let land: Vec<bool> = g.cells().map(|c| c.col == 2).collect();
        let reach = reachable_from(&g, &land, Cell::new(0, 0));
        let chart = Chart::with_land(&g, &land, &reach);
        assert!(chart.can_visit(Cell::new(1, 2)));
        assert!(!chart.can_visit(Cell::new(2, 1)), "land");
        assert!(!chart.can_visit(Cell::new(4, 1)), "across the land");
        let r = chart.routes_from(Cell::new(0, 0));
        assert_eq!(r.route(&chart, Cell::new(2, 0)), None);
        assert_eq!(r.route(&chart, Cell::new(3, 0)), None);
    }

    #[test]
    fn the_nearest_water_is_nearest_in_metres() {
        // Cells 10 m wide and 30 m tall: a water cell two columns away (20 m) is nearer
        // than one a row away (30 m).
        let g = Grid::local(5, 3, [10.0, 30.0], 0.0, 45.0).unwrap();
        let land: Vec<bool> = g
            .cells()
            .map(|c| !(c == Cell::new(0, 1) || c == Cell::new(2, 0)))
            .collect();
        assert_eq!(
            nearest_water(&g, &land, Cell::new(0, 0)),
            Some(Cell::new(2, 0))
        );
        assert_eq!(
            nearest_water(&g, &land, Cell::new(0, 1)),
            Some(Cell::new(0, 1))
        );
        assert_eq!(nearest_water(&g, &[true; 15], Cell::new(0, 0)), None);
    }
}
