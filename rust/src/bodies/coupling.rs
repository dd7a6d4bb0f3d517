//! Everything in the tank besides water: fixed solids, paddles, absorbers and
//! rigid bodies, and what they do to each step (`docs/design.md`, steps 4,
//! 5, 8, 11), built from a [`StructureSpec`] (made from the scene by
//! `crate::build`). Built only when there is one of them, so a plain tank
//! never touches this code.

use crate::bodies::{rigid_basis, rigid_fit, BodyError, Coupling, RigidBody};
use crate::fluid::particles::Particles;
use crate::geometry::{GeometryError, Shape};
use crate::grid::{FaceField, Grid, Vector};
use crate::math::dim::to3;
use crate::solids::{
    add_kernel_volume, cell_box, close_faces, cut_cells, lattice_kernel_mass, pressure_force, pressure_force_on_fixed, take_slivers, wall_closures, CutCells,
    WallClosure,
};
use crate::solve::pressure::{PressureSystem, NOT_UNKNOWN};
use crate::waves::{absorber_rate, Absorber, PaddleDrive, PaddleKind, PaddleMotion, PaddleSpec, WaveKind, WavesError};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Why the structures of a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// A solid's geometry.
    #[error("solid.{name}: {source}")]
    Solid {
        /// Solid name.
        name: String,
        /// Cause.
        source: GeometryError,
    },
    /// A paddle's motion.
    #[error("paddle.{name}: {source}")]
    Paddle {
        /// Paddle name.
        name: String,
        /// Cause.
        source: WavesError,
    },
    /// A body.
    #[error(transparent)]
    Body(#[from] BodyError),
    /// A paddle's motion that the tank cannot hold; `key` is the dotted path.
    #[error("{key}: {problem}")]
    Unfit {
        /// Dotted key path, e.g. `paddle.left.wave`.
        key: String,
        /// What is wrong, with the values.
        problem: String,
    },
}

/// Lattice refinement of the cut of fixed solids and paddles: each face
/// takes the mean of its two cells (the wave and caisson validation was
/// measured with it).
const SOLID_REFINE: usize = 1;

/// Lattice refinement of the cut of bodies: each face's fraction from its own
/// control volume, exact for a planar boundary, so the pressure on a body's
/// faces integrates to the volume the faces close.
const BODY_REFINE: usize = 2;

struct SolidObject<const D: usize> {
    name: String,
    shape: Shape<D>,
    lo: Vector<D>,
    hi: Vector<D>,
    /// This solid's own cut, for the fluid's force on it (the grid is
    /// closed by the cut of the union of all solids), and where it meets
    /// the tank's walls ([`wall_closures`]).
    cut: CutCells<D>,
    closures: Vec<WallClosure>,
    /// Point the fluid's moment on it is taken about.
    moment_about: Vector<D>,
}

struct PaddleObject<const D: usize> {
    name: String,
    motion: PaddleMotion,
    kind: PaddleKind,
    x: f64,
    hinge_z: f64,
    cut: CutCells<D>,
    force: f64,
    /// Still-water level at the paddle, m.
    still_level: f64,
    /// With absorption: the surface height the gauge at the face read in the
    /// still water of t = 0, from which it measures the elevation (so that the
    /// level set's offset at the wall is no elevation).
    rest_reading: Option<f64>,
}

/// The implicitly coupled bodies' part of one pressure solve.
pub struct CoupledBodies {
    /// `K e_j` over the pressure unknowns, one per free coordinate.
    pub columns: Vec<Vec<f64>>,
    /// `(body, its free coordinates, first column)`.
    owners: Vec<(usize, Vec<usize>, usize)>,
    /// `C^-1`, block diagonal.
    pub inv_c: DMatrix<f64>,
    /// `rho_f dx^D`: turns `K^T q` into an impulse.
    impulse_scale: f64,
}

/// Solids, paddles, absorbers and bodies, and the grid fields they shape.
pub struct Structure<const D: usize> {
    solids: Vec<SolidObject<D>>,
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
    touched_faces: [Vec<usize>; D],
    touched_cells: Vec<usize>,
    moving_boxes: Vec<([usize; D], [usize; D])>,
    paddles: Vec<PaddleObject<D>>,
    absorbers: Vec<(Absorber, f64)>,
    /// The rigid bodies.
    pub bodies: Vec<RigidBody<D>>,
    body_cuts: Vec<CutCells<D>>,
    fluid_density: f64,
    gravity: Vector<D>,
    time: f64,
    /// Second projection of a step: moving bodies are walls.
    bodies_as_walls: bool,
    /// Particles per cell along each axis (the seeding lattice).
    per_axis: usize,
}

/// A fixed solid as the physics builds it.
pub struct SolidSpec<const D: usize> {
    /// Name (column prefix, `body.friction.against`).
    pub name: String,
    /// Its shape, extended through the tank walls it touches so that the
    /// nearest surface of a point inside is never the wall itself.
    pub shape: Shape<D>,
    /// Point the fluid's moment on it is taken about.
    pub moment_about: Vector<D>,
}

/// Everything in the tank besides water, ready to build a [`Structure`].
pub struct StructureSpec<const D: usize> {
    /// Fixed solids.
    pub solids: Vec<SolidSpec<D>>,
    /// Paddles, each with the still-water depth at its face, m.
    pub paddles: Vec<(PaddleSpec, f64)>,
    /// Absorbing zones, each with the still-water depth in it, m.
    pub absorbers: Vec<(Absorber, f64)>,
    /// Rigid bodies at their initial state.
    pub bodies: Vec<RigidBody<D>>,
    /// The tank's corners as the scene gives them, m.
    pub tank_min: Vector<D>,
    /// The tank's corners as the scene gives them, m.
    pub tank_max: Vector<D>,
    /// Gravity, m/s^2.
    pub gravity: Vector<D>,
    /// Simulated time, s (a paddle's speed limit follows the run's health check).
    pub t_end: f64,
    /// Fluid density, kg/m^3.
    pub fluid_density: f64,
    /// Particles per cell along each axis (the seeding lattice).
    pub per_axis: usize,
}

