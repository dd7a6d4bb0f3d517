//! The time step (`docs/design.md`, steps 1 to 12), assembled from the run's
//! plan ([`RunPlan`], made once from the scene by [`crate::build`]): work the
//! plan does not need (viscosity, probes) is never done.

use crate::bodies::{CouplingError, Structure};
use crate::checkpoint::{CheckpointError, Decoder, Encoder, State};
use crate::fluid::density::{density_excess, displacement, shift_particles};
use crate::fluid::extrapolate::{close_fringe_divergence, extrapolate};
use crate::fluid::levelset::{
    advect_level_set, cell_liquid_fraction, correct_carried_level_set, fill_enclosed_voids, level_set, redistance_near_surface, REDISTANCE_LAYERS,
};
use crate::fluid::particles::{Particles, SortScratch, JITTER};
use crate::fluid::transfer::Transfer;
use crate::fluid::transfer::{advect, grid_to_particles, limit_unresolved_outside_liquid, particles_to_grid, volume_fraction};
use crate::fluid::viscosity::{diffuse, ViscosityError};
use crate::geometry::Shape;
use crate::grid::{deterministic_sum, FaceField, Grid, Vector};
use crate::sim::plan::{RunPlan, SurfaceBacktrace};
use crate::sim::probes::{pressure_at, surface_height};
use crate::solve::pressure::{apply_gradient, assemble, divergence_rhs, PressureError, PressureSystem};
use crate::solve::{PressureSolver, PressureSolverKind};
use rayon::prelude::*;
use std::time::Instant;

mod health;
mod time_step;

