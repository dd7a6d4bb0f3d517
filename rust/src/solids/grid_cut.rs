//! The grid as everything solid shapes it: each face's open fraction and
//! the flux of moving walls through its closed part, each cell's solid and
//! occupied fractions and the particles' lattice kernel mass. The fixed
//! solids' part is made once; paddles and bodies are cut in over it each
//! step, and the next cut restores what they touched.

use crate::checkpoint::{CheckpointError, Decoder, Encoder, State};
use crate::grid::{FaceField, Grid, Vector};
use crate::solids::{close_faces, lattice_kernel_mass, lattice_kernel_mass_where, CutCells, FixedFractions};
use rayon::prelude::*;

/// A cell box `[lo, hi]` (inclusive) of cell coordinates.
pub type CellBox<const D: usize> = ([usize; D], [usize; D]);

/// Lattice kernel mass ([`CutGrid::kernel_mass`]) from which a cell's
/// particles mark it themselves; below it, a cell at least half inside a
/// solid joins the liquid from a liquid neighbour
/// ([`CutGrid::extend_liquid_into_solids`]). A cell half inside a flat wall
/// holds 0.5, a sliver whose open part holds no lattice point 0.125 or less.
/// Were every such cell to join, the half-cut cells along a floating body's
/// side would join upwards from the waterline, cell by cell, to the body's
/// top: a water column on the air side of the surface, whose pressure drives
/// particles up the wall (issue 11; a box 0.3 x 0.1 m of density 250
/// floating in 0.5 m of water, dx = 0.02 m, 10 s, with the lattice kernel
/// mass: kinetic/potential energy 5.4e-5 -> 8.8e-8, draft -3.3% -> -0.13% of
/// Archimedes', rotation 4.3e-2 -> 4.8e-4 rad).
const MARKED_KERNEL_MASS: f64 = 0.25;

/// The grid's fractions with the fixed solids, paddles and bodies in.
pub struct CutGrid<const D: usize> {
    fixed_open: FaceField<D>,
    fixed_solid: Vec<f64>,
    /// Open fraction of each face (walls, solids, paddles, held bodies).
    pub open: FaceField<D>,
    /// Flux of moving walls through the closed part of each face.
    pub wall_flux: FaceField<D>,
    solid: Vec<f64>,
    occupied: Vec<f64>,
    /// Tent-kernel mass of each cell at the seeding lattice's points in open
    /// space ([`lattice_kernel_mass`]): what a full, unjittered liquid's
    /// particles give it, by which the particles' volume fraction is
    /// normalised. The open volume's mass ([`crate::solids::open_kernel_mass`])
    /// read a cell whose open sliver holds no lattice point as mostly empty,
    /// and half-cut cells at a body's corners as a quarter cell too shallow;
    /// the seeded surface inherited it (issue 11; a box of density 500
    /// floating at its draft, unjittered particles: kinetic/potential energy
    /// 1.9e-7 -> 3e-29; jittered 2.8e-7 -> 8.8e-8, rotation 8e-4 -> 1.6e-4 rad).
    pub kernel_mass: Vec<f64>,
    /// The kernel mass with the fixed solids alone, once measured: where no
    /// solid is within a cell's kernel, a moving wall's update reads it
    /// instead of summing the kernel again ([`lattice_kernel_mass_where`]).
    fixed_kernel_mass: Option<Vec<f64>>,
    touched_faces: [Vec<usize>; D],
    touched_cells: Vec<usize>,
    moving_boxes: Vec<CellBox<D>>,
    /// Particles per cell along each axis (the seeding lattice).
    per_axis: usize,
}

impl<const D: usize> CutGrid<D> {
    /// The grid with the fixed solids' fractions in; `per_axis` is the
    /// seeding lattice's particles per cell along each axis. The kernel mass
    /// is zero until [`measure_kernel_mass`](Self::measure_kernel_mass).
    pub fn new(grid: &Grid<D>, fixed: FixedFractions<D>, per_axis: usize) -> Self {
        let FixedFractions { open: fixed_open, solid: fixed_solid } = fixed;
        let kernel_mass = vec![0.0; grid.num_cells()];
        CutGrid {
            open: fixed_open.clone(),
            wall_flux: FaceField::zeros(grid),
            solid: fixed_solid.clone(),
            occupied: fixed_solid.clone(),
            fixed_kernel_mass: None,
            kernel_mass,
            fixed_open,
            fixed_solid,
            touched_faces: std::array::from_fn(|_| Vec::new()),
            touched_cells: Vec::new(),
            moving_boxes: Vec::new(),
            per_axis,
        }
    }

