//! The liquid level set from the particles' volume fraction.
//!
//! The tent-kernel volume fraction `F` of a flat surface at signed height `d`
//! above a cell centre is the tent's cumulative integral,
//! `F = 1/2 + d/dx - sign(d) (d/dx)^2 / 2` for `|d| <= dx`. Inverting it gives
//! a signed distance that is exact for flat, uniformly filled surfaces and
//! smooth elsewhere; its zero crossing feeds the ghost-fluid fraction
//! (Gibou et al. 2002) of the pressure solve.
//!
//! That fraction is noisy: the seeding's jitter moves it by up to 0.15 in a
//! cell at the surface (0.5 dx of level set where the surface lies near a
//! face, where the inversion is steep), so a flat surface read from it is
//! bumpy and the bumps drive a flow of their own (still water: kinetic over
//! potential energy 1e-7 to 1e-5). The surface the solver uses is therefore
//! a level set carried from step to step (advected, and redistanced next to
//! its zero) that the particles correct only where their fraction differs
//! from the carried one's by more than a band (`simulation.surface_band`):
//! noise within the band leaves a surface at rest exactly at rest, and the
//! particles still decide where the liquid is.

use crate::grid::{deterministic_sum_pair_at, interpolate_component, FaceField, Grid, Vector};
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

/// The tent-kernel volume fraction of a cell whose centre lies at signed
/// distance `phi` (in units of `dx`, negative in the liquid) from a flat
/// surface: the inverse of [`phi_from_fraction`].
#[inline]
pub fn fraction_from_phi(phi: f64) -> f64 {
    let d = (-phi).clamp(-1.0, 1.0);
    0.5 + d - d.signum() * d * d / 2.0
}

/// Fill `phi` (in metres) from the volume fraction.
pub fn level_set(fraction: &[f64], dx: f64, phi: &mut [f64]) {
    phi.par_iter_mut().zip(fraction.par_iter()).for_each(|(p, &f)| *p = dx * phi_from_fraction(f));
}