/// Why a simulation could not be built or could not go on.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene is invalid: the key path and what is wrong with it.
    #[error("{0}")]
    Scene(String),
    /// The run became unstable; the state is as at the failing step.
    #[error("unstable at t = {time:.6} s (step {step}): {reason}")]
    Unstable {
        /// Simulated time of the failure.
        time: f64,
        /// Step number of the failure.
        step: u64,
        /// What went wrong and what to change.
        reason: String,
    },
    /// A solid, paddle or body could not be built (bad geometry, stroke file).
    #[error(transparent)]
    Structure(#[from] CouplingError),
    /// The thread pool could not be built.
    #[error("could not start {0} threads")]
    Threads(usize),
    /// A checkpoint could not be written, read, or used with this scene.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

/// Wall-clock seconds per named phase, in the order first used.
#[derive(Clone, Debug, Default)]
pub struct Phases(pub Vec<(&'static str, f64)>);

impl Phases {
    fn add(&mut self, name: &'static str, since: Instant) -> Instant {
        let now = Instant::now();
        let secs = (now - since).as_secs_f64();
        match self.0.iter_mut().find(|(n, _)| *n == name) {
            Some((_, s)) => *s += secs,
            None => self.0.push((name, secs)),
        }
        now
    }
}

/// What the build layer gives [`Simulation::from_plan`]: the structure
/// (empty for a plain tank) and each fixed solid's shape as the scene gives it.
pub type BuiltStructure<const D: usize> = (Structure<D>, Vec<(String, Shape<D>)>);

/// A running simulation in `D` dimensions.
pub struct Simulation<const D: usize> {
    plan: RunPlan<D>,
    /// The resolved scene as JSON, stored in checkpoints.
    scene_json: String,
    /// Each fixed solid's shape as the scene gives it (before the structure
    /// extends solids that touch a wall through it), for its outline.
    solids_as_given: Vec<(String, Shape<D>)>,
    grid: Grid<D>,
    gravity: Vector<D>,
    particles: Particles<D>,
    particles_per_cell: usize,
    cell_start: Vec<u32>,
    sort_scratch: SortScratch<D>,
    velocity: FaceField<D>,
    velocity_before_forces: FaceField<D>,
    /// With moving bodies: the field before the first projection, and the raw particle volume fraction.
    velocity_before_projection: FaceField<D>,
    fraction_raw: Vec<f64>,
    /// `velocity` interpolated at the particles, kept from grid-to-particle.
    velocity_at_particles: Vec<Vector<D>>,
    weight: FaceField<D>,
    updated: FaceField<D>,
    /// Volume correction's particle displacement (cells) and its scratch; empty when off.
    shift: FaceField<D>,
    shift_marks: FaceField<D>,
    fraction: Vec<f64>,
    /// The surface's level set carried from the last step, and advected over
    /// this one (`levelset.rs`); empty when `simulation.surface_band` is 0.
    surface: Vec<f64>,
    surface_advected: Vec<f64>,
    /// The mean depth by which the seeded particles' fraction exceeds the
    /// seeded surface's (their jitter's noise), measured at the first step.
    seeded_depth: Option<f64>,
    phi: Vec<f64>,
    liquid: Vec<bool>,
    /// The enclosed voids that `mark_liquid` joined to the liquid: trapped
    /// air the solver treats as water, left out of the water's volume.
    filled_voids: Vec<usize>,
    pressure: Vec<f64>,
    system: PressureSystem,
    rhs: Vec<f64>,
    solver: PressureSolver,
    time: f64,
    steps: u64,
    last_dt: f64,
    /// Largest particle speed at the end of the last step (particles start at rest).
    max_particle_speed: f64,
    /// The speed that sets the step: the largest particle speed, falling by at
    /// most a factor `SPEED_HOLD` a step (`simulation/time_step.rs`).
    held_speed: f64,
    phases: Phases,
    pool: rayon::ThreadPool,
    /// Solids, paddles, absorbers and bodies; empty for a plain tank.
    structure: Structure<D>,
}

/// The plan's fluid regions seeded with `particles_per_cell` particles per
/// cell, jittered by `jitter` of the sub-cell spacing (0: the lattice itself),
/// outside every solid and body.
fn seed_fluid<const D: usize>(plan: &RunPlan<D>, grid: &Grid<D>, structure: &Structure<D>, jitter: f64) -> Particles<D> {
    let s = &plan.step;
    let per_axis = (s.particles_per_cell as f64).powf(1.0 / D as f64).round() as usize;
    let regions = &plan.regions;
    Particles::seed_jittered(grid, per_axis, s.seed, s.transfer == Transfer::Apic, jitter, |x| {
        regions.iter().any(|r| r.contains(x)) && !structure.occupied_at(x)
    })
}

impl<const D: usize> Simulation<D> {
    /// Build the simulation of `plan`: the structure from `build_structure`
    /// (on the simulation's threads, given the grid; with each fixed solid's
    /// shape as given), then seed the particles and compute the initial grid
    /// state. `threads = 0` uses every core; `scene_json` is what checkpoints
    /// store. [`crate::build`] makes both from a scene.
    pub fn from_plan(
        plan: RunPlan<D>,
        threads: usize,
        scene_json: String,
        build_structure: impl FnOnce(&Grid<D>) -> Result<BuiltStructure<D>, SimError> + Send,
    ) -> Result<Self, SimError> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|_| SimError::Threads(threads))?;
        let s = &plan.step;
        let grid = Grid::new(plan.cells, plan.dx, plan.origin);
        let ppc = s.particles_per_cell;
        let (structure, solids_as_given) = pool.install(|| build_structure(&grid))?;
        let has_moving_bodies = structure.has_moving_bodies();
        let particles = pool.install(|| seed_fluid(&plan, &grid, &structure, JITTER));
        // No region at all is a dry scene (bodies, solids and paddles only: no
        // particle, no pressure unknown, every cell air). Regions that are given
        // but seed nothing are most likely a mistake (a region thinner than the
        // particle spacing, or all inside a solid).
        if particles.is_empty() && !plan.regions.is_empty() {
            return Err(SimError::Scene(
                "fluid.region: the regions contain no particle at this dx (leave out every [[fluid.region]] for a scene without water)".into(),
            ));
        }
        let ncells = grid.num_cells();
        let mut sim = Simulation {
            gravity: plan.gravity,
            particles,
            particles_per_cell: ppc,
            cell_start: Vec::new(),
            sort_scratch: SortScratch::default(),
            velocity: FaceField::zeros(&grid),
            velocity_before_forces: FaceField::zeros(&grid),
            velocity_before_projection: if has_moving_bodies { FaceField::zeros(&grid) } else { FaceField { comp: std::array::from_fn(|_| Vec::new()) } },
            fraction_raw: Vec::new(),
            velocity_at_particles: Vec::new(),
            weight: FaceField::zeros(&grid),
            updated: FaceField::zeros(&grid),
            shift: if s.volume_correction { FaceField::zeros(&grid) } else { FaceField { comp: std::array::from_fn(|_| Vec::new()) } },
            shift_marks: if s.volume_correction { FaceField::zeros(&grid) } else { FaceField { comp: std::array::from_fn(|_| Vec::new()) } },
            fraction: vec![0.0; ncells],
            surface: if s.surface_band > 0.0 { vec![0.0; ncells] } else { Vec::new() },
            surface_advected: if s.surface_band > 0.0 { vec![0.0; ncells] } else { Vec::new() },
            seeded_depth: None,
            phi: vec![0.0; ncells],
            liquid: vec![false; ncells],
            filled_voids: Vec::new(),
            pressure: vec![0.0; ncells],
            system: PressureSystem::default(),
            rhs: Vec::new(),
            solver: PressureSolver::new(s.pressure_solver, s.pressure_tolerance),
            time: 0.0,
            steps: 0,
            last_dt: 0.0,
            max_particle_speed: 0.0,
            held_speed: 0.0,
            phases: Phases::default(),
            pool,
            structure,
            plan,
            scene_json,
            solids_as_given,
            grid,
        };
        sim.pool_install(|sim| sim.initial_state())?;
        sim.phases = Phases::default();
        Ok(sim)
    }

    fn pool_install<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        // The pool is moved out for the call so that `f` may borrow `self`.
        let pool = std::mem::replace(&mut self.pool, rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("one thread"));
        let r = pool.install(|| f(self));
        self.pool = pool;
        r
    }

    /// Grid state at t = 0 and the initial (hydrostatic) pressure, from one
    /// projection of gravity over a nominal step that moves nothing.
    fn initial_state(&mut self) -> Result<(), SimError> {
        let dt = self.stable_dt();
        self.structure.begin_step(&self.grid, 0.0, 0.0, &mut self.particles);
        self.structure.predict_without_moving(&self.grid, dt);
        if self.plan.step.surface_band > 0.0 {
            self.seeded_surface();
        }
        self.transfer_to_grid(dt, false);
        self.project(dt)?;
        self.structure.undo_body_motion();
        self.extrapolate_velocity();
        // At rest: keep the particles' (zero) velocities, start from a still grid.
        self.particles_to_still_grid();
        self.velocity_at_particles = vec![Vector::<D>::zeros(); self.particles.len()];
        Ok(())
    }

    /// The level set of the seeding lattice (the sub-cell centres that the
    /// regions contain, without jitter): the surface as the scene draws it.
    fn seeded_surface(&mut self) {
        let mut lattice = seed_fluid(&self.plan, &self.grid, &self.structure, 0.0);
        let mut start = Vec::new();
        lattice.sort_by_cell(&self.grid, &mut start, &mut SortScratch::default());
        let mut fraction = vec![0.0; self.grid.num_cells()];
        volume_fraction(&self.grid, &lattice, &start, self.particles_per_cell, self.structure.is_empty(), &mut fraction);
        self.structure.normalise_fraction(&self.grid, &mut fraction);
        level_set(&fraction, self.grid.dx, &mut self.surface_advected);
        // A surface through cell centres: the lattice's round-off, not the
        // scene, would put each of those cells on one side or the other.
        let dx = self.grid.dx;
        self.surface_advected.iter_mut().filter(|p| p.abs() < 1e-9 * dx).for_each(|p| *p = 0.0);
        // As every carried surface is: its first correction then measures the seeding alone.
        redistance_near_surface(&self.grid, &mut self.surface_advected, REDISTANCE_LAYERS);
    }

    fn particles_to_still_grid(&mut self) {
        particles_to_grid(&self.grid, &self.particles, &self.cell_start, &mut self.velocity, &mut self.weight);
        self.velocity.enforce_walls(&self.grid);
    }

    /// The grid.
    pub fn grid(&self) -> &Grid<D> {
        &self.grid
    }

    /// The plan the run reads.
    pub fn plan(&self) -> &RunPlan<D> {
        &self.plan
    }

    /// Each fixed solid's name and shape as the scene gives it.
    pub fn solids_as_given(&self) -> &[(String, Shape<D>)] {
        &self.solids_as_given
    }

    /// Solids, paddles, absorbers and bodies; empty for a plain tank.
    pub fn structure(&self) -> &Structure<D> {
        &self.structure
    }

    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }

    /// The grid velocity at each particle from the last grid-to-particle
    /// transfer (the velocity that advects it); a FLIP particle's own velocity
    /// less this is the part the grid does not resolve.
    pub fn grid_velocity_at_particles(&self) -> &[Vector<D>] {
        &self.velocity_at_particles
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Size of the last step, s.
    pub fn last_dt(&self) -> f64 {
        self.last_dt
    }

    /// Phase timings so far.
    pub fn phases(&self) -> &Phases {
        &self.phases
    }

    /// The last pressure system and its right-hand side.
    pub fn pressure_system(&self) -> (&PressureSystem, &[f64]) {
        (&self.system, &self.rhs)
    }

    /// Solve the last pressure system again with `kind`, for benchmarks:
    /// `(label, seconds, iterations)`; Cholesky is timed with and without its
    /// symbolic analysis.
    pub fn time_pressure_solve(&mut self, kind: PressureSolverKind) -> Result<Vec<(String, f64, usize)>, SimError> {
        let (sys, rhs) = (&self.system, &self.rhs);
        let tolerance = self.plan.step.pressure_tolerance;
        let mut solver = PressureSolver::new(kind, tolerance);
        let mut timed = |label: &str| -> Result<(String, f64, usize), SimError> {
            let t = Instant::now();
            solver.solve(&self.grid, sys, rhs).map_err(|e| SimError::Unstable { time: self.time, step: self.steps, reason: e.to_string() })?;
            Ok((label.to_string(), t.elapsed().as_secs_f64(), solver.last_iterations))
        };
        let name = format!("{kind:?}").to_lowercase();
        let mut out = vec![timed(&name)?];
        if kind == PressureSolverKind::Cholesky {
            out.push(timed("cholesky (numeric only)")?);
        }
        Ok(out)
    }

    /// Cell-centred pressure, Pa (zero outside the liquid).
    pub fn pressure(&self) -> &[f64] {
        &self.pressure
    }

    /// Cell-centred level set, m (negative in the liquid, within one cell of the surface).
    pub fn level_set(&self) -> &[f64] {
        &self.phi
    }

    /// P2G, level set and body forces (steps 5 and 6).
    fn transfer_to_grid(&mut self, dt: f64, timed: bool) {
        let t0 = Instant::now();
        self.particles.sort_by_cell(&self.grid, &mut self.cell_start, &mut self.sort_scratch);
        let t0 = if timed { self.phases.add("sort", t0) } else { t0 };
        particles_to_grid(&self.grid, &self.particles, &self.cell_start, &mut self.velocity, &mut self.weight);
        self.velocity.enforce_walls(&self.grid);
        self.structure.write_body_velocities(&self.grid, &self.weight, &mut self.velocity);
        if self.plan.step.transfer == Transfer::Flip {
            self.velocity_before_forces.comp.clone_from(&self.velocity.comp);
        }
        let t1 = if timed { self.phases.add("p2g", t0) } else { t0 };
        volume_fraction(&self.grid, &self.particles, &self.cell_start, self.particles_per_cell, self.structure.is_empty(), &mut self.fraction);
        if self.structure.has_moving_bodies() {
            self.fraction_raw.clone_from(&self.fraction);
        }
        self.mark_liquid();
        let t2 = if timed { self.phases.add("levelset", t1) } else { t1 };
        for a in 0..D {
            let g = self.gravity[a] * dt;
            if g != 0.0 {
                self.velocity.comp[a].par_iter_mut().for_each(|u| *u += g);
            }
        }
        self.velocity.enforce_walls(&self.grid);
        if timed {
            self.phases.add("forces", t2);
        }
    }

    /// Level set and liquid cells from the particle volume fraction in
    /// `fraction` (normalised here when there are structures).
    fn mark_liquid(&mut self) {
        self.structure.normalise_fraction(&self.grid, &mut self.fraction);
        let band = self.plan.step.surface_band;
        if band > 0.0 {
            // Not in cells mostly inside a solid (they hold the liquid's extension, not a
            // measured fraction), nor next to a moving body or paddle.
            let (grid, cut) = (&self.grid, &self.structure.cut);
            let held = |i: usize| cut.open_volume(i) > 0.5 && !cut.moving_near(grid, i);
            let depth = correct_carried_level_set(&self.grid, &self.fraction, &self.surface_advected, band, self.seeded_depth, held, &mut self.phi);
            self.seeded_depth.get_or_insert(depth);
        } else {
            level_set(&self.fraction, self.grid.dx, &mut self.phi);
        }
        let (grid, cut) = (&self.grid, &self.structure.cut);
        self.liquid.par_iter_mut().zip(self.phi.par_iter()).enumerate().for_each(|(i, (l, &p))| *l = p < 0.0 && cut.has_open_face(grid, i));
        cut.extend_liquid_into_solids(grid, &mut self.liquid, &mut self.phi);
        let open = &self.structure.cut.open;
        if self.plan.step.surface_band > 0.0 {
            // Carried with the liquid's level set extended into the solids, so that
            // the backtrace next to a wall reads the water's surface, not an air
            // value from inside the wall; the voids filled below are noise of this
            // step's particles, not part of the surface.
            self.surface.clone_from(&self.phi);
        }
        // Voids of up to 4 cells across: particle noise, not trapped air.
        self.filled_voids = fill_enclosed_voids(&self.grid, open, 1 << (2 * D), &mut self.liquid, &mut self.phi);
    }

    /// Step 8 with structures. Bodies that move are solved first as
    /// fluid of their own density, which gives their new rigid motion;
    /// then the fluid is projected again with each body as a wall moving at
    /// that motion, so no water flows into a body and the pressure is that
    /// of the fluid around it.
    fn project_with_structures(&mut self, dt: f64) -> Result<(), SimError> {
        let moving = self.structure.has_moving_bodies();
        if moving {
            self.velocity_before_projection.comp.clone_from(&self.velocity.comp);
        }
        self.project(dt)?;
        self.structure.update_moving_bodies(&self.grid, &self.velocity, &self.pressure, dt);
        if moving {
            self.structure.cut_bodies_as_walls(&self.grid);
            std::mem::swap(&mut self.velocity, &mut self.velocity_before_projection);
            self.fraction.clone_from(&self.fraction_raw);
            self.mark_liquid();
            self.project(dt)?;
        }
        self.structure.measure_forces(&self.grid, &self.pressure);
        Ok(())
    }

    /// Pressure projection (step 8); also fills the pressure field in Pa.
    fn project(&mut self, dt: f64) -> Result<(), SimError> {
        let (open, wall_flux) = (&self.structure.cut.open, self.structure.wall_flux());
        self.system = assemble(&self.grid, &self.liquid, &self.phi, open);
        self.rhs = divergence_rhs(&self.grid, &self.system, open, &self.velocity, wall_flux);
        let coupled = self.structure.coupled_bodies(&self.grid, &self.system);
        let to_pascal = self.plan.step.fluid_density * self.grid.dx / dt;
        // The last pressure (as q = p dt / (rho dx)) starts the iterations: the
        // solve then only has to find this step's change (BENCHMARKS.md).
        let guess: Vec<f64> = self.system.cell_of_row.iter().map(|&c| self.pressure[c as usize] / to_pascal).collect();
        let q = match &coupled {
            None => self.solver.solve_from(&self.grid, &self.system, &self.rhs, Some(&guess)),
            Some(cb) => self.solver.solve_with_low_rank(&self.grid, &self.system, &self.rhs, Some(&guess), &cb.columns, &cb.inv_c),
        }
        .map_err(|e: PressureError| SimError::Unstable {
            time: self.time,
            step: self.steps,
            reason: format!("{e}; try a smaller simulation.cfl, a looser simulation.pressure_tolerance or simulation.pressure_solver = \"cholesky\""),
        })?;
        apply_gradient(&self.grid, &self.system, &q, &self.liquid, &self.phi, open, &mut self.velocity, &mut self.updated);
        if let Some(cb) = &coupled {
            self.structure.take_coupled_motion(cb, &q, dt);
        }
        self.pressure.par_iter_mut().zip(self.system.row_of_cell.par_iter()).for_each(|(p, &row)| {
            *p = if row == crate::solve::pressure::NOT_UNKNOWN { 0.0 } else { q[row as usize] * to_pascal };
        });
        Ok(())
    }

    /// Volume correction (`density.rs`): with this step's pressure matrix,
    /// solve `A q = e` for the density excess and move the particles by
    /// `-dx grad q`, before grid-to-particle so that they read the velocity
    /// where they now are.
    fn correct_volume(&mut self) -> Result<(), SimError> {
        let cut = &self.structure.cut;
        let open = &cut.open;
        // Cells mostly inside a solid hold an extended, not a measured, fraction.
        let e = density_excess(&self.grid, &self.system, &self.liquid, open, &self.fraction, |i| cut.open_volume(i) > 0.5);
        if e.iter().all(|&x| x == 0.0) {
            return Ok(());
        }
        let q = self.solver.solve(&self.grid, &self.system, &e).map_err(|e| SimError::Unstable {
            time: self.time,
            step: self.steps,
            reason: format!("volume correction: {e}"),
        })?;
        displacement(&self.grid, &self.system, &q, &self.liquid, &self.phi, open, &mut self.shift, &mut self.shift_marks);
        shift_particles(&self.grid, &mut self.particles, &self.shift);
        Ok(())
    }

    /// Faces with a sound velocity: projected, or reached by a particle and
    /// next to a liquid cell (closed faces at solids). A face between two
    /// air cells is not: the particles there are the fringe of the surface
    /// (below the level set's zero but in cells under half full), and with
    /// their own velocity plus `g dt` they would fall freely onto the
    /// liquid, which the pressure holds; they would pile into the top cells
    /// and compress the water (14% of its volume in 40 s of sloshing). They
    /// take the liquid's extrapolated velocity instead; beyond the
    /// extrapolation band, faces with particle weight keep their velocity
    /// (spray, falling freely).
    ///
    /// Faces that a solid or body closes entirely are not known either: the
    /// projection never touches them, so they would hold their
    /// particle-to-grid value plus `g dt` each step, and FLIP would give the
    /// particles within a cell of a solid a share of free fall (`g dt` on the
    /// closed faces, read through the interpolation stencil) that the
    /// pressure never balances: 0.6 m/s down the sides of a box fixed in
    /// mid-water. They take the fluid's velocity, extrapolated (free slip), in
    /// the new field and in the field before forces alike (issue 11; 0.5 m of
    /// water, dx = 0.02 m, 10 s: kinetic/potential energy 3e-4 without this,
    /// the plain tank's 9e-8 with it next to a box fixed in mid-water, 3e-30
    /// with unjittered particles; a neutral box drifts 0.001 cells and turns
    /// 7e-5 rad in 10 s, against 3.6 cells and 0.46 rad in 3 s without).
    fn known_faces(&self) -> [Vec<bool>; D] {
        let grid = &self.grid;
        let liquid = &self.liquid;
        // (A plain tank's walls are no solid: next to liquid, their velocity is sound.)
        let solids = (!self.structure.is_empty()).then_some(&self.structure.cut.open);
        std::array::from_fn(|a| {
            self.updated.comp[a]
                .par_iter()
                .zip(self.weight.comp[a].par_iter())
                .enumerate()
                .map(|(f, (&u, &w))| {
                    if u > 0.0 {
                        return true;
                    }
                    if solids.is_some_and(|open| open.comp[a][f] <= 0.0) {
                        return false;
                    }
                    if w == 0.0 {
                        return false;
                    }
                    // The face's cells: c - e_a below, c above (where they exist).
                    let mut c = grid.face_coords(a, f);
                    let above = c[a] < grid.n[a] && liquid[grid.cell_index(c)];
                    c[a] = c[a].wrapping_sub(1);
                    above || (c[a] < grid.n[a] && liquid[grid.cell_index(c)])
                })
                .collect()
        })
    }

    fn extrapolate_velocity(&mut self) {
        let mut known = self.known_faces();
        let layers = self.plan.step.cfl.ceil() as usize + 2;
        if !self.structure.is_empty() && self.plan.step.transfer == Transfer::Flip {
            // FLIP's change on a closed face is then its open neighbours' change.
            let mut known_old = known.clone();
            extrapolate(&self.grid, &mut self.velocity_before_forces, &mut known_old, &self.weight, layers);
        }
        extrapolate(&self.grid, &mut self.velocity, &mut known, &self.weight, layers);
        let open = &self.structure.cut.open;
        close_fringe_divergence(&self.grid, &self.liquid, open, &mut self.velocity);
        self.velocity.enforce_walls(&self.grid);
    }

    /// One step of size `dt`, on this simulation's threads.
    pub fn step(&mut self, dt: f64) -> Result<(), SimError> {
        self.pool_install(|sim| sim.step_here(dt))
    }

    /// One step of `dt` (`docs/design.md`, "One step"), in the method's
    /// order; step 1, the size, is the caller's ([`stable_dt`](Self::stable_dt)).
    fn step_here(&mut self, dt: f64) -> Result<(), SimError> {
        let flip_ratio = self.flip_ratio_for(dt);
        let drift = self.drift_for(dt);
        // 2. The carried surface.
        if self.plan.step.surface_band > 0.0 {
            self.timed("levelset", |sim| sim.advect_carried_surface(drift));
        }
        // 3. Particle advection.
        self.timed("advect", |sim| advect(&sim.grid, &mut sim.particles, &sim.velocity, &sim.velocity_at_particles, drift));
        // 4. Structures.
        if !self.structure.is_empty() {
            self.timed("structures", |sim| sim.move_structures(dt));
        }
        // 5. Particle to grid, and 6. the liquid (and gravity).
        self.transfer_to_grid(dt, true);
        // 7. Viscosity.
        if self.plan.step.viscosity > 0.0 {
            self.timed("viscosity", |sim| sim.apply_viscosity(dt))?;
        }
        // 8. Pressure projection, the bodies coupled.
        self.timed("pressure", |sim| sim.project_with_structures(dt))?;
        // 9. Volume correction.
        if self.plan.step.volume_correction {
            self.timed("volume", |sim| sim.correct_volume())?;
        }
        // 10. Extrapolation.
        self.timed("extrapolate", |sim| sim.extrapolate_velocity());
        // 11. Grid to particle, then the absorbers.
        self.timed("g2p", |sim| sim.transfer_to_particles(flip_ratio));
        if !self.structure.is_empty() {
            self.timed("structures", |sim| sim.structure.damp(&mut sim.particles, dt));
        }
        self.time += dt;
        self.steps += 1;
        self.last_dt = dt;
        // 12. Health.
        self.check_health(dt)
    }

    /// Run `stage` and add its wall time to the phase `name`.
    fn timed<R>(&mut self, name: &'static str, stage: impl FnOnce(&mut Self) -> R) -> R {
        let t = Instant::now();
        let r = stage(self);
        self.phases.add(name, t);
        r
    }

    /// Step 2: the last step's level set advected over `dt` through the grid velocity.
    fn advect_carried_surface(&mut self, dt: f64) {
        let cubic = self.plan.step.surface_backtrace == SurfaceBacktrace::Cubic;
        advect_level_set(&self.grid, &self.velocity, &self.surface, dt, cubic, &mut self.surface_advected);
    }

    /// Step 4: the paddles' active absorption, then paddles and bodies moved
    /// over `dt` and cut into the grid, the particles pushed out of
    /// everything solid.
    fn move_structures(&mut self, dt: f64) {
        self.structure.absorb_at_paddles(&self.grid, &self.phi, self.time, dt);
        self.structure.begin_step(&self.grid, dt, self.time + dt, &mut self.particles);
    }

    /// Step 7: implicit viscosity over `dt`, each face's inertia the liquid in its control volume.
    fn apply_viscosity(&mut self, dt: f64) -> Result<(), SimError> {
        let dx = self.grid.dx;
        let volume: Vec<f64> = self.phi.par_iter().map(|&phi| cell_liquid_fraction(phi, dx)).collect();
        diffuse(&self.grid, &mut self.velocity, &volume, self.plan.step.viscosity, dt).map(|_| ()).map_err(|e: ViscosityError| self.unstable(e.to_string()))
    }

    /// Step 11: grid to particles with the FLIP share `flip_ratio`.
    fn transfer_to_particles(&mut self, flip_ratio: f64) {
        grid_to_particles(
            &self.grid,
            &mut self.particles,
            &self.velocity,
            &self.velocity_before_forces,
            self.plan.step.transfer,
            flip_ratio,
            &mut self.velocity_at_particles,
        );
        if self.plan.step.transfer == Transfer::Flip {
            // A cell's gravity-wave speed: the surface's own motion at the grid's scale.
            let limit = (self.gravity.norm() * self.grid.dx).sqrt();
            limit_unresolved_outside_liquid(&self.grid, &mut self.particles, &self.velocity_at_particles, &self.liquid, limit);
        }
    }

    /// Liquid fraction of a cell as the solver sees it: a liquid cell whose
    /// neighbours are all liquid is full (the particle noise inside does not
    /// count); a cell at the surface holds the level-set fraction.
    fn liquid_fraction_of_cell(&self, i: usize) -> f64 {
        let at_surface = self.grid.face_neighbours(i).any(|n| self.liquid[n.cell] != self.liquid[i]);
        let fraction = match (self.liquid[i], at_surface) {
            (true, false) => 1.0,
            (false, false) => 0.0,
            _ => cell_liquid_fraction(self.phi[i], self.grid.dx),
        };
        fraction * self.structure.cut.open_volume(i)
    }

    /// A cell that is not liquid and has no liquid neighbour across a face: the
    /// particles in it are spray or drops in flight, which the liquid volume
    /// (the level set's) does not hold.
    fn is_airborne(&self, i: usize) -> bool {
        !self.liquid[i] && !self.grid.face_neighbours(i).any(|n| self.liquid[n.cell])
    }

    /// Diagnostics in output order: fluid volume, kinetic energy, surge
    /// front, then each gauge's surface height and each probe's pressure.
    pub fn diagnostics(&mut self) -> Vec<(String, f64)> {
        let t0 = Instant::now();
        let dx = self.grid.dx;
        let cell_volume = dx.powi(D as i32);
        let volume = deterministic_sum(self.phi.len(), |i| self.liquid_fraction_of_cell(i)) * cell_volume;
        let particle_mass = self.plan.step.fluid_density * cell_volume / self.particles_per_cell as f64;
        let vel = &self.particles.vel;
        let kinetic = 0.5 * particle_mass * deterministic_sum(vel.len(), |p| vel[p].norm_squared());
        // A dry scene has no front: NaN.
        let x_max = if self.particles.is_empty() { f64::NAN } else { self.particles.pos.par_iter().map(|x| x[0]).reduce(|| f64::NEG_INFINITY, f64::max) };
        // The water's own volume: the liquid cells' less the voids joined to them,
        // plus the particles in flight, which the level set reads as air.
        let filled: f64 = self.filled_voids.iter().map(|&i| self.liquid_fraction_of_cell(i)).sum();
        let airborne = self.particles.pos.par_iter().filter(|x| self.is_airborne(self.grid.cell_index(self.grid.cell_of(x)))).count();
        let water = volume - filled * cell_volume + airborne as f64 * cell_volume / self.particles_per_cell as f64;
        let mut out = vec![
            ("fluid.volume".to_string(), volume),
            ("fluid.kinetic_energy".to_string(), kinetic),
            ("fluid.x_max".to_string(), x_max),
            ("fluid.water_volume".to_string(), water),
        ];
        self.structure.diagnostics(&self.grid, &self.pressure, &mut out);
        let t1 = self.phases.add("diagnostics", t0);
        if self.plan.gauges.is_empty() && self.plan.probes.is_empty() {
            return out;
        }
        for g in &self.plan.gauges {
            let bed = Some(self.structure.fixed_solid());
            out.push((format!("{}.surface", g.name), surface_height(&self.grid, &self.phi, bed, &g.at)));
        }
        for p in &self.plan.probes {
            out.push((format!("{}.p", p.name), pressure_at(&self.grid, &self.pressure, &p.position)));
        }
        self.phases.add("probes", t1);
        out
    }
}