    /// The kernel mass of the whole grid with the fixed solids in;
    /// `inside_fixed` tells the lattice points inside a fixed solid.
    pub fn measure_kernel_mass(&mut self, grid: &Grid<D>, inside_fixed: impl Fn(&Vector<D>) -> bool + Sync) {
        lattice_kernel_mass(grid, self.per_axis, &self.fixed_solid, [0; D], std::array::from_fn(|a| grid.n[a] - 1), inside_fixed, &mut self.kernel_mass);
        self.fixed_kernel_mass = Some(self.kernel_mass.clone());
    }

    /// Cell fractions of the fixed solids.
    pub fn fixed_solid(&self) -> &[f64] {
        &self.fixed_solid
    }

    /// Restore the fixed fractions wherever the last cut's moving walls
    /// were; returns the cell boxes they covered (whose kernel mass the next
    /// [`update_kernel_mass`](Self::update_kernel_mass) restores).
    pub fn restore_fixed(&mut self) -> Vec<CellBox<D>> {
        for a in 0..D {
            for &f in &self.touched_faces[a] {
                let o = self.fixed_open.comp[a][f];
                self.open.comp[a][f] = o;
                self.wall_flux.comp[a][f] = 0.0;
            }
            self.touched_faces[a].clear();
        }
        for &c in &self.touched_cells {
            self.solid[c] = self.fixed_solid[c];
            self.occupied[c] = self.fixed_solid[c];
        }
        self.touched_cells.clear();
        std::mem::take(&mut self.moving_boxes)
    }

    /// Close the faces and cells of `cut` as a wall moving at `wall(x, axis)`
    /// (its flux through the closed part of each face).
    pub fn close(&mut self, grid: &Grid<D>, cut: &CutCells<D>, wall: impl Fn(&Vector<D>, usize) -> f64) {
        close_faces(cut, &mut self.open);
        for a in 0..D {
            for &(f, inside) in &cut.faces[a] {
                let u = wall(&grid.face_center(a, grid.face_coords(a, f)), a);
                self.wall_flux.comp[a][f] += inside * u;
                self.touched_faces[a].push(f);
            }
        }
        for &(c, beta) in &cut.cells {
            self.solid[c] = (self.solid[c] + beta).min(1.0);
            self.occupied[c] = (self.occupied[c] + beta).min(1.0);
            self.touched_cells.push(c);
        }
    }

    /// Mark the cells of `cut` occupied without closing anything (a body
    /// solved as fluid).
    pub fn occupy(&mut self, cut: &CutCells<D>) {
        for &(c, beta) in &cut.cells {
            self.occupied[c] = (self.occupied[c] + beta).min(1.0);
            self.touched_cells.push(c);
        }
    }

    /// The kernel mass anew wherever a wall moved, at the last cut
    /// (`previous`) or this one (`boxes`, kept for the next); `occupied`
    /// tells the lattice points inside a wall.
    pub fn update_kernel_mass(&mut self, grid: &Grid<D>, previous: &[CellBox<D>], boxes: Vec<CellBox<D>>, occupied: impl Fn(&Vector<D>) -> bool + Sync) {
        // Each box and the cells one beyond it, whose kernel reaches into it.
        let widen = |&(lo, hi): &CellBox<D>| -> CellBox<D> { (lo.map(|v| v.saturating_sub(1)), std::array::from_fn(|a| (hi[a] + 1).min(grid.n[a] - 1))) };
        let current: Vec<CellBox<D>> = boxes.iter().map(widen).collect();
        let in_current = |c: [usize; D]| current.iter().any(|(lo, hi)| (0..D).all(|a| lo[a] <= c[a] && c[a] <= hi[a]));
        for (lo, hi) in previous.iter().map(widen) {
            // A cell of the last cut's boxes that lies in this cut's is measured with them.
            lattice_kernel_mass_where(
                grid,
                self.per_axis,
                &self.solid,
                lo,
                hi,
                &occupied,
                in_current,
                self.fixed_kernel_mass.as_deref(),
                &mut self.kernel_mass,
            );
        }
        for &(lo, hi) in &current {
            lattice_kernel_mass_where(grid, self.per_axis, &self.solid, lo, hi, &occupied, |_| false, self.fixed_kernel_mass.as_deref(), &mut self.kernel_mass);
        }
        self.moving_boxes = boxes;
    }

