//! Implicit viscosity in stress form, built only for scenes with a viscosity.
//!
//! Backward Euler for `du/dt = div(2 nu e(u))`, `e = (grad u + grad u^T) / 2`,
//! is the minimiser of `sum m |u - u*|^2 / 2 + dt nu sum(e : e) dV` (Batty &
//! Bridson 2008), every term weighted by the liquid in its control volume
//! (cell fractions from the level set). Normal strains `d_a = du_a/dx_a` live
//! at cell centres, weighted by the cell's fraction; shear strains
//! `s_ab = du_a/dx_b + du_b/dx_a` on the edges (nodes in 2D) between cells,
//! weighted by the mean fraction of the four cells around them; a face's
//! mass `m` is the mean fraction of its two cells. Leaving out what lies
//! outside the liquid is the traction-free surface; leaving out the edges on
//! the walls is free slip. So rigid motions are not damped, and a standing
//! wave decays at Lamb's 2 nu k^2. The SPD system `(M + dt nu G^T W G) u =
//! M u*` is solved by Jacobi-preconditioned CG, matrix-free.

use crate::grid::{ravel, unravel, FaceField, Grid};
use crate::solve::pcg::dot;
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
    /// Liquid volume fraction of each cell: the weight of its normal strains.
    volume: &'a [f64],
    /// Per axis pair (a < b): liquid fraction of each edge (0 on walls).
    edge_weight: Vec<(usize, usize, Vec<f64>)>,
}

impl<'a, const D: usize> Strains<'a, D> {
    fn new(grid: &'a Grid<D>, volume: &'a [f64]) -> Self {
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
                        let mut sum = 0.0;
                        for (da, db) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            let mut cell = c;
                            cell[a] -= da;
                            cell[b] -= db;
                            sum += volume[grid.cell_index(cell)];
                        }
                        sum / 4.0
                    })
                    .collect();
                edge_weight.push((a, b, w));
            }
        }
        Strains { grid, volume, edge_weight }
    }

    /// Whether face `c` normal to `a` closes the shear of an edge that touches liquid.
    fn on_liquid_edge(&self, a: usize, c: [usize; D]) -> bool {
        self.edge_weight.iter().any(|(p, q, w)| {
            let other = if *p == a {
                *q
            } else if *q == a {
                *p
            } else {
                return false;
            };
            let edims = edge_dims(self.grid, *p, *q);
            let mut up = c;
            up[other] += 1;
            w[ravel(edims, c)] > 0.0 || w[ravel(edims, up)] > 0.0
        })
    }

    /// Weighted normal strain `w d_a` of cell `c` (zero outside the liquid).
    #[inline]
    fn normal_strain(&self, u: &FaceField<D>, a: usize, c: [usize; D]) -> f64 {
        let g = self.grid;
        let w = self.volume[g.cell_index(c)];
        if w == 0.0 {
            return 0.0;
        }
        let lo = g.face_index(a, c);
        w * (u.comp[a][lo + g.face_stride(a, a)] - u.comp[a][lo]) / g.dx
    }

    /// Weighted shear strain `w s_pq` on edge `e` (coordinates `c`) of pair `k`.
    #[inline]
    fn shear_strain(&self, u: &FaceField<D>, k: usize, c: [usize; D], e: usize) -> f64 {
        let (g, (p, q, w)) = (self.grid, &self.edge_weight[k]);
        let (p, q, w) = (*p, *q, w[e]);
        if w == 0.0 {
            return 0.0;
        }
        let fp = g.face_index(p, c);
        let fq = g.face_index(q, c);
        w * (u.comp[p][fp] - u.comp[p][fp - g.face_stride(p, q)] + u.comp[q][fq] - u.comp[q][fq - g.face_stride(q, p)]) / g.dx
    }

    /// `(2 G_c^T G_c + G_e^T W G_e) u` on face `f` normal to `a` (gather form),
    /// or, with `diagonal`, that operator's diagonal entry there.
    fn row(&self, u: &FaceField<D>, a: usize, f: usize, diagonal: bool) -> f64 {
        let g = self.grid;
        let inv_dx = 1.0 / g.dx;
        let c = unravel(g.face_dims(a), f);
        let mut sum = 0.0;
        // d_a of the cells below (f = c + e_a: +1/dx) and above (f = c: -1/dx).
        if c[a] > 0 {
            let mut below = c;
            below[a] -= 1;
            sum += 2.0 * inv_dx * if diagonal { self.volume[g.cell_index(below)] * inv_dx } else { self.normal_strain(u, a, below) };
        }
        if c[a] < g.n[a] {
            sum += 2.0 * inv_dx * if diagonal { self.volume[g.cell_index(c)] * inv_dx } else { -self.normal_strain(u, a, c) };
        }
        // Shear of the edges on either side along each other axis b.
        for (k, (p, q, w)) in self.edge_weight.iter().enumerate() {
            let other = if *p == a {
                *q
            } else if *q == a {
                *p
            } else {
                continue;
            };
            let edims = edge_dims(g, *p, *q);
            // As u_a[e] (e = f): +1/dx; as u_a[e - e_other] (e = f + e_other): -1/dx.
            if c[other] < g.n[other] {
                let e = ravel(edims, c);
                sum += inv_dx * if diagonal { w[e] * inv_dx } else { self.shear_strain(u, k, c, e) };
            }
            let mut up = c;
            up[other] += 1;
            if up[other] <= g.n[other] {
                let e = ravel(edims, up);
                sum += inv_dx * if diagonal { w[e] * inv_dx } else { -self.shear_strain(u, k, up, e) };
            }
        }
        sum
    }

    /// `scale (2 G_c^T G_c + G_e^T W G_e) u` on every face.
    #[cfg(test)]
    fn apply(&self, u: &FaceField<D>, scale: f64, out: &mut FaceField<D>) {
        for a in 0..D {
            out.comp[a].par_iter_mut().enumerate().for_each(|(f, o)| *o = scale * self.row(u, a, f, false));
        }
    }
}