/// Checkpoints (`checkpoint.rs`): what one step leaves for the next. The
/// other fields are rebuilt within every step before they are read (the
/// sort, the transfers' weights and fractions, the pressure system, the
/// fields before forces and projection) or are the scene's. The random
/// numbers are counter based (`rng.rs`): they carry no stream to store.
impl<const D: usize> Simulation<D> {
    /// The state as the bytes of a checkpoint file, with `meta` (the
    /// caller's, e.g. how many output rows were written) stored beside it.
    pub fn checkpoint(&self, meta: &str) -> Vec<u8> {
        let mut e = Encoder::default();
        e.str(&self.scene_json);
        e.str(meta);
        e.f64(self.time);
        e.u64(self.steps);
        e.f64(self.last_dt);
        e.f64(self.max_particle_speed);
        e.f64(self.held_speed);
        e.bool(self.seeded_depth.is_some());
        e.f64(self.seeded_depth.unwrap_or(0.0));
        self.particles.save(&mut e);
        e.matrices(&self.velocity_at_particles);
        self.velocity.save(&mut e);
        e.f64s(&self.surface);
        e.f64s(&self.phi);
        e.bools(&self.liquid);
        e.f64s(&self.pressure);
        // A plain tank's checkpoint holds no structure.
        e.bool(!self.structure.is_empty());
        if !self.structure.is_empty() {
            self.structure.save(&mut e);
        }
        e.finish(D)
    }

