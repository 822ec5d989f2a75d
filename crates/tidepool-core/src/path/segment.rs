//! Segment rasterisation, the one path rule of the study (SPEC.md, "The human side").

use crate::Cell;

/// `n / d` rounded to the nearest integer, halves away from zero (`d > 0`).
fn round_div(n: i64, d: i64) -> i64 {
    debug_assert!(d > 0);
    if n >= 0 {
        (2 * n + d) / (2 * d)
    } else {
        -((-2 * n + d) / (2 * d))
    }
}

/// The cells of the straight segment from `from` to `to`, both ends included, in travel
/// order: one step at a time along the axis with the larger change, the other coordinate
/// following the line, rounded to the nearest cell (halves away from zero). A segment
/// covers `max(|dcol|, |drow|) + 1` cells and consecutive cells are 8-neighbours.
pub fn segment(from: Cell, to: Cell) -> Vec<Cell> {
    let (c0, r0) = (from.col as i64, from.row as i64);
    let (dc, dr) = (to.col as i64 - c0, to.row as i64 - r0);
    let steps = dc.abs().max(dr.abs());
    if steps == 0 {
        return vec![from];
    }
    (0..=steps)
        .map(|t| {
            let (c, r) = if dc.abs() >= dr.abs() {
                (c0 + t * dc.signum(), r0 + round_div(t * dr, steps))
            } else {
                (c0 + round_div(t * dc, steps), r0 + t * dr.signum())
            };
            Cell::new(c as usize, r as usize)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn straight_and_diagonal_segments() {
        let s = segment(Cell::new(0, 20), Cell::new(0, 15));
        assert_eq!(s.len(), 6);
        assert!(s.iter().all(|c| c.col == 0));
        assert_eq!(s[5], Cell::new(0, 15));
        let d = segment(Cell::new(2, 2), Cell::new(5, 5));
        assert_eq!(d, (2..=5).map(|i| Cell::new(i, i)).collect::<Vec<_>>());
        assert_eq!(
            segment(Cell::new(3, 4), Cell::new(3, 4)),
            vec![Cell::new(3, 4)]
        );
    }

    #[test]
    fn minor_axis_rounds_half_away_from_zero() {
        // dr/dc = 1/2: at t = 1 the row is 0.5 -> rounds up to 1.
        let s = segment(Cell::new(0, 0), Cell::new(2, 1));
        assert_eq!(s, vec![Cell::new(0, 0), Cell::new(1, 1), Cell::new(2, 1)]);
        // And the mirrored segment is the same set of cells.
        let back = segment(Cell::new(2, 1), Cell::new(0, 0));
        assert_eq!(
            back,
            vec![Cell::new(2, 1), Cell::new(1, 0), Cell::new(0, 0)]
        );
    }

    fn cell() -> impl Strategy<Value = Cell> {
        (0usize..41, 0usize..21).prop_map(|(c, r)| Cell::new(c, r))
    }

    proptest! {
        #[test]
        fn segment_properties(a in cell(), b in cell()) {
            let s = segment(a, b);
            let dc = (b.col as i64 - a.col as i64).abs();
            let dr = (b.row as i64 - a.row as i64).abs();
            prop_assert_eq!(s.len() as i64, dc.max(dr) + 1);
            prop_assert_eq!(s[0], a);
            prop_assert_eq!(*s.last().unwrap(), b);
            for w in s.windows(2) {
                let ddc = (w[1].col as i64 - w[0].col as i64).abs();
                let ddr = (w[1].row as i64 - w[0].row as i64).abs();
                prop_assert!(ddc <= 1 && ddr <= 1 && ddc + ddr > 0);
            }
            let mut uniq = s.clone();
            uniq.sort();
            uniq.dedup();
            prop_assert_eq!(uniq.len(), s.len());
            // Every cell stays inside the bounding box of the two ends.
            for c in &s {
                prop_assert!(c.col >= a.col.min(b.col) && c.col <= a.col.max(b.col));
                prop_assert!(c.row >= a.row.min(b.row) && c.row <= a.row.max(b.row));
            }
        }
    }
}