/// Fill `phi` (in metres) from the particles' `fraction`, held to the
/// `carried` level set wherever the two fractions agree within `band`:
/// the fraction used is the particles' moved toward the carried one's by
/// at most `band`, so the particles move the surface only by what their
/// fraction differs beyond the band. Beyond a cell from the surface, where
/// the fraction saturates, the carried distance stands on the side the
/// particles agree on. Then the surface moves as one by the mean depth of
/// the fraction the particles hold beyond it, less `seeded_depth`, so that
/// the liquid's volume follows the particles'; that depth is returned
/// (given the seeded surface and `None`, it measures the seeding's noise).
/// Only `held` cells are held and counted; the others take the particles'
/// level set as it is. Cells that straddle
/// the result's zero keep their values; the layers beyond are redistanced
/// ([`redistance_near_surface`]).
pub fn correct_carried_level_set<const D: usize>(
    grid: &Grid<D>,
    fraction: &[f64],
    carried: &[f64],
    band: f64,
    seeded_depth: Option<f64>,
    held: impl Fn(usize) -> bool + Sync,
    phi: &mut [f64],
) -> f64 {
    let dx = grid.dx;
    // Asked once per cell, in the pass that sets the cell: the sums below ask it of each cell and its neighbours.
    let held: Vec<bool> = phi
        .par_iter_mut()
        .zip(fraction.par_iter())
        .zip(carried.par_iter())
        .enumerate()
        .map(|(i, ((p, &f), &carried))| {
            let held = held(i);
            *p = if held { held_value(f, carried, band, dx) } else { dx * phi_from_fraction(f) };
            held
        })
        .collect();
    // The band holds the surface against noise, and would hold it against a
    // slow drift of the particles' volume too. The tent fraction is linear in
    // the particles' positions, and a column's fractions add up to its height
    // (plus a half) over the two cells its surface lies between, so the
    // fraction the particles hold beyond the level set's, over the cells that
    // straddle its zero, is the volume the level set misses, in cells, and
    // the faces its zero crosses count its area. The
    // surface moves as one (a flat surface moved as one stays at rest) by
    // that mean depth less the seeding's (`seeded_depth`, the noise of the
    // jitter, which would otherwise move still water; none: this is the
    // seeding, and nothing moves), beyond a tolerance.
    // Only `held` cells take part. Both sums at once, each in the chunks and
    // order of its own `deterministic_sum` over every cell, asked only of the
    // cells with a neighbour of the other sign (the redistancing's first
    // front): any other cell crosses nothing, and both its terms are 0.0.
    let (straddling, front) = straddling_cells(grid, phi);
    let (excess, crossings) = deterministic_sum_pair_at(phi.len(), &front, |i| {
        if !held[i] {
            return (0.0, 0.0);
        }
        let c = grid.cell_coords(i);
        let liquid = phi[i] < 0.0;
        let crosses = |j: usize| held[j] && (phi[j] < 0.0) != liquid;
        // Straddling: a crossing to either side; counted: those to the upper side.
        let (mut straddles, mut upper) = (false, 0usize);
        for a in 0..D {
            let s = grid.cell_stride(a);
            straddles |= c[a] > 0 && crosses(i - s);
            if c[a] + 1 < grid.n[a] && crosses(i + s) {
                straddles = true;
                upper += 1;
            }
        }
        let excess = if straddles { fraction[i] - fraction_from_phi(phi[i] / dx) } else { 0.0 };
        (excess, upper as f64)
    });
    let depth = if crossings > 0.0 { excess / crossings } else { 0.0 };
    let drift = depth - seeded_depth.unwrap_or(depth);
    let shift = dx * (drift.abs() - SHIFT_TOLERANCE).max(0.0).copysign(drift);
    // Round-off alone moves nothing: a cell centred on the surface would change sides.
    if shift.abs() > 1e-9 * dx {
        phi.par_iter_mut().for_each(|p| {
            if p.abs() < 1.5 * dx {
                *p -= shift;
            }
        });
        // The shift may have moved cells across the zero.
        redistance_near_surface(grid, phi, REDISTANCE_LAYERS);
    } else {
        redistance_layers(grid, phi, REDISTANCE_LAYERS, straddling, front);
    }
    depth
}

/// The level set (in metres) of a held cell from the particles' fraction `f`
/// and the `carried` level set: see [`correct_carried_level_set`].
#[inline]
fn held_value(f: f64, carried: f64, band: f64, dx: f64) -> f64 {
    let f_carried = fraction_from_phi(carried / dx);
    if (f_carried - f).abs() <= band {
        // The carried value itself, not its round trip through the
        // inversion, whose round-off would pick the side of a cell centred
        // on the surface at random.
        return carried;
    }
    let f = f + (f_carried - f).clamp(-band, band);
    if carried.abs() > dx && (f >= 1.0 || f <= 0.0) {
        carried
    } else {
        dx * phi_from_fraction(f)
    }
}

/// Mean depth of the particles' drift, in cells, that the surface does not
/// follow: moving the whole surface at every step by the noise of the drift
/// fed the sloshing energy (40 s: 1.011 of the initial, 1.000 with this).
const SHIFT_TOLERANCE: f64 = 0.02;

/// Layers redistanced beyond the surface: the carried level set's
/// backtrace reads at most one cell away at `cfl <= 1`, and the layers
/// past that keep the slope of the one it reads.
pub const REDISTANCE_LAYERS: usize = 3;

/// Carry `previous` over `dt` through the face velocity `vel` (the field
/// the particles move through this step): semi-Lagrangian, with the
/// midpoint backtrace of the particles' own advection; with `cubic`, the
/// clamped cubic interpolation near the surface.
pub fn advect_level_set<const D: usize>(grid: &Grid<D>, vel: &FaceField<D>, previous: &[f64], dt: f64, cubic: bool, out: &mut [f64]) {
    out.par_iter_mut().enumerate().for_each(|(i, out)| {
        let x = grid.cell_center(grid.cell_coords(i));
        let mid = x - 0.5 * dt * vel.interpolate(grid, &x);
        let back = x - dt * vel.interpolate(grid, &mid);
        let linear = interpolate_component(grid, D, previous, &back);
        *out = if cubic && linear.abs() < CUBIC_BAND * grid.dx { interpolate_cubic_clamped(grid, previous, &back) } else { linear };
    });
}

