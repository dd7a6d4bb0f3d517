//! The scene as the core receives it: the resolved scene file
//! (`shared/SCENE_FORMAT.md`), serialised as JSON by the Python loader or built
//! directly in Rust. The Python side gives users the friendly messages; the
//! core checks again so that no bad scene can reach the solver from any side.

use serde::{Deserialize, Serialize};

/// Everything wrong with a scene that the core can detect.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The JSON does not have the scene's shape.
    #[error("scene: {0}")]
    Parse(String),
    /// A value is out of range; the key path names it.
    #[error("{key}: {problem}")]
    Invalid {
        /// Dotted key path, e.g. `simulation.dx`.
        key: String,
        /// What is wrong with it.
        problem: String,
    },
}

fn invalid(key: impl Into<String>, problem: impl Into<String>) -> SceneError {
    SceneError::Invalid { key: key.into(), problem: problem.into() }
}

/// How particle velocities reach the grid and back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    /// FLIP/PIC blend with `flip_ratio` (Brackbill & Ruppel 1986).
    Flip,
    /// Plain PIC (Harlow 1955).
    Pic,
    /// Affine PIC (Jiang et al. 2015).
    Apic,
}

/// Which linear solver the pressure projection uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureSolverKind {
    /// Sparse Cholesky for small systems, multigrid-preconditioned CG for large ones.
    Auto,
    /// faer's supernodal sparse Cholesky.
    Cholesky,
    /// Conjugate gradients preconditioned by modified incomplete Cholesky.
    Pcg,
    /// Conjugate gradients preconditioned by a multigrid V-cycle.
    Multigrid,
}

/// `[simulation]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// 2 or 3.
    pub dimension: usize,
    /// Cell size, m.
    pub dx: f64,
    /// Simulated time, s.
    pub t_end: f64,
    /// CFL number of the adaptive step.
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Transfer scheme.
    #[serde(default = "default_transfer")]
    pub transfer: Transfer,
    /// FLIP fraction of the FLIP/PIC blend.
    #[serde(default = "default_flip_ratio")]
    pub flip_ratio: f64,
    /// Particles per cell, a perfect square (2D) or cube (3D); 0 = default.
    #[serde(default)]
    pub particles_per_cell: usize,
    /// Jitter seed.
    #[serde(default)]
    pub seed: u64,
    /// Pressure solver.
    #[serde(default = "default_solver")]
    pub pressure_solver: PressureSolverKind,
    /// Relative residual at which PCG stops.
    #[serde(default = "default_tolerance")]
    pub pressure_tolerance: f64,
}

fn default_cfl() -> f64 {
    0.5
}
fn default_transfer() -> Transfer {
    Transfer::Flip
}
fn default_flip_ratio() -> f64 {
    0.97
}
fn default_solver() -> PressureSolverKind {
    PressureSolverKind::Auto
}
fn default_tolerance() -> f64 {
    1e-8
}

/// `[domain]`: the tank, closed free-slip walls on every side.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Gravity, m/s^2; default `-9.81` along the last axis.
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
}

/// An axis-aligned box.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
}

/// One `[[fluid.region]]`: a box, or (2D) a polygon.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Box region.
    #[serde(default, rename = "box")]
    pub box_: Option<BoxShape>,
    /// Polygon region, 2D only, vertices `[x, z]`.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
}

/// `[fluid]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// kg/m^3.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Kinematic viscosity, m^2/s; 0 = inviscid.
    #[serde(default)]
    pub viscosity: f64,
    /// Initial water.
    #[serde(default)]
    pub region: Vec<Region>,
}

fn default_density() -> f64 {
    1000.0
}

/// Geometry of a `[[solid]]`: a box, a 2D polygon or a 3D STL mesh, in world coordinates.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    /// Name, used by `body.friction.against`.
    pub name: String,
    /// Axis-aligned box.
    #[serde(default, rename = "box")]
    pub box_: Option<BoxShape>,
    /// 2D polygon, vertices `[x, z]`, counter-clockwise.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
    /// 3D triangle mesh (STL), absolute path (the loader resolves it).
    #[serde(default)]
    pub mesh: Option<String>,
}

