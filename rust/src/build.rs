//! The build layer: the one place where the scene's format meets the physics.
//! It turns a validated [`Scene`] into what the physics reads (the run's
//! [`RunPlan`], the structure) and builds a [`Simulation`] from them, so that
//! no physics module reads the scene's serde types and the step reads a plan
//! made once. Validation stays in `scene.rs`; what only the physics can check
//! (geometry, stroke files, a paddle's reach) is checked where it is built.

use crate::bodies::{BodyError, BodySpec, Coupling, FrictionLaw, RigidBody};
use crate::bodies::{CouplingError, Structure, StructureSpec};
use crate::checkpoint::{first_difference, CheckpointError, Decoder};
use crate::fluid::transfer::Transfer;
use crate::geometry::{degenerate, invalid, GeometryError, Shape};
use crate::grid::Grid;
use crate::grid::Vector;
use crate::math::dim::{rotation_axes, spin_from};
use crate::scene::{self, Scene, SceneError};
use crate::sim::plan::{FluidRegion, GaugeSpec, Integrator, PicShare, ProbeSpec, RunPlan, StepPlan, SurfaceBacktrace};
use crate::sim::{AnySimulation, SimError, Simulation};
use crate::solids::SolidSpec;
use crate::solve::PressureSolverKind;
use crate::waves::{Absorber, PaddleDrive, PaddleError, PaddleKind, PaddleSpec};
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

impl From<SceneError> for SimError {
    fn from(e: SceneError) -> Self {
        SimError::Scene(e.to_string())
    }
}

impl From<scene::Transfer> for Transfer {
    fn from(t: scene::Transfer) -> Self {
        match t {
            scene::Transfer::Flip => Transfer::Flip,
            scene::Transfer::Pic => Transfer::Pic,
            scene::Transfer::Apic => Transfer::Apic,
        }
    }
}

impl From<scene::PressureSolverKind> for PressureSolverKind {
    fn from(k: scene::PressureSolverKind) -> Self {
        match k {
            scene::PressureSolverKind::Auto => PressureSolverKind::Auto,
            scene::PressureSolverKind::Cholesky => PressureSolverKind::Cholesky,
            scene::PressureSolverKind::Pcg => PressureSolverKind::Pcg,
            scene::PressureSolverKind::Multigrid => PressureSolverKind::Multigrid,
        }
    }
}

impl From<scene::SurfaceBacktrace> for SurfaceBacktrace {
    fn from(b: scene::SurfaceBacktrace) -> Self {
        match b {
            scene::SurfaceBacktrace::Linear => SurfaceBacktrace::Linear,
            scene::SurfaceBacktrace::Cubic => SurfaceBacktrace::Cubic,
        }
    }
}

impl From<scene::PicShare> for PicShare {
    fn from(p: scene::PicShare) -> Self {
        match p {
            scene::PicShare::PerStep => PicShare::PerStep,
            scene::PicShare::PerCflStep => PicShare::PerCflStep,
        }
    }
}

impl From<scene::Integrator> for Integrator {
    fn from(i: scene::Integrator) -> Self {
        match i {
            scene::Integrator::SymplecticEuler => Integrator::SymplecticEuler,
            scene::Integrator::Leapfrog => Integrator::Leapfrog,
        }
    }
}

impl From<scene::PaddleKind> for PaddleKind {
    fn from(k: scene::PaddleKind) -> Self {
        match k {
            scene::PaddleKind::Piston => PaddleKind::Piston,
            scene::PaddleKind::Flap => PaddleKind::Flap,
        }
    }
}

impl From<scene::Coupling> for Coupling {
    fn from(c: scene::Coupling) -> Self {
        match c {
            scene::Coupling::Implicit => Coupling::Implicit,
            scene::Coupling::Explicit => Coupling::Explicit,
        }
    }
}

