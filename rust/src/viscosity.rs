//! Implicit viscosity in stress form, built only for scenes with a viscosity.
//!
//! Backward Euler for `du/dt = div(2 nu e(u))`, `e = (grad u + grad u^T) / 2`,
//! is the minimiser of `|u - u*|^2 / 2 + dt nu sum(e : e) dV` (Batty & Bridson
//! 2008). Normal strains `d_a = du_a/dx_a` live at liquid cell centres;
//! shear strains `s_ab = du_a/dx_b + du_b/dx_a` on the edges (nodes in 2D)
//! between cells, weighted by the liquid fraction of the four cells around
//! them. Leaving out what lies outside the liquid is the traction-free
//! surface; leaving out the edges on the walls is free slip. So rigid motions
//! are not damped, and a standing wave decays at Lamb's 2 nu k^2. The SPD
//! system `(I + dt nu G^T W G) u = u*` is solved by Jacobi-preconditioned CG,
//! matrix-free.

use crate::grid::{deterministic_sum, ravel, unravel, FaceField, Grid};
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

/// The strain operator over one liquid region.
struct Strains<'a, const D: usize> {
    grid: &'a Grid<D>,
    liquid: &'a [bool],
    /// Per axis pair (a < b): liquid fraction of each edge (0 on walls).
    edge_weight: Vec<(usize, usize, Vec<f64>)>,
}

impl<'a, const D: usize> Strains<'a, D> {
    fn new(grid: &'a Grid<D>, liquid: &'a [bool]) -> Self {
        let mut edge_weight = Vec::new();
        for a in 0..D {
            for b in a + 1..D {
                let dims = edge_dims(grid, a, b);
                let w: Vec<f64> = (0..dims.iter().product::<usize>())
                    .into_par_iter()
                    .map(|e| {
                        let c = unravel(dims, e);
                        if c[a] == 0 || c[a] == grid.n[a] || c[b] == 0 || c[b] == grid.n[b] {
                            return 0.0;
                        }
                        let mut count = 0;
                        for (da, db) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            let mut cell = c;
                            cell[a] -= da;
                            cell[b] -= db;
                            count += liquid[grid.cell_index(cell)] as usize;
                        }
                        count as f64 / 4.0
                    })
                    .collect();
                edge_weight.push((a, b, w));
            }
        }
        Strains { grid, liquid, edge_weight }
    }

    /// `dt nu (2 G_c^T G_c + G_e^T W G_e) u` on every face (gather form).
    fn apply(&self, u: &FaceField<D>, scale: f64, out: &mut FaceField<D>) {
        let g = self.grid;
        let inv_dx = 1.0 / g.dx;
        // Normal strains at cell centres (zero outside the liquid).
        let normal: Vec<[f64; 3]> = (0..g.num_cells())
            .into_par_iter()
            .map(|i| {
                let mut d = [0.0; 3];
                if self.liquid[i] {
                    let c = g.cell_coords(i);
                    for a in 0..D {
                        let lo = g.face_index(a, c);
                        d[a] = (u.comp[a][lo + g.face_stride(a, a)] - u.comp[a][lo]) * inv_dx;
                    }
                }
                d
            })
            .collect();
        // Weighted shear strains on the edges.
        let shear: Vec<Vec<f64>> = self
            .edge_weight
            .iter()
            .map(|(a, b, w)| {
                let (a, b) = (*a, *b);
                let dims = edge_dims(g, a, b);
                w.par_iter()
                    .enumerate()
                    .map(|(e, &w)| {
                        if w == 0.0 {
                            return 0.0;
                        }
                        let c = unravel(dims, e);
                        let fa = g.face_index(a, c);
                        let fb = g.face_index(b, c);
                        let s = (u.comp[a][fa] - u.comp[a][fa - g.face_stride(a, b)] + u.comp[b][fb] - u.comp[b][fb - g.face_stride(b, a)]) * inv_dx;
                        w * s
                    })
                    .collect()
            })
            .collect();
        for a in 0..D {
            let dims = g.face_dims(a);
            out.comp[a].par_iter_mut().enumerate().for_each(|(f, o)| {
                let c = unravel(dims, f);
                let mut sum = 0.0;
                // d_a of the cells below (f = c + e_a: +1/dx) and above (f = c: -1/dx).
                if c[a] > 0 {
                    let mut below = c;
                    below[a] -= 1;
                    sum += 2.0 * normal[g.cell_index(below)][a] * inv_dx;
                }
                if c[a] < g.n[a] {
                    sum -= 2.0 * normal[g.cell_index(c)][a] * inv_dx;
                }
                // Shear of the edges on either side along each other axis b.
                for (k, (p, q, _)) in self.edge_weight.iter().enumerate() {
                    let other = if *p == a { *q } else if *q == a { *p } else { continue };
                    let edims = edge_dims(g, *p, *q);
                    // As u_a[e] (e = f): +1/dx; as u_a[e - e_other] (e = f + e_other): -1/dx.
                    if c[other] < g.n[other] {
                        sum += shear[k][ravel(edims, c)] * inv_dx;
                    }
                    let mut up = c;
                    up[other] += 1;
                    if up[other] <= g.n[other] {
                        sum -= shear[k][ravel(edims, up)] * inv_dx;
                    }
                }
                *o = scale * sum;
            });
        }
    }

    /// Diagonal of `dt nu (2 G_c^T G_c + G_e^T W G_e)` on each face.
    fn diagonal(&self, scale: f64) -> FaceField<D> {
        let g = self.grid;
        let inv_dx2 = 1.0 / (g.dx * g.dx);
        let mut diag = FaceField::zeros(g);
        for a in 0..D {
            let dims = g.face_dims(a);
            diag.comp[a].par_iter_mut().enumerate().for_each(|(f, o)| {
                let c = unravel(dims, f);
                let mut sum = 0.0;
                if c[a] > 0 {
                    let mut below = c;
                    below[a] -= 1;
                    sum += 2.0 * self.liquid[g.cell_index(below)] as u8 as f64;
                }
                if c[a] < g.n[a] {
                    sum += 2.0 * self.liquid[g.cell_index(c)] as u8 as f64;
                }
                for (p, q, w) in &self.edge_weight {
                    let other = if *p == a { *q } else if *q == a { *p } else { continue };
                    let edims = edge_dims(g, *p, *q);
                    if c[other] < g.n[other] {
                        sum += w[ravel(edims, c)];
                    }
                    let mut up = c;
                    up[other] += 1;
                    if up[other] <= g.n[other] {
                        sum += w[ravel(edims, up)];
                    }
                }
                *o = scale * sum * inv_dx2;
            });
        }
        diag
    }
}