    /// True when a body or paddle that moves occupies this cell or a face
    /// neighbour of it: there the surface is where the particles and the
    /// moving wall put it this step, not where it was carried from the last.
    pub fn moving_near(&self, grid: &Grid<D>, cell: usize) -> bool {
        let moved = |i: usize| self.occupied[i] > self.fixed_solid[i];
        if moved(cell) {
            return true;
        }
        let c = grid.cell_coords(cell);
        (0..D).any(|a| {
            let s = grid.cell_stride(a);
            (c[a] > 0 && moved(cell - s)) || (c[a] + 1 < grid.n[a] && moved(cell + s))
        })
    }

    /// Cell fraction not taken by solids or bodies.
    pub fn open_volume(&self, cell: usize) -> f64 {
        (1.0 - self.occupied[cell]).max(0.0)
    }

    /// True when a cell has a face open to flow (so it may be an unknown).
    pub fn has_open_face(&self, grid: &Grid<D>, cell: usize) -> bool {
        let c = grid.cell_coords(cell);
        (0..D).any(|a| {
            let mut cu = c;
            cu[a] += 1;
            self.open.comp[a][grid.face_index(a, c)] > 0.0 || self.open.comp[a][grid.face_index(a, cu)] > 0.0
        })
    }

    /// The particles' volume fraction over the kernel mass (zero where
    /// there is next to none).
    pub fn normalise_fraction(&self, fraction: &mut [f64]) {
        fraction.par_iter_mut().zip(self.kernel_mass.par_iter()).for_each(|(f, &m)| *f = if m > 1e-3 { *f / m } else { 0.0 });
    }

    /// A cell mostly inside a solid holds too little kernel mass for the
    /// particles to mark it, yet it is no air: where it is open to a liquid
    /// cell it joins the liquid, with that neighbour's level set, so the
    /// solid wall is a Neumann boundary and never a free surface.
    /// Repeated until nothing joins: a cell that joins may open the way to
    /// the next one deeper in the solid. A cell with at least
    /// [`MARKED_KERNEL_MASS`] is marked by its own particles.
    ///
    /// Each pass joins what the last one left joinable, all at once. Only the
    /// first asks every cell: a cell that did not join in a pass had no liquid
    /// neighbour through an open face, so in the next it can join only beside a
    /// cell that joined in that pass, and only those neighbours are asked, each
    /// by the same rule on the same state (the liquid grows by the same cells
    /// with the same level set as a sweep of the whole grid per pass).
    pub fn extend_liquid_into_solids(&self, grid: &Grid<D>, liquid: &mut [bool], phi: &mut [f64]) {
        let mut joins: Vec<(usize, f64)> = (0..liquid.len()).into_par_iter().filter_map(|i| self.joins_liquid(grid, liquid, phi, i)).collect();
        let mut asked = Vec::new();
        while !joins.is_empty() {
            asked.clear();
            for &(i, p) in &joins {
                liquid[i] = true;
                phi[i] = p;
                asked.extend(grid.face_neighbours(i).map(|n| n.cell));
            }
            asked.sort_unstable();
            asked.dedup();
            joins = asked.par_iter().filter_map(|&i| self.joins_liquid(grid, liquid, phi, i)).collect();
        }
    }

    /// The level set with which cell `i` joins the liquid this pass, if it
    /// does: the least of its liquid neighbours' across open faces.
    fn joins_liquid(&self, grid: &Grid<D>, liquid: &[bool], phi: &[f64], i: usize) -> Option<(usize, f64)> {
        if liquid[i] || self.solid[i] < 0.5 || self.kernel_mass[i] >= MARKED_KERNEL_MASS {
            return None;
        }
        let c = grid.cell_coords(i);
        let mut best: Option<f64> = None;
        for a in 0..D {
            let mut cu = c;
            cu[a] += 1;
            if c[a] > 0 && self.open.comp[a][grid.face_index(a, c)] > 0.0 && liquid[i - grid.cell_stride(a)] {
                best = Some(best.map_or(phi[i - grid.cell_stride(a)], |b: f64| b.min(phi[i - grid.cell_stride(a)])));
            }
            if c[a] + 1 < grid.n[a] && self.open.comp[a][grid.face_index(a, cu)] > 0.0 && liquid[i + grid.cell_stride(a)] {
                best = Some(best.map_or(phi[i + grid.cell_stride(a)], |b: f64| b.min(phi[i + grid.cell_stride(a)])));
            }
        }
        best.map(|p| (i, p))
    }
}

