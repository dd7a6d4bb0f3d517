//! Velocity extrapolation into the air band: each unknown face takes the mean
//! of its known neighbours (same component), layer by layer, so that
//! grid-to-particle and advection near the surface read sound values. Only
//! the band is visited: each layer's candidates are the unknown neighbours of
//! the faces the previous layer filled.

use crate::grid::{FaceField, Grid};
use rayon::prelude::*;

/// Neighbours of face `f` (axis `a`) in its own face grid.
#[inline]
fn face_neighbours<const D: usize>(grid: &Grid<D>, a: usize, f: usize, mut visit: impl FnMut(usize)) {
    let dims = grid.face_dims(a);
    let c = grid.face_coords(a, f);
    for b in 0..D {
        let s = grid.face_stride(a, b);
        if c[b] > 0 {
            visit(f - s);
        }
        if c[b] + 1 < dims[b] {
            visit(f + s);
        }
    }
}

/// Extend `vel` from the faces where `known[a][f]` is set, `layers` faces deep.
/// Faces beyond the band are set to zero, except where `keep[a][f]` is set:
/// those keep their value (spray far from the liquid, moving on its own).
pub fn extrapolate<const D: usize>(grid: &Grid<D>, vel: &mut FaceField<D>, known: &mut [Vec<bool>; D], keep: &[Vec<bool>; D], layers: usize) {
    for a in 0..D {
        let k = &known[a];
        // First candidates: unknown faces next to a known one, found line by
        // line along axis 0 so that coordinates need no division.
        let dims = grid.face_dims(a);
        let lines: Vec<Vec<usize>> = (0..k.len() / dims[0])
            .into_par_iter()
            .map(|line| {
                let first = line * dims[0];
                let mut c = grid.face_coords(a, first);
                let mut out = Vec::new();
                for i in 0..dims[0] {
                    let f = first + i;
                    if k[f] {
                        continue;
                    }
                    c[0] = i;
                    let mut near = false;
                    for b in 0..D {
                        let s = grid.face_stride(a, b);
                        near |= (c[b] > 0 && k[f - s]) || (c[b] + 1 < dims[b] && k[f + s]);
                    }
                    if near {
                        out.push(f);
                    }
                }
                out
            })
            .collect();
        let mut front: Vec<usize> = lines.concat();
        // Beyond the band nothing reads the field; keep it zero, not stale.
        vel.comp[a].par_iter_mut().zip(k.par_iter()).zip(keep[a].par_iter()).for_each(|((u, &k), &keep)| {
            if !k && !keep {
                *u = 0.0;
            }
        });
        for layer in 0..layers {
            let (u, k) = (&vel.comp[a], &known[a]);
            let values: Vec<f64> = front
                .par_iter()
                .map(|&f| {
                    let (mut sum, mut count) = (0.0, 0u32);
                    face_neighbours(grid, a, f, |g| {
                        if k[g] {
                            sum += u[g];
                            count += 1;
                        }
                    });
                    sum / count as f64
                })
                .collect();
            for (&f, &v) in front.iter().zip(&values) {
                vel.comp[a][f] = v;
                known[a][f] = true;
            }
            if layer + 1 == layers {
                break;
            }
            let k = &known[a];
            let mut next: Vec<usize> = Vec::new();
            for &f in &front {
                face_neighbours(grid, a, f, |g| {
                    if !k[g] {
                        next.push(g);
                    }
                });
            }
            next.sort_unstable();
            next.dedup();
            front = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Vector;

    #[test]
    fn constant_field_spreads_unchanged() {
        let grid = Grid::<2>::new([8, 8], 0.1, Vector::<2>::zeros());
        let mut vel = FaceField::zeros(&grid);
        let mut known: [Vec<bool>; 2] = std::array::from_fn(|a| vec![false; grid.num_faces(a)]);
        for a in 0..2 {
            for f in 0..grid.num_faces(a) {
                let c = grid.face_coords(a, f);
                if c[1] < 3 {
                    vel.comp[a][f] = 1.5;
                    known[a][f] = true;
                } else {
                    vel.comp[a][f] = 7.0;
                }
            }
        }
        let keep: [Vec<bool>; 2] = std::array::from_fn(|a| vec![false; grid.num_faces(a)]);
        extrapolate(&grid, &mut vel, &mut known, &keep, 2);
        for a in 0..2 {
            for f in 0..grid.num_faces(a) {
                let c = grid.face_coords(a, f);
                let expect = if c[1] < 5 { 1.5 } else { 0.0 };
                assert_eq!(vel.comp[a][f], expect, "axis {a} face {c:?}");
            }
        }
    }
}
