//! `mi`: the waypoint whose segment's new cells share the most information with the rest of
//! the unrevealed water, per newly revealed cell (the mutual-information criterion of
//! Krause, Singh & Guestrin 2008, applied to segments).
//!
//! Before each waypoint the planner GP is refitted from the paper's start (as `entropy` and
//! `variance_rate` do) and its hyperparameters are held fixed for the decision. Let Sigma be
//! the latent posterior covariance given the samples so far (formed over the unrevealed
//! cells only, the only ones the score reads), sn2 the
//! fitted noise variance, B the cells not yet revealed and S ⊂ B the cells a candidate
//! segment newly reveals. The score is the mutual information between noisy observations of
//! S and of the rest of the unrevealed cells, given the data, per new cell:
//!
//!   I(y_S; y_{B\S} | data) = 1/2 log det(Sigma_SS + sn2 I) + 1/2 log det(P_SS),
//!   with P = (Sigma_BB + sn2 I)^-1,
//!
//! since Cov(y_S | y_{B\S}, data) = (P_SS)^-1 (the inverse of a block of a precision matrix
//! is the conditional covariance); the score is I / |S|. A segment scores well when its cells
//! are uncertain *and* tell much about cells that stay unrevealed: unlike entropy, which
//! favours the most uncertain cells (often on the border of the grid, with few neighbours),
//! MI favours the interior of unexplored areas.
//!
//! The noise sn2 is what makes this computable: the latent SE posterior on a 10 m grid with
//! ell ~ 55 m is numerically singular, so the latent form I(f_S; f_{B\S}) of the paper
//! cannot be evaluated stably, while Sigma_BB + sn2 I has its eigenvalues bounded below by
//! sn2. Should its Cholesky still fail (a tiny fitted sn2, rounding in Sigma), an
//! escalating jitter is added to the noise, used in both terms so that the score remains a
//! mutual information, and the decision's note says so; if no jitter helps, the waypoint is
//! random, with the reason.
//!
//! P is formed once per waypoint. When the samples are exactly the revealed cells (the
//! missions' rule), P is the unrevealed block of the inverse of the noisy prior covariance
//! over the whole grid, which the SE kernel's Kronecker structure gives from two small
//! eigendecompositions ([`GridInverse`]); otherwise by one Cholesky and one inverse of order
//! |B| <= 861 (faer). Each candidate then needs only two |S| x |S| log-determinants.
//! Candidates keep `variance_rate`'s pace (at least ceil(budget left / waypoints left) new
//! cells), ties go to the first candidate in cell order, and the first waypoint (no data
//! yet) is random.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, MatRef, Par};

use super::algebra::cholesky::logdet_spd;
use super::algebra::kronecker::{AxisCorrelations, GridInverse};
use super::algebra::pair_index;
use super::variance_rate::paced_candidates;
use super::{Decision, Planner, StepNote, best_scored, fit_or_fallback, random_cell};
use crate::gp::{Gp, GpConfig, Kernel};
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{CoordFrame, Grid, Result};

/// Plans by mutual information with the unrevealed cells per newly revealed cell (see the
/// module documentation).
#[derive(Debug, Clone)]
pub struct Mi {
    /// The planner's GP (the paper's planner GP, refitted before every waypoint).
    pub gp: GpConfig,
    sigma: Mat<f64>,
}

impl Mi {
    /// An MI planner with GP configuration `gp`.
    pub fn new(gp: GpConfig) -> Self {
        Mi {
            gp,
            sigma: Mat::zeros(0, 0),
        }
    }
}

impl Default for Mi {
    fn default() -> Self {
        Mi::new(GpConfig::planner())
    }
}

/// Jitters tried on top of sn2, relative to the mean prior-plus-noise variance of B.
const JITTERS: [f64; 6] = [0.0, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2];

/// The precision of the noisy observations of the unrevealed cells B given the data,
/// P = (Sigma_BB + noise I)^-1, from which every candidate's MI follows.
#[derive(Debug, Clone)]
struct Precision {
    /// Position of each grid cell in B (`usize::MAX` for a revealed cell).
    pos: Vec<usize>,
    /// P, lower triangle (faer's inverse writes only it).
    p: Mat<f64>,
    /// sn2 plus the jitter that was needed.
    noise: f64,
    /// The jitter added to sn2 (0 when none was needed).
    jitter: f64,
}