/// What a step leaves for the next: the cut of the moving walls, which faces
/// and cells it touched and the boxes it covered (which the next cut
/// restores), and the kernel mass. The fixed fractions are the scene's.
impl<const D: usize> State for CutGrid<D> {
    fn save(&self, e: &mut Encoder) {
        self.open.save(e);
        self.wall_flux.save(e);
        e.f64s(&self.solid);
        e.f64s(&self.occupied);
        e.f64s(&self.kernel_mass);
        self.touched_faces.iter().for_each(|f| e.usizes(f));
        e.usizes(&self.touched_cells);
        let boxes: Vec<usize> = self.moving_boxes.iter().flat_map(|(lo, hi)| lo.iter().chain(hi.iter()).copied()).collect();
        e.usizes(&boxes);
    }

    fn load(&mut self, d: &mut Decoder<'_>) -> Result<(), CheckpointError> {
        self.open.load(d)?;
        self.wall_flux.load(d)?;
        d.f64s_into("solid fraction", &mut self.solid)?;
        d.f64s_into("occupied fraction", &mut self.occupied)?;
        d.f64s_into("kernel mass", &mut self.kernel_mass)?;
        for f in &mut self.touched_faces {
            *f = d.usizes()?;
        }
        self.touched_cells = d.usizes()?;
        let boxes = d.usizes()?;
        if boxes.len() % (2 * D) != 0 {
            return Err(CheckpointError::Format(format!("{} box corners", boxes.len())));
        }
        self.moving_boxes = boxes.chunks(2 * D).map(|c| (std::array::from_fn(|a| c[a]), std::array::from_fn(|a| c[D + a]))).collect();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::solids::{cut_cells, FixedSolids, SolidSpec};

    /// A 2 x 1 m tank at dx = 0.1 with a block on the floor at x in [0.8, 1.2] m.
    fn tank_with_block() -> (Grid<2>, FixedSolids<2>, CutGrid<2>) {
        let grid = Grid::<2>::new([20, 10], 0.1, Vector::<2>::zeros());
        let shape = Shape::cuboid(Vector::<2>::new(0.2, 0.2)).translated(Vector::<2>::new(1.0, 0.0));
        let (solids, fixed) = FixedSolids::new(vec![SolidSpec { name: "s".into(), shape, moment_about: Vector::<2>::zeros() }], &grid);
        let mut cut = CutGrid::new(&grid, fixed, 2);
        cut.measure_kernel_mass(&grid, |x| solids.contain(x));
        (grid, solids, cut)
    }

    /// A moving wall cut in closes its faces with its flux and marks its
    /// cells moving; the next restore gives back the fixed fractions exactly.
    #[test]
    fn a_moving_wall_is_cut_in_and_restored() {
        let (grid, solids, mut cut) = tank_with_block();
        let (open0, mass0) = (cut.open.clone(), cut.kernel_mass.clone());
        let ball = Shape::<2>::ball(0.15);
        let at = Vector::<2>::new(0.45, 0.55);
        let c = cut_cells(&grid, &(at - Vector::<2>::repeat(0.15)), &(at + Vector::<2>::repeat(0.15)), 2, |x| ball.signed_distance(&(x - at)));
        let previous = cut.restore_fixed();
        assert!(previous.is_empty());
        cut.close(&grid, &c, |_, a| if a == 0 { 1.0 } else { 0.0 });
        let lo = grid.cell_coords(c.cells[0].0);
        cut.update_kernel_mass(&grid, &previous, vec![(lo, lo)], |x| solids.contain(x) || (x - at).norm() < 0.15);
        let centre = grid.cell_index([4, 5]);
        assert!(cut.open_volume(centre) < 0.5 && cut.moving_near(&grid, centre));
        assert!(cut.wall_flux.comp[0].iter().any(|&f| f > 0.0) && cut.wall_flux.comp[1].iter().all(|&f| f == 0.0));
        let previous = cut.restore_fixed();
        cut.update_kernel_mass(&grid, &previous, Vec::new(), |x| solids.contain(x));
        assert!(cut.open.comp == open0.comp && cut.wall_flux.comp.iter().all(|w| w.iter().all(|&f| f == 0.0)));
        assert!(!cut.moving_near(&grid, centre) && cut.open_volume(centre) == 1.0);
        let cell = grid.cell_coords(c.cells[0].0);
        assert_eq!(cut.kernel_mass[grid.cell_index(cell)], mass0[grid.cell_index(cell)]);
    }

    /// The block's top cells join the liquid from the liquid above them,
    /// with its level set; cells the block closes on every side do not.
    #[test]
    fn liquid_extends_into_the_solid_from_its_open_neighbours() {
        let (grid, _, cut) = tank_with_block();
        let n = grid.num_cells();
        let water = |i: usize| grid.cell_center(grid.cell_coords(i))[1] < 0.3;
        let mut liquid: Vec<bool> = (0..n).map(|i| water(i) && cut.open_volume(i) > 0.5).collect();
        let mut phi: Vec<f64> = (0..n).map(|i| grid.cell_center(grid.cell_coords(i))[1] - 0.3).collect();
        // Below the block's top, open to the water above it through a half-closed face.
        let (top, deep) = (grid.cell_index([9, 1]), grid.cell_index([9, 0]));
        assert!(!liquid[top] && cut.fixed_solid()[top] == 1.0);
        cut.extend_liquid_into_solids(&grid, &mut liquid, &mut phi);
        assert!(liquid[top] && phi[top] == phi[grid.cell_index([9, 2])], "the block's top cells join the liquid with its level set");
        assert!(!liquid[deep], "a cell closed on every side stays out");
    }

    /// The extension as it was: every cell asked in every pass.
    fn extend_by_sweeps<const D: usize>(cut: &CutGrid<D>, grid: &Grid<D>, liquid: &mut [bool], phi: &mut [f64]) -> usize {
        let mut passes = 0;
        loop {
            let joins: Vec<(usize, f64)> = (0..liquid.len()).filter_map(|i| cut.joins_liquid(grid, liquid, phi, i)).collect();
            if joins.is_empty() {
                return passes;
            }
            passes += 1;
            for (i, p) in joins {
                liquid[i] = true;
                phi[i] = p;
            }
        }
    }

    /// Asking only the neighbours of the last pass's cells joins the same
    /// cells with the same level set, bit for bit, as sweeping every cell
    /// each pass: through a solid whose faces are open (so that the liquid
    /// goes deep, many passes), with uneven level sets and some faces shut.
    #[test]
    fn extending_from_the_last_pass_is_every_sweep_to_the_bit() {
        let (grid, _, mut cut) = tank_with_block();
        let n = grid.num_cells();
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // A solid of open faces in x in [0.5, 1.7] m, y in [0, 0.6] m: the liquid floods it cell by cell.
        for i in 0..n {
            let x = grid.cell_center(grid.cell_coords(i));
            if x[0] > 0.5 && x[0] < 1.7 && x[1] < 0.6 {
                cut.solid[i] = 1.0;
                cut.kernel_mass[i] = if next() < 0.1 { 0.5 } else { 0.0 };
            }
        }
        for a in 0..2 {
            for f in cut.open.comp[a].iter_mut() {
                *f = if next() < 0.15 { 0.0 } else { 1.0 };
            }
        }
        let liquid0: Vec<bool> = (0..n).map(|i| cut.solid[i] < 0.5 && grid.cell_center(grid.cell_coords(i))[1] < 0.45).collect();
        let phi0: Vec<f64> = (0..n).map(|_| next() - 0.5).collect();
        let (mut liquid, mut phi) = (liquid0.clone(), phi0.clone());
        let passes = extend_by_sweeps(&cut, &grid, &mut liquid, &mut phi);
        let (mut liquid_new, mut phi_new) = (liquid0.clone(), phi0);
        cut.extend_liquid_into_solids(&grid, &mut liquid_new, &mut phi_new);
        assert!(passes > 5, "{passes} passes: the test should go deep");
        assert!(liquid.iter().zip(&liquid0).filter(|(a, b)| a != b).count() > 20);
        assert_eq!(liquid_new, liquid);
        assert!(phi_new.iter().zip(&phi).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