    /// Continue from the state of a checkpoint, read by `d` past its scene
    /// and metadata ([`crate::build`]'s `restore` checks the scene).
    pub fn load_state(&mut self, d: &mut Decoder<'_>) -> Result<(), SimError> {
        let sim = self;
        sim.time = d.f64()?;
        sim.steps = d.u64()?;
        sim.last_dt = d.f64()?;
        sim.max_particle_speed = d.f64()?;
        sim.held_speed = d.f64()?;
        let (has_depth, depth) = (d.bool()?, d.f64()?);
        sim.seeded_depth = has_depth.then_some(depth);
        sim.particles.load(d)?;
        sim.velocity_at_particles = d.matrices()?;
        crate::checkpoint::same_len("velocities at the particles", sim.velocity_at_particles.len(), sim.particles.len())?;
        sim.velocity.load(d)?;
        d.f64s_into("carried surface", &mut sim.surface)?;
        d.f64s_into("level set", &mut sim.phi)?;
        let liquid = d.bools()?;
        crate::checkpoint::same_len("liquid cells", liquid.len(), sim.liquid.len())?;
        sim.liquid = liquid;
        d.f64s_into("pressure", &mut sim.pressure)?;
        let has_structure = d.bool()?;
        match (sim.structure.is_empty(), has_structure) {
            (false, true) => sim.structure.load(d)?,
            (true, false) => {}
            _ => return Err(CheckpointError::SceneMismatch("solids, paddles or bodies differ".into()).into()),
        }
        if !d.at_end() {
            return Err(CheckpointError::Format("bytes left over after the state (written by another layout?)".into()).into());
        }
        Ok(())
    }
}