/// The step's settings of a scene, defaults filled in.
pub fn step_plan(scene: &Scene) -> StepPlan {
    let s = &scene.simulation;
    StepPlan {
        cfl: s.cfl,
        t_end: s.t_end,
        output_interval: scene.output.interval,
        transfer: s.transfer.into(),
        flip_ratio: s.flip_ratio,
        pic_share: s.pic_share.into(),
        particles_per_cell: scene.particles_per_cell(),
        seed: s.seed,
        pressure_solver: s.pressure_solver.into(),
        pressure_tolerance: s.pressure_tolerance,
        volume_correction: s.volume_correction,
        surface_band: s.surface_band,
        surface_backtrace: s.surface_backtrace.into(),
        integrator: s.integrator.into(),
        fluid_density: scene.fluid.density,
        viscosity: scene.fluid.viscosity,
    }
}

/// The run's plan of a validated scene of dimension `D`: the step's settings,
/// the grid (the scene's [`scene::cells_per_axis`], at least 2 by validation), gravity, the
/// initial water, gauges and probes.
pub fn run_plan<const D: usize>(scene: &Scene) -> RunPlan<D> {
    let (lo, hi, dx) = (&scene.domain.min, &scene.domain.max, scene.simulation.dx);
    let g = scene.gravity();
    let regions = scene
        .fluid
        .region
        .iter()
        .map(|r| match (&r.box_, &r.polygon) {
            (Some(b), _) => FluidRegion::Box { min: b.min.clone(), max: b.max.clone() },
            (None, Some(p)) => FluidRegion::Polygon(p.clone()),
            (None, None) => unreachable!("validate() asks for a box or a polygon"),
        })
        .collect();
    RunPlan {
        step: step_plan(scene),
        cells: scene::cells_per_axis(lo, hi, dx).try_into().expect("a scene of dimension D has D axes"),
        dx,
        origin: Vector::<D>::from_fn(|a, _| lo[a]),
        gravity: Vector::<D>::from_fn(|a, _| g[a]),
        regions,
        gauges: scene
            .gauge
            .iter()
            .map(|g| GaugeSpec { name: g.name.clone(), at: g.x.map(|x| vec![x]).or_else(|| g.position.clone()).unwrap_or_default() })
            .collect(),
        probes: scene.probe.iter().map(|p| ProbeSpec { name: p.name.clone(), position: Vector::<D>::from_fn(|a, _| p.position[a]) }).collect(),
    }
}

/// Still-water depth above the floor at `x`, from the initial regions.
fn still_depth(scene: &Scene, x: f64) -> f64 {
    let d = scene.simulation.dimension;
    let floor = scene.domain.min[d - 1];
    let mut top = floor;
    for r in &scene.fluid.region {
        if let Some(b) = &r.box_ {
            if b.min[0] <= x && x <= b.max[0] {
                top = top.max(b.max[d - 1]);
            }
        }
        if let Some(p) = &r.polygon {
            let (lo, hi) = p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v[0]), h.max(v[0])));
            if lo <= x && x <= hi {
                top = top.max(p.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max));
            }
        }
    }
    top - floor
}

/// A solid that touches a tank wall, extended through it by `by`: the nearest
/// surface of a point inside is then never the wall itself, so particles are
/// pushed back into the tank, not out of it.
fn reach_through_walls(solid: &scene::Solid, scene: &Scene, by: f64) -> scene::Solid {
    let (lo, hi) = (&scene.domain.min, &scene.domain.max);
    let eps = 1e-9 * (1.0 + by);
    let push = |v: &mut Vec<f64>| {
        for a in 0..v.len() {
            if v[a] <= lo[a] + eps {
                v[a] = lo[a] - by;
            } else if v[a] >= hi[a] - eps {
                v[a] = hi[a] + by;
            }
        }
    };
    let mut s = solid.clone();
    if let Some(b) = &mut s.box_ {
        push(&mut b.min);
        push(&mut b.max);
    }
    if let Some(p) = &mut s.polygon {
        p.iter_mut().for_each(push);
    }
    s
}