/// A paddle whose motion the tank cannot hold is refused before it runs
/// (`docs/SCENE_FORMAT.md`, "Limits"). Ahead of the face, the water it pushes
/// must fit below the tank's top: a face advanced by `e` at the still-water
/// level leaves `L - e` of the length `L` ahead of it, and the water rises by
/// `L / (L - e)`, so `e <= L (1 - depth / height)`. A piston may not
/// withdraw behind the tank's back wall. And no face may move faster than
/// the run's own health check allows a particle (50 times the free-fall
/// speed of the tank, `Simulation::check_health`): the step follows the
/// fastest wall, so such a paddle would take steps without end or stop the
/// run. A regular wave's Biesel stroke grows without bound as the wave
/// lengthens (`H / S -> k h` for a piston), which is where these bite.
fn check_paddle_fits<const D: usize>(spec: &StructureSpec<D>, grid: &Grid<D>, p: &PaddleSpec, motion: &PaddleMotion, depth: f64) -> Result<(), CouplingError> {
    let (x_lo, x_hi) = (spec.tank_min[0], spec.tank_max[0]);
    let (floor, top) = (spec.tank_min[D - 1], spec.tank_max[D - 1]);
    let height = top - floor;
    let a = motion.amplitude();
    let at_surface = match p.kind {
        PaddleKind::Piston => a,
        PaddleKind::Flap => {
            let arm = (floor + depth - motion.hinge_z()).max(0.0);
            if a >= 0.5 * std::f64::consts::PI {
                f64::INFINITY
            } else {
                a.tan() * arm
            }
        }
    };
    let (key, why) = match &p.drive {
        PaddleDrive::Wave(WaveKind::Regular { height, period }) => {
            ("wave", format!(" (H = {height} m, T = {period} s: Biesel's stroke S = {:.4e} m)", motion.stroke().unwrap_or(0.0)))
        }
        PaddleDrive::Wave(WaveKind::Sea(s)) => ("wave", format!(" (a sea of hs = {} m, tp = {} s)", s.hs, s.tp)),
        PaddleDrive::Wave(WaveKind::Solitary { height }) => {
            ("wave", format!(" (a solitary wave of H = {height} m: Goring's stroke {:.4e} m)", motion.stroke().unwrap_or(0.0)))
        }
        PaddleDrive::Wave(WaveKind::Harmonic { components, order }) => ("wave", format!(" (components {components:?} as (H m, T s), order {order})")),
        PaddleDrive::Stroke(_) => ("stroke", String::new()),
    };
    let room = (x_hi - p.x) * (1.0 - depth / height);
    if at_surface > room {
        return Err(CouplingError::Unfit {
            key: format!("paddle.{}.{key}", p.name),
            problem: format!("the face moves {at_surface:.4e} m at the still-water level{why}, more than the {room:.4e} m the tank holds ahead of it (length ahead x (1 - depth / tank height)); use a shorter period, a smaller height or a longer tank"),
        });
    }
    let a = motion.max_withdrawal();
    if p.kind == PaddleKind::Piston && a > p.x - x_lo + 1e-9 * height {
        return Err(CouplingError::Unfit {
            key: format!("paddle.{}.{key}", p.name),
            problem: format!(
                "the piston withdraws {a:.4e} m{why}, behind the tank's back wall {:.4e} m behind it; move paddle.{}.x forward or make the stroke smaller",
                p.x - x_lo,
                p.name
            ),
        });
    }
    let g = spec.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let free_fall = (2.0 * g * height).sqrt() + height / spec.t_end;
    let limit = 50.0 * free_fall.max(1.0);
    let speed = motion.max_speed(grid.upper()[D - 1]);
    if speed > limit {
        return Err(CouplingError::Unfit {
            key: format!("paddle.{}.{key}", p.name),
            problem: format!("the face may move at {speed:.4e} m/s{why} (ramp included), more than the {limit:.4e} m/s the run allows any particle (50 times the tank's free-fall speed); use a longer ramp or period or a smaller height"),
        });
    }
    Ok(())
}

/// Signed-distance gradient by central differences.
fn gradient<const D: usize>(sdf: &impl Fn(&Vector<D>) -> f64, x: &Vector<D>, h: f64) -> Vector<D> {
    let g = Vector::<D>::from_fn(|a, _| {
        let mut p = *x;
        let mut m = *x;
        p[a] += h;
        m[a] -= h;
        (sdf(&p) - sdf(&m)) / (2.0 * h)
    });
    let n = g.norm();
    if n > 0.0 {
        g / n
    } else {
        Vector::<D>::from_fn(|a, _| if a == D - 1 { 1.0 } else { 0.0 })
    }
}

/// Lattice kernel mass ([`Structure::kernel_mass`]) from which a cell's
/// particles mark it themselves; below it, a cell at least half inside a
/// solid joins the liquid from a liquid neighbour
/// ([`Structure::extend_liquid_into_solids`]). A cell half inside a flat wall
/// holds 0.5, a sliver whose open part holds no lattice point 0.125 or less.
/// Were every such cell to join, the half-cut cells along a floating body's
/// side would join upwards from the waterline, cell by cell, to the body's
/// top: a water column on the air side of the surface, whose pressure drives
/// particles up the wall (issue 11; a box 0.3 x 0.1 m of density 250
/// floating in 0.5 m of water, dx = 0.02 m, 10 s, with the lattice kernel
/// mass: kinetic/potential energy 5.4e-5 -> 8.8e-8, draft -3.3% -> -0.13% of
/// Archimedes', rotation 4.3e-2 -> 4.8e-4 rad).
const MARKED_KERNEL_MASS: f64 = 0.25;

/// Push a particle out of an object and cancel its velocity into it.
#[inline]
fn push_out<const D: usize>(
    x: &mut Vector<D>,
    v: &mut Vector<D>,
    sdf: &impl Fn(&Vector<D>) -> f64,
    wall_velocity: impl Fn(&Vector<D>) -> Vector<D>,
    margin: f64,
    h: f64,
) {
    let phi = sdf(x);
    if phi >= 0.0 {
        return;
    }
    let n = gradient(sdf, x, h);
    *x += n * (margin - phi);
    let w = wall_velocity(x);
    let vn = (*v - w).dot(&n);
    if vn < 0.0 {
        *v -= n * vn;
    }
}

/// What a step leaves for the next: the cut of the moving walls (and which
/// faces and cells it touched, which the next cut restores), the kernel mass,
/// the paddles' forces and the bodies. Shapes and the fixed fields are the scene's.
impl<const D: usize> crate::checkpoint::State for Structure<D> {
    fn save(&self, e: &mut crate::checkpoint::Encoder) {
        e.f64(self.time);
        self.open.save(e);
        self.wall_flux.save(e);
        e.f64s(&self.solid);
        e.f64s(&self.occupied);
        e.f64s(&self.kernel_mass);
        self.touched_faces.iter().for_each(|f| e.usizes(f));
        e.usizes(&self.touched_cells);
        let boxes: Vec<usize> = self.moving_boxes.iter().flat_map(|(lo, hi)| lo.iter().chain(hi.iter()).copied()).collect();
        e.usizes(&boxes);
        e.f64s(&self.paddles.iter().map(|p| p.force).collect::<Vec<f64>>());
        // Only a scene with an absorbing paddle stores its state, so other
        // scenes' checkpoints are what they were.
        for p in self.paddles.iter().filter(|p| p.motion.absorbs()) {
            let state = p.motion.absorption_state().unwrap_or([0.0, 0.0, f64::NAN, f64::NAN]);
            e.f64s(&[&state[..], &[p.rest_reading.unwrap_or(f64::NAN)]].concat());
        }
        e.usize(self.bodies.len());
        self.bodies.iter().for_each(|b| b.save(e));
    }

