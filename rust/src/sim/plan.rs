//! What a run reads: the settings of the step and the tank's water, gauges and
//! probes, made once from a validated scene by [`crate::build`] and read by
//! the step in place of the scene.

use crate::fluid::transfer::Transfer;
use crate::grid::Vector;
use crate::solve::PressureSolverKind;

/// Interpolation of the carried surface's semi-Lagrangian backtrace (`levelset.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceBacktrace {
    /// Multilinear: diffuses the surface by about `u dt (dx - u dt) / 2` a step.
    Linear,
    /// Catmull-Rom clamped to the cells around the point, within 2.5 cells of the surface.
    Cubic,
}

/// How often PIC's share of the FLIP/PIC blend is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PicShare {
    /// `flip_ratio` every step, whatever its length.
    PerStep,
    /// `flip_ratio` per CFL step: a shorter step blends `flip_ratio^(dt / cfl_step)`.
    PerCflStep,
}

/// The time integrator of the particles' motion (`drift_for`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The particles move over each step's own length, as the kick acts.
    SymplecticEuler,
    /// The particles move over the mean of the last step and this one.
    Leapfrog,
}

/// The settings of the time step (the scene's `[simulation]` and `[fluid]`,
/// defaults filled in).
#[derive(Clone, Debug)]
pub struct StepPlan {
    /// CFL number of the adaptive step.
    pub cfl: f64,
    /// Simulated time, s: the health check's free-fall speed covers a tank
    /// crossed once in it.
    pub t_end: f64,
    /// Seconds between output rows; caps the step.
    pub output_interval: f64,
    /// Transfer scheme.
    pub transfer: Transfer,
    /// FLIP fraction of the FLIP/PIC blend.
    pub flip_ratio: f64,
    /// How often the blend applies PIC's share.
    pub pic_share: PicShare,
    /// Particles per cell (a perfect square or cube).
    pub particles_per_cell: usize,
    /// Jitter seed.
    pub seed: u64,
    /// Pressure solver.
    pub pressure_solver: PressureSolverKind,
    /// Relative residual at which PCG stops.
    pub pressure_tolerance: f64,
    /// Spread compressed particles back to rest density each step.
    pub volume_correction: bool,
    /// Volume-fraction band of the carried surface; 0: the surface from the particles alone.
    pub surface_band: f64,
    /// The carried surface's backtrace.
    pub surface_backtrace: SurfaceBacktrace,
    /// How far the particles move in a step.
    pub integrator: Integrator,
    /// Fluid density, kg/m^3.
    pub fluid_density: f64,
    /// Kinematic viscosity, m^2/s; 0 = inviscid.
    pub viscosity: f64,
}

/// Where the water starts: a box, or (2D) a polygon, in world coordinates.
#[derive(Clone, Debug)]
pub enum FluidRegion {
    /// Lower and upper corners.
    Box {
        /// Lower corner.
        min: Vec<f64>,
        /// Upper corner.
        max: Vec<f64>,
    },
    /// Vertices `[x, z]`, read by the even-odd rule.
    Polygon(Vec<Vec<f64>>),
}

impl FluidRegion {
    /// Whether `x` lies in the region (a box's faces included).
    pub fn contains<const D: usize>(&self, x: &Vector<D>) -> bool {
        match self {
            FluidRegion::Box { min, max } => (0..D).all(|a| x[a] >= min[a] && x[a] <= max[a]),
            FluidRegion::Polygon(poly) => {
                let mut inside = false;
                let n = poly.len();
                for i in 0..n {
                    let (p, q) = (&poly[i], &poly[(i + n - 1) % n]);
                    if (p[1] > x[1]) != (q[1] > x[1]) && x[0] < (q[0] - p[0]) * (x[1] - p[1]) / (q[1] - p[1]) + p[0] {
                        inside = !inside;
                    }
                }
                inside
            }
        }
    }
}

/// A free-surface gauge: its column prefix and horizontal position (2D `[x]`, 3D `[x, y]`).
#[derive(Clone, Debug)]
pub struct GaugeSpec {
    /// Column-name prefix.
    pub name: String,
    /// Horizontal position, m.
    pub at: Vec<f64>,
}

/// A pressure probe: its column prefix and point.
#[derive(Clone, Debug)]
pub struct ProbeSpec<const D: usize> {
    /// Column-name prefix.
    pub name: String,
    /// Point, m.
    pub position: Vector<D>,
}

/// Everything a run reads besides the structure: the step's settings, the
/// tank, the initial water, the gauges and probes.
#[derive(Clone, Debug)]
pub struct RunPlan<const D: usize> {
    /// The step's settings.
    pub step: StepPlan,
    /// Cells per axis.
    pub cells: [usize; D],
    /// Cell size, m.
    pub dx: f64,
    /// The tank's lower corner, m.
    pub origin: Vector<D>,
    /// Gravity, m/s^2.
    pub gravity: Vector<D>,
    /// Initial water; none is a dry scene.
    pub regions: Vec<FluidRegion>,
    /// Free-surface gauges.
    pub gauges: Vec<GaugeSpec>,
    /// Pressure probes.
    pub probes: Vec<ProbeSpec<D>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_holds_its_faces_and_a_polygon_reads_even_odd() {
        let b = FluidRegion::Box { min: vec![0.0, 0.0], max: vec![1.0, 0.5] };
        assert!(b.contains(&Vector::<2>::new(1.0, 0.5)) && !b.contains(&Vector::<2>::new(1.0, 0.51)));
        let tri = FluidRegion::Polygon(vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]]);
        assert!(tri.contains(&Vector::<2>::new(0.2, 0.2)) && !tri.contains(&Vector::<2>::new(0.6, 0.6)));
    }
}
