//! Small dense helpers the GP's hot loops share: a dot product the compiler can vectorise,
//! and cache-friendly work on the upper triangle of a column-major matrix.

use faer::Mat;

/// a . b with eight partial sums, so that the compiler keeps them in vector registers (a
/// plain fold is one chain of dependent additions). `a` and `b` must have equal lengths.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// Tile edge for the transposing loops: a tile of each of the two matrices stays in L1.
const TILE: usize = 16;

/// Copies the strict lower triangle of the square matrix `m` onto its upper triangle,
/// tile by tile (a column-by-column mirror reads a row at a stride of n).
pub(crate) fn mirror_lower(m: &mut Mat<f64>) {
    let n = m.nrows();
    for jb in (0..n).step_by(TILE) {
        for ib in (jb..n).step_by(TILE) {
            for j in jb..(jb + TILE).min(n) {
                for i in ib.max(j + 1)..(ib + TILE).min(n) {
                    m[(j, i)] = m[(i, j)];
                }
            }
        }
    }
}

/// tr(M M) = sum_ij M_ij M_ji for a square `m`, pairing the tiles (ib, jb) and (jb, ib).
pub(crate) fn trace_of_square(m: &Mat<f64>) -> f64 {
    let n = m.nrows();
    let mut diag = 0.0;
    let mut off = 0.0;
    for j in 0..n {
        diag += m[(j, j)] * m[(j, j)];
    }
    for jb in (0..n).step_by(TILE) {
        for ib in (jb..n).step_by(TILE) {
            for j in jb..(jb + TILE).min(n) {
                for i in ib.max(j + 1)..(ib + TILE).min(n) {
                    off += m[(i, j)] * m[(j, i)];
                }
            }
        }
    }
    diag + 2.0 * off
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_equals_the_plain_sum_for_every_length_up_to_three_chunks() {
        for n in 0..25 {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.25).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!(
                (dot(&a, &b) - plain).abs() <= 1e-13 * (1.0 + plain.abs()),
                "n = {n}"
            );
        }
    }

    #[test]
    fn mirror_makes_the_matrix_symmetric_and_keeps_the_lower_triangle() {
        for n in [1, 5, 16, 17, 40] {
            let mut m = Mat::from_fn(
                n,
                n,
                |i, j| if i >= j { (i * 100 + j) as f64 } else { -1.0 },
            );
            mirror_lower(&mut m);
            for i in 0..n {
                for j in 0..n {
                    let (hi, lo) = (i.max(j), i.min(j));
                    assert_eq!(m[(i, j)], (hi * 100 + lo) as f64, "n {n} ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn trace_of_square_equals_the_trace_of_the_product() {
        for n in [1, 3, 16, 33] {
            let m = Mat::from_fn(n, n, |i, j| {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * i as f64
            });
            let mm = &m * &m;
            let tr: f64 = (0..n).map(|i| mm[(i, i)]).sum();
            assert!(
                (trace_of_square(&m) - tr).abs() <= 1e-10 * (1.0 + tr.abs()),
                "n = {n}"
            );
        }
    }
}