    fn load(&mut self, d: &mut crate::checkpoint::Decoder<'_>) -> Result<(), crate::checkpoint::CheckpointError> {
        use crate::checkpoint::same_len;
        self.time = d.f64()?;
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
            return Err(crate::checkpoint::CheckpointError::Format(format!("{} box corners", boxes.len())));
        }
        self.moving_boxes = boxes.chunks(2 * D).map(|c| (std::array::from_fn(|a| c[a]), std::array::from_fn(|a| c[D + a]))).collect();
        let forces = d.f64s()?;
        same_len("paddles", forces.len(), self.paddles.len())?;
        self.paddles.iter_mut().zip(forces).for_each(|(p, f)| p.force = f);
        for p in self.paddles.iter_mut().filter(|p| p.motion.absorbs()) {
            let mut state = d.f64s()?;
            if state.len() == 3 {
                // written before the state kept its last reading: none yet
                state.splice(2..2, [f64::NAN, f64::NAN]);
            }
            same_len("paddle absorption state", state.len(), 5)?;
            p.motion.set_absorption_state([state[0], state[1], state[2], state[3]]);
            p.rest_reading = state[4].is_finite().then_some(state[4]);
        }
        same_len("bodies", d.usize()?, self.bodies.len())?;
        for b in &mut self.bodies {
            b.load(d)?;
        }
        Ok(())
    }
}

impl<const D: usize> Structure<D> {
    /// Build from `spec`; `None` when it has no solid, paddle, absorber or body.
    pub fn new(mut spec: StructureSpec<D>, grid: &Grid<D>) -> Result<Option<Self>, CouplingError> {
        if spec.solids.is_empty() && spec.paddles.is_empty() && spec.absorbers.is_empty() && spec.bodies.is_empty() {
            return Ok(None);
        }
        let ncells = grid.num_cells();
        let mut fixed_open = FaceField::open_tank(grid);
        let mut fixed_solid = vec![0.0; ncells];
        let one_solid = spec.solids.len() == 1;
        let mut solids = Vec::new();
        for SolidSpec { name, shape, moment_about } in std::mem::take(&mut spec.solids) {
            let (lo, hi) = shape.aabb();
            let cut = if one_solid { CutCells::empty() } else { cut_cells(grid, &lo, &hi, SOLID_REFINE, |x| shape.signed_distance(x)) };
            solids.push(SolidObject { name, shape, lo, hi, cut, closures: Vec::new(), moment_about });
        }
        if let Some(first) = solids.first() {
            // One cut of the union, so solids that overlap close each face once.
            let (lo, hi) = solids.iter().fold((first.lo, first.hi), |(lo, hi), s| (lo.inf(&s.lo), hi.sup(&s.hi)));
            let cut = cut_cells(grid, &lo, &hi, SOLID_REFINE, |x| solids.iter().map(|s| s.shape.signed_distance(x)).fold(f64::INFINITY, f64::min));
            close_faces(&cut, &mut fixed_open);
            for &(c, beta) in &cut.cells {
                fixed_solid[c] = beta;
            }
            if solids.len() == 1 {
                solids[0].cut = cut;
            }
            for s in &mut solids {
                s.closures = wall_closures(grid, &s.cut);
            }
        }
        let gravity = spec.gravity;
        let floor = spec.tank_min[D - 1];
        let mut paddles = Vec::new();
        for (p, depth) in &spec.paddles {
            let depth = *depth;
            let motion = PaddleMotion::new(p, depth, floor, gravity.norm()).map_err(|source| CouplingError::Paddle { name: p.name.clone(), source })?;
            check_paddle_fits(&spec, grid, p, &motion, depth)?;
            paddles.push(PaddleObject {
                name: p.name.clone(),
                motion,
                kind: p.kind,
                x: p.x,
                hinge_z: p.hinge_z.unwrap_or(floor),
                cut: CutCells::empty(),
                force: 0.0,
                still_level: floor + depth,
                rest_reading: None,
            });
        }
        let per_axis = spec.per_axis;
        let StructureSpec { absorbers, bodies, fluid_density, .. } = spec;
        let mut kernel_mass = vec![0.0; ncells];
        lattice_kernel_mass(
            grid,
            per_axis,
            &fixed_solid,
            [0; D],
            std::array::from_fn(|a| grid.n[a] - 1),
            |x| solids.iter().any(|s| s.shape.signed_distance(x) < 0.0),
            &mut kernel_mass,
        );
        let nb = bodies.len();
        Ok(Some(Structure {
            solids,
            open: fixed_open.clone(),
            wall_flux: FaceField::zeros(grid),
            solid: fixed_solid.clone(),
            occupied: fixed_solid.clone(),
            kernel_mass,
            fixed_open,
            fixed_solid,
            touched_faces: std::array::from_fn(|_| Vec::new()),
            touched_cells: Vec::new(),
            moving_boxes: Vec::new(),
            paddles,
            absorbers,
            bodies,
            body_cuts: vec![CutCells::empty(); nb],
            fluid_density,
            gravity,
            time: 0.0,
            bodies_as_walls: false,
            per_axis,
        }))
    }

    /// True when a moving body uses the paper's explicit scheme (it takes
    /// two projections a step).
    pub fn has_moving_bodies(&self) -> bool {
        self.bodies.iter().any(|b| !b.is_fixed() && b.coupling == Coupling::Explicit)
    }

    /// A body is cut in as a wall: held, implicitly coupled, or in the
    /// explicit scheme's second projection.
    fn is_wall(&self, b: &RigidBody<D>) -> bool {
        b.is_held() || b.coupling == Coupling::Implicit || self.bodies_as_walls
    }

    /// The implicitly coupled bodies' unknowns for the pressure solve of
    /// `sys`; `None` when there are none this step.
    ///
    /// With the body a wall moving at its predicted velocity `V*`, its new
    /// generalised velocity is `V = V* + C K^T q`, where `(K e_j)_c` is the
    /// flux out of cell `c` per unit of coordinate `j` (through the closed
    /// part of its faces) and `C = rho_f dx^D M^-1`; incompressibility then
    /// reads `(A + K C K^T) q = b`, still SPD (Batty, Bertails & Bridson 2007).
    /// `M` is the body's mass on its cut faces ([`RigidBody::grid_inertia`]),
    /// so that a neutral body in still water stays at rest.
    pub fn coupled_bodies(&self, grid: &Grid<D>, sys: &PressureSystem) -> Option<CoupledBodies> {
        let cell_volume = grid.dx.powi(D as i32);
        let mut columns = Vec::new();
        let mut owners = Vec::new();
        let mut blocks = Vec::new();
        for (i, (b, cut)) in self.bodies.iter().zip(&self.body_cuts).enumerate() {
            if b.is_held() || b.coupling != Coupling::Implicit {
                continue;
            }
            let coords = b.free_coordinates();
            if coords.is_empty() {
                continue;
            }
            let first = columns.len();
            for &j in &coords {
                let mut col = vec![0.0; sys.len()];
                for a in 0..D {
                    for &(f, inside) in &cut.faces[a] {
                        let c = grid.face_coords(a, f);
                        let r = to3(&(grid.face_center(a, c) - b.position));
                        let flux = inside * rigid_basis::<D>(a, &r, j);
                        let hi = grid.cell_index(c);
                        let lo = hi - grid.cell_stride(a);
                        // Outward through the upper face of `lo`, inward through the lower face of `hi`.
                        if sys.row_of_cell[lo] != NOT_UNKNOWN {
                            col[sys.row_of_cell[lo] as usize] += flux;
                        }
                        if sys.row_of_cell[hi] != NOT_UNKNOWN {
                            col[sys.row_of_cell[hi] as usize] -= flux;
                        }
                    }
                }
                columns.push(col);
            }
            owners.push((i, coords.clone(), first));
            let on_grid = b.grid_inertia(grid, cut, &coords) * (b.density / self.fluid_density);
            // A body too small to fix each coordinate on its faces keeps its exact inertia.
            let m = if on_grid.clone().cholesky().is_some() { on_grid } else { b.generalised_mass(&coords) / (self.fluid_density * cell_volume) };
            blocks.push(m);
        }
        if columns.is_empty() {
            return None;
        }
        let k = columns.len();
        let mut inv_c = DMatrix::zeros(k, k);
        for ((_, _, first), m) in owners.iter().zip(&blocks) {
            inv_c.view_mut((*first, *first), (m.nrows(), m.ncols())).copy_from(m);
        }
        Some(CoupledBodies { columns, owners, inv_c, impulse_scale: self.fluid_density * cell_volume })
    }