/// The dimension, resolved scene (JSON) and metadata of a checkpoint file,
/// after checking its header, length and hash.
pub fn checkpoint_info(file: &[u8]) -> Result<(usize, String, String), CheckpointError> {
    let (dimension, mut d) = Decoder::open(file)?;
    Ok((dimension, d.str()?, d.str()?))
}

/// A simulation of either dimension, for callers that learn it from the scene.
pub enum AnySimulation {
    /// 2D.
    Two(Box<Simulation<2>>),
    /// 3D.
    Three(Box<Simulation<3>>),
}

/// Forward a call to whichever dimension is inside.
#[macro_export]
macro_rules! with_sim {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::sim::AnySimulation::Two($s) => $body,
            $crate::sim::AnySimulation::Three($s) => $body,
        }
    };
}

impl AnySimulation {
    /// The state as the bytes of a checkpoint file ([`Simulation::checkpoint`]).
    pub fn checkpoint(&self, meta: &str) -> Vec<u8> {
        match self {
            AnySimulation::Two(s) => s.checkpoint(meta),
            AnySimulation::Three(s) => s.checkpoint(meta),
        }
    }

    /// 2 or 3.
    pub fn dimension(&self) -> usize {
        match self {
            AnySimulation::Two(_) => 2,
            AnySimulation::Three(_) => 3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    // The step's tests build whole runs from scene files, through the build layer.
    use crate::scene::Scene;

    /// A 0.2 x 0.4 m column in a 1 x 0.5 m tank at dx = 0.05; `extra` is spliced into `simulation`.
    fn column(extra: &str) -> Simulation<2> {
        let json = format!(
            r#"{{"simulation": {{"dimension": 2, "dx": 0.05, "t_end": 1.0{extra}}},
                "domain": {{"min": [0, 0], "max": [1.0, 0.5]}},
                "fluid": {{"region": [{{"box": {{"min": [0, 0], "max": [0.2, 0.4]}}}}]}}}}"#
        );
        Simulation::<2>::new(&Scene::from_json(&json).expect("scene"), 1).expect("simulation")
    }