/// A paddle of a validated scene as the wavemaker builds it.
pub fn paddle_spec(p: &scene::Paddle) -> Result<PaddleSpec, CouplingError> {
    let drive = match (&p.wave, &p.stroke) {
        (Some(w), _) => {
            let key = format!("paddle.{}.wave", p.name);
            PaddleDrive::Wave(w.resolve(&key).map_err(|e| PaddleError::Unfit { key, problem: e.to_string() })?)
        }
        (None, Some(path)) => PaddleDrive::Stroke(path.clone()),
        (None, None) => unreachable!("validate() asks for a wave or a stroke"),
    };
    Ok(PaddleSpec { name: p.name.clone(), kind: p.kind.into(), x: p.x, hinge_z: p.hinge_z, drive, ramp: p.ramp, absorption: p.absorption })
}

/// Everything in a validated scene's tank besides water, on `grid`: solids
/// extended through the walls they touch, paddles and absorbers with the
/// still-water depth at them, bodies at their initial state.
pub fn structure_spec<const D: usize>(scene: &Scene, grid: &Grid<D>) -> Result<StructureSpec<D>, CouplingError> {
    let mut solids = Vec::new();
    for given in &scene.solid {
        let failed = |source| CouplingError::Solid { name: given.name.clone(), source };
        // About the centroid of the solid as given, not of its part beyond the walls.
        let moment_about = match &given.moment_about {
            Some(p) => Vector::<D>::from_fn(|a, _| p[a]),
            None => Vector::<D>::from_column_slice(&solid_shape::<D>(given).map_err(failed)?.mass_properties().centroid),
        };
        let shape = solid_shape::<D>(&reach_through_walls(given, scene, 2.0 * grid.dx)).map_err(failed)?;
        solids.push(SolidSpec { name: given.name.clone(), shape, moment_about });
    }
    let paddles = scene.paddle.iter().map(|p| Ok((paddle_spec(p)?, still_depth(scene, p.x + grid.dx)))).collect::<Result<Vec<_>, CouplingError>>()?;
    let absorbers = scene
        .absorber
        .iter()
        .map(|a| (Absorber { x_min: a.x_min, x_max: a.x_max, strength: a.strength }, still_depth(scene, 0.5 * (a.x_min + a.x_max)).max(grid.dx)))
        .collect();
    let solid_names: Vec<String> = scene.solid.iter().map(|s| s.name.clone()).collect();
    let bodies = scene.body.iter().map(|b| rigid_body(b, &solid_names, grid.dx)).collect::<Result<Vec<_>, _>>()?;
    let g = scene.gravity();
    Ok(StructureSpec {
        solids,
        paddles,
        absorbers,
        bodies,
        tank_min: Vector::<D>::from_fn(|a, _| scene.domain.min[a]),
        tank_max: Vector::<D>::from_fn(|a, _| scene.domain.max[a]),
        gravity: Vector::<D>::from_fn(|a, _| g[a]),
        t_end: scene.simulation.t_end,
        fluid_density: scene.fluid.density,
        per_axis: (scene.particles_per_cell() as f64).powf(1.0 / D as f64).round() as usize,
    })
}

/// The shape of a `[[solid]]` in world coordinates: a box from its corners, a
/// polygon (2D) or an STL mesh (3D) as given.
pub fn solid_shape<const D: usize>(solid: &scene::Solid) -> Result<Shape<D>, GeometryError> {
    let what = format!("solid '{}'", solid.name);
    match (&solid.box_, &solid.polygon, &solid.mesh) {
        (Some(b), None, None) => {
            let lo = vector::<D>(&b.min, &format!("{what}: box.min"))?;
            let hi = vector::<D>(&b.max, &format!("{what}: box.max"))?;
            if (0..D).any(|a| hi[a] <= lo[a]) {
                return Err(degenerate(&what, "box.max must be above box.min on every axis"));
            }
            Ok(Shape::cuboid((hi - lo) * 0.5).translated((hi + lo) * 0.5))
        }
        (None, Some(p), None) => Shape::polygon_named(points(p, &what)?, &what),
        (None, None, Some(path)) => Shape::mesh_from_stl(Path::new(path)),
        _ => Err(invalid(&what, "needs exactly one of `box`, `polygon` or `mesh`")),
    }
}