    /// New velocities of the implicitly coupled bodies from the solved
    /// pressure `q` (the solver's units, `p dt / (rho_f dx)`), and the fluid
    /// force that changed them (the pressure impulse on the body's faces over
    /// `dt`).
    pub fn take_coupled_motion(&mut self, coupled: &CoupledBodies, q: &[f64], dt: f64) {
        let kq = DVector::from_iterator(coupled.columns.len(), coupled.columns.iter().map(|c| crate::grid::deterministic_sum(q.len(), |r| c[r] * q[r])));
        for (i, coords, first) in &coupled.owners {
            let n = coords.len();
            let block = coupled.inv_c.view((*first, *first), (n, n)).clone_owned();
            let dv = block.cholesky().map(|ch| ch.solve(&kq.rows(*first, n).clone_owned())).unwrap_or_else(|| DVector::zeros(n));
            let b = &mut self.bodies[*i];
            b.fluid_force = Vector::<D>::zeros();
            b.fluid_torque = nalgebra::Vector3::zeros();
            for (k, &j) in coords.iter().enumerate() {
                b.add_to_coordinate(j, dv[k]);
                let force = kq[*first + k] * coupled.impulse_scale / dt;
                if j < D {
                    b.fluid_force[j] = force;
                } else {
                    b.fluid_torque[j - D] = force;
                }
            }
        }
    }

    /// Cut the grid again with every body as a wall moving at its new
    /// rigid motion, for the second projection.
    pub fn cut_bodies_as_walls(&mut self, grid: &Grid<D>) {
        self.bodies_as_walls = true;
        self.cut(grid);
        self.bodies_as_walls = false;
    }

    /// For the initial projection: the coupled bodies' predicted velocity
    /// over its nominal step `dt` (gravity, external force), their pose left
    /// as it is, so that the initial pressure and fluid force are those of
    /// the bodies in their own weight (with a prediction of zero, a body
    /// would feel its buoyancy without its weight).
    pub fn predict_without_moving(&mut self, grid: &Grid<D>, dt: f64) {
        let g = self.gravity;
        for b in self.bodies.iter_mut().filter(|b| !b.is_held() && b.coupling == Coupling::Implicit) {
            b.free_flight(&g, dt);
        }
        self.cut(grid);
    }

    /// Bodies back to their velocities at the start of the step (the
    /// initial projection moves nothing).
    pub fn undo_body_motion(&mut self) {
        for b in &mut self.bodies {
            b.velocity = b.start_velocity;
            b.spin = b.start_spin;
        }
    }

    /// True where a point starts inside a solid, behind a paddle or in a
    /// body: no water is seeded there.
    pub fn occupied_at(&self, x: &Vector<D>) -> bool {
        self.solids.iter().any(|s| s.shape.signed_distance(x) < 0.0)
            || self.paddles.iter().any(|p| p.motion.signed_distance(x.as_slice(), 0.0) < 0.0)
            || self.bodies.iter().any(|b| b.signed_distance(x) < 0.0)
    }

    /// Fastest wall or body surface, m/s (for the step size).
    pub fn max_speed(&self, grid: &Grid<D>) -> f64 {
        let top = grid.upper()[D - 1];
        let paddles = self.paddles.iter().map(|p| p.motion.max_speed(top)).fold(0.0, f64::max);
        self.bodies.iter().map(|b| b.max_speed()).fold(paddles, f64::max)
    }

