//! Sparse direct solver wrapper (faer): the symbolic analysis is done once per pattern and reused for
//! every numeric factorization (Newton iterations, load steps, shifts).
//!
//! Symmetric positive definite matrices use a supernodal Cholesky `LLᵀ` (lower triangle read) through
//! faer's low-level interface: the factor values and the workspace are allocated once and overwritten by
//! every numeric factorization (a time integration factorizes hundreds of times with one pattern).
//! Matrices that are not SPD (a shift inside the spectrum, a tangent past a limit point, the unsymmetric
//! follower load stiffness) use LU; its symbolic analysis is likewise created on first use and kept.
//!
//! Parallelism: the Cholesky factorization and solves run sequentially by default. On the matrices of
//! this project (≤ 10⁴–10⁵ DOFs, thin wings with small fronts) faer's rayon splitting costs more in
//! thread wake-ups than it gains on a 2-core machine (measured in validation/dynamics.md), and the
//! element assembly around it is already parallel.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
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
    Llt,
    Lu(Box<Lu<usize, f64>>),
}

/// Symbolic Cholesky with its reusable numeric storage.
struct CholeskyStore {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    factor_work: MemBuffer,
}

/// A reusable sparse direct solver for one sparsity pattern.
pub struct SparseSolver {
    pattern: SymbolicSparseColMat<usize>,
    llt: Option<CholeskyStore>,
    sym_lu: Option<SymbolicLu<usize>>,
    factor: Factor,
    par: Par,
    /// Number of numeric factorizations done (a work counter for tests).
    pub n_factorizations: usize,
}

impl SparseSolver {
    /// A solver for matrices with this pattern (the symbolic analyses are made lazily, once).
    pub fn new(pattern: &SymbolicSparseColMat<usize>) -> Self {
        Self { pattern: pattern.clone(), llt: None, sym_lu: None, factor: Factor::None, par: Par::Seq, n_factorizations: 0 }
    }

    /// Sets the parallelism of the Cholesky factorization and solves (default sequential, module notes).
    pub fn set_parallelism(&mut self, par: Par) {
        if self.par != par {
            self.par = par;
            self.llt = None; // workspace sizes depend on it
            self.factor = Factor::None;
        }
    }

    /// Cholesky factorization of an SPD matrix.
    pub fn factor_spd(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        let par = self.par;
        if self.llt.is_none() {
            let symbolic = factorize_symbolic_cholesky(self.pattern.as_ref(), Side::Lower, Default::default(), Default::default())
                .map_err(|e| SolveError::Symbolic(format!("{e:?}")))?;
            let values = vec![0.0; symbolic.len_val()];
            let factor_work = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
            self.llt = Some(CholeskyStore { symbolic, values, factor_work });
        }
        let st = self.llt.as_mut().unwrap();
        self.n_factorizations += 1;
        let res = st.symbolic.factorize_numeric_llt::<f64>(
            &mut st.values,
            a.as_ref(),
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut st.factor_work),
            Default::default(),
        );
        match res {
            Ok(_) => {
                self.factor = Factor::Llt;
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
        matches!(self.factor, Factor::Llt)
    }

    /// Solves `A x = b` in place with the current factorization.
    pub fn solve_in_place(&self, b: &mut [f64]) -> Result<(), SolveError> {
        let n = b.len();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        match &self.factor {
            Factor::Llt => {
                let st = self.llt.as_ref().ok_or(SolveError::NotFactored)?;
                // the solve workspace is one vector of n: allocating it here keeps `&self`
                let mut work = MemBuffer::new(st.symbolic.solve_in_place_scratch::<f64>(1, self.par));
                LltRef::new(&st.symbolic, &st.values).solve_in_place_with_conj(Conj::No, rhs, self.par, MemStack::new(&mut work));
            }
            Factor::Lu(f) => f.solve_in_place(rhs),
            Factor::None => return Err(SolveError::NotFactored),
        }
        Ok(())
    }
}
