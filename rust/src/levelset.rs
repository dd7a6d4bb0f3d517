//! The liquid level set from the particles' volume fraction.
//!
//! The tent-kernel volume fraction `F` of a flat surface at signed height `d`
//! above a cell centre is the tent's cumulative integral,
//! `F = 1/2 + d/dx - sign(d) (d/dx)^2 / 2` for `|d| <= dx`. Inverting it gives
//! a signed distance that is exact for flat, uniformly filled surfaces and
//! smooth elsewhere; its zero crossing feeds the ghost-fluid fraction
//! (Gibou et al. 2002) of the pressure solve.

use crate::grid::{FaceField, Grid};
use rayon::prelude::*;

/// Signed distance (negative in the liquid), in units of `dx`, from a volume
/// fraction; clamped to [-1, 1] because only neighbours of the surface use it.
#[inline]
pub fn phi_from_fraction(f: f64) -> f64 {
    let f = f.clamp(0.0, 1.0);
    if f >= 0.5 {
        -(1.0 - (2.0 * (1.0 - f)).sqrt())
    } else {
        1.0 - (2.0 * f).sqrt()
    }
}

/// Fill `phi` (in metres) from the volume fraction.
pub fn level_set(fraction: &[f64], dx: f64, phi: &mut [f64]) {
    phi.par_iter_mut().zip(fraction.par_iter()).for_each(|(p, &f)| *p = dx * phi_from_fraction(f));
}

/// Fraction of a cell's volume that is liquid, from the level set at its
/// centre (exact for a flat surface crossing it).
#[inline]
pub fn cell_liquid_fraction(phi: f64, dx: f64) -> f64 {
    (0.5 - phi / dx).clamp(0.0, 1.0)
}

/// Ghost-fluid fraction of a liquid-air face: the distance from the liquid
/// cell centre to the surface over the cell spacing, kept away from zero so
/// the matrix stays well conditioned.
#[inline]
pub fn ghost_fraction(phi_liquid: f64, phi_air: f64) -> f64 {
    const THETA_MIN: f64 = 1e-2;
    (phi_liquid / (phi_liquid - phi_air)).max(THETA_MIN)
}

/// Make `phi` a signed distance within `layers` cells of its zero crossing,
/// keeping the values of the cells that straddle it (a cell with a
/// neighbour of the other sign), which alone place the surface for the
/// pressure solve. Each further layer takes the first-order eikonal update
/// from the layer before (the fast-marching formula with the smallest
/// known neighbour on each axis), so that a level set carried from step to
/// step keeps unit slope next to its zero and no plateau reaches it.
pub fn redistance_near_surface<const D: usize>(grid: &Grid<D>, phi: &mut [f64], layers: usize) {
    let dx = grid.dx;
    let n = phi.len();
    let neighbours = |i: usize, out: &mut [Option<usize>; 6]| {
        let c = grid.cell_coords(i);
        for a in 0..D {
            let s = grid.cell_stride(a);
            out[2 * a] = (c[a] > 0).then(|| i - s);
            out[2 * a + 1] = (c[a] + 1 < grid.n[a]).then(|| i + s);
        }
    };
    let mut known: Vec<bool> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut nb = [None; 6];
            neighbours(i, &mut nb);
            nb[..2 * D].iter().flatten().any(|&j| (phi[j] < 0.0) != (phi[i] < 0.0))
        })
        .collect();
    for _ in 0..layers {
        let update: Vec<Option<f64>> = (0..n)
            .into_par_iter()
            .map(|i| {
                if known[i] {
                    return None;
                }
                let mut nb = [None; 6];
                neighbours(i, &mut nb);
                let mut per_axis = [f64::INFINITY; 3];
                for a in 0..D {
                    for j in [nb[2 * a], nb[2 * a + 1]].into_iter().flatten() {
                        if known[j] {
                            per_axis[a] = per_axis[a].min(phi[j].abs());
                        }
                    }
                }
                let mut d: Vec<f64> = per_axis[..D].iter().copied().filter(|v| v.is_finite()).collect();
                if d.is_empty() {
                    return None;
                }
                d.sort_by(f64::total_cmp);
                // Solve sum_k (u - d_k)^2 = dx^2 over the smallest axes that keep u above them.
                let mut u = d[0] + dx;
                for m in 2..=d.len() {
                    if u <= d[m - 1] {
                        break;
                    }
                    let (s1, s2): (f64, f64) = (d[..m].iter().sum(), d[..m].iter().map(|v| v * v).sum());
                    let mf = m as f64;
                    let disc = s1 * s1 - mf * (s2 - dx * dx);
                    u = (s1 + disc.max(0.0).sqrt()) / mf;
                }
                Some(if phi[i] < 0.0 { -u } else { u })
            })
            .collect();
        let mut any = false;
        for (i, u) in update.into_iter().enumerate() {
            if let Some(u) = u {
                phi[i] = u;
                known[i] = true;
                any = true;
            }
        }
        if !any {
            break;
        }
    }
}

