//! The pressure projection: the SPD system over the liquid cells
//! (`pressure`: assembly, right-hand side, gradient) and its solvers: the one
//! PCG loop with its `LinearOperator` and `Preconditioner` traits and MIC(0)
//! (`pcg`), the multigrid V-cycle that preconditions it (`multigrid`), faer's
//! sparse Cholesky (`cholesky`), and the choice among them (`solver`).
//!
//! Dependencies run one way: `pressure` <- `pcg` <- `multigrid` <- `solver`.

pub mod cholesky;
pub mod multigrid;
pub mod pcg;
pub mod pressure;
mod solver;

pub use solver::{PressureSolver, PressureSolverKind, AUTO_CHOLESKY_LIMIT};