    fn reason(e: SimError) -> String {
        match e {
            SimError::Unstable { reason, .. } => reason,
            other => panic!("expected Unstable, got {other}"),
        }
    }

    /// Issue 3: a neutrally buoyant body at rest in hydrostatic water is a
    /// discrete equilibrium of the coupled solve. The water is set still with
    /// a flat surface (no particle noise), the body is cut in, gravity added
    /// and one coupled projection solved: the body keeps its rest, to
    /// round-off, and so does the water. Off-lattice centres and a turned box
    /// give cuts without symmetry, so the torque and the coupling of
    /// translation and rotation are tested too.
    #[test]
    fn a_neutral_body_in_hydrostatic_water_stays_at_rest() {
        const BOUND: f64 = 1e-10; // of g dt, on the body's and the water's velocities
        let dt = 0.005;
        for body in [
            r#"{"name": "b", "circle": {"radius": 0.08}, "center": [0.5, 0.2], "density": 1000.0}"#,
            r#"{"name": "b", "circle": {"radius": 0.08}, "center": [0.5137, 0.2291], "density": 1000.0}"#,
            r#"{"name": "b", "box": {"size": [0.3, 0.12]}, "center": [0.4473, 0.2118], "angle": 0.3, "density": 1000.0}"#,
        ] {
            let json = format!(
                r#"{{"simulation": {{"dimension": 2, "dx": 0.02, "t_end": 1.0}},
                    "domain": {{"min": [0, 0], "max": [1.0, 0.8]}},
                    "fluid": {{"region": [{{"box": {{"min": [0, 0], "max": [1.0, 0.4]}}}}]}},
                    "body": [{body}]}}"#
            );
            let mut sim = Simulation::<2>::new(&Scene::from_json(&json).unwrap(), 1).unwrap();
            let grid = sim.grid.clone();
            let st = &mut sim.structure;
            st.bodies[0].velocity = Vector::<2>::zeros();
            st.bodies[0].spin = nalgebra::Vector3::zeros();
            st.begin_step(&grid, dt, dt, &mut sim.particles);
            let mut weight = FaceField::zeros(&grid);
            weight.comp.iter_mut().for_each(|w| w.fill(1.0));
            let mut vel = FaceField::zeros(&grid);
            st.write_body_velocities(&grid, &weight, &mut vel);
            vel.comp[1].iter_mut().for_each(|u| *u += sim.gravity[1] * dt);
            vel.enforce_walls(&grid);
            sim.velocity = vel;
            for i in 0..grid.num_cells() {
                sim.phi[i] = grid.cell_center(grid.cell_coords(i))[1] - 0.4;
                sim.liquid[i] = sim.phi[i] < 0.0 && st.cut.has_open_face(&grid, i);
            }
            st.cut.extend_liquid_into_solids(&grid, &mut sim.liquid, &mut sim.phi);
            sim.project(dt).unwrap();
            let st = &sim.structure;
            let b = &st.bodies[0];
            let gdt = sim.gravity.norm() * dt;
            let mut water = 0.0f64;
            for a in 0..2 {
                for f in 0..grid.num_faces(a) {
                    if st.cut.open.comp[a][f] > 0.0 && sim.updated.comp[a][f] > 0.0 {
                        water = water.max(sim.velocity.comp[a][f].abs() / gdt);
                    }
                }
            }
            let (v, w) = (b.velocity.norm() / gdt, b.spin.norm() * b.radius / gdt);
            eprintln!("{body}: body speed {v:.1e} g dt, spin {w:.1e} g dt / radius, water {water:.1e} g dt");
            assert!(v < BOUND && w < BOUND && water < BOUND, "{body}: body {v:e}, spin {w:e}, water {water:e} (of g dt)");
        }
    }

    /// Issue 12: a scene without water (no `[[fluid.region]]`) runs its
    /// bodies alone: no particle, no pressure unknown, every cell air. A box
    /// dropped in an empty tank falls at g (its velocity exactly -g t, its
    /// height within the explicit pose update's g t dt / 2 of the parabola)
    /// and comes to rest on the floor, with either coupling.
    #[test]
    fn a_box_dropped_in_an_empty_tank_falls_at_g_and_lands_on_the_floor() {
        for coupling in ["implicit", "explicit"] {
            let json = format!(
                r#"{{"simulation": {{"dimension": 2, "dx": 0.05, "t_end": 0.6}},
                    "domain": {{"min": [0, 0], "max": [1.0, 1.0]}},
                    "body": [{{"name": "b", "box": {{"size": [0.2, 0.1]}}, "center": [0.5, 0.6], "density": 500.0, "coupling": "{coupling}"}}]}}"#
            );
            let mut sim = Simulation::<2>::new(&Scene::from_json(&json).expect("scene"), 1).expect("a dry scene runs");
            assert_eq!(sim.particles.len(), 0);
            let g = 9.81_f64;
            let (z0, half) = (0.6_f64, 0.05_f64);
            let landing = (2.0 * (z0 - half) / g).sqrt();
            let mut t_prev = 0.0;
            while sim.time < landing - 0.02 {
                sim.advance_to((sim.time + 0.01).min(landing - 0.02)).expect("step");
                let (t, b) = (sim.time, &sim.structure.bodies[0]);
                let dt = t - t_prev;
                t_prev = t;
                assert!((b.velocity[1] + g * t).abs() < 1e-9 * g * t, "{coupling}: vz {} at t = {t}, expected {}", b.velocity[1], -g * t);
                assert!(b.velocity[0].abs() < 1e-12, "{coupling}: vx {}", b.velocity[0]);
                let parabola = z0 - 0.5 * g * t * t;
                assert!((b.position[1] - parabola).abs() <= g * t * dt + 1e-12, "{coupling}: z {} at t = {t}, parabola {parabola}", b.position[1]);
                // The explicit scheme solves the body as fluid of its own density,
                // so only the implicit coupling leaves no pressure unknown at all.
                if coupling == "implicit" {
                    assert_eq!(sim.system.len(), 0);
                }
            }
            sim.advance_to(0.6).expect("landing");
            let d = sim.diagnostics();
            let b = &sim.structure.bodies[0];
            eprintln!("{coupling}: at rest z = {:.4} (floor + half height {half}), vz = {:.2e}", b.position[1], b.velocity[1]);
            assert!((b.position[1] - half).abs() < 0.25 * sim.grid.dx, "{coupling}: z {} after landing", b.position[1]);
            assert!(b.velocity[1].abs() < 1e-9, "{coupling}: vz {} after landing", b.velocity[1]);
            let get = |k: &str| d.iter().find(|(n, _)| n == k).map(|p| p.1).unwrap();
            assert_eq!(get("fluid.kinetic_energy"), 0.0);
            assert!(get("fluid.x_max").is_nan());
            if coupling == "implicit" {
                // (The explicit body counts as liquid in the level set.)
                assert_eq!(get("fluid.volume"), 0.0);
                assert!(sim.pressure.iter().all(|&p| p == 0.0));
            }
        }
    }

    /// A region that is given but seeds no particle is refused, naming
    /// `fluid.region` (here: all of it inside a solid).
    #[test]
    fn a_region_with_no_particle_is_refused() {
        let json = r#"{"simulation": {"dimension": 2, "dx": 0.05, "t_end": 0.1},
            "domain": {"min": [0, 0], "max": [1.0, 1.0]},
            "fluid": {"region": [{"box": {"min": [0, 0], "max": [1.0, 0.2]}}]},
            "solid": [{"name": "bed", "box": {"min": [0, 0], "max": [1.0, 0.3]}}]}"#;
        let e = Simulation::<2>::new(&Scene::from_json(json).expect("scene"), 1).err().expect("refused").to_string();
        assert!(e.starts_with("fluid.region: the regions contain no particle"), "{e}");
    }

    /// `fluid.water_volume` is the water's own volume: a pocket of air in the pool
    /// that the solver joins to the liquid is left out, and a drop the level set
    /// reads as air is counted; `fluid.volume` has the pocket and misses the drop.
    #[test]
    fn the_water_volume_leaves_out_trapped_air_and_counts_drops_in_flight() {
        let json = r#"{"simulation": {"dimension": 2, "dx": 0.05, "t_end": 0.1, "surface_band": 0},
            "domain": {"min": [0, 0], "max": [1.0, 1.0]},
            "fluid": {"region": [{"box": {"min": [0, 0], "max": [1.0, 0.5]}}]}}"#;
        let mut sim = Simulation::<2>::new(&Scene::from_json(json).unwrap(), 1).unwrap();
        let dx2 = sim.grid.dx * sim.grid.dx;
        // A pocket of 2 x 2 cells deep in the pool, and one particle high in the air.
        let pocket = |x: &Vector<2>| (0.5..0.6).contains(&x[0]) && (0.2..0.3).contains(&x[1]);
        let drop = |x: &Vector<2>| (0.2..0.225).contains(&x[0]) && (0.8..0.825).contains(&x[1]);
        sim.particles = Particles::seed_jittered(&sim.grid, 2, 0, false, 0.0, |x| (x[1] < 0.5 && !pocket(x)) || drop(x));
        assert_eq!(sim.particles.pos.iter().filter(|x| drop(x)).count(), 1);
        sim.initial_state().unwrap();
        let d = sim.diagnostics();
        let get = |name: &str| d.iter().find(|(k, _)| k == name).unwrap().1;
        let water = 0.5 - 4.0 * dx2 + dx2 / 4.0;
        assert!(!sim.filled_voids.is_empty(), "the pocket is joined to the liquid");
        assert!((get("fluid.water_volume") - water).abs() < 0.02 * dx2, "{} against {water}", get("fluid.water_volume"));
        assert!(get("fluid.volume") - water > 3.5 * dx2, "{} against {water}", get("fluid.volume"));
    }

    /// 0.5 m of still water in a 1 x 0.8 m tank at dx = 0.02 m with `items`
    /// (JSON, e.g. `"solid": [...]`), the particles reseeded on the lattice
    /// without jitter: every discrete state is then exactly still unless
    /// the solids and bodies stir it. Returns (largest kinetic / potential
    /// energy, largest body drift in cells, largest body rotation in rad)
    /// over `t_end`.
    fn unjittered_rest(items: &str, t_end: f64) -> (f64, f64, f64) {
        let json = format!(
            r#"{{"simulation": {{"dimension": 2, "dx": 0.02, "t_end": {t_end}}},
                "domain": {{"min": [0, 0], "max": [1.0, 0.8]}},
                "fluid": {{"region": [{{"box": {{"min": [0, 0], "max": [1.0, 0.5]}}}}]}},
                {items}}}"#
        );
        let mut sim = Simulation::<2>::new(&Scene::from_json(&json).unwrap(), 1).unwrap();
        let st = &sim.structure;
        sim.particles = Particles::seed_jittered(&sim.grid, 2, 0, false, 0.0, |x| x[1] < 0.5 && !st.occupied_at(x));
        sim.initial_state().unwrap();
        let start: Vec<(Vector<2>, f64)> = sim.structure.bodies.iter().map(|b| (b.position, b.angle())).collect();
        let potential = 1000.0 * 9.81 * 0.5 * 0.5 / 2.0;
        let (mut energy, mut drift, mut turn) = (0.0f64, 0.0f64, 0.0f64);
        let mut t = 0.0;
        while t < t_end - 1e-9 {
            t += 0.05;
            sim.advance_to(t).unwrap();
            let ke = sim.diagnostics().iter().find(|(k, _)| k == "fluid.kinetic_energy").unwrap().1;
            energy = energy.max(ke / potential);
            for (b, (x0, a0)) in sim.structure.bodies.iter().zip(&start) {
                drift = drift.max((b.position - x0).norm() / sim.grid.dx);
                turn = turn.max((b.angle() - a0).abs());
            }
        }
        (energy, drift, turn)
    }

    /// Issue 11: fixed solids and neutral bodies of corners and flat faces
    /// leave unjittered still water exactly still over many steps. Faces a
    /// solid closes held their particle value plus g dt, which FLIP passed
    /// to the particles beside the solid: kinetic over potential energy
    /// 3e-4 within 3 s next to a fixed box, a neutral box drifting 3.4 cells.
    #[test]
    fn solids_and_neutral_bodies_leave_unjittered_still_water_still() {
        for (what, items) in [
            ("box fixed in mid-water", r#""solid": [{"name": "s", "box": {"min": [0.42, 0.17], "max": [0.58, 0.33]}}]"#),
            ("box on the bed", r#""solid": [{"name": "s", "box": {"min": [0.4, 0.0], "max": [0.6, 0.15]}}]"#),
            ("berm", r#""solid": [{"name": "s", "polygon": [[0.2, 0.0], [0.8, 0.0], [0.6, 0.2], [0.4, 0.2]]}]"#),
            ("held box", r#""body": [{"name": "b", "box": {"size": [0.16, 0.16]}, "center": [0.5, 0.25], "density": 1000.0, "dofs": []}]"#),
            ("neutral box", r#""body": [{"name": "b", "box": {"size": [0.2, 0.2]}, "center": [0.5, 0.25], "density": 1000.0}]"#),
            (
                "neutral box turned 30 deg",
                r#""body": [{"name": "b", "box": {"size": [0.2, 0.2]}, "center": [0.5, 0.25], "angle": 0.5235987755982988, "density": 1000.0}]"#,
            ),
        ] {
            let (energy, drift, turn) = unjittered_rest(items, 2.0);
            eprintln!("{what}: kinetic/potential at most {energy:.1e}, drift {drift:.1e} cells, rotation {turn:.1e} rad");
            assert!(energy < 1e-20 && drift < 1e-9 && turn < 1e-9, "{what}: energy {energy:e}, drift {drift:e}, rotation {turn:e}");
        }
    }

    /// Issue 11: a box floating at its Archimedes draft on unjittered water
    /// stays exactly there. Half-cut cells along its sides joined the liquid
    /// from the waterline up (a water column beside the body, above the
    /// surface), and the open-volume kernel mass misread the cells at its
    /// corners: kinetic/potential energy 1.4e-5 within 4 s, then 1.9e-7 with
    /// the first fixed.
    #[test]
    fn a_box_floating_at_its_draft_stays_there() {
        let items = r#""body": [{"name": "b", "box": {"size": [0.3, 0.1]}, "center": [0.5, 0.5], "density": 500.0}]"#;
        let (energy, drift, turn) = unjittered_rest(items, 2.0);
        eprintln!("floating box: kinetic/potential at most {energy:.1e}, drift {drift:.1e} cells, rotation {turn:.1e} rad");
        assert!(energy < 1e-20 && drift < 1e-9 && turn < 1e-9, "energy {energy:e}, drift {drift:e}, rotation {turn:e}");
    }

    /// A tank with a piston paddle, an implicitly and an explicitly coupled
    /// body, an absorber, a gauge and a probe (2D), or a sphere dropped into
    /// water (3D): every part of the state a checkpoint must carry.
    fn restart_scenes() -> [&'static str; 2] {
        [
            r#"{"simulation": {"dimension": 2, "dx": 0.05, "t_end": 1.0},
                "domain": {"min": [0, 0], "max": [1.6, 0.6]},
                "fluid": {"region": [{"box": {"min": [0.1, 0], "max": [1.6, 0.3]}}]},
                "paddle": [{"name": "pad", "kind": "piston", "x": 0.1, "wave": {"height": 0.04, "period": 0.8}, "ramp": 0.2}],
                "absorber": [{"x_min": 1.3, "x_max": 1.6}],
                "body": [{"name": "a", "box": {"size": [0.2, 0.1]}, "center": [0.6, 0.3], "density": 500.0},
                         {"name": "b", "circle": {"radius": 0.06}, "center": [1.05, 0.35], "density": 700.0, "coupling": "explicit"}],
                "gauge": [{"name": "g", "x": 0.8}], "probe": [{"name": "p", "position": [0.8, 0.1]}]}"#,
            r#"{"simulation": {"dimension": 3, "dx": 0.05, "t_end": 1.0},
                "domain": {"min": [0, 0, 0], "max": [0.4, 0.3, 0.4]},
                "fluid": {"region": [{"box": {"min": [0, 0, 0], "max": [0.4, 0.3, 0.2]}}]},
                "body": [{"name": "s", "sphere": {"radius": 0.06}, "center": [0.2, 0.15, 0.3], "density": 800.0}]}"#,
        ]
    }

    fn diagnostic_bits(sim: &mut AnySimulation) -> Vec<(String, u64)> {
        with_sim!(sim, s => s.diagnostics()).into_iter().map(|(k, v)| (k, v.to_bits())).collect()
    }

    /// Issue 12: a simulation restored from a checkpoint (on another number
    /// of threads) holds the same state, and steps on to the same bits as the
    /// one that never stopped: its own checkpoint and its diagnostics.
    #[test]
    fn a_run_restored_from_a_checkpoint_continues_bit_for_bit() {
        for json in restart_scenes() {
            let scene = Scene::from_json(json).expect("scene");
            let d = scene.simulation.dimension;
            let mut unbroken = AnySimulation::new(&scene, 1).expect("simulation");
            with_sim!(&mut unbroken, s => s.advance_to(0.15)).expect("first part");
            let file = unbroken.checkpoint("rows 8");
            let (mut resumed, meta) = AnySimulation::restore(&scene, 2, &file).expect("restore");
            assert_eq!(meta, "rows 8");
            assert!(resumed.checkpoint("rows 8") == file, "{d}D: the restored state differs from the stored one");
            for t in [0.2, 0.3] {
                with_sim!(&mut unbroken, s => s.advance_to(t)).expect("unbroken");
                with_sim!(&mut resumed, s => s.advance_to(t)).expect("resumed");
                let (a, b) = (diagnostic_bits(&mut unbroken), diagnostic_bits(&mut resumed));
                assert_eq!(a, b, "{d}D at t = {t}: diagnostics differ");
                assert!(unbroken.checkpoint("") == resumed.checkpoint(""), "{d}D at t = {t}: states differ");
            }
            let steps = with_sim!(&resumed, s => s.steps());
            eprintln!("{d}D: checkpoint of {} bytes at t = 0.15 s; resumed run identical to the unbroken one through t = 0.3 s ({steps} steps)", file.len());
        }
    }

    #[test]
    fn a_checkpoint_of_another_scene_is_refused_naming_the_key() {
        let scene = Scene::from_json(restart_scenes()[0]).unwrap();
        let file = AnySimulation::new(&scene, 1).unwrap().checkpoint("");
        let mut other = scene.clone();
        other.body[0].density = Some(600.0);
        let e = AnySimulation::restore(&other, 1, &file).err().expect("refused").to_string();
        assert!(e.contains("body.[0].density differs"), "{e}");
        let three = Scene::from_json(restart_scenes()[1]).unwrap();
        let e = AnySimulation::restore(&three, 1, &file).err().expect("refused").to_string();
        assert!(e.contains("2D run, the scene is 3D"), "{e}");
        let e = AnySimulation::restore(&scene, 1, &file[..file.len() - 9]).err().expect("refused").to_string();
        assert!(e.starts_with("damaged checkpoint"), "{e}");
        eprintln!("refused: {e}");
    }

    #[test]
    fn a_step_far_past_the_cfl_limit_stops_the_run() {
        let mut sim = column("");
        // 1 s at dx = 0.05: gravity alone moves the column about 200 cells.
        let r = reason(sim.step(1.0).expect_err("a 1 s step must be refused"));
        assert!(r.contains("simulation.cfl"), "{r}");
    }

    #[test]
    fn a_non_finite_velocity_stops_the_run() {
        let mut sim = column("");
        sim.step(0.005).expect("a sound step");
        sim.particles.vel[3][1] = f64::NAN;
        let r = reason(sim.check_health(0.005).expect_err("NaN must be caught"));
        assert!(r.contains("not finite") && r.contains("simulation.cfl"), "{r}");
    }

    #[test]
    fn a_pressure_solve_that_cannot_converge_stops_the_run() {
        // Neither PCG reaches a relative residual of 1e-300 in double precision: their
        // recurrences underflow (0 / 0), which once let NaN pressures through.
        for solver in ["pcg", "multigrid"] {
            let json = format!(
                r#"{{"simulation": {{"dimension": 2, "dx": 0.05, "t_end": 1.0, "pressure_solver": "{solver}", "pressure_tolerance": 1e-300}},
                    "domain": {{"min": [0, 0], "max": [1.0, 0.5]}},
                    "fluid": {{"region": [{{"box": {{"min": [0, 0], "max": [0.2, 0.4]}}}}]}}}}"#
            );
            // The initial (hydrostatic) solve may fail already, or a later one.
            let r = match Simulation::<2>::new(&Scene::from_json(&json).expect("scene"), 1) {
                Err(e) => reason(e),
                Ok(mut sim) => {
                    let e = (0..50).find_map(|_| sim.step(0.005).err()).expect("a solve must fail within 50 steps");
                    assert!(sim.particles.vel.iter().all(|v| v.iter().all(|c| c.is_finite())), "{solver}: NaN velocities");
                    reason(e)
                }
            };
            assert!(r.contains("did not converge") && r.contains("simulation.pressure_tolerance"), "{solver}: {r}");
        }
    }
}