    /// Cell fractions of the fixed solids.
    pub fn fixed_solid(&self) -> &[f64] {
        &self.fixed_solid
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

    /// Active absorption (`paddle.P.absorption`): each absorbing paddle reads
    /// the surface one cell ahead of its face in the level set `phi` of time
    /// `t` (3D: on the flume's centre line) and sets its correction for the
    /// step to `t + dt` (`waves.rs`, `PaddleMotion::absorb`). Call before
    /// [`begin_step`](Self::begin_step); nothing to do without such a paddle.
    pub fn absorb_at_paddles(&mut self, grid: &Grid<D>, phi: &[f64], t: f64, dt: f64) {
        let bed = &self.fixed_solid;
        for p in self.paddles.iter_mut().filter(|p| p.motion.absorbs()) {
            let mut at: Vec<f64> = (1..D - 1).map(|a| grid.origin[a] + 0.5 * grid.n[a] as f64 * grid.dx).collect();
            at.insert(0, p.motion.face_x_at(p.still_level, t, grid.dx));
            let reading = crate::sim::probes::surface_height(grid, phi, Some(bed), &at);
            let rest = *p.rest_reading.get_or_insert(reading);
            p.motion.absorb(reading - rest, t, dt, grid.dx);
        }
    }

    /// Step 4: move the bodies over `dt` and the paddles to `t_new`,
    /// cut the grid anew, and push the particles out of everything solid.
    pub fn begin_step(&mut self, grid: &Grid<D>, dt: f64, t_new: f64, particles: &mut Particles<D>) {
        self.time = t_new;
        let g = self.gravity;
        self.predict_friction(grid);
        for b in self.bodies.iter_mut().filter(|b| !b.is_held()) {
            b.advance_pose(dt);
            b.start_velocity = b.velocity;
            b.start_spin = b.spin;
            if b.coupling == Coupling::Implicit {
                // The wall moves at the predicted velocity; the solve adds the
                // fluid's impulse, so friction in the prediction is shared with
                // the water the body drags along (its added mass).
                b.free_flight(&g, dt);
                b.velocity += Self::free_part(b, b.friction_applied * (dt / b.mass));
            }
        }
        self.separate_bodies_from_walls(grid);
        self.cut(grid);
        self.push_particles_out(grid, particles);
    }

    /// Restore the fixed fields where moving things were, then cut the
    /// paddles and bodies in at their new places.
    fn cut(&mut self, grid: &Grid<D>) {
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
        let previous = std::mem::take(&mut self.moving_boxes);
        let mut boxes = Vec::new();
        let (lo_tank, hi_tank) = (grid.origin, grid.upper());
        let t = self.time;
        for p in &mut self.paddles {
            // Everything behind the face is solid: cut from the tank's start.
            let reach = match p.kind {
                PaddleKind::Piston => p.motion.displacement(t).abs(),
                PaddleKind::Flap => p.motion.displacement(t).abs().tan() * (hi_tank[D - 1] - p.hinge_z).max(0.0),
            };
            let mut hi = hi_tank;
            hi[0] = (p.x + 2.0 * reach + 2.0 * grid.dx).min(hi_tank[0]);
            let motion = &p.motion;
            p.cut = cut_cells(grid, &lo_tank, &hi, SOLID_REFINE, |x| motion.signed_distance(x.as_slice(), t));
            let wall = |x: &Vector<D>, a: usize| {
                let (ux, uz) = motion.wall_velocity(x.as_slice(), t);
                if a == 0 {
                    ux
                } else if a == D - 1 {
                    uz
                } else {
                    0.0
                }
            };
            Self::close(
                grid,
                &p.cut,
                &mut self.open,
                &mut self.wall_flux,
                &mut self.touched_faces,
                &mut self.solid,
                &mut self.occupied,
                &mut self.touched_cells,
                wall,
            );
            boxes.push(cell_box(grid, &lo_tank, &hi));
        }
        for (b, cut) in self.bodies.iter().zip(self.body_cuts.iter_mut()) {
            let (lo, hi) = b.bounds();
            *cut = cut_cells(grid, &lo, &hi, BODY_REFINE, |x| b.signed_distance(x));
            if !b.is_held() && b.coupling == Coupling::Implicit {
                take_slivers(cut, &self.open);
            }
            if b.is_held() || b.coupling == Coupling::Implicit || self.bodies_as_walls {
                Self::close(
                    grid,
                    cut,
                    &mut self.open,
                    &mut self.wall_flux,
                    &mut self.touched_faces,
                    &mut self.solid,
                    &mut self.occupied,
                    &mut self.touched_cells,
                    |x, a| b.velocity_at(x)[a],
                );
                boxes.push(cell_box(grid, &lo, &hi));
            } else {
                for &(c, beta) in &cut.cells {
                    self.occupied[c] = (self.occupied[c] + beta).min(1.0);
                    self.touched_cells.push(c);
                }
            }
        }
        // The kernel mass changes wherever a wall moved, this step or last.
        for &(lo, hi) in previous.iter().chain(boxes.iter()) {
            let lo = lo.map(|v| v.saturating_sub(1));
            let hi: [usize; D] = std::array::from_fn(|a| (hi[a] + 1).min(grid.n[a] - 1));
            let (solids, paddles, bodies, as_walls) = (&self.solids, &self.paddles, &self.bodies, self.bodies_as_walls);
            let occupied = |x: &Vector<D>| {
                solids.iter().any(|s| s.shape.signed_distance(x) < 0.0)
                    || paddles.iter().any(|p| p.motion.signed_distance(x.as_slice(), t) < 0.0)
                    || bodies.iter().any(|b| (b.is_held() || b.coupling == Coupling::Implicit || as_walls) && b.signed_distance(x) < 0.0)
            };
            lattice_kernel_mass(grid, self.per_axis, &self.solid, lo, hi, occupied, &mut self.kernel_mass);
        }
        self.moving_boxes = boxes;
    }

    #[allow(clippy::too_many_arguments)]
    fn close(
        grid: &Grid<D>,
        cut: &CutCells<D>,
        open: &mut FaceField<D>,
        wall_flux: &mut FaceField<D>,
        touched_faces: &mut [Vec<usize>; D],
        solid: &mut [f64],
        occupied: &mut [f64],
        touched_cells: &mut Vec<usize>,
        wall: impl Fn(&Vector<D>, usize) -> f64,
    ) {
        close_faces(cut, open);
        for a in 0..D {
            for &(f, inside) in &cut.faces[a] {
                let u = wall(&grid.face_center(a, grid.face_coords(a, f)), a);
                wall_flux.comp[a][f] += inside * u;
                touched_faces[a].push(f);
            }
        }
        for &(c, beta) in &cut.cells {
            solid[c] = (solid[c] + beta).min(1.0);
            occupied[c] = (occupied[c] + beta).min(1.0);
            touched_cells.push(c);
        }
    }

    /// Particles never stay inside a solid, behind a paddle or in a body.
    fn push_particles_out(&self, grid: &Grid<D>, particles: &mut Particles<D>) {
        let margin = 0.05 * grid.dx;
        let h = 1e-3 * grid.dx;
        let t = self.time;
        let reach = grid.dx;
        let Particles { pos, vel, .. } = particles;
        pos.par_iter_mut().zip(vel.par_iter_mut()).for_each(|(x, v)| {
            for s in &self.solids {
                if (0..D).all(|a| x[a] >= s.lo[a] - reach && x[a] <= s.hi[a] + reach) {
                    push_out(x, v, &|p: &Vector<D>| s.shape.signed_distance(p), |_| Vector::<D>::zeros(), margin, h);
                }
            }
            for p in &self.paddles {
                let sdf = |y: &Vector<D>| p.motion.signed_distance(y.as_slice(), t);
                if sdf(x) < reach {
                    push_out(
                        x,
                        v,
                        &sdf,
                        |y| {
                            let (ux, uz) = p.motion.wall_velocity(y.as_slice(), t);
                            Vector::<D>::from_fn(|a, _| {
                                if a == 0 {
                                    ux
                                } else if a == D - 1 {
                                    uz
                                } else {
                                    0.0
                                }
                            })
                        },
                        margin,
                        h,
                    );
                }
            }
            for b in &self.bodies {
                let (lo, hi) = b.bounds();
                if (0..D).all(|a| x[a] >= lo[a] && x[a] <= hi[a]) {
                    push_out(x, v, &|p: &Vector<D>| b.signed_distance(p), |y| b.velocity_at(y), margin, h);
                }
            }
        });
    }

    /// Signed distance from the tank's walls (positive inside the tank) and its inward normal.
    fn tank_distance(grid: &Grid<D>, x: &Vector<D>) -> (f64, Vector<D>) {
        let (lo, hi) = (grid.origin, grid.upper());
        let mut best = (f64::INFINITY, Vector::<D>::zeros());
        for a in 0..D {
            let mut n = Vector::<D>::zeros();
            if x[a] - lo[a] < best.0 {
                n[a] = 1.0;
                best = (x[a] - lo[a], n);
            }
            let mut n = Vector::<D>::zeros();
            if hi[a] - x[a] < best.0 {
                n[a] = -1.0;
                best = (hi[a] - x[a], n);
            }
        }
        best
    }

    /// Deepest point of body `i` against the tank and each solid: `(gap,
    /// normal out of the obstacle, solid index or None for the tank)`.
    fn contacts(&self, grid: &Grid<D>, i: usize) -> Vec<(f64, Vector<D>, Option<usize>)> {
        let b = &self.bodies[i];
        let points: Vec<Vector<D>> = b.surface.iter().map(|p| b.to_world(p)).collect();
        let mut out = Vec::new();
        let tank = points.iter().map(|p| Self::tank_distance(grid, p)).fold((f64::INFINITY, Vector::<D>::zeros()), |m, c| if c.0 < m.0 { c } else { m });
        out.push((tank.0, tank.1, None));
        for (k, s) in self.solids.iter().enumerate() {
            let sdf = |p: &Vector<D>| s.shape.signed_distance(p);
            let (gap, at) = points.iter().map(|p| (sdf(p), *p)).fold((f64::INFINITY, Vector::<D>::zeros()), |m, c| if c.0 < m.0 { c } else { m });
            if gap.is_finite() {
                out.push((gap, gradient(&sdf, &at, 1e-3 * grid.dx), Some(k)));
            }
        }
        out
    }

    /// Friction for the coming step, from the state at its start, with the
    /// static/dynamic switch of Rogers et al. (2010): a body at rest on its
    /// friction solid is held while the drive along the contact (weight,
    /// external force and the last fluid force) is within `mu_s N`; otherwise
    /// friction opposes the slip, or from rest the drive, with the static
    /// coefficient below the threshold velocity and the dynamic one above.
    fn predict_friction(&mut self, grid: &Grid<D>) {
        let tolerance = 0.25 * grid.dx;
        for i in 0..self.bodies.len() {
            let b = &self.bodies[i];
            let Some(law) = b.friction.clone().filter(|_| !b.is_held()) else { continue };
            let contact = self.contacts(grid, i).into_iter().find(|c| c.2 == Some(law.solid) && c.0 < tolerance);
            let b = &mut self.bodies[i];
            b.friction_applied = Vector::<D>::zeros();
            let Some((_, n, _)) = contact else { continue };
            let load = b.fluid_force + self.gravity * b.mass + b.external_force;
            let normal_force = (-load.dot(&n)).max(0.0);
            let drive = Self::free_part(b, load - n * load.dot(&n));
            let slip = Self::free_part(b, b.velocity - n * b.velocity.dot(&n));
            let speed = slip.norm();
            if speed > 0.0 {
                b.friction_applied = slip * (-law.coefficient(speed) * normal_force / speed);
            } else if normal_force > 0.0 && drive.norm() <= law.static_coefficient * normal_force {
                b.stuck = true;
            } else if drive.norm() > 0.0 {
                b.friction_applied = drive * (-law.coefficient(0.0) * normal_force / drive.norm());
            }
        }
    }

    /// Positional correction: a body that went into the tank walls or a
    /// solid is moved back out along its free translations.
    fn separate_bodies_from_walls(&mut self, grid: &Grid<D>) {
        for i in 0..self.bodies.len() {
            if self.bodies[i].is_held() {
                continue;
            }
            for (gap, n, _) in self.contacts(grid, i) {
                if gap < 0.0 {
                    let b = &mut self.bodies[i];
                    for a in 0..D {
                        if b.free_translation[a] {
                            b.position[a] -= gap * n[a];
                        }
                    }
                }
            }
        }
        // Bodies that went into each other move apart, by their inverse masses.
        for i in 0..self.bodies.len() {
            for j in i + 1..self.bodies.len() {
                let (gap, n) = self.body_contact(grid, i, j);
                let (wi, wj) = (self.inverse_mass_along(i, &n), self.inverse_mass_along(j, &n));
                if gap >= 0.0 || wi + wj == 0.0 {
                    continue;
                }
                for (k, w, sign) in [(i, wi, 1.0), (j, wj, -1.0)] {
                    let b = &mut self.bodies[k];
                    for a in 0..D {
                        if b.free_translation[a] {
                            b.position[a] -= sign * gap * w / (wi + wj) * n[a];
                        }
                    }
                }
            }
        }
    }

    /// Write each moving body's rigid velocity into its faces (before the
    /// projection), so the solve starts from the body's motion.
    pub fn write_body_velocities(&self, grid: &Grid<D>, weight: &FaceField<D>, vel: &mut FaceField<D>) {
        for (b, cut) in self.bodies.iter().zip(&self.body_cuts) {
            if !b.is_held() {
                b.write_velocity(grid, cut, weight, vel);
            }
        }
    }

    /// Add the free bodies to the particles' volume fraction, so that they
    /// count as liquid, and normalise by the open kernel mass.
    pub fn normalise_fraction(&self, grid: &Grid<D>, fraction: &mut [f64]) {
        for (b, cut) in self.bodies.iter().zip(&self.body_cuts) {
            if !self.is_wall(b) {
                add_kernel_volume(grid, cut, fraction);
            }
        }
        fraction.par_iter_mut().zip(self.kernel_mass.par_iter()).for_each(|(f, &m)| *f = if m > 1e-3 { *f / m } else { 0.0 });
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

    /// A cell mostly inside a solid holds too little kernel mass for the
    /// particles to mark it, yet it is no air: where it is open to a liquid
    /// cell it joins the liquid, with that neighbour's level set, so the
    /// solid wall is a Neumann boundary and never a free surface.
    /// Repeated until nothing joins: a cell that joins may open the way to
    /// the next one deeper in the solid. A cell with at least
    /// [`MARKED_KERNEL_MASS`] is marked by its own particles.
    pub fn extend_liquid_into_solids(&self, grid: &Grid<D>, liquid: &mut [bool], phi: &mut [f64]) {
        while self.extend_liquid_once(grid, liquid, phi) {}
    }

    fn extend_liquid_once(&self, grid: &Grid<D>, liquid: &mut [bool], phi: &mut [f64]) -> bool {
        let joins: Vec<(usize, f64)> = (0..liquid.len())
            .into_par_iter()
            .filter(|&i| !liquid[i] && self.solid[i] >= 0.5 && self.kernel_mass[i] < MARKED_KERNEL_MASS)
            .filter_map(|i| {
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
            })
            .collect();
        let any = !joins.is_empty();
        for (i, p) in joins {
            liquid[i] = true;
            phi[i] = p;
        }
        any
    }

    /// Step 8 for bodies that move: each takes its rigid motion from the
    /// projected field, with friction, contacts and locks.
    pub fn update_moving_bodies(&mut self, grid: &Grid<D>, vel: &FaceField<D>, pressure: &[f64], dt: f64) {
        let g = self.gravity;
        for i in 0..self.bodies.len() {
            if self.bodies[i].is_held() {
                continue;
            }
            let old = self.bodies[i].start_velocity;
            let contacts = self.contacts(grid, i);
            let tolerance = 0.25 * grid.dx;
            let b = &mut self.bodies[i];
            if b.coupling == Coupling::Explicit {
                match rigid_fit(grid, &self.body_cuts[i], vel, &self.open, &b.position) {
                    Some(fit) => b.take_projected_motion(fit, &g, self.fluid_density, dt),
                    None => {
                        b.fluid_force = Vector::<D>::zeros();
                        b.free_flight(&g, dt);
                    }
                }
            }
            // Along a locked axis the fluid's force comes from the pressure
            // integral; the normal force of a body that cannot move into its
            // support is the balance of its weight and that force.
            let (pressure_force, pressure_torque) = pressure_force(grid, &self.body_cuts[i], pressure, &b.position);
            for a in 0..D {
                if !b.free_translation[a] {
                    b.fluid_force[a] = pressure_force[a];
                }
            }
            for a in 0..3 {
                if !b.free_rotation[a] {
                    b.fluid_torque[a] = pressure_torque[a];
                }
            }
            let total = Vector::<D>::from_fn(|a, _| {
                if b.free_translation[a] {
                    (b.velocity[a] - old[a]) * b.mass / dt
                } else {
                    pressure_force[a] + g[a] * b.mass + b.external_force[a]
                }
            });
            for &(gap, n, _) in &contacts {
                if gap >= tolerance {
                    continue;
                }
                // Inelastic contact: no approach along the normal.
                let vn = b.velocity.dot(&n);
                if vn < 0.0 {
                    b.velocity -= Self::free_part(b, n * vn);
                }
            }
            // Friction rode in the prediction (explicit coupling: here). It
            // may stop the slip but never reverse it: a slip that ends up along
            // the friction was stopped within the step, and the body sticks.
            let friction = b.friction_applied;
            if b.coupling == Coupling::Explicit {
                b.velocity += Self::free_part(b, friction * (dt / b.mass));
            }
            b.friction_force = friction[0];
            if let Some(&(_, n, _)) = contacts.iter().find(|c| b.friction.as_ref().is_some_and(|f| Some(f.solid) == c.2) && c.0 < tolerance) {
                let slip = Self::free_part(b, b.velocity - n * b.velocity.dot(&n));
                if friction.norm() > 0.0 && slip.dot(&friction) >= 0.0 {
                    b.velocity -= slip;
                    b.friction_force -= slip[0] * b.mass / dt;
                    b.stuck = (-total.dot(&n)) > 0.0;
                }
            }
            b.apply_locks();
        }
        self.collide_bodies(grid);
    }

    /// Deepest contact between bodies `i` and `j`: `(gap, normal out of `j`
    /// toward `i`)`, from each body's surface points in the other's distance.
    fn body_contact(&self, grid: &Grid<D>, i: usize, j: usize) -> (f64, Vector<D>) {
        let deepest = |a: &RigidBody<D>, b: &RigidBody<D>| {
            let sdf = |p: &Vector<D>| b.signed_distance(p);
            let (gap, at) =
                a.surface.iter().map(|p| a.to_world(p)).map(|p| (sdf(&p), p)).fold((f64::INFINITY, Vector::<D>::zeros()), |m, c| if c.0 < m.0 { c } else { m });
            (gap, gradient(&sdf, &at, 1e-3 * grid.dx))
        };
        let (bi, bj) = (&self.bodies[i], &self.bodies[j]);
        let (gap_i, n_i) = deepest(bi, bj);
        let (gap_j, n_j) = deepest(bj, bi);
        if gap_i <= gap_j {
            (gap_i, n_i)
        } else {
            (gap_j, -n_j)
        }
    }

    /// Inverse mass of body `i` along `n`, over its free translations (a held
    /// body does not move).
    fn inverse_mass_along(&self, i: usize, n: &Vector<D>) -> f64 {
        let b = &self.bodies[i];
        if b.is_held() {
            return 0.0;
        }
        (0..D).filter(|&a| b.free_translation[a]).map(|a| n[a] * n[a]).sum::<f64>() / b.mass
    }

    /// Bodies against each other: an inelastic impulse along the contact
    /// normal stops their approach, shared by their inverse masses (at the
    /// centroids: contacts exert no torque in this version).
    fn collide_bodies(&mut self, grid: &Grid<D>) {
        let tolerance = 0.25 * grid.dx;
        for i in 0..self.bodies.len() {
            for j in i + 1..self.bodies.len() {
                let (gap, n) = self.body_contact(grid, i, j);
                let (wi, wj) = (self.inverse_mass_along(i, &n), self.inverse_mass_along(j, &n));
                if gap >= tolerance || wi + wj == 0.0 {
                    continue;
                }
                let approach = (self.bodies[i].velocity - self.bodies[j].velocity).dot(&n);
                if approach >= 0.0 {
                    continue;
                }
                let impulse = -approach / (wi + wj);
                for (k, w, sign) in [(i, wi, 1.0), (j, wj, -1.0)] {
                    if w > 0.0 {
                        let b = &mut self.bodies[k];
                        let dv = Self::free_part(b, n * (sign * impulse / b.mass));
                        b.velocity += dv;
                    }
                }
            }
        }
    }

    /// Forces from the final pressure (Pa) on paddles and held bodies; a
    /// body held by static friction breaks loose when the drive along the
    /// contact exceeds `mu_s N`.
    pub fn measure_forces(&mut self, grid: &Grid<D>, pressure: &[f64]) {
        let g = self.gravity;
        for p in &mut self.paddles {
            p.force = pressure_force(grid, &p.cut, pressure, &Vector::<D>::zeros()).0[0];
        }
        for i in 0..self.bodies.len() {
            if !self.bodies[i].is_held() {
                continue;
            }
            let contacts = self.contacts(grid, i);
            let tolerance = 0.25 * grid.dx;
            let b = &mut self.bodies[i];
            let (force, torque) = pressure_force(grid, &self.body_cuts[i], pressure, &b.position);
            b.fluid_force = force;
            b.fluid_torque = torque;
            b.friction_force = 0.0;
            if b.is_fixed() {
                continue;
            }
            let total = force + g * b.mass + b.external_force;
            let law = b.friction.clone().expect("only friction holds a free body");
            let Some(&(_, n, _)) = contacts.iter().find(|c| c.2 == Some(law.solid) && c.0 < tolerance) else {
                b.stuck = false;
                continue;
            };
            let normal_force = (-total.dot(&n)).max(0.0);
            let tangential = Self::free_part(b, total - n * total.dot(&n));
            let t = tangential.norm();
            if normal_force > 0.0 && t <= law.static_coefficient * normal_force {
                b.friction_force = -tangential[0];
                continue;
            }
            // Breaks loose: it starts from rest next step, under the static
            // coefficient (`predict_friction`), the fluid force of this step
            // driving it.
            b.stuck = false;
            b.friction_force = if t > 0.0 { -tangential[0] * law.coefficient(0.0) * normal_force / t } else { 0.0 };
        }
    }

    fn free_part(b: &RigidBody<D>, v: Vector<D>) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| if b.free_translation[a] { v[a] } else { 0.0 })
    }

