//! Chorin pressure projection: one SPD system over the liquid cells.
//!
//! With `q = p dt / (rho dx)` the discrete equation for liquid cell `i` is
//! `sum_f w_f (q_i - q_j) = -sum_f s_f w_f u*_f`, where `w_f` is the open
//! fraction of face `f` (0 on walls; cut-cell fractions where solids cut it,
//! Batty et al. 2007) and `s_f = +-1` its orientation. An air neighbour `j`
//! is a ghost value `q_j = q_i (theta - 1) / theta` placed by the level set
//! at second order (Gibou et al. 2002), which adds `w_f / theta` to the
//! diagonal. The matrix is symmetric, and positive definite because every
//! connected body of liquid touches air or has one pressure pinned.

use crate::fluid::levelset::ghost_fraction;
use crate::grid::{FaceField, Grid};
use rayon::prelude::*;

/// Failures of the pressure solve.
#[derive(Debug, thiserror::Error)]
pub enum PressureError {
    /// The Cholesky factorisation found the matrix not positive definite.
    #[error("pressure matrix is not positive definite ({0})")]
    NotPositiveDefinite(String),
    /// PCG did not reach the tolerance.
    #[error("pressure solve did not converge: relative residual {residual:.2e} after {iterations} iterations")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
    },
    /// faer failed (out of memory, bad structure).
    #[error("pressure solve failed: {0}")]
    Faer(String),
}

/// Marker for "not an unknown" in [`PressureSystem::row_of_cell`].
pub const NOT_UNKNOWN: u32 = u32::MAX;

/// The assembled pressure system (full symmetric storage, CSC = CSR).
#[derive(Clone, Debug, Default)]
pub struct PressureSystem {
    /// Row of each cell, or [`NOT_UNKNOWN`].
    pub row_of_cell: Vec<u32>,
    /// Cell of each row.
    pub cell_of_row: Vec<u32>,
    /// Column pointers.
    pub col_ptr: Vec<usize>,
    /// Row indices, sorted within each column.
    pub row_idx: Vec<usize>,
    /// Matrix values.
    pub values: Vec<f64>,
}

impl PressureSystem {
    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.cell_of_row.len()
    }

    /// True when there is no liquid.
    pub fn is_empty(&self) -> bool {
        self.cell_of_row.is_empty()
    }

    /// `y = A x`.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut().enumerate().for_each(|(i, yi)| {
            // Symmetric: column i equals row i.
            let mut s = 0.0;
            for k in self.col_ptr[i]..self.col_ptr[i + 1] {
                s += self.values[k] * x[self.row_idx[k]];
            }
            *yi = s;
        });
    }
}

/// The six (four) neighbours of a cell: `(axis, upper side?, neighbour cell, face index)`.
#[inline]
fn neighbours<const D: usize>(grid: &Grid<D>, cell: usize, c: [usize; D], mut visit: impl FnMut(usize, bool, Option<usize>, usize)) {
    for a in 0..D {
        let lower_face = grid.face_index(a, c);
        let mut cu = c;
        cu[a] += 1;
        let upper_face = grid.face_index(a, cu);
        let lower = (c[a] > 0).then(|| cell - grid.cell_stride(a));
        let upper = (c[a] + 1 < grid.n[a]).then(|| cell + grid.cell_stride(a));
        visit(a, false, lower, lower_face);
        visit(a, true, upper, upper_face);
    }
}