/// The shape of a `[[body]]` in its centroid frame: a box of edge lengths
/// `size`, a circle (2D) or sphere (3D), or a polygon or mesh moved so that
/// its centroid is at the origin.
pub fn body_shape<const D: usize>(body: &scene::Body) -> Result<Shape<D>, GeometryError> {
    let what = format!("body '{}'", body.name);
    let given = [body.box_.is_some(), body.circle.is_some(), body.sphere.is_some(), body.polygon.is_some(), body.mesh.is_some()];
    if given.iter().filter(|&&g| g).count() != 1 {
        return Err(invalid(&what, "needs exactly one of `box`, `circle`, `sphere`, `polygon` or `mesh`"));
    }
    let radius = |r: f64, name: &str, dim: usize| {
        if D != dim {
            return Err(GeometryError::WrongDimension { what: format!("{what}: {name}"), expected: dim, got: D });
        }
        if !(r.is_finite() && r > 0.0) {
            return Err(degenerate(&what, format!("{name} radius must be positive and finite, got {r}")));
        }
        Ok(Shape::ball(r))
    };
    if let Some(b) = &body.box_ {
        let size = vector::<D>(&b.size, &format!("{what}: box.size"))?;
        if size.iter().any(|&s| s <= 0.0) {
            return Err(degenerate(&what, "box.size must be positive on every axis"));
        }
        Ok(Shape::cuboid(size * 0.5))
    } else if let Some(c) = &body.circle {
        radius(c.radius, "circle", 2)
    } else if let Some(s) = &body.sphere {
        radius(s.radius, "sphere", 3)
    } else if let Some(p) = &body.polygon {
        Ok(Shape::polygon_named(points(p, &what)?, &what)?.centred().0)
    } else if let Some(path) = &body.mesh {
        Ok(Shape::mesh_from_stl(Path::new(path))?.centred().0)
    } else {
        unreachable!("exactly one shape was checked above")
    }
}

fn vector<const D: usize>(v: &[f64], what: &str) -> Result<Vector<D>, GeometryError> {
    if v.len() != D {
        return Err(invalid(what, format!("expected {D} numbers, got {}", v.len())));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(invalid(what, format!("{x} is not finite")));
    }
    Ok(Vector::<D>::from_column_slice(v))
}

fn points(p: &[Vec<f64>], what: &str) -> Result<Vec<[f64; 2]>, GeometryError> {
    p.iter()
        .enumerate()
        .map(|(k, v)| match v.as_slice() {
            &[x, z] => Ok([x, z]),
            _ => Err(invalid(what, format!("polygon[{k}] must be [x, z], got {} numbers", v.len()))),
        })
        .collect()
}