/// Dimensions of the edge grid of axis pair (a, b): nodes along a and b, cells along the rest.
fn edge_dims<const D: usize>(grid: &Grid<D>, a: usize, b: usize) -> [usize; D] {
    let mut d = grid.n;
    d[a] += 1;
    d[b] += 1;
    d
}

/// Diffuse `vel` over `dt` with kinematic viscosity `nu` in the liquid
/// cells. Unknowns are the faces next to liquid, walls excluded; other faces
/// keep their values. Returns the CG iterations.
pub fn diffuse<const D: usize>(grid: &Grid<D>, vel: &mut FaceField<D>, liquid: &[bool], nu: f64, dt: f64) -> Result<usize, ViscosityError> {
    let strains = Strains::new(grid, liquid);
    let scale = dt * nu;
    let unknown: [Vec<bool>; D] = std::array::from_fn(|a| {
        let dims = grid.face_dims(a);
        (0..grid.num_faces(a))
            .into_par_iter()
            .map(|f| {
                let c = unravel(dims, f);
                if c[a] == 0 || c[a] == grid.n[a] {
                    return false;
                }
                let mut below = c;
                below[a] -= 1;
                liquid[grid.cell_index(below)] || liquid[grid.cell_index(c)]
            })
            .collect()
    });
    let mask = |field: &mut FaceField<D>, keep_unknown: bool| {
        for a in 0..D {
            field.comp[a].par_iter_mut().zip(unknown[a].par_iter()).for_each(|(v, &k)| {
                if k != keep_unknown {
                    *v = 0.0;
                }
            });
        }
    };
    // rhs = u* - A_fixed u_fixed, on the unknowns.
    let mut fixed = vel.clone();
    mask(&mut fixed, false);
    let mut b = FaceField::zeros(grid);
    strains.apply(&fixed, scale, &mut b);
    for a in 0..D {
        b.comp[a].par_iter_mut().zip(vel.comp[a].par_iter()).for_each(|(b, u)| *b = u - *b);
    }
    mask(&mut b, true);
    let mut diag = strains.diagonal(scale);
    for a in 0..D {
        diag.comp[a].par_iter_mut().for_each(|d| *d += 1.0);
    }
    // Warm start from u*: the solution for nu -> 0.
    let mut x = vel.clone();
    mask(&mut x, true);
    let apply = |x: &FaceField<D>, y: &mut FaceField<D>| {
        strains.apply(x, scale, y);
        for a in 0..D {
            y.comp[a].par_iter_mut().zip(x.comp[a].par_iter()).for_each(|(y, x)| *y += x);
        }
        mask(y, true);
    };
    let iterations = jacobi_cg(&apply, &diag, &b, &mut x, 1e-10)?;
    for a in 0..D {
        vel.comp[a].par_iter_mut().zip(x.comp[a].par_iter()).zip(unknown[a].par_iter()).for_each(|((v, x), &k)| {
            if k {
                *v = *x;
            }
        });
    }
    Ok(iterations)
}

fn dot<const D: usize>(x: &FaceField<D>, y: &FaceField<D>) -> f64 {
    (0..D).map(|a| deterministic_sum(x.comp[a].len(), |i| x.comp[a][i] * y.comp[a][i])).sum()
}