/// Dimensions of the edge grid of axis pair (a, b): nodes along a and b, cells along the rest.
fn edge_dims<const D: usize>(grid: &Grid<D>, a: usize, b: usize) -> [usize; D] {
    let mut d = grid.n;
    d[a] += 1;
    d[b] += 1;
    d
}

/// Diffuse `vel` over `dt` with kinematic viscosity `nu` in the liquid, whose
/// fraction of each cell is `volume`. Unknowns are the faces of cells that
/// hold liquid and the faces that close a surface edge's shear, walls
/// excluded; other faces keep their values. The solve runs over those faces
/// only, so the air costs nothing. Returns the CG iterations.
pub fn diffuse<const D: usize>(grid: &Grid<D>, vel: &mut FaceField<D>, volume: &[f64], nu: f64, dt: f64) -> Result<usize, ViscosityError> {
    let strains = Strains::new(grid, volume);
    let scale = dt * nu;
    let edges = &strains;
    // The unknowns, as (axis, face), in face order.
    let unknowns: Vec<(usize, usize)> = (0..D)
        .flat_map(|a| {
            let dims = grid.face_dims(a);
            (0..grid.num_faces(a))
                .into_par_iter()
                .filter(move |&f| {
                    let c = unravel(dims, f);
                    if c[a] == 0 || c[a] == grid.n[a] {
                        return false;
                    }
                    let mut below = c;
                    below[a] -= 1;
                    volume[grid.cell_index(below)] > 0.0 || volume[grid.cell_index(c)] > 0.0 || edges.on_liquid_edge(a, c)
                })
                .map(move |f| (a, f))
                .collect::<Vec<_>>()
        })
        .collect();
    // Each face's inertia is the liquid in its control volume (the halves of
    // its two cells), so a face at the surface or between air cells (which
    // only closes the shear of a surface edge) yields to the traction-free
    // condition. With unit mass there the viscous force would be diluted: a
    // standing wave then decays at about 0.75 of Lamb's rate at any dx and dt.
    let mass: Vec<f64> = unknowns
        .par_iter()
        .map(|&(a, f)| {
            let above = grid.cell_index(unravel(grid.face_dims(a), f));
            0.5 * (volume[above] + volume[above - grid.cell_stride(a)])
        })
        .collect();
    // rhs = M u* - scale A u_fixed, with the unknowns zeroed in u_fixed.
    let mut field = vel.clone();
    for &(a, f) in &unknowns {
        field.comp[a][f] = 0.0;
    }
    let b: Vec<f64> = unknowns.par_iter().zip(mass.par_iter()).map(|(&(a, f), m)| m * vel.comp[a][f] - scale * strains.row(&field, a, f, false)).collect();
    let diag: Vec<f64> = unknowns.par_iter().zip(mass.par_iter()).map(|(&(a, f), m)| m + scale * strains.row(&field, a, f, true)).collect();
    // `field` now holds the unknowns' current values (zero elsewhere) for the
    // operator to gather from.
    for a in 0..D {
        field.comp[a].iter_mut().for_each(|v| *v = 0.0);
    }
    let apply = |x: &[f64], field: &mut FaceField<D>, y: &mut [f64]| {
        for (&(a, f), &v) in unknowns.iter().zip(x) {
            field.comp[a][f] = v;
        }
        let field = &*field;
        y.par_iter_mut()
            .zip(unknowns.par_iter())
            .zip(x.par_iter().zip(mass.par_iter()))
            .for_each(|((y, &(a, f)), (x, m))| *y = m * x + scale * strains.row(field, a, f, false));
    };
    // Warm start from u*: the solution for nu -> 0.
    let mut x: Vec<f64> = unknowns.iter().map(|&(a, f)| vel.comp[a][f]).collect();
    let iterations = jacobi_cg(&apply, &mut field, &diag, &b, &mut x, 1e-10)?;
    for (&(a, f), v) in unknowns.iter().zip(x) {
        vel.comp[a][f] = v;
    }
    Ok(iterations)
}