    /// Damping zones: particle velocities relax to rest at the local rate.
    pub fn damp(&self, particles: &mut Particles<D>, dt: f64) {
        if self.absorbers.is_empty() {
            return;
        }
        let g = self.gravity.norm();
        let Particles { pos, vel, affine } = particles;
        pos.par_iter().zip(vel.par_iter_mut()).enumerate().for_each(|(_, (x, v))| {
            let rate: f64 = self.absorbers.iter().map(|(a, depth)| absorber_rate(a, x[0], *depth, g)).sum();
            if rate > 0.0 {
                *v *= (-rate * dt).exp();
            }
        });
        if !affine.is_empty() {
            affine.par_iter_mut().zip(pos.par_iter()).for_each(|(c, x)| {
                let rate: f64 = self.absorbers.iter().map(|(a, depth)| absorber_rate(a, x[0], *depth, g)).sum();
                if rate > 0.0 {
                    *c *= (-rate * dt).exp();
                }
            });
        }
    }

    /// Body, paddle and solid columns, in `docs/SCENE_FORMAT.md` order;
    /// `pressure` (Pa) is the last solve's, from which the fixed solids'
    /// loads are integrated.
    pub fn diagnostics(&self, grid: &Grid<D>, pressure: &[f64], out: &mut Vec<(String, f64)>) {
        let axes: &[&str] = if D == 2 { &["x", "z"] } else { &["x", "y", "z"] };
        for b in &self.bodies {
            for (a, n) in axes.iter().enumerate() {
                out.push((format!("{}.{n}", b.name), b.position[a]));
            }
            for (a, n) in axes.iter().enumerate() {
                out.push((format!("{}.v{n}", b.name), b.velocity[a]));
            }
            if D == 2 {
                out.push((format!("{}.angle", b.name), b.angle()));
            } else {
                let q = b.orientation.quaternion();
                for (n, v) in [("qw", q.w), ("qx", q.i), ("qy", q.j), ("qz", q.k)] {
                    out.push((format!("{}.{n}", b.name), v));
                }
            }
            for (a, n) in axes.iter().enumerate() {
                out.push((format!("{}.f{n}", b.name), b.fluid_force[a]));
            }
            if b.friction.is_some() {
                out.push((format!("{}.friction", b.name), b.friction_force));
            }
            Self::push_turning(&b.name, b.spin.as_slice(), &b.fluid_torque, out);
            if D == 3 {
                let (roll, pitch, yaw) = b.roll_pitch_yaw();
                for (n, v) in [("roll", roll), ("pitch", pitch), ("yaw", yaw)] {
                    out.push((format!("{}.{n}", b.name), v));
                }
            }
        }
        for p in &self.paddles {
            out.push((format!("{}.x", p.name), p.motion.displacement(self.time)));
            out.push((format!("{}.fx", p.name), p.force));
        }
        for s in &self.solids {
            let (force, moment) = pressure_force_on_fixed(grid, &s.cut, &s.closures, pressure, &s.moment_about);
            for (a, n) in axes.iter().enumerate() {
                out.push((format!("{}.f{n}", s.name), force[a]));
            }
            Self::push_turning(&s.name, &[], &moment, out);
        }
    }