fn jacobi_cg<const D: usize>(apply: &dyn Fn(&FaceField<D>, &mut FaceField<D>), diag: &FaceField<D>, b: &FaceField<D>, x: &mut FaceField<D>, tol: f64) -> Result<usize, ViscosityError> {
    let mut r = b.clone();
    let mut ax = b.clone();
    apply(x, &mut ax);
    for a in 0..D {
        r.comp[a].par_iter_mut().zip(ax.comp[a].par_iter()).for_each(|(r, ax)| *r -= ax);
    }
    let precondition = |r: &FaceField<D>, z: &mut FaceField<D>| {
        for a in 0..D {
            z.comp[a].par_iter_mut().zip(r.comp[a].par_iter().zip(diag.comp[a].par_iter())).for_each(|(z, (r, d))| *z = r / d);
        }
    };
    let scale = dot(b, b).sqrt().max(1e-300);
    let mut z = r.clone();
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let max_it = 2000;
    for it in 0..max_it {
        let res = dot(&r, &r).sqrt() / scale;
        if res <= tol {
            return Ok(it);
        }
        apply(&p, &mut ax);
        let alpha = rz / dot(&p, &ax);
        for a in 0..D {
            x.comp[a].par_iter_mut().zip(p.comp[a].par_iter()).for_each(|(x, p)| *x += alpha * p);
            r.comp[a].par_iter_mut().zip(ax.comp[a].par_iter()).for_each(|(r, ap)| *r -= alpha * ap);
        }
        precondition(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        for a in 0..D {
            p.comp[a].par_iter_mut().zip(z.comp[a].par_iter()).for_each(|(p, z)| *p = z + beta * *p);
        }
        rz = rz_new;
    }
    Err(ViscosityError { iterations: max_it, residual: dot(&r, &r).sqrt() / scale })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Vector;

    fn pool_of_liquid(n: usize) -> (Grid<2>, Vec<bool>) {
        let grid = Grid::<2>::new([n, n], 1.0 / n as f64, Vector::<2>::zeros());
        let liquid = (0..grid.num_cells()).map(|i| grid.cell_coords(i)[1] < n / 2).collect();
        (grid, liquid)
    }

    fn field(grid: &Grid<2>, f: impl Fn(usize, &Vector<2>) -> f64) -> FaceField<2> {
        let mut u = FaceField::zeros(grid);
        for a in 0..2 {
            for (k, v) in u.comp[a].iter_mut().enumerate() {
                *v = f(a, &grid.face_center(a, grid.face_coords(a, k)));
            }
        }
        u.enforce_walls(grid);
        u
    }

    /// A rigid rotation and a uniform flow have no strain: the stress form
    /// puts no force on them (a Laplacian viscosity would, at the surface).
    #[test]
    fn rigid_motions_feel_no_viscous_force() {
        let (grid, liquid) = pool_of_liquid(16);
        let s = Strains::new(&grid, &liquid);
        for motion in [
            |a: usize, x: &Vector<2>| if a == 0 { -(x[1] - 0.25) } else { x[0] - 0.5 },
            |a: usize, _: &Vector<2>| if a == 0 { 0.7 } else { -0.2 },
        ] {
            let mut u = FaceField::zeros(&grid);
            for a in 0..2 {
                for (k, v) in u.comp[a].iter_mut().enumerate() {
                    *v = motion(a, &grid.face_center(a, grid.face_coords(a, k)));
                }
            }
            let mut force = FaceField::zeros(&grid);
            s.apply(&u, 1.0, &mut force);
            assert!(force.max_abs() < 1e-9, "{}", force.max_abs());
        }
    }

    /// A shear wave inside the liquid decays: the solve removes energy and
    /// converges.
    #[test]
    fn shear_flow_loses_energy() {
        let (grid, liquid) = pool_of_liquid(16);
        let mut u = field(&grid, |a, x| if a == 0 { (std::f64::consts::PI * x[1] * 2.0).cos() } else { 0.0 });
        let before = dot(&u, &u);
        diffuse(&grid, &mut u, &liquid, 0.01, 0.1).unwrap();
        assert!(dot(&u, &u) < before);
    }

    /// The operator is symmetric: <A x, y> = <x, A y>.
    #[test]
    fn strain_operator_is_symmetric() {
        let (grid, liquid) = pool_of_liquid(10);
        let s = Strains::new(&grid, &liquid);
        let x = field(&grid, |a, x| (3.0 * x[0] + a as f64).sin() * (2.0 * x[1]).cos());
        let y = field(&grid, |a, x| (x[0] * x[1] + a as f64).cos());
        let (mut ax, mut ay) = (FaceField::zeros(&grid), FaceField::zeros(&grid));
        s.apply(&x, 1.0, &mut ax);
        s.apply(&y, 1.0, &mut ay);
        let (l, r) = (dot(&ax, &y), dot(&x, &ay));
        assert!((l - r).abs() < 1e-9 * l.abs().max(1.0), "{l} vs {r}");
        assert!(dot(&ax, &x) >= 0.0);
    }
}