/// Assemble the matrix over the cells marked `liquid`, with level set `phi`
/// and face open fractions `open`. Rows are built in parallel and joined in
/// cell order, so the result does not depend on the thread count.
pub fn assemble<const D: usize>(grid: &Grid<D>, liquid: &[bool], phi: &[f64], open: &FaceField<D>) -> PressureSystem {
    let ncells = grid.num_cells();
    let mut row_of_cell = vec![NOT_UNKNOWN; ncells];
    let mut cell_of_row = Vec::new();
    for (i, &l) in liquid.iter().enumerate() {
        if l {
            row_of_cell[i] = cell_of_row.len() as u32;
            cell_of_row.push(i as u32);
        }
    }
    // At most 2D + 1 <= 7 entries a row, sorted by row index.
    type Row = ([(u32, f64); 7], u8, bool);
    let rows: Vec<Row> = cell_of_row
        .par_iter()
        .enumerate()
        .map(|(row, &cell)| {
            let cell = cell as usize;
            let c = grid.cell_coords(cell);
            let mut entries = [(0u32, 0.0); 7];
            let mut count = 0;
            let mut diag = 0.0;
            let mut dirichlet = false;
            neighbours(grid, cell, c, |a, _, nb, face| {
                let w = open.comp[a][face];
                let Some(j) = nb else { return };
                if w <= 0.0 {
                    return;
                }
                if liquid[j] {
                    diag += w;
                    entries[count] = (row_of_cell[j], -w);
                    count += 1;
                } else {
                    diag += w / ghost_fraction(phi[cell], phi[j]);
                    dirichlet = true;
                }
            });
            entries[count] = (row as u32, diag);
            count += 1;
            entries[..count].sort_unstable_by_key(|e| e.0);
            (entries, count as u8, dirichlet)
        })
        .collect();
    let n = cell_of_row.len();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(n * (2 * D + 1));
    let mut values = Vec::with_capacity(n * (2 * D + 1));
    col_ptr.push(0);
    for (entries, count, _) in &rows {
        for &(r, v) in &entries[..*count as usize] {
            row_idx.push(r as usize);
            values.push(v);
        }
        col_ptr.push(row_idx.len());
    }
    let has_dirichlet: Vec<bool> = rows.iter().map(|r| r.2).collect();
    let mut sys = PressureSystem { row_of_cell, cell_of_row, col_ptr, row_idx, values };
    pin_enclosed_components(&mut sys, &has_dirichlet);
    sys
}