/// Kind of wave paddle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PaddleKind {
    /// A vertical wall translating along x.
    Piston,
    /// A wall rotating about a horizontal hinge at `hinge_z`.
    Flap,
}

/// A regular wave asked of a paddle.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaveSpec {
    /// Wave height (crest to trough), m.
    pub height: f64,
    /// Period, s.
    pub period: f64,
}

/// `[[paddle]]`: a moving wall that makes waves.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paddle {
    /// Column-name prefix.
    pub name: String,
    /// Piston or flap.
    pub kind: PaddleKind,
    /// Rest position of the face, m; the water is on its +x side.
    pub x: f64,
    /// Flap hinge height, m; default the tank floor.
    #[serde(default)]
    pub hinge_z: Option<f64>,
    /// Regular wave by linear wavemaker theory.
    #[serde(default)]
    pub wave: Option<WaveSpec>,
    /// Stroke time series, absolute path of a CSV with columns t, displacement (flap: angle).
    #[serde(default)]
    pub stroke: Option<String>,
    /// Smooth start, s.
    #[serde(default)]
    pub ramp: f64,
}

/// `[[absorber]]`: a damping zone between `x_min` and `x_max`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Absorber {
    /// Start of the zone, m.
    pub x_min: f64,
    /// End of the zone, m.
    pub x_max: f64,
    /// Damping rate at the far end, 1/s; default from the zone length.
    #[serde(default)]
    pub strength: Option<f64>,
}

/// Body box: its size, centred on the body's centre.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyBox {
    /// Edge lengths.
    pub size: Vec<f64>,
}

/// A circle (2D) or sphere (3D).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ball {
    /// Radius, m.
    pub radius: f64,
}

/// Coulomb friction of a body against a named solid (Rogers et al. 2010).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Name of the solid.
    pub against: String,
    /// Static coefficient.
    #[serde(rename = "static")]
    pub static_: f64,
    /// Dynamic coefficient.
    pub dynamic: f64,
    /// Below this sliding speed friction is static, m/s.
    #[serde(default = "default_threshold_velocity")]
    pub threshold_velocity: f64,
}

fn default_threshold_velocity() -> f64 {
    1e-3
}

/// How a body's motion is coupled to the pressure solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coupling {
    /// The body's density in the pressure solve (variable-density DLM): stable for any density.
    Density,
    /// The paper's explicit correction: solve as fluid, scale the impulse by rho_f / rho_s.
    Explicit,
}

/// `[[body]]`: a rigid body, two-way coupled with the fluid.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Column-name prefix.
    pub name: String,
    /// Box shape.
    #[serde(default, rename = "box")]
    pub box_: Option<BodyBox>,
    /// 2D circle.
    #[serde(default)]
    pub circle: Option<Ball>,
    /// 3D sphere.
    #[serde(default)]
    pub sphere: Option<Ball>,
    /// 2D polygon, vertices `[x, z]`; its centroid is moved to `center`.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
    /// 3D mesh (STL), absolute path; its centroid is moved to `center`.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Initial centroid.
    pub center: Vec<f64>,
    /// Density, kg/m^3 (one of density or mass).
    #[serde(default)]
    pub density: Option<f64>,
    /// Mass, kg (per m in 2D).
    #[serde(default)]
    pub mass: Option<f64>,
    /// Initial velocity.
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// Initial angular velocity: 2D a number (rad/s, counter-clockwise in x-z), 3D `[wx, wy, wz]`.
    #[serde(default)]
    pub angular_velocity: Option<Vec<f64>>,
    /// 2D initial rotation, rad.
    #[serde(default)]
    pub angle: f64,
    /// 3D initial orientation, unit quaternion `[w, x, y, z]`.
    #[serde(default)]
    pub orientation: Option<Vec<f64>>,
    /// Free degrees of freedom; default all.
    #[serde(default)]
    pub dofs: Option<Vec<String>>,
    /// Friction against a solid.
    #[serde(default)]
    pub friction: Option<Friction>,
    /// Constant external force on the centroid besides gravity and the fluid, N (per m in 2D).
    #[serde(default)]
    pub force: Option<Vec<f64>>,
    /// Coupling scheme.
    #[serde(default = "default_coupling")]
    pub coupling: Coupling,
}

fn default_coupling() -> Coupling {
    Coupling::Density
}

