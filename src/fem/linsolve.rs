//! Sparse direct solver wrapper (faer): the symbolic analysis is done once per pattern and reused for
//! every numeric factorization (Newton iterations, load steps, shifts).
//!
//! Symmetric positive definite matrices use a supernodal Cholesky `LLᵀ` (lower triangle read). Matrices
//! that are not SPD (a shift inside the spectrum, a tangent past a limit point, the unsymmetric follower
//! load stiffness) use LU; its symbolic analysis is likewise created on first use and kept.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};
use thiserror::Error;

/// Linear-solver failures.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    /// The symbolic analysis failed.
    #[error("symbolic factorization failed: {0}")]
    Symbolic(String),
    /// The matrix is not positive definite (Cholesky pivot ≤ 0).
    #[error("matrix is not positive definite")]
    NotPositiveDefinite,
    /// LU failed (singular matrix).
    #[error("matrix is singular: {0}")]
    Singular(String),
    /// No factorization is available.
    #[error("solve called before a successful factorization")]
    NotFactored,
}

enum Factor {
    None,
    Llt(Llt<usize, f64>),
    Lu(Box<Lu<usize, f64>>),
}

/// A reusable sparse direct solver for one sparsity pattern.
pub struct SparseSolver {
    pattern: SymbolicSparseColMat<usize>,
    sym_llt: Option<SymbolicLlt<usize>>,
    sym_lu: Option<SymbolicLu<usize>>,
    factor: Factor,
    /// Number of numeric factorizations done (a work counter for tests).
    pub n_factorizations: usize,
}

impl SparseSolver {
    /// A solver for matrices with this pattern (the symbolic analyses are made lazily, once).
    pub fn new(pattern: &SymbolicSparseColMat<usize>) -> Self {
        Self { pattern: pattern.clone(), sym_llt: None, sym_lu: None, factor: Factor::None, n_factorizations: 0 }
    }

    /// Cholesky factorization of an SPD matrix.
    pub fn factor_spd(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        if self.sym_llt.is_none() {
            self.sym_llt = Some(
                SymbolicLlt::try_new(self.pattern.as_ref(), Side::Lower)
                    .map_err(|e| SolveError::Symbolic(format!("{e:?}")))?,
            );
        }
        let sym = self.sym_llt.clone().unwrap();
        self.n_factorizations += 1;
        match Llt::try_new_with_symbolic(sym, a.as_ref(), Side::Lower) {
            Ok(f) => {
                self.factor = Factor::Llt(f);
                Ok(())
            }
            Err(_) => {
                self.factor = Factor::None;
                Err(SolveError::NotPositiveDefinite)
            }
        }
    }

    /// LU factorization of a general square matrix.
    pub fn factor_general(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        if self.sym_lu.is_none() {
            self.sym_lu = Some(
                SymbolicLu::try_new(self.pattern.as_ref()).map_err(|e| SolveError::Symbolic(format!("{e:?}")))?,
            );
        }
        let sym = self.sym_lu.clone().unwrap();
        self.n_factorizations += 1;
        match Lu::try_new_with_symbolic(sym, a.as_ref()) {
            Ok(f) => {
                self.factor = Factor::Lu(Box::new(f));
                Ok(())
            }
            Err(e) => {
                self.factor = Factor::None;
                Err(SolveError::Singular(format!("{e:?}")))
            }
        }
    }

    /// Cholesky if the matrix is symmetric and positive definite, LU otherwise.
    pub fn factor(&mut self, a: &SparseColMat<usize, f64>, symmetric: bool) -> Result<(), SolveError> {
        if symmetric && self.factor_spd(a).is_ok() {
            return Ok(());
        }
        self.factor_general(a)
    }

    /// Whether the current factorization is a Cholesky one.
    pub fn is_cholesky(&self) -> bool {
        matches!(self.factor, Factor::Llt(_))
    }

    /// Solves `A x = b` in place with the current factorization.
    pub fn solve_in_place(&self, b: &mut [f64]) -> Result<(), SolveError> {
        let n = b.len();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        match &self.factor {
            Factor::Llt(f) => f.solve_in_place(rhs),
            Factor::Lu(f) => f.solve_in_place(rhs),
            Factor::None => return Err(SolveError::NotFactored),
        }
        Ok(())
    }
}