/// A body of liquid with no air neighbour (a full, closed tank) has a
/// pressure defined up to a constant: pin its first cell to zero pressure.
fn pin_enclosed_components(sys: &mut PressureSystem, has_dirichlet: &[bool]) {
    let n = sys.len();
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    for root in 0..n {
        if seen[root] {
            continue;
        }
        seen[root] = true;
        stack.push(root);
        let mut touches_air = false;
        while let Some(i) = stack.pop() {
            touches_air |= has_dirichlet[i];
            for k in sys.col_ptr[i]..sys.col_ptr[i + 1] {
                let j = sys.row_idx[k];
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if !touches_air {
            let k = (sys.col_ptr[root]..sys.col_ptr[root + 1]).find(|&k| sys.row_idx[k] == root).expect("diagonal entry");
            sys.values[k] += 1.0;
        }
    }
}

/// Right-hand side: minus the open-fraction-weighted divergence of `vel`
/// (times `dx`) over each liquid cell.
/// `wall_flux` adds the flux of moving walls through the closed part of
/// each face, `(1 - open) u_wall`.
pub fn divergence_rhs<const D: usize>(
    grid: &Grid<D>,
    sys: &PressureSystem,
    open: &FaceField<D>,
    vel: &FaceField<D>,
    wall_flux: Option<&FaceField<D>>,
) -> Vec<f64> {
    sys.cell_of_row
        .par_iter()
        .map(|&cell| {
            let c = grid.cell_coords(cell as usize);
            let mut div = 0.0;
            for a in 0..D {
                let lo = grid.face_index(a, c);
                let mut cu = c;
                cu[a] += 1;
                let hi = grid.face_index(a, cu);
                div += open.comp[a][hi] * vel.comp[a][hi] - open.comp[a][lo] * vel.comp[a][lo];
                if let Some(w) = wall_flux {
                    div += w.comp[a][hi] - w.comp[a][lo];
                }
            }
            -div
        })
        .collect()
}

/// Subtract the pressure gradient from every face next to liquid, using the
/// ghost values at the free surface; marks the updated faces with 1 in
/// `updated` (others 0). Each face is owned by one liquid cell (the lower one
/// if both are liquid), so the updates are computed in parallel without races.
// The system, its solution and the fields it updates: a struct would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn apply_gradient<const D: usize>(
    grid: &Grid<D>,
    sys: &PressureSystem,
    q: &[f64],
    liquid: &[bool],
    phi: &[f64],
    open: &FaceField<D>,
    vel: &mut FaceField<D>,
    updated: &mut FaceField<D>,
) {
    let ghost = |air: usize, liquid_cell: usize, q_liquid: f64| -> f64 {
        let theta = ghost_fraction(phi[liquid_cell], phi[air]);
        q_liquid * (theta - 1.0) / theta
    };
    let changes: Vec<[(usize, f64); 6]> = sys
        .cell_of_row
        .par_iter()
        .zip(q.par_iter())
        .map(|(&cell, &q_here)| {
            let cell = cell as usize;
            let c = grid.cell_coords(cell);
            let mut out = [(usize::MAX, 0.0); 6];
            neighbours(grid, cell, c, |a, upper, nb, face| {
                let Some(j) = nb else { return };
                if open.comp[a][face] <= 0.0 || (!upper && liquid[j]) {
                    return;
                }
                let q_other = if liquid[j] { q[sys.row_of_cell[j] as usize] } else { ghost(j, cell, q_here) };
                // Gradient from the lower cell to the upper one.
                let jump = if upper { q_other - q_here } else { q_here - q_other };
                out[2 * a + upper as usize] = (face, jump);
            });
            out
        })
        .collect();
    for a in 0..D {
        updated.comp[a].iter_mut().for_each(|m| *m = 0.0);
    }
    for change in &changes {
        for (k, &(face, jump)) in change.iter().enumerate().take(2 * D) {
            if face != usize::MAX {
                let a = k / 2;
                vel.comp[a][face] -= jump;
                updated.comp[a][face] = 1.0;
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grid::Vector;
    use crate::solve::pcg::dot;
    use crate::solve::PressureSolver;
    use crate::solve::PressureSolverKind;

    /// A liquid disc (2D) of radius `r` centred in the unit square.
    pub(crate) fn disc(n: usize, r: f64) -> (Grid<2>, Vec<bool>, Vec<f64>) {
        let grid = Grid::<2>::new([n, n], 1.0 / n as f64, Vector::<2>::zeros());
        let centre = Vector::<2>::new(0.5, 0.5);
        let phi: Vec<f64> = (0..grid.num_cells()).map(|i| (grid.cell_center(grid.cell_coords(i)) - centre).norm() - r).collect();
        let liquid = phi.iter().map(|&p| p < 0.0).collect();
        (grid, liquid, phi)
    }

    #[test]
    fn matrix_is_symmetric_positive_definite() {
        let (grid, liquid, phi) = disc(24, 0.37);
        let sys = assemble(&grid, &liquid, &phi, &FaceField::open_tank(&grid));
        let n = sys.len();
        let entry = |i: usize, j: usize| (sys.col_ptr[j]..sys.col_ptr[j + 1]).find(|&k| sys.row_idx[k] == i).map_or(0.0, |k| sys.values[k]);
        for j in 0..n {
            for k in sys.col_ptr[j]..sys.col_ptr[j + 1] {
                assert_eq!(sys.values[k], entry(j, sys.row_idx[k]));
            }
        }
        // Positive definite: x^T A x > 0 for many x, and Cholesky succeeds.
        let mut y = vec![0.0; n];
        for s in 0..20u64 {
            let x: Vec<f64> = (0..n).map(|i| crate::math::rng::uniform(s, i as u64, 0) - 0.5).collect();
            sys.multiply(&x, &mut y);
            assert!(dot(&x, &y) > 0.0);
        }
        let b = vec![1.0; n];
        let mut solver = PressureSolver::new(PressureSolverKind::Cholesky, 1e-10);
        let x = solver.solve(&grid, &sys, &b).unwrap();
        sys.multiply(&x, &mut y);
        assert!(y.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-9));
    }

    /// Manufactured solution p = (R^2 - r^2) e^x, zero on the circle r = R:
    /// the ghost-fluid solve converges at second order in the max norm.
    #[test]
    fn poisson_with_curved_free_surface_converges_at_second_order() {
        let r0 = 0.37;
        let exact = |x: &Vector<2>| (r0 * r0 - (x - Vector::<2>::new(0.5, 0.5)).norm_squared()) * x[0].exp();
        // -laplacian p = -e^x (-4 - 4 (x - 0.5) + s), s = R^2 - r^2.
        let source = |x: &Vector<2>| {
            let s = r0 * r0 - (x - Vector::<2>::new(0.5, 0.5)).norm_squared();
            -x[0].exp() * (-4.0 - 4.0 * (x[0] - 0.5) + s)
        };
        let mut errors = Vec::new();
        for &n in &[32usize, 64, 128, 256] {
            let (grid, liquid, phi) = disc(n, r0);
            let sys = assemble(&grid, &liquid, &phi, &FaceField::open_tank(&grid));
            let h2 = grid.dx * grid.dx;
            let b: Vec<f64> = sys.cell_of_row.iter().map(|&c| h2 * source(&grid.cell_center(grid.cell_coords(c as usize)))).collect();
            for kind in [PressureSolverKind::Cholesky, PressureSolverKind::Pcg, PressureSolverKind::Multigrid] {
                let mut solver = PressureSolver::new(kind, 1e-12);
                let q = solver.solve(&grid, &sys, &b).unwrap();
                let err = sys.cell_of_row.iter().zip(&q).map(|(&c, q)| (q - exact(&grid.cell_center(grid.cell_coords(c as usize)))).abs()).fold(0.0, f64::max);
                if kind == PressureSolverKind::Cholesky {
                    errors.push(err);
                } else {
                    let last = *errors.last().unwrap();
                    assert!((err - last).abs() < 1e-8, "PCG {err} vs Cholesky {last}");
                }
            }
        }
        // Least-squares slope of log(error) against log(dx): the max norm
        // wobbles with how the circle cuts the grid, the trend does not.
        let k = errors.len() as f64;
        let xs: Vec<f64> = (0..errors.len()).map(|i| -(i as f64) * 2f64.ln()).collect();
        let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
        let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
        let order = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
        eprintln!("ghost-fluid Poisson: max errors {errors:?}, order {order:.2}");
        assert!(order > 1.8, "observed order {order:.2} from errors {errors:?}");
    }

    #[test]
    fn projection_leaves_no_divergence() {
        let (grid, liquid, phi) = disc(32, 0.41);
        let open = FaceField::open_tank(&grid);
        let mut vel = FaceField::zeros(&grid);
        for a in 0..2 {
            for (f, u) in vel.comp[a].iter_mut().enumerate() {
                let x = grid.face_center(a, grid.face_coords(a, f));
                *u = (3.0 * x[0]).sin() * (2.0 * x[1] + a as f64).cos();
            }
        }
        vel.enforce_walls(&grid);
        let sys = assemble(&grid, &liquid, &phi, &open);
        let b = divergence_rhs(&grid, &sys, &open, &vel, None);
        for kind in [PressureSolverKind::Cholesky, PressureSolverKind::Pcg, PressureSolverKind::Multigrid] {
            let mut solver = PressureSolver::new(kind, 1e-10);
            let q = solver.solve(&grid, &sys, &b).unwrap();
            let mut v = vel.clone();
            let mut updated = FaceField::zeros(&grid);
            apply_gradient(&grid, &sys, &q, &liquid, &phi, &open, &mut v, &mut updated);
            let div = divergence_rhs(&grid, &sys, &open, &v, None);
            let worst = div.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            let scale = b.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            assert!(worst < 1e-8 * scale, "{kind:?}: divergence {worst:e} (rhs {scale:e})");
        }
    }

    #[test]
    fn symbolic_analysis_is_reused_while_the_pattern_holds() {
        let (grid, liquid, phi) = disc(16, 0.3);
        let sys = assemble(&grid, &liquid, &phi, &FaceField::open_tank(&grid));
        let mut solver = PressureSolver::new(PressureSolverKind::Cholesky, 1e-10);
        let b = vec![1.0; sys.len()];
        solver.solve(&grid, &sys, &b).unwrap();
        solver.solve(&grid, &sys, &b).unwrap();
        assert!(solver.cholesky.last_reused_symbolic);
        assert_eq!(solver.cholesky.symbolic_analyses, 1);
    }

    #[test]
    fn enclosed_liquid_is_pinned() {
        let grid = Grid::<2>::new([6, 6], 1.0 / 6.0, Vector::<2>::zeros());
        let liquid = vec![true; 36];
        let phi = vec![-1.0; 36];
        let sys = assemble(&grid, &liquid, &phi, &FaceField::open_tank(&grid));
        let mut solver = PressureSolver::new(PressureSolverKind::Cholesky, 1e-10);
        let mut b = vec![0.0; 36];
        b[3] = 1.0;
        b[30] = -1.0;
        assert!(solver.solve(&grid, &sys, &b).is_ok());
    }
}