impl Precision {
    /// P for the cells `b` (flat indices into `sigma`) with noise variance `sn2`, adding the
    /// first of [`JITTERS`] that lets the Cholesky succeed; `None` if none does.
    fn new(sigma: MatRef<'_, f64>, b: &[usize], sn2: f64) -> Option<Precision> {
        let nb = b.len();
        let mut pos = vec![usize::MAX; sigma.nrows()];
        for (k, &i) in b.iter().enumerate() {
            pos[i] = k;
        }
        let scale = b.iter().map(|&i| sigma[(i, i)]).sum::<f64>() / nb.max(1) as f64 + sn2;
        let req = llt::factor::cholesky_in_place_scratch::<f64>(nb, Par::Seq, Default::default())
            .or(llt::inverse::inverse_scratch::<f64>(nb, Par::Seq));
        let mut buf = MemBuffer::new(req);
        let mut chol = Mat::<f64>::zeros(nb, nb);
        for rel in JITTERS {
            let jitter = rel * scale;
            let noise = sn2 + jitter;
            if !(noise.is_finite() && noise > 0.0) {
                continue;
            }
            for j in 0..nb {
                for i in j..nb {
                    chol[(i, j)] = sigma[(b[i], b[j])];
                }
                chol[(j, j)] += noise;
            }
            let ok = llt::factor::cholesky_in_place(
                chol.as_mut(),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .is_ok();
            // faer's Cholesky stops at a non-positive pivot but lets NaN through.
            if ok && (0..nb).all(|j| chol[(j, j)].is_finite() && chol[(j, j)] > 0.0) {
                let mut p = Mat::<f64>::zeros(nb, nb);
                llt::inverse::inverse(p.as_mut(), chol.as_ref(), Par::Seq, MemStack::new(&mut buf));
                return Some(Precision {
                    pos,
                    p,
                    noise,
                    jitter,
                });
            }
        }
        None
    }

    /// P by the grid's structure instead of a Cholesky of order |B|. When the samples are
    /// exactly the revealed cells (one each, at the cell centres, no jitter in the fit) and
    /// B is every other cell (no land), the
    /// data and B together are the whole grid, so P = (Sigma_BB + sn2 I)^-1, the inverse of
    /// a Schur complement, is the B block of J^-1 with J = sf2 R + sn2 I over the whole grid
    /// ([`GridInverse`]): it does not depend on which cells are revealed. `unrevealed` are
    /// B's cells (flat indices, in flat order) and `gp` the fit on the samples; `None` when
    /// the identity does not apply (a kernel other than SE, jitter in the fit, training
    /// points other than the revealed cells) or [`GridInverse::new`] refuses.
    fn on_grid(grid: &Grid, gp: &Gp, unrevealed: &[usize], revealed: &[bool]) -> Option<Precision> {
        let h = gp.hyper();
        let revealed_count = revealed.iter().filter(|&&r| r).count();
        if gp.kernel != Kernel::Se
            || unrevealed.len() + revealed_count != grid.len()
            || gp.report().jitter != 0.0
            || !samples_are_the_revealed_cells(grid, &gp.x, revealed)
        {
            return None;
        }
        let inverse = GridInverse::new(&AxisCorrelations::se(grid, h.ell), h.sf2, h.sn2)?;
        let nb = unrevealed.len();
        let (cols, rows) = (grid.cols(), grid.rows());
        // B's cells of each row: (place in B, column).
        let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); rows];
        for (k, &i) in unrevealed.iter().enumerate() {
            by_row[i / cols].push((k, i % cols));
        }
        let mut p = Mat::<f64>::zeros(nb, nb);
        let blocks = inverse.row_blocks();
        for r1 in 0..rows {
            for r2 in 0..=r1 {
                let m = blocks.col_as_slice(pair_index(r1, r2));
                for &(k1, c1) in &by_row[r1] {
                    for &(k2, c2) in &by_row[r2] {
                        if k2 <= k1 {
                            p[(k1, k2)] = m[c1 + c2 * cols];
                        }
                    }
                }
            }
        }
        Some(Precision {
            pos: (0..nb).collect(),
            p,
            noise: gp.hyper().sn2,
            jitter: 0.0,
        })
    }

    /// I(y_S; y_{B\S} | data) for the cells `s` (flat indices, all in B, distinct);
    /// `None` if a cell is not in B or a small factorisation fails.
    fn mutual_information(&self, sigma: MatRef<'_, f64>, s: &[usize]) -> Option<f64> {
        let at: Vec<usize> = s.iter().map(|&i| self.pos[i]).collect();
        if at.contains(&usize::MAX) {
            return None;
        }
        let mut work = Vec::new();
        let prior = logdet_spd(
            s.len(),
            |i, j| sigma[(s[i], s[j])] + if i == j { self.noise } else { 0.0 },
            &mut work,
        )?;
        let given_rest = logdet_spd(
            s.len(),
            |i, j| {
                let (a, b) = (at[i].max(at[j]), at[i].min(at[j]));
                self.p[(a, b)]
            },
            &mut work,
        )?;
        Some(0.5 * (prior + given_rest))
    }

    /// The score: the mutual information per new cell (`None` for no cells).
    fn score(&self, sigma: MatRef<'_, f64>, s: &[usize]) -> Option<f64> {
        if s.is_empty() {
            return None;
        }
        self.mutual_information(sigma, s)
            .map(|mi| mi / s.len() as f64)
    }
}