    /// The angular velocity `spin` (rad/s; skipped when empty) and the moment
    /// (N m; per metre in 2D) of an object: in 2D the one component about the
    /// out-of-plane axis, positive counter-clockwise in the x-z plane as
    /// `angle` (x to the right, z up: the moment about -y of a right-handed
    /// x-y-z), `NAME.omega` and `NAME.moment`; in 3D the world-axis vectors
    /// `NAME.wx ... wz` and `NAME.mx ... mz`.
    fn push_turning(name: &str, spin: &[f64], moment: &nalgebra::Vector3<f64>, out: &mut Vec<(String, f64)>) {
        if D == 2 {
            if !spin.is_empty() {
                out.push((format!("{name}.omega"), spin[2]));
            }
            out.push((format!("{name}.moment"), moment[2]));
        } else {
            for (a, n) in ["x", "y", "z"].iter().enumerate().filter(|_| !spin.is_empty()) {
                out.push((format!("{name}.w{n}"), spin[a]));
            }
            for (a, n) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("{name}.m{n}"), moment[a]));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bodies::BodySpec;

    /// A 2 x 1 m tank at dx = 0.1 with nothing in it yet.
    fn tank() -> (Grid<2>, StructureSpec<2>) {
        let grid = Grid::<2>::new([20, 10], 0.1, Vector::<2>::zeros());
        let spec = StructureSpec {
            solids: Vec::new(),
            paddles: Vec::new(),
            absorbers: Vec::new(),
            bodies: Vec::new(),
            tank_min: Vector::<2>::zeros(),
            tank_max: Vector::<2>::new(2.0, 1.0),
            gravity: Vector::<2>::new(0.0, -9.81),
            t_end: 1.0,
            fluid_density: 1000.0,
            per_axis: 2,
        };
        (grid, spec)
    }