/// A body of a validated scene at its initial state; `solids` are the names
/// of the scene's solids (friction names one), `dx` sets the spacing of the
/// contact sample points.
pub fn rigid_body<const D: usize>(body: &scene::Body, solids: &[String], dx: f64) -> Result<RigidBody<D>, BodyError> {
    let name = body.name.clone();
    let invalid = |key: &str, problem: String| BodyError::Invalid { name: name.clone(), key: key.into(), problem };
    let shape = body_shape::<D>(body).map_err(|source| BodyError::Shape { name: name.clone(), source })?;
    let props = shape.mass_properties();
    let volume = props.volume;
    let (mass, density) = match (body.density, body.mass) {
        (Some(rho), None) => (rho * volume, rho),
        (None, Some(m)) => (m, m / volume),
        _ => return Err(invalid("density", "give exactly one of density or mass".into())),
    };
    if !(mass.is_finite() && mass > 0.0) {
        return Err(invalid("density", format!("gives a mass of {mass}")));
    }
    let vec_or_zero = |v: &Option<Vec<f64>>| Vector::<D>::from_fn(|a, _| v.as_ref().map_or(0.0, |v| v[a]));
    let orientation = if D == 2 {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), body.angle)
    } else {
        match &body.orientation {
            Some(q) => UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
            None => UnitQuaternion::identity(),
        }
    };
    let spin = match &body.angular_velocity {
        Some(w) => spin_from::<D>(w),
        None => Vector3::zeros(),
    };
    let (mut free_translation, mut free_rotation) = ([true; D], [false; 3]);
    for &axis in rotation_axes::<D>() {
        free_rotation[axis] = true;
    }
    if let Some(dofs) = &body.dofs {
        free_translation = [false; D];
        free_rotation = [false; 3];
        for d in dofs {
            match (D, d.as_str()) {
                (_, "x") => free_translation[0] = true,
                (2, "z") => free_translation[1] = true,
                (2, "rot") => free_rotation[2] = true,
                (3, "y") => free_translation[1] = true,
                (3, "z") => free_translation[2] = true,
                (3, "rx") => free_rotation[0] = true,
                (3, "ry") => free_rotation[1] = true,
                (3, "rz") => free_rotation[2] = true,
                _ => return Err(invalid("dofs", format!("unknown degree of freedom {d:?}"))),
            }
        }
    }
    let friction = match &body.friction {
        Some(f) => Some(FrictionLaw {
            solid: solids.iter().position(|s| *s == f.against).ok_or_else(|| invalid("friction.against", format!("no solid named {:?}", f.against)))?,
            static_coefficient: f.static_,
            dynamic_coefficient: f.dynamic,
            threshold_velocity: f.threshold_velocity,
        }),
        None => None,
    };
    Ok(RigidBody::new(
        BodySpec {
            name,
            shape,
            mass,
            density,
            position: Vector::<D>::from_fn(|a, _| body.center[a]),
            orientation,
            velocity: vec_or_zero(&body.velocity),
            spin,
            free_translation,
            free_rotation,
            friction,
            external_force: vec_or_zero(&body.force),
            coupling: body.coupling.into(),
        },
        dx,
    ))
}

fn check_dimension<const D: usize>(scene: &Scene) -> Result<(), SimError> {
    if scene.simulation.dimension != D {
        return Err(SceneError::Invalid { key: "simulation.dimension".into(), problem: format!("expected {D}") }.into());
    }
    Ok(())
}

impl<const D: usize> Simulation<D> {
    /// Build the simulation of `scene`: its plan and structure, then the
    /// particles and the initial grid state. `threads = 0` uses every core.
    pub fn new(scene: &Scene, threads: usize) -> Result<Self, SimError> {
        scene.validate()?;
        check_dimension::<D>(scene)?;
        let scene_json = serde_json::to_string(scene).expect("a scene serialises");
        Simulation::from_plan(run_plan::<D>(scene), threads, scene_json, |grid| {
            let structure = Structure::new(structure_spec(scene, grid)?, grid)?;
            let given = scene
                .solid
                .iter()
                .map(|s| solid_shape::<D>(s).map(|shape| (s.name.clone(), shape)).map_err(|source| CouplingError::Solid { name: s.name.clone(), source }))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((structure, given))
        })
    }

    /// Build the simulation of `scene` and continue it from a checkpoint
    /// file's bytes; returns the caller's metadata too. Refused unless the
    /// checkpoint was written by a run of this very scene.
    pub fn restore(scene: &Scene, threads: usize, file: &[u8]) -> Result<(Self, String), SimError> {
        let (dimension, mut d) = Decoder::open(file)?;
        if dimension != D {
            return Err(CheckpointError::SceneMismatch(format!("the checkpoint is of a {dimension}D run, the scene is {D}D")).into());
        }
        let meta = check_scene(&mut d, scene)?;
        let mut sim = Simulation::new(scene, threads)?;
        sim.load_state(&mut d)?;
        Ok((sim, meta))
    }
}

/// Read the stored scene and metadata; the scene must be `scene`, key for key.
fn check_scene(d: &mut Decoder<'_>, scene: &Scene) -> Result<String, CheckpointError> {
    let stored: serde_json::Value = serde_json::from_str(&d.str()?).map_err(|e| CheckpointError::Format(format!("stored scene: {e}")))?;
    let here = serde_json::to_value(scene).expect("a scene serialises");
    if let Some(key) = first_difference(&stored, &here) {
        let key = if key.is_empty() { "the whole scene".to_string() } else { key };
        return Err(CheckpointError::SceneMismatch(format!("{key} differs")));
    }
    d.str()
}

