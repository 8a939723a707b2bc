//! A sparse symmetric positive-definite matrix factored once and solved many times: faer's
//! supernodal Cholesky `L Lᵀ` with the approximate minimum degree ordering, shared by the
//! shift-inverted eigen-solver of the registration features and the preconditioner of the
//! elastic path straightening.
//!
//! **Why shared.** Both build the matrix from upper-triangle triplets (duplicates summed), factor
//! it once and apply the inverse to one vector at a time, sequentially (`Par::Seq`), so the
//! results do not depend on the thread count; the factorization calls are one code.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Par, Side};

/// The Cholesky factor of an `n × n` sparse symmetric positive-definite matrix.
pub(crate) struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// Factors the matrix of the upper-triangle entries `upper` (`(row, col, value)` with
    /// `row ≤ col`; duplicates are summed). `None` when it is not positive definite or the
    /// entries are out of range.
    pub(crate) fn new(n: usize, upper: &[Triplet<usize, usize, f64>]) -> Option<Self> {
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, upper).ok()?;
        Self::of_upper(a)
    }

    /// Factors the matrix whose upper triangle is `a` (square). `None` when it is not positive
    /// definite. For a caller that frees its triplets before the factorization, the memory peak.
    pub(crate) fn of_upper(a: SparseColMat<usize, f64>) -> Option<Self> {
        let n = a.nrows();
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .ok()?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                a.as_ref(),
                Side::Upper,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .ok()?;
        Some(Cholesky {
            symbolic,
            values,
            n,
        })
    }

    /// Scratch memory for [`Cholesky::solve_in_place`] (one right-hand side).
    pub(crate) fn scratch(&self) -> MemBuffer {
        MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
    }

    /// `x ← A⁻¹ x` (`x` of length `n`), sequential.
    pub(crate) fn solve_in_place(&self, x: &mut [f64], mem: &mut MemBuffer) {
        let llt = LltRef::new(&self.symbolic, &self.values);
        let col = faer::MatMut::from_column_major_slice_mut(x, self.n, 1);
        llt.solve_in_place_with_conj(Conj::No, col, Par::Seq, MemStack::new(mem));
    }
}