    #[test]
    fn an_empty_tank_builds_no_structure() {
        let (grid, spec) = tank();
        assert!(Structure::new(spec, &grid).unwrap().is_none());
    }

    #[test]
    fn a_solid_closes_the_faces_and_cells_inside_it() {
        let (grid, mut spec) = tank();
        // A block on the floor from x = 1.5 m to the right wall (and through it), 0.4 m high.
        let shape = Shape::cuboid(Vector::<2>::new(0.35, 0.3)).translated(Vector::<2>::new(1.85, 0.1));
        spec.solids.push(SolidSpec { name: "step".into(), shape, moment_about: Vector::<2>::new(1.75, 0.2) });
        let st = Structure::new(spec, &grid).unwrap().expect("a structure");
        let cell = |x: f64, z: f64| grid.cell_index([(x / 0.1) as usize, (z / 0.1) as usize]);
        assert_eq!(st.fixed_solid()[cell(1.75, 0.15)], 1.0);
        assert_eq!(st.fixed_solid()[cell(0.55, 0.15)], 0.0);
        assert!(st.occupied_at(&Vector::<2>::new(1.8, 0.2)) && !st.occupied_at(&Vector::<2>::new(1.2, 0.2)));
        // The vertical face at x = 1.7 m, z in [0.1, 0.2], is inside the block; at x = 1.0 m it is open.
        let face = |x: f64| grid.face_index(0, [(x / 0.1).round() as usize, 1]);
        assert_eq!(st.open.comp[0][face(1.7)], 0.0);
        assert_eq!(st.open.comp[0][face(1.0)], 1.0);
        assert!(!st.has_moving_bodies());
    }

    #[test]
    fn a_paddle_stroke_longer_than_the_tank_holds_is_refused_naming_the_key() {
        let (grid, mut spec) = tank();
        // H = 0.3 m at T = 20 s in 0.5 m of water: Biesel's stroke is about 4 m.
        let wave = PaddleDrive::Wave(WaveKind::Regular { height: 0.3, period: 20.0 });
        let p = PaddleSpec { name: "p".into(), kind: PaddleKind::Piston, x: 0.1, hinge_z: None, drive: wave, ramp: 0.0, absorption: false };
        spec.paddles.push((p, 0.5));
        let e = Structure::new(spec, &grid).err().expect("refused").to_string();
        assert!(e.starts_with("paddle.p.wave: the face moves") && e.contains("more than"), "{e}");
    }

    #[test]
    fn only_an_explicitly_coupled_body_that_moves_is_solved_first() {
        let body = |coupling| BodySpec { coupling, ..BodySpec::at_rest("b", Shape::ball(0.1), 500.0, Vector::<2>::new(1.0, 0.5)) };
        for (coupling, moving) in [(Coupling::Implicit, false), (Coupling::Explicit, true)] {
            let (grid, mut spec) = tank();
            spec.bodies.push(RigidBody::new(body(coupling), grid.dx));
            let st = Structure::new(spec, &grid).unwrap().expect("a structure");
            assert_eq!(st.has_moving_bodies(), moving);
        }
    }
}