/// `[[gauge]]`: free-surface height at a horizontal position.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gauge {
    /// Column-name prefix.
    pub name: String,
    /// 2D position.
    #[serde(default)]
    pub x: Option<f64>,
    /// 3D position `[x, y]`.
    #[serde(default)]
    pub position: Option<Vec<f64>>,
}

/// `[[probe]]`: pressure at a point.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Column-name prefix.
    pub name: String,
    /// Point.
    pub position: Vec<f64>,
}

/// `[output]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Seconds between output rows; the step lands exactly on them.
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Write frames (handled by the Python side).
    #[serde(default)]
    pub frames: bool,
}

fn default_interval() -> f64 {
    0.02
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { interval: default_interval(), frames: false }
    }
}

/// A whole scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scene {
    /// `[simulation]`.
    pub simulation: SimulationSection,
    /// `[domain]`.
    pub domain: DomainSection,
    /// `[fluid]`.
    pub fluid: FluidSection,
    /// `[[solid]]`.
    #[serde(default)]
    pub solid: Vec<Solid>,
    /// `[[paddle]]`.
    #[serde(default)]
    pub paddle: Vec<Paddle>,
    /// `[[absorber]]`.
    #[serde(default)]
    pub absorber: Vec<Absorber>,
    /// `[[body]]`.
    #[serde(default)]
    pub body: Vec<Body>,
    /// `[[gauge]]`.
    #[serde(default)]
    pub gauge: Vec<Gauge>,
    /// `[[probe]]`.
    #[serde(default)]
    pub probe: Vec<Probe>,
    /// `[output]`.
    #[serde(default)]
    pub output: OutputSection,
}

fn finite_vec(key: &str, v: &[f64], len: usize) -> Result<(), SceneError> {
    if v.len() != len {
        return Err(invalid(key, format!("expected {len} numbers, got {}", v.len())));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(invalid(key, format!("{x} is not finite")));
    }
    Ok(())
}

fn positive(key: &str, v: f64) -> Result<(), SceneError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(key, format!("must be a positive finite number, got {v}")));
    }
    Ok(())
}

