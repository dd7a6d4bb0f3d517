//! Implicit viscosity (backward Euler), built only for scenes with a
//! viscosity: `(I - nu dt L) u = u*` per component over the faces next to
//! liquid, so the viscous term never limits the step.
//!
//! Boundary conditions: the normal velocity on a wall is a zero Dirichlet
//! value; tangential stress is zero at free-slip walls and at the free surface
//! (a neighbour that is not an unknown drops out of the stencil).

use crate::grid::{FaceField, Grid};
use rayon::prelude::*;

/// Failure of the viscous solve.
#[derive(Debug, thiserror::Error)]
#[error("viscous solve did not converge: relative residual {residual:.2e} after {iterations} iterations")]
pub struct ViscosityError {
    /// Iterations done.
    pub iterations: usize,
    /// Relative residual reached.
    pub residual: f64,
}

/// Diffuse `vel` over `dt` with kinematic viscosity `nu` on the faces marked
/// in `unknown` (faces of each axis next to a liquid cell, walls excluded).
/// Returns the total number of CG iterations.
pub fn diffuse<const D: usize>(grid: &Grid<D>, vel: &mut FaceField<D>, unknown: &[Vec<bool>; D], nu: f64, dt: f64) -> Result<usize, ViscosityError> {
    let c = nu * dt / (grid.dx * grid.dx);
    let mut total = 0;
    for a in 0..D {
        let dims = grid.face_dims(a);
        let faces: Vec<usize> = (0..grid.num_faces(a)).filter(|&f| unknown[a][f]).collect();
        if faces.is_empty() {
            continue;
        }
        let mut row_of = vec![u32::MAX; grid.num_faces(a)];
        for (r, &f) in faces.iter().enumerate() {
            row_of[f] = r as u32;
        }
        // Stencil: neighbours that are unknowns, and the diagonal count
        // (unknowns plus wall faces, which hold zero).
        let stencil: Vec<(f64, [u32; 6])> = faces
            .par_iter()
            .map(|&f| {
                let fc = grid.face_coords(a, f);
                let mut nb = [u32::MAX; 6];
                let mut diag = 1.0;
                for b in 0..D {
                    let s = grid.face_stride(a, b);
                    for (k, exists, g) in [(2 * b, fc[b] > 0, f.wrapping_sub(s)), (2 * b + 1, fc[b] + 1 < dims[b], f + s)] {
                        if !exists {
                            continue;
                        }
                        if row_of[g] != u32::MAX {
                            nb[k] = row_of[g];
                            diag += c;
                        } else if b == a && (grid.face_coords(a, g)[a] == 0 || grid.face_coords(a, g)[a] == grid.n[a]) {
                            diag += c;
                        }
                    }
                }
                (diag, nb)
            })
            .collect();
        let apply = |x: &[f64], y: &mut [f64]| {
            y.par_iter_mut().enumerate().for_each(|(r, y)| {
                let (diag, nb) = &stencil[r];
                let mut s = diag * x[r];
                for &j in nb.iter().take(2 * D) {
                    if j != u32::MAX {
                        s -= c * x[j as usize];
                    }
                }
                *y = s;
            })
        };
        let b: Vec<f64> = faces.iter().map(|&f| vel.comp[a][f]).collect();
        let x = jacobi_cg(&apply, &stencil.iter().map(|s| s.0).collect::<Vec<_>>(), &b, 1e-10)?;
        total += x.1;
        for (r, &f) in faces.iter().enumerate() {
            vel.comp[a][f] = x.0[r];
        }
    }
    Ok(total)
}

fn jacobi_cg(apply: &dyn Fn(&[f64], &mut [f64]), diag: &[f64], b: &[f64], tol: f64) -> Result<(Vec<f64>, usize), ViscosityError> {
    let n = b.len();
    let dot = |x: &[f64], y: &[f64]| crate::grid::deterministic_sum(n, |i| x[i] * y[i]);
    // Warm start from u* (the solution for nu -> 0).
    let mut x = b.to_vec();
    let mut r = vec![0.0; n];
    apply(&x, &mut r);
    r.iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
    let scale = dot(b, b).sqrt().max(1e-300);
    let mut z: Vec<f64> = r.iter().zip(diag).map(|(r, d)| r / d).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; n];
    let max_it = 1000.max(n);
    for it in 0..max_it {
        let res = dot(&r, &r).sqrt() / scale;
        if res <= tol {
            return Ok((x, it));
        }
        apply(&p, &mut ap);
        let alpha = rz / dot(&p, &ap);
        x.iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
        r.iter_mut().zip(&ap).for_each(|(r, ap)| *r -= alpha * ap);
        z.iter_mut().zip(r.iter().zip(diag)).for_each(|(z, (r, d))| *z = r / d);
        let rz_new = dot(&r, &z);
        p.iter_mut().zip(&z).for_each(|(p, z)| *p = z + rz_new / rz * *p);
        rz = rz_new;
    }
    Err(ViscosityError { iterations: max_it, residual: dot(&r, &r).sqrt() / scale })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Vector;

    /// A sine mode of a horizontal velocity decays by 1 / (1 + nu dt k_h^2)
    /// per implicit step, k_h the discrete wave number.
    #[test]
    fn shear_mode_decays_at_the_implicit_rate() {
        let n = 32;
        let grid = Grid::<2>::new([n, n], 1.0 / n as f64, Vector::<2>::zeros());
        let mut vel = FaceField::zeros(&grid);
        let unknown: [Vec<bool>; 2] = std::array::from_fn(|a| {
            (0..grid.num_faces(a)).map(|f| {
                let c = grid.face_coords(a, f);
                c[a] > 0 && c[a] < n
            }).collect()
        });
        // u = sin(pi x) cos(pi z): zero on the walls it is normal to, zero
        // gradient on the others; an eigenvector of the discrete operator.
        for f in 0..grid.num_faces(0) {
            let x = grid.face_center(0, grid.face_coords(0, f));
            if unknown[0][f] {
                vel.comp[0][f] = (std::f64::consts::PI * x[0]).sin() * (std::f64::consts::PI * x[1]).cos();
            }
        }
        let (nu, dt) = (0.01, 0.1);
        let before = vel.clone();
        diffuse(&grid, &mut vel, &unknown, nu, dt).unwrap();
        let kh2 = (2.0 / grid.dx * (std::f64::consts::PI * grid.dx / 2.0).sin()).powi(2);
        let factor = 1.0 / (1.0 + nu * dt * 2.0 * kh2);
        for f in 0..grid.num_faces(0) {
            if unknown[0][f] {
                assert!((vel.comp[0][f] - factor * before.comp[0][f]).abs() < 1e-8);
            }
        }
    }
}
