//! Cut-cell fractions (Batty, Bertails & Bridson 2007) from signed distances
//! sampled at the grid's nodes: of a segment, of a square, of every face.

use rayon::prelude::*;

use crate::grid::{ravel, unravel, FaceField, Grid, Vector};

/// Cut-cell fraction of the segment `[a, b]` inside (`phi < 0`), with `phi`
/// linear in between; exact for a straight boundary (Batty et al. 2007).
pub fn fraction_inside_segment(phi_a: f64, phi_b: f64) -> f64 {
    match (phi_a < 0.0, phi_b < 0.0) {
        (true, true) => 1.0,
        (true, false) => phi_a / (phi_a - phi_b),
        (false, true) => phi_b / (phi_b - phi_a),
        (false, false) => 0.0,
    }
}

/// Fraction of the unit square inside (`phi < 0`) from `phi` at its corners
/// (0,0), (1,0), (0,1), (1,1): the marching-squares cases of Batty et al.
/// (2007), exact for a planar boundary (bilinear `phi` otherwise).
pub fn fraction_inside_square(phi: [f64; 4]) -> f64 {
    // Corners counter-clockwise, so that list[k] and list[k + 1] share an edge.
    let mut l = [phi[0], phi[1], phi[3], phi[2]];
    let inside = |x: f64| x < 0.0;
    let f = fraction_inside_segment;
    let count = l.iter().filter(|&&x| inside(x)).count();
    match count {
        4 => 1.0,
        3 => {
            while inside(l[0]) {
                l.rotate_left(1);
            }
            1.0 - 0.5 * (1.0 - f(l[0], l[3])) * (1.0 - f(l[0], l[1]))
        }
        2 => {
            while !inside(l[0]) || !(inside(l[1]) || inside(l[2])) {
                l.rotate_left(1);
            }
            if inside(l[1]) {
                0.5 * (f(l[0], l[3]) + f(l[1], l[2]))
            } else if 0.25 * (l[0] + l[1] + l[2] + l[3]) < 0.0 {
                // Diagonal signs: the centre decides whether the inside connects.
                let outside = 0.5 * (1.0 - f(l[0], l[3])) * (1.0 - f(l[2], l[3])) + 0.5 * (1.0 - f(l[0], l[1])) * (1.0 - f(l[2], l[1]));
                1.0 - outside
            } else {
                0.5 * f(l[0], l[1]) * f(l[0], l[3]) + 0.5 * f(l[2], l[1]) * f(l[2], l[3])
            }
        }
        1 => {
            while !inside(l[0]) {
                l.rotate_left(1);
            }
            0.5 * f(l[0], l[3]) * f(l[0], l[1])
        }
        _ => 0.0,
    }
}

/// Nodes per axis of `grid`: `n + 1`.
pub fn node_dims<const D: usize>(grid: &Grid<D>) -> [usize; D] {
    std::array::from_fn(|b| grid.n[b] + 1)
}

/// Inclusive node index range covering the world box `[lower, upper]`,
/// clamped to the grid; `None` when the box misses the grid.
pub fn node_range<const D: usize>(grid: &Grid<D>, lower: &Vector<D>, upper: &Vector<D>) -> Option<([usize; D], [usize; D])> {
    let mut lo = [0; D];
    let mut hi = [0; D];
    for b in 0..D {
        let l = ((lower[b] - grid.origin[b]) / grid.dx).floor();
        let h = ((upper[b] - grid.origin[b]) / grid.dx).ceil();
        let top = grid.n[b] as f64;
        if !(l <= top && h >= 0.0 && l <= h) {
            return None;
        }
        lo[b] = l.max(0.0) as usize;
        hi[b] = h.min(top) as usize;
    }
    Some((lo, hi))
}

/// Fraction inside of every face of every axis `a` into `out.comp[a]`, from
/// the signed distance at the grid nodes (`node_phi`, axis 0 fastest, dims
/// `n + 1`): a face's corners are its face coordinates plus {0, 1} along the
/// other axes; [`fraction_inside_segment`] in 2D, [`fraction_inside_square`] in 3D.
pub fn face_fractions_inside<const D: usize>(grid: &Grid<D>, node_phi: &[f64], out: &mut FaceField<D>) {
    let nd = node_dims(grid);
    assert_eq!(node_phi.len(), nd.iter().product::<usize>(), "node_phi must hold one value per grid node");
    let stride = |b: usize| nd[..b].iter().product::<usize>();
    for a in 0..D {
        let dims = grid.face_dims(a);
        assert_eq!(out.comp[a].len(), grid.num_faces(a), "out must be a face field of this grid");
        let others: Vec<usize> = (0..D).filter(|&b| b != a).map(stride).collect();
        out.comp[a].par_chunks_mut(dims[0]).enumerate().for_each(|(r, row)| {
            let base = ravel(nd, unravel(dims, r * dims[0]));
            for (i, w) in row.iter_mut().enumerate() {
                let k = base + i;
                *w = if D == 2 {
                    fraction_inside_segment(node_phi[k], node_phi[k + others[0]])
                } else {
                    let (s, t) = (others[0], others[1]);
                    fraction_inside_square([node_phi[k], node_phi[k + s], node_phi[k + t], node_phi[k + s + t]])
                };
            }
        });
    }
}