/// Join to the liquid the small voids it encloses: connected sets of at most
/// `max_cells` non-liquid cells (connected through open faces, none in the
/// top row) whose every open face leads into the liquid. Particle noise
/// empties such cells now and then deep in the water; marked air, they would
/// hold `p = 0` there and send a pressure spike through the liquid around.
/// The level set there becomes `-dx / 2`. Returns how many cells joined.
pub fn fill_enclosed_voids<const D: usize>(grid: &Grid<D>, open: &FaceField<D>, max_cells: usize, liquid: &mut [bool], phi: &mut [f64]) -> usize {
    const UNSEEN: u8 = 0;
    const OPEN_AIR: u8 = 1;
    let top = grid.n[D - 1] - 1;
    let mut state = vec![UNSEEN; liquid.len()];
    let mut void = Vec::new();
    let mut joined = 0;
    // The cells across the open faces of `cell`.
    let open_neighbours = |cell: usize, out: &mut Vec<usize>| {
        out.clear();
        let c = grid.cell_coords(cell);
        for a in 0..D {
            let mut cu = c;
            cu[a] += 1;
            if c[a] > 0 && open.comp[a][grid.face_index(a, c)] > 0.0 {
                out.push(cell - grid.cell_stride(a));
            }
            if c[a] + 1 < grid.n[a] && open.comp[a][grid.face_index(a, cu)] > 0.0 {
                out.push(cell + grid.cell_stride(a));
            }
        }
    };
    let mut around = Vec::new();
    for start in 0..liquid.len() {
        if liquid[start] || state[start] != UNSEEN {
            continue;
        }
        open_neighbours(start, &mut around);
        if !around.iter().any(|&j| liquid[j]) {
            continue;
        }
        // Grow the void from `start`; give up once it is too big, reaches
        // the top row or meets air already known to be open.
        void.clear();
        void.push(start);
        state[start] = OPEN_AIR;
        let mut enclosed = true;
        let mut k = 0;
        while k < void.len() && enclosed {
            let cell = void[k];
            k += 1;
            if grid.cell_coords(cell)[D - 1] == top {
                enclosed = false;
                break;
            }
            open_neighbours(cell, &mut around);
            for &j in &around {
                if liquid[j] {
                    continue;
                }
                if state[j] == OPEN_AIR && !void.contains(&j) || void.len() >= max_cells && !void.contains(&j) {
                    enclosed = false;
                    break;
                }
                if state[j] == UNSEEN {
                    state[j] = OPEN_AIR;
                    void.push(j);
                }
            }
        }
        if enclosed {
            for &cell in &void {
                liquid[cell] = true;
                phi[cell] = -0.5 * grid.dx;
            }
            joined += void.len();
        }
    }
    joined
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_is_exact_for_a_flat_surface() {
        for k in -10..=10 {
            let d = k as f64 / 10.0;
            let f = if d >= 0.0 { 0.5 + d - d * d / 2.0 } else { 0.5 + d + d * d / 2.0 };
            assert!((phi_from_fraction(f) + d).abs() < 1e-12, "d = {d}");
        }
        assert_eq!(phi_from_fraction(0.0), 1.0);
        assert_eq!(phi_from_fraction(1.3), -1.0);
    }

    #[test]
    fn ghost_fraction_is_the_distance_ratio() {
        assert!((ghost_fraction(-0.25, 0.75) - 0.25).abs() < 1e-15);
        assert_eq!(ghost_fraction(-1e-9, 1.0), 1e-2);
    }

    #[test]
    fn small_voids_in_the_liquid_join_it_and_open_air_stays() {
        use crate::grid::Vector;
        let grid = Grid::<2>::new([8, 8], 0.1, Vector::<2>::zeros());
        let open = FaceField::open_tank(&grid);
        // Liquid below row 5; a one-cell void at (3, 2), a two-cell void at
        // (5..=6, 1), and a big pocket of 2 x 3 cells at (0..=1, 1..=3).
        let idx = |i: usize, j: usize| grid.cell_index([i, j]);
        let mut liquid: Vec<bool> = (0..64).map(|c| grid.cell_coords(c)[1] < 5).collect();
        for (i, j) in [(3, 2), (5, 1), (6, 1), (0, 1), (1, 1), (0, 2), (1, 2), (0, 3), (1, 3)] {
            liquid[idx(i, j)] = false;
        }
        let mut phi: Vec<f64> = liquid.iter().map(|&l| if l { -0.05 } else { 0.05 }).collect();
        let joined = fill_enclosed_voids(&grid, &open, 4, &mut liquid, &mut phi);
        assert_eq!(joined, 3);
        assert!(liquid[idx(3, 2)] && liquid[idx(5, 1)] && liquid[idx(6, 1)]);
        assert_eq!(phi[idx(3, 2)], -0.05);
        assert!(!liquid[idx(0, 1)] && !liquid[idx(1, 3)], "a pocket of 6 cells stays air");
        assert!(!liquid[idx(3, 6)], "the air above stays air");
        // A void that opens into the air above is no void.
        let mut liquid: Vec<bool> = (0..64).map(|c| grid.cell_coords(c)[1] < 5).collect();
        liquid[idx(4, 4)] = false;
        let joined = fill_enclosed_voids(&grid, &open, 4, &mut liquid, &mut phi);
        assert_eq!(joined, 0);
    }
}