impl Scene {
    /// Parse and check a scene given as JSON.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = serde_json::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        scene.validate()?;
        Ok(scene)
    }

    /// Particles per cell with the dimension's default filled in.
    pub fn particles_per_cell(&self) -> usize {
        match self.simulation.particles_per_cell {
            0 => 1 << self.simulation.dimension,
            n => n,
        }
    }

    /// Gravity with the default filled in.
    pub fn gravity(&self) -> Vec<f64> {
        self.domain.gravity.clone().unwrap_or_else(|| {
            let mut g = vec![0.0; self.simulation.dimension];
            g[self.simulation.dimension - 1] = -9.81;
            g
        })
    }

    /// Check every value the core relies on.
    pub fn validate(&self) -> Result<(), SceneError> {
        let s = &self.simulation;
        let d = s.dimension;
        if d != 2 && d != 3 {
            return Err(invalid("simulation.dimension", format!("must be 2 or 3, got {d}")));
        }
        positive("simulation.dx", s.dx)?;
        positive("simulation.t_end", s.t_end)?;
        positive("simulation.cfl", s.cfl)?;
        if s.cfl > 10.0 {
            return Err(invalid("simulation.cfl", format!("{} is above 10: particles would skip the extrapolated band", s.cfl)));
        }
        if !(0.0..=1.0).contains(&s.flip_ratio) {
            return Err(invalid("simulation.flip_ratio", format!("must lie in [0, 1], got {}", s.flip_ratio)));
        }
        let ppc = self.particles_per_cell();
        let per_axis = (ppc as f64).powf(1.0 / d as f64).round() as usize;
        if per_axis == 0 || per_axis.pow(d as u32) != ppc || per_axis > 6 {
            return Err(invalid(
                "simulation.particles_per_cell",
                format!("must be k^{d} with k in 1..=6, got {ppc}"),
            ));
        }
        positive("simulation.pressure_tolerance", s.pressure_tolerance)?;
        finite_vec("domain.min", &self.domain.min, d)?;
        finite_vec("domain.max", &self.domain.max, d)?;
        for a in 0..d {
            let len = self.domain.max[a] - self.domain.min[a];
            if len <= 0.0 {
                return Err(invalid("domain.max", "must be above domain.min on every axis"));
            }
            if len / s.dx < 2.0 {
                return Err(invalid("simulation.dx", format!("{} leaves fewer than 2 cells along axis {a}", s.dx)));
            }
            if len / s.dx > 4096.0 {
                return Err(invalid("simulation.dx", format!("{} gives more than 4096 cells along axis {a}", s.dx)));
            }
        }
        let cells: f64 = (0..d).map(|a| ((self.domain.max[a] - self.domain.min[a]) / s.dx).round()).product();
        if cells > 5.0e7 {
            return Err(invalid("simulation.dx", format!("{cells:.3e} cells is more than this solver allows (5e7)")));
        }
        finite_vec("domain.gravity", &self.gravity(), d)?;
        positive("fluid.density", self.fluid.density)?;
        if !(self.fluid.viscosity.is_finite() && self.fluid.viscosity >= 0.0) {
            return Err(invalid("fluid.viscosity", format!("must be finite and >= 0, got {}", self.fluid.viscosity)));
        }
        for (i, r) in self.fluid.region.iter().enumerate() {
            let key = format!("fluid.region[{i}]");
            match (&r.box_, &r.polygon) {
                (Some(b), None) => {
                    finite_vec(&format!("{key}.box.min"), &b.min, d)?;
                    finite_vec(&format!("{key}.box.max"), &b.max, d)?;
                    if (0..d).any(|a| b.max[a] <= b.min[a]) {
                        return Err(invalid(format!("{key}.box.max"), "must be above box.min on every axis"));
                    }
                }
                (None, Some(p)) => {
                    if d != 2 {
                        return Err(invalid(format!("{key}.polygon"), "polygons are 2D only"));
                    }
                    if p.len() < 3 {
                        return Err(invalid(format!("{key}.polygon"), "needs at least 3 vertices"));
                    }
                    for (k, v) in p.iter().enumerate() {
                        finite_vec(&format!("{key}.polygon[{k}]"), v, 2)?;
                    }
                }
                _ => return Err(invalid(key, "needs exactly one of `box` or `polygon`")),
            }
        }
        for g in &self.gauge {
            let key = format!("gauge.{}", g.name);
            match (d, g.x, &g.position) {
                (2, Some(x), None) => finite_vec(&format!("{key}.x"), &[x], 1)?,
                (3, None, Some(p)) => finite_vec(&format!("{key}.position"), p, 2)?,
                (2, _, _) => return Err(invalid(key, "a 2D gauge needs `x` only")),
                _ => return Err(invalid(key, "a 3D gauge needs `position = [x, y]` only")),
            }
        }
        for p in &self.probe {
            finite_vec(&format!("probe.{}.position", p.name), &p.position, d)?;
        }
        positive("output.interval", self.output.interval)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimal() -> String {
        r#"{"simulation": {"dimension": 2, "dx": 0.1, "t_end": 1.0},
            "domain": {"min": [0, 0], "max": [1, 1]},
            "fluid": {"region": [{"box": {"min": [0, 0], "max": [0.5, 0.5]}}]}}"#
            .to_string()
    }

    #[test]
    fn defaults_are_filled_in() {
        let s = Scene::from_json(&minimal()).unwrap();
        assert_eq!(s.particles_per_cell(), 4);
        assert_eq!(s.gravity(), vec![0.0, -9.81]);
        assert_eq!(s.simulation.transfer, Transfer::Flip);
        assert_eq!(s.output.interval, 0.02);
    }

    #[test]
    fn bad_values_name_their_key() {
        let bad = minimal().replace("\"dx\": 0.1", "\"dx\": -0.1");
        let e = Scene::from_json(&bad).unwrap_err().to_string();
        assert!(e.starts_with("simulation.dx"), "{e}");
        let bad = minimal().replace("\"max\": [1, 1]", "\"max\": [1]");
        let e = Scene::from_json(&bad).unwrap_err().to_string();
        assert!(e.starts_with("domain.max"), "{e}");
        let bad = minimal().replace("\"t_end\": 1.0", "\"t_end\": 1.0, \"particles_per_cell\": 5");
        assert!(Scene::from_json(&bad).is_err());
    }
}
