//! The build layer: the one place where the scene's format meets the physics.
//! It turns a validated [`Scene`] into what the physics reads (the run's
//! [`RunPlan`], the structure) and builds a [`Simulation`] from them, so that
//! no physics module reads the scene's serde types and the step reads a plan
//! made once. Validation stays in `scene.rs`; what only the physics can check
//! (geometry, stroke files, a paddle's reach) is checked where it is built.

use crate::bodies::coupling::Structure;
use crate::bodies::Coupling;
use crate::checkpoint::{first_difference, CheckpointError, Decoder};
use crate::fluid::transfer::Transfer;
use crate::geometry::solid_shape;
use crate::grid::Vector;
use crate::scene::{self, Scene, SceneError};
use crate::sim::plan::{FluidRegion, GaugeSpec, PicShare, ProbeSpec, RunPlan, StepPlan, SurfaceBacktrace};
use crate::sim::{AnySimulation, SimError, Simulation};
use crate::solve::PressureSolverKind;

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
        fluid_density: scene.fluid.density,
        viscosity: scene.fluid.viscosity,
    }
}

/// The run's plan of a validated scene of dimension `D`: the step's settings,
/// the grid (`(max - min) / dx` cells per axis, at least 2), gravity, the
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
        cells: std::array::from_fn(|a| ((hi[a] - lo[a]) / dx).round().max(2.0) as usize),
        dx,
        origin: Vector::<D>::from_fn(|a, _| lo[a]),
        gravity: Vector::<D>::from_fn(|a, _| g[a]),
        regions,
        gauges: scene.gauge.iter().map(|g| GaugeSpec { name: g.name.clone(), at: g.x.map(|x| vec![x]).or_else(|| g.position.clone()).unwrap_or_default() }).collect(),
        probes: scene.probe.iter().map(|p| ProbeSpec { name: p.name.clone(), position: Vector::<D>::from_fn(|a, _| p.position[a]) }).collect(),
    }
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
            let structure = Structure::new(scene, grid)?;
            let given = scene
                .solid
                .iter()
                .map(|s| solid_shape::<D>(s).map(|shape| (s.name.clone(), shape)).map_err(|source| crate::bodies::coupling::CouplingError::Solid { name: s.name.clone(), source }))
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