/// `apply(x, scratch, y)` sets `y = A x`.
type Apply<'a, S> = dyn Fn(&[f64], &mut S, &mut [f64]) + 'a;

/// Jacobi-preconditioned CG on the unknowns; `apply(x, scratch, y)` sets `y = A x`.
fn jacobi_cg<S>(apply: &Apply<'_, S>, scratch: &mut S, diag: &[f64], b: &[f64], x: &mut [f64], tol: f64) -> Result<usize, ViscosityError> {
    let n = b.len();
    let mut ax = vec![0.0; n];
    apply(x, scratch, &mut ax);
    let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, ax)| b - ax).collect();
    let scale = dot(b, b).sqrt().max(1e-300);
    let mut z: Vec<f64> = r.iter().zip(diag).map(|(r, d)| r / d).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let max_it = 2000;
    for it in 0..max_it {
        let res = dot(&r, &r).sqrt() / scale;
        if res <= tol {
            return Ok(it);
        }
        apply(&p, scratch, &mut ax);
        let alpha = rz / dot(&p, &ax);
        x.par_iter_mut().zip(p.par_iter()).for_each(|(x, p)| *x += alpha * p);
        r.par_iter_mut().zip(ax.par_iter()).for_each(|(r, ap)| *r -= alpha * ap);
        z.par_iter_mut().zip(r.par_iter().zip(diag.par_iter())).for_each(|(z, (r, d))| *z = r / d);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        p.par_iter_mut().zip(z.par_iter()).for_each(|(p, z)| *p = z + beta * *p);
        rz = rz_new;
    }
    Err(ViscosityError { iterations: max_it, residual: dot(&r, &r).sqrt() / scale })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Vector;

    fn dot_faces(x: &FaceField<2>, y: &FaceField<2>) -> f64 {
        (0..2).map(|a| dot(&x.comp[a], &y.comp[a])).sum()
    }

    /// Liquid filling the lower half, and 0.3 of the row above (the surface).
    fn pool_of_liquid(n: usize) -> (Grid<2>, Vec<f64>) {
        let grid = Grid::<2>::new([n, n], 1.0 / n as f64, Vector::<2>::zeros());
        let volume = (0..grid.num_cells())
            .map(|i| match grid.cell_coords(i)[1] {
                j if j < n / 2 => 1.0,
                j if j == n / 2 => 0.3,
                _ => 0.0,
            })
            .collect();
        (grid, volume)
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
        let (grid, volume) = pool_of_liquid(16);
        let s = Strains::new(&grid, &volume);
        for motion in [|a: usize, x: &Vector<2>| if a == 0 { -(x[1] - 0.25) } else { x[0] - 0.5 }, |a: usize, _: &Vector<2>| if a == 0 { 0.7 } else { -0.2 }] {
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
        let (grid, volume) = pool_of_liquid(16);
        let mut u = field(&grid, |a, x| if a == 0 { (std::f64::consts::PI * x[1] * 2.0).cos() } else { 0.0 });
        let before = dot_faces(&u, &u);
        diffuse(&grid, &mut u, &volume, 0.01, 0.1).unwrap();
        assert!(dot_faces(&u, &u) < before);
    }

    /// The solve over its faces is backward Euler on the whole grid:
    /// `m u + dt nu A u = m u*` there (A reading every face, the fixed ones
    /// included; `m` the liquid in the face's control volume, zero on the faces
    /// that only close a surface edge, which end traction-free), every other
    /// face unchanged.
    #[test]
    fn the_solve_meets_backward_euler_on_its_faces() {
        let (grid, volume) = pool_of_liquid(12);
        let start = field(&grid, |a, x| (5.0 * x[0] + a as f64).sin() * (3.0 * x[1]).cos() + 0.3);
        let (nu, dt) = (0.02, 0.05);
        let mut u = start.clone();
        diffuse(&grid, &mut u, &volume, nu, dt).unwrap();
        let mut au = FaceField::zeros(&grid);
        Strains::new(&grid, &volume).apply(&u, dt * nu, &mut au);
        let mut changed = 0;
        for a in 0..2 {
            for f in 0..grid.num_faces(a) {
                let c = grid.face_coords(a, f);
                let on_edge = (c[a] > 0 && c[a] < grid.n[a]).then(|| {
                    let mut below = c;
                    below[a] -= 1;
                    let mass = 0.5 * (volume[grid.cell_index(below)] + volume[grid.cell_index(c)]);
                    // Air faces just above the surface row close its edges' shear.
                    (mass, mass > 0.0 || (a == 0 && c[1] == grid.n[1] / 2 + 1))
                });
                if let Some((mass, true)) = on_edge {
                    let residual = mass * (u.comp[a][f] - start.comp[a][f]) + au.comp[a][f];
                    assert!(residual.abs() < 1e-8, "face {a} {c:?}: residual {residual}");
                    changed += (u.comp[a][f] != start.comp[a][f]) as usize;
                } else {
                    assert_eq!(u.comp[a][f], start.comp[a][f]);
                }
            }
        }
        assert!(changed > 100, "{changed}");
    }

    /// The operator is symmetric: <A x, y> = <x, A y>.
    #[test]
    fn strain_operator_is_symmetric() {
        let (grid, volume) = pool_of_liquid(10);
        let s = Strains::new(&grid, &volume);
        let x = field(&grid, |a, x| (3.0 * x[0] + a as f64).sin() * (2.0 * x[1]).cos());
        let y = field(&grid, |a, x| (x[0] * x[1] + a as f64).cos());
        let (mut ax, mut ay) = (FaceField::zeros(&grid), FaceField::zeros(&grid));
        s.apply(&x, 1.0, &mut ax);
        s.apply(&y, 1.0, &mut ay);
        let (l, r) = (dot_faces(&ax, &y), dot_faces(&x, &ay));
        assert!((l - r).abs() < 1e-9 * l.abs().max(1.0), "{l} vs {r}");
        assert!(dot_faces(&ax, &x) >= 0.0);
    }
}