/// True when the training points `x` are the centres of exactly the revealed cells, each
/// once (then data and unrevealed cells partition the grid).
fn samples_are_the_revealed_cells(grid: &Grid, x: &[[f64; 2]], revealed: &[bool]) -> bool {
    let mut seen = vec![false; grid.len()];
    let s = crate::GRID_UNITS_PER_CELL;
    for p in x {
        let (c, r) = ((p[0] / s).round(), (p[1] / s).round());
        let Some(cell) = grid.checked_cell(c as i64, r as i64) else {
            return false;
        };
        let i = grid.index(cell);
        if grid.xy_grid(cell) != *p || !revealed[i] || seen[i] {
            return false;
        }
        seen[i] = true;
    }
    x.len() == revealed.iter().filter(|&&r| r).count()
}

impl Planner for Mi {
    fn name(&self) -> &str {
        "mi"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let gp = match fit_or_fallback(view, &self.gp, rng) {
            Ok(gp) => gp,
            Err(d) => return Ok(*d),
        };
        let grid = view.grid;
        // Both S and B lie in the unrevealed cells: Sigma over them only (the revealed
        // cells' rows would never be read), indexed by their place in `unrevealed`. Land is
        // never revealed and never scored: no part of B.
        let land = view.chart.land();
        let unrevealed: Vec<usize> = (0..grid.len())
            .filter(|&i| !view.revealed[i] && !land.is_some_and(|l| l[i]))
            .collect();
        let mut place = vec![usize::MAX; grid.len()];
        for (k, &i) in unrevealed.iter().enumerate() {
            place[i] = k;
        }
        let all = grid.all_coords(CoordFrame::Grid);
        let coords: Vec<[f64; 2]> = unrevealed.iter().map(|&i| all[i]).collect();
        gp.posterior_covariance_into(&coords, &mut self.sigma);
        let sigma = self.sigma.as_ref();
        let sn2 = gp.hyper().sn2;
        let b: Vec<usize> = (0..unrevealed.len()).collect();
        let prec = Precision::on_grid(grid, &gp, &unrevealed, view.revealed)
            .or_else(|| Precision::new(sigma, &b, sn2));
        let Some(prec) = prec else {
            return Ok(Decision {
                waypoint: random_cell(view, rng),
                fit: Some(gp.report().clone()),
                suggestion: None,
                note: Some(StepNote::PrecisionFailed {
                    cells: unrevealed.len(),
                    jitter: JITTERS[JITTERS.len() - 1],
                }),
            });
        };
        let scored = paced_candidates(view).into_iter().map(|(cell, s)| {
            let local: Option<Vec<usize>> = s
                .iter()
                .map(|&i| Some(place[i]).filter(|&k| k != usize::MAX))
                .collect();
            let score = local.and_then(|s| prec.score(sigma, &s));
            (cell, score.unwrap_or(f64::NAN))
        });
        let mut d = best_scored(scored, &gp, view, rng);
        if prec.jitter > 0.0 {
            d.note = Some(StepNote::PrecisionJitter {
                jitter: prec.jitter,
                sn2,
                then: d.note.take().map(Box::new),
            });
        }
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A covariance matrix from its lower triangle, by rows.
    fn sym(n: usize, lower: &[f64]) -> Mat<f64> {
        let mut m = Mat::<f64>::zeros(n, n);
        let mut k = 0;
        for i in 0..n {
            for j in 0..=i {
                m[(i, j)] = lower[k];
                m[(j, i)] = lower[k];
                k += 1;
            }
        }
        m
    }

    /// log det of a small matrix given in full, by Cholesky.
    fn logdet(a: &Mat<f64>, idx: &[usize]) -> f64 {
        logdet_spd(idx.len(), |i, j| a[(idx[i], idx[j])], &mut Vec::new()).unwrap()
    }

    #[test]
    fn mi_on_a_3_point_case_equals_its_closed_form() {
        let sigma = sym(3, &[2.0, 0.9, 1.5, -0.4, 0.6, 1.2]);
        let sn2 = 0.3;
        let all = [0, 1, 2];
        let prec = Precision::new(sigma.as_ref(), &all, sn2).unwrap();
        assert_eq!(prec.jitter, 0.0);

        // S = {0}: 1/2 ln((s00 + sn2) / (s00 + sn2 - c^T M^-1 c)), M = Sigma_RR + sn2 I.
        let (m11, m12, m22) = (sigma[(1, 1)] + sn2, sigma[(1, 2)], sigma[(2, 2)] + sn2);
        let (c1, c2) = (sigma[(0, 1)], sigma[(0, 2)]);
        let det = m11 * m22 - m12 * m12;
        let quad = (m22 * c1 * c1 - 2.0 * m12 * c1 * c2 + m11 * c2 * c2) / det;
        let a00 = sigma[(0, 0)] + sn2;
        let closed = 0.5 * (a00 / (a00 - quad)).ln();
        let mi = prec.mutual_information(sigma.as_ref(), &[0]).unwrap();
        assert!((mi - closed).abs() <= 1e-12, "{mi} vs {closed}");
        assert!(closed > 0.0);
        // The score is per new cell: one cell here.
        assert_eq!(prec.score(sigma.as_ref(), &[0]), Some(mi));

        // S = {0, 2}, R = {1}: 1/2 ln(det A_S det A_R / det A) with A = Sigma + sn2 I.
        let mut a = sigma.clone();
        for i in 0..3 {
            a[(i, i)] += sn2;
        }
        let closed2 = 0.5 * (logdet(&a, &[0, 2]) + logdet(&a, &[1]) - logdet(&a, &all));
        let mi2 = prec.mutual_information(sigma.as_ref(), &[0, 2]).unwrap();
        assert!((mi2 - closed2).abs() <= 1e-12, "{mi2} vs {closed2}");
        // Order of the cells does not matter; the score divides by |S| = 2.
        let mi2r = prec.mutual_information(sigma.as_ref(), &[2, 0]).unwrap();
        assert!((mi2r - mi2).abs() <= 1e-12);
        assert!((prec.score(sigma.as_ref(), &[0, 2]).unwrap() - mi2 / 2.0).abs() <= 1e-15);
        // Revealing all of B leaves nothing to inform: MI 0.
        let mi3 = prec.mutual_information(sigma.as_ref(), &all).unwrap();
        assert!(mi3.abs() <= 1e-12, "{mi3}");
    }

    #[test]
    fn mi_restricted_to_the_unrevealed_cells_ignores_the_revealed_ones() {
        // B = {0, 1, 3} of 4 cells: the same as the 3-cell problem on B alone.
        let sigma = sym(4, &[2.0, 0.9, 1.5, 0.7, 0.2, 1.1, -0.4, 0.6, 0.3, 1.2]);
        let sn2 = 0.25;
        let b = [0, 1, 3];
        let sub = Mat::from_fn(3, 3, |i, j| sigma[(b[i], b[j])]);
        let full = Precision::new(sigma.as_ref(), &b, sn2).unwrap();
        let alone = Precision::new(sub.as_ref(), &[0, 1, 2], sn2).unwrap();
        let x = full.mutual_information(sigma.as_ref(), &[3, 0]).unwrap();
        let y = alone.mutual_information(sub.as_ref(), &[2, 0]).unwrap();
        assert!((x - y).abs() <= 1e-12, "{x} vs {y}");
        // A revealed cell is not a candidate cell.
        assert_eq!(full.mutual_information(sigma.as_ref(), &[2]), None);
    }

    /// I(y_S; y_{B\S} | data) = H(y_S | data) - H(y_S | data, y_{B\S}): checked against a
    /// fresh GP (new Cholesky) on the samples plus every other unrevealed cell, at the same
    /// hyperparameters.
    #[test]
    fn mi_equals_the_entropy_drop_of_a_fresh_posterior_on_the_rest() {
        use crate::gp::{Gp, Hyper, Tuning};
        let g = crate::Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let xy: Vec<[f64; 2]> = g.cells().map(|c| g.xy_grid(c)).collect();
        let seen: Vec<usize> = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0)]
            .iter()
            .map(|&(c, r)| g.index(crate::Cell::new(c, r)))
            .collect();
        let h = Hyper {
            ell: 25.0,
            sf2: 4.0,
            sn2: 0.05,
        };
        let fixed = GpConfig {
            tuning: Tuning::Fixed,
            init: h,
            ..GpConfig::planner()
        };
        let x: Vec<[f64; 2]> = seen.iter().map(|&i| xy[i]).collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
        let sigma = Gp::fit(&x, &y, &fixed).unwrap().posterior_covariance(&xy);
        let b: Vec<usize> = (0..g.len()).filter(|i| !seen.contains(i)).collect();
        let prec = Precision::new(sigma.as_ref(), &b, h.sn2).unwrap();
        assert_eq!(prec.jitter, 0.0);
        let noisy = |m: &Mat<f64>, idx: &[usize]| {
            logdet_spd(
                idx.len(),
                |i, j| m[(idx[i], idx[j])] + if i == j { h.sn2 } else { 0.0 },
                &mut Vec::new(),
            )
            .unwrap()
        };
        for s in [
            vec![g.index(crate::Cell::new(4, 4))],
            vec![20, 21, 22, 30],
            vec![9, 53, 40],
        ] {
            let mi = prec.mutual_information(sigma.as_ref(), &s).unwrap();
            let mut x2 = x.clone();
            let mut y2 = y.clone();
            for &i in b.iter().filter(|i| !s.contains(i)) {
                x2.push(xy[i]);
                y2.push(0.0);
            }
            let xs: Vec<[f64; 2]> = s.iter().map(|&i| xy[i]).collect();
            let after = Gp::fit(&x2, &y2, &fixed).unwrap().posterior_covariance(&xs);
            let all: Vec<usize> = (0..s.len()).collect();
            let brute = 0.5 * (noisy(&sigma, &s) - noisy(&after, &all));
            assert!(
                (mi - brute).abs() <= 1e-9 * brute.abs().max(1.0),
                "{s:?}: {mi} vs {brute}"
            );
            assert!(mi > 0.0);
        }
    }

    /// The samples of the test grid's missions: these cells, with values.
    fn grid_case(
        seen: &[(usize, usize)],
        h: crate::gp::Hyper,
    ) -> (crate::Grid, Vec<bool>, Vec<[f64; 2]>, Vec<f64>, GpConfig) {
        let g = crate::Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let mut revealed = vec![false; g.len()];
        let x: Vec<[f64; 2]> = seen
            .iter()
            .map(|&(c, r)| {
                revealed[g.index(crate::Cell::new(c, r))] = true;
                g.xy_grid(crate::Cell::new(c, r))
            })
            .collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.9).cos() * 2.0).collect();
        let fixed = GpConfig {
            tuning: crate::gp::Tuning::Fixed,
            init: h,
            ..GpConfig::planner()
        };
        (g, revealed, x, y, fixed)
    }

    /// The grid form's P (the B block of J^-1 over the whole grid, by Kronecker eigenvectors)
    /// equals the inverse of Sigma_BB + sn2 I formed from the posterior by a Cholesky.
    #[test]
    fn the_grid_form_of_p_equals_the_inverse_of_the_noisy_posterior_covariance() {
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0), (4, 4), (5, 2)];
        for h in [
            crate::gp::Hyper {
                ell: 25.0,
                sf2: 4.0,
                sn2: 0.05,
            },
            crate::gp::Hyper {
                ell: 55.0,
                sf2: 2.7,
                sn2: 2.7e-5,
            },
            crate::gp::Hyper {
                ell: 8.0,
                sf2: 1.0,
                sn2: 0.3,
            },
        ] {
            let (g, revealed, x, y, cfg) = grid_case(&seen, h);
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let b: Vec<usize> = (0..g.len()).filter(|&i| !revealed[i]).collect();
            let coords: Vec<[f64; 2]> = b.iter().map(|&i| g.xy_grid(g.cell(i))).collect();
            let sigma = gp.posterior_covariance(&coords);
            let local: Vec<usize> = (0..b.len()).collect();
            let direct = Precision::new(sigma.as_ref(), &local, h.sn2).unwrap();
            let grid = Precision::on_grid(&g, &gp, &b, &revealed).expect("grid form applies");
            let scale = (0..b.len()).map(|k| direct.p[(k, k)]).fold(0.0, f64::max);
            for k2 in 0..b.len() {
                for k1 in k2..b.len() {
                    let (a, d) = (grid.p[(k1, k2)], direct.p[(k1, k2)]);
                    assert!(
                        (a - d).abs() <= 1e-8 * scale,
                        "{h:?} ({k1}, {k2}): grid {a} vs direct {d}"
                    );
                }
            }
            for s in [vec![0], vec![3, 4, 5], vec![10, 20, 30, 40]] {
                let (a, d) = (
                    grid.score(sigma.as_ref(), &s).unwrap(),
                    direct.score(sigma.as_ref(), &s).unwrap(),
                );
                assert!(
                    (a - d).abs() <= 1e-8 * d.abs().max(1.0),
                    "{h:?} {s:?}: {a} vs {d}"
                );
            }
        }
    }

    /// The identity needs the samples to be the revealed cells, once each, under SE and
    /// without jitter: otherwise the planner takes the Cholesky.
    #[test]
    fn the_grid_form_is_refused_where_its_identity_does_not_hold() {
        let h = crate::gp::Hyper {
            ell: 25.0,
            sf2: 4.0,
            sn2: 0.05,
        };
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1)];
        let (g, revealed, x, y, cfg) = grid_case(&seen, h);
        let b: Vec<usize> = (0..g.len()).filter(|&i| !revealed[i]).collect();
        let gp = Gp::fit(&x, &y, &cfg).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_some());
        // A cell sampled twice.
        let (mut x2, mut y2) = (x.clone(), y.clone());
        x2.push(x[1]);
        y2.push(0.5);
        let gp = Gp::fit(&x2, &y2, &cfg).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_none());
        // A revealed cell without its sample.
        let gp = Gp::fit(&x[..3], &y[..3], &cfg).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_none());
        // A sample off the cell centres.
        let mut x3 = x.clone();
        x3[2][0] += 0.5;
        let gp = Gp::fit(&x3, &y, &cfg).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_none());
        // A Matern kernel does not factorise over the axes.
        let matern = GpConfig {
            kernel: Kernel::Matern52,
            ..cfg
        };
        let gp = Gp::fit(&x, &y, &matern).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_none());
        // Noise too small beside the signal for the eigenvalues' rounding.
        let tiny = GpConfig {
            init: crate::gp::Hyper { sn2: 1e-7, ..h },
            ..cfg
        };
        let gp = Gp::fit(&x, &y, &tiny).unwrap();
        assert!(Precision::on_grid(&g, &gp, &b, &revealed).is_none());
    }

    #[test]
    fn mi_is_nonnegative_and_zero_when_the_segment_is_independent_of_the_rest() {
        // A random covariance G G^T / n of 12 cells, several segments.
        let n = 12;
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let g = Mat::from_fn(n, n, |_, _| next());
        let sigma = Mat::from_fn(n, n, |i, j| {
            (0..n).map(|k| g[(i, k)] * g[(j, k)]).sum::<f64>() / n as f64
        });
        let b: Vec<usize> = (0..n).collect();
        let prec = Precision::new(sigma.as_ref(), &b, 0.01).unwrap();
        for s in [vec![0], vec![3, 4], vec![1, 5, 9], vec![2, 6, 7, 8, 10, 11]] {
            let mi = prec.mutual_information(sigma.as_ref(), &s).unwrap();
            assert!(mi > 0.0, "{s:?}: {mi}");
        }

        // Block diagonal: cells {0, 1, 2} independent of {3, 4, 5}.
        let mut block = Mat::<f64>::zeros(6, 6);
        let a = sym(3, &[2.0, 0.9, 1.5, -0.4, 0.6, 1.2]);
        let c = sym(3, &[1.0, 0.5, 0.8, 0.2, 0.1, 0.6]);
        for i in 0..3 {
            for j in 0..3 {
                block[(i, j)] = a[(i, j)];
                block[(i + 3, j + 3)] = c[(i, j)];
            }
        }
        let prec = Precision::new(block.as_ref(), &[0, 1, 2, 3, 4, 5], 0.1).unwrap();
        let zero = prec.mutual_information(block.as_ref(), &[0, 1, 2]).unwrap();
        assert!(zero.abs() <= 1e-12, "{zero}");
        let zero = prec.mutual_information(block.as_ref(), &[5, 4, 3]).unwrap();
        assert!(zero.abs() <= 1e-12, "{zero}");
        // Within a block it is positive.
        assert!(prec.mutual_information(block.as_ref(), &[0]).unwrap() > 0.0);
    }

    #[test]
    fn a_numerically_singular_covariance_is_regularised_by_the_noise_or_jitter() {
        // Rank one: the latent MI is undefined, the noisy one finite.
        let v = [1.0, 0.999, 0.998, 0.997];
        let sigma = Mat::from_fn(4, 4, |i, j| v[i] * v[j]);
        let prec = Precision::new(sigma.as_ref(), &[0, 1, 2, 3], 1e-3).unwrap();
        assert_eq!(prec.jitter, 0.0);
        let mi = prec.mutual_information(sigma.as_ref(), &[1]).unwrap();
        assert!(mi.is_finite() && mi > 0.0);
        // With no noise at all the Cholesky fails and the jitter takes over, no panic.
        let prec = Precision::new(sigma.as_ref(), &[0, 1, 2, 3], 0.0).unwrap();
        assert!(prec.jitter > 0.0);
        assert!(
            prec.mutual_information(sigma.as_ref(), &[1])
                .unwrap()
                .is_finite()
        );
        // NaN in Sigma: no jitter helps, None.
        let mut bad = sigma.clone();
        bad[(2, 1)] = f64::NAN;
        assert!(Precision::new(bad.as_ref(), &[0, 1, 2, 3], 1e-3).is_none());
    }

    #[test]
    fn an_mi_mission_stays_within_its_budget_and_waypoints() {
        let run = crate::planner::small_mission_keeps_the_rules(&mut Mi::default());
        assert_eq!(run.who, "mi");
    }

    /// The planner forms Sigma over the unrevealed cells only; every waypoint of a mission
    /// is still the one the scores over the whole grid's Sigma choose.
    #[test]
    fn each_waypoint_is_the_argmax_of_the_scores_over_the_whole_grid() {
        let run = crate::planner::small_mission_keeps_the_rules(&mut Mi::default());
        let (field, cfg) = crate::planner::small_mission();
        let g = *field.grid();
        let mut m = crate::path::Mission::new(field, cfg).unwrap();
        let mut rng = crate::rng::stream(0, "unused", 0);
        m.tell(run.waypoints[0]).unwrap();
        for &next in &run.waypoints[1..] {
            let view = m.view();
            let gp = fit_or_fallback(&view, &GpConfig::planner(), &mut rng).unwrap();
            let full = gp.posterior_covariance(&g.all_coords(CoordFrame::Grid));
            let b: Vec<usize> = (0..g.len()).filter(|&i| !view.revealed[i]).collect();
            let prec = Precision::new(full.as_ref(), &b, gp.hyper().sn2).unwrap();
            let scored = paced_candidates(&view)
                .into_iter()
                .map(|(cell, s)| (cell, prec.score(full.as_ref(), &s).unwrap_or(f64::NAN)));
            let want = best_scored(scored, &gp, &view, &mut rng).waypoint;
            assert_eq!(next, want, "after {} waypoints", view.waypoints.len());
            m.tell(next).unwrap();
        }
        assert!(run.waypoints.len() >= 3, "{:?}", run.waypoints);
    }
}
