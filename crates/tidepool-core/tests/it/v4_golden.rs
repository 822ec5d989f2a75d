//! V4 against GNU Octave 7.3's `griddata(..., "v4")` on pinned cases made by
//! scripts/golden_v4.m (tests/data/v4_golden.json), and the unit dependence of V4.

use serde::{Deserialize, Deserializer};
use tidepool_core::interp::V4;
use tidepool_core::{Cell, CoordFrame, Grid};

/// Agreement with Octave, relative to max(1, range of the expected values).
const TOL: f64 = 1e-9;

#[derive(Deserialize)]
struct Golden {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    frame: CoordFrame,
    n: usize,
    merged_n: usize,
    cells: Vec<[usize; 2]>,
    #[serde(deserialize_with = "exact_points")]
    points: Vec<[f64; 2]>,
    #[serde(deserialize_with = "exact_reals")]
    values: Vec<f64>,
    #[serde(deserialize_with = "exact_reals")]
    expected: Vec<f64>,
}

/// The script writes reals as "%.17g" strings: str::parse rounds correctly, while
/// serde_json's default number parser can be one ulp off.
fn parse_real<E: serde::de::Error>(s: &str) -> Result<f64, E> {
    s.parse().map_err(|e| E::custom(format!("{s:?}: {e}")))
}

fn exact_reals<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let raw = Vec::<String>::deserialize(d)?;
    raw.iter().map(|s| parse_real(s)).collect()
}

fn exact_points<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let raw = Vec::<[String; 2]>::deserialize(d)?;
    raw.iter()
        .map(|[x, y]| Ok([parse_real(x)?, parse_real(y)?]))
        .collect()
}

fn golden() -> Golden {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/v4_golden.json");
    let text = std::fs::read_to_string(path).expect("golden file");
    serde_json::from_str(&text).expect("golden JSON")
}

fn span(v: &[f64]) -> f64 {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi - lo
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn matches_octave_griddata_v4() {
    let grid = Grid::paper();
    let g = golden();
    assert_eq!(g.cases.len(), 8);
    for c in &g.cases {
        assert_eq!(c.points.len(), c.n, "{}", c.name);
        // The script's coordinates are Grid::coords bit for bit.
        for (cell, p) in c.cells.iter().zip(&c.points) {
            assert_eq!(
                grid.coords(Cell::new(cell[0], cell[1]), c.frame),
                *p,
                "{}",
                c.name
            );
        }
        let fit = V4::fit(&c.points, &c.values).unwrap();
        assert_eq!(fit.merged_points(), c.merged_n, "{}", c.name);
        let est = fit.evaluate(&grid.all_coords(c.frame));
        assert_eq!(est.len(), c.expected.len());
        let scale = span(&c.expected).max(1.0);
        let err = max_abs_diff(&est, &c.expected) / scale;
        println!(
            "{}: max |rust - octave| / scale = {err:.3e}, rcond {:.2e}",
            c.name,
            fit.rcond()
        );
        assert!(err <= TOL, "{}: {err:e}", c.name);
    }
}

#[test]
fn duplicates_cases_really_hold_duplicates() {
    for c in golden().cases.iter().filter(|c| c.name.ends_with("_dup")) {
        assert!(c.merged_n < c.n, "{}", c.name);
        let mut cells = c.cells.clone();
        cells.sort_unstable();
        cells.dedup();
        assert_eq!(cells.len(), c.merged_n, "{}", c.name);
    }
}

#[test]
fn estimates_depend_on_the_units_but_both_are_exact_at_the_samples() {
    let grid = Grid::paper();
    let g = golden();
    for n in [10, 30, 190] {
        let m = g
            .cases
            .iter()
            .find(|c| c.name == format!("m_n{n}"))
            .unwrap();
        let d = g
            .cases
            .iter()
            .find(|c| c.name == format!("deg_n{n}"))
            .unwrap();
        assert_eq!(m.cells, d.cells);
        assert_eq!(m.values, d.values);
        let fm = V4::fit(&m.points, &m.values).unwrap();
        let fd = V4::fit(&d.points, &d.values).unwrap();
        let tol = 1e-9 * span(&m.values);
        for (f, c) in [(&fm, m), (&fd, d)] {
            let at = f.evaluate(&c.points);
            assert!(max_abs_diff(&at, &c.values) <= tol, "{} not exact", c.name);
        }
        let em = fm.evaluate(&grid.all_coords(CoordFrame::M));
        let ed = fd.evaluate(&grid.all_coords(CoordFrame::Deg));
        let gap = max_abs_diff(&em, &ed);
        println!("n = {n}: max |V4_m - V4_deg| over the grid = {gap:.4}");
        // Far beyond rounding: the frames give different interpolants.
        assert!(gap > 1e-2, "n = {n}: frames agree to {gap:e}");
    }
}

#[test]
fn lattice_and_off_lattice_batches_both_match_octave() {
    let grid = Grid::paper();
    for c in &golden().cases {
        let fit = V4::fit(&c.points, &c.values).unwrap();
        let mut q = grid.all_coords(c.frame);
        assert!(fit.evaluates_on_lattice(&q), "{}", c.name);
        // A query an irrational fraction of a cell off the grid (a third would only make a
        // finer lattice) sends the whole batch down the direct path.
        let off = (q[1][0] - q[0][0]) / std::f64::consts::SQRT_2;
        q.push([q[0][0] + off, q[0][1]]);
        assert!(!fit.evaluates_on_lattice(&q), "{}", c.name);
        let est = fit.evaluate(&q);
        let scale = span(&c.expected).max(1.0);
        let err = max_abs_diff(&est[..c.expected.len()], &c.expected) / scale;
        assert!(err <= TOL, "{} (direct path): {err:e}", c.name);
        let gap = max_abs_diff(&est[..861], &fit.evaluate(&q[..861])) / scale;
        println!("{}: |direct - lattice| / scale = {gap:.2e}", c.name);
        match c.frame {
            CoordFrame::M | CoordFrame::Grid => assert_eq!(gap, 0.0, "{}", c.name),
            CoordFrame::Deg => assert!(gap <= 1e-11, "{}: {gap:e}", c.name),
        }
    }
}
