//! Error metrics of a reconstruction against the truth (SPEC.md, "Evaluation").

use crate::{Error, Field, Result};

/// The sample counts at which the over-time series refits: 20, 40, ..., 180, then 190.
pub const OVER_TIME_CHECKPOINTS: [usize; 10] = [20, 40, 60, 80, 100, 120, 140, 160, 180, 190];

fn sse(estimate: &Field, truth: &Field) -> Result<f64> {
    if estimate.grid() != truth.grid() {
        return Err(Error::invalid(
            "estimate",
            "estimate and truth are on different grids",
        ));
    }
    // Land cells of the truth are never scored.
    Ok(estimate
        .values()
        .iter()
        .zip(truth.values())
        .enumerate()
        .filter(|&(i, _)| !truth.is_land_index(i))
        .map(|(_, (e, t))| (e - t) * (e - t))
        .sum())
}

/// Root mean squared error over the truth's water cells (all cells without land):
/// sqrt(SSE / N).
pub fn rmse(estimate: &Field, truth: &Field) -> Result<f64> {
    Ok((sse(estimate, truth)? / truth.water_count() as f64).sqrt())
}

/// The paper's unit (its `calc_RMSE`): sqrt(SSE) / N over the water cells, which Table 1
/// reports. It equals `rmse / sqrt(N)`; on the 861-cell grid, 1/29.34 of the true RMSE.
pub fn paper_unit(estimate: &Field, truth: &Field) -> Result<f64> {
    Ok(sse(estimate, truth)?.sqrt() / truth.water_count() as f64)
}

/// Sample counts at which to refit for a run of `n` samples: the checkpoints up to `n`,
/// plus `n` itself when the run ended between checkpoints.
pub fn checkpoints_for(n: usize) -> Vec<usize> {
    let mut cps: Vec<usize> = OVER_TIME_CHECKPOINTS
        .iter()
        .copied()
        .filter(|&c| c <= n)
        .collect();
    if n > 0 && cps.last() != Some(&n) && n < *OVER_TIME_CHECKPOINTS.last().unwrap() {
        cps.push(n);
    }
    cps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Grid;

    #[test]
    fn closed_form_values() {
        let g = Grid::paper();
        let truth = Field::new(g, vec![1.0; g.len()]).unwrap();
        let est = Field::new(g, vec![3.0; g.len()]).unwrap();
        assert!((rmse(&est, &truth).unwrap() - 2.0).abs() < 1e-12);
        let expect = (4.0 * 861.0f64).sqrt() / 861.0;
        assert!((paper_unit(&est, &truth).unwrap() - expect).abs() < 1e-15);
        assert_eq!(rmse(&truth, &truth).unwrap(), 0.0);
    }

    #[test]
    fn land_cells_are_never_scored() {
        let g = Grid::new(4, 2, 10.0, 0.0, 0.0).unwrap();
        let land = vec![true, false, false, false, false, false, false, true];
        let truth =
            Field::with_land(g, vec![0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0], land).unwrap();
        // The estimate is 3 on water (error 2) and wildly off on land.
        let mut v = vec![3.0; 8];
        v[0] = 1e9;
        v[7] = -1e9;
        let est = Field::new(g, v).unwrap();
        assert_eq!(truth.water_count(), 6);
        assert!((rmse(&est, &truth).unwrap() - 2.0).abs() < 1e-12);
        let expect = (4.0 * 6.0f64).sqrt() / 6.0;
        assert!((paper_unit(&est, &truth).unwrap() - expect).abs() < 1e-15);
    }

    #[test]
    fn checkpoints() {
        assert_eq!(checkpoints_for(190), OVER_TIME_CHECKPOINTS.to_vec());
        assert_eq!(checkpoints_for(45), vec![20, 40, 45]);
        assert_eq!(checkpoints_for(10), vec![10]);
        assert_eq!(
            checkpoints_for(185),
            vec![20, 40, 60, 80, 100, 120, 140, 160, 180, 185]
        );
    }
}