/// Distance from the surface, in cells, within which the carried level set is
/// interpolated by the clamped cubic; beyond, where only the sign matters, linearly.
const CUBIC_BAND: f64 = 2.5;

/// Catmull-Rom interpolation of a cell-centred field at `x`, clamped to the
/// range of the 2^D cells around it (so that it makes no new extremum).
/// Linear interpolation's backtrace diffuses the carried surface by about
/// `u dt (dx - u dt) / 2` a step, which the particles undo only beyond the band:
/// a standing wave's crests sit that much low, and the wave loses its energy.
fn interpolate_cubic_clamped<const D: usize>(grid: &Grid<D>, field: &[f64], x: &Vector<D>) -> f64 {
    let (lo, t) = grid.stencil(D, x);
    let mut weights = [[0.0; 4]; D];
    for b in 0..D {
        let t = t[b];
        let (t2, t3) = (t * t, t * t * t);
        weights[b] = [(-t3 + 2.0 * t2 - t) / 2.0, (3.0 * t3 - 5.0 * t2 + 2.0) / 2.0, (-3.0 * t3 + 4.0 * t2 + t) / 2.0, (t3 - t2) / 2.0];
    }
    let mut value = 0.0;
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for corner in 0..4usize.pow(D as u32) {
        let mut c = [0usize; D];
        let mut w = 1.0;
        let mut central = true;
        let mut k = corner;
        for b in 0..D {
            let o = k % 4;
            k /= 4;
            central &= o == 1 || o == 2;
            c[b] = (lo[b] as isize + o as isize - 1).clamp(0, grid.n[b] as isize - 1) as usize;
            w *= weights[b][o];
        }
        let f = field[grid.cell_index(c)];
        value += w * f;
        if central {
            low = low.min(f);
            high = high.max(f);
        }
    }
    value.clamp(low, high)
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
/// step keeps unit slope next to its zero: the particles' level set is
/// clamped at one cell, and a carried plateau that reached the surface
/// cells would move the surface (a sloshing period +1.1% at L/40).
pub fn redistance_near_surface<const D: usize>(grid: &Grid<D>, phi: &mut [f64], layers: usize) {
    let (known, front) = straddling_cells(grid, phi);
    redistance_layers(grid, phi, layers, known, front);
}

/// Which cells straddle the zero of `phi` (a face neighbour of the other
/// sign), and those cells in ascending order.
fn straddling_cells<const D: usize>(grid: &Grid<D>, phi: &[f64]) -> (Vec<bool>, Vec<usize>) {
    let n = phi.len();
    let straddling: Vec<bool> = (0..n)
        .into_par_iter()
        .map(|i| {
            let c = grid.cell_coords(i);
            let liquid = phi[i] < 0.0;
            (0..D).any(|a| {
                let s = grid.cell_stride(a);
                (c[a] > 0 && (phi[i - s] < 0.0) != liquid) || (c[a] + 1 < grid.n[a] && (phi[i + s] < 0.0) != liquid)
            })
        })
        .collect();
    let cells = (0..n).into_par_iter().filter(|&i| straddling[i]).collect();
    (straddling, cells)
}

/// [`redistance_near_surface`] from the straddling cells of `phi` as
/// [`straddling_cells`] gives them.
fn redistance_layers<const D: usize>(grid: &Grid<D>, phi: &mut [f64], layers: usize, mut known: Vec<bool>, mut front: Vec<usize>) {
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
    // A layer reaches only the unknown neighbours of the layer before it (the
    // straddling cells first): every other unknown cell has no known neighbour.
    let mut queued = vec![false; n];
    let mut next = Vec::new();
    for _ in 0..layers {
        next.clear();
        let mut nb = [None; 6];
        for &i in &front {
            neighbours(i, &mut nb);
            for j in nb[..2 * D].iter().flatten().copied() {
                if !known[j] && !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        if next.is_empty() {
            break;
        }
        let update: Vec<f64> = next
            .par_iter()
            .map(|&i| {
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
                let d = &mut per_axis[..D];
                d.sort_by(f64::total_cmp);
                let count = d.iter().filter(|v| v.is_finite()).count();
                // Solve sum_k (u - d_k)^2 = dx^2 over the smallest axes that keep u above them.
                let mut u = d[0] + dx;
                for m in 2..=count {
                    if u <= d[m - 1] {
                        break;
                    }
                    let (s1, s2): (f64, f64) = (d[..m].iter().sum(), d[..m].iter().map(|v| v * v).sum());
                    let mf = m as f64;
                    let disc = s1 * s1 - mf * (s2 - dx * dx);
                    u = (s1 + disc.max(0.0).sqrt()) / mf;
                }
                if phi[i] < 0.0 {
                    -u
                } else {
                    u
                }
            })
            .collect();
        for (&i, u) in next.iter().zip(update) {
            phi[i] = u;
            known[i] = true;
        }
        std::mem::swap(&mut front, &mut next);
    }
}

/// Join to the liquid the small voids it encloses: connected sets of at most
/// `max_cells` non-liquid cells (connected through open faces, none in the
/// top row) whose every open face leads into the liquid. Particle noise
/// empties such cells now and then deep in the water; marked air, they would
/// hold `p = 0` there and send a pressure spike through the liquid around.
/// The level set there becomes `-dx / 2`. Returns the cells that joined.
pub fn fill_enclosed_voids<const D: usize>(grid: &Grid<D>, open: &FaceField<D>, max_cells: usize, liquid: &mut [bool], phi: &mut [f64]) -> Vec<usize> {
    const UNSEEN: u8 = 0;
    const OPEN_AIR: u8 = 1;
    let top = grid.n[D - 1] - 1;
    let mut state = vec![UNSEEN; liquid.len()];
    let mut void = Vec::new();
    let mut joined = Vec::new();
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
            joined.extend_from_slice(&void);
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
    fn the_fraction_of_a_distance_inverts_the_distance_of_a_fraction() {
        for k in 0..=40 {
            let f = k as f64 / 40.0;
            assert!((fraction_from_phi(phi_from_fraction(f)) - f).abs() < 1e-12, "f = {f}");
        }
        assert_eq!(fraction_from_phi(-2.0), 1.0);
        assert_eq!(fraction_from_phi(3.0), 0.0);
    }

    /// The carried surface's backtrace must not diffuse a wave away: a sine
    /// surface one cell high and 40 cells long, carried back and forth 0.3 cells
    /// a step for 100 steps (which brings it back to where it was), keeps its
    /// height within 1% (measured: 0.993); linear interpolation alone loses more than
    /// a tenth of it.
    #[test]
    fn carried_surface_keeps_a_wave_s_height() {
        let grid = Grid::<2>::new([40, 20], 0.05, Vector::<2>::zeros());
        let (dx, height) = (grid.dx, 0.05);
        let mut phi: Vec<f64> = (0..grid.num_cells())
            .map(|i| {
                let x = grid.cell_center(grid.cell_coords(i));
                x[1] - 0.5 - height * (std::f64::consts::PI * x[0]).sin()
            })
            .collect();
        let surface_height = |phi: &[f64]| {
            // Each interior column's zero crossing, linearly between its cells.
            let heights: Vec<f64> = (4..36)
                .map(|i| {
                    let j = (0..19).find(|&j| phi[grid.cell_index([i, j + 1])] >= 0.0).unwrap();
                    let (a, b) = (phi[grid.cell_index([i, j])], phi[grid.cell_index([i, j + 1])]);
                    (j as f64 + 0.5 + a / (a - b)) * dx
                })
                .collect();
            let (lo, hi) = heights.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &z| (l.min(z), h.max(z)));
            (hi - lo) / 2.0
        };
        let initial = surface_height(&phi);
        let mut linear = phi.clone();
        let mut out = vec![0.0; phi.len()];
        for step in 0..100 {
            let mut vel = FaceField::zeros(&grid);
            vel.comp[0].iter_mut().for_each(|u| *u = if step % 2 == 0 { 0.3 * dx } else { -0.3 * dx });
            advect_level_set(&grid, &vel, &phi, 1.0, true, &mut out);
            phi.copy_from_slice(&out);
            for (i, l) in out.iter_mut().enumerate() {
                let x = grid.cell_center(grid.cell_coords(i));
                *l = interpolate_component(&grid, 2, &linear, &(x - Vector::<2>::new(vel.comp[0][0], 0.0)));
            }
            linear.copy_from_slice(&out);
        }
        let (kept, kept_linear) = (surface_height(&phi) / initial, surface_height(&linear) / initial);
        println!("carried wave height kept: {kept:.4} (linear interpolation: {kept_linear:.4})");
        assert!((kept - 1.0).abs() < 1e-2, "carried wave height {kept}");
        assert!(kept_linear < 0.9, "linear interpolation kept {kept_linear}: the test no longer tells the two apart");
    }

    /// Flat surface `z = level` over a `D`-dimensional grid: its exact
    /// distance and its tent-kernel fraction.
    fn flat<const D: usize>(grid: &Grid<D>, level: f64) -> (Vec<f64>, Vec<f64>) {
        let phi: Vec<f64> = (0..grid.num_cells()).map(|i| grid.cell_center(grid.cell_coords(i))[D - 1] - level).collect();
        let fraction = phi.iter().map(|&p| fraction_from_phi(p / grid.dx)).collect();
        (phi, fraction)
    }

    fn carried_surface_holds_within_the_band<const D: usize>(n: [usize; D]) {
        let grid = Grid::<D>::new(n, 0.1, Vector::<D>::zeros());
        let dx = grid.dx;
        let near = |exact: &[f64], i: usize| exact[i].abs() < 3.0 * dx;
        // The surface 0.07 below a face, mid-cell, and at a face (the steep end of the inversion).
        for level in [0.43, 0.45, 0.5 - 1e-9] {
            let (exact, fraction) = flat(&grid, level);
            // Particle noise of up to 0.15 in fraction, a fixed pattern.
            let noisy: Vec<f64> = fraction.iter().enumerate().map(|(i, &f)| f + 0.15 * ((i * 7919 % 13) as f64 / 6.0 - 1.0)).collect();
            let mut phi = vec![0.0; exact.len()];
            let seeded = correct_carried_level_set(&grid, &noisy, &exact, 0.2, Some(0.0), |_| true, &mut phi);
            // Measured against the seeding's own depth, the noise moves nothing.
            let mut held = vec![0.0; exact.len()];
            correct_carried_level_set(&grid, &noisy, &exact, 0.2, Some(seeded), |_| true, &mut held);
            for i in (0..phi.len()).filter(|&i| near(&exact, i)) {
                assert!((held[i] - exact[i]).abs() < 1e-12, "{level}, cell {:?}: {} against {}", grid.cell_coords(i), held[i], exact[i]);
            }
            // The surface stays flat: every cell near it moves by one amount (the noise's mean).
            let first = (0..phi.len()).find(|&i| near(&exact, i)).unwrap();
            let shift = phi[first] - exact[first];
            assert!(shift.abs() < 0.1 * dx, "{level}: moved {shift}");
            for i in (0..phi.len()).filter(|&i| near(&exact, i)) {
                assert!((phi[i] - exact[i] - shift).abs() < 1e-12, "{level}, cell {:?}: {} against {} + {shift}", grid.cell_coords(i), phi[i], exact[i]);
            }
            // Without the band the particles' noise is the surface.
            let mut bare = vec![0.0; exact.len()];
            level_set(&noisy, dx, &mut bare);
            let worst = (0..phi.len()).filter(|&i| exact[i].abs() < dx).map(|i| (bare[i] - exact[i]).abs()).fold(0.0, f64::max);
            assert!(worst > 0.1 * dx, "{level}: the noise moves the bare level set {worst}");
        }
        // A cell whose particles differ beyond the band moves by the excess (and with the rest).
        let (exact, mut fraction) = flat(&grid, 0.45);
        let cell = grid.cell_index(std::array::from_fn(|a| if a == D - 1 { 4 } else { 2 }));
        let other = grid.cell_index(std::array::from_fn(|a| if a == D - 1 { 4 } else { 0 }));
        fraction[cell] += 0.3;
        let mut phi = vec![0.0; exact.len()];
        correct_carried_level_set(&grid, &fraction, &exact, 0.2, Some(0.0), |_| true, &mut phi);
        let expected = dx * phi_from_fraction(fraction_from_phi(exact[cell] / dx) + 0.1);
        assert!((phi[cell] - expected - (phi[other] - exact[other])).abs() < 1e-12, "{} against {expected}", phi[cell]);
        // Particles that gain 0.1 of a cell's volume in each of the two cells of
        // every column that the surface crosses, within the band: the surface
        // rises as one by that depth, 0.2 cells, less the tolerance.
        let (exact, fraction) = flat(&grid, 0.43);
        let gained: Vec<f64> = fraction.iter().map(|&f| if f > 0.0 && f < 1.0 { f + 0.1 } else { f }).collect();
        let mut phi = vec![0.0; exact.len()];
        correct_carried_level_set(&grid, &gained, &exact, 0.2, Some(0.0), |_| true, &mut phi);
        for i in (0..phi.len()).filter(|&i| near(&exact, i)) {
            let rise = (0.2 - SHIFT_TOLERANCE) * dx;
            assert!((phi[i] - (exact[i] - rise)).abs() < 1e-12, "cell {:?}: {} against {}", grid.cell_coords(i), phi[i], exact[i] - rise);
        }
    }

    #[test]
    fn a_carried_surface_holds_where_the_particles_agree_within_the_band() {
        carried_surface_holds_within_the_band::<2>([6, 9]);
        carried_surface_holds_within_the_band::<3>([4, 3, 9]);
    }

    /// The level set and depth as three passes over the grid gave them: the
    /// held mask, then the level set, then each sum in a pass of its own.
    fn correct_carried_level_set_in_three_passes<const D: usize>(
        grid: &Grid<D>,
        fraction: &[f64],
        carried: &[f64],
        band: f64,
        seeded_depth: Option<f64>,
        held: impl Fn(usize) -> bool + Sync,
        phi: &mut [f64],
    ) -> f64 {
        use crate::grid::deterministic_sum;
        let dx = grid.dx;
        let held: Vec<bool> = (0..phi.len()).into_par_iter().map(&held).collect();
        phi.par_iter_mut().zip(fraction.par_iter()).zip(carried.par_iter()).zip(held.par_iter()).for_each(|(((p, &f), &carried), &held)| {
            if !held {
                *p = dx * phi_from_fraction(f);
                return;
            }
            let f_carried = fraction_from_phi(carried / dx);
            if (f_carried - f).abs() <= band {
                *p = carried;
                return;
            }
            let f = f + (f_carried - f).clamp(-band, band);
            *p = if carried.abs() > dx && (f >= 1.0 || f <= 0.0) { carried } else { dx * phi_from_fraction(f) };
        });
        let crosses = |i: usize, j: usize| held[j] && (phi[i] < 0.0) != (phi[j] < 0.0);
        let straddles = |i: usize| {
            let c = grid.cell_coords(i);
            held[i]
                && (0..D).any(|a| {
                    let s = grid.cell_stride(a);
                    (c[a] > 0 && crosses(i, i - s)) || (c[a] + 1 < grid.n[a] && crosses(i, i + s))
                })
        };
        let excess = deterministic_sum(phi.len(), |i| if straddles(i) { fraction[i] - fraction_from_phi(phi[i] / dx) } else { 0.0 });
        let crossings = deterministic_sum(phi.len(), |i| {
            if !held[i] {
                return 0.0;
            }
            let c = grid.cell_coords(i);
            (0..D).filter(|&a| c[a] + 1 < grid.n[a] && crosses(i, i + grid.cell_stride(a))).count() as f64
        });
        let depth = if crossings > 0.0 { excess / crossings } else { 0.0 };
        let drift = depth - seeded_depth.unwrap_or(depth);
        let shift = dx * (drift.abs() - SHIFT_TOLERANCE).max(0.0).copysign(drift);
        if shift.abs() > 1e-9 * dx {
            phi.par_iter_mut().for_each(|p| {
                if p.abs() < 1.5 * dx {
                    *p -= shift;
                }
            });
        }
        redistance_near_surface(grid, phi, REDISTANCE_LAYERS);
        depth
    }

    /// A wavy surface over several chunks of the sums, noisy fractions (some
    /// beyond the band, some saturated), a carried level set off the exact
    /// one, cells not held in a scatter and a block: the level set and depth
    /// are those of the three passes to the bit, with the surface shifted and not.
    fn the_corrected_level_set_is_the_three_passes_to_the_bit<const D: usize>(n: [usize; D]) {
        let grid = Grid::<D>::new(n, 0.05, Vector::<D>::zeros());
        let dx = grid.dx;
        let cells = grid.num_cells();
        assert!(cells > 2 * 4096, "the sums' chunks: {cells} cells");
        let wave = |x: &Vector<D>| x[D - 1] - 0.5 * grid.upper()[D - 1] - 0.07 * (9.0 * x[0]).sin() - 0.03 * (5.0 * x[D - 2] + 1.0).cos();
        let noise = |i: usize, k: usize| ((i * k) % 101) as f64 / 50.0 - 1.0;
        let exact: Vec<f64> = (0..cells).map(|i| wave(&grid.cell_center(grid.cell_coords(i)))).collect();
        let carried: Vec<f64> = exact.iter().enumerate().map(|(i, &p)| p + 0.2 * dx * noise(i, 7919)).collect();
        let fraction: Vec<f64> = exact.iter().enumerate().map(|(i, &p)| fraction_from_phi(p / dx) + 0.3 * noise(i, 104_729)).collect();
        let raised: Vec<f64> = fraction.iter().map(|&f| if f > 0.0 && f < 1.0 { f + 0.1 } else { f }).collect();
        let held = |i: usize| {
            let c = grid.cell_coords(i);
            i % 11 != 3 && !(c[0] < n[0] / 4 && c[D - 1] > n[D - 1] / 3)
        };
        let mut shifted = [false, false];
        for fraction in [&fraction, &raised] {
            for seeded in [None, Some(0.0), Some(0.05), Some(-0.2)] {
                let (mut new, mut old) = (vec![0.0; cells], vec![0.0; cells]);
                let depth = correct_carried_level_set(&grid, fraction, &carried, 0.2, seeded, held, &mut new);
                let depth_old = correct_carried_level_set_in_three_passes(&grid, fraction, &carried, 0.2, seeded, held, &mut old);
                assert_eq!(depth.to_bits(), depth_old.to_bits(), "depth, seeded {seeded:?}");
                for i in 0..cells {
                    assert_eq!(new[i].to_bits(), old[i].to_bits(), "cell {:?}, seeded {seeded:?}: {} against {}", grid.cell_coords(i), new[i], old[i]);
                }
                shifted[usize::from((depth - seeded.unwrap_or(depth)).abs() > SHIFT_TOLERANCE)] = true;
            }
        }
        assert_eq!(shifted, [true, true], "both with the surface shifted and without");
    }

    #[test]
    fn the_corrected_level_set_is_the_three_passes_to_the_bit_in_2d_and_3d() {
        the_corrected_level_set_is_the_three_passes_to_the_bit::<2>([113, 83]);
        the_corrected_level_set_is_the_three_passes_to_the_bit::<3>([23, 19, 21]);
    }

    fn redistancing_restores_the_distance<const D: usize>(n: [usize; D]) {
        let grid = Grid::<D>::new(n, 0.1, Vector::<D>::zeros());
        let (exact, _) = flat(&grid, 0.43);
        // A plateau at one cell, as the particles' level set is clamped.
        let mut phi: Vec<f64> = exact.iter().map(|&p| p.clamp(-0.1, 0.1)).collect();
        redistance_near_surface(&grid, &mut phi, 3);
        // Rows 3 and 4 straddle the surface; rows 0 to 2 and 5 to 7 are the three layers.
        for i in 0..phi.len() {
            if grid.cell_coords(i)[D - 1] <= 7 {
                assert!((phi[i] - exact[i]).abs() < 1e-12, "cell {:?}: {} against {}", grid.cell_coords(i), phi[i], exact[i]);
            } else {
                assert_eq!(phi[i].abs(), 0.1, "beyond the layers nothing changes");
            }
        }
        // A tilted surface: the straddling cells keep their values, the rest move
        // toward the distance (first order: within 0.2 cells of it).
        let tilt = |x: &Vector<D>| (x[D - 1] - 0.45 - 0.3 * (x[0] - 0.3)) / (1.0f64 + 0.09).sqrt();
        let exact: Vec<f64> = (0..grid.num_cells()).map(|i| tilt(&grid.cell_center(grid.cell_coords(i)))).collect();
        let mut phi: Vec<f64> = exact.iter().map(|&p| p.clamp(-0.1, 0.1)).collect();
        let before = phi.clone();
        redistance_near_surface(&grid, &mut phi, 3);
        for i in 0..phi.len() {
            let c = grid.cell_coords(i);
            let straddles = (0..D).any(|a| {
                let s = grid.cell_stride(a);
                (c[a] > 0 && (before[i - s] < 0.0) != (before[i] < 0.0)) || (c[a] + 1 < grid.n[a] && (before[i + s] < 0.0) != (before[i] < 0.0))
            });
            if straddles {
                assert_eq!(phi[i], before[i]);
            } else if exact[i].abs() < 2.5 * grid.dx {
                assert!((phi[i] - exact[i]).abs() < 0.2 * grid.dx, "cell {c:?}: {} against {}", phi[i], exact[i]);
            }
        }
    }

    #[test]
    fn redistancing_restores_the_distance_beyond_the_surface_cells() {
        redistancing_restores_the_distance::<2>([8, 10]);
        redistancing_restores_the_distance::<3>([8, 3, 10]);
    }

    fn advection_moves_a_flat_surface_exactly<const D: usize>(n: [usize; D]) {
        let grid = Grid::<D>::new(n, 0.1, Vector::<D>::zeros());
        let (phi, _) = flat(&grid, 0.43);
        let mut vel = FaceField::zeros(&grid);
        vel.comp[D - 1].fill(0.3);
        vel.comp[0].fill(-0.2);
        let mut out = vec![0.0; phi.len()];
        advect_level_set(&grid, &vel, &phi, 0.1, false, &mut out);
        for i in 0..phi.len() {
            let c = grid.cell_coords(i);
            // Away from the top and bottom rows, where the backtrace leaves the grid.
            if c[D - 1] > 0 && c[D - 1] + 1 < grid.n[D - 1] {
                assert!((out[i] - (phi[i] - 0.03)).abs() < 1e-12, "cell {c:?}: {}", out[i]);
            }
        }
    }

    #[test]
    fn advection_carries_a_flat_surface_with_the_flow() {
        advection_moves_a_flat_surface_exactly::<2>([6, 9]);
        advection_moves_a_flat_surface_exactly::<3>([4, 3, 9]);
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
        assert_eq!(joined.len(), 3);
        assert!(liquid[idx(3, 2)] && liquid[idx(5, 1)] && liquid[idx(6, 1)]);
        assert_eq!(phi[idx(3, 2)], -0.05);
        assert!(!liquid[idx(0, 1)] && !liquid[idx(1, 3)], "a pocket of 6 cells stays air");
        assert!(!liquid[idx(3, 6)], "the air above stays air");
        // A void that opens into the air above is no void.
        let mut liquid: Vec<bool> = (0..64).map(|c| grid.cell_coords(c)[1] < 5).collect();
        liquid[idx(4, 4)] = false;
        let joined = fill_enclosed_voids(&grid, &open, 4, &mut liquid, &mut phi);
        assert_eq!(joined.len(), 0);
    }
}
