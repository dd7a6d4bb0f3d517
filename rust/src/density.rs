//! Volume correction: a second, position-correcting projection that spreads
//! compressed particles back to rest density.
//!
//! FLIP keeps the grid velocity discretely divergence free, but the particles
//! move through its interpolant, which is not: over thousands of steps they
//! drift into clusters and leave holes, and the particle-marked liquid volume
//! shrinks. Following Kugelstadt, Longva, Thuerey & Bender 2019 ("Implicit
//! density projection for volume conserving liquids", IEEE TVCG 27(4), sec. 4),
//! we measure the particle density on the grid, solve one more Poisson
//! problem with the pressure matrix of the step,
//! `A q = e` with `e_i = F_i - 1` the density excess of cell `i` (`F` the
//! particle volume fraction, 1 at rest density), and move the particles by the
//! displacement `s = -dx grad q`, whose discrete divergence is `e`: each cell
//! grows (or shrinks) by exactly its excess. Only positions change, so no
//! kinetic energy is injected (their eq. 13 rather than a velocity source).
//!
//! At the free surface a fraction below 1 is the surface, not a deficit, so
//! cells next to air correct compression only (`e = max(F - 1, 0)`, their
//! clamp of the density to rest density); inside the liquid both signs count,
//! which fills voids and leaves the mean density of noisy seeding at 1.

use crate::grid::{FaceField, Grid, Vector};
use crate::particles::Particles;
use crate::pressure::{apply_gradient, PressureSystem};
use rayon::prelude::*;

/// Largest density error corrected in one step: a cell at more than twice
/// rest density is spread over several steps, which keeps the displacement
/// below about half a cell.
pub const MAX_EXCESS: f64 = 0.5;

/// Largest particle shift in one step, in cells.
pub const MAX_SHIFT: f64 = 0.5;

/// Right-hand side `e` of the density projection, one entry per row of
/// `sys`: the volume-fraction excess of each liquid cell, clamped to
/// `[-MAX_EXCESS, MAX_EXCESS]`; surface cells (an open face to a non-liquid
/// cell) keep only the positive part. `correct(cell)` false leaves a cell out
/// (cells mostly inside a solid, whose fraction is an extension).
pub fn density_excess<const D: usize>(grid: &Grid<D>, sys: &PressureSystem, liquid: &[bool], open: &FaceField<D>, fraction: &[f64], correct: impl Fn(usize) -> bool + Sync) -> Vec<f64> {
    sys.cell_of_row
        .par_iter()
        .map(|&cell| {
            let cell = cell as usize;
            if !correct(cell) {
                return 0.0;
            }
            let c = grid.cell_coords(cell);
            let mut at_surface = false;
            for a in 0..D {
                let s = grid.cell_stride(a);
                let mut cu = c;
                cu[a] += 1;
                if c[a] > 0 && open.comp[a][grid.face_index(a, c)] > 0.0 && !liquid[cell - s] {
                    at_surface = true;
                }
                if c[a] + 1 < grid.n[a] && open.comp[a][grid.face_index(a, cu)] > 0.0 && !liquid[cell + s] {
                    at_surface = true;
                }
            }
            let e = fraction[cell] - 1.0;
            let e = if at_surface { e.max(0.0) } else { e };
            e.clamp(-MAX_EXCESS, MAX_EXCESS)
        })
        .collect()
}

/// Displacement field, in cells, from the solution `q` of `A q = e`:
/// `s = -grad q` on every face next to liquid (ghost values at the free
/// surface, zero through walls), so that `div s = e` cell by cell.
/// `marks` is scratch for [`apply_gradient`].
pub fn displacement<const D: usize>(grid: &Grid<D>, sys: &PressureSystem, q: &[f64], liquid: &[bool], phi: &[f64], open: &FaceField<D>, shift: &mut FaceField<D>, marks: &mut FaceField<D>) {
    for a in 0..D {
        shift.comp[a].par_iter_mut().for_each(|s| *s = 0.0);
    }
    apply_gradient(grid, sys, q, liquid, phi, open, shift, marks);
}

/// Move each particle by the interpolated displacement (`shift` in cells),
/// at most [`MAX_SHIFT`] cells, keeping it a hair inside the tank as
/// advection does.
pub fn shift_particles<const D: usize>(grid: &Grid<D>, parts: &mut Particles<D>, shift: &FaceField<D>) {
    let dx = grid.dx;
    let margin = 1e-3 * dx;
    let lo = grid.origin.add_scalar(margin);
    let hi = grid.upper().add_scalar(-margin);
    parts.pos.par_iter_mut().for_each(|x| {
        let mut s: Vector<D> = shift.interpolate(grid, x);
        let n = s.norm();
        if n > MAX_SHIFT {
            s *= MAX_SHIFT / n;
        }
        let mut y = *x + dx * s;
        for b in 0..D {
            y[b] = y[b].clamp(lo[b], hi[b]);
        }
        *x = y;
    });
}