/// Evaluate `sdf` at the grid nodes (node `c` at `origin + c dx`) whose index
/// lies in the inclusive box `[lo, hi]`, in parallel; `out` holds one value
/// per node (axis 0 fastest) and keeps its other values.
pub fn sample_nodes<const D: usize>(grid: &Grid<D>, lo: [usize; D], hi: [usize; D], sdf: impl Fn(&Vector<D>) -> f64 + Sync, out: &mut [f64]) {
    let nd = node_dims(grid);
    assert_eq!(out.len(), nd.iter().product::<usize>(), "out must hold one value per grid node");
    let hi: [usize; D] = std::array::from_fn(|b| hi[b].min(nd[b] - 1));
    if (0..D).any(|b| lo[b] > hi[b]) {
        return;
    }
    out.par_chunks_mut(nd[0]).enumerate().for_each(|(r, row)| {
        let c = unravel(nd, r * nd[0]);
        if (1..D).any(|b| c[b] < lo[b] || c[b] > hi[b]) {
            return;
        }
        let mut x = Vector::<D>::from_fn(|b, _| grid.origin[b] + c[b] as f64 * grid.dx);
        for (i, v) in row.iter_mut().enumerate().take(hi[0] + 1).skip(lo[0]) {
            x[0] = grid.origin[0] + i as f64 * grid.dx;
            *v = sdf(&x);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::super::mesh::xyz;
    use super::super::polygon::cross2;
    use super::super::shape::tests::unit_cube;
    use super::*;
    use crate::geometry::Shape;
    use crate::math::rng::uniform;
    use nalgebra::{Vector2, Vector3};
    use std::f64::consts::PI;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn fraction_inside_segment_is_exact_for_lines() {
        for i in 0..200 {
            let (t0, slope) = (uniform(1, i, 0) * 1.4 - 0.2, uniform(1, i, 1) * 4.0 - 2.0);
            if slope.abs() < 1e-3 {
                continue;
            }
            // phi(t) = slope (t - t0): inside is t < t0 for a positive slope.
            let f = fraction_inside_segment(-slope * t0, slope * (1.0 - t0));
            let want = if slope > 0.0 { t0.clamp(0.0, 1.0) } else { 1.0 - t0.clamp(0.0, 1.0) };
            assert!(close(f, want, 1e-14), "{f} vs {want}");
        }
        assert_eq!(fraction_inside_segment(-1.0, -2.0), 1.0);
        assert_eq!(fraction_inside_segment(0.0, 1.0), 0.0);
        assert_eq!(fraction_inside_segment(0.0, -1.0), 1.0);
    }

    /// Area of the unit square where `n · x < c`, by clipping the square.
    fn clipped_square_area(n: &Vector2<f64>, c: f64) -> f64 {
        let sq = [Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(1.0, 1.0), Vector2::new(0.0, 1.0)];
        let mut poly = Vec::new();
        for k in 0..4 {
            let (a, b) = (sq[k], sq[(k + 1) % 4]);
            let (fa, fb) = (n.dot(&a) - c, n.dot(&b) - c);
            if fa < 0.0 {
                poly.push(a);
            }
            if (fa < 0.0) != (fb < 0.0) {
                poly.push(a + (b - a) * (fa / (fa - fb)));
            }
        }
        let m = poly.len();
        (0..m).map(|k| cross2(&poly[k], &poly[(k + 1) % m])).sum::<f64>().abs() * 0.5
    }

    #[test]
    fn fraction_inside_square_is_exact_for_planes() {
        for i in 0..2000 {
            let t = 2.0 * PI * uniform(2, i, 0);
            let n = Vector2::new(t.cos(), t.sin());
            let c = uniform(2, i, 1) * 2.4 - 0.9;
            let phi = [0.0, n.x, n.y, n.x + n.y].map(|p| p - c);
            let (f, want) = (fraction_inside_square(phi), clipped_square_area(&n, c));
            assert!(close(f, want, 1e-12), "angle {t}, offset {c}: {f} vs {want}");
        }
        assert_eq!(fraction_inside_square([-1.0; 4]), 1.0);
        assert_eq!(fraction_inside_square([1.0; 4]), 0.0);
        // Diagonal signs (a saddle): the centre's sign picks connected or separate corners.
        let joined = fraction_inside_square([-1.0, 0.5, 0.5, -1.0]);
        let apart = fraction_inside_square([-0.5, 1.0, 1.0, -0.5]);
        assert!(close(joined, 1.0 - 2.0 * 0.5 * (1.0 / 3.0) * (1.0 / 3.0), 1e-15), "{joined}");
        assert!(close(apart, 2.0 * 0.5 * (1.0 / 3.0) * (1.0 / 3.0), 1e-15), "{apart}");
    }

    fn node_phi<const D: usize>(grid: &Grid<D>, sdf: impl Fn(&Vector<D>) -> f64 + Sync) -> Vec<f64> {
        let nd = node_dims(grid);
        let mut phi = vec![f64::NAN; nd.iter().product()];
        sample_nodes(grid, [0; D], grid.n, sdf, &mut phi);
        phi
    }

    #[test]
    fn face_fractions_of_a_half_plane_are_exact() {
        // 2D: faces are segments; the inside length along a segment of a line is exact.
        let g = Grid::<2>::new([7, 6], 0.25, Vector::<2>::new(-0.3, 0.1));
        let n = Vector::<2>::new(0.6f64.cos(), 0.6f64.sin());
        let c = 0.7;
        let phi = node_phi(&g, |x| n.dot(x) - c);
        let mut out = FaceField::zeros(&g);
        face_fractions_inside(&g, &phi, &mut out);
        let mut partial = 0;
        for a in 0..2 {
            let b = 1 - a;
            for f in 0..g.num_faces(a) {
                let fc = g.face_coords(a, f);
                let p0 = Vector::<2>::from_fn(|k, _| g.origin[k] + fc[k] as f64 * g.dx);
                let (s0, s1) = (n.dot(&p0) - c, n[b] * g.dx);
                let t = (-s0 / s1).clamp(0.0, 1.0);
                let want = if s1 > 0.0 { t } else { 1.0 - t };
                assert!(close(out.comp[a][f], want, 1e-12), "axis {a} face {fc:?}: {} vs {want}", out.comp[a][f]);
                partial += (want > 0.0 && want < 1.0) as usize;
            }
        }
        assert!(partial > 10);
        // 3D: faces are squares; compare with the clipped square for the plane's trace.
        let g = Grid::<3>::new([5, 4, 6], 0.2, Vector::<3>::new(0.1, -0.2, 0.0));
        let n = Vector::<3>::new(0.3, -0.5, 0.8).normalize();
        let c = 0.25;
        let phi = node_phi(&g, |x| n.dot(x) - c);
        let mut out = FaceField::zeros(&g);
        face_fractions_inside(&g, &phi, &mut out);
        let mut partial = 0;
        for a in 0..3 {
            let (u, w) = ((a + 1) % 3, (a + 2) % 3);
            for f in 0..g.num_faces(a) {
                let fc = g.face_coords(a, f);
                let p0 = Vector::<3>::from_fn(|k, _| g.origin[k] + fc[k] as f64 * g.dx);
                let n2 = Vector2::new(n[u], n[w]) * g.dx;
                let want = clipped_square_area(&n2, c - n.dot(&p0));
                assert!(close(out.comp[a][f], want, 1e-12), "axis {a} face {fc:?}: {} vs {want}", out.comp[a][f]);
                partial += (want > 0.0 && want < 1.0) as usize;
            }
        }
        assert!(partial > 20);
    }

    /// Faces of a tilted convex box whose corners all lie where one face plane
    /// alone gives the signed distance are cut by that plane only: exact there.
    fn check_tilted_box<const D: usize>(grid: &Grid<D>, shape: &Shape<D>, planes: &[(Vector<D>, f64)]) -> usize {
        let phi = node_phi(grid, |x| shape.signed_distance(x));
        let mut out = FaceField::zeros(grid);
        face_fractions_inside(grid, &phi, &mut out);
        let nd = node_dims(grid);
        let mut exact = 0;
        for a in 0..D {
            for f in 0..grid.num_faces(a) {
                let fc = grid.face_coords(a, f);
                let others: Vec<usize> = (0..D).filter(|&b| b != a).collect();
                let corners: Vec<[usize; D]> = (0..1 << (D - 1))
                    .map(|m| {
                        let mut c = fc;
                        for (k, &b) in others.iter().enumerate() {
                            c[b] += (m >> k) & 1;
                        }
                        c
                    })
                    .collect();
                let pos = |c: &[usize; D]| Vector::<D>::from_fn(|k, _| grid.origin[k] + c[k] as f64 * grid.dx);
                let Some((n, d)) = planes.iter().find(|(n, d)| corners.iter().all(|c| close(phi[ravel(nd, *c)], n.dot(&pos(c)) - d, 1e-13))) else {
                    continue;
                };
                let p0 = pos(&fc);
                let want = if D == 2 {
                    let (s0, s1) = (n.dot(&p0) - d, n[others[0]] * grid.dx);
                    if s1 == 0.0 {
                        if s0 < 0.0 {
                            1.0
                        } else {
                            0.0
                        }
                    } else {
                        let t = (-s0 / s1).clamp(0.0, 1.0);
                        if s1 > 0.0 {
                            t
                        } else {
                            1.0 - t
                        }
                    }
                } else {
                    let n2 = Vector2::new(n[others[0]], n[others[1]]) * grid.dx;
                    clipped_square_area(&n2, d - n.dot(&p0))
                };
                assert!(close(out.comp[a][f], want, 1e-12), "axis {a} face {fc:?}: {} vs {want}", out.comp[a][f]);
                exact += (want > 0.0 && want < 1.0) as usize;
            }
        }
        exact
    }

    #[test]
    fn face_fractions_of_a_tilted_box_are_exact_on_planar_pieces() {
        let (ang, centre, half) = (0.4f64, Vector2::new(0.52, 0.47), [0.3, 0.18]);
        let (e0, e1) = (Vector2::new(ang.cos(), ang.sin()), Vector2::new(-ang.sin(), ang.cos()));
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(s, t)| centre + e0 * (s * half[0]) + e1 * (t * half[1])).map(|p| [p.x, p.y]);
        let shape = Shape::<2>::polygon(corners.to_vec()).unwrap();
        let planes: Vec<(Vector<2>, f64)> =
            [(e0, half[0]), (-e0, half[0]), (e1, half[1]), (-e1, half[1])].iter().map(|(n, h)| (*n, n.dot(&centre) + h)).collect();
        let g = Grid::<2>::new([12, 11], 0.09, Vector::<2>::new(0.0, 0.0));
        assert!(check_tilted_box(&g, &shape, &planes) > 12);

        // 3D: the unit cube mesh rotated about (1, 2, 2)/3 and moved.
        let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(1.0, 2.0, 2.0));
        let rot = nalgebra::Rotation3::from_axis_angle(&axis, 0.5);
        let shift = Vector3::new(0.45, 0.5, 0.4);
        let (v, t) = unit_cube();
        let v: Vec<[f64; 3]> = v.iter().map(|p| xyz(&(rot * (Vector3::from(*p) - Vector3::repeat(0.5)) * 0.5 + shift))).collect();
        let shape = Shape::<3>::mesh(v, t).unwrap();
        let planes: Vec<(Vector<3>, f64)> = (0..6)
            .map(|k| {
                let mut n = Vector3::zeros();
                n[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                let n = rot * n;
                (n, n.dot(&shift) + 0.25)
            })
            .collect();
        let g = Grid::<3>::new([9, 9, 9], 0.1, Vector::<3>::zeros());
        assert!(check_tilted_box(&g, &shape, &planes) > 30);
    }

    #[test]
    fn sample_nodes_fills_only_its_box() {
        let g = Grid::<3>::new([4, 3, 5], 0.5, Vector::<3>::new(1.0, 2.0, 3.0));
        let nd = node_dims(&g);
        let mut out = vec![-7.0; nd.iter().product()];
        sample_nodes(&g, [1, 0, 2], [3, 9, 4], |x| x[0] + 10.0 * x[1] + 100.0 * x[2], &mut out);
        for (k, &v) in out.iter().enumerate() {
            let c = unravel(nd, k);
            let inside = (1..=3).contains(&c[0]) && (2..=4).contains(&c[2]);
            let x = Vector::<3>::from_fn(|b, _| g.origin[b] + c[b] as f64 * g.dx);
            let want = if inside { x[0] + 10.0 * x[1] + 100.0 * x[2] } else { -7.0 };
            assert_eq!(v, want, "node {c:?}");
        }
        let r = node_range(&g, &Vector::<3>::new(1.6, 0.0, 4.1), &Vector::<3>::new(2.1, 2.4, 9.0)).unwrap();
        assert_eq!(r, ([1, 0, 2], [3, 1, 5]));
        assert!(node_range(&g, &Vector::<3>::new(9.0, 0.0, 0.0), &Vector::<3>::new(10.0, 9.0, 9.0)).is_none());
    }
}
