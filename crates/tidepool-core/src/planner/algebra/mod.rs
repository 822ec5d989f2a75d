//! The planners' linear algebra, apart from their planning: the grid's SE correlation as a
//! Kronecker product of its axes' ones ([`kronecker`]), used by `mi` and `variance_rate` in
//! place of order-|grid| matrices, and Cholesky work on small blocks of a posterior
//! covariance ([`cholesky`]).

pub(crate) mod cholesky;
pub(crate) mod factored;
pub(crate) mod kronecker;

/// The place of entry (i, j), i >= j, of a symmetric matrix stored as its lower triangle by
/// rows, each unordered pair once.
#[inline(always)]
pub(crate) fn pair_index(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// The number of entries of an n x n symmetric matrix stored by [`pair_index`].
pub(crate) fn pair_count(n: usize) -> usize {
    n * (n + 1) / 2
}