impl AnySimulation {
    /// Build from a scene of either dimension.
    pub fn new(scene: &Scene, threads: usize) -> Result<Self, SimError> {
        scene.validate()?;
        Ok(match scene.simulation.dimension {
            2 => AnySimulation::Two(Box::new(Simulation::new(scene, threads)?)),
            _ => AnySimulation::Three(Box::new(Simulation::new(scene, threads)?)),
        })
    }

    /// Build from a scene of either dimension and continue from a checkpoint
    /// file's bytes ([`Simulation::restore`]).
    pub fn restore(scene: &Scene, threads: usize, file: &[u8]) -> Result<(Self, String), SimError> {
        scene.validate()?;
        Ok(match scene.simulation.dimension {
            2 => {
                let (s, meta) = Simulation::restore(scene, threads, file)?;
                (AnySimulation::Two(Box::new(s)), meta)
            }
            _ => {
                let (s, meta) = Simulation::restore(scene, threads, file)?;
                (AnySimulation::Three(Box::new(s)), meta)
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MISSILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/missile.stl");

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn scene_solids_are_in_world_and_bodies_in_centroid_frame() {
        let solid: scene::Solid = serde_json::from_str(r#"{"name": "step", "box": {"min": [1, 0], "max": [3, 1]}}"#).unwrap();
        let s = solid_shape::<2>(&solid).unwrap();
        assert_eq!(s.aabb(), (Vector::<2>::new(1.0, 0.0), Vector::<2>::new(3.0, 1.0)));
        assert!(close(s.signed_distance(&Vector::<2>::new(2.0, 0.5)), -0.5, 1e-15));
        let ramp: scene::Solid = serde_json::from_str(r#"{"name": "ramp", "polygon": [[0, 0], [4, 0], [4, 1]]}"#).unwrap();
        assert!(close(solid_shape::<2>(&ramp).unwrap().mass_properties().volume, 2.0, 1e-15));
        let e = solid_shape::<3>(&ramp).unwrap_err();
        assert!(e.to_string().contains("ramp"), "{e}");
        let bad: scene::Solid = serde_json::from_str(r#"{"name": "bad", "box": {"min": [0, 0], "max": [0, 1]}}"#).unwrap();
        assert!(solid_shape::<2>(&bad).unwrap_err().to_string().contains("bad"));
        let body = |json: &str| -> scene::Body {
            let base = r#"{"name": "b", "center": [0, 0, 0], "density": 500, "#;
            serde_json::from_str(&format!("{base}{json}}}")).unwrap()
        };
        let b = body_shape::<3>(&body(r#""box": {"size": [0.2, 0.4, 0.6]}"#)).unwrap();
        assert_eq!(b.aabb().1, Vector::<3>::new(0.1, 0.2, 0.3));
        let m = body_shape::<3>(&body(&format!(r#""mesh": "{MISSILE}""#))).unwrap().mass_properties();
        assert!(m.centroid.iter().all(|c| c.abs() < 1e-12), "{:?}", m.centroid);
        assert!(body_shape::<3>(&body(r#""circle": {"radius": 0.1}"#)).is_err());
        assert!(body_shape::<3>(&body(r#""sphere": {"radius": -0.1}"#)).is_err());
        assert!(body_shape::<3>(&body(r#""sphere": {"radius": 0.1}, "box": {"size": [1, 1, 1]}"#)).is_err());
        let p = body_shape::<2>(&body(r#""polygon": [[0, 0], [2, 0], [2, 1], [1, 1], [1, 3], [0, 3]]"#)).unwrap();
        let mp = p.mass_properties();
        assert!(mp.centroid.iter().all(|c| c.abs() < 1e-14) && close(mp.inertia[(2, 2)], 25.0 / 6.0, 1e-13));
        // The L's corner (0, 0) is now at minus the old centroid (0.75, 1.25).
        assert!(close(p.signed_distance(&Vector::<2>::new(-0.75, -1.25)), 0.0, 1e-14));
    }
}
