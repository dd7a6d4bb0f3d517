//! faer's supernodal sparse Cholesky of the pressure system, keeping the
//! symbolic analysis (AMD ordering, elimination tree) and its scratch memory
//! while the matrix pattern holds from step to step.

use super::pressure::{PressureError, PressureSystem};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// A sparse Cholesky solver that reuses what it can.
#[derive(Default)]
pub struct Cholesky {
    cache: Option<CholeskyCache>,
    /// Whether the last solve reused the symbolic analysis.
    pub last_reused_symbolic: bool,
    /// Number of symbolic analyses done.
    pub symbolic_analyses: usize,
}

struct CholeskyCache {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    /// Right-hand sides the scratch memory holds.
    columns: usize,
}

impl Cholesky {
    /// Factor and solve in place for `k` right-hand sides stored column by column in `x`.
    pub fn solve_in_place(&mut self, sys: &PressureSystem, x: &mut [f64], k: usize) -> Result<(), PressureError> {
        let n = sys.len();
        let faer_err = |e: &dyn std::fmt::Debug| PressureError::Faer(format!("{e:?}"));
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &sys.col_ptr, None, &sys.row_idx);
        let reuse = matches!(&self.cache, Some(c) if c.col_ptr == sys.col_ptr && c.row_idx == sys.row_idx);
        self.last_reused_symbolic = reuse;
        let fits = matches!(&self.cache, Some(c) if c.columns >= k);
        if !reuse || !fits {
            let symbolic =
                factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, CholeskySymbolicParams::default()).map_err(|e| faer_err(&e))?;
            let req = StackReq::any_of(&[
                symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                symbolic.solve_in_place_scratch::<f64>(k.max(1), Par::Seq),
            ]);
            let mem = MemBuffer::try_new(req).map_err(|e| faer_err(&e))?;
            let l_values = vec![0.0; symbolic.len_val()];
            self.symbolic_analyses += 1;
            self.cache = Some(CholeskyCache { col_ptr: sys.col_ptr.clone(), row_idx: sys.row_idx.clone(), symbolic, l_values, mem, columns: k.max(1) });
        }
        let cache = self.cache.as_mut().expect("cache was just filled");
        let matrix = SparseColMatRef::new(pattern, &sys.values);
        let stack = MemStack::new(&mut cache.mem);
        cache
            .symbolic
            .factorize_numeric_llt(&mut cache.l_values, matrix, Side::Lower, LltRegularization::default(), Par::Seq, stack, Default::default())
            .map_err(|e| PressureError::NotPositiveDefinite(format!("{e:?}")))?;
        let llt = LltRef::new(&cache.symbolic, &cache.l_values);
        let stack = MemStack::new(&mut cache.mem);
        llt.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(x, n, k), Par::Seq, stack);
        Ok(())
    }
}
