//! Particles as structure of arrays, seeded with reproducible jitter and
//! sorted by cell (a counting sort) so that transfers can gather from them.

use crate::grid::{Grid, Vector};
use crate::math::rng::uniform;
use nalgebra::SMatrix;
use rayon::prelude::*;

/// The affine velocity matrix of an APIC particle.
pub type Affine<const D: usize> = SMatrix<f64, D, D>;

/// Fraction of the sub-cell spacing over which a seeded particle is jittered.
pub(crate) const JITTER: f64 = 0.5;

/// The fluid's particles.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    /// Positions, m.
    pub pos: Vec<Vector<D>>,
    /// Velocities, m/s.
    pub vel: Vec<Vector<D>>,
    /// APIC affine matrices; empty unless the transfer is APIC.
    pub affine: Vec<Affine<D>>,
}

impl<const D: usize> Particles<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Seed `per_axis^D` particles in every cell whose sub-cell sample points
    /// fall inside `inside`, jittered by a hash of (seed, cell, sub-cell).
    pub fn seed(grid: &Grid<D>, per_axis: usize, seed: u64, with_affine: bool, inside: impl Fn(&Vector<D>) -> bool + Sync) -> Self {
        Self::seed_jittered(grid, per_axis, seed, with_affine, JITTER, inside)
    }

    /// As [`Particles::seed`], with the jitter given as a fraction of the
    /// sub-cell spacing (0: the sub-cell centres themselves).
    pub fn seed_jittered(grid: &Grid<D>, per_axis: usize, seed: u64, with_affine: bool, jitter: f64, inside: impl Fn(&Vector<D>) -> bool + Sync) -> Self {
        let s = grid.dx / per_axis as f64;
        let per_cell = per_axis.pow(D as u32);
        let inside = &inside;
        let pos: Vec<Vector<D>> = (0..grid.num_cells())
            .into_par_iter()
            .flat_map_iter(|cell| {
                let c = grid.cell_coords(cell);
                let corner = grid.cell_center(c).add_scalar(-0.5 * grid.dx);
                (0..per_cell).filter_map(move |sub| {
                    let mut k = sub;
                    let mut x = corner;
                    let mut centre = corner;
                    for b in 0..D {
                        let i = (k % per_axis) as f64;
                        k /= per_axis;
                        let u = uniform(seed, (cell * per_cell + sub) as u64, b as u64);
                        centre[b] += (i + 0.5) * s;
                        x[b] += (i + 0.5 + jitter * (u - 0.5)) * s;
                    }
                    // The region is sampled at the sub-cell centre, so the
                    // seeded volume does not depend on the jitter.
                    inside(&centre).then_some(x)
                })
            })
            .collect();
        let n = pos.len();
        Particles { vel: vec![Vector::<D>::zeros(); n], affine: if with_affine { vec![Affine::<D>::zeros(); n] } else { Vec::new() }, pos }
    }

    /// Reorder the particles by cell (stable counting sort) and return the
    /// offsets: the particles of cell `i` are `start[i]..start[i + 1]`.
    /// `scratch` keeps the buffers from one step to the next.
    pub fn sort_by_cell(&mut self, grid: &Grid<D>, start: &mut Vec<u32>, scratch: &mut SortScratch<D>) {
        let ncells = grid.num_cells();
        let SortScratch { cells, order, pos, vel } = scratch;
        cells.clear();
        self.pos.par_iter().map(|x| grid.cell_index(grid.cell_of(x)) as u32).collect_into_vec(cells);
        start.clear();
        start.resize(ncells + 1, 0);
        for &c in cells.iter() {
            start[c as usize + 1] += 1;
        }
        for i in 0..ncells {
            start[i + 1] += start[i];
        }
        // Scatter with start[c] as the running slot, then shift back.
        order.resize(self.len(), 0);
        for (p, &c) in cells.iter().enumerate() {
            let slot = &mut start[c as usize];
            order[*slot as usize] = p as u32;
            *slot += 1;
        }
        for i in (1..=ncells).rev() {
            start[i] = start[i - 1];
        }
        start[0] = 0;
        order.par_iter().map(|&p| self.pos[p as usize]).collect_into_vec(pos);
        order.par_iter().map(|&p| self.vel[p as usize]).collect_into_vec(vel);
        std::mem::swap(&mut self.pos, pos);
        std::mem::swap(&mut self.vel, vel);
        if !self.affine.is_empty() {
            self.affine = order.par_iter().map(|&p| self.affine[p as usize]).collect();
        }
    }
}

impl<const D: usize> crate::checkpoint::State for Particles<D> {
    fn save(&self, e: &mut crate::checkpoint::Encoder) {
        e.matrices(&self.pos);
        e.matrices(&self.vel);
        e.matrices(&self.affine);
    }

    /// The particles in their stored order: sums over them run in that
    /// order, so it is part of the state.
    fn load(&mut self, d: &mut crate::checkpoint::Decoder<'_>) -> Result<(), crate::checkpoint::CheckpointError> {
        let (pos, vel, affine) = (d.matrices()?, d.matrices()?, d.matrices()?);
        crate::checkpoint::same_len("particle velocities", vel.len(), pos.len())?;
        crate::checkpoint::same_len("particle affine matrices", affine.len(), if self.affine.is_empty() { 0 } else { pos.len() })?;
        *self = Particles { pos, vel, affine };
        Ok(())
    }
}

/// Buffers of [`Particles::sort_by_cell`], kept between steps.
#[derive(Clone, Debug, Default)]
pub struct SortScratch<const D: usize> {
    cells: Vec<u32>,
    order: Vec<u32>,
    pos: Vec<Vector<D>>,
    vel: Vec<Vector<D>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeding_fills_the_region_and_is_reproducible() {
        let g = Grid::<2>::new([10, 10], 0.1, Vector::<2>::zeros());
        let inside = |x: &Vector<2>| x[0] < 0.5 && x[1] < 0.3;
        let p = Particles::seed(&g, 2, 3, false, inside);
        assert_eq!(p.len(), 5 * 3 * 4);
        let q = Particles::seed(&g, 2, 3, false, inside);
        assert_eq!(p.pos, q.pos);
        assert!(p.pos.iter().all(|x| x[0] < 0.5 && x[1] < 0.3));
        let r = Particles::seed(&g, 2, 4, false, inside);
        assert_ne!(p.pos, r.pos);
    }

    #[test]
    fn sort_groups_particles_by_cell() {
        let g = Grid::<3>::new([4, 4, 4], 0.25, Vector::<3>::zeros());
        let mut p = Particles::seed(&g, 2, 0, false, |_| true);
        p.pos.reverse();
        let mut start = Vec::new();
        p.sort_by_cell(&g, &mut start, &mut SortScratch::default());
        for cell in 0..g.num_cells() {
            assert_eq!(start[cell + 1] - start[cell], 8);
            for i in start[cell]..start[cell + 1] {
                assert_eq!(g.cell_index(g.cell_of(&p.pos[i as usize])), cell);
            }
        }
    }
}
